// SPDX-License-Identifier: Apache-2.0
// sim://: the built-in simulated glove, one stream per glove as real hardware has.
#include <stdexcept>

#include "device/streams.hpp"
#include "sim/sim_stream.hpp"
#include "util/error.hpp"

namespace gk::device {

std::vector<std::unique_ptr<transport::ByteStream>> open_sim(const std::string &uri) {
  sim::SimConfig config;
  try {
    config = sim::parse_sim_uri(uri);
  } catch (const std::invalid_argument &e) {
    util::raise(util::Errc::invalid_argument, "{}", e.what());
  }
  // A real glove waits for CMD_START; the engine sends it on gk_device_start().
  config.autostart = false;
  // And it boots in raw mode: mode=compact is the engine's to ask for (CMD_SET_MODE after the
  // hello, Device::from_streams), as with a real glove.
  config.mode = GK_PROTO_MODE_RAW;
  std::vector<std::unique_ptr<transport::ByteStream>> streams;
  for (auto &s : sim::make_sim_streams(config)) streams.push_back(std::move(s));
  return streams;
}

}  // namespace gk::device
