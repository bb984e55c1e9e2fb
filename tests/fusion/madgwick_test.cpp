// SPDX-License-Identifier: Apache-2.0
// The Madgwick baseline: its gradient against finite differences, convergence, 6D mode, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "fusion/madgwick.hpp"

namespace {

using gk::fusion::Madgwick;
using gk::fusion::MadgwickParams;

template <typename T>
class MadgwickTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(MadgwickTest, Scalars);

double angle_between(const Eigen::Quaterniond &a, const Eigen::Quaterniond &b) {
  return 2.0 * std::acos(std::min(1.0, std::abs((a * b.conjugate()).w())));
}

TEST(MadgwickGradient, MatchesFiniteDifferencesOfTheObjective) {
  const Eigen::Vector4d q = Eigen::Vector4d(0.8, 0.3, -0.4, 0.2).normalized();
  const Eigen::Vector3d a = Eigen::Vector3d(0.1, -0.3, 0.9).normalized();
  const Eigen::Vector3d m = Eigen::Vector3d(0.4, 0.5, -0.7).normalized();
  const double bn = 0.45, bu = -0.89;
  auto objective = [&](const Eigen::Vector4d &p) {
    const Eigen::Quaterniond qq(p(0), p(1), p(2), p(3));  // not normalised: f is polynomial
    const Eigen::Matrix3d R = qq.toRotationMatrix();      // exact for |q| = 1 only, so use
    (void)R;                                              // the polynomial form below
    const double w = p(0), x = p(1), y = p(2), z = p(3);
    const Eigen::Vector3d fg(2 * (x * z - w * y) - a.x(), 2 * (y * z + w * x) - a.y(),
                             1 - 2 * (x * x + y * y) - a.z());
    const Eigen::Vector3d fb(bn * 2 * (x * y + w * z) + bu * 2 * (x * z - w * y) - m.x(),
                             bn * (1 - 2 * (x * x + z * z)) + bu * 2 * (y * z + w * x) - m.y(),
                             bn * 2 * (y * z - w * x) + bu * (1 - 2 * (x * x + y * y)) - m.z());
    return 0.5 * (fg.squaredNorm() + fb.squaredNorm());
  };
  const Eigen::Vector4d grad = Madgwick<double>::objective_gradient(q, a, &m, bn, bu);
  for (int i = 0; i < 4; ++i) {
    Eigen::Vector4d h = Eigen::Vector4d::Zero();
    h(i) = 1e-6;
    const double fd = (objective(q + h) - objective(q - h)) / 2e-6;
    EXPECT_NEAR(grad(i), fd, 1e-6) << "component " << i;
  }
}

TYPED_TEST(MadgwickTest, ConvergesToTheTrueOrientation) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  const Eigen::Quaterniond q_true(Eigen::AngleAxisd(0.9, Eigen::Vector3d(1, -2, 1).normalized()));
  const Eigen::Vector3d accel = q_true.conjugate() * Eigen::Vector3d(0, 0, 9.81);
  const Eigen::Vector3d mag = q_true.conjugate() * Eigen::Vector3d(0, 20, -40);
  for (bool use_mag : {true, false}) {
    MadgwickParams p;
    p.beta_rad_s = 0.3;
    p.use_magnetometer = use_mag;
    Madgwick<T> f(p);
    f.update(V::Zero(), accel.cast<T>(), mag.cast<T>(), T(0.0035));
    // Start 30 deg off.
    auto st = f.state();
    st.q_enu_from_imu =
        (Eigen::Quaternion<T>(Eigen::AngleAxis<T>(T(0.5), V::UnitY())) * st.q_enu_from_imu)
            .normalized();
    f.set_state(st);
    gk::fusion::MadgwickOutput<T> out;
    for (int i = 0; i < 5000; ++i)
      out = f.update(V::Zero(), accel.cast<T>(), mag.cast<T>(), T(0.0035));
    const Eigen::Quaterniond est = out.q_enu_from_imu.template cast<double>();
    if (use_mag) {
      EXPECT_LT(angle_between(est, q_true), 0.01);
    } else {
      const Eigen::Vector3d up_est = est.conjugate() * Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d up_true = q_true.conjugate() * Eigen::Vector3d::UnitZ();
      EXPECT_LT(std::acos(std::min(1.0, up_est.dot(up_true))), 0.01);
    }
  }
}

TYPED_TEST(MadgwickTest, BadSamplesAreFlaggedAndSkipped) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  const T nan = std::numeric_limits<T>::quiet_NaN();
  Madgwick<T> f;
  const V accel(T(0), T(0), T(9.81)), mag(T(0), T(20), T(-40));
  f.update(V::Zero(), accel, mag, T(0.0035));
  auto out = f.update(V(nan, 0, 0), accel, mag, T(0.0035));
  EXPECT_TRUE(out.status & gk::fusion::kStatusGyroInvalid);
  out = f.update(V::Zero(), accel, mag, T(-1));
  EXPECT_TRUE(out.status & gk::fusion::kStatusDtInvalid);
  out = f.update(V::Zero(), V(nan, 0, 0), mag, T(0.0035));
  EXPECT_TRUE(out.status & gk::fusion::kStatusAccelInvalid);
  out = f.update(V::Zero(), accel, V(0, nan, 0), T(0.0035));
  EXPECT_TRUE(out.status & gk::fusion::kStatusMagInvalid);
  EXPECT_TRUE(out.q_enu_from_imu.coeffs().allFinite());
  EXPECT_TRUE(out.valid);
  EXPECT_NEAR(static_cast<double>(out.q_enu_from_imu.w()), 1.0, 1e-3);
}

}  // namespace
