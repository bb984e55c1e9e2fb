// SPDX-License-Identifier: Apache-2.0
// Online gyro calibration (paper eq. 9): a rest detector that runs all the time, not only at start,
// and a per-unit bias estimator that averages the gyro whenever the unit is at rest.
//
// The paper keeps the glove still before use and takes the mean gyro as the bias. Here the same
// mean is taken at every rest period during use, so the bias follows temperature drift.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace gk::calibration {

/// Tuning of the rest detector. Rest is declared when, over the last window_s, (1) the mean gyro
/// minus the caller's reference is below the caller's rate threshold in norm (the bias estimator
/// passes zero and GyroBiasParams::max_bias_rad_s: only a plausibility bound, since an unknown
/// bias moves the mean but nothing else), (2) the gyro's standard deviation (square root of the
/// trace of its window covariance) is below gyro_std_threshold_rad_s, (3) the accelerometer's
/// standard deviation is below accel_std_threshold_m_s2, (4) the norm of the mean accelerometer is
/// within accel_norm_tolerance_m_s2 of gravity_m_s2 (no sustained linear acceleration), and (5) the
/// direction of gravity in the IMU frame, the mean accelerometer of the window's older half
/// against its newer half, turns slower than tilt_rate_threshold_rad_s; and all of them have held
/// for min_rest_s more. (2)-(5) are what a gyro bias cannot fake: a bias shifts the gyro's mean,
/// never its spread nor the accelerometer (docs/calibration.md, "What counts as still").
struct RestDetectorParams {
  double sample_rate_hz = 200.0;  ///< input rate, Hz
  double window_s = 0.25;         ///< statistics window, s
  double min_rest_s = 0.25;       ///< the conditions must hold this long past a full window, s
  /// |mean gyro - reference| limit, rad/s, of update(gyro, accel) (the two-argument form, e.g.
  /// select_rest_samples on calibrated rates). Default 2 deg/s: a hand held still rotates less.
  double gyro_rate_threshold_rad_s = 2.0 * 3.14159265358979323846 / 180.0;
  /// Gyro window standard deviation limit, rad/s. Default 1 deg/s: about 2.5x the MPU9250 noise
  /// at 1 kHz (0.01 deg/s/sqrt(Hz) * sqrt(500 Hz) per axis, sqrt(3) for the norm).
  double gyro_std_threshold_rad_s = 1.0 * 3.14159265358979323846 / 180.0;
  /// Accelerometer window standard deviation limit, m/s^2. Default 0.3: about 2.5x the noise at
  /// 1 kHz (300 ug/sqrt(Hz)); tremor of a resting hand stays below it.
  double accel_std_threshold_m_s2 = 0.3;
  /// | |mean accel| - gravity_m_s2 | limit, m/s^2 (0: off). Default 3.0: wide enough for an
  /// accelerometer on its datasheet scales (MPU9250: +-3 % sensitivity and +-80 mg offset per
  /// axis, 1.7 m/s^2 at worst; the simulator draws up to 8 % and 0.9 m/s^2 per axis, 2.3 m/s^2),
  /// narrow enough to refuse a sustained push of a third of g.
  double accel_norm_tolerance_m_s2 = 3.0;
  /// Gravity, m/s^2 (for accel_norm_tolerance_m_s2).
  double gravity_m_s2 = 9.81;
  /// Limit of the turn of gravity's direction in the IMU frame over the window, rad/s (0: off):
  /// the angle between the mean accelerometer of the window's older and newer halves over the
  /// time between their centres (window_s / 2). Default 2 deg/s: 5x its noise at 100 Hz
  /// (0.4 deg/s per horizontal axis with a 0.25 s window); a steady turn about a horizontal axis
  /// at 3 deg/s has the small gyro and accelerometer spreads of a hold and is refused here.
  double tilt_rate_threshold_rad_s = 2.0 * 3.14159265358979323846 / 180.0;
};

/// Values derived once from RestDetectorParams.
struct RestDetectorCoefficients {
  std::size_t window_samples = 1;
  std::size_t min_rest_samples = 0;
  static RestDetectorCoefficients from(const RestDetectorParams &params);
};

/// All that changes per sample. The ring buffers are sized once, at construction.
struct RestDetectorState {
  std::vector<Eigen::Vector3d> gyro_window;   ///< ring buffer, rad/s
  std::vector<Eigen::Vector3d> accel_window;  ///< ring buffer, m/s^2
  std::size_t next = 0;                       ///< ring write position
  std::size_t filled = 0;                     ///< samples in the window (<= window_samples)
  Eigen::Vector3d gyro_sum = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_sum_sq = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_sum = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_sum_sq = Eigen::Vector3d::Zero();
  /// Sum of the window's older half (its window_samples / 2 oldest samples), m/s^2; valid when
  /// the window is full.
  Eigen::Vector3d accel_old_sum = Eigen::Vector3d::Zero();
  std::size_t quiet_samples = 0;  ///< consecutive samples with all conditions met
  bool at_rest = false;
};

