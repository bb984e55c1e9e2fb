// SPDX-License-Identifier: Apache-2.0
// The guided calibration of one side: SideSensorCalibration (ellipsoid fits, mag alignment, gyro
// gain and bias from the holds) and GyroBiasCalibration (keep still), on synthetic data with
// Table-1-sized errors (synthetic.hpp) and on the simulated glove's `wizard` motion. Checks the
// issue 4 targets, the refusals with their reasons, the bounded memory and that add() does not
// allocate.
#include "calibration/side_calibration.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "calibration/synthetic.hpp"
#include "support/alloc_counter.hpp"

namespace gk::calibration {
namespace {

using test::Rng;
using test::UnitModel;

constexpr double kRate_hz = 100.0;

/// One synthetic unit: Table-1-sized accel and mag errors (random per unit), a gyro gain of the
/// MPU9250's tolerances and a bias of a few deg/s.
struct SyntheticUnit {
  UnitModel model;
  Eigen::Matrix3d gyro_gain = Eigen::Matrix3d::Identity();  // nominal = gain * true + bias
  std::vector<UnitSample> samples;
  std::vector<test::SyntheticSample> truth;
};

UnitSample nominal_of(const test::SyntheticSample &s, const SyntheticUnit &u) {
  UnitSample out;
  out.accel_m_s2 = s.nominal_accel_m_s2;
  out.mag_uT = s.nominal_mag_uT;
  // The counts path models gyro = true + bias + noise; the gain acts on the true rate.
  out.gyro_rad_s =
      s.nominal_gyro_rad_s + (u.gyro_gain - Eigen::Matrix3d::Identity()) * s.true_gyro_rad_s;
  return out;
}

/// A user's guided run: 30 still holds of 1.5 s in random orientations with 0.8 s turns, then a
/// 25 s tumble for the magnetometer. The same length for every unit.
SyntheticUnit make_unit(unsigned seed) {
  Rng rng(seed);
  SyntheticUnit u;
  u.model.rate_hz = kRate_hz;
  u.model.accel = test::random_error(rng, 0.9);
  u.model.mag = test::random_error(rng, 60.0);
  u.model.gyro_bias_rad_s = rng.gauss3(1.0) * 2.0 * test::kDeg;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      u.gyro_gain(i, j) = (i == j ? 1.0 + rng.uniform(-0.03, 0.03) : rng.uniform(-0.02, 0.02));
    }
  }
  std::vector<Eigen::Quaterniond> poses;
  for (int i = 0; i < 30; ++i) poses.push_back(rng.rotation());
  u.truth = test::poses_and_moves(u.model, poses, 1.5, 0.8, rng);
  const auto tumble = test::tumble(u.model, 25.0, rng);
  u.truth.insert(u.truth.end(), tumble.begin(), tumble.end());
  for (const auto &s : u.truth) u.samples.push_back(nominal_of(s, u));
  return u;
}

const std::vector<SyntheticUnit> &synthetic_side() {
  static const std::vector<SyntheticUnit> units = [] {
    std::vector<SyntheticUnit> v;
    for (unsigned s = 0; s < kUnitsPerSide; ++s) v.push_back(make_unit(100 + s));
    return v;
  }();
  return units;
}

SideCalibrationParams synthetic_params() {
  SideCalibrationParams p;
  p.sample_rate_hz = kRate_hz;
  p.accel_min_coverage = 0.3;
  return p;
}

/// Feeds frames [begin, end) of every unit; units whose bit is clear in mask are skipped.
void feed(SideSensorCalibration &cal, const std::vector<SyntheticUnit> &units, std::size_t begin,
          std::size_t end, std::uint32_t mask = kAllUnitsMask) {
  std::array<UnitSample, kUnitsPerSide> frame;
  for (std::size_t i = begin; i < end; ++i) {
    for (std::size_t u = 0; u < kUnitsPerSide; ++u) frame[u] = units[u].samples[i];
    cal.add_frame(frame, 1.0 / kRate_hz, mask);
  }
}

