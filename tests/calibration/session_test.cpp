// SPDX-License-Identifier: Apache-2.0
// The incremental calibration session: live coverage, bounded buffers, fits at finish, and no
// allocation on the per-sample paths (convert_unit, gyro bias, session add).
#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

#include "calibration/calibration_session.hpp"
#include "calibration/gyro_bias.hpp"
#include "calibration/synthetic.hpp"
#include "support/alloc_counter.hpp"

namespace gk::calibration {
namespace {

using test::Rng;
using test::UnitModel;

UnitSample as_nominal(const test::SyntheticSample &s) {
  UnitSample u;
  u.accel_m_s2 = s.nominal_accel_m_s2;
  u.gyro_rad_s = s.nominal_gyro_rad_s;
  u.mag_uT = s.nominal_mag_uT;
  return u;
}

// A guided session as a user would do it: hold the glove in 40 poses, turning between them, then
// tumble it for the magnetometer.
std::vector<test::SyntheticSample> guided_session(const UnitModel &unit, Rng &rng) {
  std::vector<Eigen::Quaterniond> poses;
  for (int i = 0; i < 40; ++i) poses.push_back(rng.rotation());
  auto data = test::poses_and_moves(unit, poses, 1.5, 0.8, rng);
  const auto tumble = test::tumble(unit, 40.0, rng);
  data.insert(data.end(), tumble.begin(), tumble.end());
  return data;
}

TEST(CalibrationSession, RecoversAllSensorsFromAGuidedSession) {
  Rng rng(5);
  UnitModel unit;
  CalibrationSessionParams params;
  params.rest = uncalibrated_rest_params(unit.rate_hz);
  CalibrationSession session(params);
  const auto data = guided_session(unit, rng);
  std::vector<double> mag_coverage;
  for (std::size_t i = 0; i < data.size(); ++i) {
    session.add(as_nominal(data[i]));
    if (i % 1000 == 0) mag_coverage.push_back(session.progress().mag_coverage);
  }
  const SessionProgress p = session.progress();
  std::printf("[figure] session live mag coverage every 5 s:");
  for (double c : mag_coverage) std::printf(" %.2f", c);
  std::printf("\n");
  std::printf(
      "[figure] session: %zu accel rest samples (coverage %.2f), %zu mag samples "
      "(coverage %.2f), %zu gyro rest samples\n",
      p.accel_samples, p.accel_coverage, p.mag_samples, p.mag_coverage, p.gyro_rest_samples);
  EXPECT_GT(p.mag_coverage, 0.9);
  EXPECT_LT(mag_coverage[1], 0.9);  // it grows as the user turns the unit
  EXPECT_GT(p.accel_coverage, 0.4);
  EXPECT_LE(p.accel_samples, params.accel_capacity);
  EXPECT_LE(p.mag_samples, params.mag_capacity);

  UnitCalibration cal = nominal_calibration(unit.ranges);
  const CalibrationSessionResult r = session.finish(cal);
  ASSERT_TRUE(r.ok()) << r.accel.message << " / " << r.mag.message << " / " << r.gyro_message;
  // The live figures, computed in the nominal frame around estimated centres, agree with the
  // calibrated coverage; for the accelerometer's few poses, clusters that straddle a cell border
  // count twice in the nominal frame, so the agreement is looser.
  EXPECT_NEAR(p.mag_coverage, r.mag.coverage, 0.1);
  EXPECT_NEAR(p.accel_coverage, r.accel.coverage, 0.2);
  const double accel_c_err =
      (cal.accel.correction - test::upper_representative(unit.accel.correction))
          .cwiseAbs()
          .maxCoeff();
  const double accel_b_err = (cal.accel.bias - unit.accel.bias).norm() / kStandardGravity_m_s2;
  const double field = test::earth_field_enu_uT().norm();
  const double s = field / cal.mag_field_norm_uT;
  // With the mag aligned to the accel, the full mag correction is known, rotation included, in
  // the accel's frame (the upper-triangular gauge of the accel's own correction).
  const Eigen::Matrix3d accel_frame =
      test::upper_representative(unit.accel.correction) * unit.accel.correction.inverse();
  const double mag_c_err =
      (cal.mag.correction * s - accel_frame * unit.mag.correction).cwiseAbs().maxCoeff();
  const double mag_b_err = (cal.mag.bias - unit.mag.bias).norm() / field;
  const double gyro_err_dps = (cal.gyro.bias - unit.gyro_bias_rad_s).norm() / test::kDeg;
  std::printf(
      "[figure] session fit: accel C %.5f b/g %.5f; mag C %.5f b/|h| %.5f (norm %.2f "
      "uT estimated, true 50); gyro bias %.4f deg/s\n",
      accel_c_err, accel_b_err, mag_c_err, mag_b_err, cal.mag_field_norm_uT, gyro_err_dps);
  EXPECT_LT(accel_c_err, 0.005);
  EXPECT_LT(accel_b_err, 0.005);
  EXPECT_LT(mag_c_err, 0.005);
  EXPECT_LT(mag_b_err, 0.005);
  EXPECT_LT(gyro_err_dps, 0.05);
  ASSERT_TRUE(r.alignment.ok()) << r.alignment.message;
  std::printf("[figure] session mag alignment: %.3f deg rotation applied, dip %.2f deg\n",
              Eigen::AngleAxisd(r.alignment.R_accel_from_mag).angle() / test::kDeg,
              r.alignment.dip_angle_rad / test::kDeg);
  EXPECT_NEAR(r.alignment.dip_angle_rad / test::kDeg, 60.0, 0.3);

  // The calibration now turns the unit's counts into the truth.
  const UnitConversion conv = UnitConversion::from(cal);
  double worst_accel = 0, worst_mag = 0;
  for (std::size_t i = 0; i < data.size(); i += 50) {
    UnitSample out;
    convert_unit(data[i].raw, conv, out);
    if (!data[i].moving) {
      worst_accel =
          std::max(worst_accel, std::abs(out.accel_m_s2.norm() / kStandardGravity_m_s2 - 1));
    }
    worst_mag = std::max(worst_mag, std::abs(out.mag_uT.norm() / cal.mag_field_norm_uT - 1));
  }
  std::printf("[figure] session calibrated noisy samples: worst accel norm error %.4f, mag %.4f\n",
              worst_accel, worst_mag);
  EXPECT_LT(worst_accel, 0.02);  // per-sample noise included
  EXPECT_LT(worst_mag, 0.03);
}

TEST(CalibrationSession, BuffersAreBoundedAndStillnessDoesNotFillThem) {
  Rng rng(6);
  UnitModel unit;
  CalibrationSessionParams params;
  params.accel_capacity = 300;
  params.mag_capacity = 300;
  CalibrationSession session(params);
  // 20 s in one pose: one cell, its quota only.
  const std::vector<Eigen::Quaterniond> pose = {rng.rotation()};
  for (const auto &s : test::poses_and_moves(unit, pose, 20.0, 0.5, rng))
    session.add(as_nominal(s));
  const std::size_t quota = static_cast<std::size_t>(std::ceil(2.0 * 300 / 50));
  EXPECT_LE(session.progress().accel_samples, quota);
  EXPECT_GT(session.progress().gyro_rest_samples, 3000u);
  // Then a long tumble: the mag buffer stops at its capacity.
  for (const auto &s : test::tumble(unit, 60.0, rng)) session.add(as_nominal(s));
  EXPECT_LE(session.progress().mag_samples, 300u);
  EXPECT_GT(session.progress().mag_samples, 200u);
}

TEST(CalibrationSession, ReportsWhatIsMissing) {
  CalibrationSession session;
  UnitCalibration cal = nominal_calibration({});
  const UnitCalibration before = cal;
  const CalibrationSessionResult r = session.finish(cal);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.accel.error, FitError::TooFewSamples);
  EXPECT_EQ(r.mag.error, FitError::TooFewSamples);
  EXPECT_FALSE(r.gyro_ok);
  EXPECT_NE(r.gyro_message.find("still"), std::string::npos);
  EXPECT_TRUE(cal.accel.correction.isApprox(before.accel.correction));  // untouched
}

TEST(NoAllocation, PerSamplePathsDoNotAllocate) {
  Rng rng(8);
  UnitModel unit;
  const auto data = guided_session(unit, rng);
  const UnitConversion conv = UnitConversion::from(nominal_calibration(unit.ranges));
  GyroBiasParams gp;
  gp.rest.sample_rate_hz = unit.rate_hz;
  GyroBiasEstimator est(gp);
  CalibrationSession session;
  const long before = gk::test::allocations_total();
  UnitSample out;
  for (const auto &s : data) {
    convert_unit(s.raw, conv, out);
    est.update(out.gyro_rad_s, out.accel_m_s2);
    session.add(out);
  }
  EXPECT_EQ(gk::test::allocations_total() - before, 0);
  EXPECT_GT(session.progress().mag_samples, 100u);  // the paths really ran
  EXPECT_GT(est.state().rest_samples, 100u);
}

}  // namespace
}  // namespace gk::calibration
