// SPDX-License-Identifier: Apache-2.0
// capi/convert.cpp: the engine's types as the public structs (and back), field by field.
// Every field gets its own value, doubles that are not floats (each must come out as the nearest
// float, static_cast's rounding), and the conversion must write every byte of the C struct
// (converting into two differently poisoned structs gives the same bytes).
#include "capi/convert.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <string>
#include <utility>

namespace gk::capi {
namespace {

// A value per field: base + k / 3 is no float, so rounding shows.
double value(int base, int k) { return base + k / 3.0; }
float rounded(int base, int k) { return static_cast<float>(value(base, k)); }

device::Frame sample_frame() {
  device::Frame f;
  f.side = GK_SIDE_RIGHT;
  f.index = 0x1122334455667788u;
  f.sequence = 0xA1B2C3D4u;
  f.unit_count = 17;
  f.device_time_us = 123456789012345;
  f.t_ns = -987654321098765;
  f.received_ns = 555555555555555;
  for (int s = 0; s < GK_UNITS_PER_SIDE; ++s) {
    device::FrameUnit &u = f.units[static_cast<std::size_t>(s)];
    for (int a = 0; a < 3; ++a) {
      u.accel_m_s2[a] = value(100 * s + 10, a);
      u.gyro_rad_s[a] = value(100 * s + 20, a);
      u.mag_uT[a] = value(100 * s + 30, a);
    }
    u.flags = 0x01000000u | static_cast<std::uint32_t>(s);
    // Not normalised on purpose: the conversion copies, it does not renormalise.
    u.q_world_from_imu = Eigen::Quaterniond(value(100 * s + 40, 0), value(100 * s + 40, 1),
                                            value(100 * s + 40, 2), value(100 * s + 40, 3));
  }
  return f;
}

device::HandPose sample_pose() {
  device::HandPose p;
  p.side = GK_SIDE_RIGHT;
  p.index = 0x0102030405060708u;
  p.t_ns = -42424242424242;
  p.device_time_us = 31415926535;
  p.flags = 0xF0000001u;
  p.measured_units = 0x0003FFF0u;
  p.dof_valid = 0x07654321u;
  p.dof_at_limit = 0x00ABCDEFu;
  p.dof_beyond_limit = 0x0000BEEFu;
  for (int d = 0; d < GK_DOF_COUNT; ++d)
    p.joint_angles_rad[static_cast<std::size_t>(d)] = value(d, 1);
  for (int j = 0; j < GK_JOINT_COUNT; ++j) {
    device::JointPose &jp = p.joints[static_cast<std::size_t>(j)];
    for (int a = 0; a < 3; ++a) jp.p_body_joint_m[a] = value(100 * j + 50, a);
    jp.q_body_from_joint = Eigen::Quaterniond(value(100 * j + 60, 0), value(100 * j + 60, 1),
                                              value(100 * j + 60, 2), value(100 * j + 60, 3));
    jp.radius_m = value(100 * j + 70, 2);
    jp.valid = j % 3 != 0;
  }
  return p;
}

TEST(Convert, FrameFieldByField) {
  const device::Frame in = sample_frame();
  gk_frame out;
  std::memset(&out, 0xAB, sizeof out);
  frame_to_c(in, out);
  EXPECT_EQ(out.struct_size, sizeof(gk_frame));
  EXPECT_EQ(out.side, GK_SIDE_RIGHT);
  EXPECT_EQ(out.index, in.index);
  EXPECT_EQ(out.sequence, in.sequence);
  EXPECT_EQ(out.unit_count, in.unit_count);
  EXPECT_EQ(out.device_time_us, in.device_time_us);
  EXPECT_EQ(out.t_ns, in.t_ns);
  EXPECT_EQ(out.received_ns, in.received_ns);
  for (int s = 0; s < GK_UNITS_PER_SIDE; ++s) {
    const gk_unit_sample &u = out.units[s];
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(u.accel_m_s2[a], rounded(100 * s + 10, a)) << s;
      EXPECT_EQ(u.gyro_rad_s[a], rounded(100 * s + 20, a)) << s;
      EXPECT_EQ(u.mag_uT[a], rounded(100 * s + 30, a)) << s;
    }
    EXPECT_EQ(u.flags, 0x01000000u | static_cast<std::uint32_t>(s));
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(u.q_world_from_imu[k], rounded(100 * s + 40, k)) << s << " (w, x, y, z) " << k;
    }
  }
  // gk_frame has no padding: every byte is a field, and every one was written.
  gk_frame other;
  std::memset(&other, 0x5C, sizeof other);
  frame_to_c(in, other);
  EXPECT_EQ(std::memcmp(&out, &other, sizeof out), 0);
}