TEST(SideSensorCalibration, RecoversTable1ErrorsOfEveryUnitWithinTheIssueTargets) {
  const auto &units = synthetic_side();
  SideSensorCalibration cal(synthetic_params());
  const std::size_t n = units[0].samples.size();
  std::vector<double> fraction;
  for (std::size_t i = 0; i < n; i += 500) {
    feed(cal, units, i, std::min(n, i + 500));
    fraction.push_back(cal.fraction_done());
  }
  std::printf("[figure] side fraction done every 5 s:");
  for (double f : fraction) std::printf(" %.2f", f);
  std::printf("\n");
  EXPECT_LT(fraction.front(), 0.5);  // it grows as the user turns the glove
  EXPECT_TRUE(cal.all_done());
  EXPECT_DOUBLE_EQ(cal.fraction_done(), 1.0);
  const SensorRanges ranges = units[0].model.ranges;
  const SideCalibrationResult r = cal.finish(ranges);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.accepted_units, kUnitsPerSide);
  EXPECT_TRUE(r.message.empty());

  Rng rng(77);
  const double field = test::earth_field_enu_uT().norm();
  double worst[8] = {};
  for (std::size_t k = 0; k < kUnitsPerSide; ++k) {
    const SyntheticUnit &u = units[k];
    const SideUnitResult &res = r.units[k];
    const UnitCalibration &c = res.calibration;
    ASSERT_TRUE(res.quality.accepted) << k << ": " << res.quality.reason;
    EXPECT_TRUE(res.quality.mag_aligned);
    // Accel: the upper-triangular gauge of the true correction.
    const double accel_c =
        (c.accel.correction - test::upper_representative(u.model.accel.correction))
            .cwiseAbs()
            .maxCoeff();
    const double accel_b = (c.accel.bias - u.model.accel.bias).norm() / kStandardGravity_m_s2;
    const double accel_norm = test::max_norm_error(
        u.model.accel, c.accel, test::rest_specific_force_enu(), kStandardGravity_m_s2, rng);
    // Mag: scale and soft iron up to the unobservable field strength, in the accel's frame.
    const double s = field / c.mag_field_norm_uT;
    const Eigen::Matrix3d accel_frame =
        test::upper_representative(u.model.accel.correction) * u.model.accel.correction.inverse();
    const double mag_c =
        (c.mag.correction * s - accel_frame * u.model.mag.correction).cwiseAbs().maxCoeff();
    const double mag_b = (c.mag.bias - u.model.mag.bias).norm() / field;
    const double mag_norm = test::max_norm_error(u.model.mag, c.mag, test::earth_field_enu_uT(),
                                                 c.mag_field_norm_uT, rng);
    // Gyro: gain (in the accel's frame, where the holds' orientations are) and bias.
    const double gyro_c =
        (c.gyro.correction - accel_frame * u.gyro_gain.inverse()).cwiseAbs().maxCoeff();
    const double gyro_b_dps = (c.gyro.bias - u.model.gyro_bias_rad_s).norm() / test::kDeg;
    const double figures[8] = {accel_c, accel_b,  accel_norm, mag_c,
                               mag_b,   mag_norm, gyro_c,     gyro_b_dps};
    for (int f = 0; f < 8; ++f) worst[f] = std::max(worst[f], figures[f]);
    EXPECT_LT(accel_c, 0.005) << k;
    EXPECT_LT(accel_b, 0.005) << k;
    EXPECT_LT(accel_norm, 0.005) << k;
    EXPECT_LT(mag_c, 0.005) << k;
    EXPECT_LT(mag_b, 0.005) << k;
    EXPECT_LT(mag_norm, 0.005) << k;
    EXPECT_LT(gyro_c, 0.005) << k;
    EXPECT_LT(gyro_b_dps, 0.05) << k;
    EXPECT_NEAR(res.quality.gyro_bias_rad_s.x(), c.gyro.bias.x(), 0.0);
    EXPECT_GE(res.quality.gyro_holds, 25u);
  }
  std::printf(
      "[figure] synthetic side, worst of 18 units: accel C %.5f, b/g %.5f, norm %.5f; mag C "
      "%.5f, b/|h| %.5f, norm %.5f; gyro C %.5f, bias %.4f deg/s\n",
      worst[0], worst[1], worst[2], worst[3], worst[4], worst[5], worst[6], worst[7]);
}

