#include "device/device.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string_view>

#include "device/device_copy.hpp"
#include "device/link_detail.hpp"
#include "device/recorded_calibration.hpp"
#include "device/stored_calibration.hpp"
#include "device/streams.hpp"
#include "fusion/status.hpp"
#include "store/gk_calib_blob.h"
#include "util/error.hpp"
#include "util/log.hpp"
#include "util/version.hpp"

namespace gk::device {
using namespace detail;  // device/link_detail.hpp

namespace {}  // namespace

std::unique_ptr<Device> Device::open(const std::string &uri, const EngineConfig &config) {
  // No transport and no stored calibration: what is pushed is all there is (device/feed.cpp).
  if (is_feed_uri(uri)) return open_feed(uri, config);
  const bool load = loads_stored_calibration(uri);
  const gk_proto_mode mode = requested_mode(uri);
  std::vector<std::unique_ptr<transport::ByteStream>> streams = open_streams(uri);
  std::vector<StreamOpener> reopen;
  // Each transport says how it comes back (ByteStream::reopener()): serial:// and hid:// do,
  // a recording and the simulator do not.
  for (const auto &stream : streams) reopen.push_back(stream->reopener());
  std::unique_ptr<Device> device =
      from_streams(std::move(streams), std::move(reopen), load, mode, config);
  // A recording's own calibration, or the one asked for instead (device/replay_calibration.cpp).
  if (is_replay_uri(uri)) device->use_replay_calibration(uri);
  return device;
}

std::unique_ptr<Device> Device::from_streams(
    std::vector<std::unique_ptr<transport::ByteStream>> streams, std::vector<StreamOpener> reopen,
    bool load, gk_proto_mode mode, const EngineConfig &config) {
  if (streams.empty()) util::raise(GK_ERROR_INVALID_ARGUMENT, "a device needs at least one stream");
  std::unique_ptr<Device> device(new Device(config));
  for (std::size_t i = 0; i < streams.size(); ++i) {
    if (!streams[i]) util::raise(GK_ERROR_INVALID_ARGUMENT, "stream {} is null", i);
    device->links_.push_back(std::make_unique<Link>(
        static_cast<LinkEvents &>(*device), device->poses_, device->links_.size(),
        std::move(streams[i]), i < reopen.size() ? reopen[i] : StreamOpener{}, config));
  }
  const std::string what = device->links_.front()->describe();
  for (auto &link : device->links_) link->handshake();
  // Compact mode when asked for (after the hello, before anything else is asked); a glove that
  // says it is in another mode than asked (left so by an earlier session) is set back.
  for (auto &link : device->links_) {
    if (link->answers_commands() &&
        (mode != GK_PROTO_MODE_RAW || link->info().mode != GK_PROTO_MODE_RAW)) {
      link->set_mode(mode);
    }
  }
  for (std::size_t i = 0; i < device->links_.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (device->links_[i]->side() == device->links_[j]->side()) {
        util::raise(GK_ERROR_PROTOCOL, "{}: two gloves both say they are the {} side", what,
                    device->links_[i]->side() == GK_SIDE_LEFT ? "left" : "right");
      }
    }
    device->poses_.set_present(device->links_[i]->side(), true);
  }
  // Each glove's stored calibration (docs/calibration.md "Where the calibration is kept").
  const store::CalibrationStore::OpenResult opened = store::CalibrationStore::from_environment();
  std::lock_guard lock(device->calibration_mutex_);  // for the rules; nobody else has it yet
  device->keeper_.open(opened, load);
  return device;
}

