// SPDX-License-Identifier: Apache-2.0
#include <string>
#include <utility>

#include "device/device.hpp"
#include "device/discover.hpp"
#include "transport/hid_stream.hpp"

namespace gk::device {

std::vector<FoundDevice> enumerate() {
  std::vector<FoundDevice> out;
  // USB-HID gloves: listed by the OS with their USB ID, no probing (transport/hid_stream.hpp).
  for (const transport::HidDeviceInfo &hid :
       transport::enumerate_hid(GK_HID_VENDOR_ID, GK_HID_PRODUCT_ID)) {
    FoundDevice info;
    info.uri = transport::hid_uri(hid.vendor_id, hid.product_id, hid.serial);
    info.name = (hid.product.empty() ? std::string(GK_HID_PRODUCT_STRING) : hid.product) + " (USB)";
    info.serial = hid.serial;
    out.push_back(std::move(info));
  }
  // Serial ports that answer the protocol's hello (device/discover.hpp), probed in parallel.
  for (const ProbedGlove &glove : discover_serial_gloves(probe_options_from_environment())) {
    out.push_back(to_device_info(glove));
  }
  // The simulator is always there, listed last.
  out.push_back({"sim://", "GloveKit simulated gloves (both sides)", "SIM"});
  return out;
}

}  // namespace gk::device
