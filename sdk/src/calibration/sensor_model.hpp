// SPDX-License-Identifier: Apache-2.0
// Sensor models of one MPU9250/AK8963 unit (paper eqs. 1-5) and the one place where raw counts
// become SI units (DESIGN.md "Frames, units, time").
//
// Model, per sensor s in {accel, gyro, mag}, all vectors in the unit's IMU frame (the MPU9250
// accelerometer/gyroscope axes, see docs/sensor-calibration.md):
//
//   nominal_s = S_s * counts_s                      (datasheet sensitivity, AK8963 ASA and axis
//   map) nominal_s = M_s * true_s + b_s + w_s            (eqs. 1, 3, 4, 5: scale/misalignment M,
//   bias b) calibrated_s = C_s * (nominal_s - b_s)          (C_s = G_s = M_s^-1 of eq. 6)
//
// The gyro's M is usually left at identity (eq. 1 has none); its bias b_g is estimated online by
// gyro_bias.hpp (eq. 9), and offline from rest samples.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "protocol/gk_sensor_units.h"

namespace gk::calibration {

/// Standard gravity, m/s^2 (CGPM 1901). The accelerometer's reference norm unless a local g is set.
inline constexpr double kStandardGravity_m_s2 = GK_SU_STANDARD_GRAVITY_M_S2;
inline constexpr double kPi = GK_SU_PI;
inline constexpr double kRadPerDeg = kPi / 180.0;

/// MPU9250 GYRO_CONFIG.GYRO_FS_SEL full-scale ranges.
enum class GyroRange : std::uint8_t { Dps250 = 0, Dps500 = 1, Dps1000 = 2, Dps2000 = 3 };
/// MPU9250 ACCEL_CONFIG.ACCEL_FS_SEL full-scale ranges.
enum class AccelRange : std::uint8_t { G2 = 0, G4 = 1, G8 = 2, G16 = 3 };

/// The range of a full-scale value as the device-info packet states it (gyro_range_dps 250, 500,
/// 1000, 2000; accel_range_g 2, 4, 8, 16); nullopt for any other value.
std::optional<GyroRange> gyro_range_from_dps(std::uint16_t full_scale_dps);
std::optional<AccelRange> accel_range_from_g(std::uint16_t full_scale_g);

/// Gyro sensitivity of the MPU9250 datasheet (131, 65.5, 32.8, 16.4 LSB per deg/s).
double gyro_lsb_per_dps(GyroRange range);
/// Gyro scale factor, rad/s per LSB.
double gyro_rad_s_per_lsb(GyroRange range);
/// Accelerometer sensitivity of the MPU9250 datasheet (16384, 8192, 4096, 2048 LSB per g).
double accel_lsb_per_g(AccelRange range);
/// Accelerometer scale factor, m/s^2 per LSB, with g = kStandardGravity_m_s2.
double accel_m_s2_per_lsb(AccelRange range);
/// Full-scale value of a range in its own unit (deg/s or g), e.g. 2000 for Dps2000.
double gyro_full_scale_dps(GyroRange range);
double accel_full_scale_g(AccelRange range);

/// AK8963 sensitivity in 16-bit output mode (CNTL1.BIT = 1): 0.15 uT/LSB.
inline constexpr double kMag16BitUtPerLsb = GK_SU_MAG_UT_PER_LSB;
/// AK8963 measurement range in 16-bit mode: |count| <= 32760 (+-4912 uT).
inline constexpr int kMagMaxCount16Bit = GK_SU_MAG_MAX_COUNT;

/// AK8963 sensitivity adjustment from its fuse-ROM ASA byte (AK8963 datasheet 8.3.11):
/// H_adj = H * ((ASA - 128) * 0.5 / 128 + 1), i.e. a factor in [0.5, 1.498].
double ak8963_sensitivity_adjustment(std::uint8_t asa);

/// Matrix taking a vector in AK8963 axes into the MPU9250 accel/gyro axes. The AK8963 die is
/// mounted with its X and Y axes swapped and Z reversed relative to the accel/gyro (MPU-9250
/// Product Specification PS-MPU-9250A-01, "Orientation of Axes" figure; same mapping in Linux
/// drivers/iio/imu/inv_mpu6050/inv_mpu_magn.c: "x <- y, y <- x, z <- -z"):
///   imu_x = mag_y, imu_y = mag_x, imu_z = -mag_z.
/// It is a proper rotation (det = +1, a half-turn about the (1,1,0) axis) and its own inverse.
Eigen::Matrix3d R_imu_from_ak8963();

/// What the firmware configured on one unit; read from the device-info packet.
struct SensorRanges {
  GyroRange gyro = GyroRange::Dps2000;
  AccelRange accel = AccelRange::G16;
  /// AK8963 fuse-ROM ASAX, ASAY, ASAZ bytes (128 = no adjustment).
  std::array<std::uint8_t, 3> mag_asa = {128, 128, 128};
};

/// The correction of one triaxial sensor in the IMU frame: calibrated = correction * (v - bias),
/// where v is the nominal SI vector (counts times the datasheet scale, axes mapped to the IMU
/// frame). correction is G = M^-1 of eq. 6 (scale, misalignment, and soft iron for the mag); bias
/// is b of eq. 5 (for the mag: sensor offset plus hard iron), in the sensor's SI unit.
struct SensorCorrection {
  Eigen::Matrix3d correction = Eigen::Matrix3d::Identity();
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();

