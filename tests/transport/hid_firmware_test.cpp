// SPDX-License-Identifier: Apache-2.0
// hid:// against the firmware's own HID code: firmware/app (device, units, calibration store and
// hid_link.c, the same sources as the STM32 image) compiled for the host with its modelled units
// and RAM flash, its IN reports carried by an in-process report pipe to the SDK's HidStream, the
// host's commands carried back as OUT reports to the firmware's command parser. The library's
// engine opens streams by URI only (no stream can be handed to gk_device_open), so the host side
// here is the SDK's protocol encoder and decoder on top of HidStream.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

#include "protocol/gk_protocol.h"
#include "transport/hid_report_pipe.hpp"
#include "transport/hid_stream.hpp"

extern "C" {
#include "app/device.h"
#include "app/hid_link.h"
#include "port/host/ram_flash.h"
#include "port/sim/mpu9250_model.h"
}

namespace {

using gk::test::ReportPipe;
using gk::transport::HidStream;
using gk::transport::IoStatus;
using namespace std::chrono_literals;

constexpr std::uint32_t kSlotBytes = 8192;

// The wrist controller: the firmware's application on the host, with a byte link of choice.
struct Controller {
  explicit Controller(bool over_hid) : flash_mem(2 * kSlotBytes) {
    gk_fw_sim_bus_init(&sim, &bus);
    gk_fw_ram_flash_init(&flash_state, flash_mem.data(), kSlotBytes, &flash);
    gk_fw_hid_link_init(&hid);
    const gk_fw_identity id{"GK-HID-0001", 0x48494431u, GK_PROTO_SIDE_LEFT};
    gk_fw_link link{};
    if (over_hid) {
      link = gk_fw_hid_link_as_link(&hid);
    } else {  // every byte captured as the device wrote it: the reference stream
      link.tx_space = [](void *) -> std::size_t { return 1u << 20; };
      link.write = [](void *ctx, const std::uint8_t *b, std::size_t n) {
        auto *self = static_cast<Controller *>(ctx);
        self->direct.insert(self->direct.end(), b, b + n);
      };
      link.ctx = this;
    }
    gk_fw_device_init(&dev, &id, &link, &bus, &flash);
  }
  // One millisecond of the main loop at device time @p t_us: a sweep when due.
  void tick(std::uint64_t t_us) {
    if (gk_fw_device_frame_due(&dev, t_us)) gk_fw_sim_motion(&sim, sweep++, dev.rate_hz);
    gk_fw_device_poll(&dev, t_us);
  }
  // What the USB driver does: every OUT report to the link, IN reports while the pipe has room
  // (the host's report buffer). Returns the IN reports moved.
  std::size_t usb(ReportPipe &pipe, std::uint64_t t_us) {
    while (auto out = pipe.pop_out()) {
      EXPECT_EQ(gk_fw_hid_link_out_report(&hid, &dev, out->data(), out->size(), t_us, t_us),
                GK_HID_OK);
    }
    std::size_t moved = 0;
    std::vector<std::uint8_t> report(GK_HID_REPORT_BYTES);
    while (pipe.in_has_room() && gk_fw_hid_link_next_in_report(&hid, report.data())) {
      if (!pipe.push_in(report)) break;
      ++moved;
    }
    return moved;
  }

