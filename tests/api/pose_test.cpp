// SPDX-License-Identifier: Apache-2.0
// The pose API end to end on the simulated gloves: pose calibration through the C API, poses
// scored against the simulator's own ground truth (a second gk_sim from the same URI produces the
// same frames), body measurements, and every refusal.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "support/fingertip_truth.hpp"

namespace {

class PoseApi : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(gk_init(nullptr), GK_OK); }
  void TearDown() override {
    if (device_ != nullptr) {
      EXPECT_EQ(gk_device_close(device_), GK_OK);
    }
    ASSERT_EQ(gk_shutdown(), GK_OK);
  }
  void open(const std::string &uri) { ASSERT_EQ(gk_device_open(&device_, uri.c_str()), GK_OK); }

  /// Runs the pose calibration until both present sides are done, or @p wall_s passes.
  bool wait_calibration_done(double wall_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(wall_s);
    while (std::chrono::steady_clock::now() < until) {
      bool all = true;
      for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
        if (!gk_device_has_side(device_, side)) continue;
        gk_calibration_status st{};
        st.struct_size = sizeof st;
        if (gk_calibration_get_status(device_, side, &st) != GK_OK) return false;
        all = all && st.done == 1;
      }
      if (all) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return false;
  }

  gk_device *device_ = nullptr;
};

gk_hand_pose new_pose() {
  gk_hand_pose p{};
  p.struct_size = sizeof p;
  return p;
}

std::string last_error() { return gk_last_error_message(); }

/// Removes a device's callbacks when a test leaves early (a failed ASSERT), before the locals
/// they write to are destroyed: the device itself is closed only in TearDown.
struct CallbackReset {
  gk_device *device;
  ~CallbackReset() {
    gk_device_set_frame_callback(device, nullptr, nullptr);
    gk_device_set_pose_callback(device, nullptr, nullptr);
  }
};

TEST_F(PoseApi, NoPoseBeforeThePoseCalibrationAndTheMessageSaysWhatToDo) {
  open("sim://?realtime=0&side=right");
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  gk_frame f{};
  f.struct_size = sizeof f;
  ASSERT_EQ(gk_device_wait_frame(device_, GK_SIDE_RIGHT, 0, 2'000'000'000, &f), GK_OK);
  gk_hand_pose p = new_pose();
  EXPECT_EQ(gk_device_get_latest_pose(device_, GK_SIDE_RIGHT, &p), GK_ERROR_BAD_STATE);
  EXPECT_NE(last_error().find("GK_CALIBRATION_POSE"), std::string::npos) << last_error();
  EXPECT_EQ(gk_device_wait_pose(device_, GK_SIDE_RIGHT, 0, 1'000'000, &p), GK_ERROR_BAD_STATE);
  EXPECT_EQ(gk_device_get_latest_pose(device_, GK_SIDE_LEFT, &p), GK_ERROR_NOT_FOUND);
}

TEST_F(PoseApi, BadArgumentsAreRefusedWithAMessage) {
  open("sim://?realtime=0&side=right");
  gk_hand_pose p = new_pose();
  EXPECT_EQ(gk_device_get_latest_pose(nullptr, GK_SIDE_RIGHT, &p), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_get_latest_pose(device_, GK_SIDE_RIGHT, nullptr), GK_ERROR_INVALID_ARGUMENT);
  p.struct_size = 8;
  EXPECT_EQ(gk_device_get_latest_pose(device_, GK_SIDE_RIGHT, &p), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("struct_size"), std::string::npos);
  p = new_pose();
  EXPECT_EQ(gk_device_get_latest_pose(device_, static_cast<gk_side>(7), &p),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_wait_pose(device_, GK_SIDE_RIGHT, 0, -1, &p), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_start(device_, static_cast<gk_calibration_kind>(99), 0),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_start(device_, GK_CALIBRATION_NONE, 0), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_finish(device_, nullptr), GK_ERROR_BAD_STATE);
  EXPECT_EQ(gk_calibration_cancel(device_), GK_ERROR_BAD_STATE);
  gk_calibration_status st{};
  EXPECT_EQ(gk_calibration_get_status(device_, GK_SIDE_RIGHT, &st), GK_ERROR_INVALID_ARGUMENT);
  st.struct_size = sizeof st;
  ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_RIGHT, &st), GK_OK);
  EXPECT_EQ(st.kind, GK_CALIBRATION_NONE);
  ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, 0), GK_OK);
  EXPECT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, 0), GK_ERROR_BAD_STATE);
  ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_RIGHT, &st), GK_OK);
  EXPECT_EQ(st.kind, GK_CALIBRATION_POSE);
  gk_calibration_report report{};
  EXPECT_EQ(gk_calibration_finish(device_, &report), GK_ERROR_INVALID_ARGUMENT);  // struct_size
  EXPECT_EQ(gk_calibration_cancel(device_), GK_OK);
  ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_RIGHT, &st), GK_OK);
  EXPECT_EQ(st.kind, GK_CALIBRATION_NONE);
}