TEST(Convert, PoseFieldByField) {
  const device::HandPose in = sample_pose();
  gk_hand_pose out;
  std::memset(&out, 0xAB, sizeof out);
  pose_to_c(in, out);
  EXPECT_EQ(out.struct_size, sizeof(gk_hand_pose));
  EXPECT_EQ(out.side, GK_SIDE_RIGHT);
  EXPECT_EQ(out.index, in.index);
  EXPECT_EQ(out.t_ns, in.t_ns);
  EXPECT_EQ(out.device_time_us, in.device_time_us);
  EXPECT_EQ(out.flags, in.flags);
  EXPECT_EQ(out.measured_units, in.measured_units);
  EXPECT_EQ(out.dof_valid, in.dof_valid);
  EXPECT_EQ(out.dof_at_limit, in.dof_at_limit);
  EXPECT_EQ(out.dof_beyond_limit, in.dof_beyond_limit);
  for (int d = 0; d < GK_DOF_COUNT; ++d) EXPECT_EQ(out.joint_angles_rad[d], rounded(d, 1)) << d;
  for (int j = 0; j < GK_JOINT_COUNT; ++j) {
    const gk_joint_pose &jp = out.joints[j];
    for (int a = 0; a < 3; ++a) EXPECT_EQ(jp.position_m[a], rounded(100 * j + 50, a)) << j;
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(jp.orientation[k], rounded(100 * j + 60, k)) << j << " (w, x, y, z) " << k;
    }
    EXPECT_EQ(jp.radius_m, rounded(100 * j + 70, 2)) << j;
    EXPECT_EQ(jp.valid, j % 3 != 0 ? 1u : 0u) << j;
  }
  // Every byte up to the end of the last field written (only the tail padding after it is not).
  constexpr std::size_t kFields = offsetof(gk_hand_pose, dof_beyond_limit) + sizeof(std::uint32_t);
  gk_hand_pose other;
  std::memset(&other, 0x5C, sizeof other);
  pose_to_c(in, other);
  EXPECT_EQ(std::memcmp(&out, &other, kFields), 0);
}

// A service:// client's pose into the engine's (capi/service_poses.cpp): every field, and back to
// the same bytes (each float exact in double), so pose_at at a received pose's time gives it.
TEST(Convert, PoseFromCFieldByFieldAndBackBitForBit) {
  gk_hand_pose c = GK_HAND_POSE_INIT;
  pose_to_c(sample_pose(), c);
  c.joints[4].orientation[2] = -0.0f;  // the sign of zero survives too
  const device::HandPose in = pose_from_c(c);
  EXPECT_EQ(in.side, c.side);
  EXPECT_EQ(in.index, c.index);
  EXPECT_EQ(in.t_ns, c.t_ns);
  EXPECT_EQ(in.device_time_us, c.device_time_us);
  EXPECT_EQ(in.flags, c.flags);
  EXPECT_EQ(in.measured_units, c.measured_units);
  EXPECT_EQ(in.dof_valid, c.dof_valid);
  EXPECT_EQ(in.dof_at_limit, c.dof_at_limit);
  EXPECT_EQ(in.dof_beyond_limit, c.dof_beyond_limit);
  for (int d = 0; d < GK_DOF_COUNT; ++d) {
    EXPECT_EQ(in.joint_angles_rad[static_cast<std::size_t>(d)], c.joint_angles_rad[d]) << d;
  }
  for (int j = 0; j < GK_JOINT_COUNT; ++j) {
    const device::JointPose &jp = in.joints[static_cast<std::size_t>(j)];
    for (int a = 0; a < 3; ++a) EXPECT_EQ(jp.p_body_joint_m[a], c.joints[j].position_m[a]) << j;
    EXPECT_EQ(jp.q_body_from_joint.w(), c.joints[j].orientation[0]) << j;
    EXPECT_EQ(jp.q_body_from_joint.x(), c.joints[j].orientation[1]) << j;
    EXPECT_EQ(jp.q_body_from_joint.y(), c.joints[j].orientation[2]) << j;
    EXPECT_EQ(jp.q_body_from_joint.z(), c.joints[j].orientation[3]) << j;
    EXPECT_EQ(jp.radius_m, c.joints[j].radius_m) << j;
    EXPECT_EQ(jp.valid, c.joints[j].valid != 0) << j;
  }
  gk_hand_pose back = GK_HAND_POSE_INIT;
  pose_to_c(in, back);
  EXPECT_EQ(std::memcmp(&back, &c, sizeof back), 0);
}

