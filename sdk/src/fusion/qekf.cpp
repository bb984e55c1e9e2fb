// SPDX-License-Identifier: Apache-2.0
// Quaternion EKF (docs/fusion.md). Equation numbers refer to Fang et al. 2017.
//
// Error state x = [dtheta; db] (6): q_true = exp(dtheta) * q_est with dtheta in ENU, and
// b_true = b_est + db. This is the multiplicative form of the paper's quaternion EKF: the paper's
// 4-component state and its first-order noise map Xi (eq. 13) become a 3-component rotation error
// (dq ~ [1, dtheta/2]), which keeps the quaternion unit norm by construction and P full-rank.
#include "fusion/qekf.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

namespace gk::fusion {

namespace {

template <typename T>
T sq(T v) {
  return v * v;
}

template <typename T>
T inv_sq_or_zero(double tol) {
  return tol > 0.0 ? static_cast<T>(1.0 / (tol * tol)) : T(0);
}

template <typename T>
bool any_at_or_above(const Vec3<T> &v, T limit) {
  return limit > T(0) && v.cwiseAbs().maxCoeff() >= limit;
}

template <typename T>
T wrap_pi(T a) {
  const T pi = static_cast<T>(3.14159265358979323846);
  while (a > pi) a -= T(2) * pi;
  while (a < -pi) a += T(2) * pi;
  return a;
}

}  // namespace

template <typename T>
QekfCoefficients<T> Qekf<T>::derive(const QekfParams &p) {
  QekfCoefficients<T> c;
  c.gyro_var_density = static_cast<T>(sq(p.gyro_noise_density_rad_s_rthz));
  c.bias_var_rate = static_cast<T>(sq(p.gyro_bias_random_walk_rad_s_rts));
  c.tilt_var = static_cast<T>(sq(p.accel_noise_m_s2 / p.gravity_m_s2));
  c.mag_var_uT2 = static_cast<T>(sq(p.mag_noise_uT));
  c.rest_bias_var = static_cast<T>(sq(p.rest_bias_noise_rad_s));
  c.mag_disturbed_var_rate = static_cast<T>(sq(p.mag_disturbed_heading_noise_rad_rts));
  c.inv_accel_norm_tol2 = inv_sq_or_zero<T>(p.accel_norm_tolerance_m_s2);
  c.inv_gyro_rate_tol2 = inv_sq_or_zero<T>(p.accel_gyro_rate_tolerance_rad_s);
  c.inv_vibration_tol2 = inv_sq_or_zero<T>(p.accel_vibration_tolerance_m_s2);
  c.gyro_saturation_rad_s = static_cast<T>(0.999 * p.gyro_range_rad_s);
  c.accel_saturation_m_s2 = static_cast<T>(0.999 * p.accel_range_m_s2);
  c.mag_saturation_uT = static_cast<T>(0.999 * p.mag_range_uT);
  // Without a known range, assume a 2000 deg/s gyro (the MPU9250's largest range).
  c.gyro_unknown_rate_rad_s = static_cast<T>(p.gyro_range_rad_s > 0.0 ? p.gyro_range_rad_s : 34.9);
  // The rest, once, in the form update() used to evaluate them per sample (squares in double,
  // then rounded to T; the "> 0" switches decided in double).
  c.max_dt_s = static_cast<T>(p.max_dt_s);
  c.gravity_m_s2 = static_cast<T>(p.gravity_m_s2);
  c.init_tilt_var = static_cast<T>(sq(p.init_tilt_sigma_rad));
  c.init_heading_var = static_cast<T>(sq(p.init_heading_sigma_rad));
  c.gyro_bias_init_var = static_cast<T>(sq(p.gyro_bias_init_sigma_rad_s));
  c.gyro_bias_clip_rad_s = static_cast<T>(p.gyro_bias_clip_rad_s);
  c.rest_filter_tau_s = static_cast<T>(p.rest_filter_tau_s);
  c.rest_gyro_threshold2 = static_cast<T>(sq(p.rest_gyro_threshold_rad_s));
  c.rest_accel_threshold2 = static_cast<T>(sq(p.rest_accel_threshold_m_s2));
  c.rest_min_time_s = static_cast<T>(p.rest_min_time_s);
  c.accel_reject = p.accel_reject_m_s2 > 0.0;
  c.accel_reject_m_s2 = static_cast<T>(p.accel_reject_m_s2);
  c.accel_lowpass = p.accel_lowpass_tau_s > 0.0;
  c.accel_lowpass_tau_s = static_cast<T>(p.accel_lowpass_tau_s);
  c.accel_vibration = p.accel_vibration_tolerance_m_s2 > 0.0;
  c.accel_vibration_tau_s = static_cast<T>(p.accel_vibration_tau_s);
  c.mag_delay = p.mag_delay_s > 0.0;
  c.mag_half_delay_s = static_cast<T>(0.5 * p.mag_delay_s);
  c.mag_norm_tolerance = static_cast<T>(p.mag_norm_tolerance);
  c.mag_dip_tolerance_rad = static_cast<T>(p.mag_dip_tolerance_rad);
  c.mag_reference_tau_s = static_cast<T>(p.mag_reference_tau_s);
  c.mag_new_field = p.mag_new_field_time_s > 0.0;
  c.mag_new_field_time_s = static_cast<T>(p.mag_new_field_time_s);
  c.mag_min_undisturbed_time_s = static_cast<T>(p.mag_min_undisturbed_time_s);
  c.mag_gate = p.mag_gate_sigmas > 0.0;
  c.mag_gate_sigmas2 = static_cast<T>(sq(p.mag_gate_sigmas));
  c.mag_gate_min2_rad2 = static_cast<T>(sq(p.mag_gate_min_rad));
  c.mag_gate_max_time_s = static_cast<T>(p.mag_gate_max_time_s);
  c.mag_offset_fit = p.mag_offset_window_s > 0.0;
  c.mag_offset_window_s = static_cast<T>(p.mag_offset_window_s);
  c.mag_offset_min_excitation = static_cast<T>(p.mag_offset_min_excitation);
  c.mag_offset_max_residual2_uT2 = static_cast<T>(sq(p.mag_offset_max_residual_uT));
  c.mag_offset_min2_uT2 = static_cast<T>(sq(p.mag_offset_min_uT));
  return c;
}

template <typename T>
Qekf<T>::Qekf(const QekfParams &params) : params_(params), coeffs_(derive(params)) {
  reset();
}

template <typename T>
void Qekf<T>::reset() {
  state_ = QekfState<T>();
}

template <typename T>
void Qekf<T>::bridge_gap(T sigma_rad) {
  if (!state_.initialized) return;
  for (int i = 0; i < 3; ++i) state_.P(i, i) += sigma_rad * sigma_rad;
}

template <typename T>
void Qekf<T>::restart_gyro_bias() {
  state_.gyro_bias_rad_s.setZero();
  SymMat6<T> &P = state_.P;
  for (int i = 0; i < 6; ++i) {
    for (int j = std::max(i, 3); j < 6; ++j) P(i, j) = i == j ? coeffs_.gyro_bias_init_var : T(0);
  }
}

template <typename T>
QekfOutput<T> Qekf<T>::update(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2, const Vec3T &mag_uT,
                              T dt_s) {
  return step(gyro_rad_s, accel_m_s2, params_.use_magnetometer ? &mag_uT : nullptr, dt_s);
}

template <typename T>
QekfOutput<T> Qekf<T>::update(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2, T dt_s) {
  return step(gyro_rad_s, accel_m_s2, nullptr, dt_s);
}

template <typename T>
QekfOutput<T> Qekf<T>::step(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2, const Vec3T *mag_uT,
                            T dt_s) {
  std::uint32_t status = 0;
  if (!(std::isfinite(dt_s) && dt_s > T(0) && dt_s <= coeffs_.max_dt_s)) {
    return output(status | kStatusDtInvalid);
  }

  const bool gyro_ok = all_finite(gyro_rad_s);
  if (!gyro_ok) status |= kStatusGyroInvalid;
  const bool gyro_sat = gyro_ok && any_at_or_above(gyro_rad_s, coeffs_.gyro_saturation_rad_s);
  if (gyro_sat) status |= kStatusGyroSaturated;

  const T g = coeffs_.gravity_m_s2;
  bool accel_ok = all_finite(accel_m_s2) && accel_m_s2.norm() > T(1e-3) * g;
  if (!accel_ok) status |= kStatusAccelInvalid;
  if (accel_ok && any_at_or_above(accel_m_s2, coeffs_.accel_saturation_m_s2)) {
    status |= kStatusAccelSaturated;
    accel_ok = false;
  }

  bool mag_ok = false;
  if (mag_uT != nullptr) {
    mag_ok = all_finite(*mag_uT) && mag_uT->norm() > T(1e-3);
    if (!mag_ok) status |= kStatusMagInvalid;
    if (mag_ok && any_at_or_above(*mag_uT, coeffs_.mag_saturation_uT)) {
      status |= kStatusMagSaturated;
      mag_ok = false;
    }
  }

  if (!state_.initialized) {
    if (accel_ok) initialize(accel_m_s2, mag_ok ? mag_uT : nullptr);
    return output(status);
  }
  if (mag_ok && !state_.heading_initialized) initialize_heading(*mag_uT);

  predict(gyro_rad_s, gyro_ok, gyro_sat, dt_s);
  if (gyro_ok && accel_ok && params_.estimate_gyro_bias) {
    update_rest(gyro_rad_s, accel_m_s2, dt_s, status);
  } else {
    state_.rest_time_s = 0;
  }
  if (accel_ok) update_accel(gyro_ok ? gyro_rad_s : Vec3T::Zero(), accel_m_s2, dt_s, status);
  if (mag_ok) update_mag(gyro_ok ? gyro_rad_s : state_.gyro_bias_rad_s, *mag_uT, dt_s, status);

  state_.q_enu_from_imu.normalize();
  clamp_variances();
  const bool finite = std::isfinite(state_.q_enu_from_imu.w()) &&
                      std::isfinite(state_.q_enu_from_imu.x()) &&
                      std::isfinite(state_.q_enu_from_imu.y()) &&
                      std::isfinite(state_.q_enu_from_imu.z()) && state_.P.all_finite() &&
                      all_finite(state_.gyro_bias_rad_s) && all_finite(state_.accel_lp_enu_m_s2);
  if (!finite) {
    // Our own numerical failure must not poison every later sample: start over.
    reset();
    status |= kStatusRecovered;
  }
  return output(status);
}

template <typename T>
void Qekf<T>::initialize(const Vec3T &accel_m_s2, const Vec3T *mag_uT) {
  QekfState<T> &s = state_;
  bool heading = false;
  if (mag_uT != nullptr) heading = quat_from_accel_mag(accel_m_s2, *mag_uT, s.q_enu_from_imu);
  if (!heading && !quat_from_accel(accel_m_s2, s.q_enu_from_imu)) return;
  const T tilt_var = coeffs_.init_tilt_var;
  const T heading_var = heading ? coeffs_.init_heading_var : T(1);
  s.P.set_zero();
  s.P(0, 0) = tilt_var;
  s.P(1, 1) = tilt_var;
  s.P(2, 2) = heading_var;
  GK_UNROLL_FULLY
  for (int i = 3; i < 6; ++i) s.P(i, i) = coeffs_.gyro_bias_init_var;
  s.accel_lp_enu_m_s2 = s.q_enu_from_imu * accel_m_s2;
  s.rest_gyro_lp_rad_s.setZero();
  s.rest_accel_lp_m_s2 = accel_m_s2;
  s.rest_time_s = 0;
  s.initialized = true;
  s.heading_initialized = heading;
  if (heading) {
    const Vec3T m_enu = s.q_enu_from_imu * (*mag_uT);
    s.mag_ref_norm_uT = m_enu.norm();
    s.mag_ref_dip_rad = std::asin(std::clamp(-m_enu.z() / s.mag_ref_norm_uT, T(-1), T(1)));
    s.mag_ref_valid = true;
    s.mag_candidate_norm_uT = s.mag_ref_norm_uT;
    s.mag_candidate_dip_rad = s.mag_ref_dip_rad;
  }
}

template <typename T>
void Qekf<T>::initialize_heading(const Vec3T &mag_uT) {
  // Tilt already known: turn about up so that the horizontal field points north.
  QekfState<T> &s = state_;
  const Vec3T m_enu = s.q_enu_from_imu * mag_uT;
  if (std::hypot(m_enu.x(), m_enu.y()) < T(1e-3) * m_enu.norm()) return;
  const T psi = std::atan2(m_enu.x(), m_enu.y());
  s.q_enu_from_imu = (quat_exp(Vec3T(T(0), T(0), psi)) * s.q_enu_from_imu).normalized();
  s.accel_lp_enu_m_s2 = quat_exp(Vec3T(T(0), T(0), psi)) * s.accel_lp_enu_m_s2;
  // Forget correlations with the arbitrary old heading.
  GK_UNROLL_FULLY
  for (int j = 0; j < 6; ++j) s.P(2, j) = T(0);
  s.P(2, 2) = coeffs_.init_heading_var;
  const T norm = m_enu.norm();
  s.mag_ref_norm_uT = norm;
  s.mag_ref_dip_rad = std::asin(std::clamp(-m_enu.z() / norm, T(-1), T(1)));
  s.mag_ref_valid = true;
  s.mag_candidate_norm_uT = s.mag_ref_norm_uT;
  s.mag_candidate_dip_rad = s.mag_ref_dip_rad;
  s.heading_initialized = true;
}

template <typename T>
void Qekf<T>::predict(const Vec3T &gyro_rad_s, bool gyro_ok, bool gyro_saturated, T dt_s) {
  QekfState<T> &s = state_;
  // F = [[I, -R dt], [0, I]] with R = R_enu_from_imu: a bias error db rotates the attitude by
  // -R db dt (eq. 1: omega = omega_m - b). Structured P = F P F^T + Q (eq. 19) in blocks.
  const Eigen::Matrix<T, 3, 3> R = s.q_enu_from_imu.toRotationMatrix();
  if (gyro_ok) {
    // Eq. (18): q_{k+1} = q_k * exp((omega_m - b) dt), the exact transition of eq. (13).
    s.q_enu_from_imu = s.q_enu_from_imu * quat_exp(Vec3T((gyro_rad_s - s.gyro_bias_rad_s) * dt_s));
  }
  // P = [[A, B], [B^T, C]] (A, C symmetric) becomes
  //   A' = A - dt (B R^T + R B^T) + dt^2 R C R^T = A - dt B R^T - R B'^T dt,  B' = B - dt R C,
  //   C' = C: the two forms of A' are equal because C = C^T. Only the upper triangles of A' and
  // C' are formed (P is stored symmetric).
  SymMat6<T> &P = s.P;
  Eigen::Matrix<T, 3, 3> B, C;
  GK_UNROLL_FULLY
  for (int i = 0; i < 3; ++i) {
    GK_UNROLL_FULLY
    for (int j = 0; j < 3; ++j) {
      B(i, j) = P(i, 3 + j);
      C(i, j) = P(3 + i, 3 + j);
    }
  }
  const Eigen::Matrix<T, 3, 3> Bn = B - R * C * dt_s;
  const Eigen::Matrix<T, 3, 3> D = (B * R.transpose() + R * Bn.transpose()) * dt_s;
  // Eq. (14): Q = (dt/2)^2 Xi Sigma_g Xi^T; in rotation-vector coordinates (dq = dtheta/2) with
  // Sigma_g = sigma_g^2 / dt I this is sigma_g^2 dt I, isotropic.
  T attitude_var = coeffs_.gyro_var_density * dt_s;
  if (!gyro_ok) {
    attitude_var += sq(coeffs_.gyro_unknown_rate_rad_s * dt_s);  // we may have missed any turn
  } else if (gyro_saturated) {
    attitude_var += sq(coeffs_.gyro_saturation_rad_s * dt_s);  // the true rate is above range
  }
  GK_UNROLL_FULLY
  for (int i = 0; i < 3; ++i) {
    GK_UNROLL_FULLY
    for (int j = i; j < 3; ++j) P(i, j) -= D(i, j);
    P(i, i) += attitude_var;
    GK_UNROLL_FULLY
    for (int j = 0; j < 3; ++j) P(i, 3 + j) = Bn(i, j);
  }
  if (s.heading_initialized && (s.last_status & kStatusMagDisturbed)) {
    P(2, 2) += coeffs_.mag_disturbed_var_rate * dt_s;
  }
  if (params_.estimate_gyro_bias) {
    GK_UNROLL_FULLY
    for (int i = 3; i < 6; ++i) P(i, i) += coeffs_.bias_var_rate * dt_s;
  }
}

template <typename T>
void Qekf<T>::update_rest(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2, T dt_s,
                          std::uint32_t &status) {
  QekfState<T> &s = state_;
  const T alpha = dt_s / (coeffs_.rest_filter_tau_s + dt_s);
  s.rest_gyro_lp_rad_s += alpha * (gyro_rad_s - s.rest_gyro_lp_rad_s);
  s.rest_accel_lp_m_s2 += alpha * (accel_m_s2 - s.rest_accel_lp_m_s2);
  const T th_g2 = coeffs_.rest_gyro_threshold2;
  const T th_a2 = coeffs_.rest_accel_threshold2;
  const bool still = (gyro_rad_s - s.rest_gyro_lp_rad_s).squaredNorm() < th_g2 &&
                     (s.rest_gyro_lp_rad_s - s.gyro_bias_rad_s).squaredNorm() < th_g2 &&
                     (accel_m_s2 - s.rest_accel_lp_m_s2).squaredNorm() < th_a2 &&
                     s.rest_gyro_lp_rad_s.cwiseAbs().maxCoeff() < coeffs_.gyro_bias_clip_rad_s;
  s.rest_time_s = still ? s.rest_time_s + dt_s : T(0);
  if (s.rest_time_s < coeffs_.rest_min_time_s) return;
  status |= kStatusAtRest;

  // Measurement z = lowpass(gyro) = b + v, H = [0 I]: the paper's start-up bias (eq. 9) as a
  // Kalman update at every rest.
  SymMat6<T> &P = s.P;
  Eigen::Matrix<T, 6, 3> PHt;  // P H^T: the last three columns of P
  GK_UNROLL_FULLY
  for (int i = 0; i < 6; ++i) {
    GK_UNROLL_FULLY
    for (int k = 0; k < 3; ++k) PHt(i, k) = P(i, 3 + k);
  }
  Eigen::Matrix<T, 3, 3> S = PHt.template bottomRows<3>();
  S.diagonal().array() += coeffs_.rest_bias_var;
  const Eigen::Matrix<T, 6, 3> K = PHt * S.inverse();
  const Vec6 dx = K * (s.rest_gyro_lp_rad_s - s.gyro_bias_rad_s);
  GK_UNROLL_FULLY
  for (int i = 0; i < 6; ++i) {  // eq. (22), P -= K H P, upper triangle
    GK_UNROLL_FULLY
    for (int j = i; j < 6; ++j) P(i, j) -= K.row(i).dot(PHt.row(j));
  }
  apply_correction(dx);
}

template <typename T>
void Qekf<T>::update_accel(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2, T dt_s,
                           std::uint32_t &status) {
  QekfState<T> &s = state_;
  T vibration_factor = T(1);
  if (coeffs_.accel_vibration) {
    // Energy near half the sampling rate: the second difference a_k - 2 a_(k-1) + a_(k-2) has
    // the amplitude gain (2 sin(pi f dt))^2 (4 at f = fs/2, 0.016 at fs/50), so hand motion
    // and gravity, smooth over a few samples, leave only the sensor noise (variance 6 times the
    // per-sample one), while a vibration of amplitude A near fs/2 (or aliased there) adds up to
    // 16 A^2 / 2. Such a sample is not a clean view of gravity: the sensor and the rotation into
    // ENU rectify part of the shaking, so the accelerometer correction is trusted less.
    const Vec3T d2 = accel_m_s2 - T(2) * s.vib_accel_prev1_m_s2 + s.vib_accel_prev2_m_s2;
    if (s.vib_history >= 2) {
      const T alpha = dt_s / (coeffs_.accel_vibration_tau_s + dt_s);
      s.vib_energy_m2_s4 += alpha * (d2.squaredNorm() - s.vib_energy_m2_s4);
    } else {
      ++s.vib_history;
    }
    s.vib_accel_prev2_m_s2 = s.vib_accel_prev1_m_s2;
    s.vib_accel_prev1_m_s2 = accel_m_s2;
    vibration_factor += s.vib_energy_m2_s4 * coeffs_.inv_vibration_tol2;
  }
  const T g = coeffs_.gravity_m_s2;
  const T norm_dev = std::abs(accel_m_s2.norm() - g);
  if (coeffs_.accel_reject && norm_dev > coeffs_.accel_reject_m_s2) {
    status |= kStatusAccelRejected;
    return;
  }
  // Low-pass in ENU: gravity is constant there, linear acceleration averages out.
  const Vec3T a_enu = s.q_enu_from_imu * accel_m_s2;
  if (coeffs_.accel_lowpass) {
    const T alpha = dt_s / (coeffs_.accel_lowpass_tau_s + dt_s);
    s.accel_lp_enu_m_s2 += alpha * (a_enu - s.accel_lp_enu_m_s2);
  } else {
    s.accel_lp_enu_m_s2 = a_enu;
  }
  const T n = s.accel_lp_enu_m_s2.norm();
  if (!(n > T(1e-3) * g)) return;
  // Eq. (15) for the accelerometer, linearised (eq. 17) in the error state: with
  // q_true = exp(dtheta) q_est, the predicted-frame direction of gravity is
  // u = exp(-dtheta) e_z ~ (-dtheta_y, dtheta_x, 1), so the horizontal part of u measures tilt:
  // y = [u_x, u_y] = H dtheta, H = [[0, -1, 0], [1, 0, 0]] (heading does not enter).
  const Eigen::Matrix<T, 2, 1> y(s.accel_lp_enu_m_s2.x() / n, s.accel_lp_enu_m_s2.y() / n);
  // Eq. (16): R_a = sigma_a^2 I in m/s^2, i.e. (sigma_a / g)^2 on the unit direction, with
  // adaptive trust when the norm leaves g or the body turns fast.
  T r = coeffs_.tilt_var * (T(1) + sq(norm_dev) * coeffs_.inv_accel_norm_tol2) *
        (T(1) + gyro_rad_s.squaredNorm() * coeffs_.inv_gyro_rate_tol2) * vibration_factor;
  SymMat6<T> &P = s.P;
  Eigen::Matrix<T, 6, 2> PHt;  // P H^T: -P's column 1 and its column 0
  GK_UNROLL_FULLY
  for (int i = 0; i < 6; ++i) {
    PHt(i, 0) = -P(i, 1);
    PHt(i, 1) = P(i, 0);
  }
  Eigen::Matrix<T, 2, 2> S;
  S << P(1, 1) + r, -P(1, 0), -P(0, 1), P(0, 0) + r;
  const Eigen::Matrix<T, 6, 2> K = PHt * S.inverse();  // eq. (20)
  const Vec6 dx = K * y;                               // eq. (21), predicted measurement 0
  GK_UNROLL_FULLY
  for (int i = 0; i < 6; ++i) {  // eq. (22), P -= K H P, upper triangle
    GK_UNROLL_FULLY
    for (int j = i; j < 6; ++j) P(i, j) -= K(i, 0) * PHt(j, 0) + K(i, 1) * PHt(j, 1);
  }
  apply_correction(dx);
}

template <typename T>
void Qekf<T>::update_mag(const Vec3T &gyro_rad_s, const Vec3T &mag_uT, T dt_s,
                         std::uint32_t &status) {
  QekfState<T> &s = state_;
  // The magnetometer sample is mag_delay_s older than the gyro and accelerometer samples (its
  // own conversion and filtering): it belongs to the orientation q(t - delay) =
  // q(t) * exp(-omega delay) (eq. 13 run backwards), so that is the R_enu_from_imu to rotate
  // it with. The step is small (0.3 rad at 25 rad/s): the first-order quaternion suffices.
  QuatT q_mag = s.q_enu_from_imu;
  if (coeffs_.mag_delay) {
    const Vec3T half_step = (s.gyro_bias_rad_s - gyro_rad_s) * coeffs_.mag_half_delay_s;
    q_mag = (q_mag * QuatT(T(1), half_step.x(), half_step.y(), half_step.z())).normalized();
  }
  const Eigen::Matrix<T, 3, 3> R = q_mag.toRotationMatrix();
  if (coeffs_.mag_offset_fit && s.mag_ref_valid) fit_mag_offset(R, mag_uT, dt_s, status);
  // Eq. (2) with the hard-iron part of the calibration tracked online: m = m_raw - b.
  const Vec3T m_enu = R * (mag_uT - s.mag_offset_uT);
  const T norm = m_enu.norm();
  const T dip = std::asin(std::clamp(-m_enu.z() / norm, T(-1), T(1)));
  const T h = std::hypot(m_enu.x(), m_enu.y());

  // Disturbance test against the learned reference (norm, dip).
  const T tol_n = coeffs_.mag_norm_tolerance;
  const T tol_d = coeffs_.mag_dip_tolerance_rad;
  const T dev_n = std::abs(norm - s.mag_ref_norm_uT) / s.mag_ref_norm_uT;
  const T dev_d = std::abs(dip - s.mag_ref_dip_rad);
  const bool undisturbed = s.mag_ref_valid && dev_n < tol_n && dev_d < tol_d;
  if (!undisturbed) {
    status |= kStatusMagDisturbed;
    s.mag_disturbed_time_s += dt_s;
    s.mag_undisturbed_time_s = 0;
    s.mag_gated_time_s = 0;
    // Track a candidate new field; adopt it if it stays steady (a different but homogeneous
    // environment, e.g. the user moved to another room).
    const bool near_candidate =
        std::abs(norm - s.mag_candidate_norm_uT) < tol_n * s.mag_candidate_norm_uT &&
        std::abs(dip - s.mag_candidate_dip_rad) < tol_d;
    if (near_candidate) {
      const T alpha = dt_s / (coeffs_.mag_reference_tau_s + dt_s);
      s.mag_candidate_norm_uT += alpha * (norm - s.mag_candidate_norm_uT);
      s.mag_candidate_dip_rad += alpha * (dip - s.mag_candidate_dip_rad);
      s.mag_candidate_time_s += dt_s;
    } else {
      s.mag_candidate_norm_uT = norm;
      s.mag_candidate_dip_rad = dip;
      s.mag_candidate_time_s = 0;
    }
    if (coeffs_.mag_new_field && s.mag_candidate_time_s > coeffs_.mag_new_field_time_s) {
      s.mag_ref_norm_uT = s.mag_candidate_norm_uT;
      s.mag_ref_dip_rad = s.mag_candidate_dip_rad;
      s.mag_ref_valid = true;
    }
    return;
  }
  s.mag_disturbed_time_s = 0;
  s.mag_candidate_time_s = 0;
  s.mag_candidate_norm_uT = norm;
  s.mag_candidate_dip_rad = dip;
  s.mag_undisturbed_time_s += dt_s;
  if (s.mag_undisturbed_time_s < coeffs_.mag_min_undisturbed_time_s) {
    status |= kStatusMagDisturbed;  // still settling after a disturbance
    return;
  }
  {
    const T alpha = dt_s / (coeffs_.mag_reference_tau_s + dt_s);
    s.mag_ref_norm_uT += alpha * (norm - s.mag_ref_norm_uT);
    s.mag_ref_dip_rad += alpha * (dip - s.mag_ref_dip_rad);
  }
  if (!(h > T(1e-3) * norm)) return;

  // Eq. (15) for the magnetometer, reduced to the heading of the horizontal field,
  // psi = atan2(m_E, m_N). With q_true = exp(dtheta) q_est the estimated field is
  // exp(-dtheta) e ~ e - dtheta x e, e = (0, h, -h tan(dip)), so to first order
  // psi = dtheta_z + tan(dip) dtheta_y: a tilt error about east moves the measured heading by
  // tan(dip) times itself (2.7 at BROAD's 69 deg). H = [0, tan(dip), 1, 0, 0, 0].
  const T y = wrap_pi(std::atan2(m_enu.x(), m_enu.y()));
  const T tan_dip = -m_enu.z() / h;
  // Eq. (16) projected: sigma_m^2 per axis becomes sigma_m^2 / h^2 on the heading angle;
  // samples close to the rejection limits count less.
  const T r = coeffs_.mag_var_uT2 / (h * h) * (T(1) + sq(dev_n / tol_n) + sq(dev_d / tol_d));
  // The gate compares the innovation with its predicted variance H P H^T.
  const T hph = s.P(2, 2) + tan_dip * (T(2) * s.P(1, 2) + tan_dip * s.P(1, 1));
  if (coeffs_.mag_gate && y * y > coeffs_.mag_gate_sigmas2 * hph + coeffs_.mag_gate_min2_rad2) {
    s.mag_gated_time_s += dt_s;
    if (s.mag_gated_time_s < coeffs_.mag_gate_max_time_s) {
      status |= kStatusMagDisturbed;
      return;
    }
    // The field has looked right for long: our heading drifted. Re-acquire it.
    s.P(2, 2) = std::max(s.P(2, 2), y * y);
  }
  s.mag_gated_time_s = 0;
  SymMat6<T> &P = s.P;
  Vec6 PHt;  // P H^T: column 2 of P plus tan(dip) times column 1
  GK_UNROLL_FULLY
  for (int i = 0; i < 6; ++i) PHt(i) = P(i, 2) + tan_dip * P(i, 1);
  const T S = PHt(2) + tan_dip * PHt(1) + r;
  // Heading only: the gain on the tilt error is zeroed, so no field (however disturbed) can
  // tilt the inclination; by default the bias gain too (mag_updates_bias). With that suboptimal
  // gain K, P is updated in Joseph form, P = (I - K H) P (I - K H)^T + K r K^T
  // = P - K (P H^T)^T - (P H^T) K^T + S K K^T, written for the sparse K.
  Vec6 dx = Vec6::Zero();
  if (!params_.mag_updates_bias) {
    // K = k e_3: only row (and column) 2 of P changes.
    const T k = PHt(2) / S;
    GK_UNROLL_FULLY
    for (int j = 0; j < 6; ++j) {
      if (j != 2) P(2, j) -= k * PHt(j);
    }
    P(2, 2) += S * k * k - T(2) * k * PHt(2);
    dx(2) = k * y;
  } else {
    // K = (0, 0, PHt_2 .. PHt_5) / S.
    Vec6 K = PHt / S;
    K(0) = T(0);
    K(1) = T(0);
    GK_UNROLL_FULLY
    for (int i = 0; i < 6; ++i) {
      GK_UNROLL_FULLY
      for (int j = i; j < 6; ++j) P(i, j) += S * K(i) * K(j) - K(i) * PHt(j) - PHt(i) * K(j);
    }
    dx = K * y;
  }
  apply_correction(dx);
}

template <typename T>
void Qekf<T>::fit_mag_offset(const Eigen::Matrix<T, 3, 3> &R, const Vec3T &mag_uT, T dt_s,
                             std::uint32_t &status) {
  // Body-fixed offset b (a magnet or magnetised part attached to the unit) and field e in ENU:
  // m_k = R_k^T e + b + v_k. Least squares over the block's samples is linear in (e, b) because
  // the orientations R_k are known from the filter; a common heading error of all R_k only
  // rotates e, so it does not bias b. Normal equations with S = mean R_k, u = mean R_k m_k,
  // w = mean m_k (R^T R = I):  e + S b = u,  S^T e + b = w  =>  (I - S^T S) b = w - S^T u.
  // The samples are centred on the block's first sample c so that float keeps the residual.
  QekfState<T> &s = state_;
  if (s.mag_fit_count == T(0)) s.mag_fit_center_uT = mag_uT;
  const Vec3T d = mag_uT - s.mag_fit_center_uT;
  s.mag_fit_sum_R += R;
  s.mag_fit_sum_enu_uT += R * d;
  s.mag_fit_sum_imu_uT += d;
  s.mag_fit_sum_sq_uT2 += d.squaredNorm();
  s.mag_fit_count += T(1);
  if (s.last_status & kStatusMagDisturbed) s.mag_fit_disturbed_count += T(1);
  s.mag_fit_time_s += dt_s;
  if (s.mag_fit_time_s < coeffs_.mag_offset_window_s) return;
  finish_mag_offset_block(status);
}

template <typename T>
void Qekf<T>::finish_mag_offset_block(std::uint32_t &status) {
  QekfState<T> &s = state_;
  const T inv_n = T(1) / s.mag_fit_count;
  const Eigen::Matrix<T, 3, 3> S = s.mag_fit_sum_R * inv_n;
  const Vec3T u = s.mag_fit_sum_enu_uT * inv_n;
  const Vec3T w = s.mag_fit_sum_imu_uT * inv_n;
  const T mean_sq = s.mag_fit_sum_sq_uT2 * inv_n;
  const bool mostly_disturbed = s.mag_fit_disturbed_count > T(0.5) * s.mag_fit_count;
  const Vec3T center = s.mag_fit_center_uT;
  s.mag_fit_sum_R.setZero();
  s.mag_fit_sum_enu_uT.setZero();
  s.mag_fit_sum_imu_uT.setZero();
  s.mag_fit_sum_sq_uT2 = 0;
  s.mag_fit_count = 0;
  s.mag_fit_disturbed_count = 0;
  s.mag_fit_time_s = 0;
  // Where the block's turns excite all three axes (the smallest eigenvalue of M = I - S^T S at
  // least mag_offset_min_excitation) both e and b are free: b = M^-1 (w - S^T u), e = u - S b.
  // That needs no reference, which matters when the reference norm and dip were learnt with
  // the magnet already there (a phone on the unit from the start, BROAD trial 26: a vertical
  // field taken from that reference biases b by about 1 uT).
  // Otherwise the vertical field is taken as known: e_z = -|e_ref| sin(dip_ref) (the
  // accelerometer keeps the tilt of every R_k right), so only e_h = (e_E, e_N) is free. With
  // S_h, S_z the first two rows and the last row of S, the normal equations become
  //   e_h + S_h b = u_h,  S_h^T e_h + b = w - e_z S_z^T  =>  M b = w - e_z S_z^T - S_h^T u_h,
  // M = I - S_h^T S_h. Fixing e_z makes b_z observable from turns about the vertical alone.
  const Eigen::Matrix<T, 2, 3> S_h = S.template topRows<2>();
  const T e_z = -s.mag_ref_norm_uT * std::sin(s.mag_ref_dip_rad);
  // Excitation: the smallest eigenvalue of M is 0 when the body kept one orientation (b cannot
  // be told from e) and 1 when it visited all orientations evenly (S = 0).
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<T, 3, 3>> eig;
  Eigen::Matrix<T, 3, 3> M = Eigen::Matrix<T, 3, 3>::Identity() - S.transpose() * S;
  eig.computeDirect(M, Eigen::EigenvaluesOnly);
  Vec3T b_c, e;
  if (eig.eigenvalues()(0) >= coeffs_.mag_offset_min_excitation) {
    b_c = M.inverse() * (w - S.transpose() * u);
    e = u - S * b_c;
  } else {
    M = Eigen::Matrix<T, 3, 3>::Identity() - S_h.transpose() * S_h;
    eig.computeDirect(M, Eigen::EigenvaluesOnly);
    if (!(eig.eigenvalues()(0) >= coeffs_.mag_offset_min_excitation)) return;
    b_c = M.inverse() * (w - e_z * S.row(2).transpose() - S_h.transpose() * u.template head<2>());
    e = Vec3T(u.x() - S_h.row(0).dot(b_c), u.y() - S_h.row(1).dot(b_c), e_z);
  }
  // Mean squared residual from the sums: mean |d - R^T e - b_c|^2. A field that varies in space
  // (a magnet nearby, not attached) leaves a large residual.
  const T res2 = mean_sq + e.squaredNorm() + b_c.squaredNorm() - T(2) * e.dot(u) -
                 T(2) * b_c.dot(w) + T(2) * e.dot(S * b_c);
  if (!(res2 <= coeffs_.mag_offset_max_residual2_uT2)) return;
  // The fitted field must be the reference field (norm, and with it the dip).
  const T e_norm = e.norm();
  if (!(std::abs(e_norm - s.mag_ref_norm_uT) < coeffs_.mag_norm_tolerance * s.mag_ref_norm_uT)) {
    return;
  }
  Vec3T b = b_c + center;
  if (!all_finite(b)) return;
  // How much better does b explain the block than another offset b'? For a least-squares fit
  // the mean squared residual with b' is larger by exactly (b' - b)^T M (b' - b). In a real,
  // slightly inhomogeneous field the fit is good to about 2 uT, so b is taken only where it
  // beats the calibrated offset (zero: calibration/ removed it) and the current one by more
  // than mag_offset_min_uT; otherwise the calibration is confirmed or the current offset kept.
  const T min2 = coeffs_.mag_offset_min2_uT2;
  const bool active = s.mag_offset_uT.squaredNorm() > T(0);
  const Vec3T db = b - s.mag_offset_uT;
  if (active && db.dot(M * db) < min2) {
    // The block agrees with the active offset (whether or not it could also be told from the
    // calibrated one: a magnet stays until a block contradicts it). One constant offset explains
    // all its blocks, so it is the least-squares offset over all of them: each block's normal
    // equations M_k b = M_k b_k are summed, b = (sum M_k)^-1 sum M_k b_k. A block's error
    // (the field's inhomogeneity along the path, about 2 uT) averages over the blocks.
    s.mag_offset_info += M;
    s.mag_offset_info_b += M * b;
    const Vec3T refined = s.mag_offset_info.inverse() * s.mag_offset_info_b;
    if (!all_finite(refined)) return;
    s.mag_offset_uT = refined;
    status |= kStatusMagOffsetUpdated;
    return;
  }
  if (b.dot(M * b) < min2) b.setZero();  // the calibration is confirmed (or found again)
  // A new offset needs a block mostly rejected with the old one ("persistently off but
  // consistent"); an active offset is dropped as soon as a block contradicts it and finds the
  // calibrated one (the magnet was removed), or replaced by a block that finds another.
  if (!(mostly_disturbed || active) || b == s.mag_offset_uT) return;
  s.mag_offset_uT = b;
  s.mag_offset_info = M;
  s.mag_offset_info_b = M * b;
  status |= kStatusMagOffsetUpdated;
}

template <typename T>
void Qekf<T>::apply_correction(const Vec6 &dx) {
  QekfState<T> &s = state_;
  const Vec3T dtheta = dx.template head<3>();
  const QuatT dq = quat_exp(dtheta);
  s.q_enu_from_imu = dq * s.q_enu_from_imu;
  // Keep the ENU low-pass consistent with the corrected frame (VQF's almost-inertial frame).
  s.accel_lp_enu_m_s2 = dq * s.accel_lp_enu_m_s2;
  if (params_.estimate_gyro_bias) {
    const T clip = coeffs_.gyro_bias_clip_rad_s;
    s.gyro_bias_rad_s = (s.gyro_bias_rad_s + dx.template tail<3>()).cwiseMax(-clip).cwiseMin(clip);
  }
}

template <typename T>
void Qekf<T>::clamp_variances() {
  // Keep the variances from collapsing below what float can represent around the state. (P is
  // symmetric by construction, SymMat6: nothing to symmetrize.)
  GK_UNROLL_FULLY
  for (int i = 0; i < 6; ++i) state_.P(i, i) = std::max(state_.P(i, i), T(1e-14));
}

template <typename T>
QekfOutput<T> Qekf<T>::output(std::uint32_t status) {
  QekfState<T> &s = state_;
  if (s.initialized) status |= kStatusInitialized;
  if (s.heading_initialized) status |= kStatusHeadingInitialized;
  s.last_status = status;
  QekfOutput<T> out;
  out.q_enu_from_imu = s.q_enu_from_imu;
  out.gyro_bias_rad_s = s.gyro_bias_rad_s;
  out.tilt_sigma_rad = std::sqrt(std::max(s.P(0, 0), s.P(1, 1)));
  out.heading_sigma_rad = std::sqrt(s.P(2, 2));
  out.mag_offset_uT = s.mag_offset_uT;
  out.status = status;
  out.valid = s.initialized;
  return out;
}

template class Qekf<float>;
template class Qekf<double>;

}  // namespace gk::fusion
