// SPDX-License-Identifier: Apache-2.0
// Per-unit orientation filter: the quaternion EKF of Fang et al. 2017 (eqs. 10-22), written as an
// error-state (multiplicative) EKF on the unit quaternion with the gyro bias in the state, plus
// what real hand motion needs and the paper leaves out (docs/fusion.md):
//   - accelerometer low-passed in the (almost inertial) navigation frame, trust reduced when the
//     norm leaves g or the gyro says we rotate fast;
//   - rest detection feeding a gyro bias measurement (the paper's start-up averaging, eq. 9, done
//     at every rest instead of once);
//   - magnetometer used for heading only, with a learned reference norm and dip; samples that
//     deviate are down-weighted or rejected; a new homogeneous field is adopted after a while;
//   - a 6D mode without magnetometer;
//   - robustness to non-finite samples, bad dt and saturation, reported in Output::status.
// The split follows VQF (Laidig & Seel 2023): Params (constant), Coefficients (derived once),
// State (everything that changes per sample, readable and settable). No allocation in update().
//
// Frames: navigation frame East-North-Up; the output is q_enu_from_imu, Hamilton, (w, x, y, z) in
// meaning (Eigen::Quaternion stores x, y, z, w; use .w() .x() .y() .z()).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>

#include "fusion/quat_math.hpp"
#include "fusion/status.hpp"
#include "fusion/sym_mat6.hpp"

namespace gk::fusion {

class QekfBatch;

/// Tuning of the QEKF. Every field has its unit and the default chosen on the BROAD recordings
/// with one parameter set for all trials (docs/fusion.md, "Parameters").
struct QekfParams {
  // --- process model (eqs. 13-14) ---
  /// Gyro white-noise density sigma_g [rad/s/sqrt(Hz)]. Eq. (14) with Sigma_g = sigma_g^2 / dt I
  /// gives an attitude process variance sigma_g^2 * dt per step. Also covers integration error.
  double gyro_noise_density_rad_s_rthz = 1.0e-3;
  /// Gyro bias random walk [rad/s/sqrt(s)]: bias variance grows by this^2 * dt per step.
  double gyro_bias_random_walk_rad_s_rts = 2.0e-5;
  /// Initial gyro bias uncertainty (1 sigma per axis) [rad/s].
  double gyro_bias_init_sigma_rad_s = 0.01;
  /// Bias estimates are clipped to +- this per axis [rad/s] (a bigger bias is a fault, not drift).
  double gyro_bias_clip_rad_s = 0.035;
  /// Whether the filter estimates the gyro bias at all (off: bias stays at its initial value).
  bool estimate_gyro_bias = true;

  // --- accelerometer measurement (eqs. 15-16) ---
  /// Accelerometer noise sigma_a [m/s^2] of eq. (16), per axis, applied to the low-passed
  /// direction of gravity (tilt variance (sigma_a / g)^2). Effective: includes motion.
  double accel_noise_m_s2 = 0.5;
  /// Time constant of the first-order low-pass of the accelerometer in the navigation frame [s]
  /// (0: no low-pass). Linear acceleration averages out there; gravity does not.
  double accel_lowpass_tau_s = 1.0;
  /// Adaptive trust: the accelerometer variance is multiplied by 1 + (| |a| - g | / this)^2
  /// [m/s^2] (0: off).
  double accel_norm_tolerance_m_s2 = 0.0;
  /// Adaptive trust: the variance is also multiplied by 1 + (|omega| / this)^2 [rad/s] (0: off);
  /// fast rotation means centripetal acceleration.
  double accel_gyro_rate_tolerance_rad_s = 0.0;
  /// A sample whose norm is off g by more than this is not used at all [m/s^2] (0: never).
  double accel_reject_m_s2 = 0.0;
  /// Vibration (docs/fusion.md, "Vibration"): the accelerometer variance is multiplied by
  /// 1 + E / this^2, E the low-passed energy of the accelerometer's second difference
  /// |a_k - 2 a_(k-1) + a_(k-2)|^2 [m/s^2] (0: off). Hand motion and gravity are smooth at the
  /// sampling rate and add almost nothing to E; a vibration (a motor, tapping) of amplitude A
  /// near half the sampling rate (or aliased there) adds up to 8 A^2.
  double accel_vibration_tolerance_m_s2 = 8.0;
  /// Time constant of the low-pass of that energy [s].
  double accel_vibration_tau_s = 0.2;
  /// Gravity [m/s^2].
  double gravity_m_s2 = 9.81;

