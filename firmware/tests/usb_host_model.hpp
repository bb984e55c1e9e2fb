// SPDX-License-Identifier: Apache-2.0
// A USB host and the device's controller, modelled at the transaction level of USB 2.0 chapter 8
// (SETUP/IN/OUT tokens answered with DATA, ACK, NAK, STALL or nothing), for driving the
// firmware's USB stack (app/usb_device.c) through its port interface (app/usb_hal.h). The host
// side builds control transfers from transactions (section 8.5.3, the short-packet rule of
// section 5.5.3), enumerates as Linux's hub driver and usbhid do, and parses what it gets with
// its own parsers of the chapter 9 descriptors and the HID 1.11 report descriptor items. No
// byte sequence of the device is written into the model: it checks rules, not answers.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

extern "C" {
#include "app/usb_device.h"
}

namespace gk::fw::usbtest {

enum class Handshake { kAck, kNak, kStall, kTimeout };

// The device's controller: what the STM32's OTG core does in hardware, as far as the stack can
// tell (one packet buffer per endpoint, STALL, data toggles, the address filter).
struct Controller {
  struct InEp {
    bool full = false;
    std::vector<std::uint8_t> packet;
    bool stalled = false;
    bool enabled = false;
    std::uint16_t mps = 0;
    int toggle = 0;  // DATA0/DATA1 of the next packet
  };
  struct OutEp {
    bool armed = false;
    bool stalled = false;
    bool enabled = false;
    std::uint16_t mps = 0;
    int toggle = 0;
  };
  explicit Controller(bool address_before_status);
  gk_fw_usb_port port();

  std::array<InEp, 2> in{};
  std::array<OutEp, 2> out{};
  std::uint8_t address = 0;
  // Synopsys-style: a written address waits for the status stage of SET_ADDRESS.
  bool address_before_status;
  bool address_latched = false;
  std::uint8_t latched_address = 0;
  int write_while_full = 0;  // ep_write() refusals: the stack overran an endpoint
  int oversize_writes = 0;   // packets longer than the endpoint's max packet size
  gk_fw_usb_device *usb = nullptr;
  std::uint64_t now_us = 0;
};

struct ControlResult {
  bool ok = false;       // every stage ACKed
  bool stalled = false;  // a stage answered STALL
  std::string error;     // protocol violation seen by the host (empty when none)
  std::vector<std::uint8_t> data;
};

class Host {
 public:
  Host(Controller &c, gk_fw_usb_device &usb) : c_(c), usb_(usb) { c_.usb = &usb; }

  // Bus events (USB 2.0 section 7.1.7.5 reset, 7.1.7.6 suspend).
  void reset();
  void suspend();
  void resume();

  // Transactions addressed to (address_, ep).
  Handshake setup(const std::array<std::uint8_t, 8> &packet);
  Handshake in(std::uint8_t ep, std::vector<std::uint8_t> &data);
  Handshake out(std::uint8_t ep, const std::uint8_t *data, std::size_t len);

  // Control transfers (section 8.5.3).
  ControlResult control_in(std::uint8_t bm_request_type, std::uint8_t b_request,
                           std::uint16_t w_value, std::uint16_t w_index, std::uint16_t w_length);
  ControlResult control_out(std::uint8_t bm_request_type, std::uint8_t b_request,
                            std::uint16_t w_value, std::uint16_t w_index,
                            const std::vector<std::uint8_t> &data);
  ControlResult get_descriptor(std::uint8_t type, std::uint8_t index, std::uint16_t lang,
                               std::uint16_t w_length, std::uint8_t recipient = 0);

  // What Linux does on a new full-speed device (drivers/usb/core/hub.c hub_port_init "new
  // scheme", usb_get_configuration, usb_cache_string, usb_set_configuration; usbhid_parse):
  // fills the fields below. Returns an empty string or what went wrong.
  std::string enumerate_like_linux(std::uint8_t new_address);

