#include "device/device.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>

#include "device/streams.hpp"
#include "fusion/status.hpp"
#include "util/error.hpp"
#include "util/log.hpp"

namespace gk::device {
namespace {

constexpr std::int64_t kReadTimeoutNs = 20'000'000;  // how often a stream thread checks stop_

calibration::GyroRange gyro_range(std::uint16_t dps) {
  if (dps <= 250) return calibration::GyroRange::Dps250;
  if (dps <= 500) return calibration::GyroRange::Dps500;
  if (dps <= 1000) return calibration::GyroRange::Dps1000;
  return calibration::GyroRange::Dps2000;
}

calibration::AccelRange accel_range(std::uint16_t g) {
  if (g <= 2) return calibration::AccelRange::G2;
  if (g <= 4) return calibration::AccelRange::G4;
  if (g <= 8) return calibration::AccelRange::G8;
  return calibration::AccelRange::G16;
}

std::uint32_t unit_flags(std::uint8_t status, std::uint8_t saturated) {
  std::uint32_t f = 0;
  if (status & GK_PROTO_UNIT_ACCEL_SATURATED || saturated & calibration::kAccelSaturated) {
    f |= GK_UNIT_FLAG_ACCEL_SATURATED;
  }
  if (status & GK_PROTO_UNIT_GYRO_SATURATED || saturated & calibration::kGyroSaturated) {
    f |= GK_UNIT_FLAG_GYRO_SATURATED;
  }
  if (status & GK_PROTO_UNIT_MAG_OVERFLOW || saturated & calibration::kMagSaturated) {
    f |= GK_UNIT_FLAG_MAG_SATURATED;
  }
  if (status & (GK_PROTO_UNIT_MISSING | GK_PROTO_UNIT_MAG_MISSING)) f |= GK_UNIT_FLAG_MISSING;
  if (status & GK_PROTO_UNIT_MAG_NOT_READY) f |= GK_UNIT_FLAG_STALE;
  return f;
}

}  // namespace

Link::Link(Device &device, std::size_t index, std::unique_ptr<transport::ByteStream> stream)
    : device_(device), index_(index), stream_(std::move(stream)) {
  gk_proto_decoder_init(&decoder_);
  unit_of_segment_.fill(-1);
  stats_.struct_size = sizeof(gk_stats);
}

Link::~Link() {
  stop();
  stream_->close();
}

void Link::send_command(gk_proto_packet_type type) {
  gk_proto_packet packet{};
  packet.type = type;
  packet.body.cmd.token = next_token_++;
  if (next_token_ == 0) next_token_ = 1;
  std::uint8_t frame[GK_PROTO_MAX_FRAME_BYTES];
  std::size_t len = 0;
  const gk_proto_result r = gk_proto_encode(frame, sizeof frame, &len, &packet);
  if (r != GK_PROTO_OK) {
    util::raise(GK_ERROR_UNKNOWN, "cannot encode {}: {}", gk_proto_packet_type_string(type),
                gk_proto_result_string(r));
  }
  const transport::IoResult w = stream_->write({frame, len});
  if (w.status != transport::IoStatus::Ok) {
    util::raise(GK_ERROR_IO, "{}: cannot send {}: {}", stream_->describe(),
                gk_proto_packet_type_string(type), stream_->error_message());
  }
}

void Link::handshake() {
  send_command(GK_PROTO_PKT_CMD_GET_INFO);
  std::uint8_t buffer[4096];
  const std::int64_t deadline = util::now_ns() + kHelloTimeoutNs;
  while (!have_info_) {
    const std::int64_t left = deadline - util::now_ns();
    if (left <= 0) {
      util::raise(GK_ERROR_TIMEOUT, "{}: no device info within {} ms (is it a GloveKit glove?)",
                  stream_->describe(), kHelloTimeoutNs / 1'000'000);
    }
    const transport::IoResult r =
        stream_->read(buffer, std::chrono::nanoseconds(std::min(left, kReadTimeoutNs)));
    if (r.status == transport::IoStatus::Ok) {
      // Only the hello matters here; samples before it cannot be converted and are dropped.
      const std::uint8_t *p = buffer;
      std::size_t n = r.bytes;
      while (!have_info_ && gk_proto_decoder_next(&decoder_, &p, &n, &packet_)) {
        if (packet_.type == GK_PROTO_PKT_DEVICE_INFO) on_info(packet_.body.device_info);
      }
      if (have_info_ && n > 0) process({p, n}, util::now_ns());
    } else if (r.status != transport::IoStatus::Timeout) {
      const std::string why = r.status == transport::IoStatus::EndOfStream
                                  ? "the stream ended before the device info"
                                  : stream_->error_message();
      util::raise(GK_ERROR_PROTOCOL, "{}: {}", stream_->describe(), why);
    }
  }
}

void Link::on_info(const gk_proto_device_info &info) {
  // Conversions are rebuilt only here, never per frame.
  info_ = info;
  have_info_ = true;
  side_ = info.side == GK_PROTO_SIDE_LEFT ? GK_SIDE_LEFT : GK_SIDE_RIGHT;
  calibration::SensorRanges ranges;
  ranges.gyro = gyro_range(info.gyro_range_dps);
  ranges.accel = accel_range(info.accel_range_g);
  ranges_ = ranges;
  nominal_ = calibration::UnitConversion::from(calibration::nominal_calibration(ranges));
  unit_of_segment_.fill(-1);
  calibration_.fill(calibration::nominal_calibration(ranges));
  calibrated_.fill(false);
  for (std::uint8_t u = 0; u < info.unit_count && u < GK_UNITS_PER_SIDE; ++u) {
    const std::uint8_t seg = info.units[u].segment;
    if (seg < GK_UNITS_PER_SIDE) unit_of_segment_[seg] = static_cast<std::int8_t>(u);
    conversion_[u] = nominal_;
  }
  util::log_info("{}: {} glove {} firmware {}.{}.{}, {} units at {} Hz", stream_->describe(),
                 side_ == GK_SIDE_LEFT ? "left" : "right", info.serial, info.firmware_major,
                 info.firmware_minor, info.firmware_patch, info.unit_count, info.sample_rate_hz);
}

void Link::process(std::span<const std::uint8_t> bytes, std::int64_t received_ns) {
  const std::uint8_t *p = bytes.data();
  std::size_t n = bytes.size();
  while (gk_proto_decoder_next(&decoder_, &p, &n, &packet_)) handle(packet_, received_ns);
  std::lock_guard lock(mutex_);
  update_stats_locked(received_ns);
}

void Link::handle(const gk_proto_packet &packet, std::int64_t received_ns) {
  switch (packet.type) {
    case GK_PROTO_PKT_RAW_SAMPLES:
      if (have_info_) on_raw(packet.body.raw, received_ns);
      break;
    case GK_PROTO_PKT_DEVICE_INFO:
      on_info(packet.body.device_info);
      break;
    case GK_PROTO_PKT_NACK:
      util::log_warning("{}: device refused {} (reason {})", stream_->describe(),
                        gk_proto_packet_type_string(packet.body.nack.command),
                        packet.body.nack.reason);
      break;
    default:
      break;  // ACKs and replies to commands nobody waits for
  }
}

void Link::on_raw(const gk_proto_raw_samples &raw, std::int64_t received_ns) {
  gk_frame &f = work_;
  f.struct_size = sizeof(gk_frame);
  f.side = side_;
  f.index = frames_ + 1;
  f.sequence = raw.seq;
  f.unit_count = raw.unit_count;
  f.device_time_us = static_cast<std::int64_t>(raw.t_us);
  f.received_ns = received_ns;
  f.t_ns = clock_.update(static_cast<std::int64_t>(raw.t_us) * 1000, received_ns);
  if (have_pending_.load(std::memory_order_acquire)) {
    // New calibrations from a finished run: the conversions switch between two frames.
    std::lock_guard lock(pending_mutex_);
    calibration_ = pending_calibration_;
    calibrated_ = pending_calibrated_;
    // The filters restart from the new samples: their state (and the online hard-iron offset)
    // was learnt on the old scales and would take seconds to unlearn, drifting meanwhile.
    for (auto &filter : filters_) filter.reset();
    for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
      const int u = unit_of_segment_[seg];
      if (u >= 0)
        conversion_[static_cast<std::size_t>(u)] =
            calibration::UnitConversion::from(calibration_[seg]);
    }
    have_pending_.store(false, std::memory_order_release);
  }
  const bool calibrating = calibrator_.running();
  std::uint32_t present = 0;
  calibration::RawUnitSample counts;
  calibration::UnitSample si;
  // The device clock gives each filter its step; a repeated or backward timestamp is skipped by
  // the filter (bad dt) and counted as a gap by the decoder.
  const auto t_us = static_cast<std::int64_t>(raw.t_us);
  const float dt_s =
      last_device_time_us_ < 0 ? 0.0f : static_cast<float>(t_us - last_device_time_us_) * 1e-6f;
  last_device_time_us_ = t_us;
  for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
    gk_unit_sample &out = f.units[seg];
    const int u = unit_of_segment_[seg];
    if (u < 0 || u >= raw.unit_count) {
      out = gk_unit_sample{};
      out.flags = GK_UNIT_FLAG_MISSING;
      out.q_world_from_imu[0] = 1.0f;
      continue;
    }
    const gk_proto_raw_unit &in = raw.units[u];
    std::copy(in.accel_lsb, in.accel_lsb + 3, counts.accel.begin());
    std::copy(in.gyro_lsb, in.gyro_lsb + 3, counts.gyro.begin());
    std::copy(in.mag_lsb, in.mag_lsb + 3, counts.mag.begin());
    calibration::convert_unit(counts, conversion_[static_cast<std::size_t>(u)], si);
    if (calibrating) {
      // The fits want the datasheet-scaled samples, whatever calibration is in use.
      calibration::convert_unit(counts, nominal_, nominal_si_[seg]);
      if ((in.status & (GK_PROTO_UNIT_MISSING | GK_PROTO_UNIT_MAG_MISSING)) == 0) {
        present |= 1u << seg;
      }
    }
    for (int a = 0; a < 3; ++a) {
      out.accel_m_s2[a] = static_cast<float>(si.accel_m_s2[a]);
      out.gyro_rad_s[a] = static_cast<float>(si.gyro_rad_s[a]);
      out.mag_uT[a] = static_cast<float>(si.mag_uT[a]);
    }
    out.flags = unit_flags(in.status, si.saturated) |
                (calibrated_[seg] ? 0u : std::uint32_t{GK_UNIT_FLAG_UNCALIBRATED});
    fuse(static_cast<std::size_t>(u), si, out, dt_s);
  }
  if (calibrating) calibrator_.add(nominal_si_, present, static_cast<double>(dt_s));
  {
    std::lock_guard lock(mutex_);
    latest_ = f;
    ++frames_;
    ++rate_window_frames_;
    for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg)
      flags_window_[seg] |= f.units[seg].flags;
  }
  published_.notify_all();
  const gk_hand_pose *pose = device_.poses_.on_frame(f);
  device_.deliver(f);
  if (pose != nullptr) device_.deliver(*pose);
}

