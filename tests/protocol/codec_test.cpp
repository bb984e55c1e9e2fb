// SPDX-License-Identifier: Apache-2.0
// Packet codec, CRC and COBS of the wire protocol (docs/protocol.md).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "protocol/gk_protocol.h"
#include "protocol/gk_protocol_internal.h"
#include "protocol/proto_test_util.hpp"

namespace {

using gk::protocol_test::kAllTypes;
using gk::protocol_test::PacketGen;
using gk::protocol_test::same_packet;
using gk::protocol_test::zero_packet;
using Bytes = std::vector<std::uint8_t>;

// Reference CRC-32C, one bit at a time, straight from the definition (docs/protocol.md "CRC").
std::uint32_t crc32c_bitwise(const std::uint8_t *p, std::size_t n) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    crc ^= p[i];
    for (int k = 0; k < 8; ++k) crc = (crc & 1u) ? (crc >> 1) ^ 0x82F63B78u : crc >> 1;
  }
  return ~crc;
}

TEST(ProtocolCrc, CheckValueOf123456789) {
  const char *check = "123456789";
  EXPECT_EQ(gk_proto_crc32c(0, check, 9), 0xE3069283u);
  EXPECT_EQ(gk_proto_crc32c(0, check, 0), 0u);
}

TEST(ProtocolCrc, BothWaysMatchTheBitwiseDefinitionAtEveryLengthAndAlignment) {
  // gk_proto_crc32c() (the CRC32 instruction where the processor has it) and the slicing tables
  // (what the firmware and every other processor run), each against the definition.
  PacketGen gen(11);
  Bytes data(600);
  for (auto &b : data) b = gen.u8();
  for (std::size_t offset = 0; offset < 8; ++offset) {
    for (std::size_t len = 0; len + offset <= data.size(); len += (len < 40 ? 1 : 37)) {
      const std::uint32_t want = crc32c_bitwise(data.data() + offset, len);
      ASSERT_EQ(gk_proto_crc32c(0, data.data() + offset, len), want)
          << "offset " << offset << " len " << len;
      ASSERT_EQ(gk_proto_crc32c_tables(0, data.data() + offset, len), want)
          << "offset " << offset << " len " << len;
    }
  }
#if defined(__x86_64__) && defined(__SSE4_2__)
  // Built for SSE4.2: the processor has the instruction, so the test above checked it.
  EXPECT_EQ(gk_proto_crc32c_uses_hardware(), 1);
#endif
  std::printf("gk_proto_crc32c uses the CRC32 instruction: %s\n",
              gk_proto_crc32c_uses_hardware() ? "yes" : "no");
}

TEST(ProtocolCrc, IncrementalEqualsOneShot) {
  PacketGen gen(12);
  Bytes data(300);
  for (auto &b : data) b = gen.u8();
  for (std::size_t split = 0; split <= data.size(); split += 7) {
    const std::uint32_t first = gk_proto_crc32c(0, data.data(), split);
    EXPECT_EQ(gk_proto_crc32c(first, data.data() + split, data.size() - split),
              gk_proto_crc32c(0, data.data(), data.size()));
    const std::uint32_t first_tables = gk_proto_crc32c_tables(0, data.data(), split);
    EXPECT_EQ(gk_proto_crc32c_tables(first_tables, data.data() + split, data.size() - split),
              gk_proto_crc32c(0, data.data(), data.size()));
  }
}

Bytes cobs_encode(const Bytes &in) {
  Bytes out(GK_PROTO_COBS_MAX_ENCODED(in.size()));
  std::size_t n = 0;
  EXPECT_EQ(gk_proto_cobs_encode(out.data(), out.size(), &n, in.data(), in.size()), GK_PROTO_OK);
  out.resize(n);
  return out;
}

Bytes seq_bytes(int first, int count) {
  Bytes b;
  for (int i = 0; i < count; ++i) b.push_back(static_cast<std::uint8_t>(first + i));
  return b;
}