  // One 1 ms frame: the device's main loop runs, then the interrupt IN endpoint is polled
  // (bInterval 1). Returns the report the host got, if any.
  bool frame(std::vector<std::uint8_t> &report);
  // Sends one interrupt OUT report; retries NAKs for a few frames.
  Handshake interrupt_out(const std::vector<std::uint8_t> &report);
  // Host-side toggle reset after CLEAR_FEATURE(ENDPOINT_HALT) / SET_CONFIGURATION.
  void reset_toggles();

  std::uint8_t address() const { return address_; }
  // Addresses the next transactions to @p a (a host that got the address wrong, for tests).
  void use_address(std::uint8_t a) { address_ = a; }
  std::uint64_t now_us() const { return now_us_; }
  void advance_us(std::uint64_t us) { now_us_ += us; }

  std::uint16_t ep0_mps = 64;  // Linux assumes 64 on full speed until it has bMaxPacketSize0
  int toggle_errors = 0;       // DATA PIDs out of sequence on the interrupt pipes
  std::vector<std::uint8_t> device_descriptor;
  std::vector<std::uint8_t> config_descriptor;
  std::vector<std::uint8_t> report_descriptor;
  std::vector<std::uint16_t> langids;
  std::string manufacturer, product, serial;
  std::vector<std::string> log;  // one line per control transfer, for failure messages

 private:
  Controller &c_;
  gk_fw_usb_device &usb_;
  std::uint8_t address_ = 0;
  std::uint64_t now_us_ = 0;
  int in_toggle_ = 0;
  int out_toggle_ = 0;
};

// ---- parsers, written from the specifications ----

struct DeviceDescriptor {
  std::uint16_t bcd_usb = 0, vendor = 0, product = 0, bcd_device = 0;
  std::uint8_t ep0_mps = 0, i_manufacturer = 0, i_product = 0, i_serial = 0, configurations = 0;
  std::uint8_t device_class = 0xFF;
};
// USB 2.0 table 9-8. Empty string when valid.
std::string parse_device_descriptor(const std::vector<std::uint8_t> &d, DeviceDescriptor &out);

struct Endpoint {
  std::uint8_t address = 0, attributes = 0, interval = 0;
  std::uint16_t mps = 0;
};
struct ConfigTree {
  std::uint16_t total_length = 0;
  std::uint8_t value = 0, attributes = 0, max_power_2ma = 0, interfaces_declared = 0;
  int interfaces_found = 0;
  std::uint8_t interface_class = 0, interface_subclass = 0, interface_protocol = 0;
  std::uint8_t endpoints_declared = 0;
  bool has_hid = false;
  std::uint16_t bcd_hid = 0;
  std::uint8_t hid_class_descriptor_type = 0;
  std::uint16_t report_descriptor_length = 0;
  std::vector<std::uint8_t> hid_descriptor;  // its bytes as found in the configuration
  std::vector<Endpoint> endpoints;
};
// Walks a whole configuration (sections 9.6.3-9.6.6, HID 1.11 section 6.2.1): every bLength,
// wTotalLength, the counts and the full-speed limits.
std::string parse_config(const std::vector<std::uint8_t> &d, ConfigTree &out);

// A string descriptor (section 9.6.7) as UTF-16LE, returned as ASCII (non-ASCII -> '?').
std::string parse_string(const std::vector<std::uint8_t> &d, std::string &out);

struct ReportLayout {
  bool uses_report_ids = false;
  std::uint32_t input_bits = 0;
  std::uint32_t output_bits = 0;
  std::uint32_t feature_bits = 0;
  std::uint32_t app_usage_page = 0;  // of the first application collection
  std::uint32_t app_usage = 0;
  int collections = 0;
};
// HID 1.11 section 6.2.2: short and long items, the global item state with Push/Pop, local
// usages, collections balanced, Report Size x Report Count summed per main item.
std::string parse_report_descriptor(const std::vector<std::uint8_t> &d, ReportLayout &out);

}  // namespace gk::fw::usbtest
