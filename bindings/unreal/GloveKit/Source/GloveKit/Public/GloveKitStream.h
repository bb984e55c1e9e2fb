/* SPDX-License-Identifier: Apache-2.0 */
// An open GloveKit device that streams converted hand poses: what the Live Link source runs, kept
// free of Unreal types so that our own tests run it against the real library and sim://.
//
// open() initialises the library, opens the device URI, starts a pose calibration when a glove
// has none stored (poses need one, docs/calibration.md) and starts streaming. Every solved pose
// is converted (GloveKitSkeleton.h) on the side's stream thread into a buffer of this object and
// handed to the sink; the engine-side code turns it into Live Link frame data. status_text()
// describes the link and calibration of each glove for the Live Link panel.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <utility>

#include "GloveKitSkeleton.h"

namespace gk::unreal {

/// What to open and how.
struct StreamOptions {
  /// A device URI of gk_device_open() (auto://, sim://, replay://PATH, serial://PATH,
  /// hid://VID:PID, service://). auto://: the local GloveKit service if one runs, else sim://.
  std::string uri = "auto://";
  /// Start a pose calibration (auto-finishing) on open when a glove has no pose calibration.
  bool auto_pose_calibration = true;
};

/// Receives every converted pose, on the side's stream thread. Both arguments are valid only
/// during the call; the sink must not call close().
using PoseSink = std::function<void(const gk_hand_pose &raw, const HandBoneTransforms &bones)>;

/// The state of one glove, read from the library when asked.
struct SideStatus {
  bool present = false;
  gk_link_state link = GK_LINK_STATE_CONNECTED;
  bool calibrating = false;       ///< A pose calibration is running.
  uint32_t calibration_step = 0;  ///< 0: hold the N-pose, 1: hold the forward pose, 2: both.
  float calibration_progress = 0.0f;
  bool has_pose_calibration = false;
  uint64_t poses = 0;  ///< Poses handed to the sink since open().
};

inline const char *side_label(gk_side side) { return side == GK_SIDE_LEFT ? "Left" : "Right"; }

class DeviceStream {
 public:
  DeviceStream() = default;
  DeviceStream(const DeviceStream &) = delete;
  DeviceStream &operator=(const DeviceStream &) = delete;
  ~DeviceStream() { close(); }

  /// Opens and starts the device. On failure everything is undone, status_text() and @p error
  /// say why (the library's message, naming the bad URI parameter or the missing port).
  bool open(const StreamOptions &options, PoseSink sink, std::string &error) {
    close();
    options_ = options;
    sink_ = std::move(sink);
    if (!build_hand_skeleton(skeleton_, error)) return fail(error);
    if (!library_version_compatible(gk_version(), error)) return fail(error);
    if (gk_init(nullptr) != GK_OK) return fail(error = library_error("gk_init"));
    initialised_ = true;
    if (gk_device_open(&device_, options_.uri.c_str()) != GK_OK) {
      return fail(error = "GloveKit: could not open '" + options_.uri +
                          "': " + gk_last_error_message());
    }
    {
      // What auto:// resolved to: the panel says when the gloves come through the service.
      char opened[GK_URI_CAPACITY] = {};
      uint32_t length = 0;
      std::lock_guard<std::mutex> lock(mutex_);
      opened_uri_.clear();
      if (gk_device_get_uri(device_, opened, sizeof opened, &length) == GK_OK) opened_uri_ = opened;
    }
    bool needs_pose = false;
    for (const gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
      if (!gk_device_has_side(device_, side)) continue;
      gk_calibration_info info{};
      info.struct_size = sizeof info;
      if (gk_calibration_get_info(device_, side, &info) != GK_OK) {
        return fail(error = library_error("gk_calibration_get_info"));
      }
      needs_pose = needs_pose || info.has_pose == 0;
    }
    if (gk_device_set_link_callback(device_, &DeviceStream::on_link, this) != GK_OK ||
        gk_device_set_pose_callback(device_, &DeviceStream::on_pose, this) != GK_OK) {
      return fail(error = library_error("setting the callbacks"));
    }
    // Started before streaming, so that the run sees the user's holds from the first frame.
    if (needs_pose && options_.auto_pose_calibration &&
        gk_calibration_start(device_, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH) !=
            GK_OK) {
      return fail(error = library_error("gk_calibration_start"));
    }
    if (gk_device_start(device_) != GK_OK) return fail(error = library_error("gk_device_start"));
    std::lock_guard<std::mutex> lock(mutex_);
    open_error_.clear();
    return true;
  }

