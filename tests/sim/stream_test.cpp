// SPDX-License-Identifier: Apache-2.0
// Tests of the simulated glove on the wire: the bytes decode with the protocol decoder into the
// frames the simulator computed (hello first, sequence +1, timestamps at the rate), commands are
// answered with ACK/NACK and replies, pacing off streams as fast as read, close() unblocks,
// URIs parse with clear errors, and the per-frame path does not allocate.
#include "sim/sim_stream.hpp"

#include "sim/factory_calibration.hpp"
#include "store/calibration_blob.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <thread>
#include <vector>

#include "support/alloc_counter.hpp"

namespace gk::sim {
namespace {

using namespace std::chrono_literals;
using skeleton::Side;
using transport::IoStatus;

// Reads from a stream and decodes packets until @p want packets arrived or reads time out.
struct Reader {
  explicit Reader(transport::ByteStream &s) : stream(s) { gk_proto_decoder_init(&decoder); }
  std::vector<gk_proto_packet> read_packets(std::size_t want,
                                            std::chrono::nanoseconds timeout = 0ns,
                                            int max_reads = 100000) {
    std::vector<gk_proto_packet> out;
    std::uint8_t buf[300];  // smaller than a frame: packets span reads
    for (int i = 0; i < max_reads && out.size() < want; ++i) {
      const transport::IoResult r = stream.read(buf, timeout);
      if (r.status == IoStatus::Timeout) {
        ++timeouts;
        if (timeout > 0ns) break;
        continue;
      }
      if (r.status != IoStatus::Ok) break;
      const std::uint8_t *p = buf;
      std::size_t n = r.bytes;
      gk_proto_packet pkt;
      while (gk_proto_decoder_next(&decoder, &p, &n, &pkt)) out.push_back(pkt);
    }
    return out;
  }
  transport::ByteStream &stream;
  gk_proto_decoder decoder;
  int timeouts = 0;
};

SimConfig fast_config() {
  SimConfig c;
  c.realtime = false;
  c.motion_duration_s = 60.0;
  return c;
}

void send(SimStream &s, const gk_proto_packet &p) {
  std::uint8_t bytes[GK_PROTO_MAX_FRAME_BYTES];
  std::size_t n = 0;
  ASSERT_EQ(gk_proto_encode(bytes, sizeof bytes, &n, &p), GK_PROTO_OK);
  ASSERT_EQ(s.write(std::span<const std::uint8_t>(bytes, n)).status, IoStatus::Ok);
}
gk_proto_packet plain(gk_proto_packet_type type, std::uint16_t token) {
  gk_proto_packet p{};
  p.type = type;
  p.body.cmd.token = token;
  return p;
}

TEST(SimStream, SendsTheHelloOnOpenAndWaitsForStart) {
  SimConfig c = fast_config();
  c.autostart = false;
  SimStream s(c, Side::Right);
  Reader r(s);
  const auto packets = r.read_packets(2, 1ms);
  ASSERT_EQ(packets.size(), 1u);
  ASSERT_EQ(packets[0].type, GK_PROTO_PKT_DEVICE_INFO);
  const gk_proto_device_info &info = packets[0].body.device_info;
  EXPECT_EQ(info.token, 0);
  EXPECT_STREQ(info.serial, "SIM-R-0001");
  EXPECT_EQ(info.side, GK_PROTO_SIDE_RIGHT);
  EXPECT_EQ(info.unit_count, 18);
  EXPECT_EQ(info.sample_rate_hz, 100);
  EXPECT_EQ(info.max_sample_rate_hz, 1000);
  EXPECT_EQ(info.gyro_range_dps, 2000);
  EXPECT_EQ(info.accel_range_g, 16);
  EXPECT_EQ(info.mag_range_uT, 4912);
  EXPECT_EQ(info.gyro_scale_ndps_per_lsb, 60975610u);
  EXPECT_EQ(info.accel_scale_ng_per_lsb, 488281u);
  EXPECT_EQ(info.mag_scale_nuT_per_lsb, 150000000u);
  EXPECT_EQ(info.flags & GK_PROTO_INFO_STREAMING, 0);
  for (int u = 0; u < 18; ++u) EXPECT_EQ(info.units[u].segment, u);
  EXPECT_EQ(s.frames_sent(), 0u);  // nothing streams before CMD_START
  EXPECT_EQ(s.describe(), "sim://?side=right&seed=1&motion=default&rate=100");
}

TEST(SimStream, BytesDecodeIntoTheSimulatedFrames) {
  SimConfig c = fast_config();
  c.rate_hz = 250;
  SimStream s(c, Side::Left);
  GloveSim reference(c, Side::Left);  // the same simulation, computed without the wire
  auto expected = std::make_unique<SideFrame>();
  Reader r(s);
  const auto packets = r.read_packets(401);
  ASSERT_EQ(packets.size(), 401u);
  EXPECT_EQ(packets[0].type, GK_PROTO_PKT_DEVICE_INFO);
  EXPECT_STREQ(packets[0].body.device_info.serial, "SIM-L-0001");
  std::uint64_t t0 = 0;
  for (std::size_t k = 1; k < packets.size(); ++k) {
    ASSERT_EQ(packets[k].type, GK_PROTO_PKT_RAW_SAMPLES);
    const gk_proto_raw_samples &raw = packets[k].body.raw;
    reference.next_frame(*expected);
    EXPECT_EQ(raw.seq, k - 1);
    if (k == 1) t0 = raw.t_us;
    EXPECT_EQ(raw.t_us - t0, (k - 1) * 4000) << k;  // 250 Hz on the device clock
    EXPECT_EQ(raw.t_us, expected->raw.t_us);
    ASSERT_EQ(raw.unit_count, 18);
    for (int u = 0; u < 18; ++u) {
      EXPECT_EQ(std::memcmp(raw.units[u].accel_lsb, expected->raw.units[u].accel_lsb, 6), 0);
      EXPECT_EQ(std::memcmp(raw.units[u].gyro_lsb, expected->raw.units[u].gyro_lsb, 6), 0);
      EXPECT_EQ(std::memcmp(raw.units[u].mag_lsb, expected->raw.units[u].mag_lsb, 6), 0);
      EXPECT_EQ(raw.units[u].status, expected->raw.units[u].status);
    }
  }
  EXPECT_EQ(r.decoder.stats.crc_errors, 0u);
  EXPECT_EQ(r.decoder.stats.seq_gaps, 0u);
  EXPECT_EQ(r.decoder.stats.bytes_skipped, 0u);
}

TEST(SimStream, WithoutPacingFramesComeAsFastAsTheyAreRead) {
  // 1000 frames at 50 Hz are 20 s of device time; with pacing off no read ever times out, even
  // with a zero timeout.
  SimConfig c = fast_config();
  c.rate_hz = 50;
  SimStream s(c, Side::Right);
  Reader r(s);
  const auto packets = r.read_packets(1001, 0ns, 1001 * 4);
  EXPECT_EQ(packets.size(), 1001u);
  EXPECT_EQ(r.timeouts, 0);
  EXPECT_EQ(s.frames_sent(), 1000u);
  EXPECT_EQ(packets.back().body.raw.t_us - packets[1].body.raw.t_us, 999u * 20000u);
}

TEST(SimStream, WithPacingFramesFollowTheDeviceClock) {
  // Paced: the 6th frame is due 5 periods after the first, so reading it takes at least that
  // long (a lower bound, which a slow machine cannot break), and zero-timeout reads time out.
  // The clock starts before the stream opens: frames are due relative to the open, so the bound
  // holds however long the machine takes between the open and the first read.
  const auto start = std::chrono::steady_clock::now();
  SimConfig c;
  c.rate_hz = 50;
  SimStream s(c, Side::Right);
  Reader r(s);
  const auto packets = r.read_packets(7, 1s);
  const auto elapsed = std::chrono::steady_clock::now() - start;
  ASSERT_EQ(packets.size(), 7u);
  EXPECT_GE(elapsed, 5 * 20ms * (1.0 - 1e-4));
  Reader r0(s);
  r0.read_packets(1, 0ns, 1);
  EXPECT_EQ(r0.timeouts, 1);
}

TEST(SimStream, AnswersCommands) {
  SimConfig c = fast_config();
  c.autostart = false;
  SimStream s(c, Side::Right);
  Reader r(s);
  ASSERT_EQ(r.read_packets(1, 1ms).size(), 1u);  // hello

  send(s, plain(GK_PROTO_PKT_CMD_GET_INFO, 7));
  auto p = r.read_packets(1, 1ms);
  ASSERT_EQ(p.size(), 1u);
  ASSERT_EQ(p[0].type, GK_PROTO_PKT_DEVICE_INFO);
  EXPECT_EQ(p[0].body.device_info.token, 7);

  gk_proto_packet rate{};
  rate.type = GK_PROTO_PKT_CMD_SET_RATE;
  rate.body.set_rate.token = 8;
  rate.body.set_rate.rate_hz = 20;  // below what the glove does
  send(s, rate);
  rate.body.set_rate.token = 9;
  rate.body.set_rate.rate_hz = 500;
  send(s, rate);
  send(s, plain(GK_PROTO_PKT_CMD_START, 10));
  p = r.read_packets(4);
  ASSERT_EQ(p.size(), 4u);
  ASSERT_EQ(p[0].type, GK_PROTO_PKT_NACK);
  EXPECT_EQ(p[0].body.nack.token, 8);
  EXPECT_EQ(p[0].body.nack.command, GK_PROTO_PKT_CMD_SET_RATE);
  EXPECT_EQ(p[0].body.nack.reason, GK_PROTO_NACK_BAD_ARGUMENT);
  ASSERT_EQ(p[1].type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(p[1].body.ack.token, 9);
  ASSERT_EQ(p[2].type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(p[2].body.ack.token, 10);
  EXPECT_EQ(p[2].body.ack.command, GK_PROTO_PKT_CMD_START);
  ASSERT_EQ(p[3].type, GK_PROTO_PKT_RAW_SAMPLES);
  const auto frames = r.read_packets(2);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[1].body.raw.t_us - frames[0].body.raw.t_us, 2000u);  // 500 Hz

  rate.body.set_rate.token = 11;  // another rate: not while streaming
  rate.body.set_rate.rate_hz = 250;
  send(s, rate);
  p = r.read_packets(1);
  ASSERT_EQ(p[0].type, GK_PROTO_PKT_NACK);
  EXPECT_EQ(p[0].body.nack.reason, GK_PROTO_NACK_WRONG_STATE);

  gk_proto_packet sync{};
  sync.type = GK_PROTO_PKT_CMD_TIME_SYNC;
  sync.body.time_sync.token = 12;
  sync.body.time_sync.host_t_ns = 123456789012345;
  send(s, sync);
  p = r.read_packets(1);
  ASSERT_EQ(p[0].type, GK_PROTO_PKT_TIME_SYNC_REPLY);
  EXPECT_EQ(p[0].body.time_sync_reply.token, 12);
  EXPECT_EQ(p[0].body.time_sync_reply.host_t_ns, 123456789012345);
  EXPECT_GE(p[0].body.time_sync_reply.device_tx_t_us, p[0].body.time_sync_reply.device_rx_t_us);
  EXPECT_GT(p[0].body.time_sync_reply.device_rx_t_us, frames[1].body.raw.t_us);

  // The firmware's rules (firmware/app/device.c): the current rate and the current mode are
  // ACKed even while streaming; a change of mode only while stopped.
  rate.body.set_rate.token = 20;
  rate.body.set_rate.rate_hz = 500;
  send(s, rate);
  gk_proto_packet mode{};
  mode.type = GK_PROTO_PKT_CMD_SET_MODE;
  mode.body.set_mode.token = 13;
  mode.body.set_mode.mode = GK_PROTO_MODE_COMPACT;
  send(s, mode);
  p = r.read_packets(2);
  ASSERT_EQ(p.size(), 2u);
  ASSERT_EQ(p[0].type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(p[0].body.ack.token, 20);
  ASSERT_EQ(p[1].type, GK_PROTO_PKT_NACK);
  EXPECT_EQ(p[1].body.nack.token, 13);
  EXPECT_EQ(p[1].body.nack.reason, GK_PROTO_NACK_WRONG_STATE);
  send(s, plain(GK_PROTO_PKT_CMD_STOP, 21));
  p = r.read_packets(1);
  ASSERT_EQ(p[0].type, GK_PROTO_PKT_ACK);
  mode.body.set_mode.token = 22;
  send(s, mode);
  send(s, plain(GK_PROTO_PKT_CMD_START, 23));
  p = r.read_packets(3);
  ASSERT_EQ(p.size(), 3u);
  ASSERT_EQ(p[0].type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(p[0].body.ack.token, 22);
  ASSERT_EQ(p[1].type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(p[1].body.ack.token, 23);
  // Compact frames carry the firmware's on-device filter output (app/compact.cpp).
  ASSERT_EQ(p[2].type, GK_PROTO_PKT_COMPACT_SAMPLES);
  EXPECT_GT(p[2].body.compact.seq, frames[1].body.raw.seq);
  const std::int16_t *q = p[2].body.compact.units[2].q_nav_from_imu_q14;
  const double norm = std::sqrt(double(q[0]) * q[0] + double(q[1]) * q[1] + double(q[2]) * q[2] +
                                double(q[3]) * q[3]) /
                      GK_PROTO_Q14_ONE;
  EXPECT_NEAR(norm, 1.0, 1e-3);

  send(s, plain(GK_PROTO_PKT_CMD_STOP, 14));
  p = r.read_packets(1);
  ASSERT_EQ(p[0].type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(p[0].body.ack.token, 14);
  EXPECT_EQ(r.read_packets(1, 1ms).size(), 0u);  // stopped: nothing more

  gk_proto_packet reboot{};
  reboot.type = GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER;
  reboot.body.reboot.token = 15;
  reboot.body.reboot.magic = 0x12345678;
  send(s, reboot);
  reboot.body.reboot.token = 16;
  reboot.body.reboot.magic = GK_PROTO_BOOTLOADER_MAGIC;
  send(s, reboot);
  p = r.read_packets(2, 1ms);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].body.nack.reason, GK_PROTO_NACK_BAD_ARGUMENT);
  EXPECT_EQ(p[1].body.nack.reason, GK_PROTO_NACK_UNSUPPORTED);

  // A command type the device does not know (valid frame, token readable): NACK by token.
  const std::uint8_t unknown[] = {GK_PROTO_VERSION_MAJOR, 0xA0, 0x34, 0x12};
  std::uint8_t framed[GK_PROTO_MAX_FRAME_BYTES];
  std::size_t n = 0;
  ASSERT_EQ(gk_proto_frame(framed, sizeof framed, &n, unknown, sizeof unknown), GK_PROTO_OK);
  s.write(std::span<const std::uint8_t>(framed, n));
  p = r.read_packets(1, 1ms);
  ASSERT_EQ(p.size(), 1u);
  ASSERT_EQ(p[0].type, GK_PROTO_PKT_NACK);
  EXPECT_EQ(p[0].body.nack.token, 0x1234);
  EXPECT_EQ(p[0].body.nack.reason, GK_PROTO_NACK_UNKNOWN_COMMAND);

  // Garbage is counted by the firmware's receiver and answered with nothing.
  const std::uint8_t garbage[] = {0x00, 0x55, 0x66, 0x77, 0x00};
  s.write(garbage);
  EXPECT_EQ(r.read_packets(1, 1ms).size(), 0u);
  EXPECT_GE(s.rx_bad_frames(), 1u);
}

TEST(SimStream, StoresAndReturnsTheCalibrationBlob) {
  SimConfig c = fast_config();
  c.autostart = false;
  SimStream s(c, Side::Left);
  Reader r(s);
  r.read_packets(1, 1ms);
  gk_proto_packet w{};
  w.type = GK_PROTO_PKT_CMD_WRITE_CALIB;
  w.body.write_calib.token = 1;
  w.body.write_calib.offset = 0;
  w.body.write_calib.total_length = 300;
  w.body.write_calib.length = 256;
  for (int i = 0; i < 256; ++i) w.body.write_calib.data[i] = static_cast<std::uint8_t>(i * 7);
  send(s, w);
  w.body.write_calib.token = 2;
  w.body.write_calib.offset = 256;
  w.body.write_calib.length = 44;
  w.body.write_calib.flags = GK_PROTO_CALIB_COMMIT;
  send(s, w);
  gk_proto_packet rd{};
  rd.type = GK_PROTO_PKT_CMD_READ_CALIB;
  rd.body.read_calib.token = 3;
  rd.body.read_calib.offset = 250;
  rd.body.read_calib.length = 100;
  send(s, rd);
  rd.body.read_calib.token = 4;
  rd.body.read_calib.offset = 4090;
  rd.body.read_calib.length = 100;  // beyond the capacity
  send(s, rd);
  send(s, plain(GK_PROTO_PKT_CMD_GET_INFO, 5));
  const auto p = r.read_packets(5, 1ms);
  ASSERT_EQ(p.size(), 5u);
  EXPECT_EQ(p[0].type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(p[1].type, GK_PROTO_PKT_ACK);
  ASSERT_EQ(p[2].type, GK_PROTO_PKT_CALIB_DATA);
  EXPECT_EQ(p[2].body.calib_data.total_length, 300u);
  EXPECT_EQ(p[2].body.calib_data.length, 50);  // 250..300
  EXPECT_EQ(p[2].body.calib_data.data[0], static_cast<std::uint8_t>(250 * 7));
  EXPECT_EQ(p[2].body.calib_data.data[6], 0);  // byte 256 is the second chunk's data[0] = 0
  ASSERT_EQ(p[3].type, GK_PROTO_PKT_NACK);
  EXPECT_EQ(p[3].body.nack.reason, GK_PROTO_NACK_OUT_OF_RANGE);
  ASSERT_EQ(p[4].type, GK_PROTO_PKT_DEVICE_INFO);
  EXPECT_NE(p[4].body.device_info.flags & GK_PROTO_INFO_CALIB_STORED, 0);
}

TEST(SimStream, CloseUnblocksAReadAndLaterCallsReturnClosed) {
  SimConfig c = fast_config();
  c.autostart = false;
  SimStream s(c, Side::Right);
  Reader r(s);
  r.read_packets(1, 1ms);
  std::atomic<int> status{-1};
  std::thread reader([&] {
    std::uint8_t buf[64];
    status = static_cast<int>(s.read(buf, 30s).status);
  });
  std::this_thread::sleep_for(20ms);
  s.close();
  reader.join();
  EXPECT_EQ(status.load(), static_cast<int>(IoStatus::Closed));
  std::uint8_t buf[8];
  EXPECT_EQ(s.read(buf, 0ns).status, IoStatus::Closed);
  EXPECT_EQ(s.write(std::span<const std::uint8_t>(buf, 1)).status, IoStatus::Closed);
}

TEST(SimStream, CommandsFromAnotherThreadWhileReading) {
  // The engine reads on its stream thread and writes commands from the API threads.
  SimConfig c = fast_config();
  c.rate_hz = 1000;
  SimStream s(c, Side::Right);
  constexpr int kCommands = 200;
  std::thread writer([&] {
    for (int i = 1; i <= kCommands; ++i) {
      gk_proto_packet sync{};
      sync.type = GK_PROTO_PKT_CMD_TIME_SYNC;
      sync.body.time_sync.token = static_cast<std::uint16_t>(i);
      sync.body.time_sync.host_t_ns = i;
      send(s, sync);
      std::this_thread::yield();
    }
  });
  Reader r(s);
  int replies = 0;
  std::uint32_t next_seq = 0;
  std::uint16_t last_token = 0;
  // Bounded by a generous deadline, not by a number of reads: on a loaded machine the writer
  // thread may be starved while the reader runs through a hundred thousand frames (a limit, not
  // a measurement).
  const auto give_up = std::chrono::steady_clock::now() + 60s;
  while (replies < kCommands && std::chrono::steady_clock::now() < give_up) {
    for (const gk_proto_packet &p : r.read_packets(1, 10ms, 1)) {
      if (p.type == GK_PROTO_PKT_TIME_SYNC_REPLY) {
        ++replies;
        EXPECT_EQ(p.body.time_sync_reply.token, last_token + 1);  // in order, none lost
        last_token = p.body.time_sync_reply.token;
        EXPECT_EQ(p.body.time_sync_reply.host_t_ns, last_token);
      } else if (p.type == GK_PROTO_PKT_RAW_SAMPLES) {
        EXPECT_EQ(p.body.raw.seq, next_seq++);
      }
    }
  }
  writer.join();
  EXPECT_EQ(replies, kCommands);
  EXPECT_GT(next_seq, 0u);
  EXPECT_EQ(r.decoder.stats.crc_errors, 0u);
}

TEST(SimStream, MissingUnitsReadZeroWithTheirStatusBit) {
  SimConfig c = fast_config();
  c.missing_units_mask = 1u << static_cast<unsigned>(skeleton::Segment::RingDistal);
  SimStream s(c, Side::Left);
  Reader r(s);
  const auto p = r.read_packets(3);
  ASSERT_EQ(p.size(), 3u);
  for (int k = 1; k < 3; ++k) {
    const gk_proto_raw_unit &u = p[k].body.raw.units[14];
    EXPECT_EQ(u.status, GK_PROTO_UNIT_MISSING);
    EXPECT_EQ(u.accel_lsb[2], 0);
    EXPECT_EQ(u.mag_lsb[0], 0);
    EXPECT_EQ(p[k].body.raw.units[13].status & GK_PROTO_UNIT_MISSING, 0);
    EXPECT_NE(p[k].body.raw.units[13].accel_lsb[0], 0);
  }
  c.missing_units_mask = 1u << 18;
  EXPECT_TRUE(validate(c).has_value());
}

TEST(SimStream, TruthCallbackSeesEveryFrame) {
  SimConfig c = fast_config();
  std::vector<std::uint32_t> seqs;
  std::vector<double> times;
  c.on_frame = [&](const SideFrame &f) {
    seqs.push_back(f.raw.seq);
    times.push_back(f.t_s);
    EXPECT_EQ(f.side, Side::Right);
  };
  SimStream s(c, Side::Right);
  Reader r(s);
  ASSERT_EQ(r.read_packets(11).size(), 11u);
  ASSERT_EQ(seqs.size(), 10u);
  for (std::size_t k = 0; k < seqs.size(); ++k) {
    EXPECT_EQ(seqs[k], k);
    EXPECT_NEAR(times[k], static_cast<double>(k) * 0.01 / (1 + 20e-6), 1e-9);
  }
}

TEST(SimStream, FactoryMakesOneStreamPerGlove) {
  SimConfig c = fast_config();
  auto both = make_sim_streams(c);
  ASSERT_EQ(both.size(), 2u);
  EXPECT_EQ(both[0]->side(), Side::Left);
  EXPECT_EQ(both[1]->side(), Side::Right);
  c.sides = SideSelection::Left;
  auto left = make_sim_streams(c);
  ASSERT_EQ(left.size(), 1u);
  EXPECT_EQ(left[0]->side(), Side::Left);
  c.rate_hz = 5000;
  EXPECT_THROW(make_sim_streams(c), std::invalid_argument);
}

TEST(SimUri, ParsesOptionsAndRejectsBadOnesByName) {
  SimConfig c = parse_sim_uri("sim://");
  EXPECT_EQ(c.sides, SideSelection::Both);
  EXPECT_EQ(c.rate_hz, 100);
  c = parse_sim_uri(
      "sim://"
      "?seed=42&motion=fist&rate=200&side=left&realtime=0&errors=0&noise=0&magnet=1&duration=30&"
      "heading=-20");
  EXPECT_EQ(c.seed, 42u);
  EXPECT_EQ(c.motion, MotionKind::Fist);
  EXPECT_EQ(c.rate_hz, 200);
  EXPECT_EQ(c.sides, SideSelection::Left);
  EXPECT_FALSE(c.realtime);
  EXPECT_FALSE(c.imu.sensor_errors);
  EXPECT_FALSE(c.imu.mounting_errors);
  EXPECT_FALSE(c.imu.noise_enabled);
  EXPECT_TRUE(c.environment.magnet.enabled);
  EXPECT_DOUBLE_EQ(c.motion_duration_s, 30.0);
  EXPECT_DOUBLE_EQ(c.environment.heading_deg, -20.0);
  const auto message = [](const char *uri) {
    try {
      (void)parse_sim_uri(uri);
    } catch (const std::invalid_argument &e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("serial:///dev/ttyS0").find("sim://"), std::string::npos);
  EXPECT_NE(message("sim://?rate=10").find("rate"), std::string::npos);
  EXPECT_NE(message("sim://?rate=abc").find("rate"), std::string::npos);
  EXPECT_NE(message("sim://?side=middle").find("side"), std::string::npos);
  EXPECT_NE(message("sim://?motion=dance").find("dance"), std::string::npos);
  EXPECT_NE(message("sim://?colour=red").find("colour"), std::string::npos);
  EXPECT_NE(message("sim://?seed").find("key=value"), std::string::npos);
  EXPECT_NE(message("sim://?duration=-1").find("duration"), std::string::npos);
  EXPECT_NE(message("sim://?realtime=maybe").find("realtime"), std::string::npos);
  EXPECT_NE(message("sim://?missing=hand,pinky").find("pinky"), std::string::npos);
  c = parse_sim_uri("sim://?missing=hand,index_distal");
  EXPECT_EQ(c.missing_units_mask, (1u << 2) | (1u << 8));
}

TEST(SimStream, PerFramePathDoesNotAllocate) {
  SimConfig c = fast_config();
  c.rate_hz = 1000;
  SimStream s(c, Side::Right);
  GloveSim sim(c, Side::Left);
  auto frame = std::make_unique<SideFrame>();
  std::uint8_t buf[512];
  for (int i = 0; i < 20; ++i) (void)s.read(buf, 0ns);  // past the hello and the first frames
  sim.next_frame(*frame);
  // This thread's count: the test runner's other threads do not disturb it.
  const long before = gk::test::allocations_this_thread();
  std::size_t bytes = 0;
  for (int i = 0; i < 1000; ++i) bytes += s.read(buf, 0ns).bytes;
  for (int i = 0; i < 100; ++i) sim.next_frame(*frame);
  EXPECT_GT(bytes, 100u * 300u);
  EXPECT_EQ(gk::test::allocations_this_thread() - before, 0);
  // The counter does count: one allocation is seen.
  auto probe = std::make_unique<int>(1);
  EXPECT_EQ(gk::test::allocations_this_thread() - before, 1);
  EXPECT_EQ(*probe, 1);
}

}  // namespace
}  // namespace gk::sim

namespace gk::sim {
namespace {

TEST(SimStream, TheCalibrationCueIsAckedAndTheWearerDoesIt) {
  SimConfig c = fast_config();
  c.autostart = false;
  SimStream s(c, Side::Right);
  Reader r(s);
  r.read_packets(1, 1ms);
  gk_proto_packet cue{};
  cue.type = GK_PROTO_PKT_CMD_CALIB_CUE;
  cue.body.calib_cue = {7, GK_PROTO_CUE_KEEP_STILL};
  send(s, cue);
  cue.body.calib_cue = {8, GK_PROTO_CUE_LAST + 1};
  send(s, cue);
  const auto p = r.read_packets(2, 1ms);
  ASSERT_EQ(p.size(), 2u);
  ASSERT_EQ(p[0].type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(p[0].body.ack.token, 7);
  EXPECT_EQ(p[0].body.ack.command, GK_PROTO_PKT_CMD_CALIB_CUE);
  ASSERT_EQ(p[1].type, GK_PROTO_PKT_NACK);
  EXPECT_EQ(p[1].body.nack.reason, GK_PROTO_NACK_BAD_ARGUMENT);
  EXPECT_EQ(s.wearer_task(), WearerTask::KeepStill);  // the refused cue changed nothing
  // wearer=0: ACKed all the same, the wearer keeps to its motion.
  SimConfig stubborn = fast_config();
  stubborn.wearer_follows_cues = false;
  SimStream t(stubborn, Side::Right);
  cue.body.calib_cue = {9, GK_PROTO_CUE_SENSOR_SWEEP};
  send(t, cue);
  EXPECT_EQ(t.wearer_task(), WearerTask::FollowMotion);
}

// The flash of a new glove holds its factory calibration, made lazily (the hello only says a
// blob is stored), deterministic for the seed; factory=0 leaves it empty.
TEST(SimStream, TheFlashHoldsTheFactoryCalibration) {
  SimConfig c = fast_config();
  SimGlove a(c, Side::Left);
  SimGlove b(c, Side::Left);
  std::array<std::uint8_t, kMaxFrameBytes> hello{};
  gk_proto_decoder d;
  gk_proto_decoder_init(&d);
  const std::size_t n = a.encode_device_info(0, hello);
  const std::uint8_t *bytes = hello.data();
  std::size_t len = n;
  gk_proto_packet info{};
  ASSERT_TRUE(gk_proto_decoder_next(&d, &bytes, &len, &info));
  EXPECT_NE(info.body.device_info.flags & GK_PROTO_INFO_CALIB_STORED, 0);
  const std::span<const std::uint8_t> blob = a.calibration_blob();
  ASSERT_GT(blob.size(), 1000u);
  const std::span<const std::uint8_t> again = b.calibration_blob();
  EXPECT_TRUE(std::equal(blob.begin(), blob.end(), again.begin(), again.end()));
  store::BlobError error;
  const auto record =
      store::decode_blob(blob, error, store::DeviceIdentity{"SIM-L-0001", Side::Left});
  ASSERT_TRUE(record.has_value()) << error.message;
  EXPECT_TRUE(record->factory);
  EXPECT_EQ(record->created_utc, kFactoryCalibrationUtc);
  for (std::size_t u = 0; u < skeleton::kSegmentCount; ++u) EXPECT_TRUE(record->units[u]) << u;
  // Another seed, other units: another calibration.
  SimConfig other = c;
  other.seed = 2;
  SimGlove o(other, Side::Left);
  const std::span<const std::uint8_t> theirs = o.calibration_blob();
  EXPECT_FALSE(std::equal(blob.begin(), blob.end(), theirs.begin(), theirs.end()));

  SimConfig empty = fast_config();
  empty.factory_calibration = false;
  SimGlove e(empty, Side::Left);
  EXPECT_TRUE(e.calibration_blob().empty());
  gk_proto_decoder_init(&d);
  len = e.encode_device_info(0, hello);
  bytes = hello.data();
  ASSERT_TRUE(gk_proto_decoder_next(&d, &bytes, &len, &info));
  EXPECT_EQ(info.body.device_info.flags & GK_PROTO_INFO_CALIB_STORED, 0);
  EXPECT_FALSE(parse_sim_uri("sim://?factory=0").factory_calibration);
  EXPECT_FALSE(parse_sim_uri("sim://?wearer=0").wearer_follows_cues);
}

}  // namespace
}  // namespace gk::sim
