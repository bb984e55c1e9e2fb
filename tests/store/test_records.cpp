// SPDX-License-Identifier: Apache-2.0
#include "store/test_records.hpp"

#include <stdlib.h>

#include <Eigen/Geometry>
#include <random>
#include <stdexcept>
#include <system_error>

namespace gk::store::test {

CalibrationRecord make_record(std::uint64_t seed, const std::string &serial, skeleton::Side side) {
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 1);
  std::uniform_real_distribution<double> small(-0.05, 0.05);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  CalibrationRecord r;
  r.serial = serial;
  r.side = side;
  r.created_utc = "2026-12-13T11:05:" + std::to_string(10 + seed % 50) + "Z";
  r.library_version = library_version_string();
  r.firmware_version = "1." + std::to_string(seed % 7) + "." + std::to_string(seed % 100);
  r.hardware_id = static_cast<std::uint32_t>(rng());
  const int skip_a = static_cast<int>(seed % skeleton::kSegmentCount);
  const int skip_b = static_cast<int>((seed / 3 + 5) % skeleton::kSegmentCount);
  for (int i = 0; i < skeleton::kSegmentCount; ++i) {
    if (i == skip_a || i == skip_b) continue;
    UnitRecord u;
    auto &c = u.calibration;
    c.ranges.gyro = static_cast<calibration::GyroRange>(rng() % 4);
    c.ranges.accel = static_cast<calibration::AccelRange>(rng() % 4);
    c.ranges.mag_asa = {static_cast<std::uint8_t>(rng()), static_cast<std::uint8_t>(rng()),
                        static_cast<std::uint8_t>(rng())};
    for (calibration::SensorCorrection *s : {&c.accel, &c.gyro, &c.mag}) {
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) s->correction(a, b) = (a == b ? 1.0 : 0.0) + small(rng);
      }
    }
    for (int a = 0; a < 3; ++a) {
      c.accel.bias(a) = 3.0 * small(rng);
      c.gyro.bias(a) = 0.2 * small(rng);
      c.mag.bias(a) = 400.0 * small(rng);
    }
    c.mag_field_norm_uT = 40.0 + 20.0 * unit(rng);
    u.quality.accel_residual_rms_fraction = 0.01 * unit(rng);
    u.quality.mag_residual_rms_fraction = 0.02 * unit(rng);
    u.quality.accel_coverage_fraction = unit(rng);
    u.quality.mag_coverage_fraction = unit(rng);
    u.quality.gyro_bias_norm_rad_s = c.gyro.bias.norm();
    u.quality.accepted = (rng() % 3) != 0;
    u.quality.reason = u.quality.accepted ? "" : "accel coverage 0.21 < 0.25 (\"rotate more\")";
    r.units[i] = u;
  }
  if (seed % 2 == 0) {
    PoseRecord p;
    p.created_utc = "2026-12-13T11:06:00Z";
    p.calibration.q_world_from_body =
        Eigen::Quaterniond(Eigen::AngleAxisd(6.0 * unit(rng), Eigen::Vector3d::UnitZ()));
    for (int i = 0; i < skeleton::kSegmentCount; ++i) {
      const Eigen::Vector3d axis = Eigen::Vector3d(small(rng), small(rng), 0.1).normalized();
      p.calibration.q_segment_from_imu[i] =
          Eigen::Quaterniond(Eigen::AngleAxisd(3.0 * unit(rng), axis));
      p.calibration.unit_calibrated[i] = i != skip_a;
      if (!p.calibration.unit_calibrated[i]) {
        p.calibration.q_segment_from_imu[i] = Eigen::Quaterniond::Identity();
      }
    }
    r.pose = p;
  }
  return r;
}

CalibrationRecord with_body(CalibrationRecord r, std::uint64_t seed) {
  std::mt19937_64 rng(seed * 0xD1B54A32D192ED03ull + 7);
  std::uniform_real_distribution<double> factor(0.9, 1.1);
  skeleton::BodyMeasurements m;
  m.hand_length_m *= factor(rng);
  m.hand_width_m *= factor(rng);
  m.forearm_length_m *= factor(rng);
  m.upper_arm_length_m *= factor(rng);
  m.shoulder_width_m *= factor(rng);
  skeleton::HandGeometry g = skeleton::HandGeometry::from_measurements(m);
  for (skeleton::FingerLengths &f : g.finger) {
    f.proximal_m *= factor(rng);
    f.intermediate_m *= factor(rng);
    f.distal_m *= factor(rng);
    f.p_hand_mcp_m.y() = 0.003 * (factor(rng) - 1.0);
  }
  g.thumb.p_hand_cmc_m *= factor(rng);
  g.thumb.distal_m *= factor(rng);
  for (double &radius : g.joint_radius_m) radius *= factor(rng);
  r.pose->measurements = m;
  r.pose->geometry = g;
  return r;
}

ScratchDir::ScratchDir() {
  std::string pattern = (std::filesystem::temp_directory_path() / "gk_store_test.XXXXXX").string();
  if (::mkdtemp(pattern.data()) == nullptr) {
    throw std::system_error(errno, std::generic_category(), "mkdtemp " + pattern);
  }
  path_ = pattern;
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  // Some tests make parts read-only or replace files by directories; remove what we can.
  std::filesystem::permissions(path_, std::filesystem::perms::owner_all,
                               std::filesystem::perm_options::add, ec);
  std::filesystem::remove_all(path_, ec);
}

}  // namespace gk::store::test
