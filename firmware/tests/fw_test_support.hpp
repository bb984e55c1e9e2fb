// SPDX-License-Identifier: Apache-2.0
// Test support for the firmware's host tests: a device wired to the modelled units, a RAM
// flash and a link that captures every byte, plus helpers that speak the protocol through the
// SDK's own encoder and decoder.
#pragma once

#include <cstdint>
#include <vector>

extern "C" {
#include "app/device.h"
#include "port/host/ram_flash.h"
#include "port/sim/mpu9250_model.h"
}

namespace gk::fw::test {

struct CaptureLink {
  std::vector<std::uint8_t> bytes;
  std::size_t space = 1 << 20;  // what tx_space() reports; tests shrink it to force overruns
  gk_fw_link link();
};

struct Rig {
  Rig();
  void boot();  // gk_fw_device_init with the current models and flash
  // Encodes and sends one command; returns the packets the device sent in reply.
  std::vector<gk_proto_packet> command(const gk_proto_packet &cmd, std::uint64_t now_us = 0);
  // Sends raw bytes (framed or not); returns the packets the device sent.
  std::vector<gk_proto_packet> send_bytes(const std::vector<std::uint8_t> &bytes,
                                          std::uint64_t now_us = 0);
  // Decodes everything the device sent since the last call.
  std::vector<gk_proto_packet> take();
  gk_fw_mpu_model &model(int unit) { return sim.unit[unit / 3][unit % 3]; }
  std::uint64_t reply_delay_us = 0;  // device clock advance between receive and reply

  gk_fw_sim_bus sim{};
  gk_fw_spi_bus bus{};
  gk_fw_ram_flash flash_state{};
  gk_fw_flash flash{};
  std::vector<std::uint8_t> flash_mem;
  CaptureLink out;
  gk_fw_device dev{};
  gk_proto_decoder decoder{};
};

gk_proto_packet plain(gk_proto_packet_type type, std::uint16_t token);
// The wire bytes of a packet whose payload is given raw (CRC and COBS correct), for malformed
// commands the encoder would refuse to build.
std::vector<std::uint8_t> frame_raw(const std::vector<std::uint8_t> &packet);

}  // namespace gk::fw::test
