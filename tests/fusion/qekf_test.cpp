// SPDX-License-Identifier: Apache-2.0
// Behaviour of the QEKF (docs/fusion.md): initialisation, convergence, bias estimation,
// heading-only magnetometer handling, 6D mode and robustness to bad samples, for float and double.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "fusion/qekf.hpp"

namespace {

using gk::fusion::Qekf;
using gk::fusion::QekfParams;

constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr double kDt = 0.0035;

double sq(double v) { return v * v; }

// Earth field in ENU at mid latitudes: 20 uT north, 40 uT down.
template <typename T>
Eigen::Matrix<T, 3, 1> field_enu() {
  return Eigen::Matrix<T, 3, 1>(T(0), T(20), T(-40));
}

template <typename T>
struct Sensors {
  Eigen::Matrix<T, 3, 1> accel, mag;
};

// Perfect sensor readings for a body at rest with orientation q_enu_from_imu.
template <typename T>
Sensors<T> at_rest(const Eigen::Quaternion<T> &q_enu_from_imu) {
  const Eigen::Quaternion<T> q_imu_from_enu = q_enu_from_imu.conjugate();
  return {q_imu_from_enu * Eigen::Matrix<T, 3, 1>(T(0), T(0), T(9.81)),
          q_imu_from_enu * field_enu<T>()};
}

// The errors are computed in double: in float, 2 acos(w) near w = 1 resolves only about
// 3e-4 rad (0.02 deg), above some of the limits below.
template <typename T>
double angle_between(const Eigen::Quaternion<T> &a, const Eigen::Quaternion<T> &b) {
  const Eigen::Quaterniond e = a.template cast<double>() * b.template cast<double>().conjugate();
  return 2.0 * std::acos(std::min(1.0, std::abs(e.w())));
}

// Heading part of the error q_est * conj(q_ref) (BROAD's metric).
template <typename T>
double heading_error(const Eigen::Quaternion<T> &est, const Eigen::Quaternion<T> &ref) {
  const Eigen::Quaterniond e =
      (est.template cast<double>() * ref.template cast<double>().conjugate()).normalized();
  return 2.0 * std::atan(std::abs(e.z() / e.w()));
}

template <typename T>
double inclination_error(const Eigen::Quaternion<T> &est, const Eigen::Quaternion<T> &ref) {
  const Eigen::Quaterniond e =
      (est.template cast<double>() * ref.template cast<double>().conjugate()).normalized();
  const double w = e.w(), z = e.z();
  return 2.0 * std::acos(std::min(1.0, std::sqrt(w * w + z * z)));
}

template <typename T>
Eigen::Quaternion<T> some_orientation() {
  return Eigen::Quaternion<T>(
      Eigen::AngleAxis<T>(T(0.7), Eigen::Matrix<T, 3, 1>(1, 2, 3).normalized()));
}

template <typename T>
class QekfTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(QekfTest, Scalars);

TYPED_TEST(QekfTest, InitialisesFromFirstAccelAndMagSample) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  Qekf<T> f;
  EXPECT_FALSE(f.state().initialized);
  const auto q_true = some_orientation<T>();
  const auto s = at_rest(q_true);
  const auto out = f.update(V::Zero(), s.accel, s.mag, T(kDt));
  EXPECT_TRUE(out.valid);
  EXPECT_TRUE(out.status & gk::fusion::kStatusInitialized);
  EXPECT_TRUE(out.status & gk::fusion::kStatusHeadingInitialized);
  EXPECT_LT(angle_between(out.q_enu_from_imu, q_true), 1e-3);
}

TYPED_TEST(QekfTest, StaysAtTruthAtRestAndNormalised) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  Qekf<T> f;
  const auto q_true = some_orientation<T>();
  const auto s = at_rest(q_true);
  typename gk::fusion::QekfOutput<T> out;
  for (int i = 0; i < 3000; ++i) out = f.update(V::Zero(), s.accel, s.mag, T(kDt));
  EXPECT_LT(angle_between(out.q_enu_from_imu, q_true), 1e-3);
  EXPECT_NEAR(static_cast<double>(out.q_enu_from_imu.norm()), 1.0, 1e-5);
  EXPECT_TRUE(out.status & gk::fusion::kStatusAtRest);
}

