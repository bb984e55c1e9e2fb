// SPDX-License-Identifier: Apache-2.0
#include "sim/glove_sim.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <stdexcept>

namespace gk::sim {

using skeleton::Segment;
using skeleton::Side;

namespace {

constexpr double kGloveDegToRad = std::numbers::pi / 180.0;
// Step of the central differences that give angular velocity and acceleration from the pose
// trajectory. The motion is C2 with frequencies below a few Hz, so the O(h^2) truncation error is
// below 1e-9 of the signal, and at 1e-4 s the rounding error of the second difference of
// positions of about 1 m stays below 1e-7 m/s^2.
constexpr double kDiffStep_s = 1e-4;

// splitmix64: independent, reproducible seeds for each (side, unit, purpose) from the one seed.
std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t a, std::uint64_t b) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (1 + a * 64 + b);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Rotation vector of a unit quaternion (its logarithm times two), exact for small angles.
Eigen::Vector3d rotation_vector(Eigen::Quaterniond q) {
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d v = q.vec();
  const double n = v.norm();
  if (n < 1e-12) return 2.0 * v / q.w();
  return 2.0 * std::atan2(n, q.w()) * v / n;
}

// Field of a point dipole (moment m, A m^2) at offset r (m) from it, in uT:
// B = mu0/(4 pi) (3 (m.r^) r^ - m) / |r|^3, mu0/(4 pi) = 1e-7 T m/A = 0.1 uT m/A.
Eigen::Vector3d dipole_field_uT(const Eigen::Vector3d &moment_Am2, const Eigen::Vector3d &r_m) {
  const double dist = std::max(r_m.norm(), 0.005);  // no singularity inside the magnet
  const Eigen::Vector3d u = r_m / dist;
  return 0.1 * (3.0 * moment_Am2.dot(u) * u - moment_Am2) / (dist * dist * dist);
}

bool finite(const Eigen::Vector3d &v) { return v.allFinite(); }

}  // namespace

std::optional<std::string> validate(const SimConfig &c) {
  if (c.rate_hz < kMinRateHz || c.rate_hz > kMaxRateHz) {
    return fmt::format("sim rate must be {}..{} Hz, got {}", kMinRateHz, kMaxRateHz, c.rate_hz);
  }
  if (static_cast<std::size_t>(c.motion) >= motion_names().size()) return "sim motion is unknown";
  if (!std::isfinite(c.motion_duration_s) || c.motion_duration_s <= 0.0) {
    return fmt::format("sim motion duration must be > 0 s, got {}", c.motion_duration_s);
  }
  if (auto e = skeleton::validate(c.body)) return e;
  if (auto e = skeleton::validate(c.limits)) return e;
  if (auto e = validate(c.imu.ranges)) return e;
  const NoiseParams &n = c.imu.noise;
  for (double v : {n.gyro_density_dps_rthz, n.accel_density_ug_rthz, n.mag_noise_uT,
                   n.gyro_bias_walk_dps_rts, n.bandwidth_fraction}) {
    if (!std::isfinite(v) || v < 0.0) return "sim noise parameters must be finite and >= 0";
  }
  const ErrorSizes &z = c.imu.error_sizes;
  for (double v : {z.accel_scale, z.accel_misalignment, z.accel_bias_m_s2, z.gyro_scale,
                   z.gyro_misalignment, z.gyro_bias_dps, z.mag_soft_iron_scale,
                   z.mag_soft_iron_cross, z.mag_hard_iron_uT, z.mount_tilt_deg, z.mount_offset_m}) {
    if (!std::isfinite(v) || v < 0.0) return "sim error sizes must be finite and >= 0";
  }
  if (z.accel_scale >= 0.5 || z.gyro_scale >= 0.5 || z.mag_soft_iron_scale >= 0.5 ||
      z.mag_soft_iron_cross >= 0.2) {
    return "sim scale errors must stay below 50 % (soft-iron cross terms below 20 %)";
  }
  const Environment &e = c.environment;
  if (!(e.gravity_m_s2 > 0.0 && e.gravity_m_s2 < 20.0)) return "sim gravity must be 0..20 m/s^2";
  if (!(e.earth_field_uT >= 0.0 && e.earth_field_uT < 1000.0)) {
    return "sim earth field must be 0..1000 uT";
  }
  if (!(std::abs(e.dip_deg) <= 90.0) || !std::isfinite(e.heading_deg)) {
    return "sim dip must be -90..90 deg and the heading finite";
  }
  if (!finite(e.magnet.p_m) || !finite(e.magnet.moment_Am2)) return "sim magnet must be finite";
  if (!(e.sway.amplitude_rad >= 0.0 && e.sway.amplitude_rad <= 0.2 && e.sway.amplitude_m >= 0.0 &&
        e.sway.amplitude_m <= 0.1 && e.sway.freq_hz > 0.0 && e.sway.freq_hz <= 5.0)) {
    return "sim sway must be 0..0.2 rad, 0..0.1 m, 0..5 Hz";
  }
  if (c.missing_units_mask >> skeleton::kSegmentCount != 0) {
    return "sim missing-units mask has bits beyond the 18 units";
  }
  for (double ppm : {c.clock_drift_ppm_left, c.clock_drift_ppm_right}) {
    if (!(std::abs(ppm) <= 1000.0)) return "sim clock drift must be within +-1000 ppm";
  }
  return std::nullopt;
}

