// SPDX-License-Identifier: Apache-2.0
// The sensor model of one unit: an InvenSense MPU9250 (accelerometer and gyroscope) with its
// AK8963 magnetometer, from the true motion of the unit to the int16 counts its registers hold.
//
// Per axis group, with true values in the unit's accel/gyro axes (the "IMU frame"):
//   accel_m_s2 = accel_gain * f_imu + accel_bias + w_a              (paper eq. 2; M^a, b^a)
//   gyro_rad_s = gyro_gain * omega_imu + gyro_bias(t) + w_g         (paper eq. 1, plus gain)
//   mag_uT     = mag_soft_iron * (R_mag_from_imu * h_imu) + mag_hard_iron + w_h   (eq. 4; M^h, b^h)
// where the gains hold scale factor and non-orthogonality (upper triangular like the paper's
// Table 1, whose G = M^-1), the gyro bias walks slowly, w are white noises at the datasheet
// densities, and the magnetometer terms are in the AK8963's own axes, which differ from the
// MPU9250's (datasheet: mag x = accel y, mag y = accel x, mag z = -accel z). Counts are rounded
// to the nearest LSB and saturate at the register limits with the protocol's status bits.
//
// The error values are ground truth for tests and reports. The SDK's calibration must estimate
// them from the data; nothing outside sim/ and tests may read them.
#pragma once

#include "protocol/gk_protocol.h"
#include "protocol/gk_sensor_units.h"
#include "skeleton/model.hpp"

#include <Eigen/Geometry>

#include <cstdint>
#include <optional>
#include <random>
#include <string>

namespace gk::sim {

/// Standard gravity: the accelerometer's "g" for converting m/s^2 to counts, m/s^2.
inline constexpr double kStandardGravity_m_s2 = GK_SU_STANDARD_GRAVITY_M_S2;
/// AK8963 in 16-bit output mode: 0.15 uT per count, +-32760 counts = +-4912 uT.
inline constexpr double kMagUtPerLsb = GK_SU_MAG_UT_PER_LSB;
inline constexpr int kMagMaxCounts = GK_SU_MAG_MAX_COUNT;
inline constexpr double kMagRange_uT = GK_SU_MAG_RANGE_UT;
/// AK8963 continuous measurement mode 2: a new magnetometer sample every 10 ms.
inline constexpr std::uint64_t kMagPeriod_us = GK_SU_MAG_PERIOD_US;

/// Full-scale ranges of the MPU9250, as its configuration registers allow.
struct ImuRanges {
  std::uint16_t gyro_range_dps = 2000;  ///< +-deg/s: 250, 500, 1000 or 2000
  std::uint16_t accel_range_g = 16;     ///< +-g: 2, 4, 8 or 16

  /// Datasheet sensitivity: 131, 65.5, 32.8, 16.4 LSB per deg/s.
  double gyro_lsb_per_dps() const;
  /// 16384, 8192, 4096, 2048 LSB per g.
  double accel_lsb_per_g() const { return GK_SU_INT16_FULL_SCALE / accel_range_g; }
};
/// Empty when the ranges are ones the chip has, else a message.
std::optional<std::string> validate(const ImuRanges &ranges);

/// White noise and bias drift, datasheet values by default.
struct NoiseParams {
  double gyro_density_dps_rthz = 0.01;    ///< rate noise spectral density, deg/s/sqrt(Hz)
  double accel_density_ug_rthz = 300.0;   ///< accel noise spectral density, micro-g/sqrt(Hz)
  double mag_noise_uT = 0.45;             ///< magnetometer noise, uT rms per axis per sample
  double gyro_bias_walk_dps_rts = 0.005;  ///< gyro bias random walk, deg/s per sqrt(s)
  /// Noise bandwidth as a fraction of the sample rate (the digital low-pass at Nyquist: 0.5); the
  /// per-sample standard deviation is density * sqrt(fraction * rate).
  double bandwidth_fraction = 0.5;
};

/// Half-widths of the uniform distributions each unit's errors are drawn from. Defaults are of
/// the size of the paper's Table 1 and the MPU9250/AK8963 datasheet tolerances.
struct ErrorSizes {
  double accel_scale = 0.08;          ///< |diag(M^a) - 1| <= this (Table 1: 1/0.92 - 1)
  double accel_misalignment = 0.06;   ///< |upper off-diagonal of M^a| (Table 1: 0.02..0.12)
  double accel_bias_m_s2 = 0.9;       ///< per axis, m/s^2 (Table 1: 0.56..0.87)
  double gyro_scale = 0.03;           ///< datasheet sensitivity tolerance +-3 %
  double gyro_misalignment = 0.02;    ///< datasheet cross-axis sensitivity +-2 %
  double gyro_bias_dps = 3.0;         ///< initial bias per axis, deg/s (ZRO +-5; ?gyro_offset=)
  double mag_soft_iron_scale = 0.10;  ///< |diag - 1| of the soft-iron matrix (Table 1: 1/1.11)
  double mag_soft_iron_cross = 0.03;  ///< |off-diagonal| of the (symmetric) soft-iron matrix
  double mag_hard_iron_uT = 60.0;     ///< per axis, uT (Table 1: 5.7, -39.5, -83.0)
  double mount_tilt_deg = 4.0;        ///< mounting rotation about each axis, deg
  double mount_offset_m = 0.003;      ///< mounting position along the surface, m