TEST_F(PoseApi, BodyMeasurementsAreValidatedAndKept) {
  open("sim://?realtime=0&side=left");
  gk_body_measurements m = GK_BODY_MEASUREMENTS_INIT;
  gk_body_measurements got{};
  got.struct_size = sizeof got;
  ASSERT_EQ(gk_device_get_body_measurements(device_, &got), GK_OK);
  EXPECT_FLOAT_EQ(got.hand_length_m, m.hand_length_m);
  EXPECT_FLOAT_EQ(got.shoulder_width_m, m.shoulder_width_m);
  gk_body_measurements bad = m;
  bad.forearm_length_m = -0.2f;
  EXPECT_EQ(gk_device_set_body_measurements(device_, &bad), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("forearm"), std::string::npos) << last_error();
  bad = m;
  bad.hand_width_m = NAN;
  EXPECT_EQ(gk_device_set_body_measurements(device_, &bad), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_set_body_measurements(device_, nullptr), GK_ERROR_INVALID_ARGUMENT);
  ASSERT_EQ(gk_device_get_body_measurements(device_, &got), GK_OK);
  EXPECT_FLOAT_EQ(got.forearm_length_m, m.forearm_length_m);  // the bad calls changed nothing
  m.hand_length_m = 0.20f;
  m.upper_arm_length_m = 0.32f;
  ASSERT_EQ(gk_device_set_body_measurements(device_, &m), GK_OK);
  ASSERT_EQ(gk_device_get_body_measurements(device_, &got), GK_OK);
  EXPECT_FLOAT_EQ(got.hand_length_m, 0.20f);
  EXPECT_FLOAT_EQ(got.upper_arm_length_m, 0.32f);
}

TEST_F(PoseApi, JointLimitsAreSetPerDofInEitherConventionAndBadOnesChangeNothing) {
  open("sim://?realtime=0&side=left");
  const float kDeg = 3.14159265f / 180.0f;
  float lo = 0.0f;
  float hi = 0.0f;
  // The defaults: the AAOS elbow 0..150, the shoulder unlimited.
  ASSERT_EQ(gk_device_get_joint_limit(device_, GK_ANGLE_CONVENTION_FORWARD, 3, &lo, &hi), GK_OK);
  EXPECT_NEAR(hi, 150.0f * kDeg, 1e-5f);
  ASSERT_EQ(gk_device_get_joint_limit(device_, GK_ANGLE_CONVENTION_FORWARD, 0, &lo, &hi), GK_OK);
  EXPECT_NEAR(lo, -3.14159265f, 1e-5f);
  // Forward: as given; the float nearest pi is accepted as pi.
  ASSERT_EQ(gk_device_set_joint_limit(device_, GK_ANGLE_CONVENTION_FORWARD, 2, -3.14159265f,
                                      15.0f * kDeg),
            GK_OK);
  ASSERT_EQ(gk_device_get_joint_limit(device_, GK_ANGLE_CONVENTION_FORWARD, 2, &lo, &hi), GK_OK);
  EXPECT_NEAR(hi, 15.0f * kDeg, 1e-6f);
  // Anatomical forearm pronation is -elbow_supination: the ends swap and change sign.
  ASSERT_EQ(gk_device_set_joint_limit(device_, GK_ANGLE_CONVENTION_ANATOMICAL, 4, -70.0f * kDeg,
                                      90.0f * kDeg),
            GK_OK);
  ASSERT_EQ(gk_device_get_joint_limit(device_, GK_ANGLE_CONVENTION_FORWARD, 4, &lo, &hi), GK_OK);
  EXPECT_NEAR(lo, -90.0f * kDeg, 1e-6f);
  EXPECT_NEAR(hi, 70.0f * kDeg, 1e-6f);
  ASSERT_EQ(gk_device_get_joint_limit(device_, GK_ANGLE_CONVENTION_ANATOMICAL, 4, &lo, &hi), GK_OK);
  EXPECT_NEAR(lo, -70.0f * kDeg, 1e-6f);
  EXPECT_NEAR(hi, 90.0f * kDeg, 1e-6f);

  // Bad input: INVALID_ARGUMENT naming the DOF, and the limit in force stays.
  struct Bad {
    gk_angle_convention convention;
    std::uint32_t dof;
    float lower;
    float upper;
    const char *named;
  };
  const Bad bad[] = {
      {GK_ANGLE_CONVENTION_FORWARD, 13, 1.0f, 0.5f, "index_pip_flexion"},      // min > max
      {GK_ANGLE_CONVENTION_FORWARD, 13, 1.0f, 1.0f, "index_pip_flexion"},      // empty
      {GK_ANGLE_CONVENTION_FORWARD, 13, NAN, 1.0f, "index_pip_flexion"},       // NaN
      {GK_ANGLE_CONVENTION_FORWARD, 13, 0.0f, INFINITY, "index_pip_flexion"},  // not finite
      {GK_ANGLE_CONVENTION_FORWARD, 13, -0.1f, 4.0f, "index_pip_flexion"},     // out of range
      {GK_ANGLE_CONVENTION_ANATOMICAL, 4, 2.0f, 1.0f, "forearm_pronation"},    // its own name
      {GK_ANGLE_CONVENTION_FORWARD, 27, 0.0f, 1.0f, "dof 27"},                 // unknown dof
      {GK_ANGLE_CONVENTION_ANATOMICAL, 0, -1.0f, 1.0f, "shoulder_flexion"},    // refused slot
      {static_cast<gk_angle_convention>(7), 13, 0.0f, 1.0f, "convention 7"},
  };
  float lo0 = 0.0f;
  float hi0 = 0.0f;
  ASSERT_EQ(gk_device_get_joint_limit(device_, GK_ANGLE_CONVENTION_FORWARD, 13, &lo0, &hi0), GK_OK);
  for (const Bad &b : bad) {
    EXPECT_EQ(gk_device_set_joint_limit(device_, b.convention, b.dof, b.lower, b.upper),
              GK_ERROR_INVALID_ARGUMENT)
        << b.named;
    EXPECT_NE(last_error().find(b.named), std::string::npos) << last_error();
  }
  EXPECT_EQ(gk_device_set_joint_limit(device_, GK_ANGLE_CONVENTION_ANATOMICAL, 2, -1.0f, 1.0f),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("forward convention"), std::string::npos) << last_error();
  EXPECT_EQ(gk_device_get_joint_limit(device_, GK_ANGLE_CONVENTION_ANATOMICAL, 1, &lo, &hi),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_get_joint_limit(device_, GK_ANGLE_CONVENTION_FORWARD, 13, nullptr, &hi),
            GK_ERROR_INVALID_ARGUMENT);
  ASSERT_EQ(gk_device_get_joint_limit(device_, GK_ANGLE_CONVENTION_FORWARD, 13, &lo, &hi), GK_OK);
  EXPECT_EQ(lo, lo0);
  EXPECT_EQ(hi, hi0);
  ASSERT_EQ(gk_device_get_joint_limit(device_, GK_ANGLE_CONVENTION_FORWARD, 4, &lo, &hi), GK_OK);
  EXPECT_NEAR(hi, 70.0f * kDeg, 1e-6f);

  // The mode: clamp by default, measure when set, refused outside the enum.
  gk_limit_mode mode = GK_LIMIT_MODE_MEASURE;
  ASSERT_EQ(gk_device_get_limit_mode(device_, &mode), GK_OK);
  EXPECT_EQ(mode, GK_LIMIT_MODE_CLAMP);
  ASSERT_EQ(gk_device_set_limit_mode(device_, GK_LIMIT_MODE_MEASURE), GK_OK);
  EXPECT_EQ(gk_device_set_limit_mode(device_, static_cast<gk_limit_mode>(2)),
            GK_ERROR_INVALID_ARGUMENT);
  ASSERT_EQ(gk_device_get_limit_mode(device_, &mode), GK_OK);
  EXPECT_EQ(mode, GK_LIMIT_MODE_MEASURE);
  EXPECT_EQ(gk_device_get_limit_mode(device_, nullptr), GK_ERROR_INVALID_ARGUMENT);
}

