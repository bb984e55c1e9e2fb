// SPDX-License-Identifier: Apache-2.0
// The worked example of docs/protocol.md, byte for byte. The expected bytes were produced by
// tests/protocol/golden_example.py, an independent Python implementation (struct module,
// bitwise CRC), not by the C code under test.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <vector>

#include "protocol/gk_protocol.h"
#include "protocol/proto_test_util.hpp"

namespace {

using Bytes = std::vector<std::uint8_t>;

const Bytes kPacket = {0x01, 0x02, 0x07, 0x00, 0x00, 0x00, 0x40, 0x42, 0x0F, 0x00, 0x00,
                       0x00, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0x00, 0x00, 0x08,
                       0x01, 0x00, 0xFE, 0xFF, 0x03, 0x00, 0x64, 0x00, 0xCE, 0xFF, 0xC8,
                       0x00, 0x00, 0x00, 0x80, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
                       0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x09};
constexpr std::uint32_t kCrc = 0x6BAA8437u;
const Bytes kFrame = {0x00, 0x04, 0x01, 0x02, 0x07, 0x01, 0x01, 0x04, 0x40, 0x42, 0x0F, 0x01, 0x01,
                      0x01, 0x01, 0x01, 0x02, 0x02, 0x01, 0x01, 0x01, 0x01, 0x03, 0x08, 0x01, 0x04,
                      0xFE, 0xFF, 0x03, 0x02, 0x64, 0x04, 0xCE, 0xFF, 0xC8, 0x01, 0x01, 0x02, 0x80,
                      0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01,
                      0x01, 0x01, 0x06, 0x09, 0x37, 0x84, 0xAA, 0x6B, 0x00};

gk_proto_raw_samples example() {
  gk_proto_raw_samples s = {};
  s.seq = 7;
  s.t_us = 1000000;  // 1 s after boot
  s.flags = 0;
  s.unit_count = 2;
  // Unit 0 lies flat: +1 g on z at +-16 g full scale (2048 counts per g), slow rotation,
  // some magnetic field.
  s.units[0] = gk_proto_raw_unit{{0, 0, 2048}, {1, -2, 3}, {100, -50, 200}, 0};
  // Unit 1: accel x pinned at negative full scale, no new magnetometer sample.
  s.units[1] = gk_proto_raw_unit{{-32768, 0, 0},
                                 {0, 0, 0},
                                 {0, 0, 0},
                                 GK_PROTO_UNIT_ACCEL_SATURATED | GK_PROTO_UNIT_MAG_NOT_READY};
  return s;
}

TEST(ProtocolGolden, PacketBytes) {
  gk_proto_packet p = gk::protocol_test::zero_packet(GK_PROTO_PKT_RAW_SAMPLES);
  p.body.raw = example();
  std::array<std::uint8_t, GK_PROTO_MAX_PACKET_BYTES> bytes{};
  std::size_t n = 0;
  ASSERT_EQ(gk_proto_serialize(bytes.data(), bytes.size(), &n, &p), GK_PROTO_OK);
  EXPECT_EQ(Bytes(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n)), kPacket);
  EXPECT_EQ(gk_proto_crc32c(0, kPacket.data(), kPacket.size()), kCrc);
}

TEST(ProtocolGolden, FrameBytes) {
  const gk_proto_raw_samples s = example();
  std::array<std::uint8_t, GK_PROTO_MAX_FRAME_BYTES> out{};
  std::size_t n = 0;
  ASSERT_EQ(gk_proto_encode_raw_samples(out.data(), out.size(), &n, &s), GK_PROTO_OK);
  EXPECT_EQ(Bytes(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n)), kFrame);
}

TEST(ProtocolGolden, DecodesToTheExampleValues) {
  gk::protocol_test::Collector c;
  c.feed(kFrame);
  ASSERT_EQ(c.packets.size(), 1u);
  const gk_proto_packet &p = c.packets[0];
  ASSERT_EQ(p.type, GK_PROTO_PKT_RAW_SAMPLES);
  EXPECT_EQ(p.version, 1);
  EXPECT_EQ(p.body.raw.seq, 7u);
  EXPECT_EQ(p.body.raw.t_us, 1000000u);
  ASSERT_EQ(p.body.raw.unit_count, 2);
  EXPECT_EQ(p.body.raw.units[0].accel_lsb[2], 2048);
  EXPECT_EQ(p.body.raw.units[0].gyro_lsb[1], -2);
  EXPECT_EQ(p.body.raw.units[0].mag_lsb[1], -50);
  EXPECT_EQ(p.body.raw.units[0].mag_lsb[2], 200);
  EXPECT_EQ(p.body.raw.units[1].accel_lsb[0], -32768);
  EXPECT_EQ(p.body.raw.units[1].status, 0x09);
}

}  // namespace