/// Window statistics of the last update, for diagnostics and tests.
struct RestStatistics {
  Eigen::Vector3d gyro_mean_rad_s = Eigen::Vector3d::Zero();
  double gyro_std_rad_s = 0.0;
  double accel_std_m_s2 = 0.0;
  double accel_norm_m_s2 = 0.0;  ///< norm of the window's mean accelerometer
  double tilt_rate_rad_s = 0.0;  ///< turn rate of gravity's direction (RestDetectorParams (5))
  /// Which condition failed at the last update, for "why not still" messages.
  enum class Failure : std::uint8_t {
    None,         ///< all held (at rest once min_rest_s passed)
    Filling,      ///< the window is not full yet
    Rate,         ///< (1) mean rate above the threshold
    GyroSpread,   ///< (2)
    AccelSpread,  ///< (3)
    AccelNorm,    ///< (4)
    Tilt,         ///< (5)
    Invalid,      ///< a non-finite sample
  };
  Failure failure = Failure::Filling;
};

class RestDetector {
 public:
  explicit RestDetector(const RestDetectorParams &params = {});

  /// Feeds one sample; returns true while the unit is at rest. gyro_bias_rad_s is subtracted from
  /// the window mean for condition (1); rate_threshold_rad_s replaces the Params threshold (the
  /// bias estimator widens it while it does not know the bias yet). No allocation.
  bool update(const Eigen::Vector3d &gyro_rad_s, const Eigen::Vector3d &accel_m_s2,
              const Eigen::Vector3d &gyro_bias_rad_s, double rate_threshold_rad_s);
  bool update(const Eigen::Vector3d &gyro_rad_s, const Eigen::Vector3d &accel_m_s2) {
    return update(gyro_rad_s, accel_m_s2, Eigen::Vector3d::Zero(),
                  params_.gyro_rate_threshold_rad_s);
  }

  bool at_rest() const { return state_.at_rest; }
  /// Mean of the gyro over the current window, rad/s (the window is all rest when at_rest()).
  Eigen::Vector3d window_gyro_mean() const;
  /// Mean of the accelerometer over the current window, m/s^2.
  Eigen::Vector3d window_accel_mean() const;
  const RestStatistics &statistics() const { return stats_; }
  const RestDetectorParams &params() const { return params_; }
  const RestDetectorCoefficients &coefficients() const { return coeffs_; }
  const RestDetectorState &state() const { return state_; }
  void reset();

 private:
  void recompute_sums();

  RestDetectorParams params_;
  RestDetectorCoefficients coeffs_;
  RestDetectorState state_;
  RestStatistics stats_;
};

/// Tuning of the gyro bias estimator.
struct GyroBiasParams {
  RestDetectorParams rest;
  /// Time constant of the bias low-pass during long rests, s. The estimate is the plain mean of
  /// the rest samples until it holds tau_s of them, then an exponential moving average.
  double tau_s = 4.0;
  /// Largest plausible bias, norm, rad/s: the rest detector's rate threshold about zero, always
  /// (not about the estimate: a wrong estimate must not lock the detector out of the rests that
  /// would correct it). Default 10 deg/s: the MPU9250's zero-rate offset tolerance is +-5 deg/s
  /// per axis, 8.7 deg/s in norm, plus a margin for temperature.
  double max_bias_rad_s = 10.0 * 3.14159265358979323846 / 180.0;
  /// A rest window whose mean is this far from the estimate is not blended in, rad/s. Either the
  /// bias has changed (temperature step, power cycle) or the unit turns slowly: the gates pass a
  /// steady turn below gyro_rate_threshold_rad_s (the sway of a resting arm, the tail of a smooth
  /// move), and one window cannot tell the two apart. Default 0.1 deg/s, ~4 sigma of a 0.25 s
  /// window mean.
  double jump_threshold_rad_s = 0.1 * 3.14159265358979323846 / 180.0;
  /// Such a deviating mean replaces the estimate only after the unit stayed at rest this long
  /// with it, s, and only when (1) the latest window still agrees with the mean of that whole
  /// stretch (within jump_threshold_rad_s): a changed bias is constant, a slow turn mostly is not;
  /// and (2) the accelerometer says the unit did not turn: the gyro with the old bias integrates
  /// to a rotation theta over the stretch, which would have turned gravity in the IMU frame by
  /// |theta x u| (u its direction); the direction of the mean accelerometer (first window against
  /// the latest) must have moved by less than half of that, and that turn must exceed what half
  /// of jump_threshold_rad_s gives over the stretch. A deviation about the vertical turns
  /// no gravity and cannot be told from a slow turn about it: it is not adopted (the unit rests in
  /// other orientations later). Until then the old estimate is kept.
  double jump_confirm_s = 1.0;
  /// Bias before the first rest, rad/s (e.g. from a stored calibration).
  Eigen::Vector3d initial_bias_rad_s = Eigen::Vector3d::Zero();
  /// Whether initial_bias_rad_s is trusted (tight rate threshold from the start).
  bool initial_bias_known = false;
};

