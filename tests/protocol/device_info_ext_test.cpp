// SPDX-License-Identifier: Apache-2.0
// DEVICE_INFO's protocol 1.2 unit-state extension (docs/protocol.md "DEVICE_INFO (0x01)",
// "Unit-state extension"): round trip, both directions of minor-version compatibility, and
// truncated or invalid extensions refused with a clear error.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <vector>

#include "protocol/gk_protocol.h"
#include "protocol/proto_test_util.hpp"

namespace {

using gk::protocol_test::same_packet;
using gk::protocol_test::zero_packet;
using Bytes = std::vector<std::uint8_t>;

void put16(Bytes &b, std::uint16_t v) {
  b.push_back(static_cast<std::uint8_t>(v));
  b.push_back(static_cast<std::uint8_t>(v >> 8));
}
void put32(Bytes &b, std::uint32_t v) {
  put16(b, static_cast<std::uint16_t>(v));
  put16(b, static_cast<std::uint16_t>(v >> 16));
}

// A DEVICE_INFO packet as a protocol 1.1 firmware sends it, written from the field table of
// docs/protocol.md (not by the encoder): two units, segments 2 and 6.
Bytes device_info_v1_1_bytes(std::uint8_t minor) {
  Bytes b = {GK_PROTO_VERSION_MAJOR, GK_PROTO_PKT_DEVICE_INFO};
  b.push_back(1);      // protocol_major
  b.push_back(minor);  // protocol_minor
  put16(b, 0x1234);    // token
  b.push_back(2);      // firmware 2.3.4
  b.push_back(3);
  put16(b, 4);
  put32(b, 0xCAFE0001u);  // hardware_id
  const char serial[] = "GK-R-0042";
  for (int i = 0; i < GK_PROTO_SERIAL_MAX; ++i) {
    b.push_back(i < 9 ? static_cast<std::uint8_t>(serial[i]) : 0);
  }
  b.push_back(1);  // side right
  b.push_back(0);  // raw
  b.push_back(GK_PROTO_INFO_CALIB_STORED);
  b.push_back(2);  // unit_count
  put16(b, 100);
  put16(b, 1000);
  put16(b, 2000);
  put16(b, 16);
  put16(b, 4912);
  put32(b, 60975610u);
  put32(b, 488281u);
  put32(b, 150000000u);
  put32(b, 4096u);
  for (int v : {2, 0, 2, 6, 2, 0})
    b.push_back(static_cast<std::uint8_t>(v));  // (segment, bus, cs) x 2
  return b;
}

// The same glove as protocol 1.2 firmware describes it: a refused blob, one unit's ASA.
gk_proto_device_info info_v1_2() {
  gk_proto_device_info d{};
  d.protocol_major = 1;
  d.protocol_minor = 2;
  d.token = 0x1234;
  d.firmware_major = 2;
  d.firmware_minor = 3;
  d.firmware_patch = 4;
  d.hardware_id = 0xCAFE0001u;
  std::strcpy(d.serial, "GK-R-0042");
  d.side = 1;
  d.mode = 0;
  d.flags = GK_PROTO_INFO_CALIB_STORED;
  d.unit_count = 2;
  d.sample_rate_hz = 100;
  d.max_sample_rate_hz = 1000;
  d.gyro_range_dps = 2000;
  d.accel_range_g = 16;
  d.mag_range_uT = 4912;
  d.gyro_scale_ndps_per_lsb = 60975610u;
  d.accel_scale_ng_per_lsb = 488281u;
  d.mag_scale_nuT_per_lsb = 150000000u;
  d.calib_capacity_bytes = 4096u;
  d.units[0] = {2, 0, 2};
  d.units[1] = {6, 2, 0};
  d.calib_problem = {11, 6, 3, 0x1A2B3C4Du};  // NOT_POSITIVE_DEFINITE, unit 6, mag
  d.unit_state[0] = {
      {0xB0, 0xB1, 0xA5}, GK_PROTO_UNIT_STATE_ASA_VALID, GK_PROTO_UNIT_CALIB_BLOB_REFUSED};
  d.unit_state[1] = {{0, 0, 0}, 0, GK_PROTO_UNIT_CALIB_BLOB_REFUSED};  // AK8963 missing
  return d;
}

Bytes serialize(const gk_proto_device_info &d) {
  gk_proto_packet p = zero_packet(GK_PROTO_PKT_DEVICE_INFO);
  p.body.device_info = d;
  std::array<std::uint8_t, GK_PROTO_MAX_PACKET_BYTES> out{};
  std::size_t n = 0;
  EXPECT_EQ(gk_proto_serialize(out.data(), out.size(), &n, &p), GK_PROTO_OK);
  return Bytes(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n));
}

gk_proto_result parse(const Bytes &b, gk_proto_packet &out) {
  return gk_proto_parse(&out, b.data(), b.size());
}

