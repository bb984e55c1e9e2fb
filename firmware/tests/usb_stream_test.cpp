// SPDX-License-Identifier: Apache-2.0
// The device's byte stream over the USB stack: frames carried by interrupt IN reports decode
// byte-identically with the SDK's decoder (sdk/src/protocol), commands sent as interrupt OUT
// reports or SET_REPORT reach the command parser, and bad OUT reports are refused without
// disturbing either. Also endpoint halt, idle rate, suspend, reset, and the link selector.
#include <gtest/gtest.h>

#include <vector>

#include "usb_rig.hpp"

extern "C" {
#include "app/usb_link_mux.h"
}

namespace {

using gk::fw::test::plain;
using gk::fw::usbtest::ControlResult;
using gk::fw::usbtest::Handshake;
using gk::fw::usbtest::UsbRig;
using Bytes = std::vector<std::uint8_t>;

Bytes encode(const gk_proto_packet &p) {
  Bytes frame(GK_PROTO_MAX_FRAME_BYTES);
  std::size_t n = 0;
  EXPECT_EQ(gk_proto_encode(frame.data(), frame.size(), &n, &p), GK_PROTO_OK);
  frame.resize(n);
  return frame;
}

// The reports of a command, through the shared packer.
std::vector<Bytes> reports_of(const Bytes &stream) {
  std::vector<std::uint8_t> flat(GK_HID_REPORTS_FOR_BYTES(stream.size()) * GK_HID_REPORT_BYTES);
  std::size_t count = 0;
  EXPECT_EQ(gk_hid_reports_pack(flat.data(), flat.size() / GK_HID_REPORT_BYTES, &count,
                                stream.data(), stream.size()),
            GK_HID_OK);
  std::vector<Bytes> out;
  for (std::size_t i = 0; i < count; ++i) {
    out.emplace_back(flat.begin() + static_cast<std::ptrdiff_t>(i * GK_HID_REPORT_BYTES),
                     flat.begin() + static_cast<std::ptrdiff_t>((i + 1) * GK_HID_REPORT_BYTES));
  }
  return out;
}

struct UsbStream : ::testing::Test {
  UsbStream() { EXPECT_EQ(r.host.enumerate_like_linux(9), ""); }

  // Runs @p ms frames of 1 ms: the device's sampler and the host's interrupt IN poll. The
  // received reports' stream bytes are appended to `received`.
  void run(int ms) {
    for (int i = 0; i < ms; ++i) {
      (void)gk_fw_device_poll(&r.rig.dev, r.host.now_us());
      Bytes report;
      if (r.host.frame(report)) {
        ++reports;
        ASSERT_EQ(report.size(), GK_HID_REPORT_BYTES);
        const std::uint8_t *data = nullptr;
        std::size_t n = 0;
        ASSERT_EQ(gk_hid_report_unpack(&data, &n, report.data(), report.size()), GK_HID_OK);
        received.insert(received.end(), data, data + n);
      }
    }
  }
  std::vector<gk_proto_packet> decode_new() {
    std::vector<gk_proto_packet> out;
    const std::uint8_t *p = received.data() + decoded;
    std::size_t n = received.size() - decoded;
    gk_proto_packet pkt{};
    while (gk_proto_decoder_next(&r.rig.decoder, &p, &n, &pkt)) out.push_back(pkt);
    decoded = received.size();
    return out;
  }
  void send_out(const gk_proto_packet &cmd) {
    for (const Bytes &rep : reports_of(encode(cmd))) {
      ASSERT_EQ(r.host.interrupt_out(rep), Handshake::kAck);
    }
  }