  /// True if every coefficient is finite and correction is invertible.
  bool valid() const;
};

/// The per-unit parameter set: ranges and the three corrections. Units: accel bias m/s^2, gyro
/// bias rad/s, mag bias uT; corrections are dimensionless.
struct UnitCalibration {
  SensorRanges ranges;
  SensorCorrection accel;
  SensorCorrection gyro;
  SensorCorrection mag;
  /// Magnitude of the field the mag correction maps onto, uT (local geomagnetic field norm as
  /// fitted or given). 0 when unknown (mag not calibrated).
  double mag_field_norm_uT = 0.0;
};

/// Raw counts of one unit as they come off the wire: int16 per axis, each sensor in its own axes.
struct RawUnitSample {
  std::array<std::int16_t, 3> accel{};
  std::array<std::int16_t, 3> gyro{};
  std::array<std::int16_t, 3> mag{};  ///< AK8963 axes, 16-bit mode
};

/// Bits of UnitSample::saturated.
enum SaturationBits : std::uint8_t {
  kAccelSaturated = 1u << 0,  ///< an accel axis at the int16 limits
  kGyroSaturated = 1u << 1,   ///< a gyro axis at the int16 limits
  kMagSaturated = 1u << 2,    ///< a mag axis beyond the AK8963 range (|count| > 32760)
};

/// One unit's sample in SI units, in the unit's IMU (accel/gyro) frame, calibration applied.
struct UnitSample {
  Eigen::Vector3d accel_m_s2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d mag_uT = Eigen::Vector3d::Zero();
  std::uint8_t saturated = 0;  ///< SaturationBits
};

/// Coefficients derived once from a UnitCalibration: the scale, the axis map and the correction
/// folded into one affine map per sensor, out = gain * counts - offset, so that convert_unit()
/// costs three 3x3 products. Rebuild it whenever the calibration changes.
struct UnitConversion {
  Eigen::Matrix3d accel_gain = Eigen::Matrix3d::Identity();
  Eigen::Vector3d accel_offset = Eigen::Vector3d::Zero();
  Eigen::Matrix3d gyro_gain = Eigen::Matrix3d::Identity();
  Eigen::Vector3d gyro_offset = Eigen::Vector3d::Zero();
  Eigen::Matrix3d mag_gain = Eigen::Matrix3d::Identity();
  Eigen::Vector3d mag_offset = Eigen::Vector3d::Zero();

