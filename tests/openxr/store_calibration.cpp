// SPDX-License-Identifier: Apache-2.0
// gk_openxr_store_calibration DIR: runs the pose calibration of the simulated gloves faster than
// real time (sim://?realtime=0, the same seed and gloves as the layer's sim://) and stores it in
// DIR, so that the layer's tests start with calibrated gloves instead of waiting out the
// simulator's 6 s calibration script in real time. Exit 0, 1 on failure, 2 for bad usage.
#include <glovekit/glovekit.h>

#include <chrono>
#include <cstdio>
#include <thread>

namespace {

int fail(const char *what, gk_result r) {
  std::fprintf(stderr, "store_calibration: %s: %s (%s)\n", what, gk_last_error_message(),
               gk_result_string(r));
  return 1;
}

}  // namespace

int main(int argc, char **argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: gk_openxr_store_calibration DIR\n");
    return 2;
  }
  if (gk_result r = gk_init(nullptr); r != GK_OK) return fail("gk_init", r);
  gk_device *device = nullptr;
  if (gk_result r = gk_device_open(&device, "sim://?realtime=0"); r != GK_OK) {
    return fail("gk_device_open", r);
  }
  int status = 0;
  gk_result r = gk_calibration_start(device, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH);
  if (r == GK_OK) r = gk_device_start(device);
  if (r != GK_OK) {
    status = fail("gk_calibration_start/gk_device_start", r);
  } else {
    // Done when both sides solve poses (the run finished itself on the stream threads).
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    for (;;) {
      gk_hand_pose pose = GK_HAND_POSE_INIT;
      if (gk_device_get_latest_pose(device, GK_SIDE_LEFT, &pose) == GK_OK &&
          gk_device_get_latest_pose(device, GK_SIDE_RIGHT, &pose) == GK_OK) {
        break;
      }
      if (std::chrono::steady_clock::now() > deadline) {
        std::fprintf(stderr, "store_calibration: no pose calibration within 60 s\n");
        status = 1;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    gk_device_stop(device);
    if (status == 0) {
      if (gk_result s = gk_calibration_save(device, argv[1]); s != GK_OK) {
        status = fail("gk_calibration_save", s);
      }
    }
  }
  gk_device_close(device);
  gk_shutdown();
  return status;
}
