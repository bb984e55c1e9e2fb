// SPDX-License-Identifier: Apache-2.0
// No heap allocation per frame once a device streams (DESIGN.md "Quality habits"): the engine's
// stream threads, the simulator behind sim:// and the frame API are counted together.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "support/alloc_counter.hpp"

namespace {

std::atomic<int> g_callback_frames{0};
void on_frame(gk_device *, const gk_frame *, void *) { ++g_callback_frames; }

TEST(Allocations, NoneAfterStartWhileStreaming) {
  ASSERT_EQ(gk_init(nullptr), GK_OK);
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, "sim://?realtime=0&rate=1000"), GK_OK) << gk_last_error_message();
  ASSERT_EQ(gk_device_set_frame_callback(d, &on_frame, nullptr), GK_OK);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  gk_frame f{};
  f.struct_size = sizeof f;
  gk_stats s{};
  s.struct_size = sizeof s;
  // Warm-up: the first frames may size buffers once.
  ASSERT_EQ(gk_device_wait_frame(d, GK_SIDE_RIGHT, 100, 5'000'000'000, &f), GK_OK);
  const long before = gk::test::allocations_total();  // every thread: the stream threads too
  const std::uint64_t from = f.index;
  std::uint64_t last = from;
  while (last < from + 2000) {
    ASSERT_EQ(gk_device_wait_frame(d, GK_SIDE_RIGHT, last, 5'000'000'000, &f), GK_OK);
    last = f.index;
    ASSERT_EQ(gk_device_get_latest_frame(d, GK_SIDE_LEFT, &f), GK_OK);
    ASSERT_EQ(gk_device_get_stats(d, GK_SIDE_LEFT, &s), GK_OK);
  }
  EXPECT_EQ(gk::test::allocations_total() - before, 0)
      << "heap allocations during " << (last - from) << " frames per side";
  EXPECT_GE(g_callback_frames.load(), 2000);  // both stream threads ran through the callback
  ASSERT_EQ(gk_device_close(d), GK_OK);
  ASSERT_EQ(gk_shutdown(), GK_OK);
}

TEST(Allocations, NoneWhilePushingToAFeed) {
  // gk_device_push_samples runs fusion, the pose tracker and the solver on the caller's thread:
  // the simulator's truth samples of a calibration motion, counted once the poses flow.
  ASSERT_EQ(gk_init(nullptr), GK_OK);
  constexpr int kFrames = 1500;
  gk_sim *sim = nullptr;
  ASSERT_EQ(gk_sim_open(&sim, "sim://?seed=5&side=right"), GK_OK) << gk_last_error_message();
  std::vector<gk_sim_truth> truth(kFrames);
  std::vector<std::uint8_t> buffer(4096);
  std::uint32_t len = 0;
  ASSERT_EQ(gk_sim_hello(sim, GK_SIDE_RIGHT, buffer.data(), 4096, &len), GK_OK);
  for (gk_sim_truth &t : truth) {
    t.struct_size = sizeof t;
    ASSERT_EQ(gk_sim_next_frame(sim, GK_SIDE_RIGHT, buffer.data(), 4096, &len, &t), GK_OK);
  }
  ASSERT_EQ(gk_sim_close(sim), GK_OK);
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, "feed://?side=right"), GK_OK) << gk_last_error_message();
  // Anatomical angles: their conversion from the solver's forward ones runs per frame too.
  ASSERT_EQ(gk_device_set_angle_convention(d, GK_ANGLE_CONVENTION_ANATOMICAL), GK_OK);
  ASSERT_EQ(gk_calibration_start(d, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH), GK_OK);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  gk_unit_sample units[GK_UNITS_PER_SIDE];
  gk_hand_pose pose{};
  pose.struct_size = sizeof pose;
  int counted = 0;
  long before = -1;  // the count once the poses flow
  for (const gk_sim_truth &t : truth) {
    for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) units[u] = t.units[u].sample;
    ASSERT_EQ(gk_device_push_samples(d, GK_SIDE_RIGHT, t.device_time_us, units, GK_UNITS_PER_SIDE),
              GK_OK)
        << gk_last_error_message();
    if (before < 0) {
      // Counting starts after the push that finished the pose calibration (once per run, it
      // allocates) and gave the first pose.
      if (gk_device_get_latest_pose(d, GK_SIDE_RIGHT, &pose) == GK_OK) {
        before = gk::test::allocations_total();
      }
      continue;
    }
    ASSERT_EQ(gk_device_get_latest_pose(d, GK_SIDE_RIGHT, &pose), GK_OK);
    ++counted;
  }
  EXPECT_GT(counted, 300) << "too few frames after the pose calibration";
  EXPECT_EQ(gk::test::allocations_total() - before, 0)
      << "heap allocations during " << counted << " pushed frames";
  ASSERT_EQ(gk_device_close(d), GK_OK);
  ASSERT_EQ(gk_shutdown(), GK_OK);
}