TEST(Convert, PushedUnitFieldByField) {
  gk_unit_sample in{};
  for (int a = 0; a < 3; ++a) {
    in.accel_m_s2[a] = 1.5f + static_cast<float>(a);
    in.gyro_rad_s[a] = -0.25f * static_cast<float>(a + 1);
    in.mag_uT[a] = 20.125f + static_cast<float>(a);
  }
  in.flags = GK_UNIT_FLAG_STALE | GK_UNIT_FLAG_UNCALIBRATED;
  const float q[4] = {0.5f, -0.5f, 0.25f, 0.75f};
  std::memcpy(in.q_world_from_imu, q, sizeof q);
  const device::FrameUnit out = unit_from_c(in);
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(out.accel_m_s2[a], static_cast<double>(in.accel_m_s2[a]));
    EXPECT_EQ(out.gyro_rad_s[a], static_cast<double>(in.gyro_rad_s[a]));
    EXPECT_EQ(out.mag_uT[a], static_cast<double>(in.mag_uT[a]));
  }
  EXPECT_EQ(out.flags, in.flags);
  EXPECT_EQ(out.q_world_from_imu.w(), 0.5);
  EXPECT_EQ(out.q_world_from_imu.x(), -0.5);
  EXPECT_EQ(out.q_world_from_imu.y(), 0.25);
  EXPECT_EQ(out.q_world_from_imu.z(), 0.75);
  // And back: a float in, the same float out.
  device::Frame frame;
  frame.units[3] = out;
  gk_frame c{};
  frame_to_c(frame, c);
  EXPECT_EQ(std::memcmp(&c.units[3], &in, sizeof in), 0);
}

TEST(Convert, GloveInfoFieldByField) {
  device::GloveInfo in;
  in.side = GK_SIDE_RIGHT;
  in.serial = "GK-R-000123";
  in.firmware_major = 1;
  in.firmware_minor = 7;
  in.firmware_patch = 5000;  // past the packed form's 12 bits: saturates at 4095
  in.hardware_id = 0xC0FFEE01u;
  in.protocol_major = 1;
  in.protocol_minor = 3;
  in.unit_count = 17;
  in.rate_hz = value(100, 1);
  in.gyro_range_rad_s = value(34, 2);
  in.accel_range_m_s2 = value(156, 1);
  gk_glove_info out;
  std::memset(&out, 0xAB, sizeof out);
  glove_info_to_c(in, out);
  EXPECT_EQ(out.struct_size, sizeof(gk_glove_info));
  EXPECT_EQ(out.side, GK_SIDE_RIGHT);
  EXPECT_STREQ(out.serial, "GK-R-000123");
  EXPECT_EQ(out.firmware_version, GK_MAKE_VERSION(1, 7, 4095));
  EXPECT_EQ(out.hardware_id, 0xC0FFEE01u);
  EXPECT_EQ(out.protocol_version, GK_MAKE_VERSION(1, 3, 0));
  EXPECT_EQ(out.unit_count, 17u);
  EXPECT_EQ(out.rate_hz, rounded(100, 1));
  EXPECT_EQ(out.gyro_range_rad_s, rounded(34, 2));
  EXPECT_EQ(out.accel_range_m_s2, rounded(156, 1));
  // Every byte is written, the serial's tail too (no bytes of an earlier call survive).
  gk_glove_info other;
  std::memset(&other, 0x5C, sizeof other);
  glove_info_to_c(in, other);
  EXPECT_EQ(std::memcmp(&out, &other, sizeof out), 0);

  // A serial longer than the C field is cut, still terminated.
  in.serial = std::string(2 * GK_SERIAL_CAPACITY, 'S');
  glove_info_to_c(in, out);
  EXPECT_EQ(std::strlen(out.serial), static_cast<std::size_t>(GK_SERIAL_CAPACITY - 1));
}

