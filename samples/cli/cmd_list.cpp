// SPDX-License-Identifier: Apache-2.0
// glovekit list: the devices that can be opened (gloves on HID and serial ports, the simulator),
// and the gloves a running local GloveKit service offers (service://).
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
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

/// The gloves of the local service, one row each (service:///left, service:///right), if one
/// runs; none otherwise (no service is not an error for a list).
std::vector<gk_device_info> service_gloves() {
  std::vector<gk_device_info> rows;
  gk_device *device = nullptr;
  if (gk_device_open(&device, "service://?timeout_ms=500&name=glovekit%20list") != GK_OK) {
    return rows;
  }
  for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    gk_glove_info glove = GK_GLOVE_INFO_INIT;
    if (gk_device_has_side(device, side) == 0 ||
        gk_device_get_glove_info(device, side, &glove) != GK_OK) {
      continue;
    }
    gk_device_info row = GK_DEVICE_INFO_INIT;
    const std::string uri = std::string("service:///") + side_name(side);
    const std::string name = fmt::format("{} glove through the GloveKit service", side_name(side));
    std::snprintf(row.uri, sizeof row.uri, "%s", uri.c_str());
    std::snprintf(row.name, sizeof row.name, "%s", name.c_str());
    std::snprintf(row.serial, sizeof row.serial, "%s", glove.serial);
    rows.push_back(row);
  }
  gk_device_close(device);
  return rows;
}

void run_list(const ListOptions &o) {
  Library library(log_level());
  std::vector<gk_device_info> infos = service_gloves();
  const bool have_service = !infos.empty();
  for (const gk_device_info &i : enumerate_devices()) infos.push_back(i);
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
  if (have_service) {
    // On stderr, as below: the service holds its gloves, so the ports it uses are not listed.
    fmt::print(stderr,
               "\nA GloveKit service runs here: open service:// for all of its gloves (they are "
               "not listed as ports while it holds them).\n");
    return;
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