void Link::fuse(std::size_t unit, const calibration::UnitSample &si, gk_unit_sample &out,
                float dt_s) {
  fusion::Qekf<float> &filter = filters_[unit];
  fusion::QekfOutput<float> result;
  const Eigen::Vector3f gyro = si.gyro_rad_s.cast<float>();
  const Eigen::Vector3f accel = si.accel_m_s2.cast<float>();
  if (dt_s <= 0.0f) {
    // First frame: nothing to integrate yet; the filter initialises from the next sample on.
    out.q_world_from_imu[0] = 1.0f;
    out.q_world_from_imu[1] = out.q_world_from_imu[2] = out.q_world_from_imu[3] = 0.0f;
    return;
  }
  // A magnetometer value repeated from an earlier frame (AK8963 at 100 Hz) is not new
  // information: a 6D step then.
  if ((out.flags & (GK_UNIT_FLAG_STALE | GK_UNIT_FLAG_MAG_SATURATED | GK_UNIT_FLAG_MISSING)) == 0) {
    result = filter.update(gyro, accel, si.mag_uT.cast<float>(), dt_s);
  } else {
    result = filter.update(gyro, accel, dt_s);
  }
  const Eigen::Quaternionf &q = result.q_enu_from_imu;
  out.q_world_from_imu[0] = q.w();
  out.q_world_from_imu[1] = q.x();
  out.q_world_from_imu[2] = q.y();
  out.q_world_from_imu[3] = q.z();
  if (result.valid) out.flags |= GK_UNIT_FLAG_ORIENTATION_VALID;
  if (result.status & fusion::kStatusMagDisturbed) out.flags |= GK_UNIT_FLAG_MAG_DISTURBED;
  if (result.status & fusion::kStatusAtRest) out.flags |= GK_UNIT_FLAG_AT_REST;
}