  // --- magnetometer measurement (eqs. 15-16), heading only ---
  /// Use the magnetometer (9D). false: 6D mode, heading from the gyro alone.
  bool use_magnetometer = true;
  /// Magnetometer noise sigma_m [uT] of eq. (16), per axis; the heading variance is
  /// sigma_m^2 / |m_horizontal|^2. Effective: includes residual disturbances.
  double mag_noise_uT = 3.0;
  /// Delay of the magnetometer samples behind the gyro/accelerometer samples [s], a property of
  /// the sensor (conversion time, digital filter, read-out). Each field sample is rotated with
  /// the orientation of that earlier instant. 0: none (the simulated MPU9250/AK8963); BROAD's
  /// IMU: 0.012 (measured from its gyro and magnetometer alone, docs/fusion.md).
  double mag_delay_s = 0.0;
  /// Relative deviation of the field norm from the learned reference above which a sample is
  /// rejected [-]. Below it the variance grows as 1 + (dev / tol)^2.
  double mag_norm_tolerance = 0.1;
  /// Deviation of the dip angle from the learned reference above which a sample is rejected [rad].
  double mag_dip_tolerance_rad = 0.1745;
  /// Time constant with which the reference norm and dip follow undisturbed samples [s].
  double mag_reference_tau_s = 40.0;
  /// A different but steady field (norm and dip within tolerance of a candidate) is adopted as the
  /// new reference after this long [s] (0: never).
  double mag_new_field_time_s = 20.0;
  /// After a disturbance, the field must pass the norm/dip test this long before it is used
  /// again [s]; a disturbed field matches the reference now and then by chance.
  double mag_min_undisturbed_time_s = 0.5;
  /// Innovation gate: a heading innovation y is not used when y^2 > (mag_gate_sigmas^2 P_psi +
  /// mag_gate_min_rad^2), i.e. beyond what the heading uncertainty P_psi (eq. 19) explains plus a
  /// fixed allowance for field inhomogeneity [-] (0: no gate).
  double mag_gate_sigmas = 4.0;
  /// Fixed part of the innovation gate [rad].
  double mag_gate_min_rad = 0.3;
  /// If the field passes the norm/dip test but the gate refuses it for this long, the heading
  /// estimate is the one in error (drift during a long disturbance): its variance is raised to
  /// the innovation and the field is used again [s].
  double mag_gate_max_time_s = 3.0;
  /// Whether heading innovations may correct the gyro bias (through the filter's covariance).
  bool mag_updates_bias = false;
  /// Extra heading process noise while the magnetometer is rejected [rad/sqrt(s)], so that the
  /// heading is re-acquired quickly when the disturbance ends.
  double mag_disturbed_heading_noise_rad_rts = 0.001;
  /// Online hard-iron estimate (docs/fusion.md, "Magnetometer offset"): the samples of each block
  /// of this length [s] are fitted with m_imu = R_enu_from_imu^T e + b (b: a constant offset in
  /// the IMU frame, e.g. a magnet attached to the unit; e: the field in ENU with its vertical
  /// part known from the reference, its horizontal part free so that a heading error does not
  /// matter). A fit that is well excited, consistent and whose field matches the reference
  /// becomes the new offset when the block was mostly rejected with the old one (0: off).
  double mag_offset_window_s = 4.0;
  /// Minimum rotational excitation of a block: the smallest eigenvalue of I - S_h^T S_h, S_h the
  /// first two rows of the mean of R_enu_from_imu over the block (0 for one orientation, 1 for
  /// all orientations) [-].
  double mag_offset_min_excitation = 0.2;
  /// Maximum RMS residual of the block fit [uT]: a body-fixed offset explains the samples, a
  /// field that varies in space (a magnet nearby, not attached) does not.
  double mag_offset_max_residual_uT = 3.0;
  /// A fitted offset b is used only where it explains the block better than the calibrated one
  /// (zero) and the current one by more than this, as RMS residual sqrt(db^T M db) [uT]: in a
  /// real, slightly inhomogeneous field the fit is good to about 2 uT.
  double mag_offset_min_uT = 3.0;

  // --- rest detection (bias measurement) ---
  /// Time constant of the low-pass filters of gyro and accelerometer used for rest detection [s].
  double rest_filter_tau_s = 0.5;
  /// Rest needs |gyro - lowpass(gyro)| and |lowpass(gyro) - bias| below this [rad/s].
  double rest_gyro_threshold_rad_s = 0.035;
  /// Rest needs |accel - lowpass(accel)| below this [m/s^2].
  double rest_accel_threshold_m_s2 = 0.5;
  /// Rest is declared after the conditions held this long [s].
  double rest_min_time_s = 1.5;
  /// Noise of the rest bias measurement lowpass(gyro) = bias, per sample [rad/s].
  double rest_bias_noise_rad_s = 0.01;

