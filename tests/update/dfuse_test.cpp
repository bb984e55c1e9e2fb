// SPDX-License-Identifier: Apache-2.0
// The DfuSe client against the simulated STM32F405 bootloader: a full run (erase only the sectors
// the image covers, write, read back, leave), the bwPollTimeout waits, the memory layout, the
// .dfu file (checked by dfu-suffix and dfu-util when installed), and faults: a stall, an error
// status, a disconnect mid-download, a bad read-back. After each fault the device is still in its
// bootloader and a second run completes.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <sys/wait.h>
#include <unistd.h>

#include "update/bytes.hpp"
#include "update/dfu_file.hpp"
#include "update/dfuse.hpp"
#include "update/dfuse_sim.hpp"
#include "util/error.hpp"

namespace gk::update {
namespace {

using test::DfuseSimDevice;
using test::SimFaults;

constexpr std::uint32_t kBase = 0x08000000u;

std::vector<std::uint8_t> firmware(std::size_t n) {
  std::vector<std::uint8_t> p(n);
  for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<std::uint8_t>((i * 13) ^ (i >> 8));
  return p;
}

bool flash_holds(const DfuseSimDevice &dev, const std::vector<std::uint8_t> &payload) {
  return std::equal(payload.begin(), payload.end(), dev.flash().begin());
}

TEST(Dfuse, ProgramsVerifiesAndLeaves) {
  DfuseSimDevice dev;
  // 40 000 bytes: sectors 0-2 (16 KiB each); sector 3 and the calibration sector 10 stay.
  const auto payload = firmware(40000);
  std::vector<std::pair<int, std::uint64_t>> seen;
  DfuseOptions o;
  o.progress = [&](Phase p, std::uint64_t done, std::uint64_t total) {
    seen.emplace_back(static_cast<int>(p), done);
    EXPECT_LE(done, total);
  };
  DfuseError e;
  auto usb = dev.connect();
  ASSERT_TRUE(dfuse_program(*usb, payload, kBase, o, e)) << e.message;
  EXPECT_TRUE(flash_holds(dev, payload));
  EXPECT_EQ(dev.erases(), 3);
  EXPECT_TRUE(dev.untouched_outside(kBase, kBase + 3 * 16384));
  // Bytes 40000.. of sector 2 were erased and not written.
  EXPECT_EQ(dev.flash()[40000], 0xFF);
  EXPECT_TRUE(dev.left_dfu());
  EXPECT_EQ(dev.jump_address(), kBase);
  // The client waited each bwPollTimeout the device asked for: 3 sector erases of 250 ms and
  // 21 block writes of 10 ms (bytes 8.. in 20 blocks, then the first 8), plus 1 ms per command.
  EXPECT_GE(dev.waited_ms(), 3u * 250u + 21u * 10u);
  EXPECT_LT(dev.waited_ms(), 3u * 250u + 21u * 10u + 20u);
  // Progress: erase, download and verify each reach their total, in this order, then leave.
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back().first, static_cast<int>(Phase::Leave));
  bool erase_done = false, download_done = false, verify_done = false;
  int last_phase = 0;
  for (const auto &[phase, done] : seen) {
    EXPECT_GE(phase, last_phase);
    last_phase = phase;
    erase_done |= phase == static_cast<int>(Phase::Erase) && done == 3 * 16384;
    // Write and verify count the bytes after the vector table (the first 8 go with the leave).
    download_done |= phase == static_cast<int>(Phase::Download) && done == payload.size() - 8;
    verify_done |= phase == static_cast<int>(Phase::Verify) && done == payload.size() - 8;
  }
  EXPECT_TRUE(erase_done && download_done && verify_done);
}

// The order of the writes: everything after the first 8 bytes, its read-back, then the first 8
// bytes (stack pointer and reset vector) and theirs. A power cut anywhere before leaves a board
// that locks up at reset instead of running a half image.
TEST(Dfuse, VectorTableIsWrittenLast) {
  const auto payload = firmware(10000);  // 5 blocks after the vector table, then 1
  for (int cut = 0; cut <= 5; ++cut) {
    DfuseSimDevice dev;
    SimFaults f;
    f.power_cut = test::PowerCut::Program;
    f.power_cut_index = cut;
    dev.set_faults(f);
    DfuseError e;
    auto usb = dev.connect();
    EXPECT_FALSE(dfuse_program(*usb, payload, kBase, {}, e));
    EXPECT_TRUE(e.device_gone);
    EXPECT_EQ(get_u32(dev.flash().data() + 4), 0xFFFFFFFFu) << cut;
    EXPECT_EQ(dev.power_up(false), test::Runs::Nothing) << cut;
  }
  // Cut at the read-back of the vector table: written, and the board starts the image.
  auto booting = payload;
  DfuseSimDevice::put_vector_table(booting);
  DfuseSimDevice dev;
  SimFaults f;
  f.power_cut = test::PowerCut::ReadBack;
  f.power_cut_index = 5;  // the 6th UPLOAD: the vector table's
  dev.set_faults(f);
  DfuseError e;
  auto usb = dev.connect();
  EXPECT_FALSE(dfuse_program(*usb, booting, kBase, {}, e));
  EXPECT_EQ(e.reached, Reached::Written);
  EXPECT_EQ(dev.power_up(false), test::Runs::Firmware);
  EXPECT_TRUE(flash_holds(dev, booting));
}

TEST(Dfuse, LargeImageUsesTheBigSectors) {
  DfuseSimDevice dev;
  const auto payload = firmware(200000);  // sectors 0-5: 4 x 16 KiB + 64 KiB + 128 KiB
  DfuseError e;
  auto usb = dev.connect();
  ASSERT_TRUE(dfuse_program(*usb, payload, kBase, {}, e)) << e.message;
  EXPECT_TRUE(flash_holds(dev, payload));
  EXPECT_EQ(dev.erases(), 6);
  EXPECT_TRUE(dev.untouched_outside(kBase, kBase + 0x40000));
}

TEST(Dfuse, StallThenSecondRunCompletes) {
  DfuseSimDevice dev;
  const auto payload = firmware(20000);
  SimFaults f;
  f.stall_at_transfer = 12;  // during the erase of sector 1
  dev.set_faults(f);
  DfuseError e;
  {
    auto usb = dev.connect();
    EXPECT_FALSE(dfuse_program(*usb, payload, kBase, {}, e));
    EXPECT_NE(e.message.find("stalled"), std::string::npos) << e.message;
  }
  EXPECT_FALSE(dev.left_dfu());
  EXPECT_EQ(dev.state(), kDfuError);
  EXPECT_EQ(dev.status(), kErrStalledPkt);
  dev.set_faults({});
  auto usb = dev.connect();
  ASSERT_TRUE(dfuse_program(*usb, payload, kBase, {}, e)) << e.message;
  EXPECT_TRUE(flash_holds(dev, payload));
  EXPECT_TRUE(dev.left_dfu());
}

TEST(Dfuse, ErrorStatusThenSecondRunCompletes) {
  DfuseSimDevice dev;
  const auto payload = firmware(20000);
  SimFaults f;
  f.error_at_block = 4;
  dev.set_faults(f);
  DfuseError e;
  {
    auto usb = dev.connect();
    EXPECT_FALSE(dfuse_program(*usb, payload, kBase, {}, e));
    EXPECT_NE(e.message.find("errPROG"), std::string::npos) << e.message;
    EXPECT_NE(e.message.find("block 4"), std::string::npos) << e.message;
  }
  EXPECT_FALSE(dev.left_dfu());
  EXPECT_EQ(dev.state(), kDfuError);
  dev.set_faults({});
  auto usb = dev.connect();
  ASSERT_TRUE(dfuse_program(*usb, payload, kBase, {}, e)) << e.message;
  EXPECT_TRUE(flash_holds(dev, payload));
  EXPECT_TRUE(dev.left_dfu());
}

TEST(Dfuse, DisconnectMidDownloadThenSecondRunCompletes) {
  DfuseSimDevice dev;
  const auto payload = firmware(20000);
  SimFaults f;
  f.disconnect_at_transfer = 30;  // after the erases, among the block writes
  dev.set_faults(f);
  DfuseError e;
  {
    auto usb = dev.connect();
    EXPECT_FALSE(dfuse_program(*usb, payload, kBase, {}, e));
    EXPECT_NE(e.message.find("disconnected"), std::string::npos) << e.message;
    EXPECT_NE(e.message.find("download block"), std::string::npos) << e.message;
  }
  EXPECT_FALSE(dev.connected());
  EXPECT_FALSE(dev.left_dfu());
  EXPECT_FALSE(flash_holds(dev, payload));  // half written
  dev.set_faults({});
  auto usb = dev.connect();  // re-enumerated, still the bootloader
  ASSERT_TRUE(dfuse_program(*usb, payload, kBase, {}, e)) << e.message;
  EXPECT_TRUE(flash_holds(dev, payload));
  EXPECT_TRUE(dev.left_dfu());
}

TEST(Dfuse, ReadBackMismatchIsReportedAndNotLeft) {
  DfuseSimDevice dev;
  const auto payload = firmware(5000);
  SimFaults f;
  f.flip_bit_when_writing = true;
  dev.set_faults(f);
  DfuseError e;
  auto usb = dev.connect();
  EXPECT_FALSE(dfuse_program(*usb, payload, kBase, {}, e));
  EXPECT_TRUE(e.verify_mismatch);
  // The first byte written is the first after the vector table, which is never written then.
  EXPECT_NE(e.message.find("0x08000008"), std::string::npos) << e.message;
  EXPECT_EQ(get_u32(dev.flash().data() + 4), 0xFFFFFFFFu);
  EXPECT_EQ(dev.boot_from_flash(), test::Runs::Nothing);
  EXPECT_FALSE(dev.left_dfu());  // never jump into an image that was not written right
  dev.set_faults({});
  auto again = dev.connect();
  ASSERT_TRUE(dfuse_program(*again, payload, kBase, {}, e)) << e.message;
  EXPECT_TRUE(dev.left_dfu());
}

TEST(Dfuse, ImageOutsideTheFlashIsRefusedBeforeAnyTransfer) {
  DfuseSimDevice dev;
  DfuseError e;
  auto usb = dev.connect();
  EXPECT_FALSE(dfuse_program(*usb, firmware(64), 0x08100000u - 32, {}, e));
  EXPECT_NE(e.message.find("not in the device's flash"), std::string::npos) << e.message;
  EXPECT_EQ(dev.transfers(), 0);
}

TEST(Dfuse, MemoryLayout) {
  const auto s = parse_memory_layout("@Internal Flash  /0x08000000/04*016Kg,01*064Kg,07*128Kg");
  ASSERT_EQ(s.size(), 12u);
  EXPECT_EQ(s[0].address, 0x08000000u);
  EXPECT_EQ(s[0].size, 16384u);
  EXPECT_EQ(s[4].address, 0x08010000u);
  EXPECT_EQ(s[4].size, 65536u);
  EXPECT_EQ(s[11].address, 0x080E0000u);
  EXPECT_TRUE(s[11].erasable && s[11].writable);
  const auto ob = parse_memory_layout("@Option Bytes  /0x1FFFC000/01*016 e");
  ASSERT_EQ(ob.size(), 1u);
  EXPECT_FALSE(ob[0].erasable);  // 'e': readable and writable
  EXPECT_TRUE(ob[0].writable);
  for (const char *bad :
       {"", "Internal", "@x", "@x /zz/1*1Kg", "@x /0x0/1*1Kz", "@x /0x0/*1Kg", "@x /0x0/1*1K"}) {
    EXPECT_THROW(parse_memory_layout(bad), util::Error) << bad;
  }
}

// Found by the gkfw fuzz target: std::stoul took a sign, and SIZE * unit wrapped past the 4 GiB
// check, so a bootloader's string could describe one sector of ~4 GiB (erase and write over the
// calibration slots and beyond) or a sector of 0 bytes.
TEST(Dfuse, MemoryLayoutRefusesSignsAndWrappingSizes) {
  for (const char *bad :
       {"@Internal Flash  /0x08000000/01*-64g",
        "@Internal Flash  /0x08000000/01*18014398509481984Kg",
        "@Internal Flash  /0x08000000/-1*16Kg", "@x /0x08000000/01* 16Kg",
        "@x /-0x08000000/01*16Kg", "@x /0x08000000/01*4194304Kg", "@x /0xF0001000/01*256Mg",
        "@x /0x100000000/01*1Kg", "@x /0x08000000/4097*1Kg"}) {
    EXPECT_THROW(parse_memory_layout(bad), util::Error) << bad;
  }
  // The largest sector that fits, ending exactly at 4 GiB, is still a layout.
  const auto top = parse_memory_layout("@x /0xFFFFF000/01*4Kg");
  ASSERT_EQ(top.size(), 1u);
  EXPECT_EQ(top[0].size, 4096u);
  // A message never carries the device's raw bytes.
  try {
    parse_memory_layout(std::string("@x\x1b[2J /zz/1*1Kg"));
    FAIL() << "accepted";
  } catch (const util::Error &e) {
    EXPECT_EQ(std::string(e.what()).find('\x1b'), std::string::npos) << e.what();
  }
}

TEST(DfuFile, LayoutAndCrc) {
  const auto payload = firmware(1000);
  const auto f = write_dfuse_file(payload, kBase);
  ASSERT_EQ(f.size(), 11u + 274u + 8u + payload.size() + 16u);
  EXPECT_EQ(std::string(f.begin(), f.begin() + 5), "DfuSe");
  EXPECT_EQ(get_u32(f.data() + 6), f.size() - 16);
  EXPECT_EQ(std::string(f.begin() + 11, f.begin() + 17), "Target");
  EXPECT_EQ(get_u32(f.data() + 11 + 266), 8u + payload.size());
  EXPECT_EQ(get_u32(f.data() + 285), kBase);
  EXPECT_EQ(get_u32(f.data() + 289), payload.size());
  const std::size_t s = f.size() - 16;
  EXPECT_EQ(get_u16(f.data() + s + 2), 0xDF11);
  EXPECT_EQ(get_u16(f.data() + s + 4), 0x0483);
  EXPECT_EQ(get_u16(f.data() + s + 6), 0x011A);
  EXPECT_EQ(std::string(f.begin() + static_cast<std::ptrdiff_t>(s) + 8,
                        f.begin() + static_cast<std::ptrdiff_t>(s) + 11),
            "UFD");
  EXPECT_EQ(get_u32(f.data() + f.size() - 4), dfu_crc(std::span(f.data(), f.size() - 4)));
  // The DFU CRC is zlib's CRC-32 without the final inversion: CRC-32("123456789") = 0xCBF43926.
  const std::string check = "123456789";
  EXPECT_EQ(dfu_crc(std::span(reinterpret_cast<const std::uint8_t *>(check.data()), 9)),
            ~0xCBF43926u);
}

#if defined(GK_DFU_SUFFIX) && defined(GK_DFU_UTIL)
std::string run(const std::string &command) {
  std::string out;
  FILE *p = popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return "popen failed";
  char buf[512];
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  const int status = pclose(p);
  return out + "\nexit=" + std::to_string(WEXITSTATUS(status));
}

TEST(DfuFile, AcceptedByDfuSuffixAndDfuUtil) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("gk_dfu_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = (dir / "fw.dfu").string();
  const auto f = write_dfuse_file(firmware(3000), kBase);
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char *>(f.data()), static_cast<std::streamsize>(f.size()));
  const std::string check = run(std::string(GK_DFU_SUFFIX) + " -c " + path);
  EXPECT_NE(check.find("exit=0"), std::string::npos) << check;
  EXPECT_NE(check.find("Vendor ID:\t0x0483"), std::string::npos) << check;
  EXPECT_NE(check.find("Product ID:\t0xDF11"), std::string::npos) << check;
  EXPECT_NE(check.find("BCD DFU:\t0x011A"), std::string::npos) << check;
  // dfu-util parses the file (suffix, CRC) before it looks for a device: it takes the USB IDs
  // from the suffix, does not warn about it, and then complains only about the missing device.
  const std::string load = run(std::string(GK_DFU_UTIL) + " -D " + path);
  EXPECT_NE(load.find("Match vendor ID from file: 0483"), std::string::npos) << load;
  EXPECT_NE(load.find("Match product ID from file: df11"), std::string::npos) << load;
  EXPECT_EQ(load.find("Warning"), std::string::npos) << load;
  EXPECT_NE(load.find("No DFU capable USB device available"), std::string::npos) << load;
#if defined(GK_DFUSE_PACK)
  // dfuse-pack reads the DfuSe prefix, the target and the element back.
  const std::string dump = run(std::string(GK_DFUSE_PACK) + " -d " + path);
  EXPECT_NE(dump.find("targets: 1"), std::string::npos) << dump;
  EXPECT_NE(dump.find("alt setting: 0"), std::string::npos) << dump;
  EXPECT_NE(dump.find("address: 0x08000000, size: 3000"), std::string::npos) << dump;
  EXPECT_NE(dump.find("exit=0"), std::string::npos) << dump;
#endif
  // A damaged byte: the suffix CRC no longer matches, and both tools say so.
  auto bad = f;
  bad[300] ^= 1;
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char *>(bad.data()), static_cast<std::streamsize>(bad.size()));
  const std::string bad_check = run(std::string(GK_DFU_SUFFIX) + " -c " + path);
  EXPECT_EQ(bad_check.find("exit=0"), std::string::npos) << bad_check;
  EXPECT_NE(bad_check.find("CRC does not match"), std::string::npos) << bad_check;
  EXPECT_NE(run(std::string(GK_DFU_UTIL) + " -D " + path).find("CRC does not match"),
            std::string::npos);
  std::filesystem::remove_all(dir);
}
#endif

}  // namespace
}  // namespace gk::update
