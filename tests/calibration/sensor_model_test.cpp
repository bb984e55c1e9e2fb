// SPDX-License-Identifier: Apache-2.0
// Counts -> SI: ranges, AK8963 ASA and axis map, corrections, saturation, bad calibrations.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include <Eigen/LU>

#include "calibration/sensor_model.hpp"

namespace gk::calibration {
namespace {

UnitSample convert(const RawUnitSample &raw, const UnitCalibration &c) {
  UnitSample out;
  convert_unit(raw, UnitConversion::from(c), out);
  return out;
}

TEST(SensorModel, GyroRangesFollowTheDatasheetSensitivity) {
  const struct {
    GyroRange range;
    double lsb_per_dps;
  } cases[] = {{GyroRange::Dps250, 131.0},
               {GyroRange::Dps500, 65.5},
               {GyroRange::Dps1000, 32.8},
               {GyroRange::Dps2000, 16.4}};
  for (const auto &c : cases) {
    SensorRanges r;
    r.gyro = c.range;
    RawUnitSample raw;
    raw.gyro = {static_cast<std::int16_t>(std::lround(100 * c.lsb_per_dps)), 0,
                static_cast<std::int16_t>(-std::lround(10 * c.lsb_per_dps))};
    const UnitSample s = convert(raw, nominal_calibration(r));
    EXPECT_NEAR(s.gyro_rad_s.x(), 100 * kRadPerDeg, 1e-9) << gyro_full_scale_dps(c.range);
    EXPECT_NEAR(s.gyro_rad_s.z(), -10 * kRadPerDeg, 1e-9);
    // Full scale: 32767 counts is (about) the nominal range.
    raw.gyro = {INT16_MAX, 0, 0};
    const double full_dps = convert(raw, nominal_calibration(r)).gyro_rad_s.x() / kRadPerDeg;
    EXPECT_NEAR(full_dps / gyro_full_scale_dps(c.range), 1.0, 0.002);
  }
}

TEST(SensorModel, AccelRangesFollowTheDatasheetSensitivity) {
  const struct {
    AccelRange range;
    double lsb_per_g;
  } cases[] = {{AccelRange::G2, 16384},
               {AccelRange::G4, 8192},
               {AccelRange::G8, 4096},
               {AccelRange::G16, 2048}};
  for (const auto &c : cases) {
    SensorRanges r;
    r.accel = c.range;
    RawUnitSample raw;
    raw.accel = {0, static_cast<std::int16_t>(-c.lsb_per_g),
                 static_cast<std::int16_t>(c.lsb_per_g)};
    const UnitSample s = convert(raw, nominal_calibration(r));
    EXPECT_DOUBLE_EQ(s.accel_m_s2.y(), -kStandardGravity_m_s2);
    EXPECT_DOUBLE_EQ(s.accel_m_s2.z(), kStandardGravity_m_s2);
    EXPECT_NEAR(accel_lsb_per_g(c.range) * accel_full_scale_g(c.range), 32768, 1e-9);
  }
}

TEST(SensorModel, RangesFromDeviceInfoValues) {
  EXPECT_EQ(gyro_range_from_dps(250), GyroRange::Dps250);
  EXPECT_EQ(gyro_range_from_dps(2000), GyroRange::Dps2000);
  EXPECT_EQ(gyro_range_from_dps(300), std::nullopt);
  EXPECT_EQ(accel_range_from_g(4), AccelRange::G4);
  EXPECT_EQ(accel_range_from_g(0), std::nullopt);
  for (int dps : {250, 500, 1000, 2000}) {
    EXPECT_EQ(gyro_full_scale_dps(*gyro_range_from_dps(static_cast<std::uint16_t>(dps))), dps);
  }
  for (int g : {2, 4, 8, 16}) {
    EXPECT_EQ(accel_full_scale_g(*accel_range_from_g(static_cast<std::uint16_t>(g))), g);
  }
}

TEST(SensorModel, Ak8963SensitivityAdjustment) {
  // AK8963 datasheet: Hadj = H * ((ASA - 128) * 0.5 / 128 + 1).
  EXPECT_DOUBLE_EQ(ak8963_sensitivity_adjustment(128), 1.0);
  EXPECT_DOUBLE_EQ(ak8963_sensitivity_adjustment(0), 0.5);
  EXPECT_DOUBLE_EQ(ak8963_sensitivity_adjustment(255), 1.0 + 127.0 * 0.5 / 128.0);
  EXPECT_DOUBLE_EQ(ak8963_sensitivity_adjustment(176), 1.1875);

  SensorRanges r;
  r.mag_asa = {176, 128, 64};  // 1.1875, 1.0, 0.75
  RawUnitSample raw;
  raw.mag = {1000, 1000, 1000};  // AK8963 axes
  const UnitSample s = convert(raw, nominal_calibration(r));
  // ASA belongs to the AK8963 axis: mag x (1.1875) lands on IMU y, mag y (1.0) on IMU x,
  // mag z (0.75) on IMU -z.
  EXPECT_NEAR(s.mag_uT.x(), 1000 * 0.15 * 1.0, 1e-9);
  EXPECT_NEAR(s.mag_uT.y(), 1000 * 0.15 * 1.1875, 1e-9);
  EXPECT_NEAR(s.mag_uT.z(), -1000 * 0.15 * 0.75, 1e-9);
}

TEST(SensorModel, Ak8963AxesMapOntoTheAccelGyroFrame) {
  // MPU-9250 datasheet orientation figure: imu_x = mag_y, imu_y = mag_x, imu_z = -mag_z.
  const Eigen::Matrix3d r = R_imu_from_ak8963();
  EXPECT_TRUE((r * Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d::UnitX()));
  EXPECT_TRUE((r * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_TRUE((r * Eigen::Vector3d::UnitZ()).isApprox(-Eigen::Vector3d::UnitZ()));
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);  // a rotation, not a reflection
  EXPECT_TRUE((r * r).isIdentity());

  SensorRanges ranges;
  RawUnitSample raw;
  raw.mag = {0, 200, 0};  // field along the AK8963 +y axis
  UnitSample s = convert(raw, nominal_calibration(ranges));
  EXPECT_NEAR(s.mag_uT.x(), 30.0, 1e-9);
  EXPECT_NEAR(s.mag_uT.y(), 0.0, 1e-12);
  raw.mag = {0, 0, 200};
  s = convert(raw, nominal_calibration(ranges));
  EXPECT_NEAR(s.mag_uT.z(), -30.0, 1e-9);
}

TEST(SensorModel, CountsRoundTripThroughTheInverseModel) {
  SensorRanges r{GyroRange::Dps1000, AccelRange::G8, {150, 100, 200}};
  const Eigen::Vector3d a(1.5, -9.0, 3.25), g(0.7, -2.0, 5.0), m(21.0, -13.5, 40.2);
  RawUnitSample raw;
  nominal_counts_from_si(a, g, m, r, raw);
  const UnitSample s = convert(raw, nominal_calibration(r));
  // Within half a count of each sensor.
  EXPECT_LT((s.accel_m_s2 - a).cwiseAbs().maxCoeff(), 0.5 * accel_m_s2_per_lsb(r.accel) + 1e-12);
  EXPECT_LT((s.gyro_rad_s - g).cwiseAbs().maxCoeff(), 0.5 * gyro_rad_s_per_lsb(r.gyro) + 1e-12);
  EXPECT_LT((s.mag_uT - m).cwiseAbs().maxCoeff(),
            0.5 * kMag16BitUtPerLsb * ak8963_sensitivity_adjustment(200) + 1e-12);
  EXPECT_EQ(s.saturated, 0);
}

TEST(SensorModel, CalibrationIsAppliedAsCorrectionTimesBiasFreeVector) {
  UnitCalibration c = nominal_calibration({GyroRange::Dps2000, AccelRange::G2, {128, 128, 128}});
  c.accel.correction << 1.02, 0.01, 0, 0, 0.98, -0.03, 0, 0, 1.05;
  c.accel.bias << 0.2, -0.1, 0.3;
  c.gyro.bias << 0.01, 0.02, -0.03;
  c.mag.correction = 0.9 * Eigen::Matrix3d::Identity();
  c.mag.bias << 10, -20, 30;
  RawUnitSample raw;
  raw.accel = {1000, -2000, 16000};
  raw.gyro = {100, 200, -300};
  raw.mag = {400, -500, 600};
  const UnitSample nominal = convert(raw, nominal_calibration(c.ranges));
  const UnitSample cal = convert(raw, c);
  EXPECT_TRUE(cal.accel_m_s2.isApprox(c.accel.correction * (nominal.accel_m_s2 - c.accel.bias)));
  EXPECT_TRUE(cal.gyro_rad_s.isApprox(nominal.gyro_rad_s - c.gyro.bias));
  EXPECT_TRUE(cal.mag_uT.isApprox(0.9 * (nominal.mag_uT - c.mag.bias)));
}

TEST(SensorModel, ConversionIsEigensAffineMapToTheBit) {
  // convert_unit() writes gain * counts - offset out by hand (sensor_model.hpp, detail::
  // affine_counts): the same sums in the same order as Eigen's product, so the same doubles.
  std::mt19937 rng(26);
  std::uniform_real_distribution<double> entry(-2.0, 2.0);
  std::uniform_int_distribution<int> count(INT16_MIN, INT16_MAX);
  for (int trial = 0; trial < 2000; ++trial) {
    UnitConversion k;
    for (Eigen::Matrix3d *m : {&k.accel_gain, &k.gyro_gain, &k.mag_gain}) {
      *m = Eigen::Matrix3d::NullaryExpr([&](Eigen::Index, Eigen::Index) { return entry(rng); });
      *m *= trial % 2 == 0 ? 1e-3 : 0.15;  // an accel's and a mag's order of gain
    }
    for (Eigen::Vector3d *v : {&k.accel_offset, &k.gyro_offset, &k.mag_offset}) {
      *v = Eigen::Vector3d::NullaryExpr([&](Eigen::Index) { return 50.0 * entry(rng); });
    }
    RawUnitSample raw;
    for (std::size_t a = 0; a < 3; ++a) {
      raw.accel[a] = static_cast<std::int16_t>(count(rng));
      raw.gyro[a] = static_cast<std::int16_t>(count(rng));
      raw.mag[a] = static_cast<std::int16_t>(count(rng));
    }
    UnitSample out;
    convert_unit(raw, k, out);
    const auto eigen = [](const Eigen::Matrix3d &gain, const std::array<std::int16_t, 3> &c,
                          const Eigen::Vector3d &offset) {
      const Eigen::Vector3d v(c[0], c[1], c[2]);
      Eigen::Vector3d r;
      r.noalias() = gain * v;
      r -= offset;
      return r;
    };
    const Eigen::Vector3d accel = eigen(k.accel_gain, raw.accel, k.accel_offset);
    const Eigen::Vector3d gyro = eigen(k.gyro_gain, raw.gyro, k.gyro_offset);
    const Eigen::Vector3d mag = eigen(k.mag_gain, raw.mag, k.mag_offset);
    for (int i = 0; i < 3; ++i) {
      ASSERT_EQ(out.accel_m_s2[i], accel[i]) << "trial " << trial << " axis " << i;
      ASSERT_EQ(out.gyro_rad_s[i], gyro[i]) << "trial " << trial << " axis " << i;
      ASSERT_EQ(out.mag_uT[i], mag[i]) << "trial " << trial << " axis " << i;
    }
  }
}

TEST(SensorModel, SaturationIsFlagged) {
  const UnitCalibration c = nominal_calibration({});
  RawUnitSample raw;
  EXPECT_EQ(convert(raw, c).saturated, 0);
  raw.accel[1] = INT16_MIN;
  EXPECT_EQ(convert(raw, c).saturated, kAccelSaturated);
  raw.gyro[2] = INT16_MAX;
  raw.mag[0] = 32761;
  EXPECT_EQ(convert(raw, c).saturated, kAccelSaturated | kGyroSaturated | kMagSaturated);
  // The inverse model saturates like the ADC.
  RawUnitSample out;
  nominal_counts_from_si(Eigen::Vector3d(1e6, 0, 0), Eigen::Vector3d(0, -1e6, 0),
                         Eigen::Vector3d(0, 0, 1e6), {}, out);
  EXPECT_EQ(out.accel[0], INT16_MAX);
  EXPECT_EQ(out.gyro[1], INT16_MIN);
  EXPECT_EQ(out.mag[2], -(kMagMaxCount16Bit + 1));  // IMU +z is AK8963 -z
}

TEST(SensorModel, BadCalibrationsAreRejectedWithAReason) {
  UnitCalibration c = nominal_calibration({});
  EXPECT_EQ(check_calibration(c), "");
  c.accel.bias.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(check_calibration(c).find("accel"), std::string::npos);
  c = nominal_calibration({});
  c.mag.correction.setZero();
  EXPECT_NE(check_calibration(c).find("mag"), std::string::npos);
  c = nominal_calibration({});
  c.ranges.gyro = static_cast<GyroRange>(7);
  EXPECT_NE(check_calibration(c).find("gyro range"), std::string::npos);
  c = nominal_calibration({});
  c.mag_field_norm_uT = -1;
  EXPECT_NE(check_calibration(c).find("norm"), std::string::npos);
}

}  // namespace
}  // namespace gk::calibration
