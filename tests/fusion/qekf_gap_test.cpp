// SPDX-License-Identifier: Apache-2.0
// The operations the engine needs from the QEKF between samples (fusion/qekf.hpp): a gap in the
// samples bridged by widening the attitude variance, and the residual gyro bias started over.
#include <gtest/gtest.h>

#include <cmath>

#include "fusion/qekf.hpp"

namespace {

using gk::fusion::Qekf;

constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr float kDt = 0.01f;  // 100 Hz, the glove's rate

Eigen::Vector3f gravity_in_imu(const Eigen::Quaternionf &q_enu_from_imu) {
  return q_enu_from_imu.conjugate() * Eigen::Vector3f(0.0f, 0.0f, 9.81f);
}

double angle_between(const Eigen::Quaternionf &a, const Eigen::Quaternionf &b) {
  return 2.0 * std::acos(std::min(1.0, std::abs(static_cast<double>((a * b.conjugate()).w()))));
}

// A 6D filter converged at rest, level.
Qekf<float> settled_filter() {
  Qekf<float> f;
  const Eigen::Vector3f accel = gravity_in_imu(Eigen::Quaternionf::Identity());
  for (int i = 0; i < 500; ++i) f.update(Eigen::Vector3f::Zero(), accel, kDt);
  return f;
}

TEST(QekfGapBridge, WidensOnlyTheAttitudeVariance) {
  Qekf<float> f = settled_filter();
  const auto before = f.state();
  const float sigma_rad = 0.3f;
  f.bridge_gap(sigma_rad);
  const auto &after = f.state();
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) {
      const float expected = before.P(r, c) + (r == c && r < 3 ? sigma_rad * sigma_rad : 0.0f);
      EXPECT_FLOAT_EQ(after.P(r, c), expected) << r << "," << c;
    }
  }
  EXPECT_EQ(after.gyro_bias_rad_s, before.gyro_bias_rad_s);
  EXPECT_EQ(after.q_enu_from_imu.coeffs(), before.q_enu_from_imu.coeffs());
  EXPECT_TRUE(after.initialized);
}

TEST(QekfGapBridge, DoesNothingBeforeInitialisation) {
  Qekf<float> f;
  const auto before = f.state();
  f.bridge_gap(0.5f);
  EXPECT_FALSE(f.state().initialized);
  EXPECT_EQ(f.state().P, before.P);
}

// The hand turned 40 deg about the vertical during a gap the gyro did not see. Without the
// bridge the filter's heading variance is small and its heading gate refuses the magnetometer as
// disturbed; bridged, it takes the heading at once.
TEST(QekfGapBridge, TakesTheHeadingAgainWhereTheUnbridgedFilterRefusesIt) {
  const Eigen::Vector3f field_enu(0.0f, 20.0f, -40.0f);  // uT: mid latitudes
  Qekf<float> bridged;
  const Eigen::Quaternionf level = Eigen::Quaternionf::Identity();
  for (int i = 0; i < 500; ++i) {
    bridged.update(Eigen::Vector3f::Zero(), gravity_in_imu(level), level.conjugate() * field_enu,
                   kDt);
  }
  Qekf<float> unbridged = bridged;
  bridged.bridge_gap(0.5f);
  const Eigen::Quaternionf q_true(
      Eigen::AngleAxisf(static_cast<float>(40.0 * kDeg), Eigen::Vector3f::UnitZ()));
  const Eigen::Vector3f accel = gravity_in_imu(q_true);
  const Eigen::Vector3f mag = q_true.conjugate() * field_enu;
  gk::fusion::QekfOutput<float> out_bridged, out_unbridged;
  for (int i = 0; i < 30; ++i) {
    out_bridged = bridged.update(Eigen::Vector3f::Zero(), accel, mag, kDt);
    out_unbridged = unbridged.update(Eigen::Vector3f::Zero(), accel, mag, kDt);
  }
  const double err_bridged = angle_between(out_bridged.q_enu_from_imu, q_true);
  const double err_unbridged = angle_between(out_unbridged.q_enu_from_imu, q_true);
  EXPECT_LT(err_bridged, 5.0 * kDeg);
  EXPECT_GT(err_unbridged, 30.0 * kDeg);
}

TEST(QekfGyroBiasRestart, ZeroesTheResidualAndItsCorrelation) {
  Qekf<float> f = settled_filter();
  auto state = f.state();
  state.gyro_bias_rad_s = Eigen::Vector3f(0.01f, -0.02f, 0.005f);
  for (int r = 0; r < 3; ++r) {
    for (int c = 3; c < 6; ++c) state.P(r, c) = 1e-6f;  // the same entry as (c, r)
  }
  f.set_state(state);
  f.restart_gyro_bias();
  const auto &after = f.state();
  const Eigen::Matrix<float, 6, 6> P_after = after.P.dense();
  const Eigen::Matrix<float, 6, 6> P_before = state.P.dense();
  EXPECT_TRUE(after.gyro_bias_rad_s.isZero());
  EXPECT_TRUE((P_after.topRightCorner<3, 3>().isZero()));
  EXPECT_TRUE((P_after.bottomLeftCorner<3, 3>().isZero()));
  const Eigen::Matrix3f expected =
      Eigen::Matrix3f::Identity() * f.coefficients().gyro_bias_init_var;
  EXPECT_EQ(Eigen::Matrix3f(P_after.bottomRightCorner<3, 3>()), expected);
  EXPECT_EQ(Eigen::Matrix3f(P_after.topLeftCorner<3, 3>()),
            Eigen::Matrix3f(P_before.topLeftCorner<3, 3>()));
  EXPECT_EQ(after.q_enu_from_imu.coeffs(), state.q_enu_from_imu.coeffs());
}

}  // namespace
