// SPDX-License-Identifier: Apache-2.0
// capi/convert.cpp: the engine's Frame and HandPose as gk_frame and gk_hand_pose, field by field.
// Every field gets its own value, doubles that are not floats (each must come out as the nearest
// float, static_cast's rounding), and the conversion must write every byte of the C struct
// (converting into two differently poisoned structs gives the same bytes).
#include "capi/convert.hpp"

#include <gtest/gtest.h>

#include <cstddef>
#include <cstring>
#include <string>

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

}  // namespace
}  // namespace gk::capi
