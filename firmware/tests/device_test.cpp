// SPDX-License-Identifier: Apache-2.0
// The device end to end on the host: commands in through the SDK's encoder, everything out
// decoded by the SDK's decoder (sdk/src/protocol), units modelled at register level.
#include <gtest/gtest.h>

#include <algorithm>

#include "fw_test_support.hpp"

extern "C" {
#include "app/mpu9250_regs.h"
}

namespace {

using gk::fw::test::frame_raw;
using gk::fw::test::plain;
using gk::fw::test::Rig;

struct Device : ::testing::Test {
  Device() {
    rig.boot();
    hello = rig.take();
  }
  gk_proto_nack expect_nack(const std::vector<gk_proto_packet> &r) {
    EXPECT_EQ(r.size(), 1u);
    if (r.empty()) return {};
    EXPECT_EQ(r[0].type, GK_PROTO_PKT_NACK);
    return r[0].body.nack;
  }
  void expect_ack(const std::vector<gk_proto_packet> &r, std::uint16_t token, std::uint8_t cmd) {
    ASSERT_EQ(r.size(), 1u);
    ASSERT_EQ(r[0].type, GK_PROTO_PKT_ACK);
    EXPECT_EQ(r[0].body.ack.token, token);
    EXPECT_EQ(r[0].body.ack.command, cmd);
  }
  // Runs the sampler like the QEMU main loop: motion for each due sweep, then poll.
  std::vector<gk_proto_packet> run(std::uint64_t from_us, std::uint64_t to_us,
                                   std::uint64_t step_us = 1000) {
    for (std::uint64_t t = from_us; t <= to_us; t += step_us) {
      if (gk_fw_device_frame_due(&rig.dev, t)) gk_fw_sim_motion(&rig.sim, sweep++, rig.dev.rate_hz);
      gk_fw_device_poll(&rig.dev, t);
    }
    return rig.take();
  }
  Rig rig;
  std::vector<gk_proto_packet> hello;
  std::uint32_t sweep = 0;
};

TEST_F(Device, BootSendsUnsolicitedDeviceInfo) {
  ASSERT_EQ(hello.size(), 1u);
  ASSERT_EQ(hello[0].type, GK_PROTO_PKT_DEVICE_INFO);
  const gk_proto_device_info &d = hello[0].body.device_info;
  EXPECT_EQ(d.token, 0);
  EXPECT_EQ(d.protocol_major, GK_PROTO_VERSION_MAJOR);
  EXPECT_STREQ(d.serial, "GK-HOST-TEST");
  EXPECT_EQ(d.unit_count, 18);
  EXPECT_EQ(d.sample_rate_hz, GK_FW_DEFAULT_RATE_HZ);
  EXPECT_EQ(d.max_sample_rate_hz, GK_FW_MAX_RATE_HZ);
  EXPECT_EQ(d.gyro_range_dps, 2000);
  EXPECT_EQ(d.accel_range_g, 16);
  EXPECT_EQ(d.gyro_scale_ndps_per_lsb, 60975610u);
  EXPECT_EQ(d.accel_scale_ng_per_lsb, 488281u);
  EXPECT_EQ(d.mag_scale_nuT_per_lsb, 150000000u);
  EXPECT_EQ(d.flags, 0);
  EXPECT_EQ(d.units[17].spi_bus, 5);
  EXPECT_EQ(d.units[17].chip_select, 2);
  // Every unit got the divider for 100 Hz.
  EXPECT_EQ(rig.model(0).regs[MPU_SMPLRT_DIV], 9);
  // Protocol 1.2: per unit the fuse-ROM ASA bring-up read (the models' are distinct per unit),
  // no blob stored, so no refusal and no record applied.
  EXPECT_EQ(d.protocol_minor, GK_PROTO_VERSION_MINOR);
  ASSERT_TRUE(gk_proto_device_info_has_unit_state(&d));
  EXPECT_EQ(d.calib_problem.status, 0);
  EXPECT_EQ(d.calib_problem.unit, GK_PROTO_CALIB_PROBLEM_NO_UNIT);
  for (int u = 0; u < 18; ++u) {
    const gk_fw_mpu_model &m = rig.model(u);
    EXPECT_EQ(d.unit_state[u].flags, GK_PROTO_UNIT_STATE_ASA_VALID) << u;
    EXPECT_EQ(d.unit_state[u].calib, GK_PROTO_UNIT_CALIB_NONE) << u;
    for (int a = 0; a < 3; ++a) EXPECT_EQ(d.unit_state[u].mag_asa[a], m.asa[a]) << u << a;
  }
  EXPECT_EQ(d.unit_state[4].mag_asa[0], 171);  // string 1: 170 + 1 (sim_asa)
}

TEST_F(Device, DeviceInfoSaysWhichUnitsHaveNoAsa) {
  // An AK8963 that does not answer at bring-up: its ASA is unknown, not 0 (a factor 0.5).
  rig.model(7).mag_present = 0;
  rig.boot();
  const auto h = rig.take();
  ASSERT_EQ(h.size(), 1u);
  const gk_proto_device_info &d = h[0].body.device_info;
  EXPECT_EQ(d.unit_state[7].flags & GK_PROTO_UNIT_STATE_ASA_VALID, 0);
  EXPECT_EQ(d.unit_state[7].mag_asa[0], 0);
  EXPECT_EQ(d.unit_state[6].flags, GK_PROTO_UNIT_STATE_ASA_VALID);
  EXPECT_EQ(d.unit_state[8].mag_asa[2], rig.model(8).asa[2]);
}

TEST_F(Device, GetInfoRepliesWithToken) {
  const auto r = rig.command(plain(GK_PROTO_PKT_CMD_GET_INFO, 0x1234));
  ASSERT_EQ(r.size(), 1u);
  ASSERT_EQ(r[0].type, GK_PROTO_PKT_DEVICE_INFO);
  EXPECT_EQ(r[0].body.device_info.token, 0x1234);
}

TEST_F(Device, StartStreamsFramesOnScheduleStopEndsThem) {
  expect_ack(rig.command(plain(GK_PROTO_PKT_CMD_START, 5), 10000), 5, GK_PROTO_PKT_CMD_START);
  const auto frames = run(10000, 59999);  // 50 ms at 100 Hz: 5 frames
  ASSERT_EQ(frames.size(), 5u);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    ASSERT_EQ(frames[i].type, GK_PROTO_PKT_RAW_SAMPLES);
    const gk_proto_raw_samples &s = frames[i].body.raw;
    EXPECT_EQ(s.seq, i);
    EXPECT_EQ(s.t_us, 10000 + 10000 * i);
    EXPECT_EQ(s.unit_count, 18);
    EXPECT_EQ(s.flags, 0);
    for (std::uint8_t u = 0; u < 18; ++u) {
      std::int16_t a[3], g[3], b[3];
      gk_fw_sim_motion_counts(u, static_cast<std::uint32_t>(i), 100, a, g, b);
      EXPECT_EQ(s.units[u].status, 0);
      EXPECT_EQ(s.units[u].accel_lsb[2], a[2]);
      EXPECT_EQ(s.units[u].gyro_lsb[2], g[2]);
      EXPECT_EQ(s.units[u].mag_lsb[0], b[0]);
      EXPECT_EQ(s.units[u].mag_lsb[1], b[1]);
    }
  }
  // GET_INFO while streaming says so.
  const auto info = rig.command(plain(GK_PROTO_PKT_CMD_GET_INFO, 6));
  ASSERT_EQ(info.size(), 1u);
  EXPECT_EQ(info[0].body.device_info.flags & GK_PROTO_INFO_STREAMING, GK_PROTO_INFO_STREAMING);
  expect_ack(rig.command(plain(GK_PROTO_PKT_CMD_STOP, 7)), 7, GK_PROTO_PKT_CMD_STOP);
  EXPECT_TRUE(run(60000, 200000).empty());
  // START again: seq continues (it does not restart at START), the decoder sees no gap.
  rig.command(plain(GK_PROTO_PKT_CMD_START, 8), 300000);
  const auto more = run(300000, 300000);
  ASSERT_EQ(more.size(), 1u);
  EXPECT_EQ(more[0].body.raw.seq, 5u);
  EXPECT_EQ(rig.decoder.stats.seq_gaps, 0u);
  EXPECT_EQ(rig.decoder.stats.crc_errors, 0u);
}

