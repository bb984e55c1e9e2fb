// SPDX-License-Identifier: Apache-2.0
// The record behind tests/store/data/calibration_blob_v1.bin, the blob that the firmware's host
// test stores in its fake flash. Built from closed formulas (no random distributions, whose
// output differs between standard libraries), so every platform encodes the same bytes.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>

#include "store/calibration_record.hpp"

namespace gk::store::test {

/// The firmware host test's glove identity (firmware/tests/fw_test_support.cpp Rig::boot).
inline constexpr const char *kGoldenSerial = "GK-HOST-TEST";

/// All 18 units but the ring distal, a pose calibration, one refused unit with a reason.
inline CalibrationRecord golden_blob_record() {
  CalibrationRecord r;
  r.serial = kGoldenSerial;
  r.side = skeleton::Side::Left;
  r.created_utc = "2026-12-13T11:05:42Z";
  r.library_version = "0.4.0";  // fixed: the golden bytes must not follow the library version
  r.firmware_version = "0.1.0";
  r.hardware_id = 0x484F5354u;
  for (int i = 0; i < skeleton::kSegmentCount; ++i) {
    if (i == static_cast<int>(skeleton::Segment::RingDistal)) continue;
    const double s = 1.0 + i;
    UnitRecord u;
    calibration::UnitCalibration &c = u.calibration;
    c.ranges.gyro = calibration::GyroRange::Dps2000;
    c.ranges.accel = calibration::AccelRange::G16;
    c.ranges.mag_asa = {static_cast<std::uint8_t>(170 + i), 176,
                        static_cast<std::uint8_t>(160 - i)};
    for (calibration::SensorCorrection *sc : {&c.accel, &c.gyro, &c.mag}) {
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) {
          sc->correction(a, b) = (a == b ? 1.0 : 0.0) + 0.001 * (a - b) * s + 0.0003 * a * b;
        }
      }
    }
    for (int a = 0; a < 3; ++a) {
      c.accel.bias(a) = 0.01 * s * (a - 1);
      c.gyro.bias(a) = 0.0007 * s * (a + 1);
      c.mag.bias(a) = 3.3 * s - 20.0 * a;
    }
    c.mag_field_norm_uT = 48.5;
    u.quality.accel_residual_rms_fraction = 0.002 + 0.0001 * s;
    u.quality.mag_residual_rms_fraction = 0.004 + 0.0001 * s;
    u.quality.accel_coverage_fraction = 0.5 + 0.01 * s;
    u.quality.mag_coverage_fraction = 0.6 + 0.01 * s;
    u.quality.gyro_bias_norm_rad_s = c.gyro.bias.norm();
    u.quality.accepted = i != static_cast<int>(skeleton::Segment::ThumbDistal);
    u.quality.reason = u.quality.accepted ? "" : "mag coverage 0.21 < 0.30 (rotate more)";
    r.units[static_cast<std::size_t>(i)] = u;
  }
  PoseRecord p;
  p.created_utc = "2026-12-13T11:07:00Z";
  p.calibration.q_world_from_body =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()));
  for (int i = 0; i < skeleton::kSegmentCount; ++i) {
    const auto s = static_cast<std::size_t>(i);
    p.calibration.unit_calibrated[s] = i != static_cast<int>(skeleton::Segment::RingDistal);
    p.calibration.q_segment_from_imu[s] =
        p.calibration.unit_calibrated[s]
            ? Eigen::Quaterniond(
                  Eigen::AngleAxisd(0.05 * i, Eigen::Vector3d(1.0, 0.5, 0.25).normalized()))
            : Eigen::Quaterniond::Identity();
  }
  r.pose = p;
  return r;
}

}  // namespace gk::store::test