void Link::update_stats_locked(std::int64_t now_ns) {
  const gk_proto_decoder_stats &d = decoder_.stats;
  stats_.side = side_;
  stats_.frames = frames_;
  stats_.bytes = d.bytes_in;
  stats_.crc_errors = d.crc_errors;
  stats_.framing_errors =
      d.framing_errors + d.oversize_frames + d.malformed + d.unknown_types + d.version_mismatches;
  stats_.bytes_skipped = d.bytes_skipped;
  stats_.gaps = d.seq_gaps;
  stats_.frames_lost = d.seq_missing;
  if (rate_window_start_ns_ == 0) rate_window_start_ns_ = now_ns;
  const std::int64_t span = now_ns - rate_window_start_ns_;
  if (span >= 1'000'000'000) {
    stats_.rate_hz = static_cast<double>(rate_window_frames_) * 1e9 / static_cast<double>(span);
    std::copy(flags_window_.begin(), flags_window_.end(), stats_.unit_flags);
    flags_window_.fill(0);
    rate_window_frames_ = 0;
    rate_window_start_ns_ = now_ns;
  }
}

void Link::run() {
  std::uint8_t buffer[4096];
  while (!stop_.load(std::memory_order_relaxed)) {
    const transport::IoResult r = stream_->read(buffer, std::chrono::nanoseconds(kReadTimeoutNs));
    const std::int64_t received_ns = util::now_ns();
    if (r.status == transport::IoStatus::Ok) {
      const std::span<const std::uint8_t> bytes(buffer, r.bytes);
      device_.record(index_, received_ns, bytes);
      process(bytes, received_ns);
      continue;
    }
    if (r.status == transport::IoStatus::Timeout) {
      std::lock_guard lock(mutex_);
      update_stats_locked(received_ns);
      continue;
    }
    // End of a recording, a lost link, an error or close(): the stream is over for this start.
    if (r.status == transport::IoStatus::Disconnected || r.status == transport::IoStatus::Error) {
      util::log_error("{}: {}", stream_->describe(), stream_->error_message());
    }
    {
      std::lock_guard lock(mutex_);
      if (r.status == transport::IoStatus::Disconnected) ++stats_.disconnects;
      gk_proto_decoder_finish(&decoder_);
      update_stats_locked(received_ns);
      ended_ = true;
    }
    published_.notify_all();
    device_.poses_.set_streaming(side_, false);
    break;
  }
}

