// SPDX-License-Identifier: Apache-2.0
// Ellipsoid fit (eqs. 5-8) on synthetic glove data with Table-1-sized errors, datasheet noise and
// 16-bit quantisation; degenerate inputs refused with the right reason.
#include <gtest/gtest.h>

#include <cstdio>
#include <limits>
#include <vector>

#include "calibration/calibration_session.hpp"
#include "calibration/ellipsoid_fit.hpp"
#include "calibration/gyro_bias.hpp"
#include "calibration/synthetic.hpp"

namespace gk::calibration {
namespace {

using test::Rng;
using test::SensorError;
using test::UnitModel;

std::vector<Eigen::Vector3d> nominal_mag(const std::vector<test::SyntheticSample> &s,
                                         std::size_t step) {
  std::vector<Eigen::Vector3d> out;
  for (std::size_t i = 0; i < s.size(); i += step) out.push_back(s[i].nominal_mag_uT);
  return out;
}

std::vector<Eigen::Quaterniond> random_poses(Rng &rng, int n) {
  std::vector<Eigen::Quaterniond> poses;
  for (int i = 0; i < n; ++i) poses.push_back(rng.rotation());
  return poses;
}

// Recovery checks shared by the magnetometer cases: correction within 0.5 % (elements of C, whose
// diagonal is ~1), bias within 0.5 % of the field norm, calibrated norm within 0.5 %.
void expect_mag_recovered(const EllipsoidFitResult &fit, const SensorError &truth,
                          double norm_scale, const char *label) {
  ASSERT_TRUE(fit.ok()) << fit.message;
  const double field = test::earth_field_enu_uT().norm();
  const Eigen::Matrix3d ref = test::symmetric_representative(truth.correction);
  // With an estimated norm only the shape is known: compare C scaled to the true field norm.
  const Eigen::Matrix3d c = fit.correction.correction * norm_scale;
  const double c_err = (c - ref).cwiseAbs().maxCoeff();
  const double b_err = (fit.correction.bias - truth.bias).norm() / field;
  Rng rng(99);
  SensorCorrection scaled = fit.correction;
  scaled.correction = c;
  const double n_err = test::max_norm_error(truth, scaled, test::earth_field_enu_uT(), field, rng);
  std::printf(
      "[figure] %s: max |C - C_true| %.5f, |b - b_true|/|h| %.5f, max norm error %.5f, "
      "residual RMS %.5f, coverage %.2f, iterations %d, samples %zu\n",
      label, c_err, b_err, n_err, fit.residual_rms, fit.coverage, fit.iterations, fit.samples);
  EXPECT_LT(c_err, 0.005);
  EXPECT_LT(b_err, 0.005);
  EXPECT_LT(n_err, 0.005);
}

TEST(EllipsoidFit, MagTable1ErrorsRecoveredWithKnownFieldNorm) {
  Rng rng(1);
  UnitModel unit;
  unit.rate_hz = 100;
  const auto data = test::tumble(unit, 60.0, rng);
  const auto samples = nominal_mag(data, 3);  // 2000 samples
  const EllipsoidFitResult fit =
      fit_ellipsoid(samples, mag_fit_options(test::earth_field_enu_uT().norm()));
  expect_mag_recovered(fit, unit.mag, 1.0, "mag Table 1, norm given");
  EXPECT_GT(fit.coverage, 0.9);
  EXPECT_NEAR(fit.field_norm, 50.0, 1e-12);
}

TEST(EllipsoidFit, MagRandomErrorsRecoveredWithEstimatedFieldNorm) {
  for (unsigned seed = 2; seed < 7; ++seed) {
    Rng rng(seed);
    UnitModel unit;
    unit.rate_hz = 100;
    unit.mag = test::random_error(rng, 80.0);  // hard iron up to 80 uT, soft iron +-5 %
    const auto data = test::tumble(unit, 60.0, rng);
    const EllipsoidFitResult fit = fit_ellipsoid(nominal_mag(data, 3), mag_fit_options());
    ASSERT_TRUE(fit.ok()) << fit.message;
    // Normalised result: det C = 1, field norm stated.
    EXPECT_NEAR(fit.correction.correction.determinant(), 1.0, 1e-9);
    const double scale = test::earth_field_enu_uT().norm() / fit.field_norm;
    expect_mag_recovered(fit, unit.mag, scale, "mag random, norm estimated");
  }
}

TEST(EllipsoidFit, AccelTable1ErrorsRecoveredFromRestSamples) {
  for (unsigned seed = 10; seed < 13; ++seed) {
    Rng rng(seed);
    UnitModel unit;
    if (seed > 10) unit.accel = test::random_error(rng, 0.9);  // Table 1 biases reach 0.87
    const auto data = test::poses_and_moves(unit, random_poses(rng, 40), 1.5, 0.8, rng);
    std::vector<Eigen::Vector3d> gyro, accel;
    for (const auto &s : data) {
      gyro.push_back(s.nominal_gyro_rad_s);
      accel.push_back(s.nominal_accel_m_s2);
    }
    std::vector<std::size_t> rest;
    select_rest_samples(gyro, accel, uncalibrated_rest_params(unit.rate_hz), rest);
    ASSERT_GT(rest.size(), 2000u);
    std::size_t moving_selected = 0;
    std::vector<Eigen::Vector3d> samples;
    for (std::size_t i : rest) {
      moving_selected += data[i].moving ? 1 : 0;
      samples.push_back(accel[i]);
    }
    EXPECT_EQ(moving_selected, 0u) << "rest selector kept samples in motion";

    const EllipsoidFitResult fit = fit_ellipsoid(samples, accel_fit_options());
    ASSERT_TRUE(fit.ok()) << fit.message;
    const Eigen::Matrix3d ref = test::upper_representative(unit.accel.correction);
    const double c_err = (fit.correction.correction - ref).cwiseAbs().maxCoeff();
    const double b_err = (fit.correction.bias - unit.accel.bias).norm() / kStandardGravity_m_s2;
    const double n_err = test::max_norm_error(
        unit.accel, fit.correction, test::rest_specific_force_enu(), kStandardGravity_m_s2, rng);
    std::printf(
        "[figure] accel seed %u: max |C - C_true| %.5f, |b - b_true|/g %.5f, max norm "
        "error %.5f, residual RMS %.5f, coverage %.2f, rest samples %zu of %zu\n",
        seed, c_err, b_err, n_err, fit.residual_rms, fit.coverage, samples.size(), data.size());
    EXPECT_LT(c_err, 0.005);
    EXPECT_LT(b_err, 0.005);
    EXPECT_LT(n_err, 0.005);
  }
}

TEST(EllipsoidFit, UsingMovingSamplesIsWorseThanRestSamples) {
  // Why the rest selector exists: the same accelerometer data, fitted with every sample.
  Rng rng(20);
  UnitModel unit;
  const auto data = test::poses_and_moves(unit, random_poses(rng, 40), 0.5, 0.8, rng, 0.4);
  std::vector<Eigen::Vector3d> all;
  for (const auto &s : data) all.push_back(s.nominal_accel_m_s2);
  EllipsoidFitOptions o = accel_fit_options();
  o.max_residual_rms = 1.0;
  const EllipsoidFitResult fit = fit_ellipsoid(all, o);
  ASSERT_TRUE(fit.ok()) << fit.message;
  const double b_err = (fit.correction.bias - unit.accel.bias).norm() / kStandardGravity_m_s2;
  std::printf("[figure] accel fitted with moving samples: |b - b_true|/g %.4f, residual %.4f\n",
              b_err, fit.residual_rms);
  EXPECT_GT(fit.residual_rms, 0.01);
}

TEST(EllipsoidFit, RefusesTooFewSamples) {
  Rng rng(30);
  UnitModel unit;
  const auto data = test::tumble(unit, 20.0, rng);
  const auto samples = nominal_mag(data, 200);  // 20 samples
  const EllipsoidFitResult fit = fit_ellipsoid(samples, mag_fit_options());
  EXPECT_EQ(fit.error, FitError::TooFewSamples);
  EXPECT_NE(fit.message.find("20 samples"), std::string::npos) << fit.message;
}

TEST(EllipsoidFit, RefusesRotationInOnePlane) {
  // Turning about one axis only: the field traces a circle (a cone's rim), a plane in 3-D.
  for (const Eigen::Vector3d &axis :
       {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0.3, 0.2).normalized()}) {
    Rng rng(31);
    UnitModel unit;
    std::vector<Eigen::Vector3d> samples;
    for (int i = 0; i < 1000; ++i) {
      const Eigen::Matrix3d r = Eigen::AngleAxisd(0.01 * i, axis).toRotationMatrix();
      samples.push_back(unit.measure(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                                     r.transpose() * test::earth_field_enu_uT(), rng)
                            .nominal_mag_uT);
    }
    const EllipsoidFitResult fit = fit_ellipsoid(samples, mag_fit_options());
    EXPECT_EQ(fit.error, FitError::Planar) << fit.message;
    EXPECT_LT(fit.eigenvalue_ratio, 0.05);
    EXPECT_NE(fit.message.find("plane"), std::string::npos);
  }
}

TEST(EllipsoidFit, RefusesLowCoverage) {
  // Directions only within 8 deg of the six axis directions (a six-position tumble, held a little
  // loosely): not planar at all, but too few orientations for the nine parameters.
  Rng rng(32);
  UnitModel unit;
  unit.noise = false;
  std::vector<Eigen::Vector3d> samples;
  while (samples.size() < 1500) {
    const Eigen::Matrix3d r = rng.rotation().toRotationMatrix();
    const Eigen::Vector3d field_imu = r * test::earth_field_enu_uT();
    // Six directions turned away from the axes, so that the caps do not sit on cell corners.
    const Eigen::Vector3d d =
        Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, 2, 3).normalized()) * field_imu.normalized();
    if (d.cwiseAbs().maxCoeff() < std::cos(8 * test::kDeg)) continue;
    samples.push_back(unit.measure(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), field_imu, rng)
                          .nominal_mag_uT);
  }
  const EllipsoidFitResult fit = fit_ellipsoid(samples, mag_fit_options(50.0));
  EXPECT_EQ(fit.error, FitError::LowCoverage) << fit.message;
  EXPECT_LT(fit.coverage, 0.3);
  EXPECT_NE(fit.message.find("coverage"), std::string::npos);
  EXPECT_GT(fit.eigenvalue_ratio, 0.05);
}