namespace {
const SimConfig &checked(const SimConfig &c) {
  if (auto e = validate(c)) throw std::invalid_argument(*e);
  return c;
}
}  // namespace

struct GloveSim::Kinematics {
  skeleton::JointAngles q{};
  skeleton::Data pose{};  // BODY frame, sway applied
  std::array<Eigen::Quaterniond, skeleton::kSegmentCount> q_world_from_imu{};
  std::array<Eigen::Vector3d, skeleton::kSegmentCount> p_world_imu_m{};
};

GloveSim::GloveSim(const SimConfig &config, Side side)
    : config_(checked(config)),
      side_(side),
      model_(skeleton::Model::build(side, config.body, config.limits)),
      wearer_({config.motion, config.seed, config.motion_duration_s}, config.limits),
      drift_ppm_(side == Side::Right ? config.clock_drift_ppm_right : config.clock_drift_ppm_left),
      rate_hz_(config.rate_hz) {
  const std::uint64_t side_id = side == Side::Right ? 1 : 0;
  for (int s = 0; s < skeleton::kSegmentCount; ++s) {
    const auto seg = static_cast<Segment>(s);
    const auto us = static_cast<std::uint64_t>(s);
    std::mt19937_64 mount_rng(mix_seed(config.seed, side_id, 100 + us));
    std::mt19937_64 error_rng(mix_seed(config.seed, side_id, 200 + us));
    mountings_[idx(seg)] = config.imu.mounting_errors
                               ? draw_mounting(model_, seg, config.imu.error_sizes, mount_rng)
                               : nominal_mounting(model_, seg);
    const UnitErrors errors = config.imu.sensor_errors
                                  ? UnitErrors::draw(config.imu.error_sizes, error_rng)
                                  : UnitErrors{};
    units_[idx(seg)] = ImuUnit(errors, config.imu.noise, config.imu.ranges,
                               config.imu.noise_enabled, mix_seed(config.seed, side_id, 300 + us));
  }
  // BODY in WORLD (ENU): body +Y is up; body -Z (forward) points heading_deg east of north.
  const double psi = config.environment.heading_deg * kGloveDegToRad;
  const Eigen::Vector3d forward(std::sin(psi), std::cos(psi), 0.0);
  const Eigen::Vector3d up(0.0, 0.0, 1.0);
  Eigen::Matrix3d R_world_from_body;
  R_world_from_body.col(0) = forward.cross(up);  // the user's right
  R_world_from_body.col(1) = up;
  R_world_from_body.col(2) = -forward;
  q_world_from_body_ = Eigen::Quaterniond(R_world_from_body).normalized();
  const double dip = config.environment.dip_deg * kGloveDegToRad;
  earth_field_world_uT_ =
      config.environment.earth_field_uT * Eigen::Vector3d(0.0, std::cos(dip), -std::sin(dip));
  // The device has been on for a while when the stream opens: 0.5..3 s of uptime.
  std::mt19937_64 boot_rng(mix_seed(config.seed, side_id, 400));
  boot_us_ = 500000 + boot_rng() % 2500000;
}

