// SPDX-License-Identifier: Apache-2.0
// The QEKF's covariance kept as 21 upper-triangle entries (fusion/sym_mat6.hpp) and updated in
// blocks and closed forms (docs/fusion.md, "Cost"): checked against the dense EKF equations
// (eqs. 19-22 and the Joseph form of the heading update) written out here with 6x6 matrices.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <set>

#include "fusion/qekf.hpp"

namespace {

using gk::fusion::Qekf;
using gk::fusion::QekfState;
using gk::fusion::SymMat6;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using V3 = Eigen::Vector3d;

constexpr double kDt = 0.0035;

TEST(SymMat6, PacksTheUpperTriangleOnce) {
  std::set<int> seen;
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) {
      const int k = SymMat6<double>::index(r, c);
      EXPECT_EQ(k, SymMat6<double>::index(c, r));
      EXPECT_GE(k, 0);
      EXPECT_LT(k, SymMat6<double>::kEntries);
      if (r <= c) {
        EXPECT_TRUE(seen.insert(k).second) << r << "," << c;
      }
    }
  }
  EXPECT_EQ(seen.size(), 21u);

  Mat6 upper = Mat6::Zero();
  for (int r = 0; r < 6; ++r) {
    for (int c = r; c < 6; ++c) upper(r, c) = 10 * r + c + 1;
  }
  SymMat6<double> m = SymMat6<double>::from_upper(upper);
  const Mat6 full = m.dense();
  EXPECT_EQ(full, full.transpose());
  EXPECT_EQ(Mat6(full.triangularView<Eigen::Upper>()), upper);
  m(4, 1) = -7;  // the same entry as (1, 4)
  EXPECT_EQ(m(1, 4), -7);
  EXPECT_EQ(m.col(4)(1), -7);
  EXPECT_EQ(SymMat6<double>::identity().dense(), Mat6::Identity());
  EXPECT_TRUE(m.all_finite());
  m(5, 5) = std::nan("");
  EXPECT_FALSE(m.all_finite());
}

// A settled 9D filter at rest with a covariance that has every correlation (tilt-heading,
// attitude-bias), so that no term of the updates is multiplied by zero.
QekfState<double> settled_state_with_full_covariance(const Qekf<double> &proto,
                                                     const Eigen::Quaterniond &q,
                                                     const V3 &field_enu) {
  Qekf<double> f(proto.params());
  const V3 accel = q.conjugate() * V3(0, 0, 9.81);
  const V3 mag = q.conjugate() * field_enu;
  for (int i = 0; i < 2000; ++i) f.update(V3::Zero(), accel, mag, kDt);
  QekfState<double> s = f.state();
  Mat6 L = Mat6::Zero();
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c <= r; ++c) L(r, c) = (r == c ? 1.0 : 0.3) * (r < 3 ? 0.02 : 0.002);
  }
  s.P = SymMat6<double>::from_upper(L * L.transpose());
  s.last_status = 0;
  s.vib_history = 0;  // no vibration energy: the accelerometer variance is (sigma_a / g)^2
  s.vib_energy_m2_s4 = 0;
  s.rest_time_s = 0;
  s.mag_fit_count = 0;  // no offset block ends on the step below
  s.mag_fit_time_s = 0;
  return s;
}

// One 6D step (prediction, eq. 19, and accelerometer update, eqs. 20-22) equals the dense
// equations.
TEST(QekfCovariance, PredictionAndAccelerometerUpdateEqualTheDenseEquations) {
  const Qekf<double> proto;
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.7, V3(1, 2, 3).normalized()));
  const QekfState<double> s0 = settled_state_with_full_covariance(proto, q, V3(0, 20, -40));
  Qekf<double> f(proto.params());
  f.set_state(s0);
  const V3 gyro(0.8, -0.5, 1.1);  // rad/s: turning, so no rest update
  f.update(gyro, q.conjugate() * V3(0, 0, 9.81), kDt);

  const auto &c = f.coefficients();
  const Eigen::Matrix3d R = s0.q_enu_from_imu.toRotationMatrix();
  Mat6 F = Mat6::Identity();
  F.topRightCorner<3, 3>() = -R * kDt;
  Mat6 Q = Mat6::Zero();
  Q.diagonal() << V3::Constant(c.gyro_var_density * kDt), V3::Constant(c.bias_var_rate * kDt);
  const Mat6 P_pred = F * s0.P.dense() * F.transpose() + Q;
  Eigen::Matrix<double, 2, 6> H = Eigen::Matrix<double, 2, 6>::Zero();
  H(0, 1) = -1;
  H(1, 0) = 1;
  const Eigen::Matrix2d S = H * P_pred * H.transpose() + Eigen::Matrix2d::Identity() * c.tilt_var;
  const Eigen::Matrix<double, 6, 2> K = P_pred * H.transpose() * S.inverse();
  const Mat6 expected = P_pred - K * H * P_pred;

  const Mat6 got = f.state().P.dense();
  EXPECT_LT((got - expected).cwiseAbs().maxCoeff(), 1e-12 * expected.cwiseAbs().maxCoeff())
      << "got\n"
      << got << "\nexpected\n"
      << expected;
}