TYPED_TEST(QekfTest, FollowsAConstantRotationWithoutLag) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  Qekf<T> f;
  Eigen::Quaternion<T> q_true = some_orientation<T>();
  const V omega(T(0.3), T(-0.5), T(0.8));  // rad/s, IMU frame
  for (int i = 0; i < 2000; ++i) {
    const auto s = at_rest(q_true);
    const auto out = f.update(omega, s.accel, s.mag, T(kDt));
    EXPECT_LT(angle_between(out.q_enu_from_imu, q_true), 0.5 * kDeg) << "step " << i;
    q_true = (q_true * gk::fusion::quat_exp<T>(omega * T(kDt))).normalized();
  }
}

TYPED_TEST(QekfTest, ConvergesFromAWrongStateAndLearnsGyroBiasAtRest) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  Qekf<T> f;
  const auto q_true = some_orientation<T>();
  const auto s = at_rest(q_true);
  f.update(V::Zero(), s.accel, s.mag, T(kDt));
  auto st = f.state();
  // 20 deg tilt and 30 deg heading off, with matching uncertainty.
  st.q_enu_from_imu = (Eigen::Quaternion<T>(Eigen::AngleAxis<T>(T(20 * kDeg), V::UnitX())) *
                       Eigen::Quaternion<T>(Eigen::AngleAxis<T>(T(30 * kDeg), V::UnitZ())) * q_true)
                          .normalized();
  for (int i = 0; i < 3; ++i) st.P(i, i) = T(0.3);
  f.set_state(st);
  const V bias(T(0.01), T(-0.02), T(0.015));  // rad/s
  typename gk::fusion::QekfOutput<T> out;
  for (int i = 0; i < 20000; ++i) out = f.update(bias, s.accel, s.mag, T(kDt));
  EXPECT_LT(angle_between(out.q_enu_from_imu, q_true), 0.5 * kDeg);
  EXPECT_LT(static_cast<double>((out.gyro_bias_rad_s - bias).norm()), 1e-3);
}

TYPED_TEST(QekfTest, DisturbedFieldCannotTiltTheInclination) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  const auto q_true = some_orientation<T>();
  const auto s = at_rest(q_true);
  // A field that keeps the reference norm and dip but points 25 deg off must not move the tilt
  // (heading-only update), and a field of a different norm must be rejected.
  {
    QekfParams p;
    p.mag_gate_sigmas = 0;  // let the off-north field through to test the projection
    Qekf<T> f(p);
    for (int i = 0; i < 500; ++i) f.update(V::Zero(), s.accel, s.mag, T(kDt));
    const Eigen::Quaternion<T> rot(Eigen::AngleAxis<T>(T(25 * kDeg), V::UnitZ()));
    const V mag_rotated = q_true.conjugate() * (rot * field_enu<T>());
    typename gk::fusion::QekfOutput<T> out;
    for (int i = 0; i < 5000; ++i) out = f.update(V::Zero(), s.accel, mag_rotated, T(kDt));
    EXPECT_LT(inclination_error(out.q_enu_from_imu, q_true), 0.01 * kDeg);
    EXPECT_GT(heading_error(out.q_enu_from_imu, q_true), 5 * kDeg);  // it did follow the field
  }
  {
    Qekf<T> f;
    for (int i = 0; i < 500; ++i) f.update(V::Zero(), s.accel, s.mag, T(kDt));
    const V mag_strong = s.mag * T(1.5) + V(T(10), T(-5), T(3));
    typename gk::fusion::QekfOutput<T> out;
    for (int i = 0; i < 2000; ++i) out = f.update(V::Zero(), s.accel, mag_strong, T(kDt));
    EXPECT_TRUE(out.status & gk::fusion::kStatusMagDisturbed);
    EXPECT_LT(angle_between(out.q_enu_from_imu, q_true), 0.1 * kDeg);
  }
}