TEST(SideSensorCalibration, RefusesAUnitTurnedInOnePlaneOnly) {
  Rng rng(3);
  UnitModel model;
  model.rate_hz = kRate_hz;
  // Poses about the vertical only: gravity always along the same IMU direction.
  std::vector<Eigen::Quaterniond> poses;
  for (int i = 0; i < 20; ++i) {
    poses.emplace_back(Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d::UnitZ()));
  }
  const auto data = test::poses_and_moves(model, poses, 1.5, 0.8, rng);
  SideSensorCalibration cal(synthetic_params());
  for (const auto &s : data) {
    UnitSample u;
    u.accel_m_s2 = s.nominal_accel_m_s2;
    u.gyro_rad_s = s.nominal_gyro_rad_s;
    u.mag_uT = s.nominal_mag_uT;
    EXPECT_TRUE(cal.add(4, u, 1.0 / kRate_hz));
  }
  EXPECT_FALSE(cal.progress(4).done);
  const SideCalibrationResult r = cal.finish(model.ranges);
  const UnitCalibrationQuality &q = r.units[4].quality;
  EXPECT_TRUE(q.seen);
  EXPECT_FALSE(q.accepted);
  EXPECT_NE(q.reason.find("accel"), std::string::npos) << q.reason;
  EXPECT_FALSE(r.units[4].session.accel.ok());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("unit 4: accel"), std::string::npos) << r.message;
  // What did not fit stays nominal.
  EXPECT_TRUE(r.units[4].calibration.accel.correction.isIdentity());
}

TEST(SideSensorCalibration, RefusesTooFewSamplesAndNamesUnitsNeverSeen) {
  const auto &units = synthetic_side();
  SideSensorCalibration cal(synthetic_params());
  // 3 s only, and unit 7 absent from every frame.
  feed(cal, units, 0, 300, kAllUnitsMask & ~(1u << 7));
  const SideUnitProgress p0 = cal.progress(0);
  EXPECT_EQ(p0.samples, 300u);
  EXPECT_FALSE(p0.done);
  EXPECT_LT(p0.fraction, 0.7);
  EXPECT_GT(p0.rest_samples, 0u);
  EXPECT_EQ(cal.progress(7).samples, 0u);
  EXPECT_EQ(cal.progress(7).fraction, 0.0);
  EXPECT_EQ(cal.units_done(), 0u);
  const SideCalibrationResult r = cal.finish(units[0].model.ranges);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.accepted_units, 0u);
  const UnitCalibrationQuality &q0 = r.units[0].quality;
  EXPECT_TRUE(q0.seen);
  EXPECT_FALSE(q0.accepted);
  EXPECT_FALSE(q0.reason.empty());
  const UnitCalibrationQuality &q7 = r.units[7].quality;
  EXPECT_FALSE(q7.seen);
  EXPECT_EQ(q7.reason, "never sent data");
  EXPECT_NE(r.message.find("unit 7: never sent data"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("18 of 18 units refused"), std::string::npos) << r.message;
  // Out-of-range unit index: refused, nothing counted.
  EXPECT_FALSE(cal.add(kUnitsPerSide, units[0].samples[0], 0.01));
  EXPECT_EQ(cal.progress(kUnitsPerSide).samples, 0u);
}

TEST(SideSensorCalibration, NonFiniteSamplesAreCountedAndRefuseTheUnit) {
  const auto &units = synthetic_side();
  SideSensorCalibration cal(synthetic_params());
  const std::size_t n = units[0].samples.size();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::array<UnitSample, kUnitsPerSide> frame;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t u = 0; u < kUnitsPerSide; ++u) frame[u] = units[u].samples[i];
    frame[2].gyro_rad_s.setConstant(nan);        // unit 2: only NaN
    if (i % 20 == 0) frame[3].mag_uT.x() = nan;  // unit 3: 5 % NaN
    if (i == 1000) frame[5].accel_m_s2.z() = std::numeric_limits<double>::infinity();  // one
    cal.add_frame(frame, 1.0 / kRate_hz);
  }
  EXPECT_EQ(cal.progress(2).rejected_samples, n);
  EXPECT_EQ(cal.progress(3).rejected_samples, (n + 19) / 20);
  EXPECT_EQ(cal.progress(5).rejected_samples, 1u);
  // Bad time steps are refused too.
  EXPECT_FALSE(cal.add(6, units[6].samples[0], 0.0));
  EXPECT_FALSE(cal.add(6, units[6].samples[0], nan));
  EXPECT_FALSE(cal.add(6, units[6].samples[0], -0.01));
  EXPECT_EQ(cal.progress(6).rejected_samples, 3u);
  const SideCalibrationResult r = cal.finish(units[0].model.ranges);
  EXPECT_FALSE(r.units[2].quality.seen);
  EXPECT_NE(r.units[2].quality.reason.find("only unusable samples"), std::string::npos);
  EXPECT_FALSE(r.units[3].quality.accepted);
  EXPECT_NE(r.units[3].quality.reason.find("unusable"), std::string::npos)
      << r.units[3].quality.reason;
  // One bad sample in thousands: dropped, the unit still calibrates (the gyro gain fit skips the
  // pair of holds it fell between).
  EXPECT_TRUE(r.units[5].quality.accepted) << r.units[5].quality.reason;
  EXPECT_TRUE(r.units[6].quality.accepted) << r.units[6].quality.reason;
  EXPECT_TRUE(r.units[0].quality.accepted) << r.units[0].quality.reason;
  EXPECT_EQ(r.accepted_units, kUnitsPerSide - 2);
  EXPECT_NE(r.message.find("unit 2:"), std::string::npos);
  EXPECT_NE(r.message.find("unit 3:"), std::string::npos);
}

