// SPDX-License-Identifier: Apache-2.0
// The arm-hand solver of one side: from each unit's orientation to joint angles and the poses of
// every joint and fingertip in the body frame (paper section 3.3.2, eqs. 23-25).
//
// Per frame, for every segment s in parent-first order:
//   1. measured segment orientation in BODY: M_s = q_body_from_world * q_world_from_imu *
//      q_segment_from_imu^-1 (mounting and body frame from pose calibration, pose_calibration.hpp);
//   2. relative orientation to the already solved parent (eq. 23): Q_s = R_parent^-1 M_s;
//   3. projection onto the joint's DOFs: a closed-form start (Tait-Bryan angles about the joint's
//      own axes, or the twist about a hinge axis) refined by a few Gauss-Newton steps on a
//      weighted orientation error that trusts the measured tilt (gravity direction, from the
//      accelerometers) more than the measured heading (from the magnetometers). The joint
//      constraints then carry the heading from the parent to the child: a phalanx whose
//      magnetometer is disturbed cannot twist its finger, because its hinge leaves it no DOF about
//      which the disturbance could act that the gravity direction does not pin down;
//   4. the unclamped solved orientation F_s = F_parent * J_s(theta) becomes the parent of the next
//      joints; with LimitMode::Clamp the reported orientation is R_s = R_parent *
//      J_s(clamp(theta)), i.e. forward kinematics of the clamped angles. Children keep the angles
//      solved against the unclamped parent: a joint held x past its limit turns every segment below
//      it rigidly by the clamp's rotation (angle <= x) and no other segment at all, and the
//      estimate stays continuous when a joint sweeps through its limit. (Solving the children
//      against the clamped parent, as before 0.9.0, bends them to make up for the clamp and, with a
//      distrusted unit, let its heading-offset filter integrate the residual the clamp left: it
//      wound up by tens of degrees and threw the elbow from limit to limit,
//      tests/skeleton/limits_test.cpp);
// then forward kinematics (eqs. 24-25) gives every joint's pose, composed from the solved
// orientations (what skeleton::forward_kinematics(result.q) gives, without recomputing them).
//
// Heading where the magnetometer is disturbed (the paper leaves it out): the joint weighting
// alone cannot keep a disturbed hand's heading out of the wrist, whose deviation axis is vertical
// when the palm is level. A unit flagged SolverInput::heading_disturbed (the fusion's
// MAG_DISTURBED) is distrusted for disturbed_hold_s and gets a heading offset
// (SolverState::heading_offset_rad, about BODY up) that follows the heading part of its
// joint-constraint residual (of the unclamped solution, so that a clamp never feeds it): the
// forearm's heading reaches the hand and the fingers wherever the joints pin it, and is kept
// (carried by the gyro-driven changes of the fused orientation) wherever they cannot. The offset
// returns to zero once the unit is trusted again.
//
// Speed (BM_SkeletonSolveBothSides, docs/joint-angles.md "Cost of a solve"): the angles are
// carried as cos/sin pairs of their halves, the scalar and axis parts of each axis rotation. The
// closed-form start reads them off the relative quaternion (no asin/atan2 chains), each
// Gauss-Newton step turns them by a Taylor-series sin/cos (fast_trig::turn_sincos), the error is
// the chordal 2 vec(q) (same fixed point as the Log map, no atan2), and the heading weighting
// W = I + (lambda - 1) g g^T enters as dot products. The limits are tested on the pairs; one
// atan2 per angle, fast_trig's polynomial (1e-15 rad), reports it after the segment loop. No libm
// call per frame; SolveResult::constraint_residual_rad() is formed on demand. The work is laid
// out for the processor's overlap: step 1 for every unit first (no unit waits for another), the
// chain of steps 2-4 a level of the tree at a time (the five finger bases, then the five middle
// phalanges, ...: a level's segments do not wait for each other), and the positions, DOF axes and
// reported joints after the chain, from one rotation matrix per segment.
//
// Bad input: a unit whose orientation is missing, not finite or not of unit norm (or whose mounting
// is unknown) does not stop the solve. Its joint angles are held at their last solved values (the
// DIP of a finger whose distal unit is missing follows its PIP by the anatomical coupling) and
// flagged; its children are solved relative to the held orientation.
//
// Model/Data split: the Solver keeps a copy of the constant Model, its Params and the calibration;
// SolverState is what carries from frame to frame (held angles); SolveResult is written per call.
// solve() never allocates.
#pragma once

