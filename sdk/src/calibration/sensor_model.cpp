// SPDX-License-Identifier: Apache-2.0
#include "calibration/sensor_model.hpp"

#include <Eigen/LU>
#include <cmath>
#include <string>

namespace gk::calibration {

double gyro_lsb_per_dps(GyroRange range) {
  switch (range) {
    case GyroRange::Dps250:
      return GK_SU_GYRO_LSB_PER_DPS_FS0;
    case GyroRange::Dps500:
      return GK_SU_GYRO_LSB_PER_DPS_FS1;
    case GyroRange::Dps1000:
      return GK_SU_GYRO_LSB_PER_DPS_FS2;
    case GyroRange::Dps2000:
      return GK_SU_GYRO_LSB_PER_DPS_FS3;
  }
  return GK_SU_GYRO_LSB_PER_DPS_FS3;  // unreachable for valid enums; check_calibration() rejects
                                      // the others
}

std::optional<GyroRange> gyro_range_from_dps(std::uint16_t full_scale_dps) {
  switch (full_scale_dps) {
    case 250:
      return GyroRange::Dps250;
    case 500:
      return GyroRange::Dps500;
    case 1000:
      return GyroRange::Dps1000;
    case 2000:
      return GyroRange::Dps2000;
    default:
      return std::nullopt;
  }
}

std::optional<AccelRange> accel_range_from_g(std::uint16_t full_scale_g) {
  switch (full_scale_g) {
    case 2:
      return AccelRange::G2;
    case 4:
      return AccelRange::G4;
    case 8:
      return AccelRange::G8;
    case 16:
      return AccelRange::G16;
    default:
      return std::nullopt;
  }
}

double gyro_rad_s_per_lsb(GyroRange range) { return kRadPerDeg / gyro_lsb_per_dps(range); }

double gyro_full_scale_dps(GyroRange range) {
  switch (range) {
    case GyroRange::Dps250:
      return GK_SU_GYRO_RANGE_DPS_FS0;
    case GyroRange::Dps500:
      return GK_SU_GYRO_RANGE_DPS_FS1;
    case GyroRange::Dps1000:
      return GK_SU_GYRO_RANGE_DPS_FS2;
    case GyroRange::Dps2000:
      return GK_SU_GYRO_RANGE_DPS_FS3;
  }
  return GK_SU_GYRO_RANGE_DPS_FS3;
}

double accel_lsb_per_g(AccelRange range) {
  switch (range) {
    case AccelRange::G2:
      return GK_SU_ACCEL_LSB_PER_G_FS0;
    case AccelRange::G4:
      return GK_SU_ACCEL_LSB_PER_G_FS1;
    case AccelRange::G8:
      return GK_SU_ACCEL_LSB_PER_G_FS2;
    case AccelRange::G16:
      return GK_SU_ACCEL_LSB_PER_G_FS3;
  }
  return GK_SU_ACCEL_LSB_PER_G_FS3;
}

double accel_m_s2_per_lsb(AccelRange range) {
  return kStandardGravity_m_s2 / accel_lsb_per_g(range);
}

double accel_full_scale_g(AccelRange range) {
  switch (range) {
    case AccelRange::G2:
      return GK_SU_ACCEL_RANGE_G_FS0;
    case AccelRange::G4:
      return GK_SU_ACCEL_RANGE_G_FS1;
    case AccelRange::G8:
      return GK_SU_ACCEL_RANGE_G_FS2;
    case AccelRange::G16:
      return GK_SU_ACCEL_RANGE_G_FS3;
  }
  return GK_SU_ACCEL_RANGE_G_FS3;
}

double ak8963_sensitivity_adjustment(std::uint8_t asa) { return gk_su_ak8963_asa_adjustment(asa); }

Eigen::Matrix3d R_imu_from_ak8963() {
  Eigen::Matrix3d r;
  r << 0, 1, 0,  //
      1, 0, 0,   //
      0, 0, -1;
  return r;
}

bool SensorCorrection::valid() const {
  if (!correction.allFinite() || !bias.allFinite()) return false;
  const double det = correction.determinant();
  return std::isfinite(det) && std::abs(det) > 1e-9;
}

namespace {

bool gyro_range_ok(GyroRange r) { return static_cast<std::uint8_t>(r) <= 3; }
bool accel_range_ok(AccelRange r) { return static_cast<std::uint8_t>(r) <= 3; }

// Nominal scale of each sensor as a matrix from its own count axes to the IMU frame (SI units).
Eigen::Matrix3d accel_scale(const SensorRanges &r) {
  return Eigen::Matrix3d::Identity() * accel_m_s2_per_lsb(r.accel);
}
Eigen::Matrix3d gyro_scale(const SensorRanges &r) {
  return Eigen::Matrix3d::Identity() * gyro_rad_s_per_lsb(r.gyro);
}
Eigen::Matrix3d mag_scale(const SensorRanges &r) {
  const Eigen::Vector3d adj(ak8963_sensitivity_adjustment(r.mag_asa[0]),
                            ak8963_sensitivity_adjustment(r.mag_asa[1]),
                            ak8963_sensitivity_adjustment(r.mag_asa[2]));
  // ASA applies to the AK8963's own axes, before the axis map.
  return R_imu_from_ak8963() * (kMag16BitUtPerLsb * adj).asDiagonal();
}

}  // namespace

std::string check_calibration(const UnitCalibration &c) {
  if (!gyro_range_ok(c.ranges.gyro)) return "gyro range is not one of 250/500/1000/2000 dps";
  if (!accel_range_ok(c.ranges.accel)) return "accel range is not one of 2/4/8/16 g";
  if (!c.accel.valid()) return "accel correction is non-finite or singular";
  if (!c.gyro.valid()) return "gyro correction is non-finite or singular";
  if (!c.mag.valid()) return "mag correction is non-finite or singular";
  if (!std::isfinite(c.mag_field_norm_uT) || c.mag_field_norm_uT < 0.0) {
    return "mag field norm is negative or non-finite";
  }
  return {};
}

UnitCalibration nominal_calibration(const SensorRanges &ranges) {
  UnitCalibration c;
  c.ranges = ranges;
  return c;
}

UnitConversion UnitConversion::from(const UnitCalibration &c) {
  // calibrated = C (S counts - b) = (C S) counts - C b
  UnitConversion k;
  k.accel_gain = c.accel.correction * accel_scale(c.ranges);
  k.accel_offset = c.accel.correction * c.accel.bias;
  k.gyro_gain = c.gyro.correction * gyro_scale(c.ranges);
  k.gyro_offset = c.gyro.correction * c.gyro.bias;
  k.mag_gain = c.mag.correction * mag_scale(c.ranges);
  k.mag_offset = c.mag.correction * c.mag.bias;
  return k;
}

namespace {

std::int16_t to_count(double value, double lo, double hi) {
  if (!std::isfinite(value)) return 0;
  const double r = std::nearbyint(value);
  if (r >= hi) return static_cast<std::int16_t>(hi);
  if (r <= lo) return static_cast<std::int16_t>(lo);
  return static_cast<std::int16_t>(r);
}

}  // namespace

void nominal_counts_from_si(const Eigen::Vector3d &accel_m_s2, const Eigen::Vector3d &gyro_rad_s,
                            const Eigen::Vector3d &mag_uT, const SensorRanges &ranges,
                            RawUnitSample &out) {
  const double a_lsb = 1.0 / accel_m_s2_per_lsb(ranges.accel);
  const double g_lsb = 1.0 / gyro_rad_s_per_lsb(ranges.gyro);
  // R_imu_from_ak8963 is its own inverse.
  const Eigen::Vector3d mag_ak = R_imu_from_ak8963() * mag_uT;
  for (int i = 0; i < 3; ++i) {
    out.accel[i] = to_count(accel_m_s2[i] * a_lsb, INT16_MIN, INT16_MAX);
    out.gyro[i] = to_count(gyro_rad_s[i] * g_lsb, INT16_MIN, INT16_MAX);
    const double adj = ak8963_sensitivity_adjustment(ranges.mag_asa[i]);
    // The AK8963 clips at its measurement range; one count past it marks overflow.
    out.mag[i] = to_count(mag_ak[i] / (kMag16BitUtPerLsb * adj), -(kMagMaxCount16Bit + 1),
                          kMagMaxCount16Bit + 1);
  }
}

}  // namespace gk::calibration
