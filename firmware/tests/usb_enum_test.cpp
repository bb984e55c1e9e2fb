// SPDX-License-Identifier: Apache-2.0
// Enumeration of the firmware's USB stack (app/usb_device.c) by a host model that follows
// USB 2.0 chapter 9 and HID 1.11 (tests/usb_host_model.hpp): the sequence Linux uses, every
// descriptor parsed and cross-checked with the shared report layout
// (sdk/src/protocol/gk_hid_report.h), and the control pipe's error paths.
#include <gtest/gtest.h>

#include <string>
#include <tuple>

#include "usb_rig.hpp"

namespace {

using gk::fw::usbtest::ConfigTree;
using gk::fw::usbtest::ControlResult;
using gk::fw::usbtest::DeviceDescriptor;
using gk::fw::usbtest::Handshake;
using gk::fw::usbtest::parse_config;
using gk::fw::usbtest::parse_device_descriptor;
using gk::fw::usbtest::parse_report_descriptor;
using gk::fw::usbtest::parse_string;
using gk::fw::usbtest::ReportLayout;
using gk::fw::usbtest::UsbRig;

std::string trace(const UsbRig &r) {
  std::string s;
  for (const std::string &l : r.host.log) s += l + "\n";
  return s;
}

// ---- enumeration for every endpoint-0 size and both address-timing kinds of controller ----

class UsbEnum : public ::testing::TestWithParam<std::tuple<int, bool>> {};

TEST_P(UsbEnum, EnumeratesLikeLinuxAndEveryDescriptorIsConsistent) {
  const auto [mps0, before_status] = GetParam();
  UsbRig r(static_cast<std::uint8_t>(mps0), before_status);
  const std::string err = r.host.enumerate_like_linux(5);
  ASSERT_EQ(err, "") << trace(r);
  EXPECT_EQ(r.usb.state, GK_FW_USB_STATE_CONFIGURED);
  EXPECT_EQ(r.ctl.address, 5);
  EXPECT_EQ(r.host.ep0_mps, mps0);

  DeviceDescriptor dd;
  ASSERT_EQ(parse_device_descriptor(r.host.device_descriptor, dd), "");
  EXPECT_EQ(dd.bcd_usb, 0x0200);
  EXPECT_EQ(dd.ep0_mps, mps0);
  EXPECT_EQ(dd.vendor, GK_HID_VENDOR_ID);
  EXPECT_EQ(dd.product, GK_HID_PRODUCT_ID);
  EXPECT_EQ(dd.bcd_device, (GK_FW_VERSION_MAJOR << 8) | (GK_FW_VERSION_MINOR << 4));
  EXPECT_EQ(dd.device_class, 0);  // per interface
  EXPECT_EQ(dd.configurations, 1);

  ASSERT_EQ(r.host.langids.size(), 1u);
  EXPECT_EQ(r.host.langids[0], 0x0409);
  EXPECT_EQ(r.host.product, GK_HID_PRODUCT_STRING);
  EXPECT_EQ(r.host.manufacturer, GK_FW_USB_MANUFACTURER);
  EXPECT_EQ(r.host.serial, "GK-USB-TEST-0042");

  ConfigTree t;
  ASSERT_EQ(parse_config(r.host.config_descriptor, t), "");
  EXPECT_EQ(t.interfaces_found, 1);
  EXPECT_EQ(t.interface_class, 3);     // HID
  EXPECT_EQ(t.interface_subclass, 0);  // no boot interface: GET/SET_PROTOCOL must STALL
  EXPECT_EQ(t.interface_protocol, 0);
  ASSERT_TRUE(t.has_hid);
  EXPECT_EQ(t.bcd_hid, 0x0111);
  EXPECT_EQ(t.hid_class_descriptor_type, 0x22);
  EXPECT_EQ(t.report_descriptor_length, r.host.report_descriptor.size());
  ASSERT_EQ(t.endpoints.size(), 2u);
  const auto &ein = t.endpoints[0].address & 0x80 ? t.endpoints[0] : t.endpoints[1];
  const auto &eout = t.endpoints[0].address & 0x80 ? t.endpoints[1] : t.endpoints[0];
  EXPECT_EQ(ein.address, GK_FW_USB_EP_IN);
  EXPECT_EQ(eout.address, GK_FW_USB_EP_OUT);
  EXPECT_EQ(ein.attributes & 3, 3);  // interrupt
  EXPECT_EQ(eout.attributes & 3, 3);
  EXPECT_EQ(ein.interval, 1);
  // One report is one packet: the reports' size is the endpoints' max packet size.
  EXPECT_EQ(ein.mps, GK_HID_REPORT_BYTES);
  EXPECT_EQ(eout.mps, GK_HID_REPORT_BYTES);

  // The report descriptor, through the item parser: no report IDs, so a report is exactly
  // GK_HID_REPORT_BYTES on the bus in both directions, as gk_hid_report.h says.
  ReportLayout layout;
  ASSERT_EQ(parse_report_descriptor(r.host.report_descriptor, layout), "");
  EXPECT_FALSE(layout.uses_report_ids);
  EXPECT_EQ(layout.input_bits, GK_HID_REPORT_BYTES * 8);
  EXPECT_EQ(layout.output_bits, GK_HID_REPORT_BYTES * 8);
  EXPECT_EQ(layout.feature_bits, 0u);
  EXPECT_EQ(layout.app_usage_page, GK_HID_USAGE_PAGE);
  EXPECT_EQ(layout.app_usage, GK_HID_USAGE);
  EXPECT_EQ(r.host.report_descriptor,
            std::vector<std::uint8_t>(gk_hid_report_descriptor,
                                      gk_hid_report_descriptor + gk_hid_report_descriptor_size));

  // The HID descriptor asked of the interface is the one inside the configuration.
  const ControlResult hid = r.host.get_descriptor(0x21, 0, 0, 9, 1);
  ASSERT_TRUE(hid.ok);
  EXPECT_EQ(hid.data, t.hid_descriptor);
  const ControlResult cfg = r.host.control_in(0x80, 8, 0, 0, 1);
  ASSERT_TRUE(cfg.ok);
  EXPECT_EQ(cfg.data, std::vector<std::uint8_t>{1});

  EXPECT_EQ(r.ctl.write_while_full, 0);
  EXPECT_EQ(r.ctl.oversize_writes, 0);
  EXPECT_EQ(r.usb.stats.stalls, 0u);
}

INSTANTIATE_TEST_SUITE_P(Ep0SizesAndAddressTiming, UsbEnum,
                         ::testing::Combine(::testing::Values(8, 16, 32, 64), ::testing::Bool()));

// ---- SET_ADDRESS timing (USB 2.0 section 9.4.6) ----

TEST(UsbAddress, StatusStageAtTheOldAddressThenOnlyTheNewOne) {
  for (const bool before_status : {false, true}) {
    UsbRig r(64, before_status);
    r.host.reset();
    const ControlResult a = r.host.control_out(0x00, 5, 23, 0, {});
    ASSERT_TRUE(a.ok) << "the status stage must be answered at address 0: " << a.error;
    EXPECT_EQ(r.ctl.address, 23);
    EXPECT_EQ(r.usb.state, GK_FW_USB_STATE_ADDRESS);
    // Address 0 is no longer answered; 23 is.
    EXPECT_FALSE(r.host.get_descriptor(1, 0, 0, 18).ok);
    r.host.use_address(23);
    EXPECT_TRUE(r.host.get_descriptor(1, 0, 0, 18).ok);
    EXPECT_EQ(r.host.control_out(0x00, 5, 128, 0, {}).stalled, true);  // 7-bit addresses
  }
}

// ---- truncation, multi-packet and zero-length packets ----

TEST(UsbControl, ShortWLengthTruncatesEveryDescriptor) {
  UsbRig r(8);
  ASSERT_EQ(r.host.enumerate_like_linux(3), "");
  const struct {
    std::uint8_t type, index, recipient;
    std::vector<std::uint8_t> full;
  } cases[] = {{1, 0, 0, r.host.device_descriptor},
               {2, 0, 0, r.host.config_descriptor},
               {0x22, 0, 1, r.host.report_descriptor}};
  for (const auto &c : cases) {
    for (const int len : {1, 2, 7, 8, 9, 17}) {
      const auto n = static_cast<std::uint16_t>(len);
      if (n >= c.full.size()) continue;
      const ControlResult got = r.host.get_descriptor(c.type, c.index, 0, n, c.recipient);
      ASSERT_TRUE(got.ok) << int(c.type) << " " << n;
      EXPECT_EQ(got.data, std::vector<std::uint8_t>(c.full.begin(), c.full.begin() + n));
      EXPECT_FALSE(r.ctl.in[0].full) << "nothing may stay queued after a truncated read";
    }
  }
  // A string read with wLength 2 gets its header: bLength says how much there is.
  const ControlResult s = r.host.get_descriptor(3, 2, 0x0409, 2);
  ASSERT_TRUE(s.ok);
  ASSERT_EQ(s.data.size(), 2u);
  EXPECT_EQ(s.data[0], 2 + 2 * std::string(GK_HID_PRODUCT_STRING).size());
}

TEST(UsbControl, DataEndingOnAPacketBoundaryGetsAZeroLengthPacket) {
  // "GK-TEST": a 16-byte string descriptor, two full 8-byte packets.
  UsbRig r(8, true, "GK-TEST");
  ASSERT_EQ(r.host.enumerate_like_linux(4), "");
  // wLength 255 > 16: the host needs the zero-length packet to know the data ended; without it
  // the third IN would be NAKed forever (the model reports "no answer").
  const ControlResult longer = r.host.get_descriptor(3, 3, 0x0409, 255);
  ASSERT_TRUE(longer.ok) << longer.error;
  std::string serial;
  ASSERT_EQ(parse_string(longer.data, serial), "");
  EXPECT_EQ(serial, "GK-TEST");
  // wLength 16 exactly: no zero-length packet (it would be left in the endpoint).
  const ControlResult exact = r.host.get_descriptor(3, 3, 0x0409, 16);
  ASSERT_TRUE(exact.ok);
  EXPECT_EQ(exact.data, longer.data);
  EXPECT_FALSE(r.ctl.in[0].full);
  EXPECT_EQ(r.ctl.write_while_full, 0);
}

TEST(UsbControl, SerialIsCutAndSanitised) {
  UsbRig r(64, true, "ABCDEFGHIJKLMNOPQRSTUVWXYZ0123");
  ASSERT_EQ(r.host.enumerate_like_linux(4), "");
  EXPECT_EQ(r.host.serial, "ABCDEFGHIJKLMNOPQRSTUVWX");  // 24 characters, gk_fw_identity's limit
  UsbRig q(64, true, "GK\x01\x7F");
  ASSERT_EQ(q.host.enumerate_like_linux(4), "");
  EXPECT_EQ(q.host.serial, "GK??");
}

TEST(UsbControl, AnEndpointZeroSizeUsbDoesNotAllowIsTakenAs64) {
  UsbRig r(7);
  EXPECT_EQ(r.usb.ep0_mps, 64);
  ASSERT_EQ(r.host.enumerate_like_linux(4), "");
  EXPECT_EQ(r.host.device_descriptor[7], 64);
}

// ---- refused requests ----

TEST(UsbControl, UnsupportedRequestsStallAndTheNextSetupWorks) {
  UsbRig r(16);
  ASSERT_EQ(r.host.enumerate_like_linux(7), "");
  const struct {
    std::uint8_t bm, req;
    std::uint16_t value, index, length;
    const char *what;
  } in_cases[] = {
      {0x80, 0x42, 0, 0, 8, "unknown standard request"},
      {0xC0, 0x01, 0, 0, 8, "vendor request"},
      {0x80, 6, 0x0600, 0, 10, "device qualifier (full-speed only device)"},
      {0x80, 6, 0x0700, 0, 9, "other-speed configuration"},
      {0x80, 6, 0x0309, 0x0409, 255, "string index 9"},
      {0x80, 6, 0x0201, 0, 9, "configuration index 1"},
      {0x80, 6, 0x0400, 0, 9, "interface descriptor on its own"},
      {0x81, 6, 0x2200, 1, 64, "report descriptor of interface 1"},
      {0xA1, 0x03, 0, 0, 1, "GET_PROTOCOL (no boot subclass)"},
      {0xA1, 0x01, 0x0300, 0, 64, "GET_REPORT(Feature)"},
      {0xA1, 0x01, 0x0101, 0, 64, "GET_REPORT of report ID 1"},
      {0x82, 0, 0, 0x82, 2, "GET_STATUS of a missing endpoint"},
      {0x80, 0, 0, 0, 0, "device-to-host request without data"},
  };
  std::uint32_t stalls = r.usb.stats.stalls;
  for (const auto &c : in_cases) {
    const ControlResult got = r.host.control_in(c.bm, c.req, c.value, c.index, c.length);
    EXPECT_TRUE(got.stalled) << c.what;
    EXPECT_EQ(r.usb.stats.stalls, ++stalls) << c.what;
    const ControlResult dev = r.host.get_descriptor(1, 0, 0, 18);
    ASSERT_TRUE(dev.ok) << "after " << c.what;
    EXPECT_EQ(dev.data, r.host.device_descriptor);
  }
  const struct {
    std::uint8_t bm, req;
    std::uint16_t value, index;
    const char *what;
  } out_cases[] = {
      {0x21, 0x0B, 0, 0, "SET_PROTOCOL"},
      {0x00, 3, 1, 0, "SET_FEATURE(DEVICE_REMOTE_WAKEUP): none declared"},
      {0x00, 3, 2, 0, "SET_FEATURE(TEST_MODE)"},
      {0x00, 9, 2, 0, "SET_CONFIGURATION(2)"},
      {0x00, 7, 0x0100, 0, "SET_DESCRIPTOR"},
      {0x00, 5, 9, 0, "SET_ADDRESS while configured"},
      {0x01, 11, 1, 0, "SET_INTERFACE alternate 1"},
      {0x21, 0x0A, 0x0001, 0, "SET_IDLE of report ID 1"},
      {0x02, 1, 0, 0x83, "CLEAR_FEATURE(HALT) of a missing endpoint"},
      {0x40, 0x10, 0, 0, "vendor OUT request"},
  };
  for (const auto &c : out_cases) {
    const ControlResult got = r.host.control_out(c.bm, c.req, c.value, c.index, {});
    EXPECT_TRUE(got.stalled) << c.what;
    EXPECT_EQ(r.usb.stats.stalls, ++stalls) << c.what;
    EXPECT_TRUE(r.host.control_in(0x80, 8, 0, 0, 1).ok) << "after " << c.what;
  }
  EXPECT_EQ(r.usb.state, GK_FW_USB_STATE_CONFIGURED);
  EXPECT_EQ(r.ctl.address, 7);
}

TEST(UsbControl, RequestsOutsideTheirStateStall) {
  UsbRig r(64);
  r.host.reset();
  // Default state: no configuration before an address (section 9.4.7).
  EXPECT_TRUE(r.host.control_out(0x00, 9, 1, 0, {}).stalled);
  EXPECT_TRUE(r.host.get_descriptor(1, 0, 0, 18).ok);
  ASSERT_TRUE(r.host.control_out(0x00, 5, 2, 0, {}).ok);
  r.host.use_address(2);
  // Address state: interface and class requests, the HID endpoints are not there yet.
  EXPECT_TRUE(r.host.control_out(0x21, 0x0A, 0, 0, {}).stalled);
  EXPECT_TRUE(r.host.get_descriptor(0x22, 0, 0, 64, 1).stalled);
  EXPECT_TRUE(r.host.control_in(0x82, 0, 0, 0x81, 2).stalled);
  EXPECT_TRUE(r.host.control_in(0x81, 0, 0, 0, 2).stalled);
  // Endpoint 0 is always there; configuration 0 reads back.
  const ControlResult st = r.host.control_in(0x82, 0, 0, 0x00, 2);
  ASSERT_TRUE(st.ok);
  EXPECT_EQ(st.data, (std::vector<std::uint8_t>{0, 0}));
  const ControlResult cfg = r.host.control_in(0x80, 8, 0, 0, 1);
  ASSERT_TRUE(cfg.ok);
  EXPECT_EQ(cfg.data, std::vector<std::uint8_t>{0});
  // Configured, then back to Address with SET_CONFIGURATION(0): the endpoints go away.
  ASSERT_TRUE(r.host.control_out(0x00, 9, 1, 0, {}).ok);
  EXPECT_TRUE(r.ctl.in[1].enabled);
  ASSERT_TRUE(r.host.control_out(0x00, 9, 0, 0, {}).ok);
  EXPECT_EQ(r.usb.state, GK_FW_USB_STATE_ADDRESS);
  EXPECT_FALSE(r.ctl.in[1].enabled);
  EXPECT_FALSE(r.ctl.out[1].enabled);
}

// ---- a SETUP in the middle of a transfer ----

TEST(UsbControl, SetupDuringAnInDataStageRestartsCleanly) {
  UsbRig r(8);
  ASSERT_EQ(r.host.enumerate_like_linux(6), "");
  const std::uint32_t aborted = r.usb.stats.aborted;
  // The 41-byte configuration in 8-byte packets: take two, then abandon it.
  ASSERT_EQ(r.host.setup({0x80, 6, 0, 2, 0, 0, 41, 0}), Handshake::kAck);
  std::vector<std::uint8_t> pkt;
  ASSERT_EQ(r.host.in(0, pkt), Handshake::kAck);
  ASSERT_EQ(r.host.in(0, pkt), Handshake::kAck);
  const ControlResult dev = r.host.get_descriptor(1, 0, 0, 18);
  ASSERT_TRUE(dev.ok) << dev.error;
  EXPECT_EQ(dev.data, r.host.device_descriptor)
      << "the new transfer starts from its own first byte";
  EXPECT_EQ(r.usb.stats.aborted, aborted + 1);
  const ControlResult cfg = r.host.get_descriptor(2, 0, 0, 41);
  ASSERT_TRUE(cfg.ok);
  EXPECT_EQ(cfg.data, r.host.config_descriptor);
}

TEST(UsbControl, LinuxsEarlyStatusOnTheFirstDescriptorReadIsAccepted) {
  // With an 8-byte endpoint 0, Linux's first 64-byte read ends after one packet (short for the
  // 64 bytes it assumed) and the status OUT comes while the device has ten bytes left.
  UsbRig r(8);
  r.host.reset();
  const ControlResult first = r.host.get_descriptor(1, 0, 0, 64);
  ASSERT_TRUE(first.ok) << first.error;
  EXPECT_EQ(first.data.size(), 8u);
  EXPECT_EQ(r.usb.ep0_stage, GK_FW_USB_EP0_IDLE);
  EXPECT_FALSE(r.ctl.in[0].full) << "the rest of the descriptor must not stay queued";
  r.host.ep0_mps = 8;
  const ControlResult again = r.host.get_descriptor(1, 0, 0, 18);
  ASSERT_TRUE(again.ok);
  EXPECT_EQ(std::vector<std::uint8_t>(again.data.begin(), again.data.begin() + 8), first.data);
}

TEST(UsbControl, OutPacketsWhereNoneBelongStall) {
  UsbRig r(64);
  ASSERT_EQ(r.host.enumerate_like_linux(6), "");
  // Data in the status stage of an IN transfer: a protocol error.
  ASSERT_EQ(r.host.setup({0x80, 6, 0, 1, 0, 0, 18, 0}), Handshake::kAck);
  std::vector<std::uint8_t> pkt;
  ASSERT_EQ(r.host.in(0, pkt), Handshake::kAck);
  const std::uint8_t junk[4] = {1, 2, 3, 4};
  ASSERT_EQ(r.host.out(0, junk, sizeof junk), Handshake::kAck);
  EXPECT_EQ(r.usb.ep0_stage, GK_FW_USB_EP0_STALLED);
  EXPECT_EQ(r.host.out(0, nullptr, 0), Handshake::kStall);
  EXPECT_TRUE(r.host.get_descriptor(1, 0, 0, 18).ok);
}

}  // namespace
