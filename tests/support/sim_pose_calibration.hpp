// SPDX-License-Identifier: Apache-2.0
// The simulated gloves' pose calibration, run faster than real time and saved in a directory:
// the set-up of the tests and benchmarks that need poses from the first frame (through the
// service or not). Free of gtest so that gk_bench shares it.
#pragma once

#include <glovekit/glovekit.h>

#include <chrono>
#include <initializer_list>
#include <string>
#include <thread>

namespace gk::test {

/// Opens @p uri (a sim:// URI: sim://?realtime=0 has the same seed and serials as the
/// service's sim://), runs the guided pose calibration until each of @p sides has a pose (60 s
/// at most), and saves it in @p dir. Returns "" on success, else what failed (for a test's
/// assertion or a benchmark's SkipWithError).
inline std::string store_sim_pose_calibration(const char *uri, const std::string &dir,
                                              std::initializer_list<gk_side> sides = {
                                                  GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
  gk_device *d = nullptr;
  if (gk_device_open(&d, uri) != GK_OK) return std::string("open: ") + gk_last_error_message();
  std::string error;
  if (gk_calibration_start(d, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH) != GK_OK ||
      gk_device_start(d) != GK_OK) {
    error = std::string("start: ") + gk_last_error_message();
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  gk_hand_pose pose = GK_HAND_POSE_INIT;
  for (const gk_side side : sides) {
    while (error.empty() && gk_device_get_latest_pose(d, side, &pose) != GK_OK) {
      if (std::chrono::steady_clock::now() >= deadline) error = "no pose calibration in 60 s";
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  gk_device_stop(d);
  if (error.empty() && gk_calibration_save(d, dir.c_str()) != GK_OK) {
    error = std::string("save: ") + gk_last_error_message();
  }
  gk_device_close(d);
  return error;
}

}  // namespace gk::test