TEST_F(Device, StartAndStopAreIdempotent) {
  expect_ack(rig.command(plain(GK_PROTO_PKT_CMD_STOP, 1)), 1, GK_PROTO_PKT_CMD_STOP);
  expect_ack(rig.command(plain(GK_PROTO_PKT_CMD_START, 2)), 2, GK_PROTO_PKT_CMD_START);
  expect_ack(rig.command(plain(GK_PROTO_PKT_CMD_START, 3)), 3, GK_PROTO_PKT_CMD_START);
}

TEST_F(Device, SetRateRulesAndEffect) {
  gk_proto_packet c{};
  c.type = GK_PROTO_PKT_CMD_SET_RATE;
  c.body.set_rate = {11, 0};
  EXPECT_EQ(expect_nack(rig.command(c)).reason, GK_PROTO_NACK_BAD_ARGUMENT);
  c.body.set_rate = {12, GK_FW_MAX_RATE_HZ + 1};
  EXPECT_EQ(expect_nack(rig.command(c)).reason, GK_PROTO_NACK_BAD_ARGUMENT);
  c.body.set_rate = {13, 50};
  expect_ack(rig.command(c), 13, GK_PROTO_PKT_CMD_SET_RATE);
  EXPECT_EQ(rig.model(7).regs[MPU_SMPLRT_DIV], 19);  // 1 kHz / 20 = 50 Hz internal
  rig.command(plain(GK_PROTO_PKT_CMD_START, 14), 0);
  const auto frames = run(0, 99999);
  ASSERT_EQ(frames.size(), 5u);  // 100 ms at 50 Hz
  EXPECT_EQ(frames[1].body.raw.t_us, 20000u);
  c.body.set_rate = {15, 100};
  const gk_proto_nack n = expect_nack(rig.command(c));
  EXPECT_EQ(n.reason, GK_PROTO_NACK_WRONG_STATE);
  EXPECT_EQ(n.token, 15);
  EXPECT_EQ(n.command, GK_PROTO_PKT_CMD_SET_RATE);
  c.body.set_rate = {16, 50};  // the current rate: ACKed even while streaming
  expect_ack(rig.command(c), 16, GK_PROTO_PKT_CMD_SET_RATE);
}