void GloveSim::set_rate_hz(std::uint16_t rate_hz) {
  if (rate_hz < kMinRateHz || rate_hz > kMaxRateHz) {
    throw std::invalid_argument(
        fmt::format("sim rate must be {}..{} Hz, got {}", kMinRateHz, kMaxRateHz, rate_hz));
  }
  rate_hz_ = rate_hz;
}

std::uint64_t GloveSim::next_frame_device_us() const {
  return boot_us_ + static_cast<std::uint64_t>(std::llround(next_frame_us_));
}

void GloveSim::skip_to_device_us(std::uint64_t device_us) {
  if (device_us > next_frame_device_us())
    next_frame_us_ = static_cast<double>(device_us - boot_us_);
}

std::uint64_t GloveSim::device_us_at(double t_s) const {
  return boot_us_ + static_cast<std::uint64_t>(
                        std::llround(std::max(t_s, 0.0) * 1e6 * (1.0 + drift_ppm_ * 1e-6)));
}

void GloveSim::set_next_frame_device_us(std::uint64_t device_us) {
  next_frame_us_ = static_cast<double>(device_us > boot_us_ ? device_us - boot_us_ : 0);
}

double GloveSim::true_time_at(std::uint64_t device_us) const {
  const double rel_us = static_cast<double>(device_us) - static_cast<double>(boot_us_);
  return rel_us * 1e-6 / (1.0 + drift_ppm_ * 1e-6);
}

void GloveSim::kinematics_at(double t_s, Kinematics &k) const {
  wearer_.evaluate(t_s, side_, k.q);
  skeleton::forward_kinematics(model_, k.q, k.pose);
  const SwayParams &sway = config_.environment.sway;
  if (sway.amplitude_rad > 0.0 || sway.amplitude_m > 0.0) {
    // The torso rocks about the hips, 0.5 m below the shoulders; zero at t = 0 (calibration).
    const double w = 2.0 * std::numbers::pi * sway.freq_hz;
    const Eigen::Quaterniond q_sway =
        Eigen::Quaterniond(
            Eigen::AngleAxisd(sway.amplitude_rad * std::sin(w * t_s), Eigen::Vector3d::UnitY())) *
        Eigen::Quaterniond(Eigen::AngleAxisd(sway.amplitude_rad * std::sin(0.7 * w * t_s),
                                             Eigen::Vector3d::UnitX()));
    const Eigen::Vector3d pivot(0.0, -0.5, 0.0);
    const Eigen::Vector3d shift(0.0, 0.0, sway.amplitude_m * std::sin(1.3 * w * t_s));
    for (std::size_t s = 0; s < skeleton::kSegmentCount; ++s) {
      k.pose.q_body_from_segment[s] = q_sway * k.pose.q_body_from_segment[s];
      k.pose.p_body_segment_m[s] = pivot + q_sway * (k.pose.p_body_segment_m[s] - pivot) + shift;
    }
    for (std::size_t j = 0; j < skeleton::kJointCount; ++j) {
      k.pose.q_body_from_joint[j] = q_sway * k.pose.q_body_from_joint[j];
      k.pose.p_body_joint_m[j] = pivot + q_sway * (k.pose.p_body_joint_m[j] - pivot) + shift;
    }
    for (auto &axis : k.pose.dof_axis_body) axis = q_sway * axis;
  }
  for (std::size_t s = 0; s < skeleton::kSegmentCount; ++s) {
    const Mounting &m = mountings_[s];
    const Eigen::Quaterniond q_body_from_imu = k.pose.q_body_from_segment[s] * m.q_segment_from_imu;
    const Eigen::Vector3d p_body_imu_m =
        k.pose.p_body_segment_m[s] + k.pose.q_body_from_segment[s] * m.p_segment_imu_m;
    k.q_world_from_imu[s] = (q_world_from_body_ * q_body_from_imu).normalized();
    k.p_world_imu_m[s] = q_world_from_body_ * p_body_imu_m;
  }
}

