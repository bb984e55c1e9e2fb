// SPDX-License-Identifier: Apache-2.0
#include "sim/imu.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace gk::sim {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

double uniform(std::mt19937_64 &rng, double half_width) {
  return std::uniform_real_distribution<double>(-half_width, half_width)(rng);
}

// Where along the bone (fraction of its length) each unit sits. The forearm unit is near the
// wrist, next to the controller; the others at mid-bone.
double along_bone_fraction(skeleton::Segment s) {
  switch (s) {
    case skeleton::Segment::Forearm:
      return 0.75;
    case skeleton::Segment::UpperArm:
      return 0.5;
    default:
      return 0.5;
  }
}

}  // namespace

double ImuRanges::gyro_lsb_per_dps() const {
  switch (gyro_range_dps) {
    case GK_SU_GYRO_RANGE_DPS_FS0:
      return GK_SU_GYRO_LSB_PER_DPS_FS0;
    case GK_SU_GYRO_RANGE_DPS_FS1:
      return GK_SU_GYRO_LSB_PER_DPS_FS1;
    case GK_SU_GYRO_RANGE_DPS_FS2:
      return GK_SU_GYRO_LSB_PER_DPS_FS2;
    default:
      return GK_SU_GYRO_LSB_PER_DPS_FS3;
  }
}

std::optional<std::string> validate(const ImuRanges &r) {
  if (r.gyro_range_dps != 250 && r.gyro_range_dps != 500 && r.gyro_range_dps != 1000 &&
      r.gyro_range_dps != 2000) {
    return fmt::format("gyro range must be 250, 500, 1000 or 2000 deg/s, got {}", r.gyro_range_dps);
  }
  if (r.accel_range_g != 2 && r.accel_range_g != 4 && r.accel_range_g != 8 &&
      r.accel_range_g != 16) {
    return fmt::format("accel range must be 2, 4, 8 or 16 g, got {}", r.accel_range_g);
  }
  return std::nullopt;
}

ErrorSizes ErrorSizes::only_gyro_offset(double gyro_bias_dps) {
  ErrorSizes z;
  z.accel_scale = z.accel_misalignment = z.accel_bias_m_s2 = 0.0;
  z.gyro_scale = z.gyro_misalignment = 0.0;
  z.mag_soft_iron_scale = z.mag_soft_iron_cross = z.mag_hard_iron_uT = 0.0;
  z.mount_tilt_deg = z.mount_offset_m = 0.0;
  z.gyro_bias_dps = gyro_bias_dps;
  return z;
}

UnitErrors UnitErrors::draw(const ErrorSizes &z, std::mt19937_64 &rng) {
  UnitErrors e;
  // Upper-triangular gains, the shape of the paper's Table 1 (G^a): a scale per axis and
  // non-orthogonality coupling each axis into the ones before it.
  for (int i = 0; i < 3; ++i) {
    e.accel_gain(i, i) = 1.0 + uniform(rng, z.accel_scale);
    e.gyro_gain(i, i) = 1.0 + uniform(rng, z.gyro_scale);
    for (int j = i + 1; j < 3; ++j) {
      e.accel_gain(i, j) = uniform(rng, z.accel_misalignment);
      e.gyro_gain(i, j) = uniform(rng, z.gyro_misalignment);
    }
    e.accel_bias_m_s2(i) = uniform(rng, z.accel_bias_m_s2);
    e.gyro_bias_rad_s(i) = uniform(rng, z.gyro_bias_dps) * kDegToRad;
    e.mag_hard_iron_uT(i) = uniform(rng, z.mag_hard_iron_uT);
  }
  // Soft iron is symmetric positive definite (a linear, induced magnetisation).
  for (int i = 0; i < 3; ++i) {
    e.mag_soft_iron(i, i) = 1.0 + uniform(rng, z.mag_soft_iron_scale);
    for (int j = i + 1; j < 3; ++j) {
      e.mag_soft_iron(i, j) = e.mag_soft_iron(j, i) = uniform(rng, z.mag_soft_iron_cross);
    }
  }
  return e;
}