/// Fingertip positions of every solved pose, by side and frame index, from the pose callback.
struct Collected {
  std::mutex mutex;
  gk::test::FingertipsByIndex tips[2];
  std::atomic<int> poses{0};
  std::atomic<int> bad_order{0};
  std::uint64_t last_index[2] = {0, 0};
};

void collect(gk_device *, const gk_hand_pose *pose, void *payload) {
  auto &c = *static_cast<Collected *>(payload);
  std::lock_guard lock(c.mutex);
  const auto s = static_cast<std::size_t>(pose->side);
  if (pose->index <= c.last_index[s]) ++c.bad_order;
  c.last_index[s] = pose->index;
  gk::test::keep_fingertips(*pose, c.tips[s]);
  ++c.poses;
}

TEST_F(PoseApi, PoseCalibrationThenPosesFollowTheSimulatorTruth) {
  // errors=0: the engine's nominal conversion is then exact, so what is measured here is fusion,
  // pose calibration and solving (the sensor calibration has its own tests and evaluation).
  const std::string uri = "sim://?realtime=0&seed=2&errors=0";
  open(uri);
  Collected c;
  const CallbackReset reset{device_};
  ASSERT_EQ(gk_device_set_pose_callback(device_, collect, &c), GK_OK);
  ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, 0),
            GK_OK);  // before the first frame
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  ASSERT_TRUE(wait_calibration_done(120.0)) << "the N-pose and forward-pose holds were not found";
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  ASSERT_EQ(gk_calibration_finish(device_, &report), GK_OK) << last_error();
  EXPECT_EQ(report.ok, 1u);
  EXPECT_STREQ(report.message, "");
  for (int s = 0; s < 2; ++s) {
    EXPECT_EQ(report.side_present[s], 1u);
    for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      EXPECT_EQ(report.units[s][u].accepted, 1u) << s << " " << u << report.units[s][u].reason;
      EXPECT_LT(report.units[s][u].residual, 0.05f);
    }
  }
  gk_calibration_status st{};
  st.struct_size = sizeof st;
  ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_LEFT, &st), GK_OK);
  EXPECT_EQ(st.kind, GK_CALIBRATION_NONE);  // the run ended with the finish

  // Poses now: latest, wait, and the callback all see them.
  gk_hand_pose p = new_pose();
  ASSERT_EQ(gk_device_wait_pose(device_, GK_SIDE_RIGHT, 0, 30'000'000'000, &p), GK_OK);
  EXPECT_EQ(p.side, GK_SIDE_RIGHT);
  gk_hand_pose q = new_pose();
  ASSERT_EQ(gk_device_wait_pose(device_, GK_SIDE_RIGHT, p.index, 30'000'000'000, &q), GK_OK);
  EXPECT_GT(q.index, p.index);
  // Both clocks order poses. t_ns strictly increases per side also on this stream, faster than
  // real time (realtime=0), where the clock mapper restarts again and again (docs/transports.md
  // "Clock mapping"); when each restart stepped t_ns back, this failed under wine.
  EXPECT_GT(q.device_time_us, p.device_time_us);
  EXPECT_GT(q.t_ns, p.t_ns);
  // Each side solves on its own thread: the left may not have solved a frame yet.
  ASSERT_EQ(gk_device_wait_pose(device_, GK_SIDE_LEFT, 0, 30'000'000'000, &p), GK_OK);
  ASSERT_EQ(gk_device_get_latest_pose(device_, GK_SIDE_LEFT, &p), GK_OK);
  // A struct_size that ends before dof_beyond_limit (0.9.0) gets the members it covers and
  // nothing past them; one that ends before a released member is refused.
  gk_hand_pose short_pose = new_pose();
  short_pose.struct_size = static_cast<uint32_t>(offsetof(gk_hand_pose, dof_beyond_limit));
  short_pose.dof_beyond_limit = 0xA5A5A5A5u;
  ASSERT_EQ(gk_device_get_latest_pose(device_, GK_SIDE_LEFT, &short_pose), GK_OK);
  EXPECT_EQ(short_pose.dof_beyond_limit, 0xA5A5A5A5u);
  EXPECT_EQ(short_pose.struct_size, offsetof(gk_hand_pose, dof_beyond_limit));
  EXPECT_GT(short_pose.index, 0u);
  short_pose.struct_size -= 4;
  EXPECT_EQ(gk_device_get_latest_pose(device_, GK_SIDE_LEFT, &short_pose),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(p.flags & GK_POSE_FLAG_ALL_VALID, GK_POSE_FLAG_ALL_VALID);
  EXPECT_EQ(p.measured_units, (1u << GK_UNITS_PER_SIDE) - 1u);
  EXPECT_EQ(p.dof_valid, (1u << GK_DOF_COUNT) - 1u);
  for (const gk_joint_pose &j : p.joints) {
    EXPECT_EQ(j.valid, 1u);
    const float n = std::hypot(std::hypot(j.orientation[0], j.orientation[1]),
                               std::hypot(j.orientation[2], j.orientation[3]));
    EXPECT_NEAR(n, 1.0f, 1e-4f);
    EXPECT_GT(j.radius_m, 0.0f);
  }
  while (c.poses.load() < 1500) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(gk_device_stop(device_), GK_OK);
  ASSERT_EQ(gk_device_set_pose_callback(device_, nullptr, nullptr), GK_OK);
  EXPECT_EQ(c.bad_order.load(), 0);

  // The truth for the same frames from a second simulator with the same URI.
  const gk::test::FingertipScore score = gk::test::score_fingertips(uri, c.tips);
  ASSERT_EQ(score.error, "");
  const int n = score.tips;
  const double rmse_mm = score.rmse_mm;
  ASSERT_GT(n, 5 * 1000);
  std::printf("fingertip position RMSE through the C API: %.2f mm over %d tips\n", rmse_mm, n);
  // Per axis, body frame. The pipeline evaluation (gk_eval_pipeline) holds the 5 mm target; this
  // checks that the engine's wiring adds nothing to it.
  EXPECT_LT(rmse_mm, 8.0);
}

TEST_F(PoseApi, ARefusedCalibrationChangesNothingAndStartsOver) {
  // The `fist` motion never holds the N-pose and the forward pose, and this wearer does not
  // follow the wizard's cues (wearer=0).
  open("sim://?realtime=0&motion=fist&side=right&wearer=0");
  ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, 0), GK_OK);
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  gk_frame f{};
  f.struct_size = sizeof f;
  ASSERT_EQ(gk_device_wait_frame(device_, GK_SIDE_RIGHT, 1000, 60'000'000'000, &f), GK_OK);
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  EXPECT_EQ(gk_calibration_finish(device_, &report), GK_ERROR_CALIBRATION_FAILED);
  EXPECT_NE(last_error().find("right"), std::string::npos) << last_error();
  EXPECT_EQ(report.ok, 0u);
  EXPECT_NE(std::string(report.message).find("right"), std::string::npos) << report.message;
  EXPECT_EQ(report.units[GK_SIDE_RIGHT][GK_SEGMENT_HAND].accepted, 0u);
  EXPECT_STRNE(report.units[GK_SIDE_RIGHT][GK_SEGMENT_HAND].reason, "");
  gk_hand_pose p = new_pose();
  EXPECT_EQ(gk_device_get_latest_pose(device_, GK_SIDE_RIGHT, &p), GK_ERROR_BAD_STATE);
  gk_calibration_status st{};
  st.struct_size = sizeof st;
  ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_RIGHT, &st), GK_OK);
  EXPECT_EQ(st.kind, GK_CALIBRATION_POSE);  // still running, from the first step
  EXPECT_EQ(st.done, 0u);
  EXPECT_EQ(gk_calibration_cancel(device_), GK_OK);
}

TEST_F(PoseApi, AMissingUnitIsLeftUncalibratedAndTheRestOfTheHandIsSolved) {
  open("sim://?realtime=0&side=right&missing=index_distal");
  ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, 0), GK_OK);
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  ASSERT_TRUE(wait_calibration_done(120.0));
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  ASSERT_EQ(gk_calibration_finish(device_, &report), GK_OK) << last_error();
  EXPECT_EQ(report.units[GK_SIDE_RIGHT][GK_SEGMENT_INDEX_DISTAL].accepted, 0u);
  EXPECT_NE(
      std::string(report.units[GK_SIDE_RIGHT][GK_SEGMENT_INDEX_DISTAL].reason).find("missing"),
      std::string::npos);
  EXPECT_EQ(report.units[GK_SIDE_RIGHT][GK_SEGMENT_INDEX_INTERMEDIATE].accepted, 1u);
  gk_hand_pose p = new_pose();
  ASSERT_EQ(gk_device_wait_pose(device_, GK_SIDE_RIGHT, 0, 30'000'000'000, &p), GK_OK);
  EXPECT_EQ(p.flags & GK_POSE_FLAG_ALL_VALID, 0u);
  EXPECT_EQ(p.measured_units & (1u << GK_SEGMENT_INDEX_DISTAL), 0u);
  EXPECT_NE(p.measured_units & (1u << GK_SEGMENT_INDEX_INTERMEDIATE), 0u);
  EXPECT_EQ(p.joints[GK_JOINT_INDEX_TIP].valid, 0u);
  EXPECT_EQ(p.joints[GK_JOINT_MIDDLE_TIP].valid, 1u);
  for (const gk_joint_pose &j : p.joints) {
    for (float v : j.position_m) EXPECT_TRUE(std::isfinite(v));
  }
}

}  // namespace

namespace {

TEST_F(PoseApi, AutoFinishAppliesOnTheStreamThreadAndReportsTheOutcome) {
  open("sim://?realtime=0&side=left&seed=5");
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  EXPECT_EQ(gk_calibration_get_report(device_, &report), GK_ERROR_NOT_FOUND);
  EXPECT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, 0x80), GK_ERROR_INVALID_ARGUMENT);
  ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH),
            GK_OK);
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (gk_calibration_get_report(device_, &report) == GK_ERROR_NOT_FOUND &&
         std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_EQ(report.ok, 1u) << report.message;
  EXPECT_EQ(report.kind, GK_CALIBRATION_POSE);
  EXPECT_EQ(report.side_present[GK_SIDE_LEFT], 1u);
  EXPECT_EQ(report.side_present[GK_SIDE_RIGHT], 0u);
  gk_calibration_status st{};
  st.struct_size = sizeof st;
  ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_LEFT, &st), GK_OK);
  EXPECT_EQ(st.kind, GK_CALIBRATION_NONE);
  gk_hand_pose p = new_pose();
  ASSERT_EQ(gk_device_wait_pose(device_, GK_SIDE_LEFT, 0, 30'000'000'000, &p), GK_OK);
  EXPECT_EQ(p.side, GK_SIDE_LEFT);
  // The left hand lies left of the body's midline (x < 0) in every pose of the default motion.
  EXPECT_LT(p.joints[GK_JOINT_MIDDLE_TIP].position_m[0], 0.0f);
}

}  // namespace