  gk_fw_sim_bus sim{};
  gk_fw_spi_bus bus{};
  gk_fw_ram_flash flash_state{};
  gk_fw_flash flash{};
  std::vector<std::uint8_t> flash_mem;
  gk_fw_hid_link hid{};
  gk_fw_device dev{};
  std::vector<std::uint8_t> direct;
  std::uint32_t sweep = 0;
};

std::vector<std::uint8_t> encode(const gk_proto_packet &p) {
  std::vector<std::uint8_t> frame(GK_PROTO_MAX_FRAME_BYTES);
  std::size_t n = 0;
  EXPECT_EQ(gk_proto_encode(frame.data(), frame.size(), &n, &p), GK_PROTO_OK);
  frame.resize(n);
  return frame;
}

gk_proto_packet command(gk_proto_packet_type type, std::uint16_t token) {
  gk_proto_packet p{};
  p.type = type;
  p.body.cmd.token = token;
  return p;
}

struct Host {
  explicit Host(const std::shared_ptr<ReportPipe> &pipe)
      : stream(pipe->host_end(), "hid://1209:0001/GK-HID-0001") {
    gk_proto_decoder_init(&decoder);
  }
  // Everything the stream has now, as bytes.
  std::vector<std::uint8_t> read_now() {
    std::vector<std::uint8_t> out;
    std::uint8_t buf[512];
    for (;;) {
      const auto r = stream.read(buf, 0ns);
      if (r.status != IoStatus::Ok) return out;
      out.insert(out.end(), buf, buf + r.bytes);
    }
  }
  std::vector<gk_proto_packet> decode(const std::vector<std::uint8_t> &bytes) {
    std::vector<gk_proto_packet> out;
    const std::uint8_t *p = bytes.data();
    std::size_t n = bytes.size();
    gk_proto_packet pkt{};
    while (gk_proto_decoder_next(&decoder, &p, &n, &pkt)) out.push_back(pkt);
    return out;
  }
  void send(const gk_proto_packet &p) {
    const auto bytes = encode(p);
    const auto r = stream.write(bytes);
    EXPECT_EQ(r.status, IoStatus::Ok);
    EXPECT_EQ(r.bytes, bytes.size());
  }
  HidStream stream;
  gk_proto_decoder decoder{};
};

TEST(HidFirmware, HelloRepliesAndFramesPassByteForByte) {
  // Two controllers run the same session at the same device times: one over HID reports and
  // the SDK's HidStream, one writing straight into a buffer. The bytes must be identical.
  auto pipe = std::make_shared<ReportPipe>();
  Controller glove(true), reference(false);
  Host host(pipe);
  std::vector<std::uint8_t> received;
  const auto both = [&](const gk_proto_packet &p, std::uint64_t t_us) {
    host.send(p);
    glove.usb(*pipe, t_us);
    const auto frame = encode(p);
    gk_fw_device_rx(&reference.dev, frame.data(), frame.size(), t_us, t_us);
  };
  glove.usb(*pipe, 0);
  auto got = host.read_now();
  received.insert(received.end(), got.begin(), got.end());

  gk_proto_packet rate{};
  rate.type = GK_PROTO_PKT_CMD_SET_RATE;
  rate.body.set_rate.token = 11;
  rate.body.set_rate.rate_hz = 200;
  both(rate, 500);
  both(command(GK_PROTO_PKT_CMD_GET_INFO, 12), 700);
  both(command(GK_PROTO_PKT_CMD_START, 13), 1000);
  for (std::uint64_t t = 1000; t <= 1000 + 500'000; t += 1000) {  // half a second at 200 Hz
    glove.tick(t);
    reference.tick(t);
    glove.usb(*pipe, t);
    got = host.read_now();
    received.insert(received.end(), got.begin(), got.end());
  }
  both(command(GK_PROTO_PKT_CMD_STOP, 14), 502'000);
  glove.usb(*pipe, 502'000);
  got = host.read_now();
  received.insert(received.end(), got.begin(), got.end());

  ASSERT_EQ(received.size(), reference.direct.size());
  EXPECT_TRUE(received == reference.direct) << "the HID path changed bytes";

  const auto packets = host.decode(received);
  ASSERT_GE(packets.size(), 5u + 100u);
  EXPECT_EQ(packets[0].type, GK_PROTO_PKT_DEVICE_INFO);  // the boot hello
  EXPECT_EQ(packets[0].body.device_info.token, 0);
  EXPECT_STREQ(packets[0].body.device_info.serial, "GK-HID-0001");
  EXPECT_EQ(packets[1].type, GK_PROTO_PKT_ACK);  // SET_RATE
  EXPECT_EQ(packets[1].body.ack.token, 11);
  EXPECT_EQ(packets[2].type, GK_PROTO_PKT_DEVICE_INFO);  // GET_INFO's reply
  EXPECT_EQ(packets[2].body.device_info.token, 12);
  EXPECT_EQ(packets[2].body.device_info.sample_rate_hz, 200);
  EXPECT_EQ(packets[3].type, GK_PROTO_PKT_ACK);  // START
  std::uint32_t frames = 0;
  for (std::size_t i = 4; i + 1 < packets.size(); ++i) {
    ASSERT_EQ(packets[i].type, GK_PROTO_PKT_RAW_SAMPLES) << i;
    EXPECT_EQ(packets[i].body.raw.seq, frames++);
    EXPECT_EQ(packets[i].body.raw.unit_count, 18);
  }
  EXPECT_EQ(frames, 101u);                           // 0 .. 500 ms at 5 ms
  EXPECT_EQ(packets.back().type, GK_PROTO_PKT_ACK);  // STOP
  EXPECT_EQ(packets.back().body.ack.token, 14);
  EXPECT_EQ(host.decoder.stats.crc_errors, 0u);
  EXPECT_EQ(host.decoder.stats.seq_missing, 0u);
  EXPECT_EQ(host.stream.bad_reports(), 0u);
  // The commands reached the parser as sent: answered, none refused, no bad frame.
  EXPECT_EQ(glove.dev.stats.commands, 4u);
  EXPECT_EQ(glove.dev.stats.nacks, 0u);
  EXPECT_EQ(glove.dev.stats.rx_bad_frames, 0u);
  EXPECT_EQ(glove.hid.stats.out_bad_reports, 0u);
  EXPECT_EQ(glove.dev.stats.frames_dropped, 0u);
}

TEST(HidFirmware, CalibrationBlobWrittenThroughOutReportsIsCommitted) {
  // A 600-byte blob in three WRITE_CALIB chunks (279-byte frames, five OUT reports each), then
  // read back with READ_CALIB: every byte crossed the report layer both ways.
  auto pipe = std::make_shared<ReportPipe>();
  Controller glove(true);
  Host host(pipe);
  glove.usb(*pipe, 0);
  host.decode(host.read_now());  // the hello
  std::vector<std::uint8_t> blob(600);
  for (std::size_t i = 0; i < blob.size(); ++i) blob[i] = static_cast<std::uint8_t>(i * 13 + 5);
  std::uint16_t token = 100;
  std::size_t out_reports = 0;  // what the commands' frames need
  for (std::uint32_t offset = 0; offset < blob.size(); offset += GK_PROTO_CALIB_CHUNK_MAX) {
    gk_proto_packet w{};
    w.type = GK_PROTO_PKT_CMD_WRITE_CALIB;
    w.body.write_calib.token = ++token;
    w.body.write_calib.offset = offset;
    w.body.write_calib.total_length = static_cast<std::uint32_t>(blob.size());
    w.body.write_calib.length = static_cast<std::uint16_t>(
        std::min<std::size_t>(GK_PROTO_CALIB_CHUNK_MAX, blob.size() - offset));
    std::copy_n(blob.begin() + offset, w.body.write_calib.length, w.body.write_calib.data);
    if (offset + w.body.write_calib.length == blob.size()) {
      w.body.write_calib.flags = GK_PROTO_CALIB_COMMIT;
    }
    host.send(w);
    out_reports += GK_HID_REPORTS_FOR_BYTES(encode(w).size());
    glove.usb(*pipe, 1000);
    const auto replies = host.decode(host.read_now());
    ASSERT_EQ(replies.size(), 1u);
    ASSERT_EQ(replies[0].type, GK_PROTO_PKT_ACK) << "chunk at " << offset;
    EXPECT_EQ(replies[0].body.ack.token, token);
  }
  std::vector<std::uint8_t> back;
  for (std::uint32_t offset = 0; offset < blob.size(); offset += GK_PROTO_CALIB_CHUNK_MAX) {
    gk_proto_packet r{};
    r.type = GK_PROTO_PKT_CMD_READ_CALIB;
    r.body.read_calib.token = ++token;
    r.body.read_calib.offset = offset;
    r.body.read_calib.length = GK_PROTO_CALIB_CHUNK_MAX;
    host.send(r);
    out_reports += GK_HID_REPORTS_FOR_BYTES(encode(r).size());
    glove.usb(*pipe, 2000);
    const auto replies = host.decode(host.read_now());
    ASSERT_EQ(replies.size(), 1u);
    ASSERT_EQ(replies[0].type, GK_PROTO_PKT_CALIB_DATA);
    EXPECT_EQ(replies[0].body.calib_data.total_length, blob.size());
    back.insert(back.end(), replies[0].body.calib_data.data,
                replies[0].body.calib_data.data + replies[0].body.calib_data.length);
  }
  EXPECT_EQ(back, blob);
  EXPECT_EQ(glove.dev.stats.rx_bad_frames, 0u);
  // 256-byte chunks are 279-byte frames in five reports; a READ_CALIB frame fits one.
  EXPECT_EQ(GK_HID_REPORTS_FOR_BYTES(GK_PROTO_FRAME_MAX_BYTES_FOR_PACKET(2u + 13u + 256u)), 5u);
  EXPECT_EQ(out_reports, 5u + 5u + 2u + 3u);
  EXPECT_EQ(glove.hid.stats.out_reports, out_reports);
}

TEST(HidFirmware, StreamsOnItsOwnThreadWhileTheHostCommands) {
  // The controller's main loop on a thread of its own (device time advancing 1 ms per turn,
  // one IN report per USB frame as on the bus, held back while the host's buffer is full),
  // the host reading and sending commands at the same time.
  auto pipe = std::make_shared<ReportPipe>(16);
  Controller glove(true);
  std::atomic<bool> stop{false};
  std::thread firmware([&] {
    std::vector<std::uint8_t> report(GK_HID_REPORT_BYTES);
    for (std::uint64_t t = 0; !stop.load() && !pipe->host_closed(); t += 1000) {
      while (auto out = pipe->pop_out()) {
        gk_fw_hid_link_out_report(&glove.hid, &glove.dev, out->data(), out->size(), t, t);
      }
      glove.tick(t);
      if (gk_fw_hid_link_next_in_report(&glove.hid, report.data()) && !pipe->push_in(report)) {
        break;
      }
    }
  });
  Host host(pipe);
  host.send(command(GK_PROTO_PKT_CMD_START, 1));
  std::vector<gk_proto_packet> packets;
  std::uint32_t frames = 0;
  bool stop_sent = false, stop_acked = false;
  std::uint8_t buf[256];  // smaller than a frame: frames are reassembled across reads too
  while (!stop_acked) {
    const auto r = host.stream.read(buf, 5s);
    ASSERT_EQ(r.status, IoStatus::Ok) << host.stream.error_message();
    for (const auto &p : host.decode(std::vector<std::uint8_t>(buf, buf + r.bytes))) {
      if (p.type == GK_PROTO_PKT_RAW_SAMPLES) ++frames;
      if (p.type == GK_PROTO_PKT_ACK && p.body.ack.token == 2) stop_acked = true;
      packets.push_back(p);
    }
    if (frames == 150 && !stop_sent) {
      host.send(command(GK_PROTO_PKT_CMD_STOP, 2));
      stop_sent = true;
    }
  }
  host.stream.close();
  stop.store(true);
  firmware.join();
  ASSERT_FALSE(packets.empty());
  EXPECT_EQ(packets[0].type, GK_PROTO_PKT_DEVICE_INFO);
  EXPECT_EQ(packets[1].type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(packets[1].body.ack.token, 1);
  EXPECT_GE(frames, 150u);
  EXPECT_EQ(host.decoder.stats.crc_errors, 0u);
  EXPECT_EQ(host.decoder.stats.seq_missing, 0u);
  EXPECT_EQ(glove.dev.stats.frames_dropped, 0u);
  EXPECT_EQ(glove.dev.stats.commands, 2u);
  EXPECT_EQ(glove.dev.streaming, 0);
}

TEST(HidFirmware, ACorruptedReportOnTheWayCostsOneFrame) {
  // The firmware streams; one IN report in the middle has its length byte broken on the way.
  // It is one that lies inside a frame (no 0x00 delimiter among its bytes), so exactly one
  // frame is lost; a report across a frame boundary would cost the two frames it touches.
  auto pipe = std::make_shared<ReportPipe>(1024);
  Controller glove(true);
  Host host(pipe);
  glove.usb(*pipe, 0);
  host.send(command(GK_PROTO_PKT_CMD_START, 1));
  glove.usb(*pipe, 0);
  std::vector<std::uint8_t> report(GK_HID_REPORT_BYTES);
  std::size_t n = 0;
  bool broken = false;
  for (std::uint64_t t = 0; t < 200'000; t += 1000) {
    glove.tick(t);
    while (gk_fw_hid_link_next_in_report(&glove.hid, report.data())) {
      const auto data_end = report.begin() + 1 + report[0];
      if (++n >= 50 && !broken && report[0] == GK_HID_REPORT_DATA_MAX &&
          std::find(report.begin() + 1, data_end, 0) == data_end) {
        report[0] = 0xFF;
        broken = true;
      }
      pipe->push_in(report);
    }
  }
  ASSERT_TRUE(broken);
  const auto packets = host.decode(host.read_now());
  EXPECT_EQ(host.stream.bad_reports(), 1u);
  std::uint32_t frames = 0;
  for (const auto &p : packets) frames += p.type == GK_PROTO_PKT_RAW_SAMPLES;
  EXPECT_EQ(frames, glove.dev.stats.frames_sent - 1u);
  EXPECT_EQ(host.decoder.stats.seq_missing, 1u);  // the one frame the report cut
  EXPECT_EQ(packets.back().body.raw.seq, glove.dev.stats.frames_sent - 1u);
}

}  // namespace