// The canonical examples of COBS (Cheshire & Baker, as listed on Wikipedia's COBS page).
TEST(ProtocolCobs, CanonicalExamples) {
  EXPECT_EQ(cobs_encode({}), (Bytes{0x01}));
  EXPECT_EQ(cobs_encode({0x00}), (Bytes{0x01, 0x01}));
  EXPECT_EQ(cobs_encode({0x00, 0x00}), (Bytes{0x01, 0x01, 0x01}));
  EXPECT_EQ(cobs_encode({0x00, 0x11, 0x00}), (Bytes{0x01, 0x02, 0x11, 0x01}));
  EXPECT_EQ(cobs_encode({0x11, 0x22, 0x00, 0x33}), (Bytes{0x03, 0x11, 0x22, 0x02, 0x33}));
  EXPECT_EQ(cobs_encode({0x11, 0x22, 0x33, 0x44}), (Bytes{0x05, 0x11, 0x22, 0x33, 0x44}));
  EXPECT_EQ(cobs_encode({0x11, 0x00, 0x00, 0x00}), (Bytes{0x02, 0x11, 0x01, 0x01, 0x01}));
  // 254 non-zero bytes: one full block, no trailing empty block.
  Bytes expect = {0xFF};
  Bytes run = seq_bytes(1, 254);
  expect.insert(expect.end(), run.begin(), run.end());
  EXPECT_EQ(cobs_encode(run), expect);
  // A zero then 254 non-zero bytes.
  Bytes in = {0x00};
  in.insert(in.end(), run.begin(), run.end());
  expect = {0x01, 0xFF};
  expect.insert(expect.end(), run.begin(), run.end());
  EXPECT_EQ(cobs_encode(in), expect);
  // 255 non-zero bytes 01..FF: a full block, then a block of one.
  in = seq_bytes(1, 255);
  expect = {0xFF};
  Bytes head = seq_bytes(1, 254);
  expect.insert(expect.end(), head.begin(), head.end());
  expect.push_back(0x02);
  expect.push_back(0xFF);
  EXPECT_EQ(cobs_encode(in), expect);
}

TEST(ProtocolCobs, RoundTripsRandomDataWithoutZerosInTheOutput) {
  PacketGen gen(13);
  for (int iter = 0; iter < 2000; ++iter) {
    Bytes in(gen.uniform<std::size_t>(0, 1200));
    const int zero_share = gen.uniform<int>(0, 3);  // none, few, many, mostly zeros
    for (auto &b : in) {
      b = gen.u8();
      if (gen.uniform<int>(0, 3) < zero_share) b = 0;
    }
    Bytes enc = cobs_encode(in);
    ASSERT_LE(enc.size(), in.size() + (in.size() + 253) / 254 + (in.empty() ? 1 : 0));
    ASSERT_EQ(std::memchr(enc.data(), 0, enc.size()), nullptr);
    Bytes dec(enc.size());
    std::size_t n = 0;
    ASSERT_EQ(gk_proto_cobs_decode(dec.data(), dec.size(), &n, enc.data(), enc.size()),
              GK_PROTO_OK);
    dec.resize(n);
    ASSERT_EQ(dec, in);
    // In place, as the header allows.
    Bytes inplace = enc;
    ASSERT_EQ(
        gk_proto_cobs_decode(inplace.data(), inplace.size(), &n, inplace.data(), inplace.size()),
        GK_PROTO_OK);
    inplace.resize(n);
    ASSERT_EQ(inplace, in);
  }
}