namespace {

TEST_F(PoseApi, ARefusedSensorCalibrationNamesTheUnitsAndChangesNothing) {
  // `rest` never turns the glove: the ellipsoids cannot be fitted.
  // A glove before the production line (factory=0) whose wearer ignores the cues (wearer=0).
  open("sim://?realtime=0&motion=rest&side=right&factory=0&wearer=0");
  ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_SENSORS, 0), GK_OK);
  EXPECT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, 0), GK_ERROR_BAD_STATE);
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  gk_frame f{};
  f.struct_size = sizeof f;
  ASSERT_EQ(gk_device_wait_frame(device_, GK_SIDE_RIGHT, 800, 60'000'000'000, &f), GK_OK);
  gk_calibration_status st{};
  st.struct_size = sizeof st;
  ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_RIGHT, &st), GK_OK);
  EXPECT_EQ(st.kind, GK_CALIBRATION_SENSORS);
  EXPECT_EQ(st.done, 0u);
  EXPECT_GT(st.frames, 0u);
  // Per unit in detail: samples and rest taken, but a glove that never turns covers one
  // direction of the sphere only; no finished run yet.
  gk_calibration_unit_detail d{};
  EXPECT_EQ(gk_calibration_get_unit_detail(device_, GK_SIDE_RIGHT, GK_SEGMENT_HAND, &d),
            GK_ERROR_INVALID_ARGUMENT);  // struct_size
  d.struct_size = sizeof d;
  EXPECT_EQ(gk_calibration_get_unit_detail(device_, GK_SIDE_LEFT, GK_SEGMENT_HAND, &d),
            GK_ERROR_NOT_FOUND);
  EXPECT_EQ(gk_calibration_get_unit_detail(device_, GK_SIDE_RIGHT, static_cast<gk_segment>(18), &d),
            GK_ERROR_INVALID_ARGUMENT);
  ASSERT_EQ(gk_calibration_get_unit_detail(device_, GK_SIDE_RIGHT, GK_SEGMENT_HAND, &d), GK_OK);
  EXPECT_EQ(d.kind, GK_CALIBRATION_SENSORS);
  EXPECT_EQ(d.segment, GK_SEGMENT_HAND);
  EXPECT_GT(d.samples, 700u);
  EXPECT_GT(d.rest_samples, 0u);
  EXPECT_GT(d.accel_coverage, 0.0f);
  EXPECT_LT(d.accel_coverage, 0.25f);
  EXPECT_EQ(d.done, 0u);
  EXPECT_EQ(d.result_kind, GK_CALIBRATION_NONE);
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  EXPECT_EQ(gk_calibration_finish(device_, &report), GK_ERROR_CALIBRATION_FAILED);
  ASSERT_EQ(gk_calibration_get_unit_detail(device_, GK_SIDE_RIGHT, GK_SEGMENT_HAND, &d), GK_OK);
  EXPECT_EQ(d.result_kind, GK_CALIBRATION_SENSORS);  // the refused attempt, with its reason
  EXPECT_EQ(d.accepted, 0u);
  EXPECT_STREQ(d.reason, report.units[GK_SIDE_RIGHT][GK_SEGMENT_HAND].reason);
  EXPECT_NE(last_error().find("right side"), std::string::npos) << last_error();
  EXPECT_EQ(report.ok, 0u);
  EXPECT_EQ(report.kind, GK_CALIBRATION_SENSORS);
  EXPECT_EQ(report.units[GK_SIDE_RIGHT][GK_SEGMENT_HAND].accepted, 0u);
  EXPECT_STRNE(report.units[GK_SIDE_RIGHT][GK_SEGMENT_HAND].reason, "");
  ASSERT_EQ(gk_device_wait_frame(device_, GK_SIDE_RIGHT, f.index, 30'000'000'000, &f), GK_OK);
  EXPECT_NE(f.units[GK_SEGMENT_HAND].flags & GK_UNIT_FLAG_UNCALIBRATED, 0u);  // nothing applied
  ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_RIGHT, &st), GK_OK);
  EXPECT_EQ(st.kind, GK_CALIBRATION_SENSORS);  // started over
  EXPECT_EQ(gk_calibration_cancel(device_), GK_OK);
  ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_RIGHT, &st), GK_OK);
  EXPECT_EQ(st.kind, GK_CALIBRATION_NONE);
}