TEST(Divider, InternalRateIsAtLeastTheFrameRate) {
  EXPECT_EQ(gk_fw_divider_for_rate(100), 9);
  EXPECT_EQ(gk_fw_divider_for_rate(200), 4);
  EXPECT_EQ(gk_fw_divider_for_rate(7), 141);  // 7.04 Hz
  EXPECT_EQ(gk_fw_divider_for_rate(1), 255);  // slowest the chip has: 3.9 Hz
  EXPECT_EQ(gk_fw_divider_for_rate(1000), 0);
}

// SET_MODE (compact and raw, bad modes, the state rule): compact_mode_test.cpp.

TEST_F(Device, TimeSyncEchoesHostTimeAndStampsReceive) {
  gk_proto_packet c{};
  c.type = GK_PROTO_PKT_CMD_TIME_SYNC;
  c.body.time_sync = {31, -123456789012345LL};
  rig.reply_delay_us = 15;  // the main loop got to the frame 15 us after its delimiter
  const auto r = rig.command(c, 777777);
  ASSERT_EQ(r.size(), 1u);
  ASSERT_EQ(r[0].type, GK_PROTO_PKT_TIME_SYNC_REPLY);
  EXPECT_EQ(r[0].body.time_sync_reply.token, 31);
  EXPECT_EQ(r[0].body.time_sync_reply.host_t_ns, -123456789012345LL);
  EXPECT_EQ(r[0].body.time_sync_reply.device_rx_t_us, 777777u);
  EXPECT_EQ(r[0].body.time_sync_reply.device_tx_t_us, 777792u);
}

