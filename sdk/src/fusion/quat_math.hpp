// SPDX-License-Identifier: Apache-2.0
// Small quaternion helpers shared by the fusion filters. Quaternions are Hamilton, (w, x, y, z)
// in meaning (Eigen stores them x, y, z, w), unit norm, named by frame pair destination first.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace gk::fusion {

template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Quat = Eigen::Quaternion<T>;

template <typename T>
bool all_finite(const Vec3<T> &v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

/// Exponential map: the unit quaternion of the rotation vector @p theta_rad (axis * angle).
/// Exact for any angle; uses the series near zero so that tiny steps keep full precision.
template <typename T>
Quat<T> quat_exp(const Vec3<T> &theta_rad) {
  const T angle = theta_rad.norm();
  const T half = T(0.5) * angle;
  T k;  // sin(half) / angle
  if (angle < T(1e-4)) {
    k = T(0.5) - angle * angle / T(48);
  } else {
    k = std::sin(half) / angle;
  }
  return Quat<T>(std::cos(half), k * theta_rad.x(), k * theta_rad.y(), k * theta_rad.z());
}

/// q_enu_from_imu from one accelerometer (specific force, points up at rest) and one magnetometer
/// sample, both in the IMU frame (TRIAD: up from the accelerometer, east = field x up).
/// Returns false when either vector is ~zero or they are parallel.
template <typename T>
bool quat_from_accel_mag(const Vec3<T> &accel_m_s2, const Vec3<T> &mag_uT,
                         Quat<T> &q_enu_from_imu) {
  const T an = accel_m_s2.norm();
  if (!(an > T(1e-6))) return false;
  const Vec3<T> up = accel_m_s2 / an;
  Vec3<T> east = mag_uT.cross(up);  // North x Up = East; the field's vertical part drops out
  const T en = east.norm();
  if (!(en > T(1e-6) * (mag_uT.norm() + T(1e-30)))) return false;
  east /= en;
  const Vec3<T> north = up.cross(east);
  Eigen::Matrix<T, 3, 3> R_enu_from_imu;  // rows: the ENU axes expressed in the IMU frame
  R_enu_from_imu.row(0) = east.transpose();
  R_enu_from_imu.row(1) = north.transpose();
  R_enu_from_imu.row(2) = up.transpose();
  q_enu_from_imu = Quat<T>(R_enu_from_imu).normalized();
  return true;
}

/// Tilt-only q_enu_from_imu from one accelerometer sample (6D): the heading is chosen so that the
/// IMU x axis, projected on the horizontal plane, points east (an arbitrary but fixed convention).
template <typename T>
bool quat_from_accel(const Vec3<T> &accel_m_s2, Quat<T> &q_enu_from_imu) {
  const T an = accel_m_s2.norm();
  if (!(an > T(1e-6))) return false;
  const Vec3<T> up = accel_m_s2 / an;
  // Use the body axis least aligned with up as the "east" hint, so the result is always defined.
  Vec3<T> hint = Vec3<T>::UnitX();
  if (std::abs(up.x()) > T(0.9)) hint = Vec3<T>::UnitY();
  Vec3<T> east = hint - up * up.dot(hint);
  east.normalize();
  const Vec3<T> north = up.cross(east);
  Eigen::Matrix<T, 3, 3> R_enu_from_imu;
  R_enu_from_imu.row(0) = east.transpose();
  R_enu_from_imu.row(1) = north.transpose();
  R_enu_from_imu.row(2) = up.transpose();
  q_enu_from_imu = Quat<T>(R_enu_from_imu).normalized();
  return true;
}

}  // namespace gk::fusion
