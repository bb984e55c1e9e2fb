// SPDX-License-Identifier: Apache-2.0
#include <cstdio>

#include "device/device.hpp"
#include "device/discover.hpp"
#include "transport/hid_stream.hpp"

namespace gk::device {

std::vector<gk_device_info> enumerate() {
  std::vector<gk_device_info> out;
  // USB-HID gloves: listed by the OS with their USB ID, no probing (transport/hid_stream.hpp).
  for (const transport::HidDeviceInfo &hid :
       transport::enumerate_hid(GK_HID_VENDOR_ID, GK_HID_PRODUCT_ID)) {
    gk_device_info info{};
    info.struct_size = sizeof info;
    std::snprintf(info.uri, sizeof info.uri, "%s",
                  transport::hid_uri(hid.vendor_id, hid.product_id, hid.serial).c_str());
    std::snprintf(info.name, sizeof info.name, "%s (USB)",
                  hid.product.empty() ? GK_HID_PRODUCT_STRING : hid.product.c_str());
    std::snprintf(info.serial, sizeof info.serial, "%s", hid.serial.c_str());
    out.push_back(info);
  }
  // Serial ports that answer the protocol's hello (device/discover.hpp), probed in parallel.
  for (const ProbedGlove &glove : discover_serial_gloves(probe_options_from_environment())) {
    out.push_back(to_device_info(glove));
  }
  // The simulator is always there, listed last.
  gk_device_info sim{};
  sim.struct_size = sizeof sim;
  std::snprintf(sim.uri, sizeof sim.uri, "%s", "sim://");
  std::snprintf(sim.name, sizeof sim.name, "%s", "GloveKit simulated gloves (both sides)");
  std::snprintf(sim.serial, sizeof sim.serial, "%s", "SIM");
  out.push_back(sim);
  return out;
}

}  // namespace gk::device
