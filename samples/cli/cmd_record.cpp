// SPDX-License-Identifier: Apache-2.0
// glovekit record URI PATH --seconds S: the raw byte stream into a .gkrec file.
#include <fmt/format.h>

#include <thread>

#include "cli/cli.hpp"

namespace gk::cli {

void register_record(CLI::App &app) {
  struct Options {
    std::string uri, path;
    double seconds = 10;
  };
  auto o = std::make_shared<Options>();
  auto *cmd = app.add_subcommand("record", "Record a device's byte stream into a .gkrec file");
  cmd->add_option("uri", o->uri, "Device URI")->required();
  cmd->add_option("path", o->path, "Recording to write (.gkrec)")->required();
  cmd->add_option("--seconds", o->seconds, "Duration")
      ->default_val(10.0)
      ->check(CLI::Range(0.01, 86400.0));
  cmd->callback([o] {
    install_signal_handlers();
    Library library(log_level());
    DeviceHandle handle(o->uri);
    check(gk_device_record_start(handle.device, o->path.c_str()), "gk_device_record_start");
    check(gk_device_start(handle.device), "gk_device_start");
    const int64_t start = gk_now_ns();
    const auto total = static_cast<int64_t>(o->seconds * 1e9);
    int last_percent = -1;
    const bool progress = show_progress();  // a terminal and no -q: never into a file or pipe
    while (!g_interrupted.load()) {
      const int64_t elapsed = gk_now_ns() - start;
      const int percent = static_cast<int>(std::min<int64_t>(100, elapsed * 100 / total));
      if (progress && percent != last_percent) {
        fmt::print(stderr, "\rrecording {} [{:<25}] {:3}%", o->path,
                   std::string(static_cast<size_t>(percent / 4), '#'), percent);
        last_percent = percent;
      }
      if (elapsed >= total) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (progress) fmt::print(stderr, "\n");
    check(gk_device_stop(handle.device), "gk_device_stop");
    check(gk_device_record_stop(handle.device), "gk_device_record_stop");
    print_stats(handle.device, stdout);
  });
}

}  // namespace gk::cli