TEST(ProtocolCobs, RejectsInvalidInput) {
  std::array<std::uint8_t, 16> out{};
  std::size_t n = 0;
  const std::uint8_t zero_inside[] = {0x03, 0x11, 0x00};
  EXPECT_EQ(gk_proto_cobs_decode(out.data(), out.size(), &n, zero_inside, 3), GK_PROTO_ERR_COBS);
  const std::uint8_t runs_past_end[] = {0x05, 0x11, 0x22};
  EXPECT_EQ(gk_proto_cobs_decode(out.data(), out.size(), &n, runs_past_end, 3), GK_PROTO_ERR_COBS);
  const std::uint8_t ok[] = {0x05, 0x11, 0x22, 0x33, 0x44};
  EXPECT_EQ(gk_proto_cobs_decode(out.data(), 3, &n, ok, 5), GK_PROTO_ERR_BUFFER_TOO_SMALL);
  EXPECT_EQ(gk_proto_cobs_encode(out.data(), 4, &n, ok, 5), GK_PROTO_ERR_BUFFER_TOO_SMALL);
  EXPECT_EQ(gk_proto_cobs_encode(nullptr, 4, &n, ok, 5), GK_PROTO_ERR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_proto_cobs_decode(out.data(), 4, nullptr, ok, 5), GK_PROTO_ERR_INVALID_ARGUMENT);
}

TEST(ProtocolCodec, EveryTypeRoundTripsThroughSerializeAndParse) {
  PacketGen gen(2024);
  for (gk_proto_packet_type type : kAllTypes) {
    for (int iter = 0; iter < 500; ++iter) {
      const gk_proto_packet in = gen.random(type);
      std::array<std::uint8_t, GK_PROTO_MAX_PACKET_BYTES> bytes{};
      std::size_t n = 0;
      ASSERT_EQ(gk_proto_serialize(bytes.data(), bytes.size(), &n, &in), GK_PROTO_OK)
          << gk_proto_packet_type_string(type);
      EXPECT_EQ(bytes[0], GK_PROTO_VERSION_MAJOR);
      EXPECT_EQ(bytes[1], static_cast<std::uint8_t>(type));
      gk_proto_packet out = zero_packet(GK_PROTO_PKT_UNKNOWN);
      ASSERT_EQ(gk_proto_parse(&out, bytes.data(), n), GK_PROTO_OK);
      ASSERT_TRUE(same_packet(in, out)) << gk_proto_packet_type_string(type) << " iter " << iter;
      // One byte short of the payload is refused, never read past.
      if (n > GK_PROTO_PACKET_HEADER_BYTES) {
        EXPECT_EQ(gk_proto_parse(&out, bytes.data(), n - 1), GK_PROTO_ERR_TRUNCATED)
            << gk_proto_packet_type_string(type);
      }
    }
  }
}

TEST(ProtocolCodec, SerializedSizesMatchTheSpecification) {
  PacketGen gen(5);
  struct Case {
    gk_proto_packet_type type;
    std::size_t payload;
  };
  const Case fixed[] = {
      {GK_PROTO_PKT_ACK, 3},
      {GK_PROTO_PKT_NACK, 4},
      {GK_PROTO_PKT_TIME_SYNC_REPLY, 26},
      {GK_PROTO_PKT_CMD_GET_INFO, 2},
      {GK_PROTO_PKT_CMD_START, 2},
      {GK_PROTO_PKT_CMD_STOP, 2},
      {GK_PROTO_PKT_CMD_SET_RATE, 4},
      {GK_PROTO_PKT_CMD_SET_MODE, 3},
      {GK_PROTO_PKT_CMD_TIME_SYNC, 10},
      {GK_PROTO_PKT_CMD_READ_CALIB, 8},
      {GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER, 6},
      {GK_PROTO_PKT_CMD_CALIB_CUE, 3},
  };
  std::array<std::uint8_t, GK_PROTO_MAX_PACKET_BYTES> bytes{};
  std::size_t n = 0;
  for (const Case &c : fixed) {
    gk_proto_packet p = gen.random(c.type);
    ASSERT_EQ(gk_proto_serialize(bytes.data(), bytes.size(), &n, &p), GK_PROTO_OK);
    EXPECT_EQ(n, GK_PROTO_PACKET_HEADER_BYTES + c.payload) << gk_proto_packet_type_string(c.type);
  }
  gk_proto_packet p = gen.random(GK_PROTO_PKT_RAW_SAMPLES);
  p.body.raw = gen.random_raw(GK_PROTO_MAX_UNITS);
  ASSERT_EQ(gk_proto_serialize(bytes.data(), bytes.size(), &n, &p), GK_PROTO_OK);
  EXPECT_EQ(n, 358u);
  EXPECT_EQ(n, static_cast<std::size_t>(GK_PROTO_RAW_PACKET_BYTES(18)));
  p = gen.random(GK_PROTO_PKT_DEVICE_INFO);
  p.body.device_info.unit_count = 18;
  p.body.device_info.protocol_minor = 1;  // 1.0/1.1: no unit-state extension
  ASSERT_EQ(gk_proto_serialize(bytes.data(), bytes.size(), &n, &p), GK_PROTO_OK);
  EXPECT_EQ(n, 2u + 66u + 54u);
  p.body.device_info.protocol_minor = 2;  // 1.2: + 7 + 5 per unit
  ASSERT_EQ(gk_proto_serialize(bytes.data(), bytes.size(), &n, &p), GK_PROTO_OK);
  EXPECT_EQ(n, 2u + 66u + 54u + 7u + 90u);
  EXPECT_EQ(n, 2u + GK_PROTO_DEVICE_INFO_PAYLOAD_BYTES_V1_2(18));
  p = gen.random(GK_PROTO_PKT_CMD_WRITE_CALIB);
  p.body.write_calib.length = GK_PROTO_CALIB_CHUNK_MAX;
  ASSERT_EQ(gk_proto_serialize(bytes.data(), bytes.size(), &n, &p), GK_PROTO_OK);
  EXPECT_EQ(n, 2u + 13u + 256u);
  EXPECT_LE(n, static_cast<std::size_t>(GK_PROTO_MAX_PACKET_BYTES));
}

