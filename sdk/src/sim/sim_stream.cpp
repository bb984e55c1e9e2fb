#include "sim/sim_stream.hpp"

#include "sim/factory_calibration.hpp"

#include "util/log.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cstring>
#include <stdexcept>

namespace gk::sim {

using skeleton::Side;
using transport::IoResult;
using transport::IoStatus;

namespace {

// The wearer's tasks are the cues of CMD_CALIB_CUE, value for value.
static_assert(static_cast<int>(WearerTask::FollowMotion) == GK_PROTO_CUE_NONE &&
              static_cast<int>(WearerTask::SensorSweep) == GK_PROTO_CUE_SENSOR_SWEEP &&
              static_cast<int>(WearerTask::KeepStill) == GK_PROTO_CUE_KEEP_STILL &&
              static_cast<int>(WearerTask::NPose) == GK_PROTO_CUE_N_POSE &&
              static_cast<int>(WearerTask::ForwardPose) == GK_PROTO_CUE_FORWARD_POSE &&
              GK_PROTO_CUE_LAST == GK_PROTO_CUE_FORWARD_POSE);

// Room for replies and frames not yet read: far more than one frame plus the replies to a burst
// of commands; reserved once so that the per-frame path never allocates.
constexpr std::size_t kPendingCapacity = 64 * 1024;

std::string describe_config(const SimConfig &c, Side side) {
  return fmt::format("sim://?side={}&seed={}&motion={}&rate={}", skeleton::side_name(side), c.seed,
                     motion_name(c.motion), c.rate_hz);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// SimGlove

SimGlove::SimGlove(const SimConfig &config, Side side)
    : sim_(config, side),
      streaming_(config.autostart),
      mode_(config.mode),
      factory_pending_(config.factory_calibration) {}

void SimGlove::make_factory_blob() {
  if (!factory_pending_) return;
  factory_pending_ = false;
  const FactoryCalibration &f =
      factory_calibration(sim_.config(), sim_.side(), kCalibCapacityBytes);
  if (f.blob.empty()) {
    util::log_warning("sim {} glove: no factory calibration: {}", skeleton::side_name(sim_.side()),
                      f.problem);
    return;
  }
  std::copy(f.blob.begin(), f.blob.end(), calib_.begin());
  calib_length_ = static_cast<std::uint32_t>(f.blob.size());
  if (const auto at = sim_.config().factory_blob_damage_offset; at && *at < calib_length_) {
    calib_[*at] = static_cast<std::uint8_t>(~calib_[*at]);
  }
}

std::span<const std::uint8_t> SimGlove::calibration_blob() {
  make_factory_blob();
  return {calib_.data(), calib_length_};
}

std::size_t SimGlove::encode(const gk_proto_packet &packet, std::span<std::uint8_t> out) const {
  std::size_t n = 0;
  const gk_proto_result r = gk_proto_encode(out.data(), out.size(), &n, &packet);
  if (r != GK_PROTO_OK) {
    // Only our own packets are encoded here, into buffers of kMaxFrameBytes: a bug if it fails.
    throw std::logic_error(fmt::format("sim: encoding {} failed: {}",
                                       gk_proto_packet_type_string(packet.type),
                                       gk_proto_result_string(r)));
  }
  return n;
}

std::uint8_t SimGlove::info_flags() const {
  return static_cast<std::uint8_t>(
      (streaming_ ? GK_PROTO_INFO_STREAMING : 0) |
      (calib_length_ > 0 || factory_pending_ ? GK_PROTO_INFO_CALIB_STORED : 0));
}

std::size_t SimGlove::encode_device_info(std::uint16_t token, std::span<std::uint8_t> out) const {
  gk_proto_packet p{};
  p.type = GK_PROTO_PKT_DEVICE_INFO;
  p.body.device_info = sim_.device_info(token, static_cast<std::uint8_t>(mode_), info_flags());
  return encode(p, out);
}

std::size_t SimGlove::encode_next_frame(SideFrame &frame, std::span<std::uint8_t> out) {
  sim_.next_frame(frame);
  std::size_t n = 0;
  gk_proto_result r = GK_PROTO_OK;
  if (mode_ == GK_PROTO_MODE_COMPACT) {
    gk_proto_compact_samples c{};
    c.seq = frame.raw.seq;
    c.t_us = frame.raw.t_us;
    c.flags = frame.raw.flags;
    c.unit_count = frame.raw.unit_count;
    for (std::size_t s = 0; s < skeleton::kSegmentCount; ++s) {
      Eigen::Quaterniond q = frame.units[s].q_world_from_imu;
      if (q.w() < 0.0) q.coeffs() = -q.coeffs();
      c.units[s].q_nav_from_imu_q14[0] = gk_proto_q14_from_double(q.w());
      c.units[s].q_nav_from_imu_q14[1] = gk_proto_q14_from_double(q.x());
      c.units[s].q_nav_from_imu_q14[2] = gk_proto_q14_from_double(q.y());
      c.units[s].q_nav_from_imu_q14[3] = gk_proto_q14_from_double(q.z());
      c.units[s].status = static_cast<std::uint8_t>(
          frame.raw.units[s].status & (GK_PROTO_UNIT_MISSING | GK_PROTO_UNIT_MAG_MISSING));
    }
    r = gk_proto_encode_compact_samples(out.data(), out.size(), &n, &c);
  } else {
    r = gk_proto_encode_raw_samples(out.data(), out.size(), &n, &frame.raw);
  }
  if (r != GK_PROTO_OK) {
    throw std::logic_error(
        fmt::format("sim: encoding a sample frame failed: {}", gk_proto_result_string(r)));
  }
  return n;
}

std::size_t SimGlove::ack(std::uint16_t token, std::uint8_t command, std::span<std::uint8_t> out) {
  gk_proto_packet p{};
  p.type = GK_PROTO_PKT_ACK;
  p.body.ack.token = token;
  p.body.ack.command = command;
  return encode(p, out);
}

std::size_t SimGlove::nack(std::uint16_t token, std::uint8_t command, gk_proto_nack_reason reason,
                           std::span<std::uint8_t> out) {
  ++nacks_;
  gk_proto_packet p{};
  p.type = GK_PROTO_PKT_NACK;
  p.body.nack.token = token;
  p.body.nack.command = command;
  p.body.nack.reason = static_cast<std::uint8_t>(reason);
  return encode(p, out);
}

std::size_t SimGlove::handle(const gk_proto_packet &packet, std::uint64_t device_now_us,
                             std::span<std::uint8_t> out) {
  const auto type = static_cast<std::uint8_t>(packet.type);
  switch (packet.type) {
    case GK_PROTO_PKT_CMD_GET_INFO:
      ++commands_;
      return encode_device_info(packet.body.cmd.token, out);
    case GK_PROTO_PKT_CMD_START:
      ++commands_;
      if (!streaming_) {
        // Frames resume at the device's present time; nothing is sent for the pause.
        sim_.skip_to_device_us(device_now_us);
        streaming_ = true;
      }
      return ack(packet.body.cmd.token, type, out);
    case GK_PROTO_PKT_CMD_STOP:
      ++commands_;
      streaming_ = false;
      return ack(packet.body.cmd.token, type, out);
    case GK_PROTO_PKT_CMD_SET_RATE: {
      ++commands_;
      const std::uint16_t rate = packet.body.set_rate.rate_hz;
      if (streaming_) return nack(packet.body.set_rate.token, type, GK_PROTO_NACK_WRONG_STATE, out);
      if (rate < kMinRateHz || rate > kMaxRateHz) {
        return nack(packet.body.set_rate.token, type, GK_PROTO_NACK_BAD_ARGUMENT, out);
      }
      sim_.set_rate_hz(rate);
      return ack(packet.body.set_rate.token, type, out);
    }
    case GK_PROTO_PKT_CMD_SET_MODE: {
      ++commands_;
      const std::uint8_t mode = packet.body.set_mode.mode;
      if (mode != GK_PROTO_MODE_RAW && mode != GK_PROTO_MODE_COMPACT) {
        return nack(packet.body.set_mode.token, type, GK_PROTO_NACK_BAD_ARGUMENT, out);
      }
      mode_ = static_cast<gk_proto_mode>(mode);
      return ack(packet.body.set_mode.token, type, out);
    }
    case GK_PROTO_PKT_CMD_TIME_SYNC: {
      ++commands_;
      gk_proto_packet p{};
      p.type = GK_PROTO_PKT_TIME_SYNC_REPLY;
      p.body.time_sync_reply.token = packet.body.time_sync.token;
      p.body.time_sync_reply.host_t_ns = packet.body.time_sync.host_t_ns;
      p.body.time_sync_reply.device_rx_t_us = device_now_us;
      p.body.time_sync_reply.device_tx_t_us = device_now_us + 15;  // the firmware's turnaround
      return encode(p, out);
    }
    case GK_PROTO_PKT_CMD_READ_CALIB: {
      ++commands_;
      const gk_proto_cmd_read_calib &c = packet.body.read_calib;
      if (c.length == 0 || c.length > GK_PROTO_CALIB_CHUNK_MAX) {
        return nack(c.token, type, GK_PROTO_NACK_MALFORMED, out);
      }
      if (std::uint64_t{c.offset} + c.length > kCalibCapacityBytes) {
        return nack(c.token, type, GK_PROTO_NACK_OUT_OF_RANGE, out);
      }
      make_factory_blob();
      gk_proto_packet p{};
      p.type = GK_PROTO_PKT_CALIB_DATA;
      gk_proto_calib_data &d = p.body.calib_data;
      d.token = c.token;
      d.offset = c.offset;
      d.total_length = calib_length_;
      d.length = static_cast<std::uint16_t>(
          c.offset >= calib_length_ ? 0
                                    : std::min<std::uint32_t>(c.length, calib_length_ - c.offset));
      std::memcpy(d.data, calib_.data() + c.offset, d.length);
      return encode(p, out);
    }
    case GK_PROTO_PKT_CMD_WRITE_CALIB: {
      ++commands_;
      const gk_proto_cmd_write_calib &c = packet.body.write_calib;
      if (c.length > GK_PROTO_CALIB_CHUNK_MAX)
        return nack(c.token, type, GK_PROTO_NACK_MALFORMED, out);
      if (std::uint64_t{c.offset} + c.length > kCalibCapacityBytes ||
          c.total_length > kCalibCapacityBytes) {
        return nack(c.token, type, GK_PROTO_NACK_OUT_OF_RANGE, out);
      }
      // The firmware's rules (firmware/app/device.c cmd_write_calib): offset 0 starts a blob,
      // later chunks continue it without a hole, the commit needs every byte.
      if (std::uint64_t{c.offset} + c.length > c.total_length) {
        return nack(c.token, type, GK_PROTO_NACK_BAD_ARGUMENT, out);
      }
      if (c.offset == 0) {
        staging_total_ = c.total_length;
        staging_filled_ = 0;
      } else if (c.total_length != staging_total_ || c.offset > staging_filled_) {
        return nack(c.token, type, GK_PROTO_NACK_BAD_ARGUMENT, out);
      }
      std::memcpy(staging_.data() + c.offset, c.data, c.length);
      staging_filled_ = std::max<std::uint32_t>(staging_filled_, c.offset + c.length);
      if ((c.flags & GK_PROTO_CALIB_COMMIT) == 0) return ack(c.token, type, out);
      if (staging_filled_ != staging_total_) {
        return nack(c.token, type, GK_PROTO_NACK_CALIB_INVALID, out);
      }
      calib_ = staging_;
      calib_length_ = staging_total_;
      factory_pending_ = false;  // replaced (the production line's write, or the user's)
      return ack(c.token, type, out);
    }
    case GK_PROTO_PKT_CMD_CALIB_CUE: {
      ++commands_;
      const std::uint8_t cue = packet.body.calib_cue.cue;
      if (cue > GK_PROTO_CUE_LAST) {
        return nack(packet.body.calib_cue.token, type, GK_PROTO_NACK_BAD_ARGUMENT, out);
      }
      // The simulated wearer does what the step asks from now on (a real glove shows it).
      if (sim_.config().wearer_follows_cues) {
        sim_.cue(static_cast<WearerTask>(cue), sim_.true_time_at(device_now_us));
      }
      return ack(packet.body.calib_cue.token, type, out);
    }
    case GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER:
      ++commands_;
      if (packet.body.reboot.magic != GK_PROTO_BOOTLOADER_MAGIC) {
        return nack(packet.body.reboot.token, type, GK_PROTO_NACK_BAD_ARGUMENT, out);
      }
      return nack(packet.body.reboot.token, type, GK_PROTO_NACK_UNSUPPORTED, out);
    case GK_PROTO_PKT_UNKNOWN:
      // A valid frame of a command type (or version) this device does not know: refused by token.
      if (packet.body.unknown.has_token) {
        ++commands_;
        return nack(packet.body.unknown.token, packet.body.unknown.type,
                    GK_PROTO_NACK_UNKNOWN_COMMAND, out);
      }
      return 0;
    default:
      return 0;  // device-to-host packet types: not for a device
  }
}

// ---------------------------------------------------------------------------------------------
// SimStream

SimLockstep::SimLockstep(std::size_t gloves) : made_(gloves, 0), taking_part_(gloves, true) {}

bool SimLockstep::wait_turn(std::size_t g, std::uint64_t k,
                            std::chrono::steady_clock::time_point deadline) {
  std::unique_lock lock(mutex_);
  const auto ready = [&] {
    for (std::size_t h = 0; h < made_.size(); ++h) {
      if (h != g && taking_part_[h] && made_[h] < k) return false;
    }
    return true;
  };
  return changed_.wait_until(lock, deadline, ready);
}

void SimLockstep::made(std::size_t g, std::uint64_t count) {
  {
    std::lock_guard lock(mutex_);
    made_[g] = count;
  }
  changed_.notify_all();
}

void SimLockstep::set_taking_part(std::size_t g, bool taking_part) {
  {
    std::lock_guard lock(mutex_);
    taking_part_[g] = taking_part;
  }
  changed_.notify_all();
}

SimStream::SimStream(const SimConfig &config, Side side) : SimStream(config, side, nullptr, 0) {}

SimStream::SimStream(const SimConfig &config, Side side, std::shared_ptr<SimLockstep> lockstep,
                     std::size_t index)
    : side_(side),
      realtime_(config.realtime),
      max_frames_(config.max_frames),
      lockstep_(std::move(lockstep)),
      lockstep_index_(index),
      description_(describe_config(config, side)),
      on_frame_(config.on_frame),
      glove_(config, side),
      frame_(std::make_unique<SideFrame>()),
      decoder_(std::make_unique<gk_proto_decoder>()) {
  gk_proto_decoder_init(decoder_.get());
  pending_.reserve(kPendingCapacity);
  // A real glove's flash holds its factory calibration before the link comes up: made here, not
  // when the engine first asks for it, so that the cost (about 0.2 s per glove, ten times that
  // under the sanitizers) is not spent inside a command exchange or between two frames. Before
  // the open time: the frames are due from the link's coming up, not from the flash's making.
  glove_.calibration_blob();
  open_time_ = Clock::now();
  open_device_us_ = glove_.sim().next_frame_device_us();
  // The firmware announces itself when the link comes up.
  std::array<std::uint8_t, kMaxFrameBytes> hello{};
  const std::size_t n = glove_.encode_device_info(0, hello);
  append(std::span<const std::uint8_t>(hello.data(), n));
}

std::uint64_t SimStream::device_now_us(Clock::time_point now) const {
  if (!realtime_) return glove_.sim().next_frame_device_us();
  const double elapsed_us = std::chrono::duration<double, std::micro>(now - open_time_).count() *
                            (1.0 + glove_.sim().clock_drift_ppm() * 1e-6);
  return open_device_us_ + static_cast<std::uint64_t>(std::max(0.0, elapsed_us));
}

SimStream::Clock::time_point SimStream::host_time_of(std::uint64_t device_us) const {
  const double rel_us = static_cast<double>(device_us - open_device_us_) /
                        (1.0 + glove_.sim().clock_drift_ppm() * 1e-6);
  return open_time_ + std::chrono::duration_cast<Clock::duration>(
                          std::chrono::duration<double, std::micro>(rel_us));
}

void SimStream::append(std::span<const std::uint8_t> bytes) {
  if (pending_pos_ == pending_.size()) {
    pending_.clear();
    pending_pos_ = 0;
  }
  if (pending_.size() + bytes.size() > kPendingCapacity) {
    // The host sends commands but never reads: a real controller's transmit queue overflows too.
    if (replies_dropped_++ == 0) {
      util::log_warning("{}: host commands but does not read; dropping device bytes", description_);
    }
    return;
  }
  pending_.insert(pending_.end(), bytes.begin(), bytes.end());
}

IoResult SimStream::read(std::span<std::uint8_t> buffer, std::chrono::nanoseconds timeout) {
  std::unique_lock lock(mutex_);
  const Clock::time_point deadline = Clock::now() + timeout;
  for (;;) {
    if (closed_) return {IoStatus::Closed, 0};
    if (pending_pos_ < pending_.size()) {
      const std::size_t n = std::min(buffer.size(), pending_.size() - pending_pos_);
      std::memcpy(buffer.data(), pending_.data() + pending_pos_, n);
      pending_pos_ += n;
      return {IoStatus::Ok, n};
    }
    const Clock::time_point now = Clock::now();
    if (max_frames_ != 0 && frames_sent_ >= max_frames_) {
      if (lockstep_) lockstep_->set_taking_part(lockstep_index_, false);
      return {IoStatus::EndOfStream, 0};
    }
    if (glove_.streaming() && lockstep_) {
      // Not under our lock: commands written meanwhile (CMD_STOP) must not wait for the turn.
      lock.unlock();
      const bool turn = lockstep_->wait_turn(lockstep_index_, frames_sent_, deadline);
      lock.lock();
      if (!turn) return {IoStatus::Timeout, 0};
      if (closed_ || !glove_.streaming()) continue;
    }
    if (glove_.streaming()) {
      const Clock::time_point due =
          realtime_ ? host_time_of(glove_.sim().next_frame_device_us()) : now;
      if (due <= now) {
        std::array<std::uint8_t, kMaxFrameBytes> bytes;
        const std::size_t n = glove_.encode_next_frame(*frame_, bytes);
        append(std::span<const std::uint8_t>(bytes.data(), n));
        ++frames_sent_;
        if (lockstep_) lockstep_->made(lockstep_index_, frames_sent_);
        if (on_frame_) {
          // frame_ is written only here, on the reading thread; writers may run meanwhile.
          lock.unlock();
          on_frame_(*frame_);
          lock.lock();
        }
        continue;
      }
      if (now >= deadline) return {IoStatus::Timeout, 0};
      cv_.wait_until(lock, std::min(due, deadline));
      continue;
    }
    if (now >= deadline) return {IoStatus::Timeout, 0};
    cv_.wait_until(lock, deadline);
  }
}

IoResult SimStream::write(std::span<const std::uint8_t> bytes) {
  std::lock_guard lock(mutex_);
  if (closed_) return {IoStatus::Closed, 0};
  const std::uint8_t *data = bytes.data();
  std::size_t len = bytes.size();
  gk_proto_packet packet;
  std::array<std::uint8_t, kMaxFrameBytes> reply;
  while (gk_proto_decoder_next(decoder_.get(), &data, &len, &packet)) {
    const std::size_t n = glove_.handle(packet, device_now_us(Clock::now()), reply);
    if (n > 0) append(std::span<const std::uint8_t>(reply.data(), n));
  }
  // A stopped glove holds nobody back; a started one (again) takes part from its own count.
  if (lockstep_) lockstep_->set_taking_part(lockstep_index_, glove_.streaming() || !started_once_);
  if (glove_.streaming()) started_once_ = true;
  cv_.notify_all();
  return {IoStatus::Ok, bytes.size()};
}

void SimStream::close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  cv_.notify_all();
  if (lockstep_) lockstep_->set_taking_part(lockstep_index_, false);
}

std::string SimStream::describe() const { return description_; }

std::uint64_t SimStream::frames_sent() const {
  std::lock_guard lock(mutex_);
  return frames_sent_;
}

WearerTask SimStream::wearer_task() const {
  std::lock_guard lock(mutex_);
  return glove_.sim().wearer().task();
}

gk_proto_decoder_stats SimStream::command_decoder_stats() const {
  std::lock_guard lock(mutex_);
  return decoder_->stats;
}

std::vector<std::unique_ptr<SimStream>> make_sim_streams(const SimConfig &config) {
  if (auto e = validate(config)) throw std::invalid_argument(*e);
  std::vector<std::unique_ptr<SimStream>> streams;
  std::shared_ptr<SimLockstep> lockstep;
  if (!config.realtime && config.sides == SideSelection::Both) {
    lockstep = std::make_shared<SimLockstep>(2);
  }
  if (config.sides != SideSelection::Right) {
    streams.push_back(std::make_unique<SimStream>(config, Side::Left, lockstep, 0));
  }
  if (config.sides != SideSelection::Left) {
    streams.push_back(std::make_unique<SimStream>(config, Side::Right, lockstep, streams.size()));
  }
  return streams;
}

namespace {

template <typename T>
T parse_number(std::string_view key, std::string_view value) {
  T out{};
  const char *end = value.data() + value.size();
  const auto [ptr, ec] = std::from_chars(value.data(), end, out);
  if (ec != std::errc() || ptr != end || value.empty()) {
    throw std::invalid_argument(
        fmt::format("sim URI: '{}' is not a valid number for '{}'", value, key));
  }
  return out;
}

bool parse_flag(std::string_view key, std::string_view value) {
  if (value == "1" || value == "true" || value == "on") return true;
  if (value == "0" || value == "false" || value == "off") return false;
  throw std::invalid_argument(fmt::format("sim URI: '{}' must be 0 or 1, got '{}'", key, value));
}

}  // namespace

SimConfig parse_sim_uri(std::string_view uri) {
  constexpr std::string_view kScheme = "sim://";
  if (uri.substr(0, kScheme.size()) != kScheme) {
    throw std::invalid_argument(fmt::format("sim URI must start with 'sim://', got '{}'", uri));
  }
  std::string_view rest = uri.substr(kScheme.size());
  if (!rest.empty() && rest.front() == '/') rest.remove_prefix(1);
  if (!rest.empty() && rest.front() != '?') {
    throw std::invalid_argument(
        fmt::format("sim URI: unexpected path '{}' (use sim://?key=value)", rest));
  }
  if (!rest.empty()) rest.remove_prefix(1);
  SimConfig c;
  bool gyro_offset_given = false;
  while (!rest.empty()) {
    const std::size_t amp = rest.find('&');
    const std::string_view item = rest.substr(0, amp);
    rest = amp == std::string_view::npos ? std::string_view{} : rest.substr(amp + 1);
    if (item.empty()) continue;
    const std::size_t eq = item.find('=');
    if (eq == std::string_view::npos) {
      throw std::invalid_argument(fmt::format("sim URI: '{}' is not key=value", item));
    }
    const std::string_view key = item.substr(0, eq);
    const std::string_view value = item.substr(eq + 1);
    if (key == "seed") {
      c.seed = parse_number<std::uint64_t>(key, value);
    } else if (key == "motion") {
      const auto kind = motion_from_name(value);
      if (!kind) {
        std::string names;
        for (std::string_view n : motion_names())
          names += fmt::format("{}{}", names.empty() ? "" : ", ", n);
        throw std::invalid_argument(
            fmt::format("sim URI: unknown motion '{}' (one of {})", value, names));
      }
      c.motion = *kind;
    } else if (key == "rate") {
      const auto rate = parse_number<unsigned>(key, value);
      if (rate < kMinRateHz || rate > kMaxRateHz) {
        throw std::invalid_argument(
            fmt::format("sim URI: rate must be {}..{} Hz, got {}", kMinRateHz, kMaxRateHz, value));
      }
      c.rate_hz = static_cast<std::uint16_t>(rate);
    } else if (key == "side") {
      if (value == "left") {
        c.sides = SideSelection::Left;
      } else if (value == "right") {
        c.sides = SideSelection::Right;
      } else if (value == "both") {
        c.sides = SideSelection::Both;
      } else {
        throw std::invalid_argument(
            fmt::format("sim URI: side must be left, right or both, got '{}'", value));
      }
    } else if (key == "realtime") {
      c.realtime = parse_flag(key, value);
    } else if (key == "autostart") {
      c.autostart = parse_flag(key, value);
    } else if (key == "mode") {
      if (value == "raw") {
        c.mode = GK_PROTO_MODE_RAW;
      } else if (value == "compact") {
        c.mode = GK_PROTO_MODE_COMPACT;
      } else {
        throw std::invalid_argument(
            fmt::format("sim URI: mode must be raw or compact, got '{}'", value));
      }
    } else if (key == "errors") {
      c.imu.sensor_errors = c.imu.mounting_errors = parse_flag(key, value);
    } else if (key == "gyro_offset") {
      // Half-width of each unit's seeded gyro zero-rate offset per axis, deg/s (sim/imu.hpp).
      c.imu.error_sizes.gyro_bias_dps = parse_number<double>(key, value);
      gyro_offset_given = true;
      if (!(c.imu.error_sizes.gyro_bias_dps >= 0.0 && c.imu.error_sizes.gyro_bias_dps <= 50.0)) {
        throw std::invalid_argument(
            fmt::format("sim URI: gyro_offset must be 0..50 deg/s, got {}", value));
      }
    } else if (key == "noise") {
      c.imu.noise_enabled = parse_flag(key, value);
    } else if (key == "magnet") {
      c.environment.magnet.enabled = parse_flag(key, value);
    } else if (key == "wearer") {
      c.wearer_follows_cues = parse_flag(key, value);
    } else if (key == "factory") {
      c.factory_calibration = parse_flag(key, value);
    } else if (key == "frames") {
      c.max_frames = parse_number<std::uint64_t>(key, value);
    } else if (key == "duration") {
      c.motion_duration_s = parse_number<double>(key, value);
    } else if (key == "heading") {
      c.environment.heading_deg = parse_number<double>(key, value);
    } else if (key == "missing") {
      // Comma-separated segment names: those units do not answer.
      std::string_view names = value;
      while (!names.empty()) {
        const std::size_t comma = names.find(',');
        const std::string_view name = names.substr(0, comma);
        names = comma == std::string_view::npos ? std::string_view{} : names.substr(comma + 1);
        const auto seg = skeleton::segment_from_name(name);
        if (!seg) {
          throw std::invalid_argument(fmt::format(
              "sim URI: missing: '{}' is not a segment name (upper_arm .. little_distal)", name));
        }
        c.missing_units_mask |= 1u << static_cast<unsigned>(*seg);
      }
    } else {
      throw std::invalid_argument(
          fmt::format("sim URI: unknown key '{}' (known: seed, motion, rate, side, realtime, "
                      "autostart, mode, errors, gyro_offset, "
                      "noise, magnet, duration, heading, missing, frames, factory, wearer)",
                      key));
    }
  }
  if (gyro_offset_given && !c.imu.sensor_errors) {
    // errors=0&gyro_offset=D: error-free sensors but for the gyro offset (what the engine's
    // online gyro bias leaves, measured alone).
    c.imu.error_sizes = ErrorSizes::only_gyro_offset(c.imu.error_sizes.gyro_bias_dps);
    c.imu.sensor_errors = true;
  }
  if (auto e = validate(c)) throw std::invalid_argument(fmt::format("sim URI: {}", *e));
  return c;
}

}  // namespace gk::sim
