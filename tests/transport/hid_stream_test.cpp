// SPDX-License-Identifier: Apache-2.0
// hid://: the shared report layout (protocol/gk_hid_report.h), the URI's VID:PID[/SERIAL] part,
// and HidStream over an in-process report pipe: bytes across reports, bad reports refused with
// nothing lost after them, close() from another thread, the device going away and being
// opened again (the reopener the engine's reconnection uses).
#include <gtest/gtest.h>

#include <array>
#include <numeric>
#include <thread>
#include <vector>

#include "protocol/gk_protocol.h"
#include "transport/fault_stream.hpp"
#include "transport/hid_report_pipe.hpp"
#include "transport/hid_stream.hpp"
#include "util/error.hpp"

namespace {

using gk::test::in_report;
using gk::test::ReportPipe;
using gk::transport::HidStream;
using gk::transport::IoStatus;
using namespace std::chrono_literals;

std::vector<std::uint8_t> iota_bytes(std::size_t n, std::uint8_t first = 1) {
  std::vector<std::uint8_t> v(n);
  std::iota(v.begin(), v.end(), first);
  return v;
}

// ---- the report layout ------------------------------------------------------------------

TEST(HidReport, PackSplitsIntoFullReportsAndAShortLast) {
  const auto bytes = iota_bytes(130);
  std::array<std::uint8_t, 3 * GK_HID_REPORT_BYTES> reports{};
  reports.fill(0xEE);
  std::size_t count = 0;
  ASSERT_EQ(gk_hid_reports_pack(reports.data(), 3, &count, bytes.data(), bytes.size()), GK_HID_OK);
  EXPECT_EQ(count, 3u);
  EXPECT_EQ(GK_HID_REPORTS_FOR_BYTES(130u), 3u);
  EXPECT_EQ(reports[0], 63);
  EXPECT_EQ(reports[64], 63);
  EXPECT_EQ(reports[128], 4);
  std::vector<std::uint8_t> back;
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint8_t *data = nullptr;
    std::size_t n = 0;
    ASSERT_EQ(gk_hid_report_unpack(&data, &n, reports.data() + i * 64, 64), GK_HID_OK);
    back.insert(back.end(), data, data + n);
  }
  EXPECT_EQ(back, bytes);
  // Zero padding after the last report's 4 bytes: nothing of the old buffer shows.
  for (std::size_t i = 128 + 1 + 4; i < reports.size(); ++i) EXPECT_EQ(reports[i], 0) << i;
}

TEST(HidReport, PackRefusesTooFewReportsAndWritesNothing) {
  const auto bytes = iota_bytes(127);  // 63 + 63 + 1: three reports
  std::array<std::uint8_t, 2 * GK_HID_REPORT_BYTES> reports{};
  reports.fill(0xEE);
  std::size_t count = 0;
  EXPECT_EQ(gk_hid_reports_pack(reports.data(), 2, &count, bytes.data(), bytes.size()),
            GK_HID_ERR_BUFFER_TOO_SMALL);
  EXPECT_EQ(count, 3u);
  for (std::uint8_t b : reports) EXPECT_EQ(b, 0xEE);
  EXPECT_EQ(gk_hid_reports_pack(reports.data(), 2, &count, nullptr, 0), GK_HID_OK);
  EXPECT_EQ(count, 0u);
  EXPECT_EQ(gk_hid_reports_pack(nullptr, 2, &count, bytes.data(), 1), GK_HID_ERR_INVALID_ARGUMENT);
}

TEST(HidReport, SinglePackTakesAtMost63) {
  const auto bytes = iota_bytes(100);
  std::array<std::uint8_t, GK_HID_REPORT_BYTES> r{};
  std::size_t taken = 0;
  ASSERT_EQ(gk_hid_report_pack(r.data(), &taken, bytes.data(), bytes.size()), GK_HID_OK);
  EXPECT_EQ(taken, 63u);
  EXPECT_EQ(r[0], 63);
  EXPECT_EQ(r[1], 1);
  EXPECT_EQ(r[63], 63);
  ASSERT_EQ(gk_hid_report_pack(r.data(), &taken, nullptr, 0), GK_HID_OK);  // an empty report
  EXPECT_EQ(taken, 0u);
  EXPECT_EQ(r[0], 0);
  EXPECT_EQ(gk_hid_report_pack(r.data(), &taken, nullptr, 5), GK_HID_ERR_INVALID_ARGUMENT);
}

