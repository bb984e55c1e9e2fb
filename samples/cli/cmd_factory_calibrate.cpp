// SPDX-License-Identifier: Apache-2.0
// glovekit factory-calibrate: the production line's step. Runs the sensor calibration (the sweep
// through orientations with still holds, paper eqs. 5-8) on a glove and writes the result into
// the glove's own flash only, marked as its factory calibration (GK_CALIBRATION_FLAG_FACTORY;
// docs/sensor-calibration.md "Factory calibration"). Nothing is written on this computer. The
// glove is told the step (CMD_CALIB_CUE): a real one shows it, the simulated wearer does it.
#include <fmt/format.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "cli/cli.hpp"

namespace gk::cli {
namespace {

struct FactoryOptions {
  std::string uri;
  double timeout_s = 180.0;
  int attempts = 3;
};

/// Whether every glove of the device says its run has what it needs; @p line gets the progress.
bool all_done(gk_device *device, const gk_side *sides, int n, std::string &line) {
  bool done = true;
  line.clear();
  for (int i = 0; i < n; ++i) {
    gk_calibration_status st{};
    st.struct_size = sizeof st;
    check(gk_calibration_get_status(device, sides[i], &st), "gk_calibration_get_status");
    unsigned units_done = 0;
    for (const gk_calibration_unit_status &u : st.units) units_done += u.done != 0 ? 1u : 0u;
    line += fmt::format("{}{} {:3.0f} % ({}/{} units)", line.empty() ? "" : ", ",
                        side_name(sides[i]), 100.0 * st.progress, units_done, GK_UNITS_PER_SIDE);
    done = done && st.done != 0;
  }
  return done;
}

void run_factory_calibrate(const FactoryOptions &o) {
  Library library(log_level());
  DeviceHandle handle(o.uri);
  gk_device *device = handle.device;
  gk_side sides[2];
  const int n = sides_of(device, sides);
  fmt::print(
      "Factory calibration of {}: turn each arm through the orientations, holding each "
      "still for about a second; the result goes into the gloves' flash.\n",
      o.uri);
  check(gk_device_start(device), "gk_device_start");
  bool stored = false;
  for (int attempt = 1; attempt <= o.attempts && !stored; ++attempt) {
    check(gk_calibration_start(device, GK_CALIBRATION_SENSORS, GK_CALIBRATION_FLAG_FACTORY),
          "gk_calibration_start");
    const auto start = std::chrono::steady_clock::now();
    std::string line;
    std::string shown;
    bool done = false;
    while (!(done = all_done(device, sides, n, line))) {
      if (g_interrupted.load()) {
        gk_calibration_cancel(device);
        fmt::print(stderr, "glovekit: interrupted; the gloves' flash is unchanged\n");
        g_exit_code = kExitInterrupted;
        return;
      }
      const double elapsed_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (elapsed_s > o.timeout_s) break;
      if (line != shown) {
        fmt::print("  {}\n", line);
        std::fflush(stdout);
        shown = line;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    if (!done) {
      gk_calibration_cancel(device);
      throw ApiError(GK_ERROR_TIMEOUT,
                     fmt::format("factory calibration not done after {:g} s ({}); the gloves' "
                                 "flash is unchanged",
                                 o.timeout_s, line));
    }
    gk_calibration_report report{};
    report.struct_size = sizeof report;
    const gk_result r = gk_calibration_finish(device, &report);
    if (r == GK_OK) {
      stored = true;
    } else if (r == GK_ERROR_CALIBRATION_FAILED && attempt < o.attempts) {
      // The run starts over by itself; the wearer repeats the sweep.
      fmt::print("attempt {} refused, again:\n{}\n", attempt, report.message);
      gk_calibration_cancel(device);
    } else {
      check(r, "gk_calibration_finish");
    }
  }
  gk_device_stop(device);
  print_calibration_sources(device, stdout);
}

}  // namespace

void register_factory_calibrate(CLI::App &app) {
  auto o = std::make_shared<FactoryOptions>();
  auto *cmd = app.add_subcommand(
      "factory-calibrate",
      "Production line: sensor calibration written into the glove's flash as its factory "
      "calibration (nothing stored on this computer)");
  cmd->add_option("uri", o->uri, "Device URI, e.g. sim://?factory=0")->required();
  cmd->add_option("--timeout", o->timeout_s, "Longest time per attempt, s")
      ->default_val(180.0)
      ->check(CLI::Range(0.01, 86400.0));
  cmd->add_option("--attempts", o->attempts, "Attempts before giving up")
      ->default_val(3)
      ->check(CLI::Range(1, 100));
  cmd->callback([o] { run_factory_calibrate(*o); });
}

}  // namespace gk::cli