TEST(SideSensorCalibration, AResetSessionKeepsNothing) {
  const auto &units = synthetic_side();
  SideSensorCalibration cal(synthetic_params());
  feed(cal, units, 0, units[0].samples.size());
  ASSERT_TRUE(cal.all_done());
  cal.reset();  // the user aborts
  for (std::size_t u = 0; u < kUnitsPerSide; ++u) {
    const SideUnitProgress p = cal.progress(u);
    EXPECT_EQ(p.samples, 0u);
    EXPECT_EQ(p.accel_samples, 0u);
    EXPECT_EQ(p.mag_samples, 0u);
    EXPECT_EQ(p.holds, 0u);
    EXPECT_FALSE(p.done);
  }
  EXPECT_EQ(cal.fraction_done(), 0.0);
  const SideCalibrationResult r = cal.finish(units[0].model.ranges);
  EXPECT_FALSE(r.ok);
  for (const SideUnitResult &u : r.units) {
    EXPECT_FALSE(u.quality.seen);
    EXPECT_TRUE(u.calibration.accel.correction.isIdentity());
    EXPECT_TRUE(u.calibration.mag.bias.isZero());
    EXPECT_TRUE(u.calibration.gyro.bias.isZero());
  }
}

TEST(SideSensorCalibration, MemoryIsBoundedByTheMaximumDuration) {
  const auto &units = synthetic_side();
  SideCalibrationParams p = synthetic_params();
  p.max_duration_s = 20.0;  // shorter than the run: the log stops, the fits go on
  SideSensorCalibration cal(p);
  feed(cal, units, 0, units[0].samples.size());
  const SideUnitProgress pr = cal.progress(0);
  EXPECT_TRUE(pr.log_full);
  EXPECT_EQ(pr.samples, units[0].samples.size());
  EXPECT_LE(pr.holds, 9u);  // 20 s of 2.3 s holds and turns
  const SideCalibrationResult r = cal.finish(units[0].model.ranges);
  EXPECT_TRUE(r.units[0].session.accel.ok()) << r.units[0].session.accel.message;
  EXPECT_TRUE(r.units[0].session.mag.ok()) << r.units[0].session.mag.message;
}

TEST(SideSensorCalibration, AddDoesNotAllocate) {
  const auto &units = synthetic_side();
  SideSensorCalibration cal(synthetic_params());
  GyroBiasCalibration bias{GyroBiasCalibrationParams{}};
  std::array<UnitSample, kUnitsPerSide> frame;
  const long before = gk::test::allocations_total();
  for (std::size_t i = 0; i < units[0].samples.size(); ++i) {
    for (std::size_t u = 0; u < kUnitsPerSide; ++u) frame[u] = units[u].samples[i];
    cal.add_frame(frame, 1.0 / kRate_hz);
    bias.add_frame(frame);
    (void)cal.progress(i % kUnitsPerSide);
  }
  EXPECT_EQ(gk::test::allocations_total() - before, 0);
  EXPECT_TRUE(cal.all_done());  // the paths really ran
}

TEST(SideSensorCalibration, RejectsBadParams) {
  SideCalibrationParams p;
  p.sample_rate_hz = 0.0;
  EXPECT_THROW(SideSensorCalibration{p}, std::invalid_argument);
  p = {};
  p.max_duration_s = std::numeric_limits<double>::infinity();
  EXPECT_THROW(SideSensorCalibration{p}, std::invalid_argument);
  p = {};
  p.accel_min_coverage = 1.5;
  EXPECT_THROW(SideSensorCalibration{p}, std::invalid_argument);
  GyroBiasCalibrationParams g;
  g.required_rest_s = -1.0;
  EXPECT_THROW(GyroBiasCalibration{g}, std::invalid_argument);
}