void Link::start() {
  send_command(GK_PROTO_PKT_CMD_START);
  {
    std::lock_guard lock(mutex_);
    ended_ = false;
  }
  device_.poses_.set_streaming(side_, true);
  stop_.store(false);
  thread_ = std::thread([this] { run(); });
}

void Link::stop() {
  if (!thread_.joinable()) return;
  stop_.store(true);
  thread_.join();
  try {
    send_command(GK_PROTO_PKT_CMD_STOP);
  } catch (const util::Error &e) {
    util::log_debug("{}", e.what());  // a recording or a lost link has no one to stop
  }
  {
    std::lock_guard lock(mutex_);
    ended_ = true;
  }
  published_.notify_all();
  device_.poses_.set_streaming(side_, false);
}

void Link::glove_info(gk_glove_info &out) const {
  out.side = side_;
  std::snprintf(out.serial, sizeof out.serial, "%s", info_.serial);
  out.firmware_version =
      GK_MAKE_VERSION(info_.firmware_major, info_.firmware_minor, info_.firmware_patch);
  out.hardware_id = info_.hardware_id;
  out.protocol_version = GK_MAKE_VERSION(info_.protocol_major, info_.protocol_minor, 0);
  out.unit_count = info_.unit_count;
  out.rate_hz = static_cast<float>(info_.sample_rate_hz);
  out.gyro_range_rad_s = static_cast<float>(info_.gyro_range_dps * calibration::kRadPerDeg);
  out.accel_range_m_s2 =
      static_cast<float>(info_.accel_range_g * calibration::kStandardGravity_m_s2);
}