TYPED_TEST(QekfTest, ReacquiresHeadingAfterADisturbanceEnds) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  QekfParams p;
  p.mag_new_field_time_s = 0;
  Qekf<T> f(p);
  const auto q_true = some_orientation<T>();
  const auto s = at_rest(q_true);
  for (int i = 0; i < 500; ++i) f.update(V::Zero(), s.accel, s.mag, T(kDt));
  // Disturbed for 10 s while an unmodelled heading drift of 15 deg builds up.
  auto st = f.state();
  st.q_enu_from_imu =
      (Eigen::Quaternion<T>(Eigen::AngleAxis<T>(T(15 * kDeg), V::UnitZ())) * st.q_enu_from_imu)
          .normalized();
  f.set_state(st);
  for (int i = 0; i < 3000; ++i) f.update(V::Zero(), s.accel, (s.mag * T(2)).eval(), T(kDt));
  typename gk::fusion::QekfOutput<T> out;
  for (int i = 0; i < 30000; ++i) out = f.update(V::Zero(), s.accel, s.mag, T(kDt));
  EXPECT_FALSE(out.status & gk::fusion::kStatusMagDisturbed);
  EXPECT_LT(heading_error(out.q_enu_from_imu, q_true), 1 * kDeg);
}

TYPED_TEST(QekfTest, SixDModeKeepsInclinationAndIgnoresMagnetometer) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  QekfParams p;
  p.use_magnetometer = false;
  Qekf<T> f(p);
  const auto q_true = some_orientation<T>();
  const auto s = at_rest(q_true);
  typename gk::fusion::QekfOutput<T> out;
  for (int i = 0; i < 2000; ++i) out = f.update(V::Zero(), s.accel, (s.mag * T(3)).eval(), T(kDt));
  EXPECT_FALSE(out.status & gk::fusion::kStatusHeadingInitialized);
  EXPECT_FALSE(out.status & gk::fusion::kStatusMagDisturbed);
  EXPECT_LT(inclination_error(out.q_enu_from_imu, q_true), 0.05 * kDeg);
  // The 3-argument overload is 6D on a 9D filter too.
  Qekf<T> g;
  for (int i = 0; i < 100; ++i) out = g.update(V::Zero(), s.accel, T(kDt));
  EXPECT_LT(inclination_error(out.q_enu_from_imu, q_true), 0.05 * kDeg);
}

TYPED_TEST(QekfTest, AdaptiveAccelTrustLimitsTiltFromLinearAcceleration) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  const auto q_true = some_orientation<T>();
  const auto s = at_rest(q_true);
  // 2 s of a 3 m/s^2 push along the horizontal IMU x axis (an accelerometer-only estimate would
  // tilt 17 deg). The ENU low-pass already limits the tilt; adaptive trust limits it further.
  const auto level = Eigen::Quaternion<T>::Identity();
  const auto s_level = at_rest(level);
  auto tilt_after_push = [&](double tolerance_m_s2) {
    QekfParams p;
    p.accel_norm_tolerance_m_s2 = tolerance_m_s2;
    Qekf<T> f(p);
    for (int i = 0; i < 500; ++i) f.update(V::Zero(), s_level.accel, s_level.mag, T(kDt));
    const V pushed = s_level.accel + V(T(3), T(0), T(0));
    typename gk::fusion::QekfOutput<T> o;
    for (int i = 0; i < 570; ++i) o = f.update(V::Zero(), pushed, s_level.mag, T(kDt));
    return inclination_error(o.q_enu_from_imu, level);
  };
  const double plain = tilt_after_push(0.0);
  const double adaptive = tilt_after_push(0.3);
  EXPECT_LT(plain, 12 * kDeg);
  EXPECT_LT(adaptive, 0.75 * plain);
  QekfParams p;
  p.accel_norm_tolerance_m_s2 = 1.0;
  typename gk::fusion::QekfOutput<T> out;
  // A reading far from g is not used at all when a rejection limit is set.
  p.accel_reject_m_s2 = 4.0;
  Qekf<T> g(p);
  for (int i = 0; i < 500; ++i) g.update(V::Zero(), s.accel, s.mag, T(kDt));
  out = g.update(V::Zero(), (s.accel * T(2)).eval(), s.mag, T(kDt));
  EXPECT_TRUE(out.status & gk::fusion::kStatusAccelRejected);
}