  /// Folds ranges, ASA, axis map and corrections. Precondition: calibration is valid()
  /// (check_calibration() says why not).
  static UnitConversion from(const UnitCalibration &calibration);
};

/// Empty if the calibration can be used; otherwise a message saying which part is wrong
/// (non-finite values, a singular correction, an out-of-range enum). For data from outside.
std::string check_calibration(const UnitCalibration &calibration);

/// Nominal calibration: identity corrections, zero biases, the given ranges. Converting with it
/// gives the "nominal SI" vectors that the fits of ellipsoid_fit.hpp take as input.
UnitCalibration nominal_calibration(const SensorRanges &ranges);

namespace detail {
/// gain * counts - offset, written out: Eigen's generic 3x3 product was a call per sensor (the
/// compiler would not inline it into convert_unit()), a third of the conversion's cost. The rows
/// sum their terms in the order Eigen 3.4's product does on SSE2 (the first two rows as one
/// packet, (g0 c0 + g1 c1) + g2 c2; the last as a scalar, g0 c0 + (g1 c1 + g2 c2)), so the
/// samples are the same to the bit as before (tests/calibration/sensor_model_test.cpp checks it
/// against Eigen's product) and nothing downstream moves.
[[gnu::always_inline]] inline void affine_counts(const Eigen::Matrix3d &gain,
                                                 const std::array<std::int16_t, 3> &counts,
                                                 const Eigen::Vector3d &offset,
                                                 Eigen::Vector3d &out) {
  const double c0 = counts[0];
  const double c1 = counts[1];
  const double c2 = counts[2];
  out[0] = ((gain(0, 0) * c0 + gain(0, 1) * c1) + gain(0, 2) * c2) - offset[0];
  out[1] = ((gain(1, 0) * c0 + gain(1, 1) * c1) + gain(1, 2) * c2) - offset[1];
  out[2] = (gain(2, 0) * c0 + (gain(2, 1) * c1 + gain(2, 2) * c2)) - offset[2];
}
}  // namespace detail

/// Counts -> SI for one unit, calibration applied. The only place where counts become SI units.
/// No allocation; safe to call concurrently on distinct outputs.
[[gnu::always_inline]] inline void convert_unit(const RawUnitSample &raw,
                                                const UnitConversion &conversion, UnitSample &out) {
  detail::affine_counts(conversion.accel_gain, raw.accel, conversion.accel_offset, out.accel_m_s2);
  detail::affine_counts(conversion.gyro_gain, raw.gyro, conversion.gyro_offset, out.gyro_rad_s);
  detail::affine_counts(conversion.mag_gain, raw.mag, conversion.mag_offset, out.mag_uT);
  const auto at_limit = [](std::int16_t c) { return c == INT16_MAX || c == INT16_MIN; };
  const auto mag_over = [](std::int16_t c) {
    return c > kMagMaxCount16Bit || c < -kMagMaxCount16Bit;
  };
  std::uint8_t sat = 0;
  if (at_limit(raw.accel[0]) || at_limit(raw.accel[1]) || at_limit(raw.accel[2])) {
    sat |= kAccelSaturated;
  }
  if (at_limit(raw.gyro[0]) || at_limit(raw.gyro[1]) || at_limit(raw.gyro[2])) {
    sat |= kGyroSaturated;
  }
  if (mag_over(raw.mag[0]) || mag_over(raw.mag[1]) || mag_over(raw.mag[2])) sat |= kMagSaturated;
  out.saturated = sat;
}

/// Nominal SI -> counts, the inverse of the ideal sensor (no calibration), rounded and saturated
/// like the real ADC. For simulators and tests that must produce what a unit would send.
/// Inputs in the IMU frame; the mag is mapped into AK8963 axes and divided by the ASA factor.
void nominal_counts_from_si(const Eigen::Vector3d &accel_m_s2, const Eigen::Vector3d &gyro_rad_s,
                            const Eigen::Vector3d &mag_uT, const SensorRanges &ranges,
                            RawUnitSample &out);

}  // namespace gk::calibration
