// SPDX-License-Identifier: Apache-2.0
// sim:// answers as the firmware does: one command sequence given to the simulated glove
// (SimGlove, what SimStream and so sim:// run) and to the firmware's device logic on the host
// fakes of its own tests (a board's configuration: gk_fw_device_default_config(), the modelled
// units, RAM flash), with the same identity and device times, gets byte-identical replies.
// The sequence holds the two cases where the simulator's own command handling disagreed with
// the firmware before both ran the same code (issue 21): SET_RATE with the current rate while
// streaming (firmware: ACK; the old simulator: NACK WRONG_STATE) and SET_MODE to another mode
// while streaming (firmware: NACK WRONG_STATE; the old simulator: ACK).
#include "sim/sim_stream.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

extern "C" {
#include "app/device.h"
#include "port/host/ram_flash.h"
#include "port/sim/mpu9250_model.h"
}

namespace gk::sim {
namespace {

using skeleton::Side;

// The firmware as a board runs it, on the host fakes of firmware/tests (fw_test_support.cpp).
struct HostFirmware {
  explicit HostFirmware(const char *serial) {
    gk_fw_sim_bus_init(&models, &bus);
    flash_mem.resize(2 * 8192);
    gk_fw_ram_flash_init(&flash_state, flash_mem.data(), 8192, &flash);
    gk_fw_identity id{};
    id.serial = serial;
    id.hardware_id = 0x53494D01u;
    id.side = GK_PROTO_SIDE_RIGHT;
    const gk_fw_link link{&tx_space, &write, this};
    gk_fw_device_init(&dev, &id, &link, &bus, &flash);
    out.clear();  // the boot hello
  }
  std::vector<std::uint8_t> receive(const std::vector<std::uint8_t> &bytes, std::uint64_t now_us) {
    out.clear();
    gk_fw_device_rx(&dev, bytes.data(), bytes.size(), now_us, now_us);
    return out;
  }
  static std::size_t tx_space(void *) { return 1 << 16; }
  static void write(void *ctx, const std::uint8_t *b, std::size_t n) {
    auto &o = static_cast<HostFirmware *>(ctx)->out;
    o.insert(o.end(), b, b + n);
  }
  gk_fw_sim_bus models{};
  gk_fw_spi_bus bus{};
  std::vector<std::uint8_t> flash_mem;
  gk_fw_ram_flash flash_state{};
  gk_fw_flash flash{};
  gk_fw_device dev{};
  std::vector<std::uint8_t> out;
};

std::vector<std::uint8_t> frame_of(const gk_proto_packet &p) {
  std::vector<std::uint8_t> bytes(GK_PROTO_MAX_FRAME_BYTES);
  std::size_t n = 0;
  EXPECT_EQ(gk_proto_encode(bytes.data(), bytes.size(), &n, &p), GK_PROTO_OK);
  bytes.resize(n);
  return bytes;
}
gk_proto_packet cmd(gk_proto_packet_type type, std::uint16_t token) {
  gk_proto_packet p{};
  p.type = type;
  p.body.cmd.token = token;
  return p;
}
gk_proto_packet set_rate(std::uint16_t token, std::uint16_t rate_hz) {
  gk_proto_packet p = cmd(GK_PROTO_PKT_CMD_SET_RATE, token);
  p.body.set_rate.rate_hz = rate_hz;
  return p;
}
gk_proto_packet set_mode(std::uint16_t token, std::uint8_t mode) {
  gk_proto_packet p = cmd(GK_PROTO_PKT_CMD_SET_MODE, token);
  p.body.set_mode.mode = mode;
  return p;
}

// The reply's packet (the bytes decode to exactly one).
gk_proto_packet decode_one(const std::vector<std::uint8_t> &bytes) {
  gk_proto_decoder d;
  gk_proto_decoder_init(&d);
  const std::uint8_t *p = bytes.data();
  std::size_t n = bytes.size();
  gk_proto_packet out{};
  EXPECT_TRUE(gk_proto_decoder_next(&d, &p, &n, &out));
  EXPECT_EQ(n, 0u);
  return out;
}

TEST(FirmwareParity, TheSimulatedGloveAnswersEveryCommandAsTheFirmware) {
  SimConfig c;
  c.realtime = false;
  c.autostart = false;
  c.factory_calibration = false;  // both flashes empty: READ_CALIB answers alike
  SimGlove glove(c, Side::Right);
  HostFirmware board("SIM-R-0001");

  std::vector<std::vector<std::uint8_t>> sequence;
  sequence.push_back(frame_of(cmd(GK_PROTO_PKT_CMD_START, 1)));
  sequence.push_back(frame_of(set_rate(2, 100)));  // the current rate while streaming: ACK
  sequence.push_back(frame_of(set_rate(3, 150)));  // another while streaming: WRONG_STATE
  sequence.push_back(frame_of(set_mode(4, GK_PROTO_MODE_RAW)));      // current: ACK
  sequence.push_back(frame_of(set_mode(5, GK_PROTO_MODE_COMPACT)));  // WRONG_STATE
  sequence.push_back(frame_of(set_mode(6, 9)));                      // BAD_ARGUMENT
  gk_proto_packet sync = cmd(GK_PROTO_PKT_CMD_TIME_SYNC, 7);
  sync.body.time_sync.host_t_ns = 987654321;
  sequence.push_back(frame_of(sync));
  gk_proto_packet cue = cmd(GK_PROTO_PKT_CMD_CALIB_CUE, 8);
  cue.body.calib_cue.cue = GK_PROTO_CUE_KEEP_STILL;
  sequence.push_back(frame_of(cue));
  cue.body.calib_cue = {9, GK_PROTO_CUE_LAST + 1};
  sequence.push_back(frame_of(cue));
  gk_proto_packet rd = cmd(GK_PROTO_PKT_CMD_READ_CALIB, 10);
  rd.body.read_calib = {10, 0, 16};
  sequence.push_back(frame_of(rd));  // nothing stored: CALIB_DATA of length 0
  rd.body.read_calib = {11, 4090, 100};
  sequence.push_back(frame_of(rd));  // OUT_OF_RANGE
  gk_proto_packet wr = cmd(GK_PROTO_PKT_CMD_WRITE_CALIB, 12);
  wr.body.write_calib.token = 12;
  wr.body.write_calib.offset = 8;
  wr.body.write_calib.total_length = 10;
  wr.body.write_calib.length = 4;  // past its own blob: BAD_ARGUMENT
  sequence.push_back(frame_of(wr));
  gk_proto_packet reboot = cmd(GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER, 13);
  reboot.body.reboot.magic = 0x12345678;  // BAD_ARGUMENT
  sequence.push_back(frame_of(reboot));
  {
    // A command type neither knows: NACK UNKNOWN_COMMAND by token.
    const std::uint8_t unknown[] = {GK_PROTO_VERSION_MAJOR, 0xA0, 0x34, 0x12};
    std::vector<std::uint8_t> framed(GK_PROTO_MAX_FRAME_BYTES);
    std::size_t n = 0;
    ASSERT_EQ(gk_proto_frame(framed.data(), framed.size(), &n, unknown, sizeof unknown),
              GK_PROTO_OK);
    framed.resize(n);
    sequence.push_back(framed);
  }
  sequence.push_back({0x00, 0x55, 0x66, 0x77, 0x00});  // garbage: no reply from either
  sequence.push_back(frame_of(cmd(GK_PROTO_PKT_CMD_STOP, 14)));
  sequence.push_back(frame_of(set_rate(15, 150)));  // stopped: ACK
  sequence.push_back(frame_of(set_mode(16, GK_PROTO_MODE_COMPACT)));
  sequence.push_back(frame_of(cmd(GK_PROTO_PKT_CMD_START, 17)));
  sequence.push_back(frame_of(set_mode(18, GK_PROTO_MODE_COMPACT)));  // current, streaming: ACK
  sequence.push_back(frame_of(set_rate(19, 150)));                    // current, streaming: ACK
  sequence.push_back(frame_of(cmd(GK_PROTO_PKT_CMD_STOP, 20)));

  std::array<std::uint8_t, 4096> out{};
  std::size_t replies = 0;
  for (std::size_t k = 0; k < sequence.size(); ++k) {
    const std::uint64_t now_us = glove.next_frame_device_us();
    const std::size_t n = glove.receive(sequence[k], now_us, out);
    const std::vector<std::uint8_t> sim_reply(out.begin(), out.begin() + static_cast<long>(n));
    EXPECT_EQ(sim_reply, board.receive(sequence[k], now_us)) << "command " << k;
    replies += n > 0 ? 1 : 0;
  }
  EXPECT_EQ(replies, sequence.size() - 1);  // all but the garbage
  EXPECT_EQ(glove.commands(), board.dev.stats.commands);
  EXPECT_EQ(glove.nacks(), board.dev.stats.nacks);
  EXPECT_EQ(glove.rx_bad_frames(), board.dev.stats.rx_bad_frames);
  EXPECT_EQ(glove.mode(), GK_PROTO_MODE_COMPACT);
  EXPECT_EQ(glove.rate_hz(), 150);

  // The two cases the simulator used to answer otherwise, spelled out.
  const std::uint64_t t = glove.next_frame_device_us();
  EXPECT_EQ(glove.receive(sequence[0], t, out) > 0, true);  // START again
  std::size_t n = glove.receive(frame_of(set_rate(30, 150)), t, out);
  gk_proto_packet r = decode_one({out.begin(), out.begin() + static_cast<long>(n)});
  EXPECT_EQ(r.type, GK_PROTO_PKT_ACK);
  n = glove.receive(frame_of(set_mode(31, GK_PROTO_MODE_RAW)), t, out);
  r = decode_one({out.begin(), out.begin() + static_cast<long>(n)});
  ASSERT_EQ(r.type, GK_PROTO_PKT_NACK);
  EXPECT_EQ(r.body.nack.reason, GK_PROTO_NACK_WRONG_STATE);
}

// Where the port differs, by its configuration (gk_fw_device_config), not by its code: the
// simulator's sensor model runs 50..1000 Hz where a USB full-speed board runs 1..200 Hz, and it
// has no bootloader to reboot into.
TEST(FirmwareParity, ThePortsRatesAndItsMissingBootloaderAreItsConfiguration) {
  SimConfig c;
  c.realtime = false;
  c.autostart = false;
  SimGlove glove(c, Side::Right);
  HostFirmware board("SIM-R-0001");
  std::array<std::uint8_t, 512> out{};
  const auto sim_reply = [&](const gk_proto_packet &p) {
    const std::size_t n = glove.receive(frame_of(p), 0, out);
    return decode_one({out.begin(), out.begin() + static_cast<long>(n)});
  };
  const auto board_reply = [&](const gk_proto_packet &p) {
    return decode_one(board.receive(frame_of(p), 0));
  };
  EXPECT_EQ(sim_reply(set_rate(1, 1000)).type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(board_reply(set_rate(1, 1000)).body.nack.reason, GK_PROTO_NACK_BAD_ARGUMENT);
  EXPECT_EQ(sim_reply(set_rate(2, 20)).body.nack.reason, GK_PROTO_NACK_BAD_ARGUMENT);
  EXPECT_EQ(board_reply(set_rate(2, 20)).type, GK_PROTO_PKT_ACK);
  gk_proto_packet reboot = cmd(GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER, 3);
  reboot.body.reboot.magic = GK_PROTO_BOOTLOADER_MAGIC;
  const gk_proto_packet refused = sim_reply(reboot);
  ASSERT_EQ(refused.type, GK_PROTO_PKT_NACK);
  EXPECT_EQ(refused.body.nack.reason, GK_PROTO_NACK_UNSUPPORTED);
  EXPECT_EQ(board_reply(reboot).type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(board.dev.reboot_requested, 1);
}

}  // namespace
}  // namespace gk::sim