TEST_F(Device, UnknownCommandIsNackedWithItsToken) {
  const auto n = expect_nack(rig.send_bytes(frame_raw({GK_PROTO_VERSION_MAJOR, 0x99, 0x34, 0x12})));
  EXPECT_EQ(n.reason, GK_PROTO_NACK_UNKNOWN_COMMAND);
  EXPECT_EQ(n.token, 0x1234);
  EXPECT_EQ(n.command, 0x99);
}

TEST_F(Device, TruncatedCommandIsMalformedWithItsToken) {
  // SET_RATE with the token but no rate.
  auto n = expect_nack(rig.send_bytes(frame_raw({GK_PROTO_VERSION_MAJOR, 0x83, 0x02, 0x01})));
  EXPECT_EQ(n.reason, GK_PROTO_NACK_MALFORMED);
  EXPECT_EQ(n.token, 0x0102);
  EXPECT_EQ(n.command, 0x83);
  // Too short even for a token: NACKed with token 0.
  n = expect_nack(rig.send_bytes(frame_raw({GK_PROTO_VERSION_MAJOR, 0x81, 0x05})));
  EXPECT_EQ(n.reason, GK_PROTO_NACK_MALFORMED);
  EXPECT_EQ(n.token, 0);
  // A WRITE_CALIB chunk claiming 300 bytes: a field invalid.
  std::vector<std::uint8_t> w = {
      GK_PROTO_VERSION_MAJOR, 0x87, 9, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0x2C, 0x01};
  w.resize(w.size() + 300, 0xAB);
  n = expect_nack(rig.send_bytes(frame_raw(w)));
  EXPECT_EQ(n.reason, GK_PROTO_NACK_MALFORMED);
  EXPECT_EQ(n.token, 9);
}

TEST_F(Device, CorruptedFramesGetNoReplyAndTheNextCommandWorks) {
  auto f = frame_raw({GK_PROTO_VERSION_MAJOR, 0x80, 0x44, 0x00});
  f[3] ^= 0x10;  // CRC now wrong: nothing in it can be trusted
  EXPECT_TRUE(rig.send_bytes(f).empty());
  // Garbage, an over-long run without delimiter, then a good command in the same chunk.
  std::vector<std::uint8_t> junk(2000, 0x5A);
  const auto good = frame_raw({GK_PROTO_VERSION_MAJOR, 0x80, 0x45, 0x00});
  junk.insert(junk.end(), good.begin(), good.end());
  const auto r = rig.send_bytes(junk);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].type, GK_PROTO_PKT_DEVICE_INFO);
  EXPECT_EQ(r[0].body.device_info.token, 0x45);
  EXPECT_EQ(rig.dev.stats.rx_bad_frames, 2u);
}

TEST_F(Device, ForeignVersionStillAnswersGetInfoAndRefusesTheRest) {
  auto r = rig.send_bytes(frame_raw({2, 0x80, 0x51, 0x00}));
  ASSERT_EQ(r.size(), 1u);
  ASSERT_EQ(r[0].type, GK_PROTO_PKT_DEVICE_INFO);  // so a v2 host can say "update the firmware"
  EXPECT_EQ(r[0].body.device_info.token, 0x51);
  EXPECT_EQ(expect_nack(rig.send_bytes(frame_raw({2, 0x81, 0x52, 0x00}))).reason,
            GK_PROTO_NACK_UNSUPPORTED);
  EXPECT_FALSE(rig.dev.streaming);
}

