// SPDX-License-Identifier: Apache-2.0
// The simulated gloves' pose calibration, run faster than real time and saved in a directory:
// the set-up of the tests that need poses from the first frame (through the service or not).
#pragma once

#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <thread>

namespace gk::test {

/// Opens @p uri (a sim:// URI: sim://?realtime=0 has the same seed and serials as the
/// service's sim://), runs the guided pose calibration until both sides have a pose, and saves
/// it in @p dir. Call it inside ASSERT_NO_FATAL_FAILURE: every step asserts.
inline void store_sim_pose_calibration(const char *uri, const std::string &dir) {
  using namespace std::chrono_literals;
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, uri), GK_OK) << gk_last_error_message();
  ASSERT_EQ(gk_calibration_start(d, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH), GK_OK);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  gk_hand_pose pose = GK_HAND_POSE_INIT;
  while (gk_device_get_latest_pose(d, GK_SIDE_LEFT, &pose) != GK_OK ||
         gk_device_get_latest_pose(d, GK_SIDE_RIGHT, &pose) != GK_OK) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "no pose calibration";
    std::this_thread::sleep_for(10ms);
  }
  gk_device_stop(d);
  ASSERT_EQ(gk_calibration_save(d, dir.c_str()), GK_OK) << gk_last_error_message();
  gk_device_close(d);
}

}  // namespace gk::test