/// Every frame's gyro rates by index, from the frame callback.
struct GyroLog {
  std::mutex mutex;
  std::map<std::uint64_t, std::array<std::array<float, 3>, GK_UNITS_PER_SIDE>> by_index;
  std::uint32_t flags = 0;
};

void log_gyro(gk_device *, const gk_frame *frame, void *payload) {
  auto &log = *static_cast<GyroLog *>(payload);
  std::lock_guard lock(log.mutex);
  auto &rates = log.by_index[frame->index];
  for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    for (int a = 0; a < 3; ++a) rates[u][a] = frame->units[u].gyro_rad_s[a];
  }
  log.flags = frame->units[GK_SEGMENT_HAND].flags;
}

TEST_F(PoseApi, AGyroBiasRunOnAStillGloveIsAppliedWithoutClaimingAFullCalibration) {
  // The `calibration` motion starts with about 4 s held still (the N-pose) and holds the forward
  // pose at 6.5-9 s. Paced in real time (10 s), so that the finish lands in the first hold
  // however loaded the machine is.
  // The script's own still holds, on a glove before the production line (factory=0: nominal
  // gyro biases); the wearer keeps to the script (wearer=0) so that the truth below is its.
  const std::string uri = "sim://?motion=calibration&side=left&factory=0&wearer=0";
  open(uri);
  GyroLog log;
  const CallbackReset reset{device_};
  ASSERT_EQ(gk_device_set_frame_callback(device_, log_gyro, &log), GK_OK);
  ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_GYRO_BIAS, 0), GK_OK);
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  gk_calibration_status st{};
  st.struct_size = sizeof st;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  do {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_LEFT, &st), GK_OK);
  } while (st.done == 0 && std::chrono::steady_clock::now() < until);
  ASSERT_EQ(st.done, 1u);
  EXPECT_EQ(st.kind, GK_CALIBRATION_GYRO_BIAS);
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  ASSERT_EQ(gk_calibration_finish(device_, &report), GK_OK) << last_error();
  EXPECT_EQ(report.units[GK_SIDE_LEFT][GK_SEGMENT_FOREARM].accepted, 1u);
  gk_calibration_unit_detail d{};
  d.struct_size = sizeof d;
  ASSERT_EQ(gk_calibration_get_unit_detail(device_, GK_SIDE_LEFT, GK_SEGMENT_FOREARM, &d), GK_OK);
  EXPECT_EQ(d.kind, GK_CALIBRATION_NONE);  // the run is over
  EXPECT_EQ(d.result_kind, GK_CALIBRATION_GYRO_BIAS);
  EXPECT_EQ(d.accepted, 1u);
  EXPECT_FLOAT_EQ(d.gyro_bias_std_rad_s, report.units[GK_SIDE_LEFT][GK_SEGMENT_FOREARM].residual);
  EXPECT_GT(std::abs(d.gyro_bias_rad_s[0]) + std::abs(d.gyro_bias_rad_s[1]) +
                std::abs(d.gyro_bias_rad_s[2]),
            0.0f);  // the simulator's gyros have a bias
  ASSERT_EQ(gk_calibration_get_report(device_, &report), GK_OK);
  EXPECT_EQ(report.kind, GK_CALIBRATION_GYRO_BIAS);
  gk_frame f{};
  f.struct_size = sizeof f;
  ASSERT_EQ(gk_device_wait_frame(device_, GK_SIDE_LEFT, 0, 30'000'000'000, &f), GK_OK);
  const std::uint64_t applied_by = f.index + 1;
  ASSERT_EQ(gk_device_wait_frame(device_, GK_SIDE_LEFT, 950, 60'000'000'000, &f), GK_OK);
  ASSERT_EQ(gk_device_stop(device_), GK_OK);
  ASSERT_EQ(gk_device_set_frame_callback(device_, nullptr, nullptr), GK_OK);
  // ...but the accelerometers and magnetometers still have nominal scales.
  EXPECT_NE(log.flags & GK_UNIT_FLAG_UNCALIBRATED, 0u);

  // Mean gyro error against the simulator's error-free rates, before and after the finish.
  gk_sim *sim = nullptr;
  ASSERT_EQ(gk_sim_open(&sim, uri.c_str()), GK_OK);
  std::vector<std::uint8_t> buffer(4096);
  auto truth = std::make_unique<gk_sim_truth>();
  std::uint32_t len = 0;
  ASSERT_EQ(gk_sim_hello(sim, GK_SIDE_LEFT, buffer.data(), 4096, &len), GK_OK);
  std::array<std::array<double, 3>, GK_UNITS_PER_SIDE> before{}, after{};
  int n_before = 0, n_after = 0;
  for (std::uint64_t index = 1; index <= 950; ++index) {
    truth->struct_size = sizeof(gk_sim_truth);
    ASSERT_EQ(gk_sim_next_frame(sim, GK_SIDE_LEFT, buffer.data(), 4096, &len, truth.get()), GK_OK);
    const auto it = log.by_index.find(index);
    if (it == log.by_index.end()) continue;
    const bool is_after = index > applied_by;
    if (!is_after && index > 100) continue;
    // Only where the glove is still: moving, the gyros' scale errors (not calibrated by this run)
    // add to the error.
    bool still = true;
    for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      const float *w = truth->units[u].sample.gyro_rad_s;
      still = still && std::hypot(std::hypot(w[0], w[1]), w[2]) < 0.002f;
    }
    if (!still) continue;
    auto &sum = is_after ? after : before;
    for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      for (int a = 0; a < 3; ++a) {
        sum[u][a] += it->second[u][a] - truth->units[u].sample.gyro_rad_s[a];
      }
    }
    ++(is_after ? n_after : n_before);
  }
  ASSERT_EQ(gk_sim_close(sim), GK_OK);
  ASSERT_GT(n_before, 50);
  ASSERT_GT(n_after, 50);
  for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    const double b = std::hypot(std::hypot(before[u][0], before[u][1]), before[u][2]) / n_before;
    const double e = std::hypot(std::hypot(after[u][0], after[u][1]), after[u][2]) / n_after;
    // Issue 4: gyro bias within 0.05 deg/s after 2 s at rest (+ the bias walk since).
    EXPECT_LT(e, 0.1 * 3.14159265358979 / 180.0) << gk_segment_name(static_cast<gk_segment>(u));
    EXPECT_GT(b, 5.0 * e) << gk_segment_name(static_cast<gk_segment>(u));
  }
}

}  // namespace