TEST_F(Device, RebootNeedsTheMagic) {
  gk_proto_packet c{};
  c.type = GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER;
  c.body.reboot = {61, 0x12345678u};
  EXPECT_EQ(expect_nack(rig.command(c)).reason, GK_PROTO_NACK_BAD_ARGUMENT);
  EXPECT_FALSE(rig.dev.reboot_requested);
  c.body.reboot = {62, GK_PROTO_BOOTLOADER_MAGIC};
  expect_ack(rig.command(c), 62, GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER);
  EXPECT_TRUE(rig.dev.reboot_requested);
}

TEST_F(Device, CalibrationCueIsKeptAndAcked) {
  gk_proto_packet c{};
  c.type = GK_PROTO_PKT_CMD_CALIB_CUE;
  c.body.calib_cue = {71, GK_PROTO_CUE_N_POSE};
  expect_ack(rig.command(c), 71, GK_PROTO_PKT_CMD_CALIB_CUE);
  EXPECT_EQ(rig.dev.calib_cue, GK_PROTO_CUE_N_POSE);
  c.body.calib_cue = {72, GK_PROTO_CUE_LAST + 1};
  EXPECT_EQ(expect_nack(rig.command(c)).reason, GK_PROTO_NACK_BAD_ARGUMENT);
  EXPECT_EQ(rig.dev.calib_cue, GK_PROTO_CUE_N_POSE);  // a refused cue changes nothing
  // Too short for its cue byte: refused as malformed, like every short command.
  EXPECT_EQ(
      expect_nack(rig.send_bytes(frame_raw({GK_PROTO_VERSION_MAJOR, 0x89, 0x49, 0x00}))).reason,
      GK_PROTO_NACK_MALFORMED);
}

gk_proto_packet write_chunk(std::uint16_t token, std::uint32_t offset, std::uint32_t total,
                            std::uint16_t len, std::uint8_t flags, std::uint8_t seed) {
  gk_proto_packet c{};
  c.type = GK_PROTO_PKT_CMD_WRITE_CALIB;
  c.body.write_calib.token = token;
  c.body.write_calib.offset = offset;
  c.body.write_calib.total_length = total;
  c.body.write_calib.length = len;
  c.body.write_calib.flags = flags;
  for (std::uint16_t i = 0; i < len; ++i) {
    c.body.write_calib.data[i] = static_cast<std::uint8_t>(seed + offset + i);
  }
  return c;
}

TEST_F(Device, CalibrationWriteCommitReadBackSurvivesReboot) {
  expect_ack(rig.command(write_chunk(1, 0, 600, 256, 0, 3)), 1, GK_PROTO_PKT_CMD_WRITE_CALIB);
  expect_ack(rig.command(write_chunk(2, 256, 600, 256, 0, 3)), 2, GK_PROTO_PKT_CMD_WRITE_CALIB);
  expect_ack(rig.command(write_chunk(3, 512, 600, 88, GK_PROTO_CALIB_COMMIT, 3)), 3,
             GK_PROTO_PKT_CMD_WRITE_CALIB);
  rig.boot();  // reboot: the blob comes back from flash
  const auto h = rig.take();
  ASSERT_EQ(h.size(), 1u);
  EXPECT_EQ(h[0].body.device_info.flags & GK_PROTO_INFO_CALIB_STORED, GK_PROTO_INFO_CALIB_STORED);
  gk_proto_packet rd{};
  rd.type = GK_PROTO_PKT_CMD_READ_CALIB;
  std::vector<std::uint8_t> back;
  for (std::uint32_t off = 0; off < 700; off += 256) {
    rd.body.read_calib = {static_cast<std::uint16_t>(40 + off), off, 256};
    const auto r = rig.command(rd);
    ASSERT_EQ(r.size(), 1u);
    ASSERT_EQ(r[0].type, GK_PROTO_PKT_CALIB_DATA);
    EXPECT_EQ(r[0].body.calib_data.total_length, 600u);
    back.insert(back.end(), r[0].body.calib_data.data,
                r[0].body.calib_data.data + r[0].body.calib_data.length);
  }
  ASSERT_EQ(back.size(), 600u);
  for (std::size_t i = 0; i < back.size(); ++i)
    EXPECT_EQ(back[i], static_cast<std::uint8_t>(3 + i));
}