  /// The pose of @p side at @p t_ns on the gk_now_ns() clock (gk_device_get_pose_at,
  /// docs/pose.md: interpolated between frames or predicted up to 50 ms past the newest),
  /// converted into @p bones; @p raw gets the library's pose (its t_ns is @p t_ns). False when no
  /// pose is known for that time (late or stopped stream, no pose calibration yet, no such
  /// glove): nothing is written then. Any thread but a sink's; @p bones is the caller's.
  bool pose_at(gk_side side, int64_t t_ns, gk_hand_pose &raw, HandBoneTransforms &bones) const {
    if (device_ == nullptr) return false;
    gk_hand_pose pose = GK_HAND_POSE_INIT;
    if (gk_device_get_pose_at(device_, side, t_ns, &pose, nullptr) != GK_OK) return false;
    raw = pose;
    to_bone_transforms(skeleton_, raw, bones);
    return true;
  }

  /// Stops the stream threads (no sink call runs after it returns) and releases everything.
  void close() {
    if (device_ != nullptr) {
      gk_device_set_pose_callback(device_, nullptr, nullptr);
      gk_device_set_link_callback(device_, nullptr, nullptr);
      gk_device_close(device_);
      device_ = nullptr;
    }
    if (initialised_) {
      gk_shutdown();
      initialised_ = false;
    }
    for (auto &p : poses_) p.store(0);
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto &m : link_message_) m.clear();
  }

  /// Re-centre (gk_device_recenter, docs/calibration.md "Re-centre"): the wearer faces forward,
  /// arms hanging, and keeps still about 1 s; blocks for that second (at most 3 s). True with
  /// @p heading_change_rad, how far the facing turned (clockwise seen from above); else false and
  /// @p error says why (no pose calibration yet, the unit that moved). Any thread but a sink's.
  bool recenter(float &heading_change_rad, std::string &error) const {
    if (device_ == nullptr) {
      error = "GloveKit: re-centre: no device is open";
      return false;
    }
    if (gk_device_recenter(device_, 3'000'000'000, &heading_change_rad) != GK_OK) {
      error = library_error("gk_device_recenter");
      return false;
    }
    return true;
  }

  bool is_open() const { return device_ != nullptr; }
  const StreamOptions &options() const { return options_; }
  const HandSkeleton &skeleton() const { return skeleton_; }
  bool has_side(gk_side side) const {
    return device_ != nullptr && gk_device_has_side(device_, side) == 1;
  }

  /// The glove's state now. Any thread.
  SideStatus side_status(gk_side side) const {
    SideStatus s;
    s.present = has_side(side);
    if (!s.present) return s;
    gk_device_get_link_state(device_, side, &s.link);
    gk_calibration_status cal{};
    cal.struct_size = sizeof cal;
    if (gk_calibration_get_status(device_, side, &cal) == GK_OK &&
        cal.kind == GK_CALIBRATION_POSE) {
      s.calibrating = true;
      s.calibration_step = cal.step;
      s.calibration_progress = cal.progress;
    }
    gk_calibration_info info{};
    info.struct_size = sizeof info;
    s.has_pose_calibration =
        gk_calibration_get_info(device_, side, &info) == GK_OK && info.has_pose != 0;
    s.poses = poses_[static_cast<size_t>(side)].load();
    return s;
  }

  /// False once the device could not be opened, or every glove's stream has ended.
  bool is_valid() const {
    if (device_ == nullptr) return false;
    for (const gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
      gk_link_state link = GK_LINK_STATE_ENDED;
      if (has_side(side) && gk_device_get_link_state(device_, side, &link) == GK_OK &&
          link != GK_LINK_STATE_ENDED) {
        return true;
      }
    }
    return false;
  }

  /// One line per glove for the Live Link panel, e.g. "Right: streaming, 1200 poses".
  std::string status_text() const {
    // Copied under the lock, then released: the library is never called with mutex_ held, so a
    // link callback waiting for it cannot hold up a library call of ours.
    std::array<std::string, 2> link_message;
    std::string opened_uri;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (device_ == nullptr) return open_error_.empty() ? "closed" : open_error_;
      link_message = link_message_;
      opened_uri = opened_uri_;
    }
    std::string text;
    if (opened_uri.rfind("service://", 0) == 0) {
      text = "Using the GloveKit service at " + opened_uri;
    }
    for (const gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
      const SideStatus s = side_status(side);
      if (!s.present) continue;
      if (!text.empty()) text += "\n";
      text += std::string(side_label(side)) + ": " + describe(s);
      const std::string &message = link_message[static_cast<size_t>(side)];
      if ((s.link == GK_LINK_STATE_DISCONNECTED || s.link == GK_LINK_STATE_WRONG_GLOVE) &&
          !message.empty()) {
        text += " (" + message + ")";
      }
    }
    gk_calibration_report report{};
    report.struct_size = sizeof report;
    if (gk_calibration_get_report(device_, &report) == GK_OK && report.ok == 0) {
      std::string first(report.message);
      first = first.substr(0, first.find('\n'));
      text += "\nLast pose calibration refused, repeat it: " + first;
    }
    return text;
  }