Device::~Device() {
  {
    // No link callback from gk_device_close(): its handle is being destroyed.
    std::lock_guard lock(callback_mutex_);
    link_callback_ = nullptr;
  }
  stop();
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

void Device::set_link_callback(gk_link_callback callback, void *payload) {
  std::lock_guard lock(callback_mutex_);  // waits for a running callback to return
  link_callback_ = callback;
  link_callback_payload_ = payload;
}

void Device::link_state_changed(gk_side side, gk_link_state state, const std::string &message) {
  std::lock_guard lock(callback_mutex_);
  if (link_callback_ != nullptr)
    link_callback_(handle_, side, state, message.c_str(), link_callback_payload_);
}

void Device::link_frame(const gk_frame &frame) {
  std::lock_guard lock(callback_mutex_);
  if (callback_ != nullptr) callback_(handle_, &frame, callback_payload_);
}

void Device::calibration_start(gk_calibration_kind kind, std::uint32_t flags) {
  std::lock_guard lock(calibration_mutex_);
  if (sensor_run_ != GK_CALIBRATION_NONE || poses_.calibration_running()) {
    util::raise(GK_ERROR_BAD_STATE, "a calibration is already running (finish or cancel it)");
  }
  if ((flags & GK_CALIBRATION_FLAG_FACTORY) != 0 && kind != GK_CALIBRATION_SENSORS) {
    util::raise(GK_ERROR_INVALID_ARGUMENT,
                "GK_CALIBRATION_FLAG_FACTORY applies to GK_CALIBRATION_SENSORS only");
  }
  if (kind == GK_CALIBRATION_POSE) {
    poses_.calibration_start((flags & GK_CALIBRATION_FLAG_AUTO_FINISH) != 0);
    return;
  }
  if ((flags & GK_CALIBRATION_FLAG_AUTO_FINISH) != 0) {
    util::raise(GK_ERROR_INVALID_ARGUMENT,
                "GK_CALIBRATION_FLAG_AUTO_FINISH applies to GK_CALIBRATION_POSE only");
  }
  const bool factory = (flags & GK_CALIBRATION_FLAG_FACTORY) != 0;
  if (factory) {
    for (const auto &link : links_) {
      if (link->answers_commands()) continue;
      util::raise(GK_ERROR_BAD_STATE,
                  "{}: a factory calibration is written into the glove's flash, and this glove "
                  "takes no commands (a recording)",
                  link->describe());
    }
  }
  if (is_feed()) {
    util::raise(GK_ERROR_BAD_STATE,
                "a feed:// device takes calibrated samples: sensor calibration is for gloves");
  }
  for (const auto &link : links_) {
    if (!link->compact()) continue;
    util::raise(GK_ERROR_BAD_STATE,
                "{}: the {} glove streams compact frames (mode=compact: orientations fused on the "
                "glove), which carry no raw samples; {} calibration needs them: open the glove "
                "without mode=compact (docs/transports.md, \"Compact mode\")",
                link->describe(), side_name(link->side()),
                kind == GK_CALIBRATION_SENSORS ? "sensor" : "gyro-bias");
  }
  factory_run_ = factory;
  for (auto &link : links_) {
    link->calibrator().start(kind, link->info().sample_rate_hz);
    link->set_sensor_cue(kind == GK_CALIBRATION_SENSORS ? GK_PROTO_CUE_SENSOR_SWEEP
                                                        : GK_PROTO_CUE_KEEP_STILL);
  }
  sensor_run_ = kind;
  util::log_info("{} calibration started", factory                          ? "factory sensor"
                                           : kind == GK_CALIBRATION_SENSORS ? "sensor"
                                                                            : "gyro bias");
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

void Device::calibration_unit_detail(gk_side side, std::size_t segment,
                                     gk_calibration_unit_detail &out) const {
  const std::uint32_t size = out.struct_size;
  out = gk_calibration_unit_detail{};
  out.struct_size = size;
  out.side = side;
  out.segment = static_cast<gk_segment>(segment);
  const Link *l = link(side);
  if (l == nullptr) return;
  l->calibrator().unit_detail(segment, out);
  if (poses_.calibration_running()) {
    // The holds are whole-side events: the unit's live figures are its side's.
    gk_calibration_status st{};
    st.struct_size = sizeof st;
    poses_.calibration_status(side, st);
    out.kind = GK_CALIBRATION_POSE;
    out.progress = st.units[segment].progress;
    out.done = st.units[segment].done;
    out.samples = static_cast<std::uint32_t>(st.frames);
  }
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
    const std::string now_utc = store::utc_iso8601(std::chrono::system_clock::now());
    for (std::size_t i = 0; i < links_.size(); ++i) {
      links_[i]->apply_calibration(outcomes[i].next, outcomes[i].accepted,
                                   sensor_run_ == GK_CALIBRATION_SENSORS);
      links_[i]->calibrator().cancel();
      links_[i]->set_sensor_cue(GK_PROTO_CUE_NONE);
      CalibrationKeeper::StoredSide &st = keeper_.side(links_[i]->side());
      st.source = GK_CALIBRATION_SOURCE_SESSION;
      st.created_utc = now_utc;
      st.unsaved = true;
      if (sensor_run_ == GK_CALIBRATION_SENSORS) {
        // The fits' quality figures, kept with the calibration in the stored file.
        for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
          if (!outcomes[i].accepted[u]) continue;
          gk_calibration_unit_detail d{};
          d.struct_size = sizeof d;
          links_[i]->calibrator().unit_detail(u, d);
          store::UnitQuality q;
          q.accel_residual_rms_fraction = static_cast<double>(d.accel_residual);
          q.mag_residual_rms_fraction = static_cast<double>(d.mag_residual);
          q.accel_coverage_fraction =
              std::clamp(static_cast<double>(d.result_accel_coverage), 0.0, 1.0);
          q.mag_coverage_fraction =
              std::clamp(static_cast<double>(d.result_mag_coverage), 0.0, 1.0);
          q.accepted = true;
          st.quality[u] = q;
        }
      }
    }
    report.ok = 1;
    sensor_run_ = GK_CALIBRATION_NONE;
    keeper_.publish_sources();
    util::log_info("calibration applied");
    if (factory_run_) {
      // The production line's step: the result goes into each glove's flash only, marked as
      // the glove's factory calibration (docs/sensor-calibration.md "Factory calibration").
      factory_run_ = false;
      std::string errors;
      for (auto &link : links_) {
        CalibrationKeeper::StoredSide &st = keeper_.side(link->side());
        std::string why;
        if (write_device_copy(*link, keeper_.factory_record(*link), why)) {
          st.source = GK_CALIBRATION_SOURCE_DEVICE_FACTORY;
          st.created_utc = now_utc;
          st.unsaved = false;
          st.device_copy = true;
          util::log_info("{}: {} glove factory calibration written into its flash",
                         link->describe(), side_name(link->side()));
        } else {
          append_line(errors, why);
        }
      }
      sensor_report_ = report;
      have_sensor_report_ = true;
      sensor_report_seq_ = next_report_sequence();
      if (!errors.empty()) {
        util::raise(GK_ERROR_IO,
                    "the factory calibration is applied for this session only, a glove did not "
                    "store it: {}",
                    errors);
      }
      return true;
    }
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
  for (auto &link : links_) {
    link->calibrator().cancel();
    link->set_sensor_cue(GK_PROTO_CUE_NONE);
  }
  sensor_run_ = GK_CALIBRATION_NONE;
  factory_run_ = false;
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

void Device::require_no_run_locked(const char *what) const {
  if (sensor_run_ != GK_CALIBRATION_NONE || poses_.calibration_running()) {
    util::raise(GK_ERROR_BAD_STATE,
                "cannot {} the calibration while a calibration run is going (finish or cancel it)",
                what);
  }
}

void Device::calibration_info(gk_side side, gk_calibration_info &out) const {
  const std::uint32_t size = out.struct_size;
  out = gk_calibration_info{};
  out.struct_size = size;
  out.side = side;
  const Link *l = link(side);
  if (l == nullptr) return;
  std::lock_guard lock(calibration_mutex_);
  keeper_.info(*l, out);
}

void Device::calibration_save(const std::optional<std::string> &directory) {
  std::lock_guard lock(calibration_mutex_);
  require_no_run_locked("save");
  keeper_.save(directory);
}

void Device::calibration_load(const std::optional<std::string> &directory) {
  std::lock_guard lock(calibration_mutex_);
  require_no_run_locked("load");
  keeper_.load(directory);
}

void Device::calibration_reset(const std::optional<std::string> &directory) {
  std::lock_guard lock(calibration_mutex_);
  require_no_run_locked("reset");
  keeper_.reset(directory);
}

void Device::set_pose_callback(gk_pose_callback callback, void *payload) {
  std::lock_guard lock(callback_mutex_);
  pose_callback_ = callback;
  pose_callback_payload_ = payload;
}

void Device::link_pose(const gk_hand_pose &pose) {
  std::lock_guard lock(callback_mutex_);
  if (pose_callback_ != nullptr) pose_callback_(handle_, &pose, pose_callback_payload_);
}

RecordedGlove Device::recorded_glove(const Link &link) const {
  const gk_proto_device_info info = link.info();
  RecordedGlove glove;
  glove.serial = info.serial;
  glove.side = link.side();
  glove.firmware_version = firmware_version_string(info);
  glove.hardware_id = info.hardware_id;
  glove.ranges = link.ranges();
  return glove;
}

CalibrationEntry Device::calibration_entry(const Link &link, std::uint8_t changed,
                                           const std::optional<skeleton::SideCalibration> *pose) {
  CalibrationEntry entry;
  RecordedCalibration &rc = entry.calibration;
  rc.changed = changed;
  link.calibration_in_use(rc.units, rc.calibrated);
  rc.pose = pose != nullptr ? *pose : poses_.calibration(link.side());
  keeper_.stamp(rc, link.side());
  entry.glove = recorded_glove(link);
  entry.link_name = link.describe();
  return entry;
}

void Device::link_calibration_changed(const Link &link, std::uint64_t frame, std::int64_t host_ns,
                                      std::uint8_t changed,
                                      const std::optional<skeleton::SideCalibration> *pose) {
  if (!recorder_.active()) return;
  recorder_.write_calibration(link.index(), frame, host_ns, calibration_entry(link, changed, pose));
}

void Device::record_start(const std::string &path) {
  std::lock_guard control(control_mutex_);
  if (is_feed()) util::raise(GK_ERROR_BAD_STATE, "a feed:// device has no byte stream to record");
  transport::GkrecHeader header;
  header.start_host_ns = util::now_ns();
  for (const auto &l : links_) header.links.push_back({l->describe(), l->hello_frame()});
  recorder_.open(path, header);
}

void Device::record_stop() { recorder_.close(); }

void Device::link_bytes(std::size_t link, std::int64_t host_ns,
                        std::span<const std::uint8_t> bytes) {
  if (!recorder_.active()) return;
  recorder_.write_bytes(link, host_ns, bytes, [&] {
    const Link &l = *links_[link];
    CalibrationEntry entry =
        calibration_entry(l, RecordedCalibration::kSensor | RecordedCalibration::kPose, nullptr);
    entry.calibration.frames_before = l.frames_published();
    return entry;
  });
}

}  // namespace gk::device