struct GyroBiasState {
  Eigen::Vector3d bias_rad_s = Eigen::Vector3d::Zero();
  /// Effective number of rest samples behind bias_rad_s (0: no estimate yet).
  double weight = 0.0;
  bool known = false;  ///< an estimate exists (from a rest or trusted initial value)
  /// Times a new estimate replaced the old one outright (the first rest without a trusted initial
  /// value, a confirmed jump), not counting blends: the filter fed with corrected rates restarts
  /// its own residual bias then (docs/fusion.md, "Gyro bias").
  std::uint32_t adoptions = 0;
  bool was_at_rest = false;        ///< rest flag of the previous sample
  std::uint64_t rest_samples = 0;  ///< rest samples used so far
  std::uint32_t rest_periods = 0;  ///< rest periods seen so far
  /// Candidate new bias (GyroBiasParams::jump_confirm_s): sum and count of the rest samples whose
  /// window mean deviates from bias_rad_s, since the deviation began (0: no candidate).
  Eigen::Vector3d candidate_sum_rad_s = Eigen::Vector3d::Zero();
  double candidate_samples = 0.0;
  /// Mean accelerometer of the window the candidate began with, m/s^2.
  Eigen::Vector3d candidate_accel_m_s2 = Eigen::Vector3d::Zero();
};

/// Per-unit online gyro bias (eq. 9) on calibrated gyro and accel. One instance per unit; 36 run
/// side by side. No allocation per sample.
class GyroBiasEstimator {
 public:
  explicit GyroBiasEstimator(const GyroBiasParams &params = {});

  /// Feeds one sample (gyro in rad/s, accel in m/s^2, both already converted and calibrated);
  /// returns true if the unit is at rest: its sample went into the estimate, or into a candidate
  /// new bias not confirmed yet (GyroBiasParams::jump_confirm_s).
  bool update(const Eigen::Vector3d &gyro_rad_s, const Eigen::Vector3d &accel_m_s2);

  /// gyro minus the current bias estimate, rad/s.
  Eigen::Vector3d corrected(const Eigen::Vector3d &gyro_rad_s) const {
    return gyro_rad_s - state_.bias_rad_s;
  }
  const Eigen::Vector3d &bias_rad_s() const { return state_.bias_rad_s; }
  bool at_rest() const { return detector_.at_rest(); }
  const GyroBiasState &state() const { return state_; }
  void set_state(const GyroBiasState &state) { state_ = state; }
  /// reset() with another starting bias (e.g. a new stored calibration's, which the calibrated
  /// samples already have removed: zero then) and whether it is trusted. No allocation.
  void restart(const Eigen::Vector3d &initial_bias_rad_s, bool known);
  const RestDetector &detector() const { return detector_; }
  const GyroBiasParams &params() const { return params_; }
  void reset();

 private:
  GyroBiasParams params_;
  double max_weight_ = 1.0;       // tau_s * rate (derived)
  double confirm_samples_ = 1.0;  // jump_confirm_s * rate (derived)
  RestDetector detector_;
  GyroBiasState state_;
};

/// Offline helper for accelerometer fitting: marks the samples taken at rest. A sample counts when
/// the detector is at rest both at it (window behind it quiet) and one window later (window ahead
/// quiet), so the edges of motion are excluded. gyro and accel must have the same length; returns
/// the indices of rest samples in rest_indices (cleared first). Rate threshold: the detector's
/// gyro_rate_threshold_rad_s applied to the raw mean, so pass a value above the largest expected
/// bias if the gyro is uncalibrated.
void select_rest_samples(std::span<const Eigen::Vector3d> gyro_rad_s,
                         std::span<const Eigen::Vector3d> accel_m_s2,
                         const RestDetectorParams &params, std::vector<std::size_t> &rest_indices);

}  // namespace gk::calibration