TEST(ProtocolCodec, LargestPacketsFitOneFrame) {
  PacketGen gen(6);
  gk_proto_raw_samples s = gen.random_raw(GK_PROTO_MAX_UNITS);
  // Worst case for COBS: no zero byte anywhere, so every block is a full 254.
  for (auto &u : s.units) {
    for (auto &v : u.accel_lsb) v = 0x0101;
    for (auto &v : u.gyro_lsb) v = 0x0101;
    for (auto &v : u.mag_lsb) v = 0x0101;
    u.status = 0x01;
  }
  s.seq = 0x01010101u;
  s.t_us = 0x0101010101010101ull;
  s.flags = 1;
  std::array<std::uint8_t, GK_PROTO_MAX_FRAME_BYTES> out{};
  std::size_t n = 0;
  ASSERT_EQ(gk_proto_encode_raw_samples(out.data(), out.size(), &n, &s), GK_PROTO_OK);
  EXPECT_LE(n, 366u);  // 358 + 4 CRC + 2 COBS overhead + 2 delimiters (docs bandwidth table)
  EXPECT_LE(n, static_cast<std::size_t>(GK_PROTO_MAX_FRAME_BYTES));
  // An exact-capacity buffer works, one byte less does not.
  std::size_t exact = n;
  EXPECT_EQ(gk_proto_encode_raw_samples(out.data(), exact, &n, &s), GK_PROTO_OK);
  EXPECT_EQ(gk_proto_encode_raw_samples(out.data(), exact - 1, &n, &s),
            GK_PROTO_ERR_BUFFER_TOO_SMALL);
}

TEST(ProtocolCodec, TypedEncodersEqualTheGenericEncoder) {
  PacketGen gen(7);
  for (int iter = 0; iter < 200; ++iter) {
    gk_proto_packet raw = gen.random(GK_PROTO_PKT_RAW_SAMPLES);
    gk_proto_packet compact = gen.random(GK_PROTO_PKT_COMPACT_SAMPLES);
    std::array<std::uint8_t, GK_PROTO_MAX_FRAME_BYTES> a{}, b{};
    std::size_t na = 0, nb = 0;
    ASSERT_EQ(gk_proto_encode(a.data(), a.size(), &na, &raw), GK_PROTO_OK);
    ASSERT_EQ(gk_proto_encode_raw_samples(b.data(), b.size(), &nb, &raw.body.raw), GK_PROTO_OK);
    ASSERT_EQ(Bytes(a.begin(), a.begin() + na), Bytes(b.begin(), b.begin() + nb));
    ASSERT_EQ(gk_proto_encode(a.data(), a.size(), &na, &compact), GK_PROTO_OK);
    ASSERT_EQ(gk_proto_encode_compact_samples(b.data(), b.size(), &nb, &compact.body.compact),
              GK_PROTO_OK);
    ASSERT_EQ(Bytes(a.begin(), a.begin() + na), Bytes(b.begin(), b.begin() + nb));
  }
}