gk_result Link::latest(gk_frame &out) const {
  std::lock_guard lock(mutex_);
  if (frames_ == 0) return GK_ERROR_TIMEOUT;
  out = latest_;
  return GK_OK;
}

gk_result Link::wait(std::uint64_t after_index, std::int64_t timeout_ns, gk_frame &out) const {
  std::unique_lock lock(mutex_);
  const auto ready = [&] { return frames_ > after_index || ended_; };
  if (!ready() && timeout_ns > 0) {
    published_.wait_for(lock, std::chrono::nanoseconds(timeout_ns), ready);
  }
  if (frames_ > after_index) {
    out = latest_;
    return GK_OK;
  }
  return ended_ ? GK_ERROR_DISCONNECTED : GK_ERROR_TIMEOUT;
}

void Link::stats(gk_stats &out) const {
  std::lock_guard lock(mutex_);
  out = stats_;
}

bool Link::finish_calibration(std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &next,
                              std::array<bool, GK_UNITS_PER_SIDE> &accepted,
                              gk_calibration_unit_result (&units)[GK_UNITS_PER_SIDE],
                              std::string &message) {
  {
    // The calibrations in use (written by the stream thread only when a run was applied, which
    // cannot happen while this run is being finished).
    std::lock_guard lock(pending_mutex_);
    next = have_pending_.load() ? pending_calibration_ : calibration_;
  }
  return calibrator_.finish(ranges_, next, accepted, units, message);
}

void Link::apply_calibration(
    const std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &next,
    const std::array<bool, GK_UNITS_PER_SIDE> &accepted, bool mark_calibrated) {
  std::lock_guard lock(pending_mutex_);
  pending_calibration_ = next;
  pending_calibrated_ = have_pending_.load() ? pending_calibrated_ : calibrated_;
  if (mark_calibrated) {
    for (std::size_t s = 0; s < GK_UNITS_PER_SIDE; ++s) {
      if (accepted[s]) pending_calibrated_[s] = true;
    }
  }
  have_pending_.store(true, std::memory_order_release);
}

std::vector<std::uint8_t> Link::hello_frame() const {
  gk_proto_packet packet{};
  packet.type = GK_PROTO_PKT_DEVICE_INFO;
  packet.body.device_info = info_;
  packet.body.device_info.token = 0;
  std::vector<std::uint8_t> frame(GK_PROTO_MAX_FRAME_BYTES);
  std::size_t len = 0;
  if (gk_proto_encode(frame.data(), frame.size(), &len, &packet) != GK_PROTO_OK) len = 0;
  frame.resize(len);
  return frame;
}