void GloveSim::truth_at(double t_s, SideFrame &out) const {
  Kinematics k0;
  Kinematics kp;
  Kinematics km;
  kinematics_at(t_s, k0);
  kinematics_at(t_s + kDiffStep_s, kp);
  kinematics_at(t_s - kDiffStep_s, km);
  const double h = kDiffStep_s;
  out.side = side_;
  out.t_s = t_s;
  out.q = k0.q;
  out.pose = k0.pose;

  const MagnetParams &magnet = config_.environment.magnet;
  Eigen::Vector3d p_body_magnet_m = magnet.p_m;
  Eigen::Vector3d moment_body_Am2 = magnet.moment_Am2;
  if (magnet.enabled && magnet.attached_to_hand) {
    const auto hand = static_cast<std::size_t>(Segment::Hand);
    p_body_magnet_m =
        k0.pose.p_body_segment_m[hand] + k0.pose.q_body_from_segment[hand] * magnet.p_m;
    moment_body_Am2 = k0.pose.q_body_from_segment[hand] * magnet.moment_Am2;
  }
  const Eigen::Quaterniond q_body_from_world = q_world_from_body_.conjugate();
  const Eigen::Vector3d specific_force_offset(0.0, 0.0, config_.environment.gravity_m_s2);

  for (std::size_t s = 0; s < skeleton::kSegmentCount; ++s) {
    UnitTruth &u = out.units[s];
    const Eigen::Quaterniond &q0 = k0.q_world_from_imu[s];
    u.q_world_from_imu = q0;
    u.q_body_from_imu = (q_body_from_world * q0).normalized();
    u.p_body_imu_m = q_body_from_world * k0.p_world_imu_m[s];
    // Body-frame angular velocity from the rotation vectors to the neighbours, both expressed
    // in the unit's frame at t, so the O(h) frame-rotation terms cancel.
    const Eigen::Vector3d rv_plus = rotation_vector(q0.conjugate() * kp.q_world_from_imu[s]);
    const Eigen::Vector3d rv_minus = rotation_vector(q0.conjugate() * km.q_world_from_imu[s]);
    u.sample.gyro_rad_s = (rv_plus - rv_minus) / (2.0 * h);
    // Specific force f = a - g with g = (0, 0, -gravity) in ENU (paper eq. 2: a + g with the
    // paper's g pointing up), rotated into the unit.
    const Eigen::Vector3d a_world =
        (kp.p_world_imu_m[s] - 2.0 * k0.p_world_imu_m[s] + km.p_world_imu_m[s]) / (h * h);
    const Eigen::Quaterniond q_imu_from_world = q0.conjugate();
    u.sample.accel_m_s2 = q_imu_from_world * (a_world + specific_force_offset);
    Eigen::Vector3d field_world_uT = earth_field_world_uT_;
    if (magnet.enabled && s >= static_cast<std::size_t>(Segment::Hand)) {
      field_world_uT +=
          q_world_from_body_ * dipole_field_uT(moment_body_Am2, u.p_body_imu_m - p_body_magnet_m);
    }
    u.sample.mag_uT = q_imu_from_world * field_world_uT;
    u.gyro_bias_rad_s = units_[s].gyro_bias_rad_s();
  }
}