TYPED_TEST(QekfTest, VibrationIsDetectedAndTheAccelerometerTrustedLess) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  const auto level = Eigen::Quaternion<T>::Identity();
  const auto s = at_rest(level);
  // From a 5 deg tilt error, 1 s of samples shaken along IMU x at half the sampling rate
  // (+-amp m/s^2 on alternate samples, zero mean): the remaining tilt error, and the detector's
  // energy of the second difference (alternating +-A gives |4 A|^2).
  auto run = [&](double tolerance_m_s2, double amp_m_s2, double &energy) {
    QekfParams p;
    p.accel_vibration_tolerance_m_s2 = tolerance_m_s2;
    Qekf<T> f(p);
    f.update(V::Zero(), s.accel, s.mag, T(kDt));
    auto st = f.state();
    st.q_enu_from_imu = Eigen::Quaternion<T>(Eigen::AngleAxis<T>(T(5 * kDeg), V::UnitX()));
    st.P(0, 0) = st.P(1, 1) = T(sq(5 * kDeg));
    f.set_state(st);
    typename gk::fusion::QekfOutput<T> o;
    for (int i = 0; i < 286; ++i) {
      const T shake = T(i % 2 == 0 ? amp_m_s2 : -amp_m_s2);
      o = f.update(V::Zero(), (s.accel + V(shake, T(0), T(0))).eval(), s.mag, T(kDt));
    }
    energy = static_cast<double>(f.state().vib_energy_m2_s4);
    return inclination_error(o.q_enu_from_imu, level);
  };
  double e_off = 0, e_on = 0, e_still = 0, e_still_off = 0;
  // No vibration: the detector sees nothing and changes nothing.
  const double still_on = run(8.0, 0.0, e_still);
  const double still_off = run(0.0, 0.0, e_still_off);
  EXPECT_EQ(e_still, 0.0);
  EXPECT_EQ(still_on, still_off);
  // Vibration of 6 m/s^2: detected (16 * 36 = 576 m^2/s^4 after 5 time constants), and the tilt
  // correction slows down (accelerometer variance x 10).
  const double shaken_off = run(0.0, 6.0, e_off);
  const double shaken_on = run(8.0, 6.0, e_on);
  EXPECT_NEAR(e_on, 576.0, 10.0);
  EXPECT_GT(shaken_on, 1.5 * shaken_off);
  EXPECT_LT(shaken_on, 5 * kDeg);
}

