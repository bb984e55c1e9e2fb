// glovekit list: the devices that can be opened (gloves on HID and serial ports, the simulator).
#include <fmt/format.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli/cli.hpp"

namespace gk::cli {
namespace {

struct ListOptions {
  bool json = false;
};

/// Every device, with the two-call idiom; the first call already has room for a typical machine,
/// so discovery (which probes serial ports, docs/transports.md) usually runs once.
std::vector<gk_device_info> enumerate_devices() {
  std::vector<gk_device_info> infos(16);
  for (int attempt = 0; attempt < 4; ++attempt) {
    for (auto &i : infos) i.struct_size = sizeof i;
    uint32_t count = 0;
    const gk_result r =
        gk_enumerate_devices(infos.data(), static_cast<uint32_t>(infos.size()), &count);
    if (r == GK_OK) {
      infos.resize(count);
      return infos;
    }
    if (r != GK_ERROR_BUFFER_TOO_SMALL) check(r, "gk_enumerate_devices");
    infos.resize(count);  // more than there was room for: ask again with room for all
  }
  throw std::runtime_error("gk_enumerate_devices: the device list kept growing");
}

void run_list(const ListOptions &o) {
  Library library(log_level());
  const std::vector<gk_device_info> infos = enumerate_devices();
  if (o.json) {
    nlohmann::json devices = nlohmann::json::array();
    for (const auto &i : infos) {
      devices.push_back({{"uri", i.uri}, {"name", i.name}, {"serial", i.serial}});
    }
    fmt::print("{}\n", nlohmann::json{{"devices", devices}}.dump(2));
    return;
  }
  std::size_t uri_width = 3, name_width = 4;
  for (const auto &i : infos) {
    uri_width = std::max(uri_width, std::strlen(i.uri));
    name_width = std::max(name_width, std::strlen(i.name));
  }
  fmt::print("{:<{}}  {:<{}}  {}\n", "URI", uri_width, "NAME", name_width, "SERIAL");
  for (const auto &i : infos) {
    fmt::print("{:<{}}  {:<{}}  {}\n", i.uri, uri_width, i.name, name_width, i.serial);
  }
  const bool only_sim = std::all_of(infos.begin(), infos.end(), [](const gk_device_info &i) {
    return std::strncmp(i.uri, "sim://", 6) == 0;
  });
  if (only_sim) {
    // On stderr: stdout stays the table a script reads.
    fmt::print(
        stderr,
        "\nNo glove found, only the simulator. Is the glove on, and paired (Bluetooth) or plugged "
        "in (USB)?\nSerial ports are probed for a GloveKit hello; a port with another name can be "
        "given in GLOVEKIT_SERIAL_PORTS.\n");
  }
}

}  // namespace

void register_list(CLI::App &app) {
  auto o = std::make_shared<ListOptions>();
  auto *cmd = app.add_subcommand(
      "list", "List the gloves that can be opened (HID, serial ports that answer, the simulator)");
  cmd->add_flag("--json", o->json, "Print the list as JSON: {\"devices\": [{uri, name, serial}]}");
  cmd->callback([o] { run_list(*o); });
}

}  // namespace gk::cli