std::unique_ptr<Device> Device::open(const std::string &uri) {
  std::unique_ptr<Device> device(new Device());
  std::vector<std::unique_ptr<transport::ByteStream>> streams = open_streams(uri);
  for (auto &stream : streams) {
    device->links_.push_back(
        std::make_unique<Link>(*device, device->links_.size(), std::move(stream)));
  }
  for (auto &link : device->links_) link->handshake();
  for (std::size_t i = 0; i < device->links_.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (device->links_[i]->side() == device->links_[j]->side()) {
        util::raise(GK_ERROR_PROTOCOL, "{}: two gloves both say they are the {} side", uri,
                    device->links_[i]->side() == GK_SIDE_LEFT ? "left" : "right");
      }
    }
    device->poses_.set_present(device->links_[i]->side(), true);
  }
  return device;
}

Device::~Device() {
  stop();
  std::lock_guard lock(record_mutex_);
  recording_.store(false);
  if (recorder_.is_open() && !recorder_.close()) util::log_error("{}", recorder_.error());
}

void Device::start() {
  std::lock_guard lock(control_mutex_);
  if (started_) util::raise(GK_ERROR_BAD_STATE, "the device is already started");
  for (auto &link : links_) link->start();
  started_ = true;
}

void Device::stop() {
  std::lock_guard lock(control_mutex_);
  for (auto &link : links_) link->stop();
  started_ = false;
}

Link *Device::link(gk_side side) {
  for (auto &l : links_) {
    if (l->side() == side) return l.get();
  }
  return nullptr;
}

const Link *Device::link(gk_side side) const {
  for (const auto &l : links_) {
    if (l->side() == side) return l.get();
  }
  return nullptr;
}

void Device::set_frame_callback(gk_frame_callback callback, void *payload) {
  std::lock_guard lock(callback_mutex_);  // waits for a running callback to return
  callback_ = callback;
  callback_payload_ = payload;
}

void Device::deliver(const gk_frame &frame) {
  std::lock_guard lock(callback_mutex_);
  if (callback_ != nullptr) callback_(handle_, &frame, callback_payload_);
}

void Device::calibration_start(gk_calibration_kind kind, std::uint32_t flags) {
  std::lock_guard lock(calibration_mutex_);
  if (sensor_run_ != GK_CALIBRATION_NONE || poses_.calibration_running()) {
    util::raise(GK_ERROR_BAD_STATE, "a calibration is already running (finish or cancel it)");
  }
  if (kind == GK_CALIBRATION_POSE) {
    poses_.calibration_start((flags & GK_CALIBRATION_FLAG_AUTO_FINISH) != 0);
    return;
  }
  if (flags != 0) {
    util::raise(GK_ERROR_INVALID_ARGUMENT,
                "GK_CALIBRATION_FLAG_AUTO_FINISH applies to GK_CALIBRATION_POSE only");
  }
  for (auto &link : links_) link->calibrator().start(kind, link->info().sample_rate_hz);
  sensor_run_ = kind;
  util::log_info("{} calibration started", kind == GK_CALIBRATION_SENSORS ? "sensor" : "gyro bias");
}

void Device::calibration_status(gk_side side, gk_calibration_status &out) const {
  const std::uint32_t size = out.struct_size;
  out = gk_calibration_status{};
  out.struct_size = size;
  out.side = side;
  if (poses_.calibration_running()) {
    poses_.calibration_status(side, out);
    return;
  }
  const Link *l = link(side);
  if (l != nullptr) l->calibrator().status(out);
}