#include "skeleton/model.hpp"

#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <optional>
#include <string>

namespace gk::skeleton {

/// Tuning of the solver. Angles in radians.
struct SolverParams {
  /// A quaternion whose norm differs from 1 by more than this is refused (the unit is flagged);
  /// within it the quaternion is normalised.
  double unit_norm_tolerance = 1e-3;
  /// 1-sigma error of a unit's measured tilt (rotation about horizontal axes), rad. The QEKF's
  /// tilt follows the accelerometer and is good to a few tenths of a degree.
  double tilt_sigma_rad = 0.5 * 3.14159265358979323846 / 180.0;
  /// 1-sigma error of the measured heading (rotation about the vertical) of the arm units (upper
  /// arm, forearm), rad: far from the hand, their magnetometers see the earth field.
  double arm_heading_sigma_rad = 1.0 * 3.14159265358979323846 / 180.0;
  /// Same for the hand unit, rad. Larger: a magnet or steel tool in the hand disturbs it, and the
  /// wrist's two DOF then carry the heading from the forearm.
  double hand_heading_sigma_rad = 5.0 * 3.14159265358979323846 / 180.0;
  /// Same for the thumb and finger units, rad. Not much larger than the tilt's: with the palm
  /// near level an MCP's abduction axis is near vertical, so its abduction is mostly the unit's
  /// heading, and a heading weight lambda = (tilt / heading sigma)^2 lets a tilt error e pass into
  /// abduction up to e / (2 sqrt(lambda)) (10x at 10 deg, 3x at 3 deg). The independent arm-hand
  /// check (tests/eval/independent) measured 1.55 -> 0.91 deg joint RMSE for 10 -> 3 deg; the
  /// hinges still carry the hand's heading where a finger unit is flagged disturbed.
  double finger_heading_sigma_rad = 3.0 * 3.14159265358979323846 / 180.0;
  /// Heading sigma of a unit whose SolverInput::heading_disturbed is set this frame, rad (the
  /// larger of this and the unit's own sigma is used). The engine sets the flag from the fusion's
  /// GK_UNIT_FLAG_MAG_DISTURBED: the field at the unit is off its learned norm or dip, so its
  /// heading is the gyro's since then or, before the fusion noticed, partly the disturbance's.
  double disturbed_heading_sigma_rad = 30.0 * 3.14159265358979323846 / 180.0;
  /// How well the joint constraint must see a distrusted unit's heading before the heading is
  /// given up: with s = |P g| the heading's share in the directions the joint cannot turn about
  /// (0 for a hinge or elbow flexion axis held vertical, 1 for a horizontal hinge), the heading
  /// weight goes from the unit's own to the distrusted one, and the heading offset follows, by
  /// s^2 / (s^2 + s0^2), s0 = this. Below s0 the constraint's heading r / s is mostly the joint's
  /// model error r (the independent check's case (d): r = 1 deg at the elbow, s = 0.04).
  double disturbed_observability_min = 0.1;
  /// The same rule for a trusted unit's own heading weight (0: off, lambda from its sigma
  /// always): 1 - lambda is scaled by s^2 / (s^2 + s0^2), s0 = this. Where the joint barely sees
  /// the heading (s ~ sqrt(lambda)), the weighted step turned the joint's ~1 deg tilt and model
  /// residual into the angles up to 1 / (2 sqrt(lambda)) times (5x for the hand's 5 deg: the
  /// independent check's wrist "jumps" of 2.5-4.1 deg, the hand fused within 1.2 deg); s0 = 0.05
  /// bounds that gain to about 2. Independent check (a), seeds 1/2/3: RMSE 0.91/0.76/0.80 ->
  /// 0.73/0.66/0.66 deg, worst no-jump +3.8/+4.1/+2.5 -> +1.8/+1.8/+1.3 deg. Cost: with the
  /// magnet on the hand (gk_eval_pipeline), a heading error the fusion does not flag is rejected
  /// less where s is small: joint angles 1.064/1.134/1.183 -> 1.070/1.151/1.281 deg (0.1: better
  /// still on the check, 1.078/1.171/1.332 with the magnet).
  double heading_observability_min = 0.05;
  /// A unit stays distrusted this long after its heading_disturbed flag clears, s: the fusion's
  /// heading is still wrong after a disturbance (it re-converges on the field slowly), and a
  /// disturbed field passes the fusion's norm/dip test now and then.
  double disturbed_hold_s = 5.0;
  /// Time constant with which a distrusted unit's heading offset follows the joint constraints,
  /// s (see SolverState::heading_offset_rad).
  double heading_track_tau_s = 1.0;
  /// Time constant with which the offset returns to zero once the unit is trusted again, s.
  double heading_release_tau_s = 5.0;
  /// Gauss-Newton refinements per joint after the closed-form start (0: projection only).
  /// One step leaves the weighted optimum within what the measurements tell (eval: 3.85 vs 3.84 mm
  /// fingertip with two), and the heading offsets iterate across frames anyway.
  int iterations = 1;
  /// What the model's joint limits do (docs/joint-angles.md "Limits and modes"): Clamp reports
  /// every angle within its limit and the segments below a clamped joint turned with it, Measure
  /// reports the angles as solved and only flags those beyond their limits. Both modes solve the
  /// same unclamped chain, so they carry the same SolverState.
  LimitMode limit_mode = LimitMode::Clamp;
  /// DIP flexion = this * PIP flexion for a finger whose distal unit is missing (the DIP-PIP
  /// coupling of the extrinsic flexors, about 2/3).
  double dip_from_pip_ratio = 2.0 / 3.0;
};

/// Empty when @p params is usable, else a message naming the bad field.
std::optional<std::string> validate(const SolverParams &params);

/// What pose calibration found for one side (pose_calibration.hpp), or what a stored calibration
/// restores: the body frame in the fusion's world frame and every unit's mounting.
struct SideCalibration {
  /// BODY in WORLD (the frame of q_world_from_imu, ENU for the fusion stage).
  Eigen::Quaterniond q_world_from_body = Eigen::Quaterniond::Identity();
  /// Each unit's orientation on its segment, indexed by Segment.
  std::array<Eigen::Quaterniond, kSegmentCount> q_segment_from_imu{};
  /// False for a unit whose mounting is unknown: its segment is never measured.
  std::array<bool, kSegmentCount> unit_calibrated{};