// The keep-still step: 2 s still after some motion, the bias of every unit within 0.05 deg/s.
TEST(GyroBiasCalibration, FindsTheBiasOfEveryUnitAfterTwoSecondsStill) {
  GyroBiasCalibrationParams params;
  params.sample_rate_hz = kRate_hz;
  GyroBiasCalibration cal(params);
  std::array<UnitModel, kUnitsPerSide> models;
  std::array<std::vector<test::SyntheticSample>, kUnitsPerSide> data;
  Rng rng(21);
  for (std::size_t u = 0; u < kUnitsPerSide; ++u) {
    models[u].rate_hz = kRate_hz;
    models[u].accel = test::random_error(rng, 0.9);
    models[u].mag = test::random_error(rng, 60.0);
    // Up to the MPU9250's +-5 deg/s zero-rate offset on every axis.
    models[u].gyro_bias_rad_s =
        Eigen::Vector3d(rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-5, 5)) * test::kDeg;
    data[u] = test::tumble(models[u], 3.0, rng);  // moving: no rest
    const std::vector<Eigen::Quaterniond> pose = {rng.rotation()};
    const auto still = test::poses_and_moves(models[u], pose, 2.0, 0.5, rng);
    data[u].insert(data[u].end(), still.begin(), still.end());
  }
  std::array<UnitSample, kUnitsPerSide> frame;
  const std::size_t moving = 300;
  for (std::size_t i = 0; i < data[0].size(); ++i) {
    for (std::size_t u = 0; u < kUnitsPerSide; ++u) {
      frame[u].accel_m_s2 = data[u][i].nominal_accel_m_s2;
      frame[u].gyro_rad_s = data[u][i].nominal_gyro_rad_s;
      frame[u].mag_uT = data[u][i].nominal_mag_uT;
    }
    cal.add_frame(frame);
    if (i + 1 == moving) {
      EXPECT_EQ(cal.progress(0).rest_samples, 0u);  // turning is not rest
      EXPECT_FALSE(cal.all_done());
    }
  }
  EXPECT_TRUE(cal.all_done());
  EXPECT_DOUBLE_EQ(cal.fraction_done(), 1.0);
  const GyroBiasCalibrationResult r = cal.finish();
  ASSERT_TRUE(r.ok) << r.message;
  double worst_dps = 0.0;
  std::array<UnitCalibration, kUnitsPerSide> cals;
  cals.fill(nominal_calibration(models[0].ranges));
  GyroBiasCalibration::apply(r, cals);
  for (std::size_t u = 0; u < kUnitsPerSide; ++u) {
    const double err = (r.units[u].bias_rad_s - models[u].gyro_bias_rad_s).norm() / test::kDeg;
    worst_dps = std::max(worst_dps, err);
    EXPECT_LT(err, 0.05) << u;
    EXPECT_LT(r.units[u].standard_error_rad_s / test::kDeg, 0.02);
    EXPECT_EQ(cals[u].gyro.bias, r.units[u].bias_rad_s);
  }
  std::printf("[figure] gyro bias step after 2 s still: worst error %.4f deg/s over 18 units\n",
              worst_dps);
}

TEST(GyroBiasCalibration, RefusesUnitsNotStillOrNeverSeen) {
  GyroBiasCalibration cal{GyroBiasCalibrationParams{}};
  Rng rng(4);
  UnitModel model;
  model.rate_hz = kRate_hz;
  const auto moving = test::tumble(model, 5.0, rng);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const auto &s : moving) {
    UnitSample u;
    u.accel_m_s2 = s.nominal_accel_m_s2;
    u.gyro_rad_s = s.nominal_gyro_rad_s;
    u.mag_uT = s.nominal_mag_uT;
    cal.add(0, u);
    u.gyro_rad_s.y() = nan;
    EXPECT_FALSE(cal.add(1, u));
  }
  EXPECT_FALSE(cal.add(kUnitsPerSide, UnitSample{}));
  EXPECT_FALSE(cal.progress(0).done);
  const GyroBiasCalibrationResult r = cal.finish();
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.ok_units, 0u);
  EXPECT_NE(r.units[0].reason.find("keep the glove still"), std::string::npos);
  EXPECT_EQ(r.units[1].reason, "never sent data");
  EXPECT_NE(r.message.find("unit 17: never sent data"), std::string::npos);
  std::array<UnitCalibration, kUnitsPerSide> cals;
  cals.fill(nominal_calibration(model.ranges));
  GyroBiasCalibration::apply(r, cals);  // nothing ok: nothing written
  for (const auto &c : cals) EXPECT_TRUE(c.gyro.bias.isZero());
  cal.reset();
  EXPECT_EQ(cal.progress(0).samples, 0u);
}

}  // namespace
}  // namespace gk::calibration