TEST(ProtocolCodec, EncoderRefusesOutOfRangeFields) {
  PacketGen gen(8);
  std::array<std::uint8_t, GK_PROTO_MAX_FRAME_BYTES> out{};
  std::size_t n = 0;

  gk_proto_packet p = gen.random(GK_PROTO_PKT_RAW_SAMPLES);
  p.body.raw.unit_count = GK_PROTO_MAX_UNITS + 1;
  EXPECT_EQ(gk_proto_encode(out.data(), out.size(), &n, &p), GK_PROTO_ERR_INVALID_PACKET);
  EXPECT_EQ(gk_proto_encode_raw_samples(out.data(), out.size(), &n, &p.body.raw),
            GK_PROTO_ERR_INVALID_PACKET);

  p = gen.random(GK_PROTO_PKT_COMPACT_SAMPLES);
  p.body.compact.unit_count = 200;
  EXPECT_EQ(gk_proto_encode(out.data(), out.size(), &n, &p), GK_PROTO_ERR_INVALID_PACKET);

  p = gen.random(GK_PROTO_PKT_CALIB_DATA);
  p.body.calib_data.length = GK_PROTO_CALIB_CHUNK_MAX + 1;
  EXPECT_EQ(gk_proto_encode(out.data(), out.size(), &n, &p), GK_PROTO_ERR_INVALID_PACKET);

  p = gen.random(GK_PROTO_PKT_CMD_WRITE_CALIB);
  p.body.write_calib.length = 1000;
  EXPECT_EQ(gk_proto_encode(out.data(), out.size(), &n, &p), GK_PROTO_ERR_INVALID_PACKET);

  p = gen.random(GK_PROTO_PKT_DEVICE_INFO);
  std::strcpy(p.body.device_info.serial, "GK\nL");
  EXPECT_EQ(gk_proto_encode(out.data(), out.size(), &n, &p), GK_PROTO_ERR_INVALID_PACKET);
  p = gen.random(GK_PROTO_PKT_DEVICE_INFO);
  std::memset(p.body.device_info.serial, 'A', sizeof p.body.device_info.serial);  // no NUL
  EXPECT_EQ(gk_proto_encode(out.data(), out.size(), &n, &p), GK_PROTO_ERR_INVALID_PACKET);
  p = gen.random(GK_PROTO_PKT_DEVICE_INFO);
  p.body.device_info.side = 2;
  EXPECT_EQ(gk_proto_encode(out.data(), out.size(), &n, &p), GK_PROTO_ERR_INVALID_PACKET);
  p = gen.random(GK_PROTO_PKT_DEVICE_INFO);
  p.body.device_info.unit_count = 1;
  p.body.device_info.units[0].segment = GK_PROTO_SEGMENT_COUNT;
  EXPECT_EQ(gk_proto_encode(out.data(), out.size(), &n, &p), GK_PROTO_ERR_INVALID_PACKET);

  p = zero_packet(GK_PROTO_PKT_UNKNOWN);
  EXPECT_EQ(gk_proto_encode(out.data(), out.size(), &n, &p), GK_PROTO_ERR_UNKNOWN_TYPE);
  p = zero_packet(static_cast<gk_proto_packet_type>(0x7E));
  EXPECT_EQ(gk_proto_encode(out.data(), out.size(), &n, &p), GK_PROTO_ERR_UNKNOWN_TYPE);

  p = gen.random(GK_PROTO_PKT_ACK);
  EXPECT_EQ(gk_proto_encode(nullptr, out.size(), &n, &p), GK_PROTO_ERR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_proto_encode(out.data(), out.size(), nullptr, &p), GK_PROTO_ERR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_proto_encode(out.data(), out.size(), &n, nullptr), GK_PROTO_ERR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_proto_encode(out.data(), 5, &n, &p), GK_PROTO_ERR_BUFFER_TOO_SMALL);
  std::array<std::uint8_t, 4> tiny{};
  EXPECT_EQ(gk_proto_serialize(tiny.data(), tiny.size(), &n, &p), GK_PROTO_ERR_BUFFER_TOO_SMALL);
}

