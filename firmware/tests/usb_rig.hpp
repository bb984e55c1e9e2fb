// SPDX-License-Identifier: Apache-2.0
// The firmware's device behind its USB stack, for the USB tests: the device (modelled units,
// RAM flash) writes into the HID link through a tap that keeps a copy of every byte it sent;
// the USB stack serves that link to the host model of usb_host_model.hpp.
#pragma once

#include <memory>
#include <vector>

#include "fw_test_support.hpp"
#include "usb_host_model.hpp"

extern "C" {
#include "app/hid_link.h"
#include "app/usb_device.h"
}

namespace gk::fw::usbtest {

struct UsbRig {
  explicit UsbRig(std::uint8_t ep0_mps = 64, bool address_before_status = true,
                  const char *serial = "GK-USB-TEST-0042")
      : ctl(address_before_status), host(ctl, usb) {
    gk_fw_hid_link_init(&hid);
    tap.tx_space = [](void *ctx) {
      return gk_fw_hid_link_as_link(&static_cast<UsbRig *>(ctx)->hid)
          .tx_space(&static_cast<UsbRig *>(ctx)->hid);
    };
    tap.write = [](void *ctx, const std::uint8_t *b, std::size_t n) {
      auto *self = static_cast<UsbRig *>(ctx);
      self->sent.insert(self->sent.end(), b, b + n);
      gk_fw_link l = gk_fw_hid_link_as_link(&self->hid);
      l.write(l.ctx, b, n);
    };
    tap.ctx = this;
    const gk_fw_identity id{serial, 0x55534231u, GK_PROTO_SIDE_RIGHT};
    gk_fw_device_init(&rig.dev, &id, &tap, &rig.bus, &rig.flash);
    const gk_fw_usb_port port = ctl.port();
    gk_fw_usb_device_init(&usb, &port, ep0_mps, serial, &hid, &rig.dev);
  }
  UsbRig(const UsbRig &) = delete;
  UsbRig &operator=(const UsbRig &) = delete;

  gk::fw::test::Rig rig;
  gk_fw_hid_link hid{};
  gk_fw_link tap{};
  std::vector<std::uint8_t> sent;  // every byte the device wrote to its link, in order
  Controller ctl;
  gk_fw_usb_device usb{};
  Host host;
};

}  // namespace gk::fw::usbtest