TEST(EllipsoidFit, RefusesNonFiniteSamples) {
  Rng rng(33);
  UnitModel unit;
  auto samples = nominal_mag(test::tumble(unit, 30.0, rng), 3);
  samples[17].y() = std::numeric_limits<double>::quiet_NaN();
  EllipsoidFitResult fit = fit_ellipsoid(samples, mag_fit_options());
  EXPECT_EQ(fit.error, FitError::NonFinite);
  EXPECT_NE(fit.message.find("17"), std::string::npos);
  samples[17].y() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(fit_ellipsoid(samples, mag_fit_options()).error, FitError::NonFinite);
}

TEST(EllipsoidFit, RefusesAHyperboloid) {
  // Points on a hyperboloid of one sheet, x^2 + y^2 - z^2 = 1: a quadric, but no ellipsoid.
  std::vector<Eigen::Vector3d> samples;
  for (int i = 0; i < 400; ++i) {
    const double t = 0.05 * i, z = -1.0 + 0.005 * i;
    const double r = std::sqrt(1 + z * z);
    samples.emplace_back(r * std::cos(t * 7.3), r * std::sin(t * 7.3), z);
  }
  const EllipsoidFitResult fit = fit_ellipsoid(samples, mag_fit_options());
  EXPECT_EQ(fit.error, FitError::NotPositiveDefinite) << fit.message;
}

