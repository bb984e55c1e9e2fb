// SPDX-License-Identifier: Apache-2.0
// The viewer's device: opening a URI, streaming, the latest pose and status of each side, the
// fingertip traces, calibration runs and recording, all through the public C API.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "viewer/scene.hpp"

namespace gk::viewer {

/// Throws std::runtime_error "<what>: <gk_last_error_message()> (<GK_ERROR_...>)" unless GK_OK.
void check(gk_result r, const std::string &what);

/// What the viewer shows of one glove; refreshed by Session::poll() once per rendered frame.
struct SideState {
  bool present = false;
  gk_glove_info info{};
  gk_stats stats{};
  gk_link_state link = GK_LINK_STATE_CONNECTED;
  gk_hand_pose pose{};
  bool have_pose = false;
  /// Why there is no pose (gk_device_get_latest_pose's message), "" with a pose.
  std::string pose_message;
  gk_calibration_status calibration{};
  gk_calibration_info calibration_info{};
};

class Session {
 public:
  Session();
  ~Session();
  Session(const Session &) = delete;
  Session &operator=(const Session &) = delete;

  /// Closes the current device, opens @p uri and starts streaming. With @p auto_calibrate, a pose
  /// calibration (auto-finishing) is started before the stream when a glove has none, so that a
  /// wearer (or sim://'s script) who begins with the N-pose is calibrated without a click. Throws
  /// std::runtime_error naming the URI and the library's reason; no device is open then.
  /// A non-empty @p record_path starts a recording before the stream, so it has every frame.
  /// Without @p auto_finish the automatic pose run waits for calibration_finish().
  void open(const std::string &uri, bool auto_calibrate, const std::string &record_path = "",
            bool auto_finish = true);
  void close();
  bool is_open() const { return device_ != nullptr; }
  const std::string &uri() const { return uri_; }

  /// Reads the latest pose, statistics, link state and calibration status of each side.
  void poll();
  const SideState &side(gk_side s) const { return sides_[static_cast<std::size_t>(s)]; }
  /// Copies the fingertip traces of @p s, oldest point first.
  void copy_traces(gk_side s, Traces &out) const;
  /// 1 when every glove of the device has a pose.
  bool every_side_has_pose() const;
  /// 1 when every glove's stream has ended (a recording's end, sim://?frames=N).
  bool every_stream_ended() const;

  // Calibration (docs/calibration.md). Each returns a message for the status line.
  std::string calibration_start(gk_calibration_kind kind, bool auto_finish);
  std::string calibration_finish();
  std::string calibration_cancel();
  std::string calibration_save();
  /// Whether a run is going on any side, and the last finished attempt's report (if any).
  bool calibration_running() const;
  /// Whether a run is going and every glove it runs on says done (Finish may be pressed).
  bool calibration_all_done() const;
  const gk_calibration_report *last_report() const { return have_report_ ? &report_ : nullptr; }

  /// Re-centre (gk_device_recenter, docs/calibration.md "Re-centre") on a thread of its own, as
  /// the call waits for the wearer's still second: face forward, arms hanging. Returns a message
  /// for the status line; recenter_take_result() gives the outcome once it is there.
  std::string recenter_start();
  bool recentering() const { return recentering_.load(); }
  /// The finished re-centre's message, once; empty while it runs or after it was taken.
  std::string recenter_take_result();

  // Recording of the raw byte stream into a .gkrec file (replay it with replay://PATH).
  std::string record_start(const std::string &path);
  std::string record_stop();
  bool recording() const { return recording_; }
  const std::string &record_path() const { return record_path_; }

 private:
  static void on_frame(gk_device *device, const gk_frame *frame, void *payload);
  static void on_pose(gk_device *device, const gk_hand_pose *pose, void *payload);

  gk_device *device_ = nullptr;
  std::string uri_;
  std::array<SideState, 2> sides_{};
  gk_calibration_report report_{};
  bool have_report_ = false;
  bool recording_ = false;
  std::string record_path_;
  bool had_pose_calibration_[2] = {false, false};
  std::thread recenter_thread_;
  std::atomic<bool> recentering_{false};
  std::string recenter_result_;  // under mutex_

  // Shared with the stream threads (the callbacks), under mutex_.
  mutable std::mutex mutex_;
  struct Ring {
    std::array<std::array<Vec3, kTracePoints>, kTips> points{};
    std::size_t head = 0;   ///< where the next point goes
    std::size_t count = 0;  ///< points held
  };
  std::array<Ring, 2> rings_{};
  /// Device time of each side's first frame and the time since it, for the pacing in on_frame.
  std::array<int64_t, 2> origin_us_{};
  std::array<int64_t, 2> elapsed_us_{};
  std::array<bool, 2> seen_{};
};

}  // namespace gk::viewer
