// SPDX-License-Identifier: Apache-2.0
// Compact mode over a real serial link: the simulated glove controller on a pty's master
// (tests/transport/serial_peer.hpp), gk_device_open("serial://PTY?mode=compact") on the slave.
// The engine's CMD_SET_MODE goes over the wire, the glove answers it, and only COMPACT_SAMPLES
// frames follow; they arrive as frames with orientations and no samples, none lost.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "transport/serial_peer.hpp"

namespace {

using gk::test::Pty;
using gk::test::SimGlovePeer;

struct Counts {
  std::atomic<std::uint64_t> frames{0};
  std::atomic<std::uint64_t> bad{0};
  std::atomic<std::uint32_t> last_sequence{0};
};

void on_frame(gk_device *, const gk_frame *f, void *payload) {
  auto &c = *static_cast<Counts *>(payload);
  for (const gk_unit_sample &s : f->units) {
    const float *q = s.q_world_from_imu;
    const float n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    if ((s.flags & GK_UNIT_FLAG_NO_SENSOR_DATA) == 0 ||
        (s.flags & GK_UNIT_FLAG_ORIENTATION_VALID) == 0 || std::abs(n2 - 1.0f) > 1e-5f ||
        s.accel_m_s2[0] != 0.0f) {
      c.bad.fetch_add(1);
    }
  }
  c.last_sequence.store(f->sequence);
  c.frames.fetch_add(1);
}

TEST(CompactPty, CompactFramesArriveOverARealSerialLink) {
  ASSERT_EQ(gk_init(nullptr), GK_OK);
  Pty pty;
  gk::sim::SimConfig config;
  config.rate_hz = 200;
  config.autostart = false;
  config.sides = gk::sim::SideSelection::Right;
  SimGlovePeer peer(pty.master(), config);
  peer.set_record_wire(true);
  peer.start();
  gk_device *d = nullptr;
  const std::string uri = "serial://" + pty.slave_path() + "?baud=115200&mode=compact";
  ASSERT_EQ(gk_device_open(&d, uri.c_str()), GK_OK) << gk_last_error_message();
  Counts counts;
  ASSERT_EQ(gk_device_set_frame_callback(d, on_frame, &counts), GK_OK);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (counts.frames.load() < 100 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(gk_device_stop(d), GK_OK);
  gk_stats stats{};
  stats.struct_size = sizeof stats;
  ASSERT_EQ(gk_device_get_stats(d, GK_SIDE_RIGHT, &stats), GK_OK);
  ASSERT_EQ(gk_device_set_frame_callback(d, nullptr, nullptr), GK_OK);
  ASSERT_EQ(gk_device_close(d), GK_OK);
  peer.stop();
  ASSERT_EQ(gk_shutdown(), GK_OK);

  EXPECT_GE(counts.frames.load(), 100u);
  EXPECT_EQ(counts.bad.load(), 0u);
  EXPECT_EQ(stats.frames_lost, 0u);
  EXPECT_EQ(stats.framing_errors, 0u);
  EXPECT_EQ(stats.crc_errors, 0u);

  // What went over the wire: the hello, replies, then compact frames only, each 185 bytes long
  // (docs/protocol.md "Bandwidth": 178-byte packet, CRC, COBS, two delimiters).
  const std::vector<std::uint8_t> wire = peer.wire();
  gk_proto_decoder decoder;
  gk_proto_decoder_init(&decoder);
  const std::uint8_t *p = wire.data();
  std::size_t n = wire.size();
  gk_proto_packet packet{};
  std::uint64_t compact = 0, raw = 0, acks_of_set_mode = 0;
  while (gk_proto_decoder_next(&decoder, &p, &n, &packet)) {
    if (packet.type == GK_PROTO_PKT_COMPACT_SAMPLES) ++compact;
    if (packet.type == GK_PROTO_PKT_RAW_SAMPLES) ++raw;
    if (packet.type == GK_PROTO_PKT_ACK && packet.body.ack.command == GK_PROTO_PKT_CMD_SET_MODE) {
      ++acks_of_set_mode;
    }
  }
  EXPECT_EQ(acks_of_set_mode, 1u);
  EXPECT_EQ(raw, 0u);
  EXPECT_GE(compact, counts.frames.load());
  EXPECT_EQ(decoder.stats.crc_errors + decoder.stats.framing_errors, 0u);
  std::array<std::uint8_t, GK_PROTO_MAX_FRAME_BYTES> frame{};
  gk::sim::SimGlove glove(config, gk::skeleton::Side::Right);
  gk_proto_packet set_mode{};
  set_mode.type = GK_PROTO_PKT_CMD_SET_MODE;
  set_mode.body.set_mode.token = 1;
  set_mode.body.set_mode.mode = GK_PROTO_MODE_COMPACT;
  gk_proto_packet start{};
  start.type = GK_PROTO_PKT_CMD_START;
  start.body.cmd.token = 2;
  for (const gk_proto_packet &command : {set_mode, start}) {
    std::size_t len = 0;
    ASSERT_EQ(gk_proto_encode(frame.data(), frame.size(), &len, &command), GK_PROTO_OK);
    const std::vector<std::uint8_t> bytes(frame.begin(), frame.begin() + static_cast<long>(len));
    ASSERT_GT(glove.receive(bytes, 0, frame), 0u);  // its ACK
  }
  auto side_frame = std::make_unique<gk::sim::SideFrame>();
  EXPECT_EQ(glove.encode_next_frame(*side_frame, frame), 185u);
}

}  // namespace
