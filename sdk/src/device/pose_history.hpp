// SPDX-License-Identifier: Apache-2.0
// A side's recent solved poses, and the pose at any time near them (gk_device_get_pose_at,
// docs/pose.md): the frame's own pose at its sample time, each joint slerped between two frames
// inside the buffered past, or predicted from the joints' angular rates up to
// kPredictionLimitNs past the newest frame; with every joint's linear and angular velocity in the
// body frame, as XrHandJointVelocityEXT carries them.
//
// Positions are carried along the bones rather than interpolated on their own: the chain from the
// shoulder (skeleton::joint_parent) keeps each joint's offset fixed in its parent joint's frame,
// as the model does, so bone lengths hold between frames and in a prediction, and a joint's
// linear velocity is its parent's plus omega_parent x (p - p_parent).
//
// Threads: push() and clear() on the side's stream thread (PoseTracker::on_frame), at() on any
// API thread; one mutex guards the ring, held for one lookup (two entries, 28 joints: about a
// microsecond). Storage is allocated once at construction; push() and at() never allocate.
#pragma once

#include <glovekit/glovekit.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <vector>

#include "device/engine_types.hpp"
#include "skeleton/model.hpp"

namespace gk::device {

/// One joint's motion in the body frame.
struct JointVelocity {
  Eigen::Vector3d v_body_m_s = Eigen::Vector3d::Zero();        ///< joint centre, m/s
  Eigen::Vector3d omega_body_rad_s = Eigen::Vector3d::Zero();  ///< joint frame, rad/s
  bool valid = false;
};

/// The joint velocities of a pose at() made, and where it came from.
struct HandVelocity {
  gk_side side = GK_SIDE_LEFT;
  std::int64_t t_ns = 0;                     ///< the time asked for
  std::array<std::int64_t, 2> frame_t_ns{};  ///< older and newer frame used (equal: one frame)
  std::int64_t prediction_ns = 0;            ///< t_ns past the newest frame used; 0: not predicted
  std::array<JointVelocity, skeleton::kJointCount> joints{};
};

/// Each joint's angular rate in the body frame from its unit's gyroscope, where that is usable.
struct JointRates {
  std::array<Eigen::Vector3d, skeleton::kJointCount> omega_body_rad_s{};
  std::array<bool, skeleton::kJointCount> measured{};
};

/// The rates of @p frame's gyroscopes as joint rates of the pose solved from it: a joint turns
/// with its segment (skeleton::JointSite::segment), and a rigid body's rate in the body frame is
/// R(q_world_from_body)^T R(q_world_from_imu) gyro_rad_s whatever the unit's mounting. Only
/// units with a valid orientation, fresh samples (not missing, not NO_SENSOR_DATA as in compact
/// mode), an unsaturated gyroscope and a segment the solver measured this frame
/// (HandPose::measured_units) count; the others are left to PoseHistory's finite differences.
void gyro_joint_rates(const Frame &frame, const HandPose &pose, const skeleton::Model &model,
                      const Eigen::Quaterniond &q_world_from_body, JointRates &out);

/// What at() found for a time.
enum class PoseAtStatus : std::uint8_t {
  Ok,           ///< the pose is written
  Empty,        ///< no frame yet
  TooOld,       ///< before the oldest frame kept
  TooFarAhead,  ///< more than kPredictionLimitNs after the newest frame
  InGap,        ///< in a gap of the stream longer than kMaxGapNs, beyond prediction's reach
};

/// The answer of PoseHistory::at(): the status, and the times that explain a refusal.
struct PoseAtAnswer {
  PoseAtStatus status = PoseAtStatus::Empty;
  std::int64_t oldest_t_ns = 0;  ///< the oldest frame kept (0: none)
  std::int64_t newest_t_ns = 0;  ///< the newest frame kept (0: none)
};

class PoseHistory {
 public:
  static constexpr std::size_t kCapacity = GK_POSE_HISTORY_FRAMES;
  static constexpr std::int64_t kPredictionLimitNs = GK_POSE_PREDICTION_LIMIT_NS;
  static constexpr std::int64_t kMaxGapNs = GK_POSE_INTERPOLATION_GAP_NS;

  PoseHistory();
  PoseHistory(const PoseHistory &) = delete;
  PoseHistory &operator=(const PoseHistory &) = delete;

  /// Appends @p pose with its gyro rates (gyro_joint_rates; joints without one get the rate of
  /// the change since the previous frame). A pose not later than the newest (a replay that
  /// started again) starts the history afresh. No allocation.
  void push(const HandPose &pose, const JointRates &rates);
  /// Forgets every pose (the pose calibration changed: older poses are in another body frame).
  void clear();
  /// Frames kept.
  std::size_t size() const;

  /// The pose at @p t_ns into @p out (and its velocities into @p velocity, may be null). Written
  /// only when the answer is Ok. No allocation.
  PoseAtAnswer at(std::int64_t t_ns, HandPose &out, HandVelocity *velocity) const;

 private:
  struct Entry {
    HandPose pose{};
    std::array<JointVelocity, skeleton::kJointCount> velocity{};
    /// d(joint_angles_rad)/dt since the previous frame, rad/s (zero without one).
    std::array<double, skeleton::kDofCount> angle_rate_rad_s{};
  };

  const Entry &entry(std::size_t i) const { return ring_[(head_ + i) % kCapacity]; }  // 0 oldest

  mutable std::mutex mutex_;
  std::vector<Entry> ring_;  // kCapacity entries, allocated once
  std::size_t head_ = 0;     // index of the oldest entry
  std::size_t count_ = 0;
};

}  // namespace gk::device