TEST(ProtocolCodec, FrameRefusesEmptyAndOversizePackets) {
  std::array<std::uint8_t, GK_PROTO_MAX_FRAME_BYTES + 64> out{};
  Bytes big(GK_PROTO_MAX_PACKET_BYTES + 1, 0x55);
  std::size_t n = 0;
  EXPECT_EQ(gk_proto_frame(out.data(), out.size(), &n, big.data(), big.size()),
            GK_PROTO_ERR_OVERSIZE);
  EXPECT_EQ(gk_proto_frame(out.data(), out.size(), &n, big.data(), 1), GK_PROTO_ERR_TRUNCATED);
  // The largest packet frames into GK_PROTO_MAX_FRAME_BYTES.
  EXPECT_EQ(gk_proto_frame(out.data(), GK_PROTO_MAX_FRAME_BYTES, &n, big.data(),
                           GK_PROTO_MAX_PACKET_BYTES),
            GK_PROTO_OK);
  EXPECT_LE(n, static_cast<std::size_t>(GK_PROTO_MAX_FRAME_BYTES));
}

TEST(ProtocolCodec, ParserRejectsInvalidFieldsAndKeepsTrailingBytesOut) {
  PacketGen gen(9);
  std::array<std::uint8_t, GK_PROTO_MAX_PACKET_BYTES> bytes{};
  std::size_t n = 0;
  gk_proto_packet out = zero_packet(GK_PROTO_PKT_UNKNOWN);

  // unit_count 19 in a raw frame.
  gk_proto_packet p = gen.random(GK_PROTO_PKT_RAW_SAMPLES);
  p.body.raw = gen.random_raw(18);
  ASSERT_EQ(gk_proto_serialize(bytes.data(), bytes.size(), &n, &p), GK_PROTO_OK);
  bytes[2 + 13] = 19;
  EXPECT_EQ(gk_proto_parse(&out, bytes.data(), n + 19), GK_PROTO_ERR_INVALID_PACKET);

  // A newer minor version may append fields: an old parser ignores them.
  p = gen.random(GK_PROTO_PKT_CMD_SET_RATE);
  ASSERT_EQ(gk_proto_serialize(bytes.data(), bytes.size(), &n, &p), GK_PROTO_OK);
  bytes[n] = 0xAB;
  bytes[n + 1] = 0xCD;
  ASSERT_EQ(gk_proto_parse(&out, bytes.data(), n + 2), GK_PROTO_OK);
  EXPECT_TRUE(same_packet(p, out));

  // Calibration chunk longer than the maximum, or than the bytes present.
  p = gen.random(GK_PROTO_PKT_CALIB_DATA);
  p.body.calib_data.length = 10;
  ASSERT_EQ(gk_proto_serialize(bytes.data(), bytes.size(), &n, &p), GK_PROTO_OK);
  bytes[2 + 10] = 0x01;
  bytes[2 + 11] = 0x01;  // length 257
  EXPECT_EQ(gk_proto_parse(&out, bytes.data(), n), GK_PROTO_ERR_INVALID_PACKET);
  bytes[2 + 10] = 11;
  bytes[2 + 11] = 0;  // 11 claimed, 10 present
  EXPECT_EQ(gk_proto_parse(&out, bytes.data(), n), GK_PROTO_ERR_TRUNCATED);

  // Device info: bad serial characters, bytes after the NUL, side, segment.
  p = gen.random(GK_PROTO_PKT_DEVICE_INFO);
  std::strcpy(p.body.device_info.serial, "GK-L-0001");
  p.body.device_info.unit_count = 2;
  p.body.device_info.protocol_minor = 1;  // the 1.2 extension: DeviceInfoUnitState tests
  ASSERT_EQ(gk_proto_serialize(bytes.data(), bytes.size(), &n, &p), GK_PROTO_OK);
  auto corrupt = [&](std::size_t at, std::uint8_t v) {
    std::array<std::uint8_t, GK_PROTO_MAX_PACKET_BYTES> copy = bytes;
    copy[2 + at] = v;
    return gk_proto_parse(&out, copy.data(), n);
  };
  EXPECT_EQ(corrupt(12 + 2, 0x07), GK_PROTO_ERR_INVALID_PACKET);  // control character
  EXPECT_EQ(corrupt(12 + 15, 'X'), GK_PROTO_ERR_INVALID_PACKET);  // text after the NUL
  EXPECT_EQ(corrupt(36, 2), GK_PROTO_ERR_INVALID_PACKET);         // side
  EXPECT_EQ(corrupt(39, 19), GK_PROTO_ERR_INVALID_PACKET);        // unit_count
  EXPECT_EQ(corrupt(39, 3), GK_PROTO_ERR_TRUNCATED);              // 3 units, 2 present
  EXPECT_EQ(corrupt(66, 18), GK_PROTO_ERR_INVALID_PACKET);        // segment 18
  ASSERT_EQ(gk_proto_parse(&out, bytes.data(), n), GK_PROTO_OK);
  EXPECT_STREQ(out.body.device_info.serial, "GK-L-0001");

  // A full 24-character serial has no NUL on the wire and still comes back terminated.
  p = gen.random(GK_PROTO_PKT_DEVICE_INFO);
  std::strcpy(p.body.device_info.serial, "ABCDEFGHIJKLMNOPQRSTUVWX");
  ASSERT_EQ(gk_proto_serialize(bytes.data(), bytes.size(), &n, &p), GK_PROTO_OK);
  ASSERT_EQ(gk_proto_parse(&out, bytes.data(), n), GK_PROTO_OK);
  EXPECT_STREQ(out.body.device_info.serial, "ABCDEFGHIJKLMNOPQRSTUVWX");
}

