// SPDX-License-Identifier: Apache-2.0
// The engine's own frame and pose: what the frame pipeline hands to the skeleton stage, what a
// link keeps as its latest frame and what the pose tracker publishes, in the precision the maths
// has (double; the filters' float orientation is held exactly). The public gk_frame and
// gk_hand_pose are made from these in one place only, capi/convert.cpp, when the C API hands a
// frame or a pose out; the engine never rounds its own hand-off to the C structs' floats.
//
// The flag words carry the public bit values (gk_unit_flag, gk_pose_flag) unchanged: they are
// the engine's status bits as documented to callers, one truth rather than a second enum mapped
// bit by bit.
#pragma once

#include <glovekit/glovekit.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>

#include "skeleton/model.hpp"

namespace gk::device {

/// One unit's calibrated sample in its own (accelerometer) axes, and its fused orientation.
struct FrameUnit {
  Eigen::Vector3d accel_m_s2 = Eigen::Vector3d::Zero();  ///< specific force, m/s^2
  Eigen::Vector3d gyro_rad_s = Eigen::Vector3d::Zero();  ///< rate, online gyro bias removed
  Eigen::Vector3d mag_uT = Eigen::Vector3d::Zero();      ///< field, microtesla, accel axes
  std::uint32_t flags = 0;                               ///< gk_unit_flag bits
  /// World = East-North-Up; meaningful with GK_UNIT_FLAG_ORIENTATION_VALID, else identity.
  Eigen::Quaterniond q_world_from_imu = Eigen::Quaterniond::Identity();
};

/// One side's frame: every unit at one instant (units indexed by segment).
struct Frame {
  gk_side side = GK_SIDE_LEFT;
  std::uint64_t index = 0;       ///< frames of this side since start; 1 for the first
  std::uint32_t sequence = 0;    ///< the device's sequence number (wraps)
  std::uint32_t unit_count = 0;  ///< units the glove sent
  std::int64_t device_time_us = 0;
  std::int64_t t_ns = 0;         ///< sample time on the host clock (mapped device time)
  std::int64_t received_ns = 0;  ///< when the frame's last byte arrived, host clock
  std::array<FrameUnit, GK_UNITS_PER_SIDE> units{};
};

/// One joint of a solved pose, in the body frame.
struct JointPose {
  Eigen::Vector3d p_body_joint_m = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_body_from_joint = Eigen::Quaterniond::Identity();
  double radius_m = 0.0;
  bool valid = false;
};

/// The solved pose of one side for one frame, as the solver gives it.
struct HandPose {
  gk_side side = GK_SIDE_LEFT;
  std::uint64_t index = 0;  ///< Frame::index of the frame solved
  std::int64_t t_ns = 0;    ///< Frame::t_ns of that frame
  std::int64_t device_time_us = 0;
  std::uint32_t flags = 0;           ///< gk_pose_flag bits
  std::uint32_t measured_units = 0;  ///< bit per segment
  std::uint32_t dof_valid = 0;       ///< bit per DOF
  std::uint32_t dof_at_limit = 0;
  std::uint32_t dof_beyond_limit = 0;
  /// In the device's angle convention (PoseTracker::set_angle_convention), rad.
  std::array<double, skeleton::kDofCount> joint_angles_rad{};
  std::array<JointPose, skeleton::kJointCount> joints{};
};

/// One glove's identity and configuration, from its hello (DEVICE_INFO): what
/// gk_device_get_glove_info() reports, with the versions unpacked and the ranges in SI units.
struct GloveInfo {
  gk_side side = GK_SIDE_LEFT;
  std::string serial;  ///< printable ASCII, at most 24 characters (the decoder checked)
  std::uint32_t firmware_major = 0, firmware_minor = 0, firmware_patch = 0;
  std::uint32_t hardware_id = 0;
  std::uint32_t protocol_major = 0, protocol_minor = 0;
  std::uint32_t unit_count = 0;
  double rate_hz = 0.0;
  double gyro_range_rad_s = 0.0;
  double accel_range_m_s2 = 0.0;
};

/// One side's streaming statistics (gk_device_get_stats()): decoder counts, the link's losses,
/// and the frame rate and unit flags of the last full second.
struct LinkStats {
  gk_side side = GK_SIDE_LEFT;
  std::uint64_t frames = 0;          ///< frames published
  std::uint64_t bytes = 0;           ///< wire bytes decoded
  std::uint64_t crc_errors = 0;      ///< frames dropped for a bad CRC
  std::uint64_t framing_errors = 0;  ///< framing, size, content, and frames refused whole
  std::uint64_t bytes_skipped = 0;   ///< bytes discarded while resynchronising
  std::uint64_t gaps = 0;            ///< sequence-number gaps
  std::uint64_t frames_lost = 0;     ///< frames missing by the sequence numbers
  std::uint64_t disconnects = 0;     ///< times the link went DISCONNECTED
  double rate_hz = 0.0;              ///< frames per second over the last full second
  std::array<std::uint32_t, GK_UNITS_PER_SIDE> unit_flags{};  ///< per unit, OR of that second
};

static_assert(skeleton::kSegmentCount == GK_UNITS_PER_SIDE);
static_assert(skeleton::kDofCount == GK_DOF_COUNT);
static_assert(skeleton::kJointCount == GK_JOINT_COUNT);

}  // namespace gk::device
