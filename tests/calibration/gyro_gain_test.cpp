// SPDX-License-Identifier: Apache-2.0
// The gyro gain and bias fit from the holds of a calibration run (gyro_gain.hpp): TRIAD, the
// recorder's holds and gaps, recovery of a known gain, and every refusal with its reason.
#include "calibration/gyro_gain.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <vector>

#include "calibration/synthetic.hpp"

namespace gk::calibration {
namespace {

using test::Rng;
using test::UnitModel;

SensorCorrection correction_of(const test::SensorError &e) {
  SensorCorrection c;
  c.correction = e.correction;
  c.bias = e.bias;
  return c;
}

/// Records a run of holds and turns with gyro gain `gain`, the truth's own rest flags.
GyroGainRecorder record(const UnitModel &model, const Eigen::Matrix3d &gain, int poses,
                        unsigned seed, GyroGainRecorderParams params = {}) {
  Rng rng(seed);
  std::vector<Eigen::Quaterniond> q;
  for (int i = 0; i < poses; ++i) q.push_back(rng.rotation());
  const auto data = test::poses_and_moves(model, q, 1.5, 0.8, rng);
  GyroGainRecorder rec(params);
  for (const auto &s : data) {
    const Eigen::Vector3d gyro =
        s.nominal_gyro_rad_s + (gain - Eigen::Matrix3d::Identity()) * s.true_gyro_rad_s;
    rec.add(gyro, s.nominal_accel_m_s2, s.nominal_mag_uT, 1.0 / model.rate_hz, !s.moving, true);
  }
  return rec;
}

UnitModel model_100hz() {
  UnitModel m;
  m.rate_hz = 100.0;
  return m;
}

TEST(GyroGain, TriadIsTheOrientationOfTheUnit) {
  Rng rng(1);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Matrix3d r_world_from_imu = rng.rotation().toRotationMatrix();
    const Eigen::Vector3d a = r_world_from_imu.transpose() * test::rest_specific_force_enu();
    const Eigen::Vector3d m = r_world_from_imu.transpose() * test::earth_field_enu_uT();
    EXPECT_TRUE(triad_world_from_imu(a, m).isApprox(r_world_from_imu, 1e-12));
  }
}

TEST(GyroGain, RecoversAKnownGainAndBias) {
  const UnitModel model = model_100hz();
  Eigen::Matrix3d gain;
  gain << 1.03, 0.015, -0.02, -0.01, 0.975, 0.018, 0.012, -0.017, 1.022;
  const GyroGainRecorder rec = record(model, gain, 24, 2);
  EXPECT_EQ(rec.holds(), 24u);
  const GyroGainFitResult r =
      fit_gyro_gain(rec.input(), correction_of(model.accel), correction_of(model.mag));
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.pairs, 23u);
  const double c_err = (r.gyro.correction - gain.inverse()).cwiseAbs().maxCoeff();
  const double b_err_dps = (r.gyro.bias - model.gyro_bias_rad_s).norm() / test::kDeg;
  std::printf(
      "[figure] gyro gain fit (24 holds, exact accel/mag): C error %.5f, bias %.4f deg/s, "
      "residual %.3f deg per pair (%.2f deg with C = I), %d iterations\n",
      c_err, b_err_dps, r.residual_rms_rad / test::kDeg, r.initial_residual_rms_rad / test::kDeg,
      r.iterations);
  EXPECT_LT(c_err, 0.003);
  EXPECT_LT(b_err_dps, 0.02);
  EXPECT_LT(r.residual_rms_rad, 0.2 * test::kDeg);
  EXPECT_GT(r.initial_residual_rms_rad, 5.0 * r.residual_rms_rad);
}

TEST(GyroGain, RefusesTooFewHolds) {
  const UnitModel model = model_100hz();
  const GyroGainRecorder rec = record(model, Eigen::Matrix3d::Identity(), 4, 3);
  const GyroGainFitResult r =
      fit_gyro_gain(rec.input(), correction_of(model.accel), correction_of(model.mag));
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("4 still holds, at least 6"), std::string::npos) << r.message;
  EXPECT_TRUE(r.gyro.correction.isIdentity());
  const GyroGainFitResult empty = fit_gyro_gain(
      GyroGainRecorder{}.input(), correction_of(model.accel), correction_of(model.mag));
  EXPECT_FALSE(empty.ok);
  EXPECT_NE(empty.message.find("no rest samples"), std::string::npos) << empty.message;
}

