#include <cstdio>

#include "device/device.hpp"
#include "device/discover.hpp"

namespace gk::device {

std::vector<gk_device_info> enumerate() {
  std::vector<gk_device_info> out;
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