TYPED_TEST(QekfTest, BadSamplesAreFlaggedAndTheFilterRecovers) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  const T nan = std::numeric_limits<T>::quiet_NaN();
  const T inf = std::numeric_limits<T>::infinity();
  QekfParams p;
  p.gyro_range_rad_s = 34.9;
  p.accel_range_m_s2 = 156.9;
  p.mag_range_uT = 4800;
  Qekf<T> f(p);
  const auto q_true = some_orientation<T>();
  const auto s = at_rest(q_true);
  for (int i = 0; i < 500; ++i) f.update(V::Zero(), s.accel, s.mag, T(kDt));

  struct Case {
    V gyro, accel, mag;
    T dt;
    std::uint32_t expect;
  };
  const Case cases[] = {
      {V(nan, 0, 0), s.accel, s.mag, T(kDt), gk::fusion::kStatusGyroInvalid},
      {V(0, inf, 0), s.accel, s.mag, T(kDt), gk::fusion::kStatusGyroInvalid},
      {V::Zero(), V(nan, nan, nan), s.mag, T(kDt), gk::fusion::kStatusAccelInvalid},
      {V::Zero(), V::Zero(), s.mag, T(kDt), gk::fusion::kStatusAccelInvalid},
      {V::Zero(), s.accel, V(0, -inf, 0), T(kDt), gk::fusion::kStatusMagInvalid},
      {V::Zero(), s.accel, s.mag, T(0), gk::fusion::kStatusDtInvalid},
      {V::Zero(), s.accel, s.mag, T(-0.01), gk::fusion::kStatusDtInvalid},
      {V::Zero(), s.accel, s.mag, nan, gk::fusion::kStatusDtInvalid},
      {V::Zero(), s.accel, s.mag, T(5), gk::fusion::kStatusDtInvalid},
      {V(T(34.9), 0, 0), s.accel, s.mag, T(kDt), gk::fusion::kStatusGyroSaturated},
      {V::Zero(), V(T(156.9), 0, 0), s.mag, T(kDt), gk::fusion::kStatusAccelSaturated},
      {V::Zero(), s.accel, V(T(4800), 0, 0), T(kDt), gk::fusion::kStatusMagSaturated},
  };
  for (const Case &c : cases) {
    for (int i = 0; i < 50; ++i) {
      const auto out = f.update(c.gyro, c.accel, c.mag, c.dt);
      ASSERT_TRUE(out.status & c.expect) << "status " << out.status;
      ASSERT_TRUE(out.q_enu_from_imu.coeffs().allFinite());
      ASSERT_TRUE(f.state().P.all_finite());
      ASSERT_TRUE(out.valid);
    }
    // Good data again: back to the truth within 300 s, and staying there for 10 s. Most cases
    // recover at once; 0.5 s of saturated gyro spins the estimate and the heading takes ~40 s to
    // come back through the magnetometer. Stopping once recovered keeps the sanitizer builds
    // (-O0 Eigen) from running 300 s of updates per case.
    int held = 0;
    for (int i = 0; i < 30000 && held < 1000; ++i) {
      const auto out = f.update(V::Zero(), s.accel, s.mag, T(kDt));
      const bool good = (out.status & gk::fusion::kStatusInputProblem) == 0 &&
                        angle_between(out.q_enu_from_imu, q_true) < 0.5 * kDeg;
      held = good ? held + 1 : 0;
    }
    EXPECT_EQ(held, 1000) << "not recovered after " << c.expect;
  }
}

TYPED_TEST(QekfTest, WaitsForAValidSampleBeforeInitialising) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  const T nan = std::numeric_limits<T>::quiet_NaN();
  Qekf<T> f;
  auto out = f.update(V::Zero(), V(nan, 0, 0), V(nan, 0, 0), T(kDt));
  EXPECT_FALSE(out.valid);
  EXPECT_FALSE(f.state().initialized);
  // Accelerometer first, magnetometer later: tilt now, heading when the field arrives.
  const auto q_true = some_orientation<T>();
  const auto s = at_rest(q_true);
  out = f.update(V::Zero(), s.accel, V(nan, 0, 0), T(kDt));
  EXPECT_TRUE(out.valid);
  EXPECT_FALSE(out.status & gk::fusion::kStatusHeadingInitialized);
  out = f.update(V::Zero(), s.accel, s.mag, T(kDt));
  EXPECT_TRUE(out.status & gk::fusion::kStatusHeadingInitialized);
  EXPECT_LT(angle_between(out.q_enu_from_imu, q_true), 0.5 * kDeg);
}

// Hand-like rotation about a changing axis, so that the field is seen from many directions.
template <typename T>
Eigen::Matrix<T, 3, 1> tumbling_rate(double t_s) {
  return Eigen::Matrix<T, 3, 1>(static_cast<T>(1.5 * std::sin(0.7 * t_s)),
                                static_cast<T>(1.2 * std::cos(0.5 * t_s)),
                                static_cast<T>(0.8 * std::sin(0.3 * t_s + 1.0)));
}

// Perfect sensors on a tumbling body; the magnetometer reads the field plus @p offset_uT in the
// IMU frame (a magnet attached to the unit) and lags by @p mag_delay_s.
template <typename T>
struct Tumbler {
  using V = Eigen::Matrix<T, 3, 1>;
  using Q = Eigen::Quaternion<T>;
  Q q = some_orientation<T>();
  double t_s = 0;
  V offset_uT = V::Zero();
  double mag_delay_s = 0;

