// SPDX-License-Identifier: Apache-2.0
// The Madgwick gradient-descent orientation filter (Madgwick, Harrison, Vaidyanathan 2011), MARG
// (9D) and IMU (6D) versions, written here as the baseline the QEKF is measured against
// (docs/fusion.md). Same conventions as the QEKF: ENU navigation frame, output q_enu_from_imu,
// Params / State split, templated on the scalar, no allocation per update.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>

#include "fusion/quat_math.hpp"
#include "fusion/status.hpp"

namespace gk::fusion {

struct MadgwickParams {
  /// Gradient-descent gain beta [rad/s]: the rate at which the accelerometer/magnetometer pull
  /// the estimate. Madgwick's own suggestion is sqrt(3/4) * gyro error; default: best single
  /// value on BROAD (docs/fusion.md).
  double beta_rad_s = 0.05;
  /// Use the magnetometer (MARG, 9D). false: IMU (6D) version.
  bool use_magnetometer = true;
  /// Samples with dt_s above this are skipped [s].
  double max_dt_s = 1.0;
};

template <typename T>
struct MadgwickState {
  Quat<T> q_enu_from_imu = Quat<T>::Identity();
  bool initialized = false;
  bool heading_initialized = false;
};

template <typename T>
struct MadgwickOutput {
  Quat<T> q_enu_from_imu = Quat<T>::Identity();  ///< Hamilton; w, x, y, z in meaning
  std::uint32_t status = 0;                      ///< StatusBit mask
  bool valid = false;                            ///< initialised and finite
};

template <typename T>
class Madgwick {
 public:
  using Vec3T = Vec3<T>;
  using Vec4T = Eigen::Matrix<T, 4, 1>;
  using QuatT = Quat<T>;

  explicit Madgwick(const MadgwickParams &params = MadgwickParams()) : params_(params) {}

  /// gyro_rad_s [rad/s], accel_m_s2 [m/s^2], mag_uT [uT] in the IMU frame; dt_s [s].
  MadgwickOutput<T> update(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2, const Vec3T &mag_uT,
                           T dt_s);
  /// IMU (6D) update.
  MadgwickOutput<T> update(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2, T dt_s);

  void reset() { state_ = MadgwickState<T>(); }
  const MadgwickParams &params() const { return params_; }
  const MadgwickState<T> &state() const { return state_; }
  void set_state(const MadgwickState<T> &state) { state_ = state; }

  /// Gradient J^T f of Madgwick's objective 0.5 |f|^2 at q (w, x, y, z), for unit vectors
  /// accel_unit (IMU frame) and, if mag_unit is given, the magnetometer with the earth reference
  /// (0, b_north, b_up) in ENU. Exposed for the finite-difference test.
  static Vec4T objective_gradient(const Vec4T &q_wxyz, const Vec3T &accel_unit,
                                  const Vec3T *mag_unit, T b_north, T b_up);

 private:
  MadgwickOutput<T> step(const Vec3T &gyro_rad_s, const Vec3T &accel_m_s2, const Vec3T *mag_uT,
                         T dt_s);

  MadgwickParams params_;
  MadgwickState<T> state_;
};

extern template class Madgwick<float>;
extern template class Madgwick<double>;

}  // namespace gk::fusion