TEST(EllipsoidFit, RefusesBadOptions) {
  std::vector<Eigen::Vector3d> samples(100, Eigen::Vector3d(1, 2, 3));
  EllipsoidFitOptions o = mag_fit_options();
  o.reference_norm = -1;
  EXPECT_EQ(fit_ellipsoid(samples, o).error, FitError::BadOptions);
  o = mag_fit_options();
  o.coverage_bins = 2;
  EXPECT_EQ(fit_ellipsoid(samples, o).error, FitError::BadOptions);
}

// The mag die rotated 2 deg against the accel/gyro: the symmetric ellipsoid fit cannot see the
// rotation, the dip-angle alignment recovers it.
TEST(MagAlignment, RecoversTheRotationOfTheMagFrame) {
  Rng rng(50);
  UnitModel unit;
  unit.noise = true;
  const Eigen::Matrix3d r_mis =
      Eigen::AngleAxisd(2.0 * test::kDeg, Eigen::Vector3d(0.3, -0.5, 0.8).normalized())
          .toRotationMatrix();
  // nominal = M_h (R_mis h) + b: the full correction is C = (M_h R_mis)^-1 = R_mis^T G_h.
  unit.mag.correction = r_mis.transpose() * test::table1_mag().correction;
  const auto data = test::poses_and_moves(unit, random_poses(rng, 40), 1.5, 0.8, rng);
  std::vector<Eigen::Vector3d> gyro, accel, mag_all;
  for (const auto &s : data) {
    gyro.push_back(s.nominal_gyro_rad_s);
    accel.push_back(s.nominal_accel_m_s2);
    mag_all.push_back(s.nominal_mag_uT);
  }
  std::vector<std::size_t> rest;
  select_rest_samples(gyro, accel, uncalibrated_rest_params(unit.rate_hz), rest);
  std::vector<Eigen::Vector3d> a_rest, m_rest;
  for (std::size_t i : rest) {
    a_rest.push_back(accel[i]);
    m_rest.push_back(mag_all[i]);
  }
  const auto accel_fit = fit_ellipsoid(a_rest, accel_fit_options());
  const auto mag_fit = fit_ellipsoid(mag_all, mag_fit_options(50.0));
  ASSERT_TRUE(accel_fit.ok() && mag_fit.ok()) << accel_fit.message << mag_fit.message;
  std::vector<Eigen::Vector3d> a_cal, m_cal;
  for (std::size_t i = 0; i < a_rest.size(); ++i) {
    a_cal.push_back(accel_fit.correction.correction * (a_rest[i] - accel_fit.correction.bias));
    m_cal.push_back(mag_fit.correction.correction * (m_rest[i] - mag_fit.correction.bias));
  }
  const MagAlignmentResult al = align_mag_to_accel(a_cal, m_cal);
  ASSERT_TRUE(al.ok()) << al.message;
  // Angle between calibrated and true field directions over fresh orientations, before and after.
  // The accel frame itself is the upper-triangular gauge of the accel's own correction.
  const Eigen::Matrix3d accel_frame =
      test::upper_representative(unit.accel.correction) * unit.accel.correction.inverse();
  double before = 0, after = 0;
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d h = rng.rotation().toRotationMatrix() * test::earth_field_enu_uT();
    const Eigen::Vector3d truth = accel_frame * h;
    const Eigen::Vector3d c =
        mag_fit.correction.correction * (unit.mag.apply(h) - mag_fit.correction.bias);
    before = std::max(before, std::acos(std::min(1.0, c.normalized().dot(truth.normalized()))));
    const Eigen::Vector3d c2 = al.R_accel_from_mag * c;
    after = std::max(after, std::acos(std::min(1.0, c2.normalized().dot(truth.normalized()))));
  }
  std::printf(
      "[figure] mag-to-accel alignment: worst direction error before %.3f deg, after %.3f "
      "deg, dip %.2f deg (true 60), %zu pairs\n",
      before / test::kDeg, after / test::kDeg, al.dip_angle_rad / test::kDeg, al.samples);
  EXPECT_GT(before, 1.5 * test::kDeg);
  EXPECT_LT(after, 0.2 * test::kDeg);
  EXPECT_NEAR(al.dip_angle_rad / test::kDeg, 60.0, 0.2);
}