  gk::fusion::QekfOutput<T> step(Qekf<T> &f) {
    const V w = tumbling_rate<T>(t_s);
    q = (q * gk::fusion::quat_exp<T>(V(w * T(kDt)))).normalized();
    t_s += kDt;
    // The orientation mag_delay_s ago, from the same rate (constant over so short a time).
    const Q q_mag =
        (q * gk::fusion::quat_exp<T>(V(-tumbling_rate<T>(t_s) * T(mag_delay_s)))).normalized();
    const V accel = q.conjugate() * V(T(0), T(0), T(9.81));
    const V mag = (q_mag.conjugate() * field_enu<T>() + offset_uT).eval();
    return f.update(w, accel, mag, T(kDt));
  }
};

TYPED_TEST(QekfTest, LearnsAnAttachedMagnetAndForgetsItWhenRemoved) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  Qekf<T> f;
  Tumbler<T> body;
  for (int i = 0; i < 2000; ++i) body.step(f);  // 7 s undisturbed
  // A magnet at a few cm: 13 uT, the field norm leaves the 10 % tolerance at once.
  body.offset_uT = V(T(3), T(-2), T(12.5));
  bool learned = false;
  typename gk::fusion::QekfOutput<T> out;
  for (int i = 0; i < 8000; ++i) {  // 28 s
    out = body.step(f);
    learned = learned || (out.status & gk::fusion::kStatusMagOffsetUpdated);
  }
  EXPECT_TRUE(learned);
  EXPECT_LT(static_cast<double>((out.mag_offset_uT - body.offset_uT).norm()), 0.3);
  EXPECT_FALSE(out.status & gk::fusion::kStatusMagDisturbed);  // the field is used again
  EXPECT_LT(angle_between(out.q_enu_from_imu, body.q), 0.5 * kDeg);
  // Magnet removed: back to the calibrated (zero) offset within a few blocks.
  body.offset_uT.setZero();
  for (int i = 0; i < 5000; ++i) out = body.step(f);  // 17.5 s
  EXPECT_EQ(out.mag_offset_uT, V::Zero());
  EXPECT_FALSE(out.status & gk::fusion::kStatusMagDisturbed);
  EXPECT_LT(angle_between(out.q_enu_from_imu, body.q), 0.5 * kDeg);
}

// A weak magnet (4 uT, a phone's: BROAD trial 26) attached from the start, so that the field
// reference is learnt with it at rest; found when the body turns, then kept and refined by
// every block that agrees with it (the least-squares offset over the blocks), also by blocks
// that could not tell it from zero, never dropped while it stays.
TYPED_TEST(QekfTest, AWeakAttachedMagnetIsKeptAndRefinedByItsBlocks) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  Qekf<T> f;
  Tumbler<T> body;
  body.offset_uT = V(T(-1.5), T(0.5), T(-3.6));
  const V field = body.q.conjugate() * field_enu<T>() + body.offset_uT;
  for (int i = 0; i < 1500; ++i)
    f.update(V::Zero(), body.q.conjugate() * V(0, 0, T(9.81)), field, T(kDt));
  std::uint32_t lcg = 12345u;
  auto noise = [&lcg]() {  // uniform in [-1.7, 1.7] uT: 1 uT RMS, the sensor plus the room
    lcg = lcg * 1664525u + 1013904223u;
    return T(3.4) * (static_cast<T>(lcg >> 8) / static_cast<T>(1u << 24) - T(0.5));
  };
  int updates = 0;
  bool adopted = false, dropped = false;
  typename gk::fusion::QekfOutput<T> out;
  for (int i = 0; i < 20000; ++i) {  // 70 s of turning
    const V offset = body.offset_uT;
    body.offset_uT = offset + V(noise(), noise(), noise());
    out = body.step(f);
    body.offset_uT = offset;
    if (out.status & gk::fusion::kStatusMagOffsetUpdated) ++updates;
    adopted = adopted || out.mag_offset_uT.squaredNorm() > T(0);
    dropped = dropped || (adopted && out.mag_offset_uT.squaredNorm() == T(0));
  }
  EXPECT_TRUE(adopted);
  EXPECT_FALSE(dropped);
  EXPECT_GE(updates, 5);  // the first block's fit, then refinements
  // The first blocks are fitted with orientations the unknown offset had turned (the weak
  // magnet's field passes the norm and dip tests): the estimate converges, to 0.6 uT in 70 s.
  EXPECT_LT(static_cast<double>((out.mag_offset_uT - body.offset_uT).norm()), 1.0);
  EXPECT_LT(heading_error(out.q_enu_from_imu, body.q), 0.5 * kDeg);
}