TEST(Convert, StatsFieldByField) {
  device::LinkStats in;
  in.side = GK_SIDE_RIGHT;
  in.frames = 0x1111111111111111u;
  in.bytes = 0x2222222222222222u;
  in.crc_errors = 3;
  in.framing_errors = 4;
  in.bytes_skipped = 5;
  in.gaps = 6;
  in.frames_lost = 7;
  in.disconnects = 8;
  in.rate_hz = value(99, 1);
  for (std::size_t s = 0; s < GK_UNITS_PER_SIDE; ++s)
    in.unit_flags[s] = 0x00100000u | static_cast<std::uint32_t>(s);
  gk_stats out;
  std::memset(&out, 0xAB, sizeof out);
  stats_to_c(in, out);
  EXPECT_EQ(out.struct_size, sizeof(gk_stats));
  EXPECT_EQ(out.side, GK_SIDE_RIGHT);
  EXPECT_EQ(out.frames, in.frames);
  EXPECT_EQ(out.bytes, in.bytes);
  EXPECT_EQ(out.crc_errors, 3u);
  EXPECT_EQ(out.framing_errors, 4u);
  EXPECT_EQ(out.bytes_skipped, 5u);
  EXPECT_EQ(out.gaps, 6u);
  EXPECT_EQ(out.frames_lost, 7u);
  EXPECT_EQ(out.disconnects, 8u);
  EXPECT_EQ(out.rate_hz, value(99, 1));  // a double stays a double
  for (std::size_t s = 0; s < GK_UNITS_PER_SIDE; ++s)
    EXPECT_EQ(out.unit_flags[s], in.unit_flags[s]);
  // Every byte up to the end of the last field (the padding after side is not a field).
  constexpr std::size_t kFields = offsetof(gk_stats, unit_flags) + sizeof out.unit_flags;
  gk_stats other;
  std::memset(&other, 0x5C, sizeof other);
  stats_to_c(in, other);
  EXPECT_EQ(std::memcmp(&out.frames, &other.frames, kFields - offsetof(gk_stats, frames)), 0);
}

// A text of @p n bytes whose bytes tell their position (a cut shows where it was made).
std::string text_of(std::size_t n, char first) {
  std::string t(n, ' ');
  for (std::size_t i = 0; i < n; ++i) t[i] = static_cast<char>(first + static_cast<int>(i % 23));
  return t;
}

// Each field's text arrives whole, or cut to the array's capacity - 1 bytes and terminated,
// with every byte of the array written (two poisoned structs end up the same).
template <std::size_t N>
void expect_text(const char (&out)[N], const char (&other)[N], const std::string &in) {
  const std::size_t kept = std::min(in.size(), N - 1);
  EXPECT_EQ(std::string(out), in.substr(0, kept));
  EXPECT_EQ(std::memcmp(out, other, N), 0);
}

TEST(Convert, CalibrationKindsBothWays) {
  const std::pair<gk_calibration_kind, device::CalibrationKind> kinds[] = {
      {GK_CALIBRATION_NONE, device::CalibrationKind::none},
      {GK_CALIBRATION_SENSORS, device::CalibrationKind::sensors},
      {GK_CALIBRATION_GYRO_BIAS, device::CalibrationKind::gyro_bias},
      {GK_CALIBRATION_POSE, device::CalibrationKind::pose}};
  for (const auto &[c, engine] : kinds) {
    EXPECT_EQ(kind_from_c(c), engine) << c;
    EXPECT_EQ(kind_to_c(engine), c) << c;
  }
}

TEST(Convert, CalibrationSourcesAndAnUnknownOneKeptAsItIs) {
  EXPECT_EQ(source_to_c(device::CalibrationSource::factory), GK_CALIBRATION_SOURCE_FACTORY);
  EXPECT_EQ(source_to_c(device::CalibrationSource::host_file), GK_CALIBRATION_SOURCE_HOST_FILE);
  EXPECT_EQ(source_to_c(device::CalibrationSource::device), GK_CALIBRATION_SOURCE_DEVICE);
  EXPECT_EQ(source_to_c(device::CalibrationSource::session), GK_CALIBRATION_SOURCE_SESSION);
  EXPECT_EQ(source_to_c(device::CalibrationSource::device_factory),
            GK_CALIBRATION_SOURCE_DEVICE_FACTORY);
  // A recording of a newer library may name a source this one does not know (recorded_calibration).
  EXPECT_EQ(static_cast<int>(source_to_c(static_cast<device::CalibrationSource>(200))), 200);
}