TEST(HidReport, UnpackRefusesBadSizesAndLengths) {
  std::array<std::uint8_t, GK_HID_REPORT_BYTES + 1> r{};
  const std::uint8_t *data = reinterpret_cast<const std::uint8_t *>(1);
  std::size_t n = 99;
  // Size: 0 or above 64 (a report ID byte the descriptor does not have).
  EXPECT_EQ(gk_hid_report_unpack(&data, &n, r.data(), 0), GK_HID_ERR_REPORT_SIZE);
  EXPECT_EQ(data, nullptr);
  EXPECT_EQ(n, 0u);
  EXPECT_EQ(gk_hid_report_unpack(&data, &n, r.data(), 65), GK_HID_ERR_REPORT_SIZE);
  // Length byte above 63.
  r[0] = 64;
  EXPECT_EQ(gk_hid_report_unpack(&data, &n, r.data(), 64), GK_HID_ERR_LENGTH);
  r[0] = 255;
  EXPECT_EQ(gk_hid_report_unpack(&data, &n, r.data(), 64), GK_HID_ERR_LENGTH);
  // Length byte past a short report's end; a short report holding all its bytes is fine.
  r[0] = 10;
  EXPECT_EQ(gk_hid_report_unpack(&data, &n, r.data(), 10), GK_HID_ERR_TRUNCATED);
  EXPECT_EQ(n, 0u);
  ASSERT_EQ(gk_hid_report_unpack(&data, &n, r.data(), 11), GK_HID_OK);
  EXPECT_EQ(n, 10u);
  EXPECT_EQ(data, r.data() + 1);
  r[0] = 63;
  ASSERT_EQ(gk_hid_report_unpack(&data, &n, r.data(), 64), GK_HID_OK);
  EXPECT_EQ(n, 63u);
  r[0] = 0;
  ASSERT_EQ(gk_hid_report_unpack(&data, &n, r.data(), 64), GK_HID_OK);
  EXPECT_EQ(n, 0u);
  EXPECT_EQ(data, nullptr);
  EXPECT_EQ(gk_hid_report_unpack(nullptr, &n, r.data(), 64), GK_HID_ERR_INVALID_ARGUMENT);
  EXPECT_STREQ(gk_hid_result_string(GK_HID_ERR_LENGTH), "GK_HID_ERR_LENGTH");
  EXPECT_STREQ(gk_hid_result_string(static_cast<gk_hid_result>(-77)), "GK_HID_ERR_UNRECOGNIZED");
}

// The descriptor, read item by item (HID 1.11 section 6.2.2 short items): one vendor
// collection with 64 bytes in and 64 bytes out, and no Report ID item.
TEST(HidReport, DescriptorDeclares64ByteReportsWithoutIds) {
  const std::uint8_t *d = gk_hid_report_descriptor;
  const std::size_t size = gk_hid_report_descriptor_size;
  std::uint32_t usage_page = 0, report_size = 0, report_count = 0, first_usage = 0;
  int input_bits = 0, output_bits = 0, depth = 0, collections = 0;
  for (std::size_t i = 0; i < size;) {
    const std::uint8_t prefix = d[i];
    const std::size_t len = (prefix & 3u) == 3u ? 4u : (prefix & 3u);
    ASSERT_LE(i + 1 + len, size) << "item at " << i << " runs past the end";
    std::uint32_t value = 0;
    for (std::size_t k = 0; k < len; ++k) value |= std::uint32_t{d[i + 1 + k]} << (8 * k);
    switch (prefix & 0xFCu) {
      case 0x04:
        usage_page = value;
        break;
      case 0x08:
        if (first_usage == 0) first_usage = value;
        break;
      case 0x74:
        report_size = value;
        break;
      case 0x94:
        report_count = value;
        break;
      case 0x84:
        FAIL() << "Report ID item: the reports must carry no ID";
        break;
      case 0x80:
        input_bits += static_cast<int>(report_size * report_count);
        break;
      case 0x90:
        output_bits += static_cast<int>(report_size * report_count);
        break;
      case 0xA0:
        ++depth;
        ++collections;
        break;
      case 0xC0:
        --depth;
        break;
      default:
        break;
    }
    i += 1 + len;
  }
  EXPECT_EQ(usage_page, GK_HID_USAGE_PAGE);
  EXPECT_EQ(first_usage, GK_HID_USAGE);
  EXPECT_EQ(input_bits, 8 * static_cast<int>(GK_HID_REPORT_BYTES));
  EXPECT_EQ(output_bits, 8 * static_cast<int>(GK_HID_REPORT_BYTES));
  EXPECT_EQ(depth, 0);
  EXPECT_EQ(collections, 1);
}