TEST_F(Device, CalibrationBadInputIsRefusedAndOldBlobStays) {
  expect_ack(rig.command(write_chunk(1, 0, 10, 10, GK_PROTO_CALIB_COMMIT, 1)), 1,
             GK_PROTO_PKT_CMD_WRITE_CALIB);
  // Commit with a hole (bytes 256..511 never sent).
  rig.command(write_chunk(2, 0, 700, 256, 0, 2));
  EXPECT_EQ(
      expect_nack(rig.command(write_chunk(3, 512, 700, 188, GK_PROTO_CALIB_COMMIT, 2))).reason,
      GK_PROTO_NACK_BAD_ARGUMENT);
  EXPECT_EQ(expect_nack(rig.command(write_chunk(4, 0, 700, 0, GK_PROTO_CALIB_COMMIT, 2))).reason,
            GK_PROTO_NACK_CALIB_INVALID);
  // Beyond the capacity.
  EXPECT_EQ(expect_nack(rig.command(write_chunk(5, 0, GK_FW_CALIB_CAPACITY + 1, 1, 0, 0))).reason,
            GK_PROTO_NACK_OUT_OF_RANGE);
  gk_proto_packet rd{};
  rd.type = GK_PROTO_PKT_CMD_READ_CALIB;
  rd.body.read_calib = {6, GK_FW_CALIB_CAPACITY, 1};
  EXPECT_EQ(expect_nack(rig.command(rd)).reason, GK_PROTO_NACK_OUT_OF_RANGE);
  rd.body.read_calib = {7, 0, 0};
  EXPECT_EQ(expect_nack(rig.command(rd)).reason, GK_PROTO_NACK_MALFORMED);
  // A flash failure on commit: STORAGE_ERROR, the 10-byte blob is still there.
  rig.flash_state.fail_program = 1;
  EXPECT_EQ(expect_nack(rig.command(write_chunk(8, 0, 5, 5, GK_PROTO_CALIB_COMMIT, 9))).reason,
            GK_PROTO_NACK_STORAGE_ERROR);
  rd.body.read_calib = {9, 0, 256};
  const auto r = rig.command(rd);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].body.calib_data.total_length, 10u);
  EXPECT_EQ(r[0].body.calib_data.data[0], 1);
}

TEST_F(Device, UnitUnpluggedMidStreamOthersKeepStreaming) {
  rig.command(plain(GK_PROTO_PKT_CMD_START, 1), 0);
  run(0, 0);
  rig.model(12).present = 0;
  const auto f = run(10000, 10000);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].body.raw.units[12].status, GK_PROTO_UNIT_MISSING);
  EXPECT_EQ(f[0].body.raw.units[12].accel_lsb[2], 0);
  for (int u = 0; u < 18; ++u) {
    if (u != 12) {
      EXPECT_EQ(f[0].body.raw.units[u].status, 0) << u;
    }
  }
  // Plugged back (power-on state): within about a second it streams again.
  gk_fw_mpu_model_init(&rig.model(12), rig.model(12).asa);
  const auto later = run(20000, 1200000, 10000);
  ASSERT_FALSE(later.empty());
  EXPECT_EQ(later.back().body.raw.units[12].status, 0);
  EXPECT_EQ(later.back().body.raw.units[12].accel_lsb[2], 2048);
}