TEST(ProtocolCodec, UnknownTypesAndForeignVersionsParseAsUnknown) {
  gk_proto_packet out = zero_packet(GK_PROTO_PKT_ACK);
  const std::uint8_t future_cmd[] = {GK_PROTO_VERSION_MAJOR, 0xC0, 0x34, 0x12, 0x99};
  EXPECT_EQ(gk_proto_parse(&out, future_cmd, sizeof future_cmd), GK_PROTO_ERR_UNKNOWN_TYPE);
  EXPECT_EQ(out.type, GK_PROTO_PKT_UNKNOWN);
  EXPECT_EQ(out.body.unknown.type, 0xC0);
  EXPECT_EQ(out.body.unknown.has_token, 1);
  EXPECT_EQ(out.body.unknown.token, 0x1234);
  EXPECT_EQ(out.body.unknown.payload_len, 3);

  const std::uint8_t future_report[] = {GK_PROTO_VERSION_MAJOR, 0x40, 0x01};
  EXPECT_EQ(gk_proto_parse(&out, future_report, sizeof future_report), GK_PROTO_ERR_UNKNOWN_TYPE);
  EXPECT_EQ(out.body.unknown.has_token, 0);

  const std::uint8_t v2[] = {2, GK_PROTO_PKT_RAW_SAMPLES, 0, 0};
  EXPECT_EQ(gk_proto_parse(&out, v2, sizeof v2), GK_PROTO_ERR_VERSION);
  EXPECT_EQ(out.type, GK_PROTO_PKT_UNKNOWN);
  EXPECT_EQ(out.version, 2);
  EXPECT_EQ(out.body.unknown.version, 2);
  EXPECT_EQ(out.body.unknown.type, GK_PROTO_PKT_RAW_SAMPLES);

  EXPECT_EQ(gk_proto_parse(&out, v2, 1), GK_PROTO_ERR_TRUNCATED);
  EXPECT_EQ(gk_proto_parse(nullptr, v2, 4), GK_PROTO_ERR_INVALID_ARGUMENT);
}

