// SPDX-License-Identifier: Apache-2.0
// Pose calibration (docs/calibration.md): from two held poses, every unit's mounting rotation
// q_segment_from_imu and the body frame q_world_from_body. The paper assumes the sensors sit
// aligned with the segments; real straps never do.
//
// The sequence, per side (both gloves at once): the N-pose (standing, arms hanging, palms facing
// the thighs, fingers straight and together) held about 2 s, then the forward pose (arms straight
// forward, palms down, fingers straight and together) held about 2 s. In the Model the whole side
// turns as one rigid body between the two (JointAngles::n_pose() changes the shoulder only), so
// every segment's orientation in BODY is known in both poses: R^F = I and R^N = R_n (a 120 deg turn
// about a fixed axis n, the same for all segments of a side).
//
// Mounting, from gravity only: in each hold the fusion's tilt gives up in the unit's axes
// (q_i^P^-1 * up); the Model gives up in the segment frame (+Z in the N-pose, +Y forward). Two
// vector pairs 90 deg apart fix q_segment_from_imu (Wahba, SVD); no magnetometer is involved, so a
// magnet in the hand cannot spoil it. Body frame: +Y = the world's up; its heading from the turn
// between the poses, D_i = q_i^N (q_i^F)^-1 = q_world_from_body R_n q_world_from_body^-1, a 120 deg
// rotation about q_world_from_body * n whatever the mounting: the heading that best maps n onto
// the measured axes of the arm units (far from the hand's magnetic disturbances) of both sides, a
// one-angle Wahba problem in closed form. See docs/calibration.md.
//
// Still phases are found automatically: every valid unit of the side turning slower than
// still_gyro_rad_s (its rate with the engine's online gyro bias removed, so an uncalibrated
// unit's offset does not count as motion) and having turned, by its own gyro integrated since
// the hold began, less than max_hold_spread_rad, for at least min_hold_s. The turn is the gyro's,
// not the change of the fused orientation: the filter still settles after a move (its
// accelerometer correction of the tilt that gyro scale errors left), which is no motion. Frames
// without samples (add() without accelerometers, compact mode) use the orientation's change. The
// first two consecutive holds whose turn is the N -> forward one form the pair. add() does not
// allocate; finish() does (it builds messages).
#pragma once

#include "skeleton/model.hpp"
#include "skeleton/solver.hpp"

#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace gk::skeleton {

struct PoseCalibrationParams {
  /// A frame is still when every valid unit's |gyro| is below this, rad/s (default 3 deg/s: a
  /// held pose turns slower, a deliberate move faster).
  double still_gyro_rad_s = 3.0 * 3.14159265358979323846 / 180.0;
  /// A hold ends when any unit has turned this far since the hold's start (its gyro integrated),
  /// rad.
  double max_hold_spread_rad = 3.0 * 3.14159265358979323846 / 180.0;
  /// Shortest accepted hold, s (the sequence asks for about 2 s).
  double min_hold_s = 1.5;
  /// The orientations are averaged over the last average_s of a hold, s ...
  double average_s = 1.0;
  /// ... leaving out its last end_margin_s (the onset of the next move), s.
  double end_margin_s = 0.1;
  /// Largest accepted error of a unit's turn between the poses (expected: 120 deg), rad.
  double turn_tolerance_rad = 20.0 * 3.14159265358979323846 / 180.0;
  /// Largest accepted disagreement of a unit's mounting from the two poses, rad.
  double max_residual_rad = 8.0 * 3.14159265358979323846 / 180.0;
  /// The same for a unit on its datasheet scales (no sensor calibration, flagged by the caller),
  /// rad: an uncalibrated accelerometer (MPU9250: +-80 mg offset, +-3 % sensitivity per axis; the
  /// simulator's Table 1 sizes: up to 0.9 m/s^2 and 8 %) tilts each hold's up direction by up to
  /// about 6 deg, so the angle between the two holds' directions is off by up to about 11 deg on
  /// a pose held as documented.
  double max_residual_uncalibrated_rad = 15.0 * 3.14159265358979323846 / 180.0;
  /// Take a hold's up direction in a unit's axes from its mean accelerometer (when the frames
  /// carry it) rather than from the fused tilt.
  bool up_from_accelerometer = true;
  /// Up in the world frame of q_world_from_imu (ENU: +Z).
  Eigen::Vector3d world_up{0.0, 0.0, 1.0};
  /// Sides that must be calibrated for finish() to succeed, indexed by Side.
  std::array<bool, 2> required_sides = {true, true};
};

/// Empty when @p params is usable, else a message naming the bad field.
std::optional<std::string> validate(const PoseCalibrationParams &params);

/// Where a side is in the sequence (for a live "hold still" display).
enum class PoseCalibrationStage : std::uint8_t {
  WaitingForNPose = 0,        ///< no accepted N-pose hold yet
  WaitingForForwardPose = 1,  ///< an N-pose hold is accepted; waiting for the forward pose
  Done = 2,                   ///< both holds found
};