TEST_F(Device, FullLinkDropsFramesAndFlagsOverrun) {
  rig.command(plain(GK_PROTO_PKT_CMD_START, 1), 0);
  rig.out.space = 100;   // less than one raw frame
  run(0, 20000, 10000);  // frames 0..2 dropped
  EXPECT_EQ(rig.dev.stats.frames_dropped, 3u);
  rig.out.space = 1 << 20;
  const auto f = run(30000, 30000);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].body.raw.seq, 3u);
  EXPECT_EQ(f[0].body.raw.flags, GK_PROTO_SAMPLE_DEVICE_OVERRUN);
  const auto g = run(40000, 40000);
  EXPECT_EQ(g[0].body.raw.flags, 0);
}

TEST_F(Device, FallingBehindRestartsTheScheduleInsteadOfBursting) {
  rig.command(plain(GK_PROTO_PKT_CMD_START, 1), 0);
  run(0, 0);
  // The main loop stalls for 55 ms (a flash erase, say): one frame, not five.
  EXPECT_EQ(gk_fw_device_poll(&rig.dev, 55000), 1);
  EXPECT_EQ(gk_fw_device_poll(&rig.dev, 55001), 0);
  EXPECT_EQ(gk_fw_device_frame_due(&rig.dev, 65000), 1);
}

}  // namespace

namespace {

// Arbitrary bytes from the host (noise on the link, a confused host): the device never hangs
// or crashes, every reply it sends is a valid frame, and a good command afterwards still works.
TEST(DeviceNoise, RandomBytesNeverBreakTheCommandPath) {
  gk::fw::test::Rig rig;
  rig.boot();
  rig.take();
  std::uint32_t x = 12345;
  std::vector<std::uint8_t> noise(200000);
  for (auto &b : noise) {
    x = x * 1664525u + 1013904223u;  // LCG: the same bytes every run
    const std::uint8_t v = static_cast<std::uint8_t>(x >> 24);
    b = v < 16 ? 0 : v;  // frequent delimiters, so many short "frames" reach the parser
  }
  for (std::size_t off = 0; off < noise.size(); off += 997) {
    const std::size_t n = std::min<std::size_t>(997, noise.size() - off);
    gk_fw_device_rx(&rig.dev, noise.data() + off, n, off, off);
  }
  const auto replies = rig.take();
  EXPECT_EQ(rig.decoder.stats.crc_errors, 0u);
  EXPECT_EQ(rig.decoder.stats.framing_errors, 0u);
  for (const auto &p : replies) {
    EXPECT_TRUE(p.type == GK_PROTO_PKT_NACK || p.type == GK_PROTO_PKT_ACK ||
                p.type == GK_PROTO_PKT_DEVICE_INFO || p.type == GK_PROTO_PKT_TIME_SYNC_REPLY ||
                p.type == GK_PROTO_PKT_CALIB_DATA || p.type == GK_PROTO_PKT_RAW_SAMPLES);
  }
  gk_fw_device_rx(&rig.dev, std::vector<std::uint8_t>{0}.data(), 1, 0, 0);  // end any partial frame
  rig.take();
  const auto r = rig.command(gk::fw::test::plain(GK_PROTO_PKT_CMD_GET_INFO, 0x7777));
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].body.device_info.token, 0x7777);
  EXPECT_GT(rig.dev.stats.rx_bad_frames, 1000u);  // the noise was seen and dropped
}

}  // namespace

