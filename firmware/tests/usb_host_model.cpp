// SPDX-License-Identifier: Apache-2.0
#include "usb_host_model.hpp"

#include <cstdio>

namespace gk::fw::usbtest {

namespace {

constexpr std::uint8_t kNumber = 0x0F;

std::uint16_t u16(const std::vector<std::uint8_t> &d, std::size_t at) {
  return static_cast<std::uint16_t>(d[at] | (d[at + 1] << 8));
}

std::string hex(unsigned v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%02X", v);
  return buf;
}

}  // namespace

// ---- the controller ----

Controller::Controller(bool before_status) : address_before_status(before_status) {
  // Endpoint 0 exists from power-up (USB 2.0 section 9.1.1.3: the default control pipe).
  in[0].enabled = true;
  out[0].enabled = true;
}

gk_fw_usb_port Controller::port() {
  gk_fw_usb_port p{};
  p.ep_write = [](void *ctx, std::uint8_t ep, const std::uint8_t *data, std::size_t len) -> int {
    auto *c = static_cast<Controller *>(ctx);
    if (ep >= c->in.size() || !c->in[ep].enabled) return -1;
    Controller::InEp &e = c->in[ep];
    if (e.full) {
      ++c->write_while_full;
      return -1;
    }
    const std::size_t mps = ep == 0 ? c->usb->ep0_mps : e.mps;
    if (len > mps) ++c->oversize_writes;
    e.packet.assign(data, data + len);
    e.full = true;
    return 0;
  };
  p.ep_arm_out = [](void *ctx, std::uint8_t ep) {
    auto *c = static_cast<Controller *>(ctx);
    if (ep < c->out.size() && c->out[ep].enabled) c->out[ep].armed = true;
  };
  p.ep_cancel_in = [](void *ctx, std::uint8_t ep) {
    auto *c = static_cast<Controller *>(ctx);
    if (ep < c->in.size()) {
      c->in[ep].full = false;
      c->in[ep].packet.clear();
    }
  };
  p.ep_stall = [](void *ctx, std::uint8_t ep_addr, int stalled) {
    auto *c = static_cast<Controller *>(ctx);
    const std::uint8_t n = ep_addr & kNumber;
    if (n >= c->in.size()) return;
    if (ep_addr & GK_FW_USB_DIR_IN) {
      c->in[n].stalled = stalled != 0;
      if (!stalled) c->in[n].toggle = 0;
    } else {
      c->out[n].stalled = stalled != 0;
      if (!stalled) c->out[n].toggle = 0;
    }
  };
  p.ep_configure = [](void *ctx, std::uint8_t ep_addr, std::uint16_t mps) {
    auto *c = static_cast<Controller *>(ctx);
    const std::uint8_t n = ep_addr & kNumber;
    if (n == 0 || n >= c->in.size()) return;
    if (ep_addr & GK_FW_USB_DIR_IN) {
      c->in[n] = Controller::InEp{};
      c->in[n].enabled = mps != 0;
      c->in[n].mps = mps;
    } else {
      c->out[n] = Controller::OutEp{};
      c->out[n].enabled = mps != 0;
      c->out[n].mps = mps;
    }
  };
  p.set_address = [](void *ctx, std::uint8_t addr) {
    auto *c = static_cast<Controller *>(ctx);
    if (c->address_before_status) {
      c->latched_address = addr;
      c->address_latched = true;
    } else {
      c->address = addr;
    }
  };
  p.address_before_status = address_before_status ? 1 : 0;
  p.ctx = this;
  return p;
}

// ---- bus and transactions ----

void Host::reset() {
  // The controller's own reset handling (what the OTG core and port/stm32f4/otg_fs.c do before
  // telling the stack): endpoints other than 0 off, no packets pending, address 0.
  for (std::size_t i = 0; i < c_.in.size(); ++i) {
    c_.in[i] = Controller::InEp{};
    c_.out[i] = Controller::OutEp{};
  }
  c_.in[0].enabled = true;
  c_.out[0].enabled = true;
  c_.address = 0;
  c_.address_latched = false;
  address_ = 0;
  ep0_mps = 64;
  reset_toggles();
  gk_fw_usb_device_bus_reset(&usb_);
}

void Host::suspend() { gk_fw_usb_device_suspend(&usb_); }
void Host::resume() { gk_fw_usb_device_resume(&usb_); }

void Host::reset_toggles() {
  in_toggle_ = 0;
  out_toggle_ = 0;
}

Handshake Host::setup(const std::array<std::uint8_t, 8> &packet) {
  if (c_.address != address_) return Handshake::kTimeout;
  // A SETUP is always ACKed and clears endpoint 0's STALL (sections 8.4.6.4 and 8.5.3.4).
  c_.in[0].stalled = false;
  c_.out[0].stalled = false;
  gk_fw_usb_device_setup(&usb_, packet.data(), now_us_);
  return Handshake::kAck;
}

Handshake Host::in(std::uint8_t ep, std::vector<std::uint8_t> &data) {
  data.clear();
  if (c_.address != address_ || ep >= c_.in.size() || !c_.in[ep].enabled) {
    return Handshake::kTimeout;
  }
  Controller::InEp &e = c_.in[ep];
  if (e.stalled) return Handshake::kStall;
  if (!e.full) return Handshake::kNak;
  data = e.packet;
  e.full = false;
  e.packet.clear();
  if (ep != 0) {
    if (e.toggle != in_toggle_) ++toggle_errors;
    in_toggle_ ^= 1;
    e.toggle ^= 1;
  }
  // A SET_ADDRESS status stage just completed: a latched address takes effect now.
  if (ep == 0 && data.empty() && c_.address_latched) {
    c_.address = c_.latched_address;
    c_.address_latched = false;
  }
  gk_fw_usb_device_in_done(&usb_, ep);
  return Handshake::kAck;
}

Handshake Host::out(std::uint8_t ep, const std::uint8_t *data, std::size_t len) {
  if (c_.address != address_ || ep >= c_.out.size() || !c_.out[ep].enabled) {
    return Handshake::kTimeout;
  }
  Controller::OutEp &e = c_.out[ep];
  if (e.stalled) return Handshake::kStall;
  if (!e.armed) return Handshake::kNak;
  e.armed = false;
  if (ep != 0) {
    if (e.toggle != out_toggle_) ++toggle_errors;
    out_toggle_ ^= 1;
    e.toggle ^= 1;
  }
  gk_fw_usb_device_out(&usb_, ep, data, len, now_us_);
  return Handshake::kAck;
}

// ---- control transfers ----

namespace {
constexpr int kNakRetries = 100;  // the stack answers in the same call; a NAK here means never
}

ControlResult Host::control_in(std::uint8_t bm_request_type, std::uint8_t b_request,
                               std::uint16_t w_value, std::uint16_t w_index,
                               std::uint16_t w_length) {
  ControlResult r;
  const std::array<std::uint8_t, 8> s{bm_request_type,
                                      b_request,
                                      static_cast<std::uint8_t>(w_value & 0xFF),
                                      static_cast<std::uint8_t>(w_value >> 8),
                                      static_cast<std::uint8_t>(w_index & 0xFF),
                                      static_cast<std::uint8_t>(w_index >> 8),
                                      static_cast<std::uint8_t>(w_length & 0xFF),
                                      static_cast<std::uint8_t>(w_length >> 8)};
  log.push_back("IN  bm=" + hex(bm_request_type) + " req=" + hex(b_request) +
                " wValue=" + hex(w_value) + " wLength=" + std::to_string(w_length));
  if (setup(s) != Handshake::kAck) {
    r.error = "SETUP not answered";
    return r;
  }
  // Data stage: IN transactions until a short packet or wLength bytes (section 5.5.3).
  for (;;) {
    std::vector<std::uint8_t> pkt;
    Handshake h = Handshake::kNak;
    for (int i = 0; i < kNakRetries && h == Handshake::kNak; ++i) h = in(0, pkt);
    if (h == Handshake::kStall) {
      r.stalled = true;
      return r;
    }
    if (h != Handshake::kAck) {
      r.error = "data stage: no answer";
      return r;
    }
    if (pkt.size() > ep0_mps) {
      r.error = "data packet longer than the endpoint-0 max packet size (babble)";
      return r;
    }
    r.data.insert(r.data.end(), pkt.begin(), pkt.end());
    if (r.data.size() > w_length) {
      r.error = "more data than wLength";
      return r;
    }
    if (pkt.size() < ep0_mps || r.data.size() == w_length) break;
  }
  // Status stage: a zero-length OUT.
  Handshake h = Handshake::kNak;
  for (int i = 0; i < kNakRetries && h == Handshake::kNak; ++i) h = out(0, nullptr, 0);
  if (h == Handshake::kStall) {
    r.stalled = true;
    return r;
  }
  if (h != Handshake::kAck) {
    r.error = "status stage: no answer";
    return r;
  }
  r.ok = true;
  return r;
}

ControlResult Host::control_out(std::uint8_t bm_request_type, std::uint8_t b_request,
                                std::uint16_t w_value, std::uint16_t w_index,
                                const std::vector<std::uint8_t> &data) {
  ControlResult r;
  const auto w_length = static_cast<std::uint16_t>(data.size());
  const std::array<std::uint8_t, 8> s{bm_request_type,
                                      b_request,
                                      static_cast<std::uint8_t>(w_value & 0xFF),
                                      static_cast<std::uint8_t>(w_value >> 8),
                                      static_cast<std::uint8_t>(w_index & 0xFF),
                                      static_cast<std::uint8_t>(w_index >> 8),
                                      static_cast<std::uint8_t>(w_length & 0xFF),
                                      static_cast<std::uint8_t>(w_length >> 8)};
  log.push_back("OUT bm=" + hex(bm_request_type) + " req=" + hex(b_request) +
                " wValue=" + hex(w_value) + " wLength=" + std::to_string(w_length));
  if (setup(s) != Handshake::kAck) {
    r.error = "SETUP not answered";
    return r;
  }
  for (std::size_t done = 0; done < data.size();) {
    const std::size_t n = std::min<std::size_t>(ep0_mps, data.size() - done);
    Handshake h = Handshake::kNak;
    for (int i = 0; i < kNakRetries && h == Handshake::kNak; ++i) h = out(0, data.data() + done, n);
    if (h == Handshake::kStall) {
      r.stalled = true;
      return r;
    }
    if (h != Handshake::kAck) {
      r.error = "data stage: no answer";
      return r;
    }
    done += n;
  }
  // Status stage: a zero-length IN.
  std::vector<std::uint8_t> pkt;
  Handshake h = Handshake::kNak;
  for (int i = 0; i < kNakRetries && h == Handshake::kNak; ++i) h = in(0, pkt);
  if (h == Handshake::kStall) {
    r.stalled = true;
    return r;
  }
  if (h != Handshake::kAck) {
    r.error = "status stage: no answer";
    return r;
  }
  if (!pkt.empty()) {
    r.error = "status stage carried data";
    return r;
  }
  r.ok = true;
  return r;
}

ControlResult Host::get_descriptor(std::uint8_t type, std::uint8_t index, std::uint16_t lang,
                                   std::uint16_t w_length, std::uint8_t recipient) {
  return control_in(static_cast<std::uint8_t>(0x80 | recipient), 6,
                    static_cast<std::uint16_t>(type << 8 | index), lang, w_length);
}

std::string Host::enumerate_like_linux(std::uint8_t new_address) {
  // hub_port_init(), new scheme: reset, a 64-byte read of the device descriptor at address 0
  // (only bMaxPacketSize0 is used), a second reset, SET_ADDRESS, the 18-byte descriptor.
  reset();
  ControlResult r = get_descriptor(1, 0, 0, 64);
  if (!r.ok) return "first GET_DESCRIPTOR(device, 64): " + (r.stalled ? "STALL" : r.error);
  if (r.data.size() < 8)
    return "first GET_DESCRIPTOR(device, 64): only " + std::to_string(r.data.size());
  const std::uint8_t mps0 = r.data[7];
  reset();
  ep0_mps = mps0;
  r = control_out(0x00, 5, new_address, 0, {});
  if (!r.ok) return "SET_ADDRESS: " + (r.stalled ? "STALL" : r.error);
  address_ = new_address;  // the host uses the new address after the status stage (9.4.6)
  r = get_descriptor(1, 0, 0, 18);
  if (!r.ok) return "GET_DESCRIPTOR(device, 18): " + (r.stalled ? "STALL" : r.error);
  device_descriptor = r.data;
  // usb_get_configuration(): the 9-byte header first, then wTotalLength.
  r = get_descriptor(2, 0, 0, 9);
  if (!r.ok || r.data.size() != 9) return "GET_DESCRIPTOR(config, 9) failed";
  const std::uint16_t total = u16(r.data, 2);
  r = get_descriptor(2, 0, 0, total);
  if (!r.ok) return "GET_DESCRIPTOR(config, wTotalLength): " + (r.stalled ? "STALL" : r.error);
  config_descriptor = r.data;
  // usb_get_langid() and usb_cache_string(): 255-byte reads.
  r = get_descriptor(3, 0, 0, 255);
  if (!r.ok || r.data.size() < 4 || (r.data.size() % 2) != 0) return "string 0 (LANGIDs) failed";
  langids.clear();
  for (std::size_t i = 2; i + 1 < r.data.size(); i += 2) langids.push_back(u16(r.data, i));
  DeviceDescriptor dd;
  std::string err = parse_device_descriptor(device_descriptor, dd);
  if (!err.empty()) return "device descriptor: " + err;
  const std::uint16_t lang = langids.front();
  const std::pair<std::uint8_t, std::string *> strings[] = {
      {dd.i_product, &product}, {dd.i_manufacturer, &manufacturer}, {dd.i_serial, &serial}};
  for (const auto &[index, dst] : strings) {
    if (index == 0) continue;
    r = get_descriptor(3, index, lang, 255);
    if (!r.ok) return "string " + std::to_string(index) + " failed";
    err = parse_string(r.data, *dst);
    if (!err.empty()) return "string " + std::to_string(index) + ": " + err;
  }
  // usb_set_configuration(): the first configuration's bConfigurationValue.
  ConfigTree tree;
  err = parse_config(config_descriptor, tree);
  if (!err.empty()) return "configuration: " + err;
  r = control_out(0x00, 9, tree.value, 0, {});
  if (!r.ok) return "SET_CONFIGURATION: " + (r.stalled ? "STALL" : r.error);
  reset_toggles();
  // usbhid_parse(): SET_IDLE(0) (its STALL would be ignored), then the report descriptor of the
  // length the HID descriptor gives.
  r = control_out(0x21, 0x0A, 0, 0, {});
  if (!r.ok && !r.stalled) return "SET_IDLE: " + r.error;
  r = get_descriptor(0x22, 0, 0, tree.report_descriptor_length, 1);
  if (!r.ok) return "GET_DESCRIPTOR(report): " + (r.stalled ? "STALL" : r.error);
  report_descriptor = r.data;
  return {};
}

bool Host::frame(std::vector<std::uint8_t> &report) {
  now_us_ += 1000;
  gk_fw_usb_device_poll(&usb_, now_us_);
  return in(GK_FW_USB_EP_IN & kNumber, report) == Handshake::kAck;
}

Handshake Host::interrupt_out(const std::vector<std::uint8_t> &report) {
  Handshake h = Handshake::kNak;
  for (int i = 0; i < 8 && h == Handshake::kNak; ++i) {
    h = out(GK_FW_USB_EP_OUT & kNumber, report.data(), report.size());
    if (h == Handshake::kNak) now_us_ += 1000;  // next frame's poll
  }
  return h;
}

// ---- parsers ----

std::string parse_device_descriptor(const std::vector<std::uint8_t> &d, DeviceDescriptor &out) {
  if (d.size() != 18) return "size " + std::to_string(d.size()) + ", not 18";
  if (d[0] != 18) return "bLength " + std::to_string(d[0]);
  if (d[1] != 1) return "bDescriptorType " + std::to_string(d[1]);
  out.bcd_usb = u16(d, 2);
  out.device_class = d[4];
  out.ep0_mps = d[7];
  out.vendor = u16(d, 8);
  out.product = u16(d, 10);
  out.bcd_device = u16(d, 12);
  out.i_manufacturer = d[14];
  out.i_product = d[15];
  out.i_serial = d[16];
  out.configurations = d[17];
  if (out.bcd_usb != 0x0200 && out.bcd_usb != 0x0110) return "bcdUSB " + hex(out.bcd_usb);
  // Section 9.6.1: 8, 16, 32 or 64 at full speed.
  if (out.ep0_mps != 8 && out.ep0_mps != 16 && out.ep0_mps != 32 && out.ep0_mps != 64) {
    return "bMaxPacketSize0 " + std::to_string(out.ep0_mps);
  }
  if (out.configurations == 0) return "no configuration";
  // Class 0 means "per interface" and then subclass and protocol must be 0.
  if (d[4] == 0 && (d[5] != 0 || d[6] != 0)) return "subclass/protocol without class";
  return {};
}

std::string parse_config(const std::vector<std::uint8_t> &d, ConfigTree &out) {
  if (d.size() < 9) return "shorter than a configuration descriptor";
  if (d[0] != 9 || d[1] != 2) return "first descriptor is not a 9-byte configuration";
  out.total_length = u16(d, 2);
  if (out.total_length != d.size()) {
    return "wTotalLength " + std::to_string(out.total_length) + " but " + std::to_string(d.size()) +
           " bytes";
  }
  out.interfaces_declared = d[4];
  out.value = d[5];
  out.attributes = d[7];
  out.max_power_2ma = d[8];
  if ((out.attributes & 0x80) == 0) return "bmAttributes bit 7 (reserved, one) clear";
  if ((out.attributes & 0x1F) != 0) return "bmAttributes reserved bits set";
  if (out.value == 0) return "bConfigurationValue 0 (means unconfigured)";
  if (out.max_power_2ma > 250) return "bMaxPower above 500 mA";
  std::size_t at = 9;
  int endpoints_in_interface = 0;
  bool in_interface = false;
  while (at < d.size()) {
    const std::uint8_t len = d[at];
    if (len < 2) return "bLength " + std::to_string(len) + " at offset " + std::to_string(at);
    if (at + len > d.size()) return "descriptor runs past wTotalLength at " + std::to_string(at);
    const std::uint8_t type = d[at + 1];
    if (type == 4) {
      if (len != 9) return "interface bLength " + std::to_string(len);
      if (in_interface && endpoints_in_interface != out.endpoints_declared) {
        return "interface declares a different number of endpoints";
      }
      in_interface = true;
      endpoints_in_interface = 0;
      ++out.interfaces_found;
      out.endpoints_declared = d[at + 4];
      out.interface_class = d[at + 5];
      out.interface_subclass = d[at + 6];
      out.interface_protocol = d[at + 7];
    } else if (type == 0x21) {
      // HID 1.11 section 6.2.1: between the interface and its endpoints.
      if (!in_interface || endpoints_in_interface != 0) return "HID descriptor out of place";
      if (len < 9 || (len - 6) % 3 != 0) return "HID bLength " + std::to_string(len);
      out.has_hid = true;
      out.bcd_hid = u16(d, at + 2);
      const std::uint8_t n = d[at + 5];
      if (n < 1 || len != 6 + 3 * n) return "HID bNumDescriptors inconsistent with bLength";
      out.hid_class_descriptor_type = d[at + 6];
      out.report_descriptor_length = u16(d, at + 7);
      out.hid_descriptor.assign(d.begin() + static_cast<std::ptrdiff_t>(at),
                                d.begin() + static_cast<std::ptrdiff_t>(at + len));
    } else if (type == 5) {
      if (!in_interface) return "endpoint outside an interface";
      if (len != 7) return "endpoint bLength " + std::to_string(len);
      Endpoint e;
      e.address = d[at + 2];
      e.attributes = d[at + 3];
      e.mps = u16(d, at + 4);
      e.interval = d[at + 6];
      if ((e.address & 0x70) != 0 || (e.address & 0x0F) == 0)
        return "bEndpointAddress " + hex(e.address);
      for (const Endpoint &o : out.endpoints) {
        if (o.address == e.address) return "endpoint address used twice";
      }
      // Section 5.7.3: full-speed interrupt endpoints carry at most 64 bytes; bInterval 1-255.
      if ((e.attributes & 0x03) == 3 && (e.mps > 64 || e.mps == 0))
        return "interrupt wMaxPacketSize";
      if ((e.attributes & 0x03) == 3 && e.interval == 0) return "interrupt bInterval 0";
      out.endpoints.push_back(e);
      ++endpoints_in_interface;
    } else if (type == 2) {
      return "a second configuration descriptor inside the first";
    }
    at += len;
  }
  if (in_interface && endpoints_in_interface != out.endpoints_declared) {
    return "interface declares " + std::to_string(out.endpoints_declared) + " endpoints, has " +
           std::to_string(endpoints_in_interface);
  }
  if (out.interfaces_found != out.interfaces_declared) return "bNumInterfaces mismatch";
  return {};
}

std::string parse_string(const std::vector<std::uint8_t> &d, std::string &out) {
  if (d.size() < 2) return "shorter than 2 bytes";
  if (d[0] != d.size())
    return "bLength " + std::to_string(d[0]) + " of " + std::to_string(d.size());
  if (d[1] != 3) return "bDescriptorType " + std::to_string(d[1]);
  if ((d.size() % 2) != 0) return "odd length (UTF-16LE)";
  out.clear();
  for (std::size_t i = 2; i + 1 < d.size(); i += 2) {
    const std::uint16_t ch = u16(d, i);
    out.push_back(ch < 0x80 ? static_cast<char>(ch) : '?');
  }
  return {};
}

std::string parse_report_descriptor(const std::vector<std::uint8_t> &d, ReportLayout &out) {
  struct Globals {
    std::uint32_t usage_page = 0, report_size = 0, report_count = 0, report_id = 0;
    std::int64_t logical_min = 0, logical_max = 0;
  };
  Globals g;
  std::vector<Globals> stack;
  std::vector<std::uint32_t> usages;  // local, cleared by every main item
  int depth = 0;
  bool have_app = false;
  std::size_t at = 0;
  while (at < d.size()) {
    const std::uint8_t prefix = d[at];
    if (prefix == 0xFE) {  // long item (6.2.2.3): bDataSize, bLongItemTag, data
      if (at + 3 > d.size()) return "long item truncated";
      at += 3u + d[at + 1];
      if (at > d.size()) return "long item truncated";
      continue;
    }
    const std::size_t size = (prefix & 3) == 3 ? 4 : (prefix & 3);
    const std::uint8_t type = (prefix >> 2) & 3;
    const std::uint8_t tag = prefix >> 4;
    if (at + 1 + size > d.size()) return "item at " + std::to_string(at) + " truncated";
    std::uint32_t u = 0;
    for (std::size_t i = 0; i < size; ++i)
      u |= static_cast<std::uint32_t>(d[at + 1 + i]) << (8 * i);
    std::int64_t s = u;
    if (size > 0 && (u >> (8 * size - 1)) & 1) s -= std::int64_t{1} << (8 * size);
    switch (type) {
      case 0:                                          // main
        if (tag == 0x8 || tag == 0x9 || tag == 0xB) {  // Input, Output, Feature
          if (depth == 0) return "main item outside a collection";
          if (g.report_size == 0 || g.report_count == 0) return "main item without size/count";
          if (g.logical_max < g.logical_min) return "Logical Maximum below Minimum";
          const std::uint32_t bits = g.report_size * g.report_count;
          if (tag == 0x8) out.input_bits += bits;
          if (tag == 0x9) out.output_bits += bits;
          if (tag == 0xB) out.feature_bits += bits;
        } else if (tag == 0xA) {  // Collection
          if (depth == 0 && u != 1) return "top-level collection is not an application";
          if (depth == 0 && !have_app) {
            const std::uint32_t usage = usages.empty() ? 0 : usages.front();
            out.app_usage_page = usage > 0xFFFF ? usage >> 16 : g.usage_page;
            out.app_usage = usage & 0xFFFF;
            have_app = true;
          }
          ++depth;
          ++out.collections;
        } else if (tag == 0xC) {  // End Collection
          if (size != 0) return "End Collection with data";
          if (depth == 0) return "End Collection without Collection";
          --depth;
        } else {
          return "unknown main item tag " + std::to_string(tag);
        }
        usages.clear();
        break;
      case 1:  // global
        switch (tag) {
          case 0x0:
            g.usage_page = u;
            break;
          case 0x1:
            g.logical_min = s;
            break;
          case 0x2:
            // Signed two's complement (6.2.2.7); Linux's hid-core reads the maximum unsigned
            // when the minimum is not negative, and so does this parser.
            g.logical_max = g.logical_min < 0 ? s : static_cast<std::int64_t>(u);
            break;
          case 0x7:
            g.report_size = u;
            break;
          case 0x8:
            if (u == 0) return "Report ID 0 is reserved";
            g.report_id = u;
            out.uses_report_ids = true;
            break;
          case 0x9:
            g.report_count = u;
            break;
          case 0xA:
            stack.push_back(g);
            break;
          case 0xB:
            if (stack.empty()) return "Pop without Push";
            g = stack.back();
            stack.pop_back();
            break;
          default:
            break;  // physical range, unit, exponent
        }
        break;
      case 2:  // local
        if (tag == 0x0) usages.push_back(size == 4 ? u : (g.usage_page << 16) | u);
        break;
      default:
        return "reserved item type at " + std::to_string(at);
    }
    at += 1 + size;
  }
  if (depth != 0) return "unclosed collection";
  if (!stack.empty()) return "Push without Pop";
  if (!have_app) return "no application collection";
  return {};
}

}  // namespace gk::fw::usbtest