  // --- initialisation ---
  /// Initial tilt uncertainty (1 sigma) after initialising from one accelerometer sample [rad].
  double init_tilt_sigma_rad = 0.1;
  /// Initial heading uncertainty after initialising from one magnetometer sample [rad]; in 6D mode
  /// or without a magnetometer sample the heading is arbitrary and gets 1 rad.
  double init_heading_sigma_rad = 0.2;

  // --- input checking ---
  /// Samples with dt_s above this are skipped [s].
  double max_dt_s = 1.0;
  /// Gyro full-scale range [rad/s]: an axis at >= 99.9 % of it is saturated (0: unknown).
  double gyro_range_rad_s = 0.0;
  /// Accelerometer full-scale range [m/s^2] (0: unknown).
  double accel_range_m_s2 = 0.0;
  /// Magnetometer full-scale range [uT] (0: unknown).
  double mag_range_uT = 0.0;
};

/// Quantities derived once from QekfParams (continuous-time; per-step values use the sample's dt),
/// in the filter's own precision: update() reads only these and the QekfParams switches (bool),
/// never a double of QekfParams, so that Qekf<float> on a single-precision FPU (the firmware's
/// Cortex-M4F) does no software double arithmetic per sample. Each value is the exact expression
/// the filter used to evaluate per sample (the double result rounded to T once), so the
/// per-sample arithmetic, and with it every result, is unchanged for float and double.
template <typename T>
struct QekfCoefficients {
  T gyro_var_density = 0;        ///< sigma_g^2 [rad^2/s]
  T bias_var_rate = 0;           ///< bias random walk^2 [rad^2/s^3]
  T tilt_var = 0;                ///< (sigma_a / g)^2 [rad^2]
  T mag_var_uT2 = 0;             ///< sigma_m^2 [uT^2]
  T rest_bias_var = 0;           ///< rest bias measurement variance [rad^2/s^2]
  T mag_disturbed_var_rate = 0;  ///< extra heading variance rate while rejected [rad^2/s]
  T inv_accel_norm_tol2 = 0;     ///< 1 / tol^2 (0: off)
  T inv_gyro_rate_tol2 = 0;      ///< 1 / tol^2 (0: off)
  T inv_vibration_tol2 = 0;      ///< 1 / accel_vibration_tolerance_m_s2^2 (0: off)
  T gyro_saturation_rad_s = 0;   ///< 0.999 * range (0: off)
  T accel_saturation_m_s2 = 0;
  T mag_saturation_uT = 0;
  T gyro_unknown_rate_rad_s = 0;  ///< rate assumed possible when the gyro sample is invalid

