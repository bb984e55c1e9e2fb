// SPDX-License-Identifier: Apache-2.0
#include "device/device.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string_view>
#include <utility>

#include "device/device_copy.hpp"
#include "device/link_detail.hpp"
#include "device/recorded_calibration.hpp"
#include "device/stored_calibration.hpp"
#include "device/streams.hpp"
#include "fusion/status.hpp"
#include "protocol/gk_calib_blob.h"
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
  if (streams.empty()) {
    util::raise(util::Errc::invalid_argument, "a device needs at least one stream");
  }
  std::unique_ptr<Device> device(new Device(config));
  for (std::size_t i = 0; i < streams.size(); ++i) {
    if (!streams[i]) util::raise(util::Errc::invalid_argument, "stream {} is null", i);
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
        util::raise(util::Errc::protocol, "{}: two gloves both say they are the {} side", what,
                    device->links_[i]->side() == GK_SIDE_LEFT ? "left" : "right");
      }
    }
    device->poses_.set_present(device->links_[i]->side(), true);
  }
  // Each glove's stored calibration (docs/calibration.md "Where the calibration is kept").
  const store::CalibrationStore::OpenResult opened = store::CalibrationStore::from_environment();
  std::lock_guard lock(device->runs_.mutex());  // for the rules; nobody else has it yet
  device->keeper_.open(opened, load);
  return device;
}

namespace {
// The callbacks the thread is running, innermost first: a callback that pushes to another
// feed:// device runs that device's callbacks inside its own, and both wait for it to return.
struct CallbackScope;
thread_local const CallbackScope *t_callback_scope = nullptr;

struct CallbackScope {
  explicit CallbackScope(const Device *d) : device(d), outer(t_callback_scope) {
    t_callback_scope = this;
  }
  ~CallbackScope() { t_callback_scope = outer; }
  CallbackScope(const CallbackScope &) = delete;
  CallbackScope &operator=(const CallbackScope &) = delete;

  const Device *device;
  const CallbackScope *outer;
};
}  // namespace

bool Device::in_callback() const noexcept {
  for (const CallbackScope *s = t_callback_scope; s != nullptr; s = s->outer) {
    if (s->device == this) return true;
  }
  return false;
}

void Device::refuse_in_callback(const char *what) const {
  if (in_callback()) {
    util::raise(util::Errc::bad_state,
                "{} from a callback of this device: it would wait for the running callback; "
                "call it from another thread (docs/threading.md)",
                what);
  }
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
  if (started_) util::raise(util::Errc::bad_state, "the device is already started");
  for (auto &link : links_) link->start();
  started_ = true;
}

void Device::stop() {
  refuse_in_callback("stop");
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

void Device::set_frame_listener(FrameListener listener) {
  refuse_in_callback("setting the frame callback");
  std::lock_guard lock(callback_mutex_);  // waits for a running callback to return
  frame_listener_ = std::move(listener);
}

void Device::set_link_callback(gk_link_callback callback, void *payload) {
  refuse_in_callback("setting the link callback");
  std::lock_guard lock(callback_mutex_);  // waits for a running callback to return
  link_callback_ = callback;
  link_callback_payload_ = payload;
}

void Device::link_state_changed(gk_side side, gk_link_state state, const std::string &message) {
  std::lock_guard lock(callback_mutex_);
  const CallbackScope scope(this);
  if (link_callback_ != nullptr)
    link_callback_(handle_, side, state, message.c_str(), link_callback_payload_);
}

void Device::link_frame(const Frame &frame) {
  std::lock_guard lock(callback_mutex_);
  const CallbackScope scope(this);
  if (frame_listener_) frame_listener_(frame);
}

void Device::calibration_start(CalibrationKind kind, const CalibrationOptions &options) {
  runs_.start(kind, options);
}

CalibrationStatus Device::calibration_status(gk_side side) const { return runs_.status(side); }

UnitCalibrationDetail Device::calibration_unit_detail(gk_side side, std::size_t segment) const {
  return runs_.unit_detail(side, segment);
}

bool Device::calibration_finish(CalibrationReport &report) { return runs_.finish(report); }

void Device::calibration_cancel() { runs_.cancel(); }

bool Device::calibration_report(CalibrationReport &out) const { return runs_.report(out); }

CalibrationInfo Device::calibration_info(gk_side side) const {
  CalibrationInfo out;
  out.side = side;
  const Link *l = link(side);
  if (l == nullptr) return out;
  std::lock_guard lock(runs_.mutex());
  keeper_.info(*l, out);
  return out;
}

void Device::calibration_save(const std::optional<std::string> &directory) {
  std::lock_guard lock(runs_.mutex());
  runs_.require_no_run_locked("save");
  keeper_.save(directory);
}

void Device::calibration_load(const std::optional<std::string> &directory) {
  std::lock_guard lock(runs_.mutex());
  runs_.require_no_run_locked("load");
  keeper_.load(directory);
}

void Device::calibration_reset(const std::optional<std::string> &directory) {
  std::lock_guard lock(runs_.mutex());
  runs_.require_no_run_locked("reset");
  keeper_.reset(directory);
}

void Device::set_pose_listener(PoseListener listener) {
  refuse_in_callback("setting the pose callback");
  std::lock_guard lock(callback_mutex_);
  pose_listener_ = std::move(listener);
}

void Device::link_pose(const HandPose &pose) {
  std::lock_guard lock(callback_mutex_);
  const CallbackScope scope(this);
  if (pose_listener_) pose_listener_(pose);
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
  if (is_feed()) {
    util::raise(util::Errc::bad_state, "a feed:// device has no byte stream to record");
  }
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
