// SPDX-License-Identifier: Apache-2.0
// Gyro gain and bias from the still holds of a calibration run.
//
// The paper's gyro model (eq. 1) has a bias only; the MPU9250 also has a sensitivity tolerance of
// +-3 % and a cross-axis sensitivity of +-2 % per axis, which a QEKF integrates into orientation
// error on every turn. Both are observable from a run of still holds in many orientations, the
// same run the ellipsoid fits take (eqs. 5-8): at each hold the calibrated gravity and field give
// the unit's orientation (TRIAD), so the rotation between two consecutive holds is known, and the
// gyro integrated between them with calibrated = C (v - b) must reproduce it. b is the mean rate
// over all rest samples (eq. 9); C (scale and cross-axis, 9 numbers) comes from Gauss-Newton over
// the rotation residuals of every pair of consecutive holds.
//
// GyroGainRecorder collects what the fit needs while the run goes on, in buffers sized once (no
// allocation per sample); fit_gyro_gain() runs the fit once the accel and mag corrections are
// known.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "calibration/sensor_model.hpp"

namespace gk::calibration {

/// One still hold of a calibration run: a run of consecutive rest samples in the gyro log.
struct GyroHold {
  std::size_t begin = 0;                                ///< first sample, index into the log
  std::size_t end = 0;                                  ///< one past the last sample
  Eigen::Vector3d accel_sum = Eigen::Vector3d::Zero();  ///< sum of nominal accel, m/s^2
  Eigen::Vector3d mag_sum = Eigen::Vector3d::Zero();    ///< sum of nominal mag, uT
  /// Samples were lost (non-finite, saturated gyro, bad time step, full log) between the
  /// previous hold and this one: the rotation from the previous hold is not integrable.
  bool follows_gap = false;

  std::size_t samples() const { return end - begin; }
};

/// What a calibration run leaves for the fit, as spans over the recorder's buffers.
struct GyroGainInput {
  /// Nominal gyro of every sample, rad/s (IMU frame, no correction applied).
  std::span<const Eigen::Vector3f> gyro_rad_s;
  /// Time from the previous sample to this one, s (same length as gyro_rad_s). The rotation
  /// from sample i to i + 1 is integrated as gyro[i] * dt[i + 1].
  std::span<const float> dt_s;
  std::span<const GyroHold> holds;  ///< in time order, long enough to be used (see params)
  /// Sum of the nominal gyro over all rest samples (short rests included) and their count: the
  /// static bias of eq. 9.
  Eigen::Vector3d rest_gyro_sum_rad_s = Eigen::Vector3d::Zero();
  std::size_t rest_samples = 0;
};

struct GyroGainFitParams {
  std::size_t min_holds = 6;  ///< usable holds needed (at least 5 pairs: 15 equations, 9 unknowns)
  int max_iterations = 6;     ///< Gauss-Newton iterations (converges in 2-3 from C = I)
  /// Largest accepted |C - I| (Frobenius). The MPU9250 tolerances give at most ~0.1; a larger
  /// value means wrong holds (moved during a hold) or a wrong accel/mag calibration.
  double max_gain_deviation = 0.3;
  /// Largest accepted RMS rotation residual per hold pair after the fit, rad. Default 3 deg; the
  /// simulated default errors leave 0.2-0.9 deg (TRIAD noise of the holds, soft-iron residue).
  double max_residual_rms_rad = 3.0 * kRadPerDeg;
  /// Largest accepted static bias per axis, rad/s (MPU9250 zero-rate offset +-5 deg/s, doubled).
  double max_bias_rad_s = 10.0 * kRadPerDeg;
};

struct GyroGainFitResult {
  bool ok = false;
  std::string message;    ///< empty when ok; otherwise why not, with figures
  SensorCorrection gyro;  ///< C and b (rad/s): calibrated = C (v - b); identity/zero if not ok
  double residual_rms_rad = 0.0;  ///< RMS rotation residual per hold pair after the fit, rad
  double initial_residual_rms_rad = 0.0;  ///< the same with C = I (bias removed), rad
  std::size_t holds = 0;                  ///< holds used
  std::size_t pairs = 0;                  ///< consecutive pairs behind the fit
  int iterations = 0;
};

/// TRIAD: the rotation taking IMU-frame vectors into a local East-North-Up frame built from a
/// calibrated specific force (up) and field (north, tilted by the dip). Rows: east, north, up.
Eigen::Matrix3d triad_world_from_imu(const Eigen::Vector3d &accel_m_s2,
                                     const Eigen::Vector3d &mag_uT);

/// Fits C and b from a run. accel and mag are the unit's fitted corrections (the mag one in the
/// accel frame, i.e. aligned). Refuses, with the reason: fewer than min_holds usable holds or no
/// consecutive pair, no rest samples, lengths that differ, holds out of the log's range,
/// non-finite data or time steps that are not positive, a bias or gain outside the plausible
/// range, a residual above max_residual_rms_rad. Offline: allocates.
GyroGainFitResult fit_gyro_gain(const GyroGainInput &input, const SensorCorrection &accel,
                                const SensorCorrection &mag, const GyroGainFitParams &params = {});

struct GyroGainRecorderParams {
  std::size_t max_samples = 12000;    ///< gyro log capacity (e.g. 120 s at 100 Hz), reserved
  std::size_t max_holds = 256;        ///< hold capacity, reserved
  std::size_t min_hold_samples = 20;  ///< a rest run shorter than this is no hold (bias only)
};

/// Collects the gyro log and the holds of one unit during a calibration run. add() does not
/// allocate: the buffers are reserved at construction; when the log is full, later samples are
/// not logged (full() is true) and later holds are not recorded.
class GyroGainRecorder {
 public:
  explicit GyroGainRecorder(const GyroGainRecorderParams &params = {});

  /// One sample: nominal gyro, accel and mag, the time since the previous sample, whether the
  /// unit is at rest at it (e.g. CalibrationSession::progress().at_rest after adding it), and
  /// whether it is usable (finite, gyro not saturated, dt valid). An unusable sample ends the
  /// current hold and breaks the chain of integrable holds.
  void add(const Eigen::Vector3d &gyro_rad_s, const Eigen::Vector3d &accel_m_s2,
           const Eigen::Vector3d &mag_uT, double dt_s, bool at_rest, bool usable);

  /// The fit's input (a hold in progress is included once it is long enough). The spans stay
  /// valid until the next add() or reset().
  GyroGainInput input() const;
  std::size_t samples() const { return gyro_.size(); }
  /// Holds recorded so far, the one in progress included once it is long enough.
  std::size_t holds() const { return holds_.size(); }
  bool full() const { return gyro_.size() >= params_.max_samples; }
  void reset();
  const GyroGainRecorderParams &params() const { return params_; }

 private:
  GyroGainRecorderParams params_;
  std::vector<Eigen::Vector3f> gyro_;
  std::vector<float> dt_;
  std::vector<GyroHold> holds_;
  GyroHold run_;  // the rest run in progress
  bool in_run_ = false;
  bool run_recorded_ = false;  // run_ is holds_.back(), kept up to date
  bool gap_ = false;           // samples lost since the last recorded hold
  Eigen::Vector3d rest_gyro_sum_ = Eigen::Vector3d::Zero();
  std::size_t rest_samples_ = 0;
};

}  // namespace gk::calibration