TEST(Convert, CalibrationFlagsAsOptions) {
  EXPECT_FALSE(options_from_c(0).auto_finish);
  EXPECT_FALSE(options_from_c(0).factory);
  EXPECT_TRUE(options_from_c(GK_CALIBRATION_FLAG_AUTO_FINISH).auto_finish);
  EXPECT_FALSE(options_from_c(GK_CALIBRATION_FLAG_AUTO_FINISH).factory);
  EXPECT_FALSE(options_from_c(GK_CALIBRATION_FLAG_FACTORY).auto_finish);
  EXPECT_TRUE(options_from_c(GK_CALIBRATION_FLAG_FACTORY).factory);
  const device::CalibrationOptions both =
      options_from_c(GK_CALIBRATION_FLAG_AUTO_FINISH | GK_CALIBRATION_FLAG_FACTORY);
  EXPECT_TRUE(both.auto_finish);
  EXPECT_TRUE(both.factory);
}

TEST(Convert, CalibrationStatusFieldByField) {
  device::CalibrationStatus in;
  in.kind = device::CalibrationKind::pose;
  in.side = GK_SIDE_RIGHT;
  in.step = 1;
  in.fraction = value(0, 2) / 2.0;
  in.still_s = value(1, 1);
  in.done = true;
  in.frames = 0x0123456789ABCDEFu;
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    in.units[u].fraction = value(static_cast<int>(u), 1) / 100.0;
    in.units[u].done = u % 2 == 1;
  }
  in.reason = "right index_distal: moving 4.1 deg/s";
  gk_calibration_status out, other;
  std::memset(&out, 0xAB, sizeof out);
  std::memset(&other, 0x5C, sizeof other);
  calibration_status_to_c(in, out);
  calibration_status_to_c(in, other);
  EXPECT_EQ(out.struct_size, sizeof(gk_calibration_status));
  EXPECT_EQ(out.kind, GK_CALIBRATION_POSE);
  EXPECT_EQ(out.side, GK_SIDE_RIGHT);
  EXPECT_EQ(out.step, 1u);
  EXPECT_EQ(out.progress, static_cast<float>(in.fraction));
  EXPECT_EQ(out.still_s, rounded(1, 1));
  EXPECT_EQ(out.done, 1u);
  EXPECT_EQ(out.frames, in.frames);
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    EXPECT_EQ(out.units[u].progress, static_cast<float>(in.units[u].fraction)) << u;
    EXPECT_EQ(out.units[u].done, u % 2 == 1 ? 1u : 0u) << u;
  }
  expect_text(out.reason, other.reason, in.reason);
  // A reason longer than the array is cut; a run not going is all zeros but the size.
  in.reason = text_of(3 * sizeof out.reason, 'a');
  calibration_status_to_c(in, out);
  calibration_status_to_c(in, other);
  expect_text(out.reason, other.reason, in.reason);
  calibration_status_to_c(device::CalibrationStatus{}, out);
  EXPECT_EQ(out.kind, GK_CALIBRATION_NONE);
  EXPECT_EQ(out.done, 0u);
  EXPECT_EQ(out.frames, 0u);
  EXPECT_STREQ(out.reason, "");
}