bool Device::calibration_finish(gk_calibration_report &report) {
  if (poses_.calibration_running()) return poses_.calibration_finish(report);
  std::lock_guard lock(calibration_mutex_);
  if (sensor_run_ == GK_CALIBRATION_NONE)
    util::raise(GK_ERROR_BAD_STATE, "no calibration is running");
  const std::uint32_t size = report.struct_size;
  report = gk_calibration_report{};
  report.struct_size = size;
  report.kind = sensor_run_;
  struct Outcome {
    std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> next{};
    std::array<bool, GK_UNITS_PER_SIDE> accepted{};
  };
  std::vector<Outcome> outcomes(links_.size());
  std::string message;
  bool ok = true;
  for (std::size_t i = 0; i < links_.size(); ++i) {
    Link &l = *links_[i];
    const auto s = static_cast<std::size_t>(l.side());
    report.side_present[s] = 1;
    std::string why;
    if (!l.finish_calibration(outcomes[i].next, outcomes[i].accepted, report.units[s], why)) {
      ok = false;
      if (!message.empty()) message += '\n';
      message += fmt::format("{} side: {}", l.side() == GK_SIDE_LEFT ? "left" : "right", why);
    }
  }
  const std::size_t n = std::min(message.size(), sizeof report.message - 1);
  std::copy_n(message.data(), n, report.message);
  report.message[n] = '\0';
  if (ok) {
    for (std::size_t i = 0; i < links_.size(); ++i) {
      links_[i]->apply_calibration(outcomes[i].next, outcomes[i].accepted,
                                   sensor_run_ == GK_CALIBRATION_SENSORS);
      links_[i]->calibrator().cancel();
    }
    report.ok = 1;
    sensor_run_ = GK_CALIBRATION_NONE;
    util::log_info("calibration applied");
  } else {
    for (auto &link : links_) link->calibrator().restart();
    util::log_warning("calibration refused:\n{}", message);
  }
  sensor_report_ = report;
  have_sensor_report_ = true;
  sensor_report_seq_ = next_report_sequence();
  return ok;
}

void Device::calibration_cancel() {
  if (poses_.calibration_running()) {
    poses_.calibration_cancel();
    return;
  }
  std::lock_guard lock(calibration_mutex_);
  if (sensor_run_ == GK_CALIBRATION_NONE)
    util::raise(GK_ERROR_BAD_STATE, "no calibration is running");
  for (auto &link : links_) link->calibrator().cancel();
  sensor_run_ = GK_CALIBRATION_NONE;
}

bool Device::calibration_report(gk_calibration_report &out) const {
  gk_calibration_report pose{};
  pose.struct_size = out.struct_size;
  std::uint64_t pose_seq = 0;
  const bool have_pose = poses_.last_report(pose, &pose_seq);
  std::lock_guard lock(calibration_mutex_);
  if (have_sensor_report_ && (!have_pose || sensor_report_seq_ > pose_seq)) {
    const std::uint32_t size = out.struct_size;
    out = sensor_report_;
    out.struct_size = size;
    return true;
  }
  if (!have_pose) return false;
  out = pose;
  return true;
}

void Device::set_pose_callback(gk_pose_callback callback, void *payload) {
  std::lock_guard lock(callback_mutex_);
  pose_callback_ = callback;
  pose_callback_payload_ = payload;
}

void Device::deliver(const gk_hand_pose &pose) {
  std::lock_guard lock(callback_mutex_);
  if (pose_callback_ != nullptr) pose_callback_(handle_, &pose, pose_callback_payload_);
}

void Device::record_start(const std::string &path) {
  std::lock_guard control(control_mutex_);
  transport::GkrecHeader header;
  header.start_host_ns = util::now_ns();
  for (const auto &l : links_) header.links.push_back({l->describe(), l->hello_frame()});
  std::lock_guard lock(record_mutex_);
  if (recorder_.is_open()) util::raise(GK_ERROR_BAD_STATE, "already recording");
  std::string error;
  if (!recorder_.open(path, header, error)) util::raise(GK_ERROR_IO, "{}", error);
  recording_.store(true);
  util::log_info("recording to {}", path);
}

void Device::record_stop() {
  std::lock_guard lock(record_mutex_);
  if (!recorder_.is_open()) {
    util::raise(GK_ERROR_BAD_STATE, "not recording");
  }
  recording_.store(false);
  if (!recorder_.close()) util::raise(GK_ERROR_IO, "{}", recorder_.error());
}

void Device::record(std::size_t link, std::int64_t host_ns, std::span<const std::uint8_t> bytes) {
  if (!recording_.load(std::memory_order_relaxed)) return;
  std::lock_guard lock(record_mutex_);
  if (recorder_.is_open() && !recorder_.write(static_cast<std::uint8_t>(link), host_ns, bytes)) {
    util::log_error("recording stopped: {}", recorder_.error());
    recording_.store(false);
  }
}

}  // namespace gk::device