  /// Every size 0 but the gyro offset (`sim://?errors=0&gyro_offset=D`): what the engine's online
  /// gyro bias leaves, measured alone.
  static ErrorSizes only_gyro_offset(double gyro_bias_dps);
};

/// The true errors of one unit. Units: dimensionless gains, m/s^2, rad/s, uT.
struct UnitErrors {
  Eigen::Matrix3d accel_gain = Eigen::Matrix3d::Identity();     ///< M^a (IMU axes)
  Eigen::Vector3d accel_bias_m_s2 = Eigen::Vector3d::Zero();    ///< b^a (IMU axes)
  Eigen::Matrix3d gyro_gain = Eigen::Matrix3d::Identity();      ///< scale and misalignment
  Eigen::Vector3d gyro_bias_rad_s = Eigen::Vector3d::Zero();    ///< initial bias b_g (IMU axes)
  Eigen::Matrix3d mag_soft_iron = Eigen::Matrix3d::Identity();  ///< M^h (AK8963 axes)
  Eigen::Vector3d mag_hard_iron_uT = Eigen::Vector3d::Zero();   ///< b^h (AK8963 axes)

  /// Draws one unit's errors uniformly within @p sizes.
  static UnitErrors draw(const ErrorSizes &sizes, std::mt19937_64 &rng);
};

/// Where a unit sits on its segment.
struct Mounting {
  Eigen::Quaterniond q_segment_from_imu = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p_segment_imu_m = Eigen::Vector3d::Zero();
};

/// The nominal mounting: on the back of the segment (+Y surface), at mid-bone (the forearm unit
/// near the wrist), chip x along the bone towards the fingertip, chip z out of the back.
Mounting nominal_mounting(const skeleton::Model &model, skeleton::Segment segment);
/// The nominal mounting turned by small random tilts and shifted along the surface.
Mounting draw_mounting(const skeleton::Model &model, skeleton::Segment segment,
                       const ErrorSizes &sizes, std::mt19937_64 &rng);

/// The AK8963's axes from the MPU9250's: mag x = accel y, mag y = accel x, mag z = -accel z.
const Eigen::Matrix3d &R_mag_from_imu();

/// Error-free SI values in the unit's accel/gyro axes (the magnetometer remapped to them): what a
/// perfect calibration would produce from the counts.
struct ImuSample {
  Eigen::Vector3d gyro_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_m_s2 = Eigen::Vector3d::Zero();  ///< specific force
  Eigen::Vector3d mag_uT = Eigen::Vector3d::Zero();
};

/// Standard normal deviates for the per-sample noise: xoshiro256** (Blackman & Vigna) and
/// Marsaglia's polar method. Deterministic for a seed and about 4x faster than
/// std::normal_distribution over std::mt19937_64, which dominated the frame cost.
class GaussianNoise {
 public:
  explicit GaussianNoise(std::uint64_t seed = 1);
  double operator()();

 private:
  std::uint64_t next();
  std::uint64_t s_[4] = {};
  double spare_ = 0.0;
  bool has_spare_ = false;
};

/// One MPU9250 + AK8963 with its errors and its noise generator.
class ImuUnit {
 public:
  ImuUnit() = default;
  /// @p noise_enabled false: no white noise and no bias walk (errors still apply).
  ImuUnit(const UnitErrors &errors, const NoiseParams &noise, const ImuRanges &ranges,
          bool noise_enabled, std::uint64_t seed);

  /// Samples @p truth at @p rate_hz into register counts. When @p mag_update is false the
  /// magnetometer repeats its previous counts with GK_PROTO_UNIT_MAG_NOT_READY, as the AK8963
  /// does between its 100 Hz updates. No allocation.
  void measure(const ImuSample &truth, double rate_hz, bool mag_update, gk_proto_raw_unit &out);

  const UnitErrors &errors() const { return errors_; }
  /// The gyro bias now (after the random walk so far), rad/s, IMU axes.
  const Eigen::Vector3d &gyro_bias_rad_s() const { return gyro_bias_rad_s_; }
  const ImuRanges &ranges() const { return ranges_; }

 private:
  UnitErrors errors_{};
  NoiseParams noise_{};
  ImuRanges ranges_{};
  bool noise_enabled_ = true;
  GaussianNoise normal_{};
  Eigen::Vector3d gyro_bias_rad_s_ = Eigen::Vector3d::Zero();
  std::int16_t mag_lsb_[3] = {0, 0, 0};
  std::uint8_t mag_status_ = GK_PROTO_UNIT_MAG_NOT_READY;
};

/// Rounds to the nearest count and saturates to int16; sets @p saturated when a rail was hit.
std::int16_t to_counts(double value_lsb, double max_abs_lsb, bool &saturated);

}  // namespace gk::sim