 private:
  static std::string describe(const SideStatus &s) {
    const std::string poses = ", " + std::to_string(s.poses) + " poses";
    switch (s.link) {
      case GK_LINK_STATE_CONNECTED:
        return "connected, not streaming";
      case GK_LINK_STATE_STREAMING:
        break;
      case GK_LINK_STATE_DISCONNECTED:
        return "disconnected, reconnecting" + poses;
      case GK_LINK_STATE_RECONNECTING:
        return "reconnecting" + poses;
      case GK_LINK_STATE_ENDED:
        return "stream ended" + poses;
      case GK_LINK_STATE_WRONG_GLOVE:
        return "another glove is on the port, waiting for the one opened" + poses;
      case GK_LINK_STATE_MAX_ENUM:
        return "unknown link state";
    }
    if (s.calibrating) {
      const int percent = static_cast<int>(s.calibration_progress * 100.0f + 0.5f);
      const char *what = s.calibration_step == 0 ? "hold the N-pose (arms down, palms in)"
                         : s.calibration_step == 1
                             ? "hold the forward pose (arms forward, palms down)"
                             : "finishing";
      return std::string("pose calibration: ") + what + ", " + std::to_string(percent) + "%";
    }
    if (!s.has_pose_calibration) {
      return "streaming, no pose calibration (enable Auto Pose Calibration or run "
             "'glovekit calibrate pose')";
    }
    return "streaming" + poses;
  }

  std::string library_error(const char *what) const {
    return std::string("GloveKit: ") + what + " failed for '" + options_.uri +
           "': " + gk_last_error_message();
  }

  bool fail(const std::string &error) {
    close();
    std::lock_guard<std::mutex> lock(mutex_);
    open_error_ = error;
    return false;
  }

  static void on_pose(gk_device * /*device*/, const gk_hand_pose *pose, void *payload) {
    auto *self = static_cast<DeviceStream *>(payload);
    if (pose->side != GK_SIDE_LEFT && pose->side != GK_SIDE_RIGHT) return;
    const auto side = static_cast<size_t>(pose->side);
    HandBoneTransforms &bones = self->bones_[side];  // per side: the sides' threads never share
    to_bone_transforms(self->skeleton_, *pose, bones);
    if (self->sink_) self->sink_(*pose, bones);
    self->poses_[side].fetch_add(1);
  }

  static void on_link(gk_device * /*device*/, gk_side side, gk_link_state /*state*/,
                      const char *message, void *payload) {
    if (side != GK_SIDE_LEFT && side != GK_SIDE_RIGHT) return;
    auto *self = static_cast<DeviceStream *>(payload);
    std::lock_guard<std::mutex> lock(self->mutex_);
    self->link_message_[static_cast<size_t>(side)] = message != nullptr ? message : "";
  }

  StreamOptions options_;
  PoseSink sink_;
  HandSkeleton skeleton_;
  gk_device *device_ = nullptr;
  bool initialised_ = false;
  std::array<HandBoneTransforms, 2> bones_{};
  std::array<std::atomic<uint64_t>, 2> poses_{};
  mutable std::mutex mutex_;  // guards link_message_ and open_error_
  std::array<std::string, 2> link_message_;
  std::string opened_uri_;  // gk_device_get_uri() after the open
  std::string open_error_;
};

}  // namespace gk::unreal
