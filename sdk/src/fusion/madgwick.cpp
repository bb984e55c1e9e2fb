// SPDX-License-Identifier: Apache-2.0
// Madgwick filter (docs/fusion.md). The objective and its Jacobian are written for the ENU frame:
// gravity reference (0, 0, 1), field reference (0, b_N, b_U), q = q_enu_from_imu, so that
// f = R(q)^T d - s (the reference seen from the sensor minus the measurement).
#include "fusion/madgwick.hpp"

#include <cmath>

namespace gk::fusion {

namespace {

// Madgwick<T>::objective_gradient(), inlined into the update: a call there cost more than the
// arithmetic around it.
template <typename T>
[[gnu::always_inline]] inline Eigen::Matrix<T, 4, 1> gradient(const Eigen::Matrix<T, 4, 1> &q,
                                                              const Vec3<T> &a, const Vec3<T> *m,
                                                              T bn, T bu) {
  using Vec4T = Eigen::Matrix<T, 4, 1>;
  const T w = q(0), x = q(1), y = q(2), z = q(3);
  // Gravity: f_g = R^T e_z - a, J_g = d f_g / d(w, x, y, z).
  const T fg0 = T(2) * (x * z - w * y) - a.x();
  const T fg1 = T(2) * (y * z + w * x) - a.y();
  const T fg2 = T(1) - T(2) * (x * x + y * y) - a.z();
  Vec4T grad;
  grad(0) = -T(2) * y * fg0 + T(2) * x * fg1;
  grad(1) = T(2) * z * fg0 + T(2) * w * fg1 - T(4) * x * fg2;
  grad(2) = -T(2) * w * fg0 + T(2) * z * fg1 - T(4) * y * fg2;
  grad(3) = T(2) * x * fg0 + T(2) * y * fg1;
  if (m != nullptr) {
    // Field: f_b = R^T (0, bn, bu) - m.
    const T fb0 = bn * T(2) * (x * y + w * z) + bu * T(2) * (x * z - w * y) - m->x();
    const T fb1 = bn * (T(1) - T(2) * (x * x + z * z)) + bu * T(2) * (y * z + w * x) - m->y();
    const T fb2 = bn * T(2) * (y * z - w * x) + bu * (T(1) - T(2) * (x * x + y * y)) - m->z();
    const T bn2 = T(2) * bn, bu2 = T(2) * bu, bn4 = T(4) * bn, bu4 = T(4) * bu;
    grad(0) += (bn2 * z - bu2 * y) * fb0 + bu2 * x * fb1 - bn2 * x * fb2;
    grad(1) += (bn2 * y + bu2 * z) * fb0 + (-bn4 * x + bu2 * w) * fb1 + (-bn2 * w - bu4 * x) * fb2;
    grad(2) += (bn2 * x - bu2 * w) * fb0 + bu2 * z * fb1 + (bn2 * z - bu4 * y) * fb2;
    grad(3) += (bn2 * w + bu2 * x) * fb0 + (-bn4 * z + bu2 * y) * fb1 + bn2 * y * fb2;
  }
  return grad;
}

// R(q) v for a unit quaternion, written out (Eigen's transformVector is an out-of-line call).
template <typename T>
[[gnu::always_inline]] inline Vec3<T> rotate(const Quat<T> &q, const Vec3<T> &v) {
  const Vec3<T> u = q.vec();
  const Vec3<T> t = T(2) * u.cross(v);
  return v + q.w() * t + u.cross(t);
}

}  // namespace

template <typename T>
typename Madgwick<T>::Vec4T Madgwick<T>::objective_gradient(const Vec4T &q, const Vec3T &a,
                                                            const Vec3T *m, T bn, T bu) {
  return gradient(q, a, m, bn, bu);
}

template <typename T>
MadgwickOutput<T> Madgwick<T>::update(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2,
                                      const Vec3T &mag_uT, T dt_s) {
  return step(gyro_rad_s, accel_m_s2, params_.use_magnetometer ? &mag_uT : nullptr, dt_s);
}

template <typename T>
MadgwickOutput<T> Madgwick<T>::update(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2, T dt_s) {
  return step(gyro_rad_s, accel_m_s2, nullptr, dt_s);
}

template <typename T>
MadgwickOutput<T> Madgwick<T>::step(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2,
                                    const Vec3T *mag_uT, T dt_s) {
  MadgwickState<T> &s = state_;
  std::uint32_t status = 0;
  const bool dt_ok = std::isfinite(dt_s) && dt_s > T(0) && dt_s <= static_cast<T>(params_.max_dt_s);
  const bool gyro_ok = all_finite(gyro_rad_s);
  const T an = accel_m_s2.norm();
  const bool accel_ok = all_finite(accel_m_s2) && an > T(1e-6);
  bool mag_ok = false;
  T mn = T(0);
  if (mag_uT != nullptr) {
    mn = mag_uT->norm();
    mag_ok = all_finite(*mag_uT) && mn > T(1e-6);
    if (!mag_ok) status |= kStatusMagInvalid;
  }
  if (!dt_ok) status |= kStatusDtInvalid;
  if (!gyro_ok) status |= kStatusGyroInvalid;
  if (!accel_ok) status |= kStatusAccelInvalid;

  if (dt_ok && !s.initialized && accel_ok) {
    // Same start as the QEKF: tilt (and heading) from the first usable sample.
    bool heading = mag_ok && quat_from_accel_mag(accel_m_s2, *mag_uT, s.q_enu_from_imu);
    if (heading || quat_from_accel(accel_m_s2, s.q_enu_from_imu)) {
      s.initialized = true;
      s.heading_initialized = heading;
    }
  } else if (dt_ok && s.initialized && gyro_ok) {
    QuatT &q = s.q_enu_from_imu;
    // q_dot = 1/2 q * (0, omega) - beta * grad / |grad|, integrated over dt.
    const QuatT omega(T(0), gyro_rad_s.x(), gyro_rad_s.y(), gyro_rad_s.z());
    Vec4T qdot = T(0.5) * (q * omega).coeffs();  // x, y, z, w storage
    // Speed (it is the baseline of the QEKF's cost ratios, tests/fusion/bm_madgwick_reference.cpp):
    // reciprocals multiplied, not divided, and the horizontal field by sqrt, not std::hypot (a
    // libm call guarding an overflow that a field of unit norm cannot reach).
    if (accel_ok) {
      const Vec4T qv(q.w(), q.x(), q.y(), q.z());
      const Vec3T a = accel_m_s2 * (T(1) / an);
      Vec4T grad;
      if (mag_ok) {
        const Vec3T m = *mag_uT * (T(1) / mn);
        const Vec3T h = rotate(q, m);  // field seen in ENU
        grad = gradient(qv, a, &m, std::sqrt(h.x() * h.x() + h.y() * h.y()), h.z());
      } else {
        grad = gradient(qv, a, static_cast<const Vec3T *>(nullptr), T(0), T(0));
      }
      const T gn2 = grad.squaredNorm();
      if (gn2 > T(0)) {
        const T k = static_cast<T>(params_.beta_rad_s) / std::sqrt(gn2);
        qdot(3) -= k * grad(0);
        qdot(0) -= k * grad(1);
        qdot(1) -= k * grad(2);
        qdot(2) -= k * grad(3);
      }
    }
    q.coeffs() += qdot * dt_s;
    q.coeffs() *= T(1) / q.coeffs().norm();
    if (!(std::isfinite(q.w()) && std::isfinite(q.x()) && std::isfinite(q.y()) &&
          std::isfinite(q.z()))) {
      reset();
      status |= kStatusRecovered;
    }
  }
  if (s.initialized) status |= kStatusInitialized;
  if (s.heading_initialized) status |= kStatusHeadingInitialized;
  MadgwickOutput<T> out;
  out.q_enu_from_imu = s.q_enu_from_imu;
  out.status = status;
  out.valid = s.initialized;
  return out;
}

template class Madgwick<float>;
template class Madgwick<double>;

}  // namespace gk::fusion
