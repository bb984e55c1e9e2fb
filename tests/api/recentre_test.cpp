// SPDX-License-Identifier: Apache-2.0
// gk_device_recenter end to end on the simulated glove with its default (realistic) sensor errors:
// a pose calibration made facing 35 deg is stored; the glove opens again with the user facing
// 80 deg; a re-centre in the N-pose turns the body frame so that the solved heading and the
// fingertips match the simulator's truth again. Prints the heading error it leaves.
//
// The pose calibration on default errors needs the stillness detection of issue 19 item 1 (the
// "still" branch): before it, the holds are not found and RecentreApi.TurnsTheStoredBodyFrame...
// fails at its first step, saying so.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <numbers>
#include <string>
#include <thread>

#include "support/config_dir_fixture.hpp"
#include "support/fingertip_truth.hpp"

namespace {

/// gk_device_recenter: the second of frames and their delivery, ns.
constexpr std::int64_t kRecenterTimeoutNs = 3'000'000'000;

constexpr double kDeg = std::numbers::pi / 180.0;

std::string last_error() { return gk_last_error_message(); }

struct Collected {
  std::mutex mutex;
  gk::test::FingertipsByIndex tips[2];
  std::atomic<int> poses{0};
};

void collect(gk_device *, const gk_hand_pose *pose, void *payload) {
  auto &c = *static_cast<Collected *>(payload);
  std::lock_guard lock(c.mutex);
  gk::test::keep_fingertips(*pose, c.tips[static_cast<std::size_t>(pose->side)]);
  ++c.poses;
}

class RecentreApi : public gk::test::ConfigDirApiTest {
 protected:
  RecentreApi() : ConfigDirApiTest("recentre") {}
  void before_close() override { gk_device_set_pose_callback(device_, nullptr, nullptr); }
  /// A pose calibration of the open device that finishes by itself; returns its report.
  gk_calibration_report pose_calibrate() {
    gk_calibration_report report{};
    report.struct_size = sizeof report;
    EXPECT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH),
              GK_OK);
    EXPECT_EQ(gk_device_start(device_), GK_OK);
    // The URI's frames= ends the stream: a run that finds no holds fails then, not at a timeout.
    gk_frame frame{};
    frame.struct_size = sizeof frame;
    std::uint64_t index = 0;
    while (gk_calibration_get_report(device_, &report) != GK_OK) {
      const gk_result r =
          gk_device_wait_frame(device_, GK_SIDE_RIGHT, index, 10'000'000'000, &frame);
      if (r != GK_OK) break;
      index = frame.index;
    }
    if (gk_calibration_get_report(device_, &report) != GK_OK) {
      gk_calibration_status st{};
      st.struct_size = sizeof st;
      gk_calibration_get_status(device_, GK_SIDE_RIGHT, &st);
      std::snprintf(report.message, sizeof report.message,
                    "no report when the stream ended (step %u, progress %.2f, still %.1f s)",
                    st.step, static_cast<double>(st.progress), static_cast<double>(st.still_s));
    }
    return report;
  }
};

TEST_F(RecentreApi, RefusesWithoutAPoseCalibrationAndBadArguments) {
  open("sim://?realtime=0&side=right");
  float change = 1.0f;
  EXPECT_EQ(gk_device_recenter(nullptr, kRecenterTimeoutNs, &change), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_recenter(device_, 0, &change), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("timeout_ns 0 is not positive"), std::string::npos) << last_error();
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  EXPECT_EQ(gk_device_recenter(device_, kRecenterTimeoutNs, &change), GK_ERROR_BAD_STATE);
  EXPECT_NE(last_error().find("no pose calibration yet"), std::string::npos) << last_error();
  EXPECT_EQ(change, 1.0f);  // untouched on failure
}