// A port's own configuration (gk_fw_device_config; the SDK's simulator port sets this one):
// its range of rates, the rate and mode it boots in, no bootloader, a display of the cues, and
// the schedule a port that owns the clock reads (gk_fw_device_next_sweep_us / _next_frame_us).
TEST(DeviceConfig, RatesBootStateBootloaderCuesAndSchedule) {
  Rig rig;
  std::vector<std::pair<std::uint8_t, std::uint64_t>> shown;
  gk_fw_device_config c = gk_fw_device_default_config();
  c.min_rate_hz = 50;
  c.max_rate_hz = 1000;
  c.boot_rate_hz = 50;
  c.boot_mode = GK_PROTO_MODE_COMPACT;
  c.has_bootloader = 0;
  c.show_cue = [](void *ctx, std::uint8_t cue, std::uint64_t now_us) {
    static_cast<std::vector<std::pair<std::uint8_t, std::uint64_t>> *>(ctx)->push_back(
        {cue, now_us});
  };
  c.show_cue_ctx = &shown;
  const gk_fw_identity id{"GK-HOST-TEST", 0x484F5354u, GK_PROTO_SIDE_LEFT};
  const gk_fw_link l = rig.out.link();
  gk_fw_device_init_config(&rig.dev, &id, &l, &rig.bus, &rig.flash, &c);
  const auto hello = rig.take();
  ASSERT_EQ(hello.size(), 1u);
  EXPECT_EQ(hello[0].body.device_info.sample_rate_hz, 50);
  EXPECT_EQ(hello[0].body.device_info.max_sample_rate_hz, 1000);
  EXPECT_EQ(hello[0].body.device_info.mode, GK_PROTO_MODE_COMPACT);
  // Compact at 50 frames/s sweeps at 100 Hz: the units' divider is 100 Hz's.
  EXPECT_EQ(rig.model(0).regs[MPU_SMPLRT_DIV], 9);

  gk_proto_packet rate = plain(GK_PROTO_PKT_CMD_SET_RATE, 1);
  rate.body.set_rate.rate_hz = 20;  // under this port's minimum
  auto r = rig.command(rate);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].body.nack.reason, GK_PROTO_NACK_BAD_ARGUMENT);
  rate.body.set_rate.rate_hz = 1000;
  r = rig.command(rate);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].type, GK_PROTO_PKT_ACK);
  rate.body.set_rate.rate_hz = 50;
  ASSERT_EQ(rig.command(rate).size(), 1u);

  gk_proto_packet reboot = plain(GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER, 2);
  reboot.body.reboot.magic = GK_PROTO_BOOTLOADER_MAGIC;
  r = rig.command(reboot);
  ASSERT_EQ(r.size(), 1u);
  ASSERT_EQ(r[0].type, GK_PROTO_PKT_NACK);
  EXPECT_EQ(r[0].body.nack.reason, GK_PROTO_NACK_UNSUPPORTED);
  EXPECT_EQ(rig.dev.reboot_requested, 0);

  gk_proto_packet cue = plain(GK_PROTO_PKT_CMD_CALIB_CUE, 3);
  cue.body.calib_cue.cue = GK_PROTO_CUE_KEEP_STILL;
  rig.command(cue, 5);
  rig.command(cue, 7);  // the same cue again is shown again (the wearer starts over)
  ASSERT_EQ(shown.size(), 2u);
  EXPECT_EQ(shown[1].first, GK_PROTO_CUE_KEEP_STILL);
  EXPECT_EQ(shown[1].second, 7u);

  EXPECT_EQ(gk_fw_device_next_sweep_us(&rig.dev), UINT64_MAX);  // stopped
  gk_fw_device_start(&rig.dev, 1000);
  EXPECT_TRUE(rig.take().empty());  // no reply: nobody asked
  EXPECT_EQ(rig.dev.streaming, 1);
  EXPECT_EQ(gk_fw_device_next_sweep_us(&rig.dev), 1000u);
  EXPECT_EQ(gk_fw_device_next_frame_us(&rig.dev), 11000u);  // the frame's second sweep
  gk_fw_sim_motion(&rig.sim, 0, 100);
  EXPECT_EQ(gk_fw_device_poll(&rig.dev, 1000), 1);
  EXPECT_TRUE(rig.take().empty());
  EXPECT_EQ(gk_fw_device_next_sweep_us(&rig.dev), 11000u);
  EXPECT_EQ(gk_fw_device_next_frame_us(&rig.dev), 11000u);
  gk_fw_sim_motion(&rig.sim, 1, 100);
  EXPECT_EQ(gk_fw_device_poll(&rig.dev, 11000), 1);
  const auto frames = rig.take();
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].type, GK_PROTO_PKT_COMPACT_SAMPLES);
  EXPECT_EQ(frames[0].body.compact.t_us, 11000u);
}
