// SPDX-License-Identifier: Apache-2.0
// fingertips: calibrates the pose of the simulated gloves, then prints fingertip positions.
//
//   gk_sample_fingertips [--count N] [URI]      (defaults: 10 poses, sim://)
//
// The sequence the user (here: the simulator's script) follows is the one of docs/calibration.md:
// hold the N-pose about 2 s, then the forward pose about 2 s. The program shows the progress,
// finishes the calibration, and prints each fingertip in the body frame (+X right, +Y up,
// -Z forward, metres) for N poses of every glove.
#include <glovekit/glovekit.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <thread>

namespace {

/// Throws with the library's message when a call fails.
void check(gk_result r, const char *what) {
  if (r != GK_OK) {
    throw std::runtime_error(std::string(what) + ": " + gk_last_error_message() + " (" +
                             gk_result_string(r) + ")");
  }
}

/// The library and one open device for the scope of main(): closed and shut down on any exit.
class Session {
 public:
  explicit Session(const std::string &uri) {
    check(gk_init(nullptr), "gk_init");
    if (gk_result r = gk_device_open(&device_, uri.c_str()); r != GK_OK) {
      gk_shutdown();
      check(r, "gk_device_open");
    }
  }
  ~Session() {
    gk_device_close(device_);
    gk_shutdown();
  }
  Session(const Session &) = delete;
  Session &operator=(const Session &) = delete;
  gk_device *device() const { return device_; }

 private:
  gk_device *device_ = nullptr;
};

const char *side_name(gk_side side) { return side == GK_SIDE_LEFT ? "left" : "right"; }

void calibrate(gk_device *device) {
  check(gk_calibration_start(device, GK_CALIBRATION_POSE, 0), "gk_calibration_start");
  check(gk_device_start(device), "gk_device_start");
  std::printf(
      "Hold the N-pose (arms hanging, palms in, fingers straight) for 2 s,\n"
      "then the forward pose (arms forward, palms down, fingers together) for 2 s.\n");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  for (;;) {
    bool done = true;
    for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
      if (!gk_device_has_side(device, side)) continue;
      gk_calibration_status status{};
      status.struct_size = sizeof status;
      check(gk_calibration_get_status(device, side, &status), "gk_calibration_get_status");
      done = done && status.done != 0;
    }
    if (done) break;
    if (std::chrono::steady_clock::now() > deadline) {
      throw std::runtime_error("pose calibration: the two holds were not found within 60 s");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  check(gk_calibration_finish(device, &report), "gk_calibration_finish");
  std::printf("pose calibration done, facing %.0f deg from north\n",
              report.heading_rad * 57.29577951308232);
}

}  // namespace

int main(int argc, char **argv) {
  long count = 10;
  // The simulated gloves with their default, realistic sensor errors, as a new glove.
  std::string uri = "sim://";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--count" && i + 1 < argc) {
      char *end = nullptr;
      count = std::strtol(argv[++i], &end, 10);
      if (*end != '\0' || count <= 0) {
        std::fprintf(stderr, "fingertips: --count needs a positive number\n");
        return 2;
      }
    } else if (arg.rfind("--", 0) == 0) {
      std::fprintf(stderr, "usage: gk_sample_fingertips [--count N] [URI]\n");
      return 2;
    } else {
      uri = arg;
    }
  }
  try {
    Session session(uri);
    gk_device *device = session.device();
    calibrate(device);
    const gk_joint tips[] = {GK_JOINT_THUMB_TIP, GK_JOINT_INDEX_TIP, GK_JOINT_MIDDLE_TIP,
                             GK_JOINT_RING_TIP, GK_JOINT_LITTLE_TIP};
    std::uint64_t after[2] = {0, 0};
    for (long n = 0; n < count; ++n) {
      for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
        if (!gk_device_has_side(device, side)) continue;
        gk_hand_pose pose{};
        pose.struct_size = sizeof pose;
        check(gk_device_wait_pose(device, side, after[side], 2'000'000'000, &pose),
              "gk_device_wait_pose");
        after[side] = pose.index;
        std::printf("frame %llu\n", static_cast<unsigned long long>(pose.index));
        for (gk_joint tip : tips) {
          const float *p = pose.joints[tip].position_m;
          std::printf("  %s %-10s %+.3f %+.3f %+.3f m%s\n", side_name(side), gk_joint_name(tip),
                      p[0], p[1], p[2], pose.joints[tip].valid ? "" : " (held)");
        }
      }
    }
    check(gk_device_stop(device), "gk_device_stop");
  } catch (const std::exception &e) {
    std::fprintf(stderr, "fingertips: %s\n", e.what());
    return 1;
  }
  return 0;
}