  // Plain conversions and squares of QekfParams fields (named after them).
  T max_dt_s = 0;                      ///< max_dt_s [s]
  T gravity_m_s2 = 0;                  ///< gravity_m_s2 [m/s^2]
  T init_tilt_var = 0;                 ///< init_tilt_sigma_rad^2 [rad^2]
  T init_heading_var = 0;              ///< init_heading_sigma_rad^2 [rad^2]
  T gyro_bias_init_var = 0;            ///< gyro_bias_init_sigma_rad_s^2 [rad^2/s^2]
  T gyro_bias_clip_rad_s = 0;          ///< gyro_bias_clip_rad_s [rad/s]
  T rest_filter_tau_s = 0;             ///< rest_filter_tau_s [s]
  T rest_gyro_threshold2 = 0;          ///< rest_gyro_threshold_rad_s^2 [rad^2/s^2]
  T rest_accel_threshold2 = 0;         ///< rest_accel_threshold_m_s2^2 [m^2/s^4]
  T rest_min_time_s = 0;               ///< rest_min_time_s [s]
  bool accel_reject = false;           ///< accel_reject_m_s2 > 0
  T accel_reject_m_s2 = 0;             ///< accel_reject_m_s2 [m/s^2]
  bool accel_lowpass = false;          ///< accel_lowpass_tau_s > 0
  T accel_lowpass_tau_s = 0;           ///< accel_lowpass_tau_s [s]
  bool accel_vibration = false;        ///< accel_vibration_tolerance_m_s2 > 0
  T accel_vibration_tau_s = 0;         ///< accel_vibration_tau_s [s]
  bool mag_delay = false;              ///< mag_delay_s > 0
  T mag_half_delay_s = 0;              ///< 0.5 * mag_delay_s [s]
  T mag_norm_tolerance = 0;            ///< mag_norm_tolerance [-]
  T mag_dip_tolerance_rad = 0;         ///< mag_dip_tolerance_rad [rad]
  T mag_reference_tau_s = 0;           ///< mag_reference_tau_s [s]
  bool mag_new_field = false;          ///< mag_new_field_time_s > 0
  T mag_new_field_time_s = 0;          ///< mag_new_field_time_s [s]
  T mag_min_undisturbed_time_s = 0;    ///< mag_min_undisturbed_time_s [s]
  bool mag_gate = false;               ///< mag_gate_sigmas > 0
  T mag_gate_sigmas2 = 0;              ///< mag_gate_sigmas^2 [-]
  T mag_gate_min2_rad2 = 0;            ///< mag_gate_min_rad^2 [rad^2]
  T mag_gate_max_time_s = 0;           ///< mag_gate_max_time_s [s]
  bool mag_offset_fit = false;         ///< mag_offset_window_s > 0
  T mag_offset_window_s = 0;           ///< mag_offset_window_s [s]
  T mag_offset_min_excitation = 0;     ///< mag_offset_min_excitation [-]
  T mag_offset_max_residual2_uT2 = 0;  ///< mag_offset_max_residual_uT^2 [uT^2]
  T mag_offset_min2_uT2 = 0;           ///< mag_offset_min_uT^2 [uT^2]
};

/// Everything that changes per sample. Settable (set_state) for replay and tests.
template <typename T>
struct QekfState {
  /// Orientation estimate q_enu_from_imu.
  Quat<T> q_enu_from_imu = Quat<T>::Identity();
  /// Gyro bias estimate b_g of eq. (1), IMU frame [rad/s].
  Vec3<T> gyro_bias_rad_s = Vec3<T>::Zero();
  /// Error covariance P of eqs. (19), (22), over [attitude error in ENU (rad); bias error (rad/s)],
  /// kept as its 21 upper-triangle entries (symmetric by construction).
  SymMat6<T> P = SymMat6<T>::identity();
  /// Low-passed accelerometer in the ENU frame [m/s^2], kept consistent with each correction.
  Vec3<T> accel_lp_enu_m_s2 = Vec3<T>::Zero();
  bool initialized = false;
  bool heading_initialized = false;

  // Vibration detection: the last two accelerometer samples (IMU frame) [m/s^2], how many of them
  // are valid (0..2), and the low-passed energy of the second difference [m^2/s^4].
  Vec3<T> vib_accel_prev1_m_s2 = Vec3<T>::Zero();
  Vec3<T> vib_accel_prev2_m_s2 = Vec3<T>::Zero();
  T vib_energy_m2_s4 = 0;
  int vib_history = 0;

  // Rest detection.
  Vec3<T> rest_gyro_lp_rad_s = Vec3<T>::Zero();
  Vec3<T> rest_accel_lp_m_s2 = Vec3<T>::Zero();
  T rest_time_s = 0;

  // Magnetic reference (norm, dip) learned while undisturbed, and a candidate new field.
  bool mag_ref_valid = false;
  T mag_ref_norm_uT = 0;
  T mag_ref_dip_rad = 0;
  T mag_candidate_norm_uT = 0;
  T mag_candidate_dip_rad = 0;
  T mag_candidate_time_s = 0;
  T mag_disturbed_time_s = 0;
  T mag_undisturbed_time_s = 0;
  T mag_gated_time_s = 0;

  // Magnetometer offset (hard iron) in the IMU frame, subtracted from every sample [uT], and the
  // sums of the current fit block (raw samples m minus the block's first sample c, with R =
  // R_enu_from_imu): sum R, sum R (m - c), sum (m - c), sum |m - c|^2, sample count, time,
  // number of samples rejected as disturbed.
  Vec3<T> mag_offset_uT = Vec3<T>::Zero();
  // The summed normal equations of the blocks that agreed with the active offset, sum M_k and
  // sum M_k b_k [uT] (docs/fusion.md, "Magnetometer offset"): mag_offset_uT solves them.
  Eigen::Matrix<T, 3, 3> mag_offset_info = Eigen::Matrix<T, 3, 3>::Zero();
  Vec3<T> mag_offset_info_b = Vec3<T>::Zero();
  Eigen::Matrix<T, 3, 3> mag_fit_sum_R = Eigen::Matrix<T, 3, 3>::Zero();
  Vec3<T> mag_fit_sum_enu_uT = Vec3<T>::Zero();
  Vec3<T> mag_fit_sum_imu_uT = Vec3<T>::Zero();
  Vec3<T> mag_fit_center_uT = Vec3<T>::Zero();
  T mag_fit_sum_sq_uT2 = 0;
  T mag_fit_count = 0;
  T mag_fit_disturbed_count = 0;
  T mag_fit_time_s = 0;

