// SPDX-License-Identifier: Apache-2.0
// The SDK's calibration blob (docs/formats.md "Calibration blob (device copy)") in the
// firmware's store: the golden blob that the SDK's encoder writes (tests/store/data/
// calibration_blob_v1.bin, kept byte-identical to the encoder's output by the SDK's
// CalibrationBlob.GoldenBlobForTheFirmwareTest) goes in through CMD_WRITE_CALIB chunks and
// COMMIT, lands in the fake flash and comes back whole through CMD_READ_CALIB, also after a
// reboot and after a power cut during the next commit. The firmware moves the blob as opaque
// bytes; the envelope check here only proves that what it stores is the documented format.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <vector>

#include "fw_test_support.hpp"

namespace {

using gk::fw::test::plain;
using gk::fw::test::Rig;
using Bytes = std::vector<std::uint8_t>;

Bytes golden_blob() {
  std::ifstream in(GK_FW_SDK_GOLDEN_BLOB, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::uint32_t get32(const Bytes &b, std::size_t at) {
  return static_cast<std::uint32_t>(b[at]) | (static_cast<std::uint32_t>(b[at + 1]) << 8) |
         (static_cast<std::uint32_t>(b[at + 2]) << 16) |
         (static_cast<std::uint32_t>(b[at + 3]) << 24);
}

// The chunks the SDK's device_copy.cpp sends: 256 bytes at increasing offsets, COMMIT on the
// last. Returns the reply to each chunk.
std::vector<gk_proto_packet> write_blob(Rig &rig, const Bytes &blob, std::uint16_t token) {
  std::vector<gk_proto_packet> replies;
  std::uint32_t offset = 0;
  do {
    const auto n = static_cast<std::uint16_t>(
        std::min<std::size_t>(GK_PROTO_CALIB_CHUNK_MAX, blob.size() - offset));
    gk_proto_packet c{};
    c.type = GK_PROTO_PKT_CMD_WRITE_CALIB;
    c.body.write_calib.token = token++;
    c.body.write_calib.offset = offset;
    c.body.write_calib.total_length = static_cast<std::uint32_t>(blob.size());
    c.body.write_calib.length = n;
    c.body.write_calib.flags = offset + n == blob.size() ? GK_PROTO_CALIB_COMMIT : 0;
    std::copy_n(blob.data() + offset, n, c.body.write_calib.data);
    const auto r = rig.command(c);
    EXPECT_EQ(r.size(), 1u);
    if (r.empty()) break;
    replies.push_back(r[0]);
    if (r[0].type != GK_PROTO_PKT_ACK) break;
    offset += n;
  } while (offset < blob.size());
  return replies;
}

// The reading side of device_copy.cpp: chunks until CALIB_DATA's total_length.
Bytes read_blob(Rig &rig, std::uint16_t token) {
  Bytes back;
  std::uint32_t total = 1;
  while (back.size() < total) {
    gk_proto_packet rd{};
    rd.type = GK_PROTO_PKT_CMD_READ_CALIB;
    rd.body.read_calib = {token++, static_cast<std::uint32_t>(back.size()),
                          GK_PROTO_CALIB_CHUNK_MAX};
    const auto r = rig.command(rd);
    EXPECT_EQ(r.size(), 1u);
    if (r.size() != 1 || r[0].type != GK_PROTO_PKT_CALIB_DATA) return {};
    const gk_proto_calib_data &d = r[0].body.calib_data;
    total = d.total_length;
    if (total == 0 || d.length == 0) break;
    back.insert(back.end(), d.data, d.data + d.length);
  }
  return back;
}

std::uint8_t info_flags(Rig &rig) {
  const auto r = rig.command(plain(GK_PROTO_PKT_CMD_GET_INFO, 900));
  EXPECT_EQ(r.size(), 1u);
  return r.empty() ? 0 : r[0].body.device_info.flags;
}

struct CalibBlob : ::testing::Test {
  CalibBlob() {
    rig.boot();
    rig.take();
  }
  Rig rig;
};

TEST_F(CalibBlob, GoldenBlobIsTheDocumentedFormat) {
  const Bytes blob = golden_blob();
  ASSERT_GE(blob.size(), 16u) << GK_FW_SDK_GOLDEN_BLOB;
  EXPECT_EQ(blob[0], 'G');
  EXPECT_EQ(blob[1], 'K');
  EXPECT_EQ(blob[2], 'C');
  EXPECT_EQ(blob[3], 'L');
  EXPECT_EQ(blob[4], 1) << "format major version";
  EXPECT_EQ(get32(blob, 8), blob.size());
  // CRC-32C (the protocol's) over every byte but the CRC field at 12..15.
  const std::uint32_t head = gk_proto_crc32c(0, blob.data(), 12);
  EXPECT_EQ(gk_proto_crc32c(head, blob.data() + 16, blob.size() - 16), get32(blob, 12));
  EXPECT_LE(blob.size(), GK_FW_CALIB_CAPACITY);
  // The serial in the body is this device's (Rig::boot's identity).
  ASSERT_EQ(blob[17], 12);
  EXPECT_EQ(std::string(blob.begin() + 18, blob.begin() + 30), "GK-HOST-TEST");
}

TEST_F(CalibBlob, SdkBlobIsCommittedToFlashAndReadBackWhole) {
  const Bytes blob = golden_blob();
  ASSERT_FALSE(blob.empty());
  EXPECT_EQ(info_flags(rig) & GK_PROTO_INFO_CALIB_STORED, 0);
  const auto replies = write_blob(rig, blob, 1);
  ASSERT_EQ(replies.size(),
            (blob.size() + GK_PROTO_CALIB_CHUNK_MAX - 1) / GK_PROTO_CALIB_CHUNK_MAX);
  for (const auto &r : replies) ASSERT_EQ(r.type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(rig.dev.calib.length, blob.size());
  EXPECT_NE(info_flags(rig) & GK_PROTO_INFO_CALIB_STORED, 0);
  EXPECT_EQ(read_blob(rig, 100), blob);

  // In the fake flash: one slot holds exactly these bytes after its 32-byte slot header.
  const auto slot = static_cast<std::size_t>(rig.dev.calib.active);
  const std::uint8_t *data = rig.flash_mem.data() + slot * 8192 + GK_FW_CALIB_DATA_OFFSET;
  EXPECT_TRUE(std::equal(blob.begin(), blob.end(), data));

  rig.boot();  // reboot: the blob comes back from flash, and the hello says so
  const auto hello = rig.take();
  ASSERT_EQ(hello.size(), 1u);
  EXPECT_NE(hello[0].body.device_info.flags & GK_PROTO_INFO_CALIB_STORED, 0);
  EXPECT_EQ(read_blob(rig, 200), blob);
}

TEST_F(CalibBlob, PowerCutDuringTheNextCommitKeepsTheSdkBlob) {
  const Bytes blob = golden_blob();
  ASSERT_FALSE(blob.empty());
  for (const auto &r : write_blob(rig, blob, 1)) ASSERT_EQ(r.type, GK_PROTO_PKT_ACK);
  Bytes next = blob;
  next[40] ^= 0x5A;  // another calibration (its CRC no longer matches: the firmware does not care)
  rig.flash_state.power_budget = 1000;  // the supply drops 1000 bytes into the commit
  const auto replies = write_blob(rig, next, 50);
  ASSERT_FALSE(replies.empty());
  EXPECT_EQ(replies.back().type, GK_PROTO_PKT_NACK);
  EXPECT_EQ(replies.back().body.nack.reason, GK_PROTO_NACK_STORAGE_ERROR);
  gk_fw_ram_flash_power_on(&rig.flash_state);
  rig.boot();
  rig.take();
  EXPECT_EQ(read_blob(rig, 300), blob);
}

TEST_F(CalibBlob, AnEmptyCommitClearsTheCopy) {
  const Bytes blob = golden_blob();
  ASSERT_FALSE(blob.empty());
  for (const auto &r : write_blob(rig, blob, 1)) ASSERT_EQ(r.type, GK_PROTO_PKT_ACK);
  const auto replies = write_blob(rig, Bytes{}, 60);  // what clear_device_copy sends
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0].type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(info_flags(rig) & GK_PROTO_INFO_CALIB_STORED, 0) << "length 0 is no blob";
  EXPECT_TRUE(read_blob(rig, 70).empty());
  rig.boot();
  const auto hello = rig.take();
  ASSERT_EQ(hello.size(), 1u);
  EXPECT_EQ(hello[0].body.device_info.flags & GK_PROTO_INFO_CALIB_STORED, 0);
}

}  // namespace
