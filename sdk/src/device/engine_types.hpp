// SPDX-License-Identifier: Apache-2.0
// The engine's own frame and pose: what the frame pipeline hands to the skeleton stage, what a
// link keeps as its latest frame and what the pose tracker publishes, in the precision the maths
// has (double; the filters' float orientation is held exactly); and the engine's answers about
// calibration, statistics and the device list. The public C structs are made from these in one
// place only, capi/convert.cpp, when the C API hands them out; the engine never rounds its own
// hand-off to the C structs' floats, nor cuts its text to their arrays.
//
// The flag words carry the public bit values (gk_unit_flag, gk_pose_flag) unchanged: they are
// the engine's status bits as documented to callers, one truth rather than a second enum mapped
// bit by bit.
#pragma once

#include <glovekit/glovekit.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstddef>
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

/// What a calibration run finds. The values are the public kind enum's (capi/convert.cpp).
enum class CalibrationKind : std::uint32_t { none = 0, sensors = 1, gyro_bias = 2, pose = 3 };

/// Where a glove's active calibration came from. The values are the public source enum's
/// and the bytes of a recording's calibration record (docs/formats.md); a value of a newer library
/// read from a recording is kept as it is, so any std::uint32_t may occur.
enum class CalibrationSource : std::uint32_t {
  factory = 0,         ///< none: nominal scales, identity mountings
  host_file = 1,       ///< this computer's calibration file of the glove
  device = 2,          ///< the copy in the glove's flash
  session = 3,         ///< a run of this session, not saved yet
  device_factory = 4,  ///< the glove's factory calibration in its flash
};

/// How a calibration run is started (the public GK_CALIBRATION_FLAG_* bits, checked by capi).
struct CalibrationOptions {
  bool auto_finish = false;  ///< pose runs: finish on the stream thread once every side is done
  bool factory = false;      ///< sensor runs: the production line's, written into the flash only
};

/// One unit's live progress in a run.
struct UnitProgress {
  double fraction = 0.0;  ///< 0..1 of what the unit needs
  bool done = false;
};

/// The running calibration's live progress on one side.
struct CalibrationStatus {
  CalibrationKind kind = CalibrationKind::none;  ///< none: no run, the rest zero
  gk_side side = GK_SIDE_LEFT;
  std::uint32_t step = 0;  ///< pose: 0 N-pose, 1 forward pose, 2 both found
  double fraction = 0.0;   ///< 0..1 for the whole side
  double still_s = 0.0;    ///< how long the side has been held still, s
  bool done = false;
  std::uint64_t frames = 0;  ///< frames of this side the run has seen
  std::array<UnitProgress, GK_UNITS_PER_SIDE> units{};
  std::string reason;  ///< why the side waits, whole (capi cuts it to the C struct)
};

/// One unit's result of a finished run.
struct UnitResult {
  bool accepted = false;
  /// Pose: the holds' disagreement, rad; sensors: accelerometer residual, fraction of g;
  /// gyro bias: the bias's standard error, rad/s.
  double residual = 0.0;
  std::string reason;  ///< why refused; "" when accepted
};

/// A finished run's report, both sides.
struct CalibrationReport {
  CalibrationKind kind = CalibrationKind::none;
  bool ok = false;
  double heading_rad = 0.0;            ///< pose: the way the user faced, clockwise from north
  std::string message;                 ///< every problem, one per line; "" when ok
  std::array<bool, 2> side_present{};  ///< by gk_side
  std::array<std::array<UnitResult, GK_UNITS_PER_SIDE>, 2> units{};  ///< [gk_side][segment]
};

/// One unit's calibration in detail: the running run's figures, the last sensor or gyro-bias
/// run's result.
struct UnitCalibrationDetail {
  gk_side side = GK_SIDE_LEFT;
  std::size_t segment = 0;
  CalibrationKind kind = CalibrationKind::none;  ///< the running run's
  // While a run is going (zero otherwise):
  double fraction = 0.0;
  bool done = false;
  std::uint32_t samples = 0;       ///< sensors and gyro bias: of the unit; pose: frames
  double accel_coverage = 0.0;     ///< 0..1 of the sphere's directions
  double mag_coverage = 0.0;       ///< 0..1
  std::uint32_t rest_samples = 0;  ///< taken while the unit was still
  // From the last finished sensor or gyro-bias run (result_kind none: none yet):
  CalibrationKind result_kind = CalibrationKind::none;
  bool accepted = false;
  double accel_residual = 0.0;  ///< RMS, fraction of g
  double mag_residual = 0.0;    ///< RMS, fraction of |B|
  double result_accel_coverage = 0.0;
  double result_mag_coverage = 0.0;
  Eigen::Vector3d gyro_bias_rad_s = Eigen::Vector3d::Zero();  ///< in the unit's axes
  double gyro_bias_std_rad_s = 0.0;
  std::string reason;  ///< why refused; "" when accepted
};

/// Which calibration a glove uses and where it came from (docs/calibration.md).
struct CalibrationInfo {
  gk_side side = GK_SIDE_LEFT;
  CalibrationSource source = CalibrationSource::factory;  ///< of the sensor calibration
  std::uint32_t calibrated_units = 0;                     ///< bit per segment
  CalibrationSource pose_source = CalibrationSource::factory;
  bool has_pose = false;
  bool unsaved = false;      ///< the active calibration differs from what is stored
  std::string created_utc;   ///< "YYYY-MM-DDThh:mm:ssZ"; "" factory
  std::string path;          ///< the glove's calibration file, whether it exists or not
  bool device_copy = false;  ///< the glove holds a copy in its flash
  std::string message;       ///< why a stored copy was refused, one line per problem
};

/// One entry of the device list (gk_enumerate_devices).
struct FoundDevice {
  std::string uri;     ///< to open it
  std::string name;    ///< for humans
  std::string serial;  ///< "" when not known
};

static_assert(skeleton::kSegmentCount == GK_UNITS_PER_SIDE);
static_assert(skeleton::kDofCount == GK_DOF_COUNT);
static_assert(skeleton::kJointCount == GK_JOINT_COUNT);

}  // namespace gk::device
