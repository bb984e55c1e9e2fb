// SPDX-License-Identifier: Apache-2.0
#include "fw_test_support.hpp"

#include <gtest/gtest.h>

namespace gk::fw::test {

gk_fw_link CaptureLink::link() {
  gk_fw_link l{};
  l.tx_space = [](void *ctx) { return static_cast<CaptureLink *>(ctx)->space; };
  l.write = [](void *ctx, const std::uint8_t *b, std::size_t n) {
    auto *self = static_cast<CaptureLink *>(ctx);
    self->bytes.insert(self->bytes.end(), b, b + n);
    self->space -= n;
  };
  l.ctx = this;
  return l;
}

Rig::Rig() : flash_mem(2 * 8192) {
  gk_fw_sim_bus_init(&sim, &bus);
  gk_fw_ram_flash_init(&flash_state, flash_mem.data(), 8192, &flash);
  gk_proto_decoder_init(&decoder);
}

void Rig::boot() {
  const gk_fw_identity id{"GK-HOST-TEST", 0x484F5354u, GK_PROTO_SIDE_LEFT};
  const gk_fw_link l = out.link();
  gk_fw_device_init(&dev, &id, &l, &bus, &flash);
}

std::vector<gk_proto_packet> Rig::take() {
  std::vector<gk_proto_packet> pkts;
  const std::uint8_t *p = out.bytes.data();
  std::size_t n = out.bytes.size();
  gk_proto_packet pkt{};
  while (gk_proto_decoder_next(&decoder, &p, &n, &pkt)) pkts.push_back(pkt);
  out.space += out.bytes.size();
  out.bytes.clear();
  return pkts;
}

std::vector<gk_proto_packet> Rig::send_bytes(const std::vector<std::uint8_t> &bytes,
                                             std::uint64_t now_us) {
  take();
  gk_fw_device_rx(&dev, bytes.data(), bytes.size(), now_us, now_us + reply_delay_us);
  return take();
}

std::vector<gk_proto_packet> Rig::command(const gk_proto_packet &cmd, std::uint64_t now_us) {
  std::vector<std::uint8_t> frame(GK_PROTO_MAX_FRAME_BYTES);
  std::size_t n = 0;
  EXPECT_EQ(gk_proto_encode(frame.data(), frame.size(), &n, &cmd), GK_PROTO_OK);
  frame.resize(n);
  return send_bytes(frame, now_us);
}

gk_proto_packet plain(gk_proto_packet_type type, std::uint16_t token) {
  gk_proto_packet p{};
  p.type = type;
  p.body.cmd.token = token;
  return p;
}

std::vector<std::uint8_t> frame_raw(const std::vector<std::uint8_t> &packet) {
  std::vector<std::uint8_t> out(GK_PROTO_MAX_FRAME_BYTES);
  std::size_t n = 0;
  EXPECT_EQ(gk_proto_frame(out.data(), out.size(), &n, packet.data(), packet.size()), GK_PROTO_OK);
  out.resize(n);
  return out;
}

}  // namespace gk::fw::test
