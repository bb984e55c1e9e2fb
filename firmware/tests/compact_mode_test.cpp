// SPDX-License-Identifier: Apache-2.0
// Compact mode on the host: SET_MODE compact/raw and its refusals, and COMPACT_SAMPLES frames
// (decoded by the SDK's decoder) whose quaternions follow the register model's true motion. The
// filters are the SDK's QEKF (sdk/src/fusion/qekf.cpp) built by the firmware's CMake project.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "fw_test_support.hpp"

extern "C" {
#include "app/compact.h"
#include "app/mpu9250_regs.h"
}

namespace {

using gk::fw::test::frame_raw;
using gk::fw::test::plain;
using gk::fw::test::Rig;

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

gk_proto_packet set_mode(std::uint16_t token, std::uint8_t mode) {
  gk_proto_packet c{};
  c.type = GK_PROTO_PKT_CMD_SET_MODE;
  c.body.set_mode.token = token;
  c.body.set_mode.mode = mode;
  return c;
}

gk_proto_packet set_rate(std::uint16_t token, std::uint16_t rate_hz) {
  gk_proto_packet c{};
  c.type = GK_PROTO_PKT_CMD_SET_RATE;
  c.body.set_rate.token = token;
  c.body.set_rate.rate_hz = rate_hz;
  return c;
}

// Rotation angle of b^-1 * a for quaternions (w, x, y, z); q and -q are the same rotation. The
// decoded Q14 quaternion is not exactly unit: atan2 of the error quaternion's vector and scalar
// parts is well conditioned where acos of the dot product near 1 is not.
double angle_between_deg(const double a[4], const double b[4]) {
  const double w = b[0] * a[0] + b[1] * a[1] + b[2] * a[2] + b[3] * a[3];
  const double x = b[0] * a[1] - b[1] * a[0] - b[2] * a[3] + b[3] * a[2];
  const double y = b[0] * a[2] + b[1] * a[3] - b[2] * a[0] - b[3] * a[1];
  const double z = b[0] * a[3] - b[1] * a[2] + b[2] * a[1] - b[3] * a[0];
  return 2.0 * std::atan2(std::sqrt(x * x + y * y + z * z), std::abs(w)) * kRadToDeg;
}

struct CompactMode : ::testing::Test {
  CompactMode() {
    rig.boot();
    rig.take();  // the boot hello
  }
  void expect_ack(const std::vector<gk_proto_packet> &r, std::uint16_t token, std::uint8_t cmd) {
    ASSERT_EQ(r.size(), 1u);
    ASSERT_EQ(r[0].type, GK_PROTO_PKT_ACK);
    EXPECT_EQ(r[0].body.ack.token, token);
    EXPECT_EQ(r[0].body.ack.command, cmd);
  }
  gk_proto_nack expect_nack(const std::vector<gk_proto_packet> &r, std::uint16_t token) {
    EXPECT_EQ(r.size(), 1u);
    if (r.empty() || r[0].type != GK_PROTO_PKT_NACK) {
      ADD_FAILURE() << "no NACK";
      return {};
    }
    EXPECT_EQ(r[0].body.nack.token, token);
    EXPECT_EQ(r[0].body.nack.command, GK_PROTO_PKT_CMD_SET_MODE);
    return r[0].body.nack;
  }
  // The QEMU main loop: the model's motion for each due sweep (its clock is the sweep count at
  // the sweep rate), then poll. Sweep k of the stream started at t0 happens at t0 + k / rate.
  std::vector<gk_proto_packet> run(std::uint64_t from_us, std::uint64_t to_us) {
    for (std::uint64_t t = from_us; t <= to_us; t += 1000) {
      if (gk_fw_device_frame_due(&rig.dev, t)) {
        gk_fw_sim_motion(&rig.sim, sweep++, gk_fw_device_sweep_rate_hz(&rig.dev));
      }
      gk_fw_device_poll(&rig.dev, t);
    }
    return rig.take();
  }
  Rig rig;
  std::uint32_t sweep = 0;
};

TEST(CompactSweepRate, SmallestMultipleOfTheFrameRateAtLeast100Hz) {
  EXPECT_EQ(gk_fw_compact_sweep_rate_hz(50), 100);  // the paper's rate: two sweeps per frame
  EXPECT_EQ(gk_fw_compact_sweep_rate_hz(100), 100);
  EXPECT_EQ(gk_fw_compact_sweep_rate_hz(200), 200);
  EXPECT_EQ(gk_fw_compact_sweep_rate_hz(30), 120);
  EXPECT_EQ(gk_fw_compact_sweep_rate_hz(7), 105);
  EXPECT_EQ(gk_fw_compact_sweep_rate_hz(1), 100);
}

TEST_F(CompactMode, SetModeCompactIsAckedReportedAndSetsTheSweepRate) {
  expect_ack(rig.command(set_rate(1, 50)), 1, GK_PROTO_PKT_CMD_SET_RATE);
  EXPECT_EQ(rig.model(0).regs[MPU_SMPLRT_DIV], 19);  // raw at 50 Hz: 1 kHz / 20
  expect_ack(rig.command(set_mode(2, GK_PROTO_MODE_COMPACT)), 2, GK_PROTO_PKT_CMD_SET_MODE);
  EXPECT_EQ(gk_fw_device_sweep_rate_hz(&rig.dev), 100);
  // The units now sample for the 100 Hz sweep, not the 50 Hz frames.
  EXPECT_EQ(rig.model(0).regs[MPU_SMPLRT_DIV], 9);
  EXPECT_EQ(rig.model(17).regs[MPU_SMPLRT_DIV], 9);
  const auto info = rig.command(plain(GK_PROTO_PKT_CMD_GET_INFO, 3));
  ASSERT_EQ(info.size(), 1u);
  EXPECT_EQ(info[0].body.device_info.mode, GK_PROTO_MODE_COMPACT);
  EXPECT_EQ(info[0].body.device_info.sample_rate_hz, 50);  // the frame rate
  // Repeating it is harmless (idempotent), and raw comes back the same way.
  expect_ack(rig.command(set_mode(4, GK_PROTO_MODE_COMPACT)), 4, GK_PROTO_PKT_CMD_SET_MODE);
  expect_ack(rig.command(set_mode(5, GK_PROTO_MODE_RAW)), 5, GK_PROTO_PKT_CMD_SET_MODE);
  EXPECT_EQ(gk_fw_device_sweep_rate_hz(&rig.dev), 50);
  EXPECT_EQ(rig.model(0).regs[MPU_SMPLRT_DIV], 19);
  const auto raw_info = rig.command(plain(GK_PROTO_PKT_CMD_GET_INFO, 6));
  ASSERT_EQ(raw_info.size(), 1u);
  EXPECT_EQ(raw_info[0].body.device_info.mode, GK_PROTO_MODE_RAW);
}

TEST_F(CompactMode, BadSetModeIsRefusedWithItsReason) {
  // A mode that does not exist: BAD_ARGUMENT, stopped or streaming.
  EXPECT_EQ(expect_nack(rig.command(set_mode(10, 2)), 10).reason, GK_PROTO_NACK_BAD_ARGUMENT);
  EXPECT_EQ(expect_nack(rig.command(set_mode(11, 0xFF)), 11).reason, GK_PROTO_NACK_BAD_ARGUMENT);
  // Too short to hold the mode byte: MALFORMED, with the token.
  const auto short_cmd =
      rig.send_bytes(frame_raw({GK_PROTO_VERSION_MAJOR, GK_PROTO_PKT_CMD_SET_MODE, 12, 0}));
  EXPECT_EQ(expect_nack(short_cmd, 12).reason, GK_PROTO_NACK_MALFORMED);
  // A change while streaming would make the stream ambiguous: WRONG_STATE; the current mode
  // is still ACKed (a retry after a lost ACK).
  expect_ack(rig.command(plain(GK_PROTO_PKT_CMD_START, 13)), 13, GK_PROTO_PKT_CMD_START);
  EXPECT_EQ(expect_nack(rig.command(set_mode(14, GK_PROTO_MODE_COMPACT)), 14).reason,
            GK_PROTO_NACK_WRONG_STATE);
  EXPECT_EQ(expect_nack(rig.command(set_mode(15, 9)), 15).reason, GK_PROTO_NACK_BAD_ARGUMENT);
  expect_ack(rig.command(set_mode(16, GK_PROTO_MODE_RAW)), 16, GK_PROTO_PKT_CMD_SET_MODE);
  EXPECT_EQ(rig.dev.mode, GK_PROTO_MODE_RAW);
  EXPECT_EQ(rig.dev.stats.nacks, 5u);
}

TEST_F(CompactMode, FramesAt50HzFollowTheTrueOrientation) {
  expect_ack(rig.command(set_rate(1, 50)), 1, GK_PROTO_PKT_CMD_SET_RATE);
  expect_ack(rig.command(set_mode(2, GK_PROTO_MODE_COMPACT)), 2, GK_PROTO_PKT_CMD_SET_MODE);
  const std::uint64_t t0 = 100000;
  expect_ack(rig.command(plain(GK_PROTO_PKT_CMD_START, 3), t0), 3, GK_PROTO_PKT_CMD_START);
  // 4 s: 400 sweeps, 200 frames; unit 17 (90 deg/s) turns a whole circle, unit 0 20 degrees.
  const auto frames = run(t0, t0 + 4000000 - 1);
  ASSERT_EQ(frames.size(), 200u);
  double worst_deg = 0.0;
  for (std::size_t j = 0; j < frames.size(); ++j) {
    ASSERT_EQ(frames[j].type, GK_PROTO_PKT_COMPACT_SAMPLES);
    const gk_proto_compact_samples &s = frames[j].body.compact;
    EXPECT_EQ(s.seq, j);
    // A frame after every second sweep, stamped with the start of its last sweep (sweep 2j+1).
    EXPECT_EQ(s.t_us, t0 + 10000 + 20000 * j);
    EXPECT_EQ(s.flags, 0);
    ASSERT_EQ(s.unit_count, 18);
    const auto k = static_cast<std::uint32_t>((s.t_us - t0) / 10000);
    for (std::uint8_t u = 0; u < 18; ++u) {
      // Valid from the first frame (sweep 0 initialises from accelerometer and field), a new
      // field at every sweep, nothing saturated; no calibration blob is stored, so every unit
      // runs on the datasheet scales and says so.
      EXPECT_EQ(s.units[u].status, GK_PROTO_UNIT_UNCALIBRATED)
          << "frame " << j << " unit " << int(u);
      double q[4];
      double truth[4];
      for (int i = 0; i < 4; ++i) q[i] = gk_proto_q14_to_double(s.units[u].q_nav_from_imu_q14[i]);
      gk_fw_sim_motion_truth(u, k, 100, truth);
      const double err = angle_between_deg(q, truth);
      worst_deg = std::max(worst_deg, err);
      // Bound 0.5 deg, what the inputs allow: the gyro counts are exact (82 (u + 1) counts =
      // (u + 1) * 5 deg/s), the accelerometer reads exactly 1 g up, so the error is heading
      // from the field's rounding to 0.15 uT counts on its 20 uT horizontal part (up to
      // 0.075 / 20 rad = 0.2 deg per sample, averaged by the filter), Q14 (0.01 deg) and
      // float integration of up to 360 deg (1e-7 per step).
      ASSERT_LT(err, 0.5) << "frame " << j << " unit " << int(u);
    }
  }
  RecordProperty("worst_error_mdeg", static_cast<int>(worst_deg * 1000.0));
  EXPECT_EQ(rig.decoder.stats.crc_errors, 0u);
  EXPECT_EQ(rig.decoder.stats.seq_gaps, 0u);
  EXPECT_EQ(rig.dev.stats.frames_sent, 200u);
}

TEST_F(CompactMode, SwitchingBackToRawStreamsRawFramesAndSeqContinues) {
  expect_ack(rig.command(set_mode(1, GK_PROTO_MODE_COMPACT)), 1, GK_PROTO_PKT_CMD_SET_MODE);
  expect_ack(rig.command(plain(GK_PROTO_PKT_CMD_START, 2), 0), 2, GK_PROTO_PKT_CMD_START);
  const auto compact = run(0, 49999);  // 100 Hz frames, one sweep each: 5 frames
  ASSERT_EQ(compact.size(), 5u);
  for (const auto &p : compact) EXPECT_EQ(p.type, GK_PROTO_PKT_COMPACT_SAMPLES);
  expect_ack(rig.command(plain(GK_PROTO_PKT_CMD_STOP, 3)), 3, GK_PROTO_PKT_CMD_STOP);
  expect_ack(rig.command(set_mode(4, GK_PROTO_MODE_RAW)), 4, GK_PROTO_PKT_CMD_SET_MODE);
  expect_ack(rig.command(plain(GK_PROTO_PKT_CMD_START, 5), 100000), 5, GK_PROTO_PKT_CMD_START);
  const auto raw = run(100000, 129999);
  ASSERT_EQ(raw.size(), 3u);
  for (std::size_t i = 0; i < raw.size(); ++i) {
    ASSERT_EQ(raw[i].type, GK_PROTO_PKT_RAW_SAMPLES);
    EXPECT_EQ(raw[i].body.raw.seq, 5 + i);  // one counter for raw and compact frames
    EXPECT_EQ(raw[i].body.raw.t_us, 100000 + 10000 * i);
  }
  expect_ack(rig.command(plain(GK_PROTO_PKT_CMD_STOP, 6)), 6, GK_PROTO_PKT_CMD_STOP);
  // And compact again: the filters start over at START, valid from the first frame.
  expect_ack(rig.command(set_mode(7, GK_PROTO_MODE_COMPACT)), 7, GK_PROTO_PKT_CMD_SET_MODE);
  expect_ack(rig.command(plain(GK_PROTO_PKT_CMD_START, 8), 200000), 8, GK_PROTO_PKT_CMD_START);
  const auto again = run(200000, 200000);
  ASSERT_EQ(again.size(), 1u);
  ASSERT_EQ(again[0].type, GK_PROTO_PKT_COMPACT_SAMPLES);
  EXPECT_EQ(again[0].body.compact.seq, 8u);
  EXPECT_EQ(again[0].body.compact.units[3].status, GK_PROTO_UNIT_UNCALIBRATED);
  EXPECT_EQ(rig.decoder.stats.seq_gaps, 0u);
}

TEST_F(CompactMode, MissingUnitIsInvalidAndRecoversWhenItAnswers) {
  expect_ack(rig.command(set_mode(1, GK_PROTO_MODE_COMPACT)), 1, GK_PROTO_PKT_CMD_SET_MODE);
  expect_ack(rig.command(plain(GK_PROTO_PKT_CMD_START, 2), 0), 2, GK_PROTO_PKT_CMD_START);
  rig.model(4).present = 0;  // unplugged, MISO pulled down
  const auto lost = run(0, 9999);
  ASSERT_EQ(lost.size(), 1u);
  const gk_proto_compact_samples &s = lost[0].body.compact;
  EXPECT_EQ(s.units[4].status & (GK_PROTO_UNIT_MISSING | GK_PROTO_UNIT_ORIENTATION_INVALID),
            GK_PROTO_UNIT_MISSING | GK_PROTO_UNIT_ORIENTATION_INVALID);
  EXPECT_EQ(s.units[5].status, GK_PROTO_UNIT_UNCALIBRATED);
  // Plugged in again: probed within a second (the retry runs at the sweep rate), brought up,
  // and its filter starts over from the field and gravity, so it points right at once.
  rig.model(4).present = 1;
  const auto back = run(10000, 1200000);
  ASSERT_FALSE(back.empty());
  const gk_proto_compact_samples &last = back.back().body.compact;
  EXPECT_EQ(last.units[4].status, GK_PROTO_UNIT_UNCALIBRATED);
  double q[4];
  double truth[4];
  for (int i = 0; i < 4; ++i) q[i] = gk_proto_q14_to_double(last.units[4].q_nav_from_imu_q14[i]);
  gk_fw_sim_motion_truth(4, static_cast<std::uint32_t>(last.t_us / 10000), 100, truth);
  EXPECT_LT(angle_between_deg(q, truth), 0.5);
}

// The wrapper alone: status accumulation over the sweeps of a frame.
TEST(CompactFilter, FrameStatusAccumulatesOverItsSweeps) {
  static gk_fw_compact c;  // 18 KiB: off the stack, as in the device state
  gk_fw_mpu_config config = gk_fw_mpu_default_config();
  gk_fw_compact_init(&c, &config);
  const std::uint8_t asa[3] = {128, 128, 128};
  gk_proto_raw_unit still{};
  still.accel_lsb[2] = 2048;  // 1 g up at +-16 g
  still.mag_lsb[0] = 133;     // 20 uT north (x_mag = y_imu), 40 uT down (z_mag = -z_imu)
  still.mag_lsb[2] = 267;
  gk_proto_raw_unit stale = still;
  stale.status = GK_PROTO_UNIT_MAG_NOT_READY;
  gk_proto_raw_unit saturated = still;
  saturated.accel_lsb[0] = 32767;
  saturated.status = GK_PROTO_UNIT_ACCEL_SATURATED;

  // Sweep 1 repeats the field, sweep 2 has a new one: the frame had a new field.
  gk_fw_compact_update_unit(&c, 0, &stale, asa, 0.01f);
  gk_fw_compact_update_unit(&c, 0, &still, asa, 0.01f);
  // No new field in either sweep: MAG_NOT_READY.
  gk_fw_compact_update_unit(&c, 1, &stale, asa, 0.01f);
  gk_fw_compact_update_unit(&c, 1, &stale, asa, 0.01f);
  // Saturated in one sweep of the frame: reported.
  gk_fw_compact_update_unit(&c, 2, &still, asa, 0.01f);
  gk_fw_compact_update_unit(&c, 2, &saturated, asa, 0.01f);
  gk_proto_compact_samples frame{};
  gk_fw_compact_frame(&c, &frame);
  // No calibration given: every unit UNCALIBRATED besides its own bits.
  constexpr std::uint8_t kUncal = GK_PROTO_UNIT_UNCALIBRATED;
  EXPECT_EQ(frame.unit_count, 18);
  EXPECT_EQ(frame.units[0].status, kUncal);
  EXPECT_EQ(frame.units[1].status, GK_PROTO_UNIT_MAG_NOT_READY | kUncal);
  EXPECT_EQ(frame.units[2].status, GK_PROTO_UNIT_ACCEL_SATURATED | kUncal);
  // Never updated: not initialised, the identity with ORIENTATION_INVALID.
  EXPECT_EQ(frame.units[3].status, GK_PROTO_UNIT_ORIENTATION_INVALID | kUncal);
  EXPECT_EQ(frame.units[3].q_nav_from_imu_q14[0], GK_PROTO_Q14_ONE);
  // At rest, level, y to magnetic north: the identity (ENU).
  float q[4];
  ASSERT_EQ(gk_fw_compact_quaternion(&c, 0, q), 1);
  EXPECT_NEAR(std::abs(q[0]), 1.0f, 1e-4f);
  // The next frame starts afresh.
  gk_fw_compact_update_unit(&c, 2, &still, asa, 0.01f);
  gk_fw_compact_frame(&c, &frame);
  EXPECT_EQ(frame.units[2].status, kUncal);
  // Reset: every filter uninitialised again.
  gk_fw_compact_reset(&c);
  gk_fw_compact_frame(&c, &frame);
  EXPECT_EQ(frame.units[0].status, GK_PROTO_UNIT_ORIENTATION_INVALID | kUncal);
}

// The float Q14 rounding of the compact frames gives the protocol's double rounding's bytes:
// at and next to every tie (n + 0.5, where float's own addition of 0.5 would round), at the
// saturation limits, for NaN and infinities, and for a million random components.
TEST(CompactFilter, FloatQ14IsTheProtocolsRounding) {
  const auto same = [](float v) {
    return gk_fw_compact_q14(v) == gk_proto_q14_from_double(static_cast<double>(v));
  };
  int checked = 0;
  for (int n = -32770; n <= 32770; ++n) {
    for (const float base : {static_cast<float>(n), static_cast<float>(n) + 0.5f}) {
      float lo = base / 16384.0f;
      float hi = lo;
      for (int k = 0; k < 3; ++k) {
        ASSERT_TRUE(same(lo) && same(hi)) << lo << " " << hi;
        lo = std::nextafter(lo, -4.0f);
        hi = std::nextafter(hi, 4.0f);
        checked += 2;
      }
    }
  }
  const float special[] = {0.0f,
                           -0.0f,
                           0.5f / 16384.0f - 1e-12f,
                           std::nanf(""),
                           std::numeric_limits<float>::infinity(),
                           -std::numeric_limits<float>::infinity(),
                           1e-40f,
                           -1e-40f,
                           3.0f,
                           -3.0f};
  for (const float v : special) EXPECT_TRUE(same(v)) << v;
  std::uint32_t x = 12345;
  for (int i = 0; i < 1000000; ++i) {
    x = x * 1664525u + 1013904223u;
    const float v = static_cast<float>(x >> 8) / static_cast<float>(1u << 23) - 1.0f;  // [-1, 1)
    ASSERT_TRUE(same(v)) << v;
  }
  EXPECT_GT(checked, 700000);
}

}  // namespace