void GloveSim::next_frame(SideFrame &out) {
  const std::uint64_t device_us = next_frame_device_us();
  truth_at(true_time_at(device_us), out);
  // AK8963 continuous mode 2 samples every 10 ms of the device clock; frames in between repeat it.
  const std::uint64_t mag_slot = device_us / kMagPeriod_us;
  const bool mag_update = mag_slot != last_mag_slot_;
  last_mag_slot_ = mag_slot;
  out.raw.seq = seq_++;
  out.raw.t_us = device_us;
  out.raw.flags = 0;
  out.raw.unit_count = static_cast<std::uint8_t>(skeleton::kSegmentCount);
  for (std::size_t s = 0; s < skeleton::kSegmentCount; ++s) {
    units_[s].measure(out.units[s].sample, rate_hz_, mag_update, out.raw.units[s]);
    out.units[s].gyro_bias_rad_s = units_[s].gyro_bias_rad_s();
    if ((config_.missing_units_mask >> s) & 1u) {
      // The MPU9250 does not answer: every value of the unit reads 0 (protocol status bit).
      out.raw.units[s] = gk_proto_raw_unit{};
      out.raw.units[s].status = GK_PROTO_UNIT_MISSING;
    }
  }
  next_frame_us_ += 1e6 / rate_hz_;
}

gk_proto_device_info GloveSim::device_info(std::uint16_t token, std::uint8_t mode,
                                           std::uint8_t flags) const {
  gk_proto_device_info info{};
  info.protocol_major = GK_PROTO_VERSION_MAJOR;
  info.protocol_minor = GK_PROTO_VERSION_MINOR;
  info.token = token;
  info.firmware_major = 0;
  info.firmware_minor = 1;
  info.firmware_patch = 0;
  info.hardware_id = 0x53494D01u;  // "SIM" revision 1
  const std::string serial =
      fmt::format("SIM-{}-{:04d}", side_ == Side::Right ? 'R' : 'L', config_.seed % 10000);
  std::memcpy(info.serial, serial.data(),
              std::min(serial.size(), std::size_t{GK_PROTO_SERIAL_MAX}));
  info.side = side_ == Side::Right ? GK_PROTO_SIDE_RIGHT : GK_PROTO_SIDE_LEFT;
  info.mode = mode;
  info.flags = flags;
  info.unit_count = static_cast<std::uint8_t>(skeleton::kSegmentCount);
  info.sample_rate_hz = rate_hz_;
  info.max_sample_rate_hz = kMaxRateHz;
  const ImuRanges &r = config_.imu.ranges;
  info.gyro_range_dps = r.gyro_range_dps;
  info.accel_range_g = r.accel_range_g;
  info.mag_range_uT = static_cast<std::uint16_t>(kMagRange_uT);
  info.gyro_scale_ndps_per_lsb =
      static_cast<std::uint32_t>(std::llround(1e9 / r.gyro_lsb_per_dps()));
  info.accel_scale_ng_per_lsb = static_cast<std::uint32_t>(std::llround(1e9 / r.accel_lsb_per_g()));
  info.mag_scale_nuT_per_lsb = static_cast<std::uint32_t>(std::llround(kMagUtPerLsb * 1e9));
  info.calib_capacity_bytes = 4096;
  // The firmware's topology (firmware/README.md "Units", firmware/app/units.c): unit i is segment
  // i; six SPI strings of three units, string 0 upper arm, forearm, hand (chip selects 0, 1, 2),
  // strings 1-5 thumb, index, middle, ring, little, chip select 0 nearest the wrist.
  constexpr int kUnitsPerString = 3;
  for (int s = 0; s < skeleton::kSegmentCount; ++s) {
    info.units[s].segment = static_cast<std::uint8_t>(s);
    info.units[s].spi_bus = static_cast<std::uint8_t>(s / kUnitsPerString);
    info.units[s].chip_select = static_cast<std::uint8_t>(s % kUnitsPerString);
  }
  return info;
}

}  // namespace gk::sim
