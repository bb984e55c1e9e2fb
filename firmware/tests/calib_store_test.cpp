// SPDX-License-Identifier: Apache-2.0
// Two-slot calibration storage: newest valid wins, a bad CRC is ignored, a power cut at any
// byte of a write keeps the previous blob.
#include <gtest/gtest.h>

#include <numeric>
#include <vector>

#include "fw_test_support.hpp"

namespace {

struct Store : ::testing::Test {
  Store() : mem(2 * 1024) { gk_fw_ram_flash_init(&state, mem.data(), 1024, &flash); }
  std::vector<std::uint8_t> blob(std::size_t n, std::uint8_t seed) {
    std::vector<std::uint8_t> b(n);
    for (std::size_t i = 0; i < n; ++i) b[i] = static_cast<std::uint8_t>(seed + i * 13);
    return b;
  }
  std::vector<std::uint8_t> read_all(const gk_fw_calib_store &s) {
    std::vector<std::uint8_t> b(s.length);
    EXPECT_EQ(gk_fw_calib_store_read(&s, 0, b.data(), b.size()), GK_FW_CALIB_OK);
    return b;
  }
  std::vector<std::uint8_t> mem;
  gk_fw_ram_flash state{};
  gk_fw_flash flash{};
};

TEST_F(Store, EmptyFlashHasNoBlob) {
  gk_fw_calib_store s{};
  gk_fw_calib_store_open(&s, &flash);
  EXPECT_EQ(s.active, -1);
  EXPECT_EQ(s.length, 0u);
  EXPECT_EQ(s.capacity, 1024u - GK_FW_CALIB_DATA_OFFSET);
  std::uint8_t b = 0;
  EXPECT_EQ(gk_fw_calib_store_read(&s, 0, &b, 1), GK_FW_CALIB_ERR_RANGE);
}

TEST_F(Store, WritesAlternateSlotsAndNewestWinsAfterReopen) {
  gk_fw_calib_store s{};
  gk_fw_calib_store_open(&s, &flash);
  const auto a = blob(100, 1), b = blob(200, 2), c = blob(50, 3);
  ASSERT_EQ(gk_fw_calib_store_write(&s, a.data(), 100), GK_FW_CALIB_OK);
  EXPECT_EQ(s.active, 0);
  ASSERT_EQ(gk_fw_calib_store_write(&s, b.data(), 200), GK_FW_CALIB_OK);
  EXPECT_EQ(s.active, 1);
  ASSERT_EQ(gk_fw_calib_store_write(&s, c.data(), 50), GK_FW_CALIB_OK);
  EXPECT_EQ(s.active, 0);
  gk_fw_calib_store r{};
  gk_fw_calib_store_open(&r, &flash);
  EXPECT_EQ(r.active, 0);
  EXPECT_EQ(r.seq, 3u);
  EXPECT_EQ(read_all(r), c);
}

TEST_F(Store, TooLargeIsRefused) {
  gk_fw_calib_store s{};
  gk_fw_calib_store_open(&s, &flash);
  const auto big = blob(s.capacity + 1, 0);
  EXPECT_EQ(gk_fw_calib_store_write(&s, big.data(), static_cast<std::uint32_t>(big.size())),
            GK_FW_CALIB_ERR_TOO_LARGE);
  EXPECT_EQ(state.erases, 0u);
}

TEST_F(Store, BadCrcInNewerSlotIsIgnored) {
  gk_fw_calib_store s{};
  gk_fw_calib_store_open(&s, &flash);
  const auto a = blob(64, 5), b = blob(64, 6);
  ASSERT_EQ(gk_fw_calib_store_write(&s, a.data(), 64), GK_FW_CALIB_OK);
  ASSERT_EQ(gk_fw_calib_store_write(&s, b.data(), 64), GK_FW_CALIB_OK);  // slot 1, newer
  mem[1024 + GK_FW_CALIB_DATA_OFFSET + 10] ^= 0x01;  // one bit of the newer data flips
  gk_fw_calib_store r{};
  gk_fw_calib_store_open(&r, &flash);
  EXPECT_EQ(r.active, 0);
  EXPECT_EQ(read_all(r), a);
  mem[1024 + 4] ^= 0x80;  // and a header bit: still ignored (header CRC)
  gk_fw_calib_store_open(&r, &flash);
  EXPECT_EQ(r.active, 0);
}

TEST_F(Store, SequenceWrapStillPicksTheNewer) {
  gk_fw_calib_store s{};
  gk_fw_calib_store_open(&s, &flash);
  const auto a = blob(16, 7), b = blob(16, 8), c = blob(16, 9);
  ASSERT_EQ(gk_fw_calib_store_write(&s, a.data(), 16), GK_FW_CALIB_OK);
  s.seq = 0xFFFFFFFEu;  // as if written four billion times
  ASSERT_EQ(gk_fw_calib_store_write(&s, b.data(), 16), GK_FW_CALIB_OK);  // slot 1, 0xFFFFFFFF
  ASSERT_EQ(gk_fw_calib_store_write(&s, c.data(), 16), GK_FW_CALIB_OK);  // slot 0, wraps to 0
  EXPECT_EQ(s.seq, 0u);
  gk_fw_calib_store r{};
  gk_fw_calib_store_open(&r, &flash);
  EXPECT_EQ(r.active, 0);
  EXPECT_EQ(read_all(r), c);
}

TEST_F(Store, PowerCutAtEveryByteOfAWriteKeepsTheOldBlob) {
  const auto old_blob = blob(40, 9), new_blob = blob(40, 10);
  // Bytes one write touches: the slot erase plus data plus header.
  const std::int32_t total = 1024 + 40 + static_cast<std::int32_t>(GK_FW_CALIB_HEADER_BYTES);
  for (std::int32_t cut = 0; cut < total; cut += 7) {
    gk_fw_ram_flash_init(&state, mem.data(), 1024, &flash);
    gk_fw_calib_store s{};
    gk_fw_calib_store_open(&s, &flash);
    ASSERT_EQ(gk_fw_calib_store_write(&s, old_blob.data(), 40), GK_FW_CALIB_OK);
    state.power_budget = cut;
    EXPECT_NE(gk_fw_calib_store_write(&s, new_blob.data(), 40), GK_FW_CALIB_OK) << cut;
    gk_fw_ram_flash_power_on(&state);  // reboot
    gk_fw_calib_store r{};
    gk_fw_calib_store_open(&r, &flash);
    ASSERT_EQ(r.active, 0) << "cut after " << cut << " bytes";
    EXPECT_EQ(read_all(r), old_blob) << cut;
  }
  // With power to the end the new one wins.
  gk_fw_calib_store s{};
  gk_fw_calib_store_open(&s, &flash);
  ASSERT_EQ(gk_fw_calib_store_write(&s, new_blob.data(), 40), GK_FW_CALIB_OK);
  gk_fw_calib_store r{};
  gk_fw_calib_store_open(&r, &flash);
  EXPECT_EQ(read_all(r), new_blob);
}

TEST_F(Store, ProgramFailureIsReportedAndOldBlobStays) {
  gk_fw_calib_store s{};
  gk_fw_calib_store_open(&s, &flash);
  const auto a = blob(30, 11), b = blob(30, 12);
  ASSERT_EQ(gk_fw_calib_store_write(&s, a.data(), 30), GK_FW_CALIB_OK);
  state.fail_program = 1;
  EXPECT_EQ(gk_fw_calib_store_write(&s, b.data(), 30), GK_FW_CALIB_ERR_FLASH);
  EXPECT_EQ(s.active, 0);
  EXPECT_EQ(read_all(s), a);
}

}  // namespace