TEST(GyroGain, RefusesNonFiniteDataAndBadLogs) {
  const UnitModel model = model_100hz();
  const GyroGainRecorder rec = record(model, Eigen::Matrix3d::Identity(), 10, 4);
  const GyroGainInput good = rec.input();
  std::vector<Eigen::Vector3f> gyro(good.gyro_rad_s.begin(), good.gyro_rad_s.end());
  std::vector<float> dt(good.dt_s.begin(), good.dt_s.end());
  gyro[100].y() = std::numeric_limits<float>::quiet_NaN();
  GyroGainInput bad = good;
  bad.gyro_rad_s = gyro;
  GyroGainFitResult r = fit_gyro_gain(bad, correction_of(model.accel), correction_of(model.mag));
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("sample 100 is not finite"), std::string::npos) << r.message;
  dt[50] = 0.0f;
  bad = good;
  bad.dt_s = dt;
  r = fit_gyro_gain(bad, correction_of(model.accel), correction_of(model.mag));
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("time step"), std::string::npos) << r.message;
  bad = good;
  bad.dt_s = bad.dt_s.first(10);
  r = fit_gyro_gain(bad, correction_of(model.accel), correction_of(model.mag));
  EXPECT_NE(r.message.find("time steps"), std::string::npos) << r.message;
  std::vector<GyroHold> holds(good.holds.begin(), good.holds.end());
  holds[3].end = good.gyro_rad_s.size() + 5;
  bad = good;
  bad.holds = holds;
  r = fit_gyro_gain(bad, correction_of(model.accel), correction_of(model.mag));
  EXPECT_NE(r.message.find("outside the log"), std::string::npos) << r.message;
  SensorCorrection singular;
  singular.correction.setZero();
  r = fit_gyro_gain(good, singular, correction_of(model.mag));
  EXPECT_NE(r.message.find("valid accel and mag"), std::string::npos) << r.message;
  // The untouched input still fits.
  EXPECT_TRUE(fit_gyro_gain(good, correction_of(model.accel), correction_of(model.mag)).ok);
}

TEST(GyroGain, RefusesAnImplausibleGain) {
  const UnitModel model = model_100hz();
  // A gyro reading 1.6x the rate (wrong range setting): far beyond the MPU9250's tolerance.
  const GyroGainRecorder rec = record(model, 1.6 * Eigen::Matrix3d::Identity(), 12, 5);
  const GyroGainFitResult r =
      fit_gyro_gain(rec.input(), correction_of(model.accel), correction_of(model.mag));
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("implausible gain"), std::string::npos) << r.message;
  // A bias beyond 10 deg/s is refused before the fit.
  UnitModel biased = model;
  biased.gyro_bias_rad_s = Eigen::Vector3d(12.0, 0.0, 0.0) * test::kDeg;
  const GyroGainRecorder rec2 = record(biased, Eigen::Matrix3d::Identity(), 8, 6);
  const GyroGainFitResult r2 =
      fit_gyro_gain(rec2.input(), correction_of(model.accel), correction_of(model.mag));
  EXPECT_FALSE(r2.ok);
  EXPECT_NE(r2.message.find("static bias"), std::string::npos) << r2.message;
}

TEST(GyroGain, RecorderMarksGapsAndStopsWhenFull) {
  GyroGainRecorderParams p;
  p.max_samples = 100;
  p.min_hold_samples = 10;
  GyroGainRecorder rec(p);
  const Eigen::Vector3d a(0, 0, 9.8), m(0, 20, -40), g = Eigen::Vector3d::Zero();
  for (int i = 0; i < 15; ++i) rec.add(g, a, m, 0.01, true, true);  // hold 0
  for (int i = 0; i < 5; ++i) rec.add(g, a, m, 0.01, false, true);
  for (int i = 0; i < 15; ++i) rec.add(g, a, m, 0.01, true, true);   // hold 1
  rec.add(g, a, m, 0.01, false, false);                              // a lost sample
  for (int i = 0; i < 5; ++i) rec.add(g, a, m, 0.01, true, true);    // too short: bias only
  for (int i = 0; i < 12; ++i) rec.add(g, a, m, 0.01, true, false);  // unusable: none logged
  for (int i = 0; i < 20; ++i) rec.add(g, a, m, 0.01, true, true);   // hold 2, after the gap
  ASSERT_EQ(rec.holds(), 3u);
  const GyroGainInput in = rec.input();
  EXPECT_FALSE(in.holds[0].follows_gap);
  EXPECT_FALSE(in.holds[1].follows_gap);
  EXPECT_TRUE(in.holds[2].follows_gap);
  EXPECT_EQ(in.holds[1].begin, 20u);
  EXPECT_EQ(in.holds[1].end, 35u);
  EXPECT_EQ(in.holds[2].samples(), 20u);
  EXPECT_EQ(in.rest_samples, 15u + 15u + 5u + 20u);
  EXPECT_TRUE(in.holds[0].accel_sum.isApprox(15.0 * a));
  EXPECT_EQ(rec.samples(), 60u);
  for (int i = 0; i < 100; ++i) rec.add(g, a, m, 0.01, true, true);
  EXPECT_TRUE(rec.full());
  EXPECT_EQ(rec.samples(), 100u);
  rec.reset();
  EXPECT_EQ(rec.samples(), 0u);
  EXPECT_EQ(rec.holds(), 0u);
  EXPECT_THROW(GyroGainRecorder(GyroGainRecorderParams{0, 1, 1}), std::invalid_argument);
}

}  // namespace
}  // namespace gk::calibration
