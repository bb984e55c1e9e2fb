// SPDX-License-Identifier: Apache-2.0
// The USB-HID link of the firmware (app/hid_link.c) on the host: the device's framed stream out
// as 64-byte IN reports, host commands in as OUT reports, in the shared report layout
// (sdk/src/protocol/gk_hid_report.h), decoded by the SDK's own decoder.
#include <gtest/gtest.h>

#include <array>
#include <vector>

#include "fw_test_support.hpp"

extern "C" {
#include "app/hid_link.h"
}

namespace {

using gk::fw::test::plain;
using gk::fw::test::Rig;
using Report = std::array<std::uint8_t, GK_HID_REPORT_BYTES>;

std::vector<std::uint8_t> encode(const gk_proto_packet &p) {
  std::vector<std::uint8_t> frame(GK_PROTO_MAX_FRAME_BYTES);
  std::size_t n = 0;
  EXPECT_EQ(gk_proto_encode(frame.data(), frame.size(), &n, &p), GK_PROTO_OK);
  frame.resize(n);
  return frame;
}

struct HidLink : ::testing::Test {
  HidLink() {
    gk_fw_hid_link_init(&hid);
    const gk_fw_identity id{"GK-HID-TEST", 0x48494431u, GK_PROTO_SIDE_RIGHT};
    const gk_fw_link link = gk_fw_hid_link_as_link(&hid);
    gk_fw_device_init(&rig.dev, &id, &link, &rig.bus, &rig.flash);
  }
  // Every IN report the link has, in order.
  std::vector<Report> drain() {
    std::vector<Report> out;
    Report r{};
    while (gk_fw_hid_link_next_in_report(&hid, r.data())) out.push_back(r);
    return out;
  }
  // The stream bytes of reports, through the shared unpack function.
  static std::vector<std::uint8_t> bytes_of(const std::vector<Report> &reports) {
    std::vector<std::uint8_t> out;
    for (const Report &r : reports) {
      const std::uint8_t *data = nullptr;
      std::size_t n = 0;
      EXPECT_EQ(gk_hid_report_unpack(&data, &n, r.data(), r.size()), GK_HID_OK);
      if (n > 0) out.insert(out.end(), data, data + n);
    }
    return out;
  }
  std::vector<gk_proto_packet> decode(const std::vector<std::uint8_t> &bytes) {
    std::vector<gk_proto_packet> out;
    const std::uint8_t *p = bytes.data();
    std::size_t n = bytes.size();
    gk_proto_packet pkt{};
    while (gk_proto_decoder_next(&rig.decoder, &p, &n, &pkt)) out.push_back(pkt);
    return out;
  }
  // Sends @p bytes as OUT reports of at most @p per_report stream bytes each.
  void send(const std::vector<std::uint8_t> &bytes, std::size_t per_report = GK_HID_REPORT_DATA_MAX,
            std::uint64_t now_us = 0) {
    for (std::size_t done = 0; done < bytes.size();) {
      Report r{};
      std::size_t taken = 0;
      const std::size_t n = std::min(per_report, bytes.size() - done);
      ASSERT_EQ(gk_hid_report_pack(r.data(), &taken, bytes.data() + done, n), GK_HID_OK);
      ASSERT_EQ(gk_fw_hid_link_out_report(&hid, &rig.dev, r.data(), r.size(), now_us, now_us),
                GK_HID_OK);
      done += taken;
    }
  }
  Rig rig;
  gk_fw_hid_link hid{};
};

TEST_F(HidLink, HelloLeavesAsFullReportsAndDecodes) {
  const auto reports = drain();
  // DEVICE_INFO of 18 units (protocol 1.2) is a 226-byte frame: 63 + 63 + 63 + 37.
  ASSERT_EQ(reports.size(), 4u);
  EXPECT_EQ(reports[0][0], 63);
  EXPECT_EQ(reports[1][0], 63);
  EXPECT_EQ(reports[2][0], 63);
  EXPECT_EQ(reports[3][0], 37);
  for (std::size_t i = 1 + 37; i < GK_HID_REPORT_BYTES; ++i) EXPECT_EQ(reports[3][i], 0) << i;
  EXPECT_EQ(hid.stats.in_reports, 4u);
  EXPECT_EQ(hid.stats.in_bytes, 226u);
  EXPECT_EQ(gk_fw_hid_link_pending(&hid), 0u);

  const auto pkts = decode(bytes_of(reports));
  ASSERT_EQ(pkts.size(), 1u);
  ASSERT_EQ(pkts[0].type, GK_PROTO_PKT_DEVICE_INFO);
  EXPECT_STREQ(pkts[0].body.device_info.serial, "GK-HID-TEST");
  EXPECT_EQ(pkts[0].body.device_info.token, 0);
  EXPECT_EQ(pkts[0].body.device_info.unit_count, 18);
}

TEST_F(HidLink, EmptyQueueMakesNoReport) {
  drain();
  Report r{};
  r.fill(0xAA);
  EXPECT_EQ(gk_fw_hid_link_next_in_report(&hid, r.data()), 0);
  EXPECT_EQ(r[0], 0xAA);  // untouched
}

TEST_F(HidLink, CommandsAcrossReportsReachTheParser) {
  drain();
  // GET_INFO one stream byte per report: the parser sees the bytes, not the reports.
  send(encode(plain(GK_PROTO_PKT_CMD_GET_INFO, 0x4242)), 1);
  auto pkts = decode(bytes_of(drain()));
  ASSERT_EQ(pkts.size(), 1u);
  ASSERT_EQ(pkts[0].type, GK_PROTO_PKT_DEVICE_INFO);
  EXPECT_EQ(pkts[0].body.device_info.token, 0x4242);

  // A 256-byte calibration chunk: a 279-byte frame in five reports.
  gk_proto_packet w{};
  w.type = GK_PROTO_PKT_CMD_WRITE_CALIB;
  w.body.write_calib.token = 7;
  w.body.write_calib.total_length = 256;
  w.body.write_calib.length = 256;
  for (int i = 0; i < 256; ++i) w.body.write_calib.data[i] = static_cast<std::uint8_t>(i * 7 + 1);
  const auto frame = encode(w);
  EXPECT_EQ(GK_HID_REPORTS_FOR_BYTES(frame.size()), 5u);
  const std::uint32_t before = hid.stats.out_reports;
  send(frame);
  EXPECT_EQ(hid.stats.out_reports - before, 5u);
  pkts = decode(bytes_of(drain()));
  ASSERT_EQ(pkts.size(), 1u);
  ASSERT_EQ(pkts[0].type, GK_PROTO_PKT_ACK);
  EXPECT_EQ(pkts[0].body.ack.token, 7);
  EXPECT_EQ(rig.dev.staging_filled, 256u);
  EXPECT_EQ(rig.dev.staging[255], static_cast<std::uint8_t>(255 * 7 + 1));
  EXPECT_EQ(rig.dev.stats.rx_bad_frames, 0u);
}

TEST_F(HidLink, BadOutReportsAreRefusedAndTheNextCommandWorks) {
  drain();
  const auto get_info = encode(plain(GK_PROTO_PKT_CMD_GET_INFO, 0x0101));
  Report r{};
  std::size_t taken = 0;
  ASSERT_EQ(gk_hid_report_pack(r.data(), &taken, get_info.data(), get_info.size()), GK_HID_OK);

  Report bad = r;
  bad[0] = 64;  // more than a report holds
  EXPECT_EQ(gk_fw_hid_link_out_report(&hid, &rig.dev, bad.data(), bad.size(), 0, 0),
            GK_HID_ERR_LENGTH);
  EXPECT_EQ(hid.last_out_error, GK_HID_ERR_LENGTH);
  EXPECT_EQ(gk_fw_hid_link_out_report(&hid, &rig.dev, r.data(), 0, 0, 0), GK_HID_ERR_REPORT_SIZE);
  EXPECT_EQ(gk_fw_hid_link_out_report(&hid, &rig.dev, r.data(), 65, 0, 0), GK_HID_ERR_REPORT_SIZE);
  // A short report whose length byte counts past its end.
  EXPECT_EQ(gk_fw_hid_link_out_report(&hid, &rig.dev, r.data(), 5, 0, 0), GK_HID_ERR_TRUNCATED);
  EXPECT_EQ(hid.last_out_error, GK_HID_ERR_TRUNCATED);
  EXPECT_EQ(hid.stats.out_bad_reports, 4u);
  EXPECT_EQ(hid.stats.out_reports, 0u);
  // None of it reached the parser: no reply, no bad frame, no command.
  EXPECT_TRUE(drain().empty());
  EXPECT_EQ(rig.dev.stats.commands, 0u);
  EXPECT_EQ(rig.dev.stats.rx_bad_frames, 0u);

  // A refused report in the middle of a command loses that command only.
  const auto start = encode(plain(GK_PROTO_PKT_CMD_START, 0x0202));
  std::vector<std::uint8_t> half(start.begin(), start.begin() + 4);
  send(half, 2);
  EXPECT_EQ(gk_fw_hid_link_out_report(&hid, &rig.dev, bad.data(), bad.size(), 0, 0),
            GK_HID_ERR_LENGTH);
  send(std::vector<std::uint8_t>(start.begin() + 6, start.end()));
  EXPECT_TRUE(decode(bytes_of(drain())).empty());
  EXPECT_EQ(rig.dev.stats.rx_bad_frames, 1u);
  EXPECT_EQ(rig.dev.streaming, 0);

  send(get_info);
  const auto pkts = decode(bytes_of(drain()));
  ASSERT_EQ(pkts.size(), 1u);
  EXPECT_EQ(pkts[0].type, GK_PROTO_PKT_DEVICE_INFO);
  EXPECT_EQ(pkts[0].body.device_info.token, 0x0101);
}

TEST_F(HidLink, SampleFramesWrapTheRingIntact) {
  drain();
  send(encode(plain(GK_PROTO_PKT_CMD_START, 3)), GK_HID_REPORT_DATA_MAX, 0);
  ASSERT_EQ(decode(bytes_of(drain())).size(), 1u);  // the ACK
  // 40 frames of 366 bytes through a 2048-byte ring, drained every frame: the ring wraps 7
  // times, reports stay full except each frame's last, every frame decodes in order.
  std::vector<gk_proto_packet> frames;
  std::uint32_t sweep = 0;
  for (std::uint64_t t = 0; frames.size() < 40; t += 1000) {
    if (gk_fw_device_frame_due(&rig.dev, t)) gk_fw_sim_motion(&rig.sim, sweep++, rig.dev.rate_hz);
    gk_fw_device_poll(&rig.dev, t);
    for (const auto &p : decode(bytes_of(drain()))) frames.push_back(p);
  }
  for (std::size_t i = 0; i < frames.size(); ++i) {
    ASSERT_EQ(frames[i].type, GK_PROTO_PKT_RAW_SAMPLES);
    EXPECT_EQ(frames[i].body.raw.seq, i);
  }
  EXPECT_EQ(rig.decoder.stats.crc_errors, 0u);
  EXPECT_EQ(rig.dev.stats.frames_dropped, 0u);
}

TEST_F(HidLink, AFullQueueDropsWholeFrames) {
  drain();
  send(encode(plain(GK_PROTO_PKT_CMD_START, 3)));
  drain();
  // Nobody reads the IN endpoint: five frames fit 2048 bytes (at most 5 x 366 = 1830), the
  // sixth does not and is dropped whole; the frames queued are intact.
  std::uint32_t sweep = 0;
  for (std::uint64_t t = 0; t <= 50000; t += 10000) {
    gk_fw_sim_motion(&rig.sim, sweep++, rig.dev.rate_hz);
    gk_fw_device_poll(&rig.dev, t);
  }
  EXPECT_EQ(rig.dev.stats.frames_sent, 5u);
  EXPECT_EQ(rig.dev.stats.frames_dropped, 1u);
  const std::size_t pending = gk_fw_hid_link_pending(&hid);
  EXPECT_GT(pending, 4u * 366u);
  EXPECT_LE(pending, 5u * 366u);
  const std::uint32_t in_bytes = hid.stats.in_bytes;
  const auto pkts = decode(bytes_of(drain()));
  EXPECT_EQ(hid.stats.in_bytes - in_bytes, pending);
  ASSERT_EQ(pkts.size(), 5u);
  for (std::uint32_t i = 0; i < 5; ++i) EXPECT_EQ(pkts[i].body.raw.seq, i);
  EXPECT_EQ(rig.decoder.stats.crc_errors, 0u);
}

}  // namespace