TEST(ProtocolCodec, NegativeAndExtremeValuesSurvive) {
  gk_proto_packet p = zero_packet(GK_PROTO_PKT_CMD_TIME_SYNC);
  const std::int64_t values[] = {0, -1, INT64_MIN, INT64_MAX, -1234567890123LL};
  for (std::int64_t v : values) {
    p.body.time_sync.host_t_ns = v;
    std::array<std::uint8_t, 32> bytes{};
    std::size_t n = 0;
    ASSERT_EQ(gk_proto_serialize(bytes.data(), bytes.size(), &n, &p), GK_PROTO_OK);
    gk_proto_packet out = zero_packet(GK_PROTO_PKT_UNKNOWN);
    ASSERT_EQ(gk_proto_parse(&out, bytes.data(), n), GK_PROTO_OK);
    EXPECT_EQ(out.body.time_sync.host_t_ns, v);
  }
  // -2 as int16 is FE FF on the wire.
  gk_proto_packet raw = zero_packet(GK_PROTO_PKT_RAW_SAMPLES);
  raw.body.raw.unit_count = 1;
  raw.body.raw.units[0].accel_lsb[0] = -2;
  raw.body.raw.units[0].mag_lsb[2] = -32768;
  std::array<std::uint8_t, 64> bytes{};
  std::size_t n = 0;
  ASSERT_EQ(gk_proto_serialize(bytes.data(), bytes.size(), &n, &raw), GK_PROTO_OK);
  EXPECT_EQ(bytes[16], 0xFE);
  EXPECT_EQ(bytes[17], 0xFF);
  EXPECT_EQ(bytes[16 + 16], 0x00);
  EXPECT_EQ(bytes[16 + 17], 0x80);
}

TEST(ProtocolCodec, Q14Conversion) {
  EXPECT_EQ(gk_proto_q14_from_double(1.0), 16384);
  EXPECT_EQ(gk_proto_q14_from_double(-1.0), -16384);
  EXPECT_EQ(gk_proto_q14_from_double(0.5), 8192);
  EXPECT_EQ(gk_proto_q14_from_double(3.0), 32767);
  EXPECT_EQ(gk_proto_q14_from_double(-3.0), -32768);
  EXPECT_EQ(gk_proto_q14_from_double(std::nan("")), 0);
  EXPECT_DOUBLE_EQ(gk_proto_q14_to_double(-8192), -0.5);
  for (int q = -32768; q <= 32767; q += 97) {
    const auto v = static_cast<std::int16_t>(q);
    EXPECT_EQ(gk_proto_q14_from_double(gk_proto_q14_to_double(v)), v);
  }
}

TEST(ProtocolCodec, NamesOfResultsAndTypes) {
  EXPECT_STREQ(gk_proto_result_string(GK_PROTO_ERR_CRC), "GK_PROTO_ERR_CRC");
  EXPECT_STREQ(gk_proto_result_string(static_cast<gk_proto_result>(-99)),
               "GK_PROTO_ERR_UNRECOGNIZED");
  EXPECT_STREQ(gk_proto_packet_type_string(GK_PROTO_PKT_RAW_SAMPLES), "RAW_SAMPLES");
  EXPECT_STREQ(gk_proto_packet_type_string(0x55), "UNKNOWN");
  for (gk_proto_packet_type type : kAllTypes) {
    EXPECT_STRNE(gk_proto_packet_type_string(type), "UNKNOWN");
  }
}

}  // namespace