// ---- hid://VID:PID[/SERIAL] ---------------------------------------------------------------

TEST(HidSelector, ParsesIdsAndSerial) {
  std::string error;
  auto s = gk::transport::parse_hid_selector("", error);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->vendor_id, 0x1209);
  EXPECT_EQ(s->product_id, 0x0001);
  EXPECT_FALSE(s->serial);
  s = gk::transport::parse_hid_selector("1209:0001", error);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->product_id, 1);
  s = gk::transport::parse_hid_selector("abCD:1/GK-R-0007", error);
  ASSERT_TRUE(s) << error;
  EXPECT_EQ(s->vendor_id, 0xABCD);
  EXPECT_EQ(s->product_id, 1);
  EXPECT_EQ(s->serial, "GK-R-0007");
  s = gk::transport::parse_hid_selector("1209:0001/a/b c", error);  // everything after the first /
  ASSERT_TRUE(s);
  EXPECT_EQ(s->serial, "a/b c");
}

TEST(HidSelector, RefusesMalformedNamingTheProblem) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"1209", "no ':' between vendor and product ID"},
      {"1209:", "product ID '' is not 1 to 4 hex digits"},
      {":0001", "vendor ID '' is not 1 to 4 hex digits"},
      {"12g9:0001", "vendor ID '12g9' is not 1 to 4 hex digits"},
      {"12090:0001", "vendor ID '12090' is not 1 to 4 hex digits"},
      {"1209:0001:2", "product ID '0001:2' is not 1 to 4 hex digits"},
      {"1209:-1", "product ID '-1'"},
      {"0000:0001", "vendor ID 0 names no device"},
      {"1209:0", "product ID 0 names no device"},
      {"1209:0001/", "empty serial number after '/'"},
      {std::string("1209:0001/a\x01", 12), "control character (0x01)"},
  };
  for (const auto &[text, expected] : cases) {
    std::string error;
    EXPECT_FALSE(gk::transport::parse_hid_selector(text, error)) << text;
    EXPECT_NE(error.find(expected), std::string::npos) << text << " -> " << error;
    EXPECT_NE(error.find("hid://1209:0001"), std::string::npos) << "shows the form: " << error;
  }
}

TEST(HidSelector, UriEscapesTheSerial) {
  EXPECT_EQ(gk::transport::hid_uri(0x1209, 0x0001, ""), "hid://1209:0001");
  EXPECT_EQ(gk::transport::hid_uri(0xABCD, 0x00EF, "GK-R_1.~"), "hid://abcd:00ef/GK-R_1.~");
  EXPECT_EQ(gk::transport::hid_uri(0x1209, 0x0001, "a/b?c%d e&"),
            "hid://1209:0001/a%2Fb%3Fc%25d%20e%26");
}

// ---- HidStream over the pipe -------------------------------------------------------------

struct Stream : ::testing::Test {
  std::shared_ptr<ReportPipe> pipe = std::make_shared<ReportPipe>();
  HidStream stream{pipe->host_end(), "hid://1209:0001/TEST"};

  // Everything readable now, through reads of @p chunk bytes.
  std::vector<std::uint8_t> read_all(std::size_t chunk = 4096) {
    std::vector<std::uint8_t> out;
    std::vector<std::uint8_t> buf(chunk);
    for (;;) {
      const auto r = stream.read(buf, 0ns);
      if (r.status != IoStatus::Ok) {
        EXPECT_EQ(r.status, IoStatus::Timeout);
        return out;
      }
      out.insert(out.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(r.bytes));
    }
  }
};