TEST(Convert, CalibrationReportFieldByField) {
  device::CalibrationReport in;
  in.kind = device::CalibrationKind::sensors;
  in.ok = true;
  in.heading_rad = value(2, 1);
  in.message = "left side: unit 3 moved\nright side: unit 4 missing";
  in.side_present = {false, true};
  for (std::size_t s = 0; s < 2; ++s) {
    for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      device::UnitResult &r = in.units[s][u];
      r.accepted = (s + u) % 3 != 0;
      r.residual = value(static_cast<int>(100 * s + u), 2);
      r.reason = r.accepted ? "" : "refused " + std::to_string(100 * s + u);
    }
  }
  in.units[1][5].reason = text_of(300, 'A');  // longer than the array
  gk_calibration_report out, other;
  std::memset(&out, 0xAB, sizeof out);
  std::memset(&other, 0x5C, sizeof other);
  calibration_report_to_c(in, out);
  calibration_report_to_c(in, other);
  EXPECT_EQ(out.struct_size, sizeof(gk_calibration_report));
  EXPECT_EQ(out.kind, GK_CALIBRATION_SENSORS);
  EXPECT_EQ(out.ok, 1u);
  EXPECT_EQ(out.heading_rad, rounded(2, 1));
  expect_text(out.message, other.message, in.message);
  EXPECT_EQ(out.side_present[GK_SIDE_LEFT], 0u);
  EXPECT_EQ(out.side_present[GK_SIDE_RIGHT], 1u);
  for (std::size_t s = 0; s < 2; ++s) {
    for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      const gk_calibration_unit_result &o = out.units[s][u];
      EXPECT_EQ(o.accepted, (s + u) % 3 != 0 ? 1u : 0u) << s << ' ' << u;
      EXPECT_EQ(o.residual, rounded(static_cast<int>(100 * s + u), 2)) << s << ' ' << u;
      expect_text(o.reason, other.units[s][u].reason, in.units[s][u].reason);
    }
  }
  // A message longer than the array is cut (the C API's error message quotes the cut one).
  in.message = text_of(2 * sizeof out.message, '0');
  calibration_report_to_c(in, out);
  calibration_report_to_c(in, other);
  expect_text(out.message, other.message, in.message);
}

TEST(Convert, UnitDetailFieldByField) {
  device::UnitCalibrationDetail in;
  in.side = GK_SIDE_RIGHT;
  in.segment = GK_SEGMENT_INDEX_DISTAL;
  in.kind = device::CalibrationKind::sensors;
  in.fraction = value(0, 1) / 2.0;
  in.done = true;
  in.samples = 12345;
  in.accel_coverage = value(0, 2) / 3.0;
  in.mag_coverage = value(0, 1) / 5.0;
  in.rest_samples = 678;
  in.result_kind = device::CalibrationKind::gyro_bias;
  in.accepted = true;
  in.accel_residual = value(0, 1) / 100.0;
  in.mag_residual = value(0, 2) / 100.0;
  in.result_accel_coverage = value(0, 1) / 7.0;
  in.result_mag_coverage = value(0, 2) / 7.0;
  in.gyro_bias_rad_s = Eigen::Vector3d(value(0, 1) / 1000, -value(0, 2) / 1000, value(1, 1) / 1000);
  in.gyro_bias_std_rad_s = value(0, 1) / 10000.0;
  in.reason = "not still";
  gk_calibration_unit_detail out, other;
  std::memset(&out, 0xAB, sizeof out);
  std::memset(&other, 0x5C, sizeof other);
  unit_detail_to_c(in, out);
  unit_detail_to_c(in, other);
  EXPECT_EQ(out.struct_size, sizeof(gk_calibration_unit_detail));
  EXPECT_EQ(out.side, GK_SIDE_RIGHT);
  EXPECT_EQ(out.segment, GK_SEGMENT_INDEX_DISTAL);
  EXPECT_EQ(out.kind, GK_CALIBRATION_SENSORS);
  EXPECT_EQ(out.progress, static_cast<float>(in.fraction));
  EXPECT_EQ(out.done, 1u);
  EXPECT_EQ(out.samples, 12345u);
  EXPECT_EQ(out.accel_coverage, static_cast<float>(in.accel_coverage));
  EXPECT_EQ(out.mag_coverage, static_cast<float>(in.mag_coverage));
  EXPECT_EQ(out.rest_samples, 678u);
  EXPECT_EQ(out.result_kind, GK_CALIBRATION_GYRO_BIAS);
  EXPECT_EQ(out.accepted, 1u);
  EXPECT_EQ(out.accel_residual, static_cast<float>(in.accel_residual));
  EXPECT_EQ(out.mag_residual, static_cast<float>(in.mag_residual));
  EXPECT_EQ(out.result_accel_coverage, static_cast<float>(in.result_accel_coverage));
  EXPECT_EQ(out.result_mag_coverage, static_cast<float>(in.result_mag_coverage));
  for (int a = 0; a < 3; ++a)
    EXPECT_EQ(out.gyro_bias_rad_s[a], static_cast<float>(in.gyro_bias_rad_s[a])) << a;
  EXPECT_EQ(out.gyro_bias_std_rad_s, static_cast<float>(in.gyro_bias_std_rad_s));
  expect_text(out.reason, other.reason, in.reason);
  // gk_calibration_unit_detail has no padding: every byte is a field, and every one was written.
  EXPECT_EQ(std::memcmp(&out, &other, sizeof out), 0);
  in.reason = text_of(500, 'k');
  unit_detail_to_c(in, out);
  unit_detail_to_c(in, other);
  expect_text(out.reason, other.reason, in.reason);
}