// The heading update in closed form equals the dense Joseph form with the zeroed tilt (and bias)
// gains: the 9D step is the 6D step followed by it.
void expect_heading_update_is_the_joseph_form(bool mag_updates_bias) {
  gk::fusion::QekfParams params;
  params.mag_updates_bias = mag_updates_bias;
  const Qekf<double> proto(params);
  const V3 field_enu(0, 16, -42);  // uT: dip 69 deg, BROAD's
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.7, V3(1, 2, 3).normalized()));
  const QekfState<double> s0 = settled_state_with_full_covariance(proto, q, field_enu);
  const V3 gyro(0.02, -0.01, 0.03);
  const V3 accel = q.conjugate() * V3(0, 0, 9.81);
  const V3 mag = q.conjugate() * field_enu;

  Qekf<double> f6(params), f9(params);
  f6.set_state(s0);
  f9.set_state(s0);
  f6.update(gyro, accel, kDt);
  const auto out9 = f9.update(gyro, accel, mag, kDt);
  ASSERT_FALSE(out9.status & gk::fusion::kStatusMagDisturbed);

  // The field as the filter sees it after the accelerometer update.
  const QekfState<double> &s6 = f6.state();
  const V3 m_enu = s6.q_enu_from_imu * (mag - s6.mag_offset_uT);
  const double h = std::hypot(m_enu.x(), m_enu.y());
  const double norm = m_enu.norm();
  const double dip = std::asin(-m_enu.z() / norm);
  const auto &c = f9.coefficients();
  const double dev_n = std::abs(norm - s0.mag_ref_norm_uT) / s0.mag_ref_norm_uT;
  const double dev_d = std::abs(dip - s0.mag_ref_dip_rad);
  const double r = c.mag_var_uT2 / (h * h) *
                   (1 + std::pow(dev_n / c.mag_norm_tolerance, 2) +
                    std::pow(dev_d / c.mag_dip_tolerance_rad, 2));
  // psi_meas = dtheta_z + tan(dip) dtheta_y to first order (docs/fusion.md).
  Eigen::Matrix<double, 1, 6> H = Eigen::Matrix<double, 1, 6>::Zero();
  H(0, 1) = -m_enu.z() / h;
  H(0, 2) = 1;
  const Mat6 P = s6.P.dense();
  const double S = (H * P * H.transpose())(0, 0) + r;
  Vec6 K = P * H.transpose() / S;
  K(0) = 0;
  K(1) = 0;
  if (!mag_updates_bias) K.tail<3>().setZero();
  const Mat6 IKH = Mat6::Identity() - K * H;
  const Mat6 expected = IKH * P * IKH.transpose() + K * r * K.transpose();

  const Mat6 got = f9.state().P.dense();
  EXPECT_LT((got - expected).cwiseAbs().maxCoeff(), 1e-9 * expected.cwiseAbs().maxCoeff())
      << "got\n"
      << got << "\nexpected\n"
      << expected;
  EXPECT_GT(std::abs(got(2, 2) - P(2, 2)), 1e-6 * P(2, 2));  // the update did something
}

TEST(QekfCovariance, HeadingUpdateIsTheJosephFormWithTheTiltGainZeroed) {
  expect_heading_update_is_the_joseph_form(false);
}

TEST(QekfCovariance, HeadingUpdateIsTheJosephFormAlsoWhenItUpdatesTheBias) {
  expect_heading_update_is_the_joseph_form(true);
}

// Over a long run with turns, rests and a disturbed field the covariance stays positive definite
// (the closed forms lose nothing the dense Joseph form kept).
TEST(QekfCovariance, StaysPositiveDefinite) {
  Qekf<float> f;
  const Eigen::Vector3f field_enu(0, 16, -42);
  Eigen::Quaternionf q = Eigen::Quaternionf::Identity();
  for (int i = 0; i < 40000; ++i) {
    const float t = static_cast<float>(i) * static_cast<float>(kDt);
    const bool rest = (i / 3000) % 2 == 1;
    const Eigen::Vector3f w =
        rest ? Eigen::Vector3f::Zero()
             : Eigen::Vector3f(2.0f * std::sin(1.3f * t), 1.5f * std::cos(0.7f * t), 3.0f);
    q = (q * gk::fusion::quat_exp<float>(w * static_cast<float>(kDt))).normalized();
    Eigen::Vector3f mag = q.conjugate() * field_enu;
    if (i > 20000 && i < 24000) mag += Eigen::Vector3f(30, 0, 0);  // a magnet nearby
    f.update(w, q.conjugate() * Eigen::Vector3f(0, 0, 9.81f), mag, static_cast<float>(kDt));
    if (i % 500 == 0) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix<float, 6, 6>> eig(f.state().P.dense());
      ASSERT_GT(eig.eigenvalues().minCoeff(), 0.0f) << "sample " << i;
    }
  }
}

}  // namespace