TEST_F(Stream, ReadsBytesAcrossReportsAndKeepsWhatDoesNotFit) {
  const auto bytes = iota_bytes(200);
  for (std::size_t at = 0; at < bytes.size(); at += 63) {
    const std::size_t n = std::min<std::size_t>(63, bytes.size() - at);
    pipe->push_in(in_report(std::vector<std::uint8_t>(bytes.begin() + at, bytes.begin() + at + n)));
  }
  pipe->push_in(in_report({}));  // an empty report in between is skipped
  pipe->push_in(in_report({0xA5}));
  auto expected = bytes;
  expected.push_back(0xA5);
  EXPECT_EQ(read_all(10), expected);  // small reads: every report's rest comes next
  EXPECT_EQ(stream.reports(), 6u);
  EXPECT_EQ(stream.bad_reports(), 0u);
}

TEST_F(Stream, BadReportsAreRefusedWithAClearErrorAndNothingAfterIsLost) {
  pipe->push_in(in_report({1, 2, 3}));
  auto too_long = in_report({9, 9});
  too_long[0] = 64;
  pipe->push_in(too_long);
  pipe->push_in(in_report({4, 5}));
  std::vector<std::uint8_t> short_report = {10, 7, 7, 7};  // says 10 bytes, has 3
  pipe->push_in(short_report);
  pipe->push_in(std::vector<std::uint8_t>(GK_HID_REPORT_BYTES + 1, 1));  // a report ID in front?
  pipe->push_in({});                                                     // 0 bytes
  pipe->push_in(in_report({6}));
  EXPECT_EQ(read_all(), (std::vector<std::uint8_t>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(stream.bad_reports(), 4u);
  EXPECT_EQ(stream.reports(), 3u);
  // The message names the last refusal and why; not the stream, which the engine puts in front.
  const std::string e = stream.error_message();
  EXPECT_EQ(e.find("hid://"), std::string::npos) << e;
  EXPECT_NE(e.find("GK_HID_ERR_REPORT_SIZE"), std::string::npos) << e;
  EXPECT_NE(e.find("0 bytes"), std::string::npos) << e;
  EXPECT_NE(e.find("4 refused so far"), std::string::npos) << e;
}

TEST_F(Stream, EachRefusalSaysWhy) {
  const auto refusal_of = [&](std::vector<std::uint8_t> report) {
    pipe->push_in(std::move(report));
    read_all();
    return stream.error_message();
  };
  auto r = in_report({1});
  r[0] = 70;
  EXPECT_NE(refusal_of(r).find("length byte is 70, at most 63"), std::string::npos);
  EXPECT_NE(refusal_of({5, 1, 2}).find("length byte is 5 but the report has only 3 bytes"),
            std::string::npos);
  EXPECT_NE(refusal_of(std::vector<std::uint8_t>(65, 0)).find("65 bytes, more than the 64"),
            std::string::npos);
}

TEST_F(Stream, ABadReportCostsOneFrameAndTheNextDecodes) {
  // Three DEVICE_INFO frames in reports; the second frame's middle report is damaged.
  gk_proto_packet p{};
  p.type = GK_PROTO_PKT_DEVICE_INFO;
  p.body.device_info.protocol_major = GK_PROTO_VERSION_MAJOR;
  p.body.device_info.unit_count = 18;
  std::vector<std::uint8_t> all;
  for (std::uint16_t token = 1; token <= 3; ++token) {
    p.body.device_info.token = token;
    std::vector<std::uint8_t> frame(GK_PROTO_MAX_FRAME_BYTES);
    std::size_t n = 0;
    ASSERT_EQ(gk_proto_encode(frame.data(), frame.size(), &n, &p), GK_PROTO_OK);
    all.insert(all.end(), frame.begin(), frame.begin() + static_cast<std::ptrdiff_t>(n));
  }
  const std::size_t frame_len = all.size() / 3;
  std::size_t report_index = 0;
  for (std::size_t at = 0; at < all.size(); at += 63, ++report_index) {
    const std::size_t n = std::min<std::size_t>(63, all.size() - at);
    auto r = in_report(std::vector<std::uint8_t>(all.begin() + at, all.begin() + at + n));
    if (at > frame_len + 10 && at < 2 * frame_len - 63) r[0] = 200;  // inside frame 2
    pipe->push_in(r);
  }
  const auto bytes = read_all();
  EXPECT_EQ(stream.bad_reports(), 1u);
  gk_proto_decoder decoder{};
  gk_proto_decoder_init(&decoder);
  const std::uint8_t *b = bytes.data();
  std::size_t left = bytes.size();
  gk_proto_packet got{};
  std::vector<std::uint16_t> tokens;
  while (gk_proto_decoder_next(&decoder, &b, &left, &got))
    tokens.push_back(got.body.device_info.token);
  EXPECT_EQ(tokens, (std::vector<std::uint16_t>{1, 3}));
}

TEST_F(Stream, WritePacksCommandsIntoOutputReports) {
  const auto bytes = iota_bytes(130);
  const auto r = stream.write(bytes);
  EXPECT_EQ(r.status, IoStatus::Ok);
  EXPECT_EQ(r.bytes, 130u);
  std::vector<std::uint8_t> back;
  std::vector<std::uint8_t> lengths;
  while (auto out = pipe->pop_out()) {
    const std::uint8_t *data = nullptr;
    std::size_t n = 0;
    ASSERT_EQ(gk_hid_report_unpack(&data, &n, out->data(), out->size()), GK_HID_OK);
    lengths.push_back(static_cast<std::uint8_t>(n));
    back.insert(back.end(), data, data + n);
  }
  EXPECT_EQ(lengths, (std::vector<std::uint8_t>{63, 63, 4}));
  EXPECT_EQ(back, bytes);
}

TEST_F(Stream, CloseFromAnotherThreadWakesABlockedRead) {
  gk::transport::IoResult result{};
  std::thread reader([&] {
    std::array<std::uint8_t, 64> buf{};
    result = stream.read(buf, 30s);  // far longer than the test may take
  });
  // The close happens while the reader waits (or before it starts: Closed either way).
  std::this_thread::sleep_for(50ms);
  stream.close();
  reader.join();
  EXPECT_EQ(result.status, IoStatus::Closed);
  EXPECT_TRUE(pipe->host_closed());  // the device was released once the read left
  std::array<std::uint8_t, 8> buf{};
  EXPECT_EQ(stream.read(buf, 0ns).status, IoStatus::Closed);
  EXPECT_EQ(stream.write(buf).status, IoStatus::Closed);
}

TEST_F(Stream, UnplugGivesDisconnectedWithTheDevicesMessage) {
  pipe->push_in(in_report({1, 2}));
  gk::transport::IoResult first{}, second{};
  std::thread reader([&] {
    std::array<std::uint8_t, 64> buf{};
    first = stream.read(buf, 30s);
    second = stream.read(buf, 30s);  // blocks until the unplug
  });
  std::this_thread::sleep_for(20ms);
  pipe->unplug();
  reader.join();
  EXPECT_EQ(first.status, IoStatus::Ok);
  EXPECT_EQ(second.status, IoStatus::Disconnected);
  const std::string e = stream.error_message();
  EXPECT_EQ(e.find("hid://"), std::string::npos) << e;  // the engine names the link
  EXPECT_NE(e.find("the pipe was unplugged"), std::string::npos) << e;
  std::array<std::uint8_t, 8> buf{};
  EXPECT_EQ(stream.read(buf, 0ns).status, IoStatus::Disconnected);  // and stays so
  EXPECT_EQ(stream.write(buf).status, IoStatus::Disconnected);
}

TEST_F(Stream, ReadTimesOutWhenNothingComes) {
  std::array<std::uint8_t, 8> buf{};
  EXPECT_EQ(stream.read(buf, 0ns).status, IoStatus::Timeout);
  EXPECT_EQ(stream.read(buf, 30ms).status, IoStatus::Timeout);  // more than one slice
}

// ---- opening the device again -------------------------------------------------------------

TEST(HidReopen, WithoutAnOpenerThereIsNoReopener) {
  auto pipe = std::make_shared<ReportPipe>();
  const HidStream stream{pipe->host_end(), "hid://1209:0001/TEST"};
  EXPECT_FALSE(stream.reopener()) << "the engine must stop at DISCONNECTED, not call an empty one";
}

TEST(HidReopen, NoDeviceIsRefused) {
  try {
    HidStream stream{nullptr, "hid://1209:0001/TEST"};
    FAIL() << "a HidStream without a device was made";
  } catch (const gk::util::Error &e) {
    EXPECT_EQ(e.code(), gk::util::Errc::invalid_argument);
    EXPECT_NE(std::string(e.what()).find("hid://1209:0001/TEST"), std::string::npos) << e.what();
  }
}

TEST(HidReopen, TheReopenedStreamReadsTheNewDeviceAndCanComeBackAgain) {
  auto first = std::make_shared<ReportPipe>();
  std::vector<std::shared_ptr<ReportPipe>> plugged;  // what the opener hands out, in turn
  int opened = 0;
  gk::transport::ReportDeviceOpener opener = [&]() -> std::unique_ptr<gk::transport::ReportDevice> {
    if (opened == static_cast<int>(plugged.size())) {
      gk::util::raise(gk::util::Errc::not_found,
                      "hid://1209:0001/TEST: the glove is not connected");
    }
    return plugged[static_cast<std::size_t>(opened++)]->host_end();
  };
  HidStream stream{first->host_end(), "hid://1209:0001/TEST", opener};
  const gk::transport::Reopener reopen = stream.reopener();
  ASSERT_TRUE(reopen);

  first->unplug();
  std::vector<std::uint8_t> buf(64);
  EXPECT_EQ(stream.read(buf, 50ms).status, IoStatus::Disconnected);
  // Not back yet: the opener's error comes through as it is, for the engine's debug log.
  try {
    (void)reopen();
    FAIL() << "reopened with nothing plugged in";
  } catch (const gk::util::Error &e) {
    EXPECT_EQ(e.code(), gk::util::Errc::not_found);
  }

  plugged.push_back(std::make_shared<ReportPipe>());
  const std::unique_ptr<gk::transport::ByteStream> again = reopen();
  ASSERT_NE(again, nullptr);
  EXPECT_EQ(again->describe(), "hid://1209:0001/TEST");
  plugged[0]->push_in(in_report({7, 8, 9}));
  const auto r = again->read(buf, 1s);
  ASSERT_EQ(r.status, IoStatus::Ok);
  EXPECT_EQ(std::vector<std::uint8_t>(buf.begin(), buf.begin() + 3),
            (std::vector<std::uint8_t>{7, 8, 9}));
  const std::uint8_t command[] = {0x01, 0x02};
  EXPECT_EQ(again->write(command).status, IoStatus::Ok);
  EXPECT_EQ(plugged[0]->out_reports_total(), 1u);

  // The reopened stream reopens too: a glove may go away more than once.
  const gk::transport::Reopener reopen_again = again->reopener();
  ASSERT_TRUE(reopen_again);
  plugged.push_back(std::make_shared<ReportPipe>());
  EXPECT_NE(reopen_again(), nullptr);
  EXPECT_EQ(opened, 2);
}

TEST(HidReopen, AnOpenerThatReturnsNothingIsAnError) {
  auto pipe = std::make_shared<ReportPipe>();
  HidStream stream{pipe->host_end(), "hid://1209:0001/TEST",
                   [] { return std::unique_ptr<gk::transport::ReportDevice>(); }};
  try {
    (void)stream.reopener()();
    FAIL() << "a stream over no device was made";
  } catch (const gk::util::Error &e) {
    EXPECT_EQ(e.code(), gk::util::Errc::io);
  }
}

TEST(HidReopen, TheFaultWrapperReopensItsInnerStream) {
  auto pipe = std::make_shared<ReportPipe>();
  auto next = std::make_shared<ReportPipe>();
  auto inner = std::make_unique<HidStream>(
      pipe->host_end(), "hid://1209:0001/TEST",
      [next]() -> std::unique_ptr<gk::transport::ReportDevice> { return next->host_end(); });
  gk::transport::FaultConfig faults;
  faults.drop_rate = 0.5;
  gk::transport::FaultStream wrapped(std::move(inner), faults);
  const gk::transport::Reopener reopen = wrapped.reopener();
  ASSERT_TRUE(reopen);
  const std::unique_ptr<gk::transport::ByteStream> again = reopen();
  // The transport itself comes back, without the faults: every byte arrives.
  next->push_in(in_report({1, 2, 3, 4, 5, 6, 7, 8}));
  std::vector<std::uint8_t> buf(64);
  const auto r = again->read(buf, 1s);
  ASSERT_EQ(r.status, IoStatus::Ok);
  EXPECT_EQ(r.bytes, 8u);
  EXPECT_EQ(dynamic_cast<gk::transport::FaultStream *>(again.get()), nullptr);

  // A wrapper around a stream that cannot come back cannot either.
  auto plain = std::make_shared<ReportPipe>();
  gk::transport::FaultStream no_way(std::make_unique<HidStream>(plain->host_end(), "hid://x"),
                                    faults);
  EXPECT_FALSE(no_way.reopener());
}

}  // namespace