TEST(Convert, CalibrationInfoFieldByField) {
  device::CalibrationInfo in;
  in.side = GK_SIDE_RIGHT;
  in.source = device::CalibrationSource::device_factory;
  in.calibrated_units = 0x0002FFFDu;
  in.pose_source = device::CalibrationSource::session;
  in.has_pose = true;
  in.unsaved = true;
  in.created_utc = "2026-12-24T20:00:00Z";
  in.path = "/home/u/.config/glovekit/calibration/GK-R-1-right.json";
  in.device_copy = true;
  in.message = "GK-R-1-right.json: corrupt\nthe glove's copy: another glove";
  gk_calibration_info out, other;
  std::memset(&out, 0xAB, sizeof out);
  std::memset(&other, 0x5C, sizeof other);
  calibration_info_to_c(in, out);
  calibration_info_to_c(in, other);
  EXPECT_EQ(out.struct_size, sizeof(gk_calibration_info));
  EXPECT_EQ(out.side, GK_SIDE_RIGHT);
  EXPECT_EQ(out.source, GK_CALIBRATION_SOURCE_DEVICE_FACTORY);
  EXPECT_EQ(out.calibrated_units, 0x0002FFFDu);
  EXPECT_EQ(out.pose_source, GK_CALIBRATION_SOURCE_SESSION);
  EXPECT_EQ(out.has_pose, 1u);
  EXPECT_EQ(out.unsaved, 1u);
  expect_text(out.created_utc, other.created_utc, in.created_utc);
  expect_text(out.path, other.path, in.path);
  EXPECT_EQ(out.device_copy, 1u);
  expect_text(out.message, other.message, in.message);
  // gk_calibration_info has no padding: every byte is a field, and every one was written.
  EXPECT_EQ(std::memcmp(&out, &other, sizeof out), 0);
  // Texts past their arrays are cut; false flags are 0.
  in.created_utc = text_of(40, 'T');
  in.path = text_of(2 * GK_PATH_CAPACITY, 'p');
  in.message = text_of(1000, 'm');
  in.has_pose = in.unsaved = in.device_copy = false;
  calibration_info_to_c(in, out);
  calibration_info_to_c(in, other);
  expect_text(out.created_utc, other.created_utc, in.created_utc);
  expect_text(out.path, other.path, in.path);
  expect_text(out.message, other.message, in.message);
  EXPECT_EQ(out.has_pose, 0u);
  EXPECT_EQ(out.unsaved, 0u);
  EXPECT_EQ(out.device_copy, 0u);
}

TEST(Convert, DeviceInfoFieldByField) {
  device::FoundDevice in{"serial:///dev/ttyACM0?baud=921600",
                         "GloveKit glove (right), firmware 1.2.3", "GK-R-000123"};
  gk_device_info out, other;
  std::memset(&out, 0xAB, sizeof out);
  std::memset(&other, 0x5C, sizeof other);
  device_info_to_c(in, out);
  device_info_to_c(in, other);
  EXPECT_EQ(out.struct_size, sizeof(gk_device_info));
  expect_text(out.uri, other.uri, in.uri);
  expect_text(out.name, other.name, in.name);
  expect_text(out.serial, other.serial, in.serial);
  EXPECT_EQ(std::memcmp(&out, &other, sizeof out), 0);
  in.uri = text_of(2 * GK_URI_CAPACITY, 'u');
  in.name = text_of(100, 'n');
  in.serial = text_of(2 * GK_SERIAL_CAPACITY, 's');
  device_info_to_c(in, out);
  device_info_to_c(in, other);
  expect_text(out.uri, other.uri, in.uri);
  expect_text(out.name, other.name, in.name);
  expect_text(out.serial, other.serial, in.serial);
}

}  // namespace
}  // namespace gk::capi