TYPED_TEST(QekfTest, AFieldChangeFixedInTheRoomIsNotTakenForAnOffset) {
  using T = TypeParam;
  using V = Eigen::Matrix<T, 3, 1>;
  QekfParams p;
  p.mag_new_field_time_s = 0;
  Qekf<T> f(p);
  Tumbler<T> body;
  for (int i = 0; i < 2000; ++i) body.step(f);
  // A magnet lying next to the body adds a field fixed in ENU, not in the IMU: the block fit
  // explains it by the field e, not by an offset b. Modelled as a field that changes with the
  // orientation the way an ENU-fixed one does: m = R^T (e + d).
  const V d_enu(T(12), T(-8), T(15));
  bool learned = false;
  typename gk::fusion::QekfOutput<T> out;
  for (int i = 0; i < 8000; ++i) {
    body.offset_uT = body.q.conjugate() * d_enu;
    out = body.step(f);
    learned = learned || (out.status & gk::fusion::kStatusMagOffsetUpdated);
  }
  EXPECT_FALSE(learned);
  EXPECT_EQ(out.mag_offset_uT, V::Zero());
  EXPECT_TRUE(out.status & gk::fusion::kStatusMagDisturbed);
}

TYPED_TEST(QekfTest, CompensatesAMagnetometerDelay) {
  using T = TypeParam;
  // Fast rotation with a magnetometer 12 ms late: uncompensated, the field direction is off by
  // |omega| * 12 ms (up to 1.6 deg here) and the heading follows it; compensated, it is not.
  double worst[2] = {0, 0};
  for (int compensate = 0; compensate < 2; ++compensate) {
    QekfParams p;
    p.mag_delay_s = compensate ? 0.012 : 0.0;
    p.mag_noise_uT = 0.5;  // trust the field, so that its error shows in the heading
    Qekf<T> f(p);
    Tumbler<T> body;
    body.mag_delay_s = 0.012;
    for (int i = 0; i < 20000; ++i) {
      const auto out = body.step(f);
      if (i > 3000)
        worst[compensate] = std::max(worst[compensate], heading_error(out.q_enu_from_imu, body.q));
    }
  }
  EXPECT_GT(worst[0], 0.4 * kDeg);
  EXPECT_LT(worst[1], 0.1 * kDeg);
  EXPECT_LT(worst[1], 0.25 * worst[0]);
}

TEST(QekfCoefficients, DerivedFromParams) {
  QekfParams p;
  p.gyro_noise_density_rad_s_rthz = 2e-3;
  p.accel_noise_m_s2 = 0.981;
  p.gravity_m_s2 = 9.81;
  const auto c = Qekf<double>::derive(p);
  EXPECT_DOUBLE_EQ(c.gyro_var_density, 4e-6);
  EXPECT_NEAR(c.tilt_var, 0.01, 1e-15);
  Qekf<double> f(p);
  EXPECT_DOUBLE_EQ(f.coefficients().gyro_var_density, 4e-6);
}

TEST(QekfFloatDouble, AgreeOnTheSameInput) {
  Qekf<float> ff;
  Qekf<double> fd;
  Eigen::Quaterniond q_true = some_orientation<double>();
  const Eigen::Vector3d omega(0.2, 0.4, -0.3);
  for (int i = 0; i < 5000; ++i) {
    const auto s = at_rest(q_true);
    const Eigen::Vector3d w = omega * std::sin(i * 0.002);
    const auto od = fd.update(w, s.accel, s.mag, kDt);
    const auto of = ff.update(w.cast<float>(), s.accel.cast<float>(), s.mag.cast<float>(),
                              static_cast<float>(kDt));
    ASSERT_LT(angle_between(of.q_enu_from_imu.cast<double>(), od.q_enu_from_imu), 0.05 * kDeg);
    q_true = (q_true * gk::fusion::quat_exp<double>(w * kDt)).normalized();
  }
}

}  // namespace