Mounting nominal_mounting(const skeleton::Model &model, skeleton::Segment segment) {
  const skeleton::SegmentInfo &info = model.segment(segment);
  Mounting m;
  Eigen::Matrix3d R_segment_from_imu;
  R_segment_from_imu.col(0) = Eigen::Vector3d(0, 0, -1);  // chip x: along the bone, distal
  R_segment_from_imu.col(1) = Eigen::Vector3d(-1, 0, 0);
  R_segment_from_imu.col(2) = Eigen::Vector3d(0, 1, 0);  // chip z: out of the back
  m.q_segment_from_imu = Eigen::Quaterniond(R_segment_from_imu);
  m.p_segment_imu_m =
      Eigen::Vector3d(0.0, info.radius_m, -along_bone_fraction(segment) * info.length_m);
  return m;
}

Mounting draw_mounting(const skeleton::Model &model, skeleton::Segment segment, const ErrorSizes &z,
                       std::mt19937_64 &rng) {
  Mounting m = nominal_mounting(model, segment);
  const Eigen::Vector3d tilt_rad(uniform(rng, z.mount_tilt_deg), uniform(rng, z.mount_tilt_deg),
                                 uniform(rng, z.mount_tilt_deg));
  const Eigen::Vector3d rv = tilt_rad * kDegToRad;
  const double angle = rv.norm();
  if (angle > 0.0) {
    m.q_segment_from_imu =
        (m.q_segment_from_imu * Eigen::Quaterniond(Eigen::AngleAxisd(angle, rv / angle)))
            .normalized();
  }
  // Shifted along the skin (x and z of the segment), and a little in height.
  m.p_segment_imu_m +=
      Eigen::Vector3d(uniform(rng, z.mount_offset_m), uniform(rng, z.mount_offset_m / 3.0),
                      uniform(rng, z.mount_offset_m));
  return m;
}

const Eigen::Matrix3d &R_mag_from_imu() {
  static const Eigen::Matrix3d R = [] {
    Eigen::Matrix3d m;
    m << 0, 1, 0, 1, 0, 0, 0, 0, -1;
    return m;
  }();
  return R;
}

std::int16_t to_counts(double value_lsb, double max_abs_lsb, bool &saturated) {
  const double hi = std::min(max_abs_lsb, 32767.0);
  const double lo = std::max(-max_abs_lsb, -32768.0);
  const double r = std::nearbyint(value_lsb);
  if (!(r < hi)) {  // also NaN
    saturated = true;
    return static_cast<std::int16_t>(hi);
  }
  if (!(r > lo)) {
    saturated = true;
    return static_cast<std::int16_t>(lo);
  }
  return static_cast<std::int16_t>(r);
}

GaussianNoise::GaussianNoise(std::uint64_t seed) {
  // splitmix64 expands the seed into the 256-bit state (never all zero).
  for (std::uint64_t &word : s_) {
    seed += 0x9E3779B97F4A7C15ull;
    std::uint64_t z = seed;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    word = z ^ (z >> 31);
  }
}

std::uint64_t GaussianNoise::next() {
  const auto rotl = [](std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); };
  const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double GaussianNoise::operator()() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u = 0.0;
  double v = 0.0;
  double s = 0.0;
  do {
    // Uniform on (-1, 1) from the top 53 bits.
    u = static_cast<double>(next() >> 11) * 0x1.0p-52 - 1.0;
    v = static_cast<double>(next() >> 11) * 0x1.0p-52 - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double f = std::sqrt(-2.0 * std::log(s) / s);
  spare_ = v * f;
  has_spare_ = true;
  return u * f;
}

ImuUnit::ImuUnit(const UnitErrors &errors, const NoiseParams &noise, const ImuRanges &ranges,
                 bool noise_enabled, std::uint64_t seed)
    : errors_(errors),
      noise_(noise),
      ranges_(ranges),
      noise_enabled_(noise_enabled),
      normal_(seed),
      gyro_bias_rad_s_(errors.gyro_bias_rad_s) {}