TEST(MagAlignment, RefusesYawOnlyMotionAndBadInput) {
  // Turning about the vertical only: a rotation of the mag about "up" is invisible.
  std::vector<Eigen::Vector3d> a, m;
  for (int i = 0; i < 100; ++i) {
    const Eigen::Matrix3d r =
        Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    a.push_back(r.transpose() * test::rest_specific_force_enu());
    m.push_back(r.transpose() * test::earth_field_enu_uT());
  }
  EXPECT_EQ(align_mag_to_accel(a, m).error, FitError::Planar);
  m[3].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(align_mag_to_accel(a, m).error, FitError::NonFinite);
  m[3].x() = 0;
  EXPECT_EQ(align_mag_to_accel(std::span(a).first(5), std::span(m).first(5)).error,
            FitError::TooFewSamples);
  m.pop_back();
  EXPECT_EQ(align_mag_to_accel(a, m).error, FitError::BadOptions);
}

TEST(DirectionBins, CellsAreNearlyEqualAndCoverTheSphere) {
  const DirectionBins bins(50);
  Rng rng(40);
  std::vector<int> counts(50, 0);
  for (int i = 0; i < 50000; ++i) {
    const int b = bins.bin_of(rng.rotation().toRotationMatrix() * Eigen::Vector3d::UnitX());
    ASSERT_GE(b, 0);
    ++counts[static_cast<std::size_t>(b)];
  }
  for (int c : counts) {
    EXPECT_GT(c, 1000 * 0.75);  // equal area: 1000 each on average
    EXPECT_LT(c, 1000 * 1.25);
  }
  EXPECT_EQ(bins.bin_of(Eigen::Vector3d::Zero()), -1);
}

}  // namespace
}  // namespace gk::calibration