  UsbRig r;
  Bytes received;
  std::size_t decoded = 0;
  int reports = 0;
};

TEST_F(UsbStream, FramesArriveByteIdenticalAndDecode) {
  run(5);  // the boot hello (DEVICE_INFO, token 0) queued before enumeration
  auto pkts = decode_new();
  ASSERT_EQ(pkts.size(), 1u);
  EXPECT_EQ(pkts[0].type, GK_PROTO_PKT_DEVICE_INFO);
  EXPECT_STREQ(pkts[0].body.device_info.serial, "GK-USB-TEST-0042");

  send_out(plain(GK_PROTO_PKT_CMD_START, 0x5151));
  run(400);  // 100 Hz: about 40 frames of 366 bytes, 6 reports each, one report per ms
  pkts = decode_new();
  ASSERT_GE(pkts.size(), 30u) << r.rig.dev.stats.frames_sent << " sent, "
                              << r.rig.dev.stats.frames_dropped << " dropped, streaming "
                              << int(r.rig.dev.streaming) << " now " << r.host.now_us()
                              << " received " << received.size() << " sent " << r.sent.size()
                              << " pending " << gk_fw_hid_link_pending(&r.hid) << " reports "
                              << reports << " crc " << r.rig.decoder.stats.crc_errors << " framing "
                              << r.rig.decoder.stats.framing_errors << " malformed "
                              << r.rig.decoder.stats.malformed << " oversize "
                              << r.rig.decoder.stats.oversize_frames;
  EXPECT_EQ(pkts[0].type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(pkts[0].body.ack.token, 0x5151);
  std::uint32_t seq = 0;
  for (std::size_t i = 1; i < pkts.size(); ++i) {
    ASSERT_EQ(pkts[i].type, GK_PROTO_PKT_RAW_SAMPLES) << i;
    if (i > 1) {
      EXPECT_EQ(pkts[i].body.raw.seq, seq + 1);
    }
    seq = pkts[i].body.raw.seq;
  }
  // Byte-identical: what the host got is exactly what the device wrote, in order, with only
  // the not-yet-polled tail still queued.
  ASSERT_LE(received.size(), r.sent.size());
  EXPECT_EQ(Bytes(r.sent.begin(), r.sent.begin() + static_cast<std::ptrdiff_t>(received.size())),
            received);
  EXPECT_EQ(received.size() + gk_fw_hid_link_pending(&r.hid), r.sent.size());
  EXPECT_EQ(r.rig.decoder.stats.crc_errors, 0u);
  EXPECT_EQ(r.rig.decoder.stats.framing_errors, 0u);
  EXPECT_EQ(r.rig.decoder.stats.seq_gaps, 0u);
  EXPECT_EQ(r.rig.dev.stats.frames_dropped, 0u);
  EXPECT_EQ(r.host.toggle_errors, 0);
  EXPECT_EQ(r.ctl.write_while_full, 0);
  EXPECT_EQ(r.usb.stats.in_reports,
            static_cast<std::uint32_t>(reports) + (r.usb.in_busy ? 1u : 0u));
}

TEST_F(UsbStream, CommandBySetReportIsAnswered) {
  run(5);
  decode_new();
  for (const Bytes &rep : reports_of(encode(plain(GK_PROTO_PKT_CMD_GET_INFO, 0x0A0B)))) {
    const ControlResult s = r.host.control_out(0x21, 0x09, 0x0200, 0, rep);
    ASSERT_TRUE(s.ok) << s.error;
  }
  // A short SET_REPORT (only the bytes the length byte counts) is a valid report too.
  const Bytes stop = encode(plain(GK_PROTO_PKT_CMD_STOP, 0x0C0D));
  ASSERT_LT(stop.size(), GK_HID_REPORT_DATA_MAX);
  Bytes shortrep{static_cast<std::uint8_t>(stop.size())};
  shortrep.insert(shortrep.end(), stop.begin(), stop.end());
  ASSERT_TRUE(r.host.control_out(0x21, 0x09, 0x0200, 0, shortrep).ok);
  run(10);
  const auto pkts = decode_new();
  ASSERT_EQ(pkts.size(), 2u);
  EXPECT_EQ(pkts[0].type, GK_PROTO_PKT_DEVICE_INFO);
  EXPECT_EQ(pkts[0].body.device_info.token, 0x0A0B);
  EXPECT_EQ(pkts[1].type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(pkts[1].body.ack.token, 0x0C0D);
  EXPECT_EQ(r.usb.stats.set_reports, 2u);
  // GET_REPORT(Input) answers a well-formed report without taking stream bytes.
  const ControlResult g = r.host.control_in(0xA1, 0x01, 0x0100, 0, 64);
  ASSERT_TRUE(g.ok);
  ASSERT_EQ(g.data.size(), GK_HID_REPORT_BYTES);
  EXPECT_EQ(g.data[0], 0);
}

TEST_F(UsbStream, OversizedAndMalformedOutReportsAreRefusedCleanly) {
  run(5);
  decode_new();
  const std::size_t sent_before = r.sent.size();
  // 1) SET_REPORT longer than a report: refused in the SETUP stage.
  EXPECT_TRUE(r.host.control_out(0x21, 0x09, 0x0200, 0, Bytes(65, 0x11)).stalled);
  // 2) SET_REPORT whose data stage runs past wLength (8 announced, 16 sent in 16-byte...):
  //    the extra packet is STALLed.
  {
    const Bytes cmd = encode(plain(GK_PROTO_PKT_CMD_GET_INFO, 1));
    r.host.ep0_mps = 64;
    ASSERT_EQ(r.host.setup({0x21, 0x09, 0x00, 0x02, 0, 0, 4, 0}), Handshake::kAck);
    Bytes too_long(GK_HID_REPORT_BYTES, 0);
    EXPECT_EQ(r.host.out(0, too_long.data(), too_long.size()), Handshake::kAck);
    EXPECT_EQ(r.usb.ep0_stage, GK_FW_USB_EP0_STALLED);
    std::vector<std::uint8_t> pkt;
    EXPECT_EQ(r.host.in(0, pkt), Handshake::kStall);
  }
  // 3) An interrupt OUT packet longer than the endpoint (controller babble).
  const std::uint32_t refused = r.usb.stats.refused_reports;
  EXPECT_EQ(r.host.interrupt_out(Bytes(65, 0x22)), Handshake::kAck);
  EXPECT_EQ(r.usb.stats.refused_reports, refused + 1);
  // 4) A report whose length byte is above 63 (HID link: GK_HID_ERR_LENGTH).
  Bytes bad(GK_HID_REPORT_BYTES, 0x00);
  bad[0] = 64;
  EXPECT_EQ(r.host.interrupt_out(bad), Handshake::kAck);
  EXPECT_EQ(r.hid.last_out_error, GK_HID_ERR_LENGTH);
  // 5) The same inside SET_REPORT: the status stage is STALLed.
  EXPECT_TRUE(r.host.control_out(0x21, 0x09, 0x0200, 0, bad).stalled);
  EXPECT_EQ(r.usb.stats.refused_reports, refused + 3);
  // None of it reached the parser or produced output; both pipes still work.
  EXPECT_EQ(r.sent.size(), sent_before);
  EXPECT_EQ(r.rig.dev.stats.rx_bad_frames, 0u);
  send_out(plain(GK_PROTO_PKT_CMD_GET_INFO, 0x7777));
  for (const Bytes &rep : reports_of(encode(plain(GK_PROTO_PKT_CMD_GET_INFO, 0x8888)))) {
    ASSERT_TRUE(r.host.control_out(0x21, 0x09, 0x0200, 0, rep).ok);
  }
  run(10);
  const auto pkts = decode_new();
  ASSERT_EQ(pkts.size(), 2u);
  EXPECT_EQ(pkts[0].body.device_info.token, 0x7777);
  EXPECT_EQ(pkts[1].body.device_info.token, 0x8888);
  EXPECT_EQ(r.host.toggle_errors, 0);
}

TEST_F(UsbStream, SetupDuringASetReportDataStageDropsThePartialReport) {
  // An 8-byte endpoint 0 so that the report takes eight packets.
  UsbRig q(8);
  ASSERT_EQ(q.host.enumerate_like_linux(3), "");
  const Bytes rep = reports_of(encode(plain(GK_PROTO_PKT_CMD_GET_INFO, 0x3333)))[0];
  ASSERT_EQ(q.host.setup({0x21, 0x09, 0x00, 0x02, 0, 0, 64, 0}), Handshake::kAck);
  ASSERT_EQ(q.host.out(0, rep.data(), 8), Handshake::kAck);
  ASSERT_EQ(q.host.out(0, rep.data() + 8, 8), Handshake::kAck);
  const std::size_t sent = q.sent.size();
  const ControlResult st = q.host.control_in(0x80, 0, 0, 0, 2);  // GET_STATUS(device)
  ASSERT_TRUE(st.ok) << st.error;
  EXPECT_EQ(st.data, (Bytes{0, 0}));
  EXPECT_EQ(q.sent.size(), sent) << "half a report must not reach the parser";
  // The whole report then goes through.
  ASSERT_TRUE(q.host.control_out(0x21, 0x09, 0x0200, 0, rep).ok);
  EXPECT_GT(q.sent.size(), sent);
}

TEST_F(UsbStream, EndpointHaltStopsAndClearFeatureResumesWithDataZero) {
  run(5);
  decode_new();
  send_out(plain(GK_PROTO_PKT_CMD_START, 1));
  run(50);
  ASSERT_TRUE(r.host.control_out(0x02, 3, 0, GK_FW_USB_EP_IN, {}).ok);  // SET_FEATURE(HALT)
  ControlResult st = r.host.control_in(0x82, 0, 0, GK_FW_USB_EP_IN, 2);
  ASSERT_TRUE(st.ok);
  EXPECT_EQ(st.data, (Bytes{1, 0}));
  Bytes rep;
  EXPECT_EQ(r.host.in(1, rep), Handshake::kStall);
  ASSERT_TRUE(r.host.control_out(0x02, 1, 0, GK_FW_USB_EP_IN, {}).ok);  // CLEAR_FEATURE(HALT)
  r.host.reset_toggles();  // the host resets its side too (USB 2.0 section 9.4.5)
  st = r.host.control_in(0x82, 0, 0, GK_FW_USB_EP_IN, 2);
  ASSERT_TRUE(st.ok);
  EXPECT_EQ(st.data, (Bytes{0, 0}));
  // Halting the OUT endpoint refuses commands with STALL until it is cleared.
  ASSERT_TRUE(r.host.control_out(0x02, 3, 0, GK_FW_USB_EP_OUT, {}).ok);
  EXPECT_EQ(r.host.interrupt_out(Bytes(GK_HID_REPORT_BYTES, 0)), Handshake::kStall);
  ASSERT_TRUE(r.host.control_out(0x02, 1, 0, GK_FW_USB_EP_OUT, {}).ok);
  r.host.reset_toggles();
  send_out(plain(GK_PROTO_PKT_CMD_STOP, 2));
  run(100);
  EXPECT_EQ(r.host.toggle_errors, 0);
  // The report dropped with the halt cost at most one frame: the decoder resynchronised at
  // the next delimiter, and the STOP was ACKed.
  const auto pkts = decode_new();
  ASSERT_FALSE(pkts.empty());
  bool stop_acked = false;
  for (const auto &p : pkts) stop_acked |= p.type == GK_PROTO_PKT_ACK && p.body.ack.token == 2;
  EXPECT_TRUE(stop_acked);
  EXPECT_LE(r.rig.decoder.stats.crc_errors + r.rig.decoder.stats.framing_errors, 1u);
}

TEST_F(UsbStream, IdleRateSendsEmptyReportsOnly) {
  run(5);
  decode_new();
  ASSERT_TRUE(r.host.control_out(0x21, 0x0A, 0x0200, 0, {}).ok);  // SET_IDLE 8 ms
  const ControlResult g = r.host.control_in(0xA1, 0x02, 0, 0, 1);
  ASSERT_TRUE(g.ok);
  EXPECT_EQ(g.data, Bytes{2});
  const int before = reports;
  run(80);
  EXPECT_GE(reports - before, 9);
  EXPECT_LE(reports - before, 11);
  EXPECT_EQ(r.usb.stats.idle_reports, static_cast<std::uint32_t>(reports - before));
  EXPECT_TRUE(decode_new().empty());  // they carry no stream bytes
  ASSERT_TRUE(r.host.control_out(0x21, 0x0A, 0x0000, 0, {}).ok);
  const int after = reports;
  run(40);
  EXPECT_EQ(reports, after);
}

TEST_F(UsbStream, SuspendPausesResetStartsOver) {
  run(5);
  decode_new();
  send_out(plain(GK_PROTO_PKT_CMD_START, 3));
  run(30);
  r.host.suspend();
  EXPECT_FALSE(gk_fw_usb_device_ready(&r.usb));
  const int before = reports;
  // One report may already sit in the endpoint; nothing more is queued while suspended.
  run(20);
  EXPECT_LE(reports - before, 1);
  r.host.resume();
  run(20);
  EXPECT_GT(reports - before, 10);
  // A bus reset drops the configuration; enumeration works again and the stream goes on.
  r.host.reset();
  EXPECT_EQ(r.usb.state, GK_FW_USB_STATE_DEFAULT);
  EXPECT_EQ(r.usb.stats.bus_resets, 3u);  // two in the first enumeration, one here
  ASSERT_EQ(r.host.enumerate_like_linux(10), "");
  const int again = reports;
  run(50);
  EXPECT_GT(reports - again, 20);
  EXPECT_EQ(r.usb.stats.suspends, 1u);
}

TEST_F(UsbStream, HostBytesHookRunsBeforeTheParserSeesThem) {
  run(5);
  decode_new();
  struct Seen {
    UsbRig *rig;
    std::vector<std::size_t> sent_at_call;
  } seen{&r, {}};
  r.usb.on_host_bytes = [](void *ctx) {
    auto *s = static_cast<Seen *>(ctx);
    s->sent_at_call.push_back(s->rig->sent.size());
  };
  r.usb.on_host_bytes_ctx = &seen;
  const std::size_t before = r.sent.size();
  send_out(plain(GK_PROTO_PKT_CMD_GET_INFO, 1));
  for (const Bytes &rep : reports_of(encode(plain(GK_PROTO_PKT_CMD_GET_INFO, 2)))) {
    ASSERT_TRUE(r.host.control_out(0x21, 0x09, 0x0200, 0, rep).ok);
  }
  // Once per report, each time before the reply to it was written: the board's link switch
  // there sends the reply down USB.
  ASSERT_EQ(seen.sent_at_call.size(), 2u);
  EXPECT_EQ(seen.sent_at_call[0], before);
  EXPECT_GT(seen.sent_at_call[1], before);
  EXPECT_GT(r.sent.size(), seen.sent_at_call[1]);
}

// ---- the link selector of the board (USART or USB, whichever the host spoke on last) ----

TEST(UsbLinkMux, WritesGoToTheSelectedLink) {
  gk::fw::test::CaptureLink a, b;
  a.space = 10;
  b.space = 100;
  const gk_fw_link la = a.link();
  const gk_fw_link lb = b.link();
  gk_fw_link_mux mux;
  gk_fw_link_mux_init(&mux, &la, &lb);
  const gk_fw_link l = gk_fw_link_mux_as_link(&mux);
  const std::uint8_t x[3] = {1, 2, 3};
  EXPECT_EQ(l.tx_space(l.ctx), 10u);
  l.write(l.ctx, x, 3);
  gk_fw_link_mux_select(&mux, 1);
  EXPECT_EQ(l.tx_space(l.ctx), 100u);
  l.write(l.ctx, x, 2);
  gk_fw_link_mux_select(&mux, 7);  // ignored
  gk_fw_link_mux_select(&mux, 1);  // no change
  EXPECT_EQ(mux.active, 1u);
  EXPECT_EQ(mux.switches, 1u);
  EXPECT_EQ(a.bytes, (Bytes{1, 2, 3}));
  EXPECT_EQ(b.bytes, (Bytes{1, 2}));
}

}  // namespace