namespace {

/// Opens @p uri, runs an auto-finishing pose calibration over its frames and returns the report
/// (report.ok 0 and the status reason in report.message when no attempt finished).
gk_calibration_report auto_pose_calibration(const std::string &uri) {
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  gk_device *d = nullptr;
  if (gk_device_open(&d, uri.c_str()) != GK_OK) {
    std::snprintf(report.message, sizeof report.message, "open: %s", gk_last_error_message());
    return report;
  }
  gk_calibration_start(d, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH);
  gk_device_start(d);
  gk_frame f{};
  f.struct_size = sizeof f;
  std::uint64_t after = 0;
  while (gk_calibration_get_report(d, &report) == GK_ERROR_NOT_FOUND &&
         gk_device_wait_frame(d, GK_SIDE_RIGHT, after, 10'000'000'000LL, &f) == GK_OK) {
    after = f.index;
  }
  if (gk_calibration_get_report(d, &report) != GK_OK) {
    gk_calibration_status st{};
    st.struct_size = sizeof st;
    gk_calibration_get_status(d, GK_SIDE_RIGHT, &st);
    std::snprintf(report.message, sizeof report.message, "no attempt finished; status: %s",
                  st.reason);
  }
  gk_device_close(d);
  return report;
}

/// Every reason text a frame callback saw (the stream thread, after the frame's calibration).
struct ReasonLog {
  gk_side side = GK_SIDE_RIGHT;
  std::mutex mutex;
  std::vector<std::string> reasons;
};

void log_reason(gk_device *device, const gk_frame *frame, void *payload) {
  auto &log = *static_cast<ReasonLog *>(payload);
  if (frame->side != log.side) return;
  gk_calibration_status st{};
  st.struct_size = sizeof st;
  if (gk_calibration_get_status(device, frame->side, &st) != GK_OK) return;
  std::lock_guard lock(log.mutex);
  log.reasons.emplace_back(st.reason);
}

/// Runs a calibration of @p kind (flags 0) on the open @p device to the end of its stream,
/// @p log taking every right-side frame's status reason; the frame callback is cleared after.
/// Call through ASSERT_NO_FATAL_FAILURE.
void run_logging_reasons(gk_device *device, gk_calibration_kind kind, ReasonLog &log) {
  const CallbackReset reset{device};
  ASSERT_EQ(gk_device_set_frame_callback(device, log_reason, &log), GK_OK);
  ASSERT_EQ(gk_calibration_start(device, kind, 0), GK_OK);
  ASSERT_EQ(gk_device_start(device), GK_OK);
  gk_frame f{};
  f.struct_size = sizeof f;
  std::uint64_t after = 0;
  while (gk_device_wait_frame(device, GK_SIDE_RIGHT, after, 10'000'000'000LL, &f) == GK_OK) {
    after = f.index;
  }
  ASSERT_EQ(gk_device_set_frame_callback(device, nullptr, nullptr), GK_OK);
}

/// Whether @p text names one of the 18 segments.
bool names_a_segment(const std::string &text) {
  for (int s = 0; s < GK_UNITS_PER_SIDE; ++s) {
    if (text.find(gk_segment_name(static_cast<gk_segment>(s))) != std::string::npos) return true;
  }
  return false;
}

}  // namespace

TEST_F(PoseApi, AFactoryFreshGloveFindsBothPosesAtItsGyroOffsets) {
  // Issue 19: default sensor errors, nothing stored (nominal scales), no sensor calibration run:
  // the engine's online gyro bias makes the default motion's N-pose and forward-pose holds
  // visible, at the simulator's default offsets (+-3 deg/s per axis) and at the MPU9250's full
  // +-5 deg/s, for several seeds. Before it, no hold was ever found ("0 %, still 0.0 s").
  for (const char *offset : {"", "&gyro_offset=5"}) {
    for (int seed : {1, 2, 3}) {
      const std::string uri = "sim://?realtime=0&frames=1500&seed=" + std::to_string(seed) + offset;
      const gk_calibration_report report = auto_pose_calibration(uri);
      EXPECT_EQ(report.ok, 1u) << uri << ": " << report.message;
    }
  }
}

TEST_F(PoseApi, TheStatusSaysWhichUnitMovesAndHowFast) {
  // The `fist` motion barely holds still, on a glove at +-5 deg/s offsets: while the run waits,
  // gk_calibration_get_status names a unit that moves, its rate and the threshold; the finish
  // then says why no N-pose was found.
  open("sim://?realtime=0&motion=fist&side=right&gyro_offset=5&frames=600&wearer=0");
  ReasonLog log;
  ASSERT_NO_FATAL_FAILURE(run_logging_reasons(device_, GK_CALIBRATION_POSE, log));
  int moving = 0;
  std::string example;
  {
    std::lock_guard lock(log.mutex);
    ASSERT_GT(log.reasons.size(), 500u);
    for (const std::string &r : log.reasons) {
      EXPECT_FALSE(r.empty());
      if (r.rfind("right ", 0) == 0 && r.find(": moving ") != std::string::npos &&
          r.find(" deg/s") != std::string::npos &&
          r.find("still below 3.0 deg/s") != std::string::npos && names_a_segment(r)) {
        ++moving;
        example = r;
      }
    }
  }
  std::printf("a reason while the fist moves: %s\n", example.c_str());
  EXPECT_GT(moving, 100) << "no reason named a moving unit";
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  EXPECT_EQ(gk_calibration_finish(device_, &report), GK_ERROR_CALIBRATION_FAILED);
  const std::string message = report.message;
  // The fist's opening rest may pass for an N-pose: then no forward pose follows it.
  EXPECT_TRUE(message.find("right side: no N-pose found") != std::string::npos ||
              message.find("right side: a hold was found") != std::string::npos)
      << message;
  EXPECT_TRUE(names_a_segment(message)) << message;
  EXPECT_NE(message.find("deg"), std::string::npos) << message;

  ASSERT_EQ(gk_device_stop(device_), GK_OK);
}

TEST_F(PoseApi, AGyroBiasRunOnAMovingGloveSaysWhichUnitIsNotStill) {
  open("sim://?realtime=0&motion=fist&side=right&frames=300&wearer=0");
  ReasonLog log;
  ASSERT_NO_FATAL_FAILURE(run_logging_reasons(device_, GK_CALIBRATION_GYRO_BIAS, log));
  int named = 0;
  std::string example;
  {
    std::lock_guard lock(log.mutex);
    for (const std::string &r : log.reasons) {
      if (r.rfind("right ", 0) == 0 && names_a_segment(r) &&
          r.find("keep the hands still") != std::string::npos) {
        ++named;
        example = r;
      }
    }
  }
  std::printf("a gyro-bias reason on the moving fist: %s\n", example.c_str());
  EXPECT_GT(named, 100);
  EXPECT_EQ(gk_calibration_cancel(device_), GK_OK);
}

TEST_F(PoseApi, AStatusStructOfTheFirstReleasedSizeGetsEverythingButTheReason) {
  // docs/api-stability.md rule 5: a caller built before gk_calibration_status::reason (0.8.0)
  // passes the smaller struct_size; only those bytes are written.
  open("sim://?realtime=0&side=right&frames=200");
  ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, 0), GK_OK);
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  gk_frame f{};
  f.struct_size = sizeof f;
  ASSERT_EQ(gk_device_wait_frame(device_, GK_SIDE_RIGHT, 100, 10'000'000'000LL, &f), GK_OK);
  constexpr std::size_t kOld = offsetof(gk_calibration_status, reason);
  std::vector<unsigned char> bytes(sizeof(gk_calibration_status), 0xAB);
  gk_calibration_status old{};
  old.struct_size = static_cast<std::uint32_t>(kOld);
  std::memcpy(bytes.data(), &old, sizeof old.struct_size);
  auto *status = reinterpret_cast<gk_calibration_status *>(bytes.data());
  ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_RIGHT, status), GK_OK) << last_error();
  EXPECT_EQ(status->kind, GK_CALIBRATION_POSE);
  EXPECT_GT(status->frames, 0u);
  for (std::size_t i = kOld; i < bytes.size(); ++i) ASSERT_EQ(bytes[i], 0xAB) << i;
  status->struct_size = static_cast<std::uint32_t>(kOld - 1);
  EXPECT_EQ(gk_calibration_get_status(device_, GK_SIDE_RIGHT, status), GK_ERROR_INVALID_ARGUMENT);
  gk_calibration_status full{};
  full.struct_size = sizeof full;
  ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_RIGHT, &full), GK_OK);
  EXPECT_NE(std::string(full.reason), "");
}