TEST(ProtocolDeviceInfoExt, RoundTripsAndHasTheSpecifiedLayout) {
  const gk_proto_device_info d = info_v1_2();
  const Bytes b = serialize(d);
  ASSERT_EQ(b.size(), 2u + GK_PROTO_DEVICE_INFO_PAYLOAD_BYTES_V1_2(2));
  ASSERT_EQ(b.size(), 2u + 66u + 6u + 7u + 10u);
  // The extension after the topology (payload offset 72 = packet offset 74), as in the table.
  const Bytes ext(b.begin() + 74, b.end());
  const Bytes want = {11,   6,    3,    0x4D,
                      0x3C, 0x2B, 0x1A,  // calib_problem
                      0xB0, 0xB1, 0xA5, GK_PROTO_UNIT_STATE_ASA_VALID,
                      3,  // unit 0
                      0,    0,    0,    0,
                      3};  // unit 1
  EXPECT_EQ(ext, want);
  gk_proto_packet out = zero_packet(GK_PROTO_PKT_UNKNOWN);
  ASSERT_EQ(parse(b, out), GK_PROTO_OK);
  gk_proto_packet in = zero_packet(GK_PROTO_PKT_DEVICE_INFO);
  in.version = GK_PROTO_VERSION_MAJOR;
  in.body.device_info = d;
  EXPECT_TRUE(same_packet(in, out));
  EXPECT_TRUE(gk_proto_device_info_has_unit_state(&out.body.device_info));
  EXPECT_EQ(out.body.device_info.unit_state[0].mag_asa[2], 0xA5);
  EXPECT_EQ(out.body.device_info.calib_problem.offset, 0x1A2B3C4Du);
}

// New host, old device: a 1.1 packet (written from the spec) decodes, without the extension.
TEST(ProtocolDeviceInfoExt, NewHostDecodesOldMinorPackets) {
  for (const std::uint8_t minor : {std::uint8_t{0}, std::uint8_t{1}}) {
    const Bytes b = device_info_v1_1_bytes(minor);
    gk_proto_packet out = zero_packet(GK_PROTO_PKT_UNKNOWN);
    std::memset(&out.body.device_info.unit_state, 0x5A, sizeof out.body.device_info.unit_state);
    ASSERT_EQ(parse(b, out), GK_PROTO_OK) << int(minor);
    const gk_proto_device_info &d = out.body.device_info;
    EXPECT_FALSE(gk_proto_device_info_has_unit_state(&d));
    EXPECT_STREQ(d.serial, "GK-R-0042");
    EXPECT_EQ(d.unit_count, 2);
    EXPECT_EQ(d.units[1].segment, 6);
    // Nothing of the extension is made up: all zero (no ASA, no refusal known).
    EXPECT_EQ(d.calib_problem.status, 0);
    EXPECT_EQ(d.unit_state[0].flags, 0);
    EXPECT_EQ(d.unit_state[0].mag_asa[0], 0);
    // And the encoder writes exactly these bytes for such a device (a 1.1 simulator).
    gk_proto_device_info again = d;
    EXPECT_EQ(serialize(again), b);
  }
  // A 1.1 packet with bytes after its topology (garbage, or a field of no minor we know) is
  // still 1.1: those bytes are ignored, not read as the extension.
  Bytes b = device_info_v1_1_bytes(1);
  for (int i = 0; i < 17; ++i) b.push_back(0xEE);
  gk_proto_packet out = zero_packet(GK_PROTO_PKT_UNKNOWN);
  ASSERT_EQ(parse(b, out), GK_PROTO_OK);
  EXPECT_EQ(out.body.device_info.calib_problem.status, 0);
}

// Old host, new device: a 1.1 host reads the fixed part and the topology (66 + 3n bytes) and
// ignores what follows (docs/protocol.md "Versioning"). So the 1.2 packet must begin with
// exactly the bytes a 1.1 firmware sends, and a 1.1 parse of it (the same code path without the
// extension: the minor byte set to 1) must give the same fields, and the frame must fit a 1.1
// decoder's buffer.
TEST(ProtocolDeviceInfoExt, OldHostDecodesNewPackets) {
  const Bytes v12 = serialize(info_v1_2());
  Bytes v11 = device_info_v1_1_bytes(2);  // same glove; its minor byte says 2
  ASSERT_LT(v11.size(), v12.size());
  EXPECT_TRUE(std::equal(v11.begin(), v11.end(), v12.begin()));
  Bytes as_old = v12;
  as_old[3] = 1;  // protocol_minor as a 1.1 parser treats it: fields it knows, the rest ignored
  gk_proto_packet old_view = zero_packet(GK_PROTO_PKT_UNKNOWN);
  ASSERT_EQ(parse(as_old, old_view), GK_PROTO_OK);
  gk_proto_packet new_view = zero_packet(GK_PROTO_PKT_UNKNOWN);
  ASSERT_EQ(parse(v12, new_view), GK_PROTO_OK);
  new_view.body.device_info.protocol_minor = 1;
  EXPECT_TRUE(same_packet(old_view, new_view));
  // The largest 1.2 DEVICE_INFO (18 units) is one frame of the 1.1 limits.
  gk_proto_device_info big = info_v1_2();
  big.unit_count = GK_PROTO_MAX_UNITS;
  for (std::uint8_t u = 0; u < GK_PROTO_MAX_UNITS; ++u) big.units[u] = {u, 0, 0};
  gk_proto_packet p = zero_packet(GK_PROTO_PKT_DEVICE_INFO);
  p.body.device_info = big;
  std::array<std::uint8_t, GK_PROTO_MAX_FRAME_BYTES> frame{};
  std::size_t n = 0;
  ASSERT_EQ(gk_proto_encode(frame.data(), frame.size(), &n, &p), GK_PROTO_OK);
  EXPECT_LE(n, 2u + 219u + 4u + 1u + 1u);  // 227: packet 219, CRC, COBS 1, two delimiters
  gk_proto_decoder dec;
  gk_proto_decoder_init(&dec);
  const std::uint8_t *bytes = frame.data();
  std::size_t len = n;
  gk_proto_packet got = zero_packet(GK_PROTO_PKT_UNKNOWN);
  ASSERT_EQ(gk_proto_decoder_next(&dec, &bytes, &len, &got), 1);
  EXPECT_TRUE(same_packet(
      [&] {
        gk_proto_packet q = p;
        q.version = GK_PROTO_VERSION_MAJOR;
        return q;
      }(),
      got));
}

