// SPDX-License-Identifier: Apache-2.0
// Re-centre (docs/calibration.md "Re-centre"): a quick heading reset of the body frame from one
// still pose, without a full pose calibration. The user stands facing the new forward direction,
// arms hanging (the N-pose), for about 1 s; every unit keeps its mounting q_segment_from_imu, and
// only the heading of q_world_from_body about world up changes (its +Y stays the world's up).
//
// The math. In the N-pose the Model gives every segment's orientation in BODY,
// q_body_from_segment^N (JointAngles::n_pose()). A calibrated unit measures its segment in WORLD,
// q_world_from_segment = q_world_from_imu * q_segment_from_imu^-1, so each arm unit i gives one
// estimate of the body frame, E_i = q_world_from_segment_i * (q_body_from_segment_i^N)^-1. Against
// the frame in use, the residual D_i = E_i * q_world_from_body^-1 is the correction; of it only the
// turn about world up u is taken: the angle d maximising sum_i tr(R_u(d)^T D_i) (a one-angle
// Wahba problem, as the pose calibration's heading), in closed form
//   d = atan2(sum_i u . vee(D_i - D_i^T), sum_i (tr D_i - u^T D_i u)),
// and the new frame is R_u(d) * q_world_from_body. The units used are the upper arm and the forearm
// of both sides (far from the hand's magnetic disturbances, as in the pose calibration); their
// orientations are averaged over the window (sign-aligned quaternion mean).
//
// Refusals, each naming the side and unit with figures: a side without pose calibration; a unit
// that turned more than max_spread_rad within the window (the user moved); an arm not hanging (its
// segment's up direction farther than max_tilt_rad from the N-pose's); units whose headings
// disagree by more than max_disagreement_rad. add() does not allocate; finish() does (messages).
#pragma once

#include "skeleton/model.hpp"
#include "skeleton/solver.hpp"

#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <optional>
#include <string>

namespace gk::skeleton {

struct RecentreParams {
  /// Length of the still window, s (the user holds the pose about this long).
  double duration_s = 1.0;
  /// Largest turn of a unit within the window, from the window's first orientation, rad. The
  /// fused orientation, not the gyro rate, is judged: an uncorrected gyro bias turns the rate but
  /// not the orientation, which the accelerometer and magnetometer hold.
  double max_spread_rad = 4.0 * 3.14159265358979323846 / 180.0;
  /// Largest angle between a segment's measured up direction and the N-pose's, rad.
  double max_tilt_rad = 25.0 * 3.14159265358979323846 / 180.0;
  /// Largest heading disagreement of one unit with the combined answer, rad.
  double max_disagreement_rad = 25.0 * 3.14159265358979323846 / 180.0;
  /// Up in the world frame of q_world_from_imu (ENU: +Z).
  Eigen::Vector3d world_up{0.0, 0.0, 1.0};
};

/// Empty when @p params is usable, else a message naming the bad field.
std::optional<std::string> validate(const RecentreParams &params);

/// The units whose heading the re-centre uses (per side).
inline constexpr std::array<Segment, 2> kRecentreUnits = {Segment::UpperArm, Segment::Forearm};

struct RecentreUnit {
  bool used = false;
  double spread_rad = 0.0;   ///< largest turn within the window
  double tilt_rad = 0.0;     ///< angle of the segment's up direction from the N-pose's
  double heading_rad = 0.0;  ///< this unit's own correction about world up
};

struct RecentreResult {
  bool ok = false;
  std::string message;  ///< empty when ok; else every problem, one per line
  /// The correction about world up, rad, counter-clockwise seen from above (right-handed about
  /// world up): q_world_from_body_new = R_up(correction) * q_world_from_body_old.
  double correction_rad = 0.0;
  /// The change of the direction the user faces, clockwise from world +Y (north for ENU), rad: the
  /// heading convention of PoseCalibrationResult::heading_rad (= -correction_rad).
  double heading_change_rad = 0.0;
  /// Per side (indexed by Side): the side's new calibration (mountings unchanged).
  std::array<bool, 2> side_used{};
  std::array<SideCalibration, 2> calibration{};
  std::array<std::array<RecentreUnit, kRecentreUnits.size()>, 2> units{};
};

class Recentre {
 public:
  /// @p models: the sides' Models (for the N-pose); @p calibrations: the sides' calibrations in
  /// use, nullopt for a side without one (it is left alone). Throws std::invalid_argument with
  /// validate()'s message on bad params.
  Recentre(const std::array<const Model *, 2> &models,
           const std::array<std::optional<SideCalibration>, 2> &calibrations,
           const RecentreParams &params = {});

  /// Feeds one frame of one side: t_s any monotonic time in seconds (the device clock);
  /// q_world_from_imu from the fusion; valid false for units without a usable orientation. Frames
  /// after the side's window is full are ignored. No allocation.
  void add(Side side, double t_s,
           const std::array<Eigen::Quaterniond, kSegmentCount> &q_world_from_imu,
           const std::array<bool, kSegmentCount> &valid);

  /// True when every calibrated side has seen duration_s of frames.
  bool complete() const;
  /// Solves from the window. Refuses (ok false, message) as described at the top of this file.
  RecentreResult finish() const;

  const RecentreParams &params() const { return params_; }

 private:
  struct UnitWindow {
    Eigen::Quaterniond q_first = Eigen::Quaterniond::Identity();
    Eigen::Vector4d q_sum = Eigen::Vector4d::Zero();  // sign-aligned (w, x, y, z) sum
    int count = 0;
    int invalid = 0;
    double spread_rad = 0.0;
  };
  struct SideWindow {
    bool active = false;  // the side has a calibration
    bool started = false;
    double t_first_s = 0.0;
    double t_last_s = 0.0;
    std::array<UnitWindow, kRecentreUnits.size()> units{};
  };

  RecentreParams params_;
  std::array<std::optional<SideCalibration>, 2> calibrations_;
  std::array<std::array<Eigen::Quaterniond, kRecentreUnits.size()>, 2> q_body_from_segment_n_{};
  std::array<SideWindow, 2> sides_{};
};

}  // namespace gk::skeleton
