// SPDX-License-Identifier: Apache-2.0
// The layer's one door to GloveKit: opens the glove through the public C API, runs the pose
// calibration when no stored one exists, and answers "the pose of a side at a time". Every pose
// the layer hands to an application comes from GloveSource::pose_at().
#pragma once

#include <glovekit/glovekit.h>

#include <cstdint>
#include <string>

namespace gk::openxr {

/// What pose_at() found.
enum class PoseStatus {
  ok,           ///< `out` holds a pose for the requested time.
  no_device,    ///< The glove could not be opened (error() says why).
  no_side,      ///< The device has no glove on that side.
  calibrating,  ///< That side has no pose calibration yet; the run is going.
  stale,        ///< No pose within kMaxPoseAge_ns of the requested time (no frame, or it stopped).
};

/// How far the requested time may lie from the pose's sample time: beyond it the glove is
/// treated as not tracking (isActive = XR_FALSE), never a stale pose marked valid.
inline constexpr int64_t kMaxPoseAge_ns = 100'000'000;

class GloveSource {
 public:
  /// Opens @p uri (gk_device_open, which loads the stored calibration) and starts streaming; a
  /// side without a pose calibration gets a pose calibration run that finishes by itself
  /// (GK_CALIBRATION_FLAG_AUTO_FINISH) when the user has held the N-pose and the forward pose.
  /// Never throws: a failure leaves the source without a device, and error() names it.
  explicit GloveSource(const std::string &uri);
  ~GloveSource();
  GloveSource(const GloveSource &) = delete;
  GloveSource &operator=(const GloveSource &) = delete;

  /// The pose of @p side at @p t_ns (gk_now_ns() time base) and its joint velocities:
  /// gk_device_get_pose_at(), interpolated between solved frames or predicted up to
  /// GK_POSE_PREDICTION_LIMIT_NS ahead (docs/pose.md). @p out_velocity may be NULL (the
  /// engine then skips the velocities). Thread safety: any thread; allocation-free.
  PoseStatus pose_at(gk_side side, int64_t t_ns, gk_hand_pose &out,
                     gk_hand_velocity *out_velocity) const;

  bool is_open() const { return device_ != nullptr; }
  const std::string &error() const { return error_; }

 private:
  bool initialised_ = false;
  gk_device *device_ = nullptr;
  std::string error_;
};

}  // namespace gk::openxr
