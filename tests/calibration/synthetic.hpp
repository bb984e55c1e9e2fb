// SPDX-License-Identifier: Apache-2.0
// Synthetic MPU9250/AK8963 data for the calibration tests: true motion, Table-1-sized sensor
// errors (paper Table 1), datasheet noise and 16-bit quantisation through the real counts path.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <random>
#include <vector>

#include "calibration/sensor_model.hpp"

namespace gk::calibration::test {

inline constexpr double kDeg = kRadPerDeg;

/// Datasheet noise densities (DESIGN.md "Testing without hardware").
inline constexpr double kGyroNoiseDensity_dps_rtHz = 0.01;
inline constexpr double kAccelNoiseDensity_g_rtHz = 300e-6;
/// AK8963 per-sample noise, uT (about two counts at 0.15 uT/LSB).
inline constexpr double kMagNoise_uT = 0.3;

/// Per-sample standard deviation of white noise of the given density sampled at rate_hz with the
/// bandwidth of half the rate.
inline double white_sigma(double density, double rate_hz) {
  return density * std::sqrt(rate_hz / 2);
}

struct Rng {
  explicit Rng(unsigned seed) : engine(seed) {}
  double gauss(double sigma) { return std::normal_distribution<double>(0.0, sigma)(engine); }
  double uniform(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(engine);
  }
  Eigen::Vector3d gauss3(double sigma) { return {gauss(sigma), gauss(sigma), gauss(sigma)}; }
  /// Uniformly distributed rotation (Shoemake).
  Eigen::Quaterniond rotation() {
    const double u1 = uniform(0, 1), u2 = uniform(0, 2 * kPi), u3 = uniform(0, 2 * kPi);
    const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
    return Eigen::Quaterniond(a * std::sin(u2), a * std::cos(u2), b * std::sin(u3),
                              b * std::cos(u3))
        .normalized();
  }
  std::mt19937_64 engine;
};

/// The error of one triaxial sensor: nominal = correction^-1 * true + bias (eq. 5, M = G^-1).
struct SensorError {
  Eigen::Matrix3d correction = Eigen::Matrix3d::Identity();  // G, what a perfect fit returns
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();
  Eigen::Vector3d apply(const Eigen::Vector3d &truth) const {
    return correction.inverse() * truth + bias;
  }
};

/// Table 1 of the paper: accelerometer G^a, b^a (m/s^2); magnetometer G^h, b^h (uT).
inline SensorError table1_accel() {
  SensorError e;
  e.correction << 1, -0.02, 0, 0, 0.95, 0.12, 0, 0, 0.92;
  e.bias << 0.56, 0.87, -0.87;
  return e;
}
inline SensorError table1_mag() {
  SensorError e;
  e.correction << 1.11, 0.02, 0, 0, 1.10, 0, 0, 0, 1.05;
  e.bias << 5.71, -39.54, -82.98;
  return e;
}

/// A random error of the sizes in Table 1: scale +-5 %, misalignment and soft-iron coupling of a
/// few degrees (+-0.05 off-diagonal), bias up to bias_max per axis.
inline SensorError random_error(Rng &rng, double bias_max) {
  SensorError e;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      e.correction(i, j) = (i == j) ? 1.0 + rng.uniform(-0.05, 0.05) : rng.uniform(-0.05, 0.05);
    }
  }
  e.bias = Eigen::Vector3d(rng.uniform(-bias_max, bias_max), rng.uniform(-bias_max, bias_max),
                           rng.uniform(-bias_max, bias_max));
  return e;
}

/// The representative of correction in the gauge of the fit: norms fix C only up to a rotation on
/// the left, so compare with the upper-triangular factor (QR with positive diagonal) or the
/// symmetric factor (polar decomposition).
inline Eigen::Matrix3d upper_representative(const Eigen::Matrix3d &c) {
  // C^T C = U^T U with U upper-triangular: Cholesky of C^T C.
  Eigen::Matrix3d u = (c.transpose() * c).llt().matrixU();
  return u;
}
inline Eigen::Matrix3d symmetric_representative(const Eigen::Matrix3d &c) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(c.transpose() * c);
  return es.operatorSqrt();
}

