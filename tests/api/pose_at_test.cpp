// SPDX-License-Identifier: Apache-2.0
// gk_device_get_pose_at() through the C API on the simulated glove (default sensor errors): every
// refusal with its code and message, and after a pose calibration the pose at a frame's time,
// between frames, predicted, and too far on either side.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <string>
#include <thread>

namespace {

std::string last_error() { return gk_last_error_message(); }

gk_hand_pose new_pose() {
  gk_hand_pose p = GK_HAND_POSE_INIT;
  return p;
}

gk_hand_velocity new_velocity() {
  gk_hand_velocity v = GK_HAND_VELOCITY_INIT;
  return v;
}

class PoseAtApi : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(gk_init(nullptr), GK_OK); }
  void TearDown() override {
    if (device_ != nullptr) {
      EXPECT_EQ(gk_device_close(device_), GK_OK);
    }
    ASSERT_EQ(gk_shutdown(), GK_OK);
  }
  void open(const char *uri) { ASSERT_EQ(gk_device_open(&device_, uri), GK_OK) << last_error(); }

  /// Pose-calibrates the device from the motion's N-pose and forward-pose holds, then stops it:
  /// the history is then fixed for the checks.
  void calibrate_and_stop() {
    ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, 0), GK_OK);
    ASSERT_EQ(gk_device_start(device_), GK_OK);
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    for (;;) {
      gk_calibration_status st{};
      st.struct_size = sizeof st;
      ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_RIGHT, &st), GK_OK);
      if (st.done == 1) break;
      ASSERT_LT(std::chrono::steady_clock::now(), until) << "the holds were not found";
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    gk_calibration_report report{};
    report.struct_size = sizeof report;
    ASSERT_EQ(gk_calibration_finish(device_, &report), GK_OK) << last_error();
    gk_hand_pose p = new_pose();
    // Enough frames solved after the calibration to interpolate among them.
    ASSERT_EQ(gk_device_wait_pose(device_, GK_SIDE_RIGHT, 0, 30'000'000'000, &p), GK_OK);
    gk_hand_pose q = new_pose();
    ASSERT_EQ(gk_device_wait_pose(device_, GK_SIDE_RIGHT, p.index + 20, 30'000'000'000, &q), GK_OK);
    // Asked while the stream thread pushes (the TSan build checks the history's locking): each
    // answer is a pose or a clear refusal, never a failure of another kind.
    for (int i = 0; i < 300; ++i) {
      gk_hand_pose latest = new_pose();
      ASSERT_EQ(gk_device_get_latest_pose(device_, GK_SIDE_RIGHT, &latest), GK_OK);
      gk_hand_pose at = new_pose();
      gk_hand_velocity v = new_velocity();
      const gk_result r =
          gk_device_get_pose_at(device_, GK_SIDE_RIGHT, latest.t_ns + (i % 3) * 5'000'000, &at, &v);
      ASSERT_TRUE(r == GK_OK || r == GK_ERROR_NOT_FOUND) << last_error();
    }
    ASSERT_EQ(gk_device_stop(device_), GK_OK);
  }

  gk_device *device_ = nullptr;
};

TEST_F(PoseAtApi, BadArgumentsAreRefusedWithAMessageAndNothingWritten) {
  open("sim://?realtime=0&side=right");
  gk_hand_pose p = new_pose();
  gk_hand_velocity v = new_velocity();
  EXPECT_EQ(gk_device_get_pose_at(nullptr, GK_SIDE_RIGHT, 0, &p, &v), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("device is NULL"), std::string::npos) << last_error();
  EXPECT_EQ(gk_device_get_pose_at(device_, GK_SIDE_RIGHT, 0, nullptr, &v),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("out_pose"), std::string::npos) << last_error();
  gk_hand_pose unsized = new_pose();
  unsized.struct_size = 0;
  EXPECT_EQ(gk_device_get_pose_at(device_, GK_SIDE_RIGHT, 0, &unsized, nullptr),
            GK_ERROR_INVALID_ARGUMENT);
  gk_hand_velocity short_velocity = new_velocity();
  short_velocity.struct_size = 8;
  EXPECT_EQ(gk_device_get_pose_at(device_, GK_SIDE_RIGHT, 0, &p, &short_velocity),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("out_velocity"), std::string::npos) << last_error();
  gk_side bad_side;
  const std::int32_t bits = 7;
  std::memcpy(&bad_side, &bits, sizeof bits);
  EXPECT_EQ(gk_device_get_pose_at(device_, bad_side, 0, &p, nullptr), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("side 7"), std::string::npos) << last_error();
  EXPECT_EQ(gk_device_get_pose_at(device_, GK_SIDE_LEFT, 0, &p, nullptr), GK_ERROR_NOT_FOUND);
  EXPECT_NE(last_error().find("no left glove"), std::string::npos) << last_error();
  // No pose calibration yet: refused, and the message says what to do.
  EXPECT_EQ(gk_device_get_pose_at(device_, GK_SIDE_RIGHT, gk_now_ns(), &p, &v), GK_ERROR_BAD_STATE);
  EXPECT_NE(last_error().find("gk_calibration_start"), std::string::npos) << last_error();
  EXPECT_EQ(p.index, 0u);
  EXPECT_EQ(v.t_ns, 0);
}

TEST_F(PoseAtApi, FramesInterpolationPredictionAndTheLimits) {
  open("sim://?realtime=0&side=right&seed=3");
  calibrate_and_stop();
  gk_hand_pose latest = new_pose();
  ASSERT_EQ(gk_device_get_latest_pose(device_, GK_SIDE_RIGHT, &latest), GK_OK);

  // A frame's own time: that frame, unflagged.
  gk_hand_pose p = new_pose();
  gk_hand_velocity v = new_velocity();
  ASSERT_EQ(gk_device_get_pose_at(device_, GK_SIDE_RIGHT, latest.t_ns, &p, &v), GK_OK)
      << last_error();
  EXPECT_EQ(p.index, latest.index);
  EXPECT_EQ(p.t_ns, latest.t_ns);
  EXPECT_EQ(p.flags & (GK_POSE_FLAG_INTERPOLATED | GK_POSE_FLAG_PREDICTED), 0u);
  EXPECT_EQ(std::memcmp(p.joints, latest.joints, sizeof p.joints), 0);
  EXPECT_EQ(v.side, GK_SIDE_RIGHT);
  EXPECT_EQ(v.frame_t_ns[0], latest.t_ns);
  EXPECT_EQ(v.prediction_ns, 0);
  for (const gk_joint_velocity &j : v.joints) EXPECT_EQ(j.valid, 1u);

  // The previous frame, and halfway between it and the newest.
  gk_hand_pose before = new_pose();
  ASSERT_EQ(gk_device_get_pose_at(device_, GK_SIDE_RIGHT, latest.t_ns - 1, &before, &v), GK_OK);
  EXPECT_NE(before.flags & GK_POSE_FLAG_INTERPOLATED, 0u);
  EXPECT_LT(v.frame_t_ns[0], latest.t_ns);
  EXPECT_EQ(v.frame_t_ns[1], latest.t_ns);
  const std::int64_t mid = (v.frame_t_ns[0] + latest.t_ns) / 2;
  ASSERT_EQ(gk_device_get_pose_at(device_, GK_SIDE_RIGHT, mid, &p, &v), GK_OK);
  EXPECT_EQ(p.t_ns, mid);
  EXPECT_NE(p.flags & GK_POSE_FLAG_INTERPOLATED, 0u);
  EXPECT_EQ(p.flags & GK_POSE_FLAG_PREDICTED, 0u);

  // Ahead: predicted up to the limit, refused beyond it (the stream stopped: no stale pose).
  ASSERT_EQ(gk_device_get_pose_at(device_, GK_SIDE_RIGHT, latest.t_ns + 20'000'000, &p, &v), GK_OK);
  EXPECT_NE(p.flags & GK_POSE_FLAG_PREDICTED, 0u);
  EXPECT_EQ(v.prediction_ns, 20'000'000);
  EXPECT_EQ(p.t_ns, latest.t_ns + 20'000'000);
  ASSERT_EQ(gk_device_get_pose_at(device_, GK_SIDE_RIGHT, latest.t_ns + GK_POSE_PREDICTION_LIMIT_NS,
                                  &p, nullptr),
            GK_OK);
  gk_hand_pose untouched = new_pose();
  gk_hand_velocity untouched_v = new_velocity();
  EXPECT_EQ(
      gk_device_get_pose_at(device_, GK_SIDE_RIGHT, latest.t_ns + GK_POSE_PREDICTION_LIMIT_NS + 1,
                            &untouched, &untouched_v),
      GK_ERROR_TIMEOUT);
  EXPECT_NE(last_error().find("prediction limit"), std::string::npos) << last_error();
  EXPECT_EQ(untouched.index, 0u);
  EXPECT_EQ(untouched_v.t_ns, 0);

  // Before the history: GK_POSE_HISTORY_FRAMES frames at 100 Hz are 1.28 s.
  EXPECT_EQ(gk_device_get_pose_at(device_, GK_SIDE_RIGHT, latest.t_ns - 2'000'000'000, &untouched,
                                  nullptr),
            GK_ERROR_NOT_FOUND);
  EXPECT_NE(last_error().find("before the oldest pose kept"), std::string::npos) << last_error();
  EXPECT_EQ(untouched.index, 0u);

  // A struct_size short of the released struct is refused, and nothing is written.
  gk_hand_velocity short_v = new_velocity();
  short_v.struct_size = static_cast<std::uint32_t>(offsetof(gk_hand_velocity, joints));
  short_v.joints[0].valid = 0xA5A5A5A5u;
  ASSERT_EQ(gk_device_get_pose_at(device_, GK_SIDE_RIGHT, mid, &p, &short_v),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(short_v.joints[0].valid, 0xA5A5A5A5u);
}

}  // namespace