TEST_F(RecentreApi, TurnsTheStoredBodyFrameToTheNewHeadingAndRefusesAMovingUser) {
  // Session 1: facing 35 deg, the calibration motion's holds, stored by the device.
  open("sim://?realtime=0&side=right&seed=4&motion=calibration&heading=35&frames=2000");
  const gk_calibration_report report = pose_calibrate();
  ASSERT_EQ(report.ok, 1u) << "pose calibration on default sensor errors: " << report.message
                           << " (needs the stillness detection of issue 19 item 1)";
  ASSERT_EQ(gk_calibration_save(device_, nullptr), GK_OK) << last_error();
  const double heading_calibrated_rad = report.heading_rad;

  // Session 2: the user now faces 80 deg, arms hanging (the motion opens with a 4 s N-pose
  // hold); real time, so that the window is that hold. The stored calibration is loaded on open.
  const std::string uri = "sim://?side=right&seed=4&motion=calibration&heading=80";
  open(uri);
  Collected c;
  ASSERT_EQ(gk_device_set_pose_callback(device_, collect, &c), GK_OK);
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  gk_hand_pose pose{};
  pose.struct_size = sizeof pose;
  ASSERT_EQ(gk_device_wait_pose(device_, GK_SIDE_RIGHT, 0, 10'000'000'000, &pose), GK_OK)
      << "the stored pose calibration was not loaded: " << last_error();
  float change = 0.0f;
  gk_calibration_info info{};
  info.struct_size = sizeof info;
  ASSERT_EQ(gk_calibration_get_info(device_, GK_SIDE_RIGHT, &info), GK_OK);
  EXPECT_EQ(info.pose_source, GK_CALIBRATION_SOURCE_HOST_FILE);
  EXPECT_EQ(info.unsaved, 0u);
  ASSERT_EQ(gk_device_recenter(device_, kRecenterTimeoutNs, &change), GK_OK) << last_error();
  // The turned frame is this session's pose calibration, not yet saved.
  ASSERT_EQ(gk_calibration_get_info(device_, GK_SIDE_RIGHT, &info), GK_OK);
  EXPECT_EQ(info.pose_source, GK_CALIBRATION_SOURCE_SESSION);
  EXPECT_EQ(info.unsaved, 1u);
  EXPECT_EQ(info.has_pose, 1u);
  const double heading_rad = heading_calibrated_rad + change;
  const double error_deg = std::remainder(heading_rad - 80.0 * kDeg, 2 * std::numbers::pi) / kDeg;
  std::printf(
      "re-centre 35 -> 80 deg, default sensor errors: heading change %.2f deg, solved "
      "heading %.2f deg, error %+.2f deg (pose calibration's own: %+.2f deg)\n",
      change / kDeg, heading_rad / kDeg, error_deg,
      std::remainder(heading_calibrated_rad - 35.0 * kDeg, 2 * std::numbers::pi) / kDeg);
  EXPECT_LT(std::fabs(error_deg), 3.0);

  // The fingertips after the re-centre follow the truth of the new heading (the rest of the
  // N-pose hold and the move to the forward pose).
  ASSERT_EQ(gk_device_wait_pose(device_, GK_SIDE_RIGHT, 0, 10'000'000'000, &pose), GK_OK);
  const std::uint64_t after_index = pose.index;
  while (c.poses.load() < 300) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(gk_device_set_pose_callback(device_, nullptr, nullptr), GK_OK);
  gk::test::FingertipsByIndex after[2];
  for (const auto &[index, tips] : c.tips[GK_SIDE_RIGHT]) {
    if (index > after_index) after[GK_SIDE_RIGHT][index] = tips;
  }
  const gk::test::FingertipScore score_after = gk::test::score_fingertips(uri, after);
  ASSERT_EQ(score_after.error, "");
  ASSERT_GT(score_after.tips, 100);
  std::printf("fingertip RMSE after the re-centre, body frame: %.1f mm over %d tips\n",
              score_after.rmse_mm, score_after.tips);
  EXPECT_LT(score_after.rmse_mm, 15.0);

  // Moving: the forward pose follows the N-pose in this motion; a re-centre during the swing
  // names the unit that moved and changes nothing.
  ASSERT_EQ(gk_device_stop(device_), GK_OK);
  open("sim://?side=right&seed=4&motion=arm_swing&heading=80");
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  ASSERT_EQ(gk_device_wait_pose(device_, GK_SIDE_RIGHT, 0, 10'000'000'000, &pose), GK_OK);
  EXPECT_EQ(gk_device_recenter(device_, kRecenterTimeoutNs, &change), GK_ERROR_CALIBRATION_FAILED);
  const std::string why = last_error();
  EXPECT_NE(why.find("right side, unit "), std::string::npos) << why;
  EXPECT_NE(why.find(": moved "), std::string::npos) << why;
}

}  // namespace