/// Earth field in ENU, uT: 50 uT with 60 deg dip (roughly Beijing, where the paper was measured).
inline Eigen::Vector3d earth_field_enu_uT() {
  return 50.0 * Eigen::Vector3d(0, std::cos(60 * kDeg), -std::sin(60 * kDeg));
}
/// Specific force at rest in ENU, m/s^2 (the accelerometer reads +g up).
inline Eigen::Vector3d rest_specific_force_enu() { return {0, 0, kStandardGravity_m_s2}; }

/// One sample of the truth in the IMU frame and what the unit sends.
struct SyntheticSample {
  Eigen::Vector3d true_accel_m_s2, true_gyro_rad_s, true_mag_uT;
  Eigen::Vector3d nominal_accel_m_s2, nominal_gyro_rad_s, nominal_mag_uT;  // after counts
  RawUnitSample raw;
  bool moving = false;
};

/// The unit model: errors, noise, quantisation through nominal_counts_from_si().
struct UnitModel {
  SensorRanges ranges{GyroRange::Dps500, AccelRange::G4, {140, 118, 170}};
  SensorError accel = table1_accel();
  SensorError mag = table1_mag();
  Eigen::Vector3d gyro_bias_rad_s = Eigen::Vector3d(2.5, -1.8, 3.1) * kDeg;
  double rate_hz = 200.0;
  bool noise = true;

  SyntheticSample measure(const Eigen::Vector3d &accel_m_s2, const Eigen::Vector3d &gyro_rad_s,
                          const Eigen::Vector3d &mag_uT, Rng &rng) const {
    SyntheticSample s;
    s.true_accel_m_s2 = accel_m_s2;
    s.true_gyro_rad_s = gyro_rad_s;
    s.true_mag_uT = mag_uT;
    const double sa =
        noise ? white_sigma(kAccelNoiseDensity_g_rtHz * kStandardGravity_m_s2, rate_hz) : 0;
    const double sg = noise ? white_sigma(kGyroNoiseDensity_dps_rtHz * kDeg, rate_hz) : 0;
    const double sm = noise ? kMagNoise_uT : 0;
    const Eigen::Vector3d a = accel.apply(accel_m_s2) + rng.gauss3(sa);
    const Eigen::Vector3d g = gyro_rad_s + gyro_bias_rad_s + rng.gauss3(sg);
    const Eigen::Vector3d m = mag.apply(mag_uT) + rng.gauss3(sm);
    nominal_counts_from_si(a, g, m, ranges, s.raw);
    UnitSample out;
    convert_unit(s.raw, UnitConversion::from(nominal_calibration(ranges)), out);
    s.nominal_accel_m_s2 = out.accel_m_s2;
    s.nominal_gyro_rad_s = out.gyro_rad_s;
    s.nominal_mag_uT = out.mag_uT;
    return s;
  }
};

/// Continuous tumbling through all orientations: body rates are sums of incommensurate sines
/// (about 1.5 rad/s), integrated exactly per step. The sensor sits at the rotation centre.
inline std::vector<SyntheticSample> tumble(const UnitModel &unit, double duration_s, Rng &rng) {
  std::vector<SyntheticSample> out;
  Eigen::Quaterniond q_world_from_imu = rng.rotation();
  const double dt = 1.0 / unit.rate_hz;
  const auto n = static_cast<std::size_t>(duration_s * unit.rate_hz);
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * dt;
    const Eigen::Vector3d w(1.5 * std::sin(0.71 * t + 0.3), 1.3 * std::sin(0.53 * t + 1.1),
                            1.4 * std::sin(0.37 * t + 2.0));
    const Eigen::Matrix3d r_imu_from_world = q_world_from_imu.conjugate().toRotationMatrix();
    out.push_back(unit.measure(r_imu_from_world * rest_specific_force_enu(), w,
                               r_imu_from_world * earth_field_enu_uT(), rng));
    out.back().moving = true;
    const double angle = w.norm() * dt;
    if (angle > 0) {
      q_world_from_imu =
          (q_world_from_imu * Eigen::Quaterniond(Eigen::AngleAxisd(angle, w.normalized())))
              .normalized();
    }
  }
  return out;
}