struct PoseCalibrationStatus {
  PoseCalibrationStage stage = PoseCalibrationStage::WaitingForNPose;
  double still_s = 0.0;  ///< length of the current still interval, s
  std::uint64_t frames = 0;
  /// Valid units in the last frame (0: no fused orientation yet, nothing can be held).
  int valid_units = 0;
  /// The fastest valid unit of the last frame (-1: none) and its rate, rad/s: why the side is
  /// not still when the rate is at or above PoseCalibrationParams::still_gyro_rad_s.
  int fastest_unit = -1;
  double fastest_rate_rad_s = 0.0;
  /// How many valid units of the last frame turned at or above still_gyro_rad_s.
  int moving_units = 0;
  /// The unit that turned furthest in the current hold (-1: none) and how far, rad.
  int spread_unit = -1;
  double spread_rad = 0.0;
};

/// Quality of one unit's mounting.
struct UnitPoseQuality {
  bool calibrated = false;
  /// No valid orientation in either hold: left uncalibrated without refusing the side.
  bool missing = false;
  /// |angle between the unit's up directions in the two holds - the model's (90 deg)|, rad: the
  /// gravity solution's misfit (the two poses disagree when a pose was not held as documented).
  double residual_rad = 0.0;
  double turn_error_rad = 0.0;  ///< same figure (kept for the tilt-turn check)
  /// Largest angle between the gravity mounting and the mounting from either full orientation
  /// (through the heading), rad: grows with magnetic disturbance; informative, not a refusal.
  double heading_residual_rad = 0.0;
  double n_pose_spread_rad = 0.0;   ///< largest turn during the N-pose hold
  double forward_spread_rad = 0.0;  ///< largest turn during the forward-pose hold
};

struct SidePoseCalibration {
  bool found = false;   ///< both holds were found for this side
  bool ok = false;      ///< found and every unit calibrated within the tolerances
  std::string message;  ///< empty when ok; else which unit failed and why, with figures
  double n_pose_begin_s = 0.0;
  double n_pose_end_s = 0.0;
  double forward_begin_s = 0.0;
  double forward_end_s = 0.0;
  std::array<UnitPoseQuality, kSegmentCount> units{};
  SideCalibration calibration{};  ///< for Solver::set_calibration()
};

struct PoseCalibrationResult {
  bool ok = false;
  std::string message;  ///< empty when ok; else every problem, one per line
  Eigen::Quaterniond q_world_from_body = Eigen::Quaterniond::Identity();
  /// Direction the user faced (body -Z) in the world, clockwise from world +Y (north for ENU), rad.
  double heading_rad = 0.0;
  std::array<SidePoseCalibration, 2> sides{};  ///< indexed by Side
};

class PoseCalibration {
 public:
  /// Throws std::invalid_argument with validate()'s message on bad params.
  explicit PoseCalibration(const PoseCalibrationParams &params = {});

  /// Feeds one frame of one side: t_s any monotonic time in seconds; q_world_from_imu from the
  /// fusion (ENU); gyro_rad_s the calibrated rates (IMU axes); valid false for units without a
  /// usable orientation this frame. Frames after the side is Done are ignored. No allocation.
  void add(Side side, double t_s,
           const std::array<Eigen::Quaterniond, kSegmentCount> &q_world_from_imu,
           const std::array<Eigen::Vector3d, kSegmentCount> &gyro_rad_s,
           const std::array<bool, kSegmentCount> &valid) {
    add_frame(side, t_s, q_world_from_imu, gyro_rad_s, nullptr, valid, 0);
  }
  /// The same with each unit's accelerometer (IMU axes, m/s^2; a zero or non-finite vector: not
  /// measured, e.g. compact mode) and @p uncalibrated_mask, bit s set when unit s runs on its
  /// datasheet scales (max_residual_uncalibrated_rad applies to it). A hold's up direction in a
  /// unit's axes is then the direction of its mean accelerometer over the averaging window, the
  /// gravity the fusion's tilt converges to, without the filter's settling after the move into the
  /// pose.
  void add(Side side, double t_s,
           const std::array<Eigen::Quaterniond, kSegmentCount> &q_world_from_imu,
           const std::array<Eigen::Vector3d, kSegmentCount> &gyro_rad_s,
           const std::array<Eigen::Vector3d, kSegmentCount> &accel_m_s2,
           const std::array<bool, kSegmentCount> &valid, std::uint32_t uncalibrated_mask = 0) {
    add_frame(side, t_s, q_world_from_imu, gyro_rad_s, &accel_m_s2, valid, uncalibrated_mask);
  }