  std::uint32_t last_status = 0;
};

/// Result of one update.
template <typename T>
struct QekfOutput {
  /// Orientation q_enu_from_imu (Hamilton; w, x, y, z in meaning).
  Quat<T> q_enu_from_imu = Quat<T>::Identity();
  /// Current gyro bias estimate, IMU frame [rad/s].
  Vec3<T> gyro_bias_rad_s = Vec3<T>::Zero();
  /// 1-sigma uncertainties from P [rad].
  T tilt_sigma_rad = 0;
  T heading_sigma_rad = 0;
  /// Magnetometer offset (hard iron) currently subtracted, IMU frame [uT].
  Vec3<T> mag_offset_uT = Vec3<T>::Zero();
  /// StatusBit mask for this sample.
  std::uint32_t status = 0;
  /// True when the orientation is initialised and finite (status has kStatusInitialized).
  bool valid = false;
};

/// The filter. T is float or double (both instantiated in qekf.cpp).
template <typename T>
class Qekf {
 public:
  using Vec3T = Vec3<T>;
  using QuatT = Quat<T>;
  using Vec6 = Eigen::Matrix<T, 6, 1>;

  explicit Qekf(const QekfParams &params = QekfParams());

  /// 9D update (the magnetometer is ignored when params().use_magnetometer is false).
  /// gyro_rad_s: angular rate, IMU frame [rad/s]; accel_m_s2: specific force, IMU frame [m/s^2];
  /// mag_uT: magnetic field, IMU frame [uT]; dt_s: time since the previous sample [s].
  QekfOutput<T> update(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2, const Vec3T &mag_uT,
                       T dt_s);
  /// 6D update, no magnetometer sample.
  QekfOutput<T> update(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2, T dt_s);

  /// Back to the uninitialised state; the next valid accelerometer sample initialises.
  void reset();
  /// Bridges a gap in the samples (frames lost on the link, a pause): the next update's gyro
  /// step (eq. 13 over the whole gap) says little about the rotation made in it, so the attitude
  /// error variance (P's upper-left block, eq. 19) grows by @p sigma_rad^2 on each axis [rad].
  /// What was learnt about the sensor (gyro bias, hard-iron offset, field reference) stays, which
  /// reset() would throw away. Nothing to widen before the filter is initialised.
  void bridge_gap(T sigma_rad);
  /// The gyro bias was corrected outside the filter (a confirmed new bias removed from the rate
  /// before it comes here): the residual bias estimate, learnt against the old one, starts over
  /// from zero with its initial variance (QekfCoefficients::gyro_bias_init_var), uncorrelated
  /// with the attitude. The attitude and its variance stay.
  void restart_gyro_bias();

  const QekfParams &params() const { return params_; }
  const QekfCoefficients<T> &coefficients() const { return coeffs_; }
  const QekfState<T> &state() const { return state_; }
  void set_state(const QekfState<T> &state) { state_ = state; }
  QuatT q_enu_from_imu() const { return state_.q_enu_from_imu; }

  static QekfCoefficients<T> derive(const QekfParams &params);

 private:
  // The batch (fusion/qekf_batch.hpp) runs the rare steps of a unit (initialisation, the
  // hard-iron fit's block end) through these members on that unit's state: one fusion core.
  friend class QekfBatch;

  QekfOutput<T> step(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2, const Vec3T *mag_uT, T dt_s);
  void initialize(const Vec3T &accel_m_s2, const Vec3T *mag_uT);
  void initialize_heading(const Vec3T &mag_uT);
  void predict(const Vec3T &gyro_rad_s, bool gyro_ok, bool gyro_saturated, T dt_s);
  void update_rest(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2, T dt_s, std::uint32_t &status);
  void update_accel(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2, T dt_s,
                    std::uint32_t &status);
  void update_mag(const Vec3T &gyro_rad_s, const Vec3T &mag_uT, T dt_s, std::uint32_t &status);
  void fit_mag_offset(const Eigen::Matrix<T, 3, 3> &R, const Vec3T &mag_uT, T dt_s,
                      std::uint32_t &status);
  /// The end of a hard-iron fit block (its sums complete): the fit, its tests, the new offset.
  void finish_mag_offset_block(std::uint32_t &status);
  void apply_correction(const Vec6 &dx);
  void clamp_variances();
  QekfOutput<T> output(std::uint32_t status);

  QekfParams params_;
  QekfCoefficients<T> coeffs_;
  QekfState<T> state_;
};

extern template class Qekf<float>;
extern template class Qekf<double>;

}  // namespace gk::fusion