  /// Body frame = world frame and every unit calibrated with the identity mounting: the solver then
  /// takes q_body_from_segment directly (tests, ground-truth input).
  static SideCalibration identity();
};

/// Empty when every quaternion of @p calibration is finite and of unit norm (within 1e-6), else a
/// message naming the unit.
std::optional<std::string> validate(const SideCalibration &calibration);

/// One frame of one side's unit orientations.
struct SolverInput {
  /// Timestamp of the sensor frame these orientations come from (host clock), ns.
  std::int64_t t_ns = 0;
  /// q_world_from_imu of each unit (Hamilton, unit norm), indexed by Segment.
  std::array<Eigen::Quaterniond, kSegmentCount> q_world_from_imu{};
  /// False: the unit sent nothing usable this frame (its orientation is ignored).
  std::array<bool, kSegmentCount> valid{};
  /// True: the unit's heading is not to be trusted this frame (its fusion flags the magnetic
  /// field as disturbed); the solver then weights it with SolverParams::disturbed_heading_sigma_rad
  /// and the joint constraints carry the heading from the parent.
  std::array<bool, kSegmentCount> heading_disturbed{};
};

enum class SegmentStatus : std::uint8_t {
  Measured = 0,     ///< the unit's orientation was used this frame
  Held = 1,         ///< no usable orientation: the joint angles are the last solved ones
  Coupled = 2,      ///< no usable orientation: angles from a neighbour (DIP from PIP)
  Unavailable = 3,  ///< never measured since reset(): angles are the forward pose (zeros)
};
std::string_view segment_status_name(SegmentStatus status);

/// Everything one solve writes. Fixed size: no allocation.
struct SolveResult {
  std::int64_t t_ns = 0;  ///< copied from SolverInput::t_ns
  JointAngles q{};        ///< joint angles, rad, within the limits in LimitMode::Clamp
  Data pose{};            ///< segment and joint poses in BODY (positions m, q_body_from_joint)
  std::array<SegmentStatus, kSegmentCount> segment_status{};
  /// The angle comes from two measured segments (the segment and its parent, or the torso).
  std::array<bool, kDofCount> dof_valid{};
  /// The angle was clamped to a limit this frame (LimitMode::Clamp only).
  std::array<bool, kDofCount> dof_at_limit{};
  /// The solved angle lies outside its limit this frame: in LimitMode::Measure reported as is, in
  /// LimitMode::Clamp clamped (then the same as dof_at_limit).
  std::array<bool, kDofCount> dof_beyond_limit{};
  /// The joint's pose rests only on measured segments (the joint's segment and its ancestors).
  std::array<bool, kJointCount> joint_valid{};
  /// Each segment's unclamped solved orientation, q_body_from_segment: what its children are
  /// solved against. pose.q_body_from_segment[s] (the reported one) is the same unless
  /// LimitMode::Clamp clamped a DOF from the shoulder down to s.
  std::array<Eigen::Quaterniond, kSegmentCount> q_body_from_segment_unclamped{};
  /// Each measured segment's measured orientation, q_body_from_segment: its unit's
  /// q_world_from_imu through the body frame and its mounting (before any heading offset);
  /// identity when segment_status[s] is not Measured.
  std::array<Eigen::Quaterniond, kSegmentCount> q_body_from_segment_measured{};
  int measured_segments = 0;
  /// Every segment measured and every joint valid.
  bool all_valid() const { return measured_segments == kSegmentCount; }
  /// Angle between segment @p s's measured and unclamped solved orientations, rad, in [0, pi] (0
  /// when not measured): what the joint constraints removed (disturbance, mounting error, model
  /// error). The reported orientation pose.q_body_from_segment[s] is never farther from the
  /// measured one than this plus the limit excesses |theta - clamp(theta)| of the DOFs from the
  /// shoulder down to s (0 in LimitMode::Measure): docs/joint-angles.md "Limits and modes".
  /// Formed on demand from the two orientations above (one atan2): the solve never needs it.
  double constraint_residual_rad(Segment s) const;
};

/// What carries from one frame to the next.
struct SolverState {
  JointAngles q_last{};                    ///< last solved angles (unclamped), rad
  std::array<bool, kSegmentCount> seen{};  ///< the segment has been measured since reset()
  /// Heading correction of each unit, rad: a rotation about BODY up applied to its measured
  /// orientation. Zero for trusted units. While a unit is distrusted (heading_disturbed, and
  /// disturbed_hold_s after), the offset follows the heading part of the joint-constraint residual
  /// with heading_track_tau_s: where the joints pin the heading (a finger hinge whose axis is not
  /// vertical, the wrist when the hand is not level) it converges to the parent's heading; where
  /// they cannot (a wrist deviation axis held vertical) it is kept, and the measured orientation's
  /// changes, which come from the gyro while the fusion rejects the field, carry it on.
  std::array<double, kSegmentCount> heading_offset_rad{};
  /// Time since the unit's heading_disturbed flag was last set, s (large: never).
  std::array<double, kSegmentCount> disturbed_age_s{};
  std::int64_t last_t_ns = 0;  ///< SolverInput::t_ns of the previous solve
  bool has_last_t = false;
};

class Solver {
 public:
  /// Throws std::invalid_argument with validate()'s message on bad params.
  explicit Solver(const Model &model, const SolverParams &params = {});