  PoseCalibrationStatus status(Side side) const;
  /// Solves what was found. Refuses (ok false, message) when a required side lacks a hold or a unit
  /// is out of tolerance, naming the side and the unit.
  PoseCalibrationResult finish() const;
  void reset();

  const PoseCalibrationParams &params() const { return params_; }

 private:
  static constexpr int kMaxChunks = 64;
  struct Chunk {
    double t_begin_s = 0.0;
    double t_end_s = 0.0;
    std::array<Eigen::Vector4d, kSegmentCount> q_sum{};  // sign-aligned (w, x, y, z) sums
    std::array<int, kSegmentCount> count{};
    std::array<Eigen::Vector3d, kSegmentCount> accel_sum{};  // m/s^2, IMU axes
    std::array<int, kSegmentCount> accel_count{};
    std::uint32_t uncalibrated = 0;  // units flagged uncalibrated in any frame of the chunk
  };
  struct Hold {
    double t_begin_s = 0.0;
    double t_end_s = 0.0;
    std::array<Eigen::Quaterniond, kSegmentCount> q_world_from_imu{};
    std::array<bool, kSegmentCount> valid{};
    std::array<double, kSegmentCount> spread_rad{};
    // Up in the unit's axes from its mean accelerometer, where measured.
    std::array<Eigen::Vector3d, kSegmentCount> up_imu{};
    std::array<bool, kSegmentCount> have_up{};
    std::uint32_t uncalibrated = 0;  // units on datasheet scales during the hold
    /// Up in the unit's axes: the accelerometer's when measured, else the fused tilt's.
    Eigen::Vector3d up(std::size_t s, const Eigen::Vector3d &world_up) const {
      return have_up[s] ? up_imu[s] : Eigen::Vector3d(q_world_from_imu[s].conjugate() * world_up);
    }
  };
  struct Run {
    bool active = false;
    double t_begin_s = 0.0;
    double t_last_s = 0.0;
    std::array<Eigen::Quaterniond, kSegmentCount> q_ref{};
    std::array<bool, kSegmentCount> have_ref{};
    // Each unit's turn since the hold began, its gyro integrated (q_start_from_now, IMU frame).
    std::array<Eigen::Quaterniond, kSegmentCount> q_turn{};
    std::array<double, kSegmentCount> spread_rad{};
    std::array<Chunk, kMaxChunks> chunks{};  // ring of closed chunks
    int chunk_head = 0;
    int chunk_count = 0;
    Chunk current{};
  };
  /// Why the last still interval ended (for messages).
  struct Break {
    bool any = false;
    double t_s = 0.0;
    double still_s = 0.0;
    int unit = -1;
    double rate_rad_s = 0.0;
    double spread_rad = 0.0;
  };
  struct SideState {
    PoseCalibrationStage stage = PoseCalibrationStage::WaitingForNPose;
    std::uint64_t frames = 0;
    Run run{};
    bool have_candidate = false;
    Hold candidate{};  // the last accepted hold, the N-pose if the next one is forward
    Hold n_pose{};
    Hold forward{};
    Break longest_break{};         // the longest still interval that ended too short
    Break stillest{};              // the frame whose fastest unit was slowest (never still: why)
    PoseCalibrationStatus last{};  // the last frame's figures, for status()
    int holds = 0;
    std::string_view last_rejection;  // why the last pair of holds was not N -> forward
  };

  void add_frame(Side side, double t_s,
                 const std::array<Eigen::Quaterniond, kSegmentCount> &q_world_from_imu,
                 const std::array<Eigen::Vector3d, kSegmentCount> &gyro_rad_s,
                 const std::array<Eigen::Vector3d, kSegmentCount> *accel_m_s2,
                 const std::array<bool, kSegmentCount> &valid, std::uint32_t uncalibrated_mask);
  void end_run(SideState &st, Side side) const;
  bool close_hold(const Run &run, Hold &hold) const;
  bool is_n_to_forward(const Hold &n, const Hold &f, Side side, std::string_view &why) const;

  PoseCalibrationParams params_;
  double chunk_s_ = 0.05;
  std::array<SideState, 2> sides_{};
  std::array<Model, 2> models_;
  // Per side and segment: orientation in BODY in the N-pose and the forward pose (from the Model),
  // and the turn between them, R^N (R^F)^-1, as axis (BODY) and angle.
  std::array<std::array<Eigen::Quaterniond, kSegmentCount>, 2> q_body_from_segment_n_{};
  std::array<std::array<Eigen::Quaterniond, kSegmentCount>, 2> q_body_from_segment_f_{};
  std::array<std::array<Eigen::Vector3d, kSegmentCount>, 2> turn_axis_body_{};
  std::array<std::array<double, kSegmentCount>, 2> turn_angle_rad_{};
  // Angle between the segment's up directions (body +Y in the segment frame) in the two poses.
  std::array<std::array<double, kSegmentCount>, 2> up_angle_rad_{};
};

}  // namespace gk::skeleton