TEST(Allocations, NoneWhenAPoseAtIsRefused) {
  // An XR app asks for its display time every frame; when the stream is late the call is refused
  // (GK_ERROR_TIMEOUT) every frame too, and recording the message must not allocate
  // (capi/error.hpp: the thread's message is a fixed buffer, formatted in place).
  ASSERT_EQ(gk_init(nullptr), GK_OK);
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, "sim://?realtime=0&rate=1000&side=right"), GK_OK)
      << gk_last_error_message();
  ASSERT_EQ(gk_calibration_start(d, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH), GK_OK);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  gk_hand_pose pose{};
  pose.struct_size = sizeof pose;
  // The simulated wearer holds both calibration poses (about 4 s of simulated time, run faster
  // than real time); until the calibration is done a pose wait is refused, not held.
  gk_result waited = GK_ERROR_BAD_STATE;
  for (int tries = 0; tries < 3000 && waited == GK_ERROR_BAD_STATE; ++tries) {
    waited = gk_device_wait_pose(d, GK_SIDE_RIGHT, 0, 10'000'000'000, &pose);
    if (waited == GK_ERROR_BAD_STATE) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(waited, GK_OK) << gk_last_error_message();
  // Far past the prediction limit of the newest pose, and far before the oldest kept one.
  const std::int64_t too_late = pose.t_ns + 3'600'000'000'000;
  const std::int64_t too_early = pose.t_ns - 3'600'000'000'000;
  ASSERT_EQ(gk_device_get_pose_at(d, GK_SIDE_RIGHT, too_late, &pose, nullptr), GK_ERROR_TIMEOUT);
  ASSERT_EQ(gk_device_get_pose_at(d, GK_SIDE_RIGHT, too_early, &pose, nullptr), GK_ERROR_NOT_FOUND);
  const long before = gk::test::allocations_total();
  for (int i = 0; i < 1000; ++i) {
    ASSERT_EQ(gk_device_get_pose_at(d, GK_SIDE_RIGHT, too_late, &pose, nullptr), GK_ERROR_TIMEOUT);
    ASSERT_EQ(gk_device_get_pose_at(d, GK_SIDE_RIGHT, too_early, &pose, nullptr),
              GK_ERROR_NOT_FOUND);
  }
  const long allocations = gk::test::allocations_total() - before;
  // The message still says why (the test reads it after counting).
  EXPECT_NE(std::string(gk_last_error_message()).find("gk_device_get_pose_at"), std::string::npos)
      << gk_last_error_message();
  EXPECT_EQ(allocations, 0) << "heap allocations in 2000 refused calls (every thread counted)";
  ASSERT_EQ(gk_device_close(d), GK_OK);
  ASSERT_EQ(gk_shutdown(), GK_OK);
}

TEST(Allocations, ALongMessageIsCutNotOverrun) {
  // A message longer than the thread's buffer (a long URI echoed back) is cut at
  // 1023 bytes; gk_last_error_message() stays a NUL-terminated string.
  ASSERT_EQ(gk_init(nullptr), GK_OK);
  const std::string uri = "nosuchscheme://" + std::string(5000, 'x');
  gk_device *d = nullptr;
  EXPECT_NE(gk_device_open(&d, uri.c_str()), GK_OK);
  const std::string message = gk_last_error_message();
  EXPECT_FALSE(message.empty());
  EXPECT_LE(message.size(), 1023U);
  ASSERT_EQ(gk_shutdown(), GK_OK);
}

}  // namespace