  /// Installs the calibration. Returns validate()'s message and keeps the old one on bad input.
  std::optional<std::string> set_calibration(const SideCalibration &calibration);
  const SideCalibration &calibration() const { return calibration_; }

  /// Solves one frame into @p out. No allocation; never throws.
  void solve(const SolverInput &input, SolveResult &out);

  /// Forgets the held angles (the next frame starts from the forward pose for missing units).
  void reset();

  const Model &model() const { return model_; }
  const SolverParams &params() const { return params_; }
  const SolverState &state() const { return state_; }
  void set_state(const SolverState &state) { state_ = state; }

 private:
  /// What solve() needs per joint, derived once from the Model and Params (VQF's Coefficients).
  struct JointCoefficients {
    /// The orthonormal basis B = [a0, a1, a0 x a1] (2 DOF) or [a0, a1, +-a2] (3 DOF) as a
    /// rotation q_basis: B^T R B, the joint rotation in the axes' own coordinates, is the rotation
    /// matrix of q_basis^-1 q q_basis, whose vector part is this matrix, R(q_basis)^T, times q's.
    Eigen::Matrix3d r_basis_from_joint = Eigen::Matrix3d::Identity();
    double third_sign = 1.0;                               ///< -1: a2 was negated (3 DOF)
    Eigen::Vector3d axis_cross = Eigen::Vector3d::Zero();  ///< a0 x a1 (2 DOF)
    std::array<double, kMaxJointDofs> lower_half_cos{};    ///< cos, sin of half of each limit
    std::array<double, kMaxJointDofs> lower_half_sin{};
    std::array<double, kMaxJointDofs> upper_half_cos{};
    std::array<double, kMaxJointDofs> upper_half_sin{};
    /// theta < lower exactly when sin(theta / 2) < this, for theta in [-pi, pi] (a solved
    /// angle): sin(lower / 2), or -infinity for a limit at or below -pi. Likewise above.
    std::array<double, kMaxJointDofs> below_if_half_sin_under{};
    std::array<double, kMaxJointDofs> above_if_half_sin_over{};
    double heading_weight = 1.0;            ///< (tilt sigma / heading sigma)^2
    double disturbed_heading_weight = 1.0;  ///< the same while SolverInput flags the heading
  };

  Model model_;
  SolverParams params_;
  SideCalibration calibration_;
  SolverState state_;
  std::array<JointCoefficients, kSegmentCount> coeffs_{};
  std::array<bool, kJointCount> site_at_origin_{};  // the joint sits at its segment's origin
  /// The segments by their depth in the tree (the shoulder's first, then the elbow's, the wrist's,
  /// the five finger and thumb bases, ...), parents before children: solve()'s chain order.
  std::array<std::uint8_t, kSegmentCount> order_{};
};

/// Projection of a relative rotation onto a joint's axes (exposed for tests): the angles theta
/// with q_parent_from_child ~ R(axis[0], theta[0]) * ... * R(axis[n-1], theta[n-1]). Exact for
/// rotations the joint can make; otherwise the closed-form start: Tait-Bryan angles about the
/// axes (completed by their cross product for n = 2), or the twist about the axis for n = 1.
/// Axes must be unit and mutually orthogonal (as every joint of the Model has).
void project_onto_axes(const Eigen::Quaterniond &q_parent_from_child, const SegmentInfo &joint,
                       std::array<double, kMaxJointDofs> &theta_rad);

}  // namespace gk::skeleton
