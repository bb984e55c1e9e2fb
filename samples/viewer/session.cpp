// SPDX-License-Identifier: Apache-2.0
#include "viewer/session.hpp"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <thread>

namespace gk::viewer {

namespace {

constexpr gk_side kSides[2] = {GK_SIDE_LEFT, GK_SIDE_RIGHT};

/// A stream whose device time runs further than this ahead of the other glove's is slowed down
/// (Session::on_frame).
constexpr int64_t kLeadUs = 100'000;

std::string failure(gk_result r, const std::string &what) {
  return what + ": " + gk_last_error_message() + " (" + gk_result_string(r) + ")";
}

}  // namespace

void check(gk_result r, const std::string &what) {
  if (r != GK_OK) throw std::runtime_error(failure(r, what));
}

Session::Session() = default;

Session::~Session() { close(); }

void Session::close() {
  if (device_ == nullptr) return;
  // A running re-centre returns once the stream stops (GK_ERROR_DISCONNECTED).
  if (recenter_thread_.joinable()) {
    gk_device_stop(device_);
    recenter_thread_.join();
  }
  if (recording_) gk_device_record_stop(device_);
  recording_ = false;
  // gk_device_close() stops the stream threads: no callback runs after it.
  gk_device_close(device_);
  device_ = nullptr;
  sides_ = {};
  have_report_ = false;
  std::lock_guard lock(mutex_);
  rings_ = {};
  seen_ = {};
  recenter_result_.clear();
}

std::string Session::recenter_start() {
  if (device_ == nullptr) return "re-centre: no device is open";
  if (recentering_.load()) return "re-centre: already running";
  if (recenter_thread_.joinable()) recenter_thread_.join();
  recentering_.store(true);
  gk_device *device = device_;
  recenter_thread_ = std::thread([this, device] {
    float turned_rad = 0.0f;
    const gk_result r = gk_device_recenter(device, 3'000'000'000, &turned_rad);
    char text[64];
    std::snprintf(text, sizeof text, "re-centred: forward turned %+.1f deg",
                  static_cast<double>(turned_rad) * 57.29577951308232);
    std::string message = r == GK_OK ? std::string(text) : failure(r, "re-centre refused");
    {
      std::lock_guard lock(mutex_);
      recenter_result_ = std::move(message);
    }
    recentering_.store(false);
  });
  return "re-centring: face forward, arms hanging, hold still for 1 s";
}

std::string Session::recenter_take_result() {
  std::lock_guard lock(mutex_);
  std::string out;
  out.swap(recenter_result_);
  return out;
}

void Session::open(const std::string &uri, bool auto_calibrate, const std::string &record_path,
                   bool auto_finish) {
  close();
  gk_device *device = nullptr;
  if (gk_result r = gk_device_open(&device, uri.c_str()); r != GK_OK) {
    throw std::runtime_error(failure(r, "cannot open device '" + uri + "'"));
  }
  device_ = device;
  uri_ = uri;
  // What was opened (auto://, the default, resolves to the local service or sim://).
  char opened[GK_URI_CAPACITY] = {};
  uint32_t length = 0;
  if (gk_device_get_uri(device_, opened, sizeof opened, &length) == GK_OK) uri_ = opened;
  if (uri_.rfind("service://", 0) == 0) {
    std::fprintf(stderr, "gk_viewer: using the GloveKit service at %s\n", uri_.c_str());
  }
  bool missing_pose = false;
  for (gk_side s : kSides) {
    SideState &st = sides_[s];
    st.present = gk_device_has_side(device_, s) != 0;
    if (!st.present) continue;
    st.info.struct_size = sizeof st.info;
    check(gk_device_get_glove_info(device_, s, &st.info), "gk_device_get_glove_info");
    st.calibration_info.struct_size = sizeof st.calibration_info;
    check(gk_calibration_get_info(device_, s, &st.calibration_info), "gk_calibration_get_info");
    had_pose_calibration_[s] = st.calibration_info.has_pose != 0;
    missing_pose = missing_pose || st.calibration_info.has_pose == 0;
  }
  try {
    // Before the stream starts, so that the run sees the first frame: sim://'s default motion
    // and the wizard script begin with the holds (docs/calibration.md "Through the C API").
    if (auto_calibrate && missing_pose) {
      const uint32_t flags =
          auto_finish ? static_cast<uint32_t>(GK_CALIBRATION_FLAG_AUTO_FINISH) : 0u;
      check(gk_calibration_start(device_, GK_CALIBRATION_POSE, flags), "gk_calibration_start");
    }
    check(gk_device_set_frame_callback(device_, &Session::on_frame, this),
          "gk_device_set_frame_callback");
    check(gk_device_set_pose_callback(device_, &Session::on_pose, this),
          "gk_device_set_pose_callback");
    if (!record_path.empty()) {
      check(gk_device_record_start(device_, record_path.c_str()),
            "cannot record to '" + record_path + "'");
      recording_ = true;
      record_path_ = record_path;
    }
    check(gk_device_start(device_), "gk_device_start");
  } catch (...) {
    close();
    throw;
  }
}

void Session::on_frame(gk_device *device, const gk_frame *frame, void *payload) {
  auto &self = *static_cast<Session *>(payload);
  const auto s = static_cast<std::size_t>(frame->side);
  if (s > 1) return;
  const std::size_t other = 1 - s;
  bool wait = false;
  {
    std::lock_guard lock(self.mutex_);
    if (!self.seen_[s]) {
      self.seen_[s] = true;
      self.origin_us_[s] = frame->device_time_us;
    }
    self.elapsed_us_[s] = frame->device_time_us - self.origin_us_[s];
    wait = self.seen_[other] && self.elapsed_us_[s] > self.elapsed_us_[other] + kLeadUs;
  }
  if (!wait) return;
  // Keeps the two gloves within kLeadUs of each other on their own clocks. A stream faster than
  // real time (sim://?realtime=0, replay://...?realtime=0) otherwise runs one glove seconds ahead
  // of the other, and a pose calibration that finishes when both are done would have missed the
  // leading glove's frames after its holds (samples/cli/cmd_calibrate.cpp, StepWatch). The
  // callbacks of a device are serialised, so the other glove delivers a frame per wait; a real
  // time stream never leads by this much unless the other glove stalls, and then this side is
  // held to 1000 frames/s, above any glove's rate. An other glove whose stream is over is not
  // waited for.
  gk_link_state other_state = GK_LINK_STATE_STREAMING;
  if (gk_device_get_link_state(device, static_cast<gk_side>(other), &other_state) == GK_OK &&
      other_state == GK_LINK_STATE_STREAMING) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

void Session::on_pose(gk_device *, const gk_hand_pose *pose, void *payload) {
  auto &self = *static_cast<Session *>(payload);
  const auto s = static_cast<std::size_t>(pose->side);
  if (s > 1) return;
  std::lock_guard lock(self.mutex_);
  Ring &ring = self.rings_[s];
  for (std::size_t t = 0; t < kTips; ++t) {
    const float *p = pose->joints[kTipJoints[t]].position_m;
    ring.points[t][ring.head] = {p[0], p[1], p[2]};
  }
  ring.head = (ring.head + 1) % kTracePoints;
  if (ring.count < kTracePoints) ++ring.count;
}

void Session::copy_traces(gk_side s, Traces &out) const {
  std::lock_guard lock(mutex_);
  const Ring &ring = rings_[static_cast<std::size_t>(s)];
  out.count = ring.count;
  const std::size_t first = (ring.head + kTracePoints - ring.count) % kTracePoints;
  for (std::size_t t = 0; t < kTips; ++t) {
    for (std::size_t i = 0; i < ring.count; ++i) {
      out.points[t][i] = ring.points[t][(first + i) % kTracePoints];
    }
  }
}

void Session::poll() {
  if (device_ == nullptr) return;
  for (gk_side s : kSides) {
    SideState &st = sides_[s];
    if (!st.present) continue;
    st.stats.struct_size = sizeof st.stats;
    gk_device_get_stats(device_, s, &st.stats);
    gk_device_get_link_state(device_, s, &st.link);
    st.calibration.struct_size = sizeof st.calibration;
    gk_calibration_get_status(device_, s, &st.calibration);
    st.calibration_info.struct_size = sizeof st.calibration_info;
    gk_calibration_get_info(device_, s, &st.calibration_info);
    // A new pose calibration means a new body frame: the old traces no longer fit.
    const bool has_pose = st.calibration_info.has_pose != 0;
    if (has_pose && !had_pose_calibration_[s]) {
      std::lock_guard lock(mutex_);
      rings_[s] = {};
    }
    had_pose_calibration_[s] = has_pose;
    gk_hand_pose pose{};
    pose.struct_size = sizeof pose;
    const gk_result r = gk_device_get_latest_pose(device_, s, &pose);
    if (r == GK_OK) {
      st.pose = pose;
      st.have_pose = true;
      st.pose_message.clear();
    } else if (r == GK_ERROR_BAD_STATE) {
      st.have_pose = false;  // the calibration was reset or replaced by a refused one
      st.pose_message = gk_last_error_message();
    } else if (!st.have_pose) {
      st.pose_message = gk_last_error_message();
    }
  }
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  if (gk_calibration_get_report(device_, &report) == GK_OK) {
    report_ = report;
    have_report_ = true;
  }
}

bool Session::every_side_has_pose() const {
  bool any = false;
  for (const SideState &st : sides_) {
    if (!st.present) continue;
    if (!st.have_pose) return false;
    any = true;
  }
  return any;
}

bool Session::every_stream_ended() const {
  bool any = false;
  for (const SideState &st : sides_) {
    if (!st.present) continue;
    if (st.link != GK_LINK_STATE_ENDED) return false;
    any = true;
  }
  return any;
}

bool Session::calibration_running() const {
  for (const SideState &st : sides_) {
    if (st.present && st.calibration.kind != GK_CALIBRATION_NONE) return true;
  }
  return false;
}

bool Session::calibration_all_done() const {
  bool any = false;
  for (const SideState &st : sides_) {
    if (!st.present || st.calibration.kind == GK_CALIBRATION_NONE) continue;
    if (st.calibration.done == 0) return false;
    any = true;
  }
  return any;
}

std::string Session::calibration_start(gk_calibration_kind kind, bool auto_finish) {
  if (device_ == nullptr) return "no device is open";
  const gk_result r = gk_calibration_start(
      device_, kind, auto_finish ? static_cast<uint32_t>(GK_CALIBRATION_FLAG_AUTO_FINISH) : 0u);
  return r == GK_OK ? "calibration started" : failure(r, "cannot start the calibration");
}

std::string Session::calibration_finish() {
  if (device_ == nullptr) return "no device is open";
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  const gk_result r = gk_calibration_finish(device_, &report);
  if (r == GK_OK || r == GK_ERROR_CALIBRATION_FAILED) {
    report_ = report;
    have_report_ = true;
  }
  return r == GK_OK ? "calibration applied" : failure(r, "calibration not applied");
}

std::string Session::calibration_cancel() {
  if (device_ == nullptr) return "no device is open";
  const gk_result r = gk_calibration_cancel(device_);
  return r == GK_OK ? "calibration cancelled" : failure(r, "cannot cancel");
}

std::string Session::calibration_save() {
  if (device_ == nullptr) return "no device is open";
  const gk_result r = gk_calibration_save(device_, nullptr);
  if (r != GK_OK) return failure(r, "calibration not saved");
  std::string where;
  for (const SideState &st : sides_) {
    if (st.present) where += std::string(where.empty() ? "" : ", ") + st.calibration_info.path;
  }
  return "calibration saved: " + where;
}

std::string Session::record_start(const std::string &path) {
  if (device_ == nullptr) return "no device is open";
  const gk_result r = gk_device_record_start(device_, path.c_str());
  if (r != GK_OK) return failure(r, "cannot record");
  recording_ = true;
  record_path_ = path;
  return "recording to " + path;
}

std::string Session::record_stop() {
  if (device_ == nullptr) return "no device is open";
  const gk_result r = gk_device_record_stop(device_);
  recording_ = false;
  if (r != GK_OK) return failure(r, "recording ended with an error");
  return "recorded " + record_path_ + " (open it with replay://" + record_path_ + ")";
}

}  // namespace gk::viewer