/// Pose-and-hold sequence for the accelerometer: hold each of poses for hold_s, then turn to the
/// next over move_s with a smooth (raised-cosine) profile about a centre lever_m away, so that
/// the moving samples carry tangential and centripetal acceleration as a swinging forearm does.
inline std::vector<SyntheticSample> poses_and_moves(const UnitModel &unit,
                                                    const std::vector<Eigen::Quaterniond> &poses,
                                                    double hold_s, double move_s, Rng &rng,
                                                    double lever_m = 0.25) {
  std::vector<SyntheticSample> out;
  const double dt = 1.0 / unit.rate_hz;
  const Eigen::Vector3d lever_imu(lever_m, 0, 0);
  const auto hold_n = static_cast<int>(hold_s * unit.rate_hz);
  const auto move_n = static_cast<int>(move_s * unit.rate_hz);
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const Eigen::Quaterniond &q = poses[k];
    const Eigen::Matrix3d r_imu_from_world = q.conjugate().toRotationMatrix();
    for (int i = 0; i < hold_n; ++i) {
      out.push_back(unit.measure(r_imu_from_world * rest_specific_force_enu(),
                                 Eigen::Vector3d::Zero(), r_imu_from_world * earth_field_enu_uT(),
                                 rng));
    }
    if (k + 1 == poses.size()) break;
    // World-frame rotation from pose k to pose k+1: q_next = dq * q.
    const Eigen::AngleAxisd dq(poses[k + 1] * q.conjugate());
    const Eigen::Vector3d axis_world = dq.axis();
    const double total = dq.angle();
    for (int i = 0; i < move_n; ++i) {
      const double t = (i + 0.5) * dt;
      const double s = 0.5 * (1 - std::cos(kPi * t / move_s));
      const double sd = 0.5 * kPi / move_s * std::sin(kPi * t / move_s);
      const double sdd = 0.5 * (kPi / move_s) * (kPi / move_s) * std::cos(kPi * t / move_s);
      const Eigen::Quaterniond qt =
          Eigen::Quaterniond(Eigen::AngleAxisd(total * s, axis_world)) * q;
      const Eigen::Matrix3d r_world_from_imu = qt.toRotationMatrix();
      const Eigen::Vector3d w_world = axis_world * total * sd;
      const Eigen::Vector3d alpha_world = axis_world * total * sdd;
      const Eigen::Vector3d lever_world = r_world_from_imu * lever_imu;
      const Eigen::Vector3d a_world =
          alpha_world.cross(lever_world) + w_world.cross(w_world.cross(lever_world));
      const Eigen::Matrix3d r_imu_from_world_t = r_world_from_imu.transpose();
      out.push_back(unit.measure(r_imu_from_world_t * (a_world + rest_specific_force_enu()),
                                 r_imu_from_world_t * w_world,
                                 r_imu_from_world_t * earth_field_enu_uT(), rng));
      out.back().moving = true;
    }
  }
  return out;
}

/// Max over fresh, noise-free orientations of the relative norm error after calibration:
/// | |C (nominal - b)| - norm | / norm, nominal = the unit's error model applied to the truth.
inline double max_norm_error(const SensorError &truth_error, const SensorCorrection &fit,
                             const Eigen::Vector3d &field, double norm, Rng &rng) {
  double worst = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d v = rng.rotation().toRotationMatrix() * field;
    const double n = (fit.correction * (truth_error.apply(v) - fit.bias)).norm();
    worst = std::max(worst, std::abs(n - norm) / norm);
  }
  return worst;
}

}  // namespace gk::calibration::test