void ImuUnit::measure(const ImuSample &truth, double rate_hz, bool mag_update,
                      gk_proto_raw_unit &out) {
  const double dt_s = 1.0 / rate_hz;
  const double bandwidth_hz = noise_.bandwidth_fraction * rate_hz;
  Eigen::Vector3d w_g = Eigen::Vector3d::Zero();
  Eigen::Vector3d w_a = Eigen::Vector3d::Zero();
  if (noise_enabled_) {
    const double sigma_g = noise_.gyro_density_dps_rthz * kDegToRad * std::sqrt(bandwidth_hz);
    const double sigma_a =
        noise_.accel_density_ug_rthz * 1e-6 * kStandardGravity_m_s2 * std::sqrt(bandwidth_hz);
    const double sigma_walk = noise_.gyro_bias_walk_dps_rts * kDegToRad * std::sqrt(dt_s);
    for (int i = 0; i < 3; ++i) {
      w_g(i) = sigma_g * normal_();
      w_a(i) = sigma_a * normal_();
      gyro_bias_rad_s_(i) += sigma_walk * normal_();
    }
  }
  const Eigen::Vector3d gyro_rad_s = errors_.gyro_gain * truth.gyro_rad_s + gyro_bias_rad_s_ + w_g;
  const Eigen::Vector3d accel_m_s2 =
      errors_.accel_gain * truth.accel_m_s2 + errors_.accel_bias_m_s2 + w_a;

  // The MPU9250 saturates at its register limits: an axis reading +32767 or -32768 is flagged.
  const double gyro_lsb_per_rad_s = ranges_.gyro_lsb_per_dps() / kDegToRad;
  const double accel_lsb_per_m_s2 = ranges_.accel_lsb_per_g() / kStandardGravity_m_s2;
  bool gyro_saturated = false;
  bool accel_saturated = false;
  for (int i = 0; i < 3; ++i) {
    out.gyro_lsb[i] =
        to_counts(gyro_rad_s(i) * gyro_lsb_per_rad_s, GK_SU_INT16_FULL_SCALE, gyro_saturated);
    out.accel_lsb[i] =
        to_counts(accel_m_s2(i) * accel_lsb_per_m_s2, GK_SU_INT16_FULL_SCALE, accel_saturated);
  }

  if (mag_update) {
    Eigen::Vector3d w_h = Eigen::Vector3d::Zero();
    if (noise_enabled_) {
      for (int i = 0; i < 3; ++i) w_h(i) = noise_.mag_noise_uT * normal_();
    }
    const Eigen::Vector3d mag_uT =
        errors_.mag_soft_iron * (R_mag_from_imu() * truth.mag_uT) + errors_.mag_hard_iron_uT + w_h;
    bool mag_saturated = false;
    for (int i = 0; i < 3; ++i) {
      mag_lsb_[i] = to_counts(mag_uT(i) / kMagUtPerLsb, kMagMaxCounts, mag_saturated);
    }
    // AK8963 HOFL: set when an axis saturates or |x|+|y|+|z| exceeds the measurement range.
    const bool overflow = mag_saturated || mag_uT.cwiseAbs().sum() > kMagRange_uT;
    mag_status_ = overflow ? GK_PROTO_UNIT_MAG_OVERFLOW : 0;
  } else {
    mag_status_ = static_cast<std::uint8_t>(mag_status_ | GK_PROTO_UNIT_MAG_NOT_READY);
  }
  for (int i = 0; i < 3; ++i) out.mag_lsb[i] = mag_lsb_[i];
  out.status = static_cast<std::uint8_t>((gyro_saturated ? GK_PROTO_UNIT_GYRO_SATURATED : 0) |
                                         (accel_saturated ? GK_PROTO_UNIT_ACCEL_SATURATED : 0) |
                                         mag_status_);
}

}  // namespace gk::sim