TEST(ProtocolDeviceInfoExt, TruncatedExtensionIsRefused) {
  const Bytes full = serialize(info_v1_2());
  const std::size_t v11_len = 2u + GK_PROTO_DEVICE_INFO_PAYLOAD_BYTES_V1_1(2);
  for (std::size_t n = v11_len; n < full.size(); ++n) {
    const Bytes cut(full.begin(), full.begin() + static_cast<std::ptrdiff_t>(n));
    gk_proto_packet out = zero_packet(GK_PROTO_PKT_UNKNOWN);
    EXPECT_EQ(parse(cut, out), GK_PROTO_ERR_TRUNCATED) << n;
  }
  // Through the decoder the frame is counted as malformed and not delivered.
  std::array<std::uint8_t, GK_PROTO_MAX_FRAME_BYTES> frame{};
  std::size_t n = 0;
  ASSERT_EQ(gk_proto_frame(frame.data(), frame.size(), &n, full.data(), full.size() - 1),
            GK_PROTO_OK);
  gk_proto_decoder dec;
  gk_proto_decoder_init(&dec);
  const std::uint8_t *bytes = frame.data();
  std::size_t len = n;
  gk_proto_packet got = zero_packet(GK_PROTO_PKT_UNKNOWN);
  EXPECT_EQ(gk_proto_decoder_next(&dec, &bytes, &len, &got), 0);
  EXPECT_EQ(dec.stats.malformed, 1u);
  // A later minor may append after the extension: ignored.
  Bytes longer = full;
  longer[3] = 3;
  longer.push_back(0x42);
  gk_proto_packet out = zero_packet(GK_PROTO_PKT_UNKNOWN);
  ASSERT_EQ(parse(longer, out), GK_PROTO_OK);
  EXPECT_EQ(out.body.device_info.unit_state[0].mag_asa[0], 0xB0);
}

TEST(ProtocolDeviceInfoExt, InvalidProblemUnitIsRefusedBothWays) {
  gk_proto_device_info d = info_v1_2();
  Bytes b = serialize(d);
  const std::size_t unit_at = 2u + GK_PROTO_DEVICE_INFO_PAYLOAD_BYTES_V1_1(2) + 1u;
  gk_proto_packet out = zero_packet(GK_PROTO_PKT_UNKNOWN);
  for (const int bad_unit : {18, 19, 0x80, 0xFE}) {
    const auto bad = static_cast<std::uint8_t>(bad_unit);
    b[unit_at] = bad;
    EXPECT_EQ(parse(b, out), GK_PROTO_ERR_INVALID_PACKET) << int(bad);
    d.calib_problem.unit = bad;
    gk_proto_packet p = zero_packet(GK_PROTO_PKT_DEVICE_INFO);
    p.body.device_info = d;
    std::array<std::uint8_t, GK_PROTO_MAX_PACKET_BYTES> buf{};
    std::size_t n = 0;
    EXPECT_EQ(gk_proto_serialize(buf.data(), buf.size(), &n, &p), GK_PROTO_ERR_INVALID_PACKET);
  }
  b[unit_at] = GK_PROTO_CALIB_PROBLEM_NO_UNIT;  // a header problem: no unit
  EXPECT_EQ(parse(b, out), GK_PROTO_OK);
  // Without a refusal the other fields mean nothing and are not checked (a sender that zeroes
  // its struct sends unit 0).
  b[unit_at - 1] = 0;
  b[unit_at] = 0x77;
  EXPECT_EQ(parse(b, out), GK_PROTO_OK);
  // Unknown unit flags and calib states (a later minor's) pass through.
  b[b.size() - 1] = 9;
  b[b.size() - 2] = 0xF0;
  ASSERT_EQ(parse(b, out), GK_PROTO_OK);
  EXPECT_EQ(out.body.device_info.unit_state[1].calib, 9);
  EXPECT_EQ(out.body.device_info.unit_state[1].flags, 0xF0);
}

}  // namespace
