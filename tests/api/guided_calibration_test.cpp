// SPDX-License-Identifier: Apache-2.0
// The guided calibration through the C API, end to end on the simulated glove with its default
// sensor errors, the way a user goes through it: the `wizard` motion script follows the steps
// (rotate through all orientations, keep still, N-pose, forward pose). The sensor errors are
// removed by what the engine's own calibration found, never by the simulator's truth; poses are
// then scored against that truth (a second simulator from the same URI gives the same frames).
//
// The steps change at fixed times of the script, on the gloves' own clocks: a frame callback
// holds both stream threads at each step boundary while the test finishes one step and starts the
// next, so the outcome depends on neither the machine's load nor the stream's pace. The stream
// runs faster than real time (realtime=0, both gloves in lockstep): the 76 s script takes a few
// seconds. Label eval, not unit: it prints the accuracy figure.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "support/fingertip_truth.hpp"

namespace {

struct Tips {
  std::mutex mutex;
  gk::test::FingertipsByIndex by_index[2];
};

void on_pose(gk_device *, const gk_hand_pose *pose, void *payload) {
  auto &t = *static_cast<Tips *>(payload);
  std::lock_guard lock(t.mutex);
  gk::test::keep_fingertips(*pose, t.by_index[pose->side]);
}

/// Holds the gloves' stream threads when both gloves' clocks (time since each one's first frame)
/// have reached the boundary, until the test moves the boundary on. The callbacks of both sides
/// run under one lock of the device, so holding one callback holds both streams: the side that
/// reaches the boundary first goes on (in lockstep, by a frame or so) and the second one holds.
struct StepGate {
  std::mutex mutex;
  std::condition_variable cv;
  double boundary_s = 0.0;
  bool open = false;  ///< past the last boundary, or the test is ending: no more holding
  std::int64_t first_us[2] = {-1, -1};
  bool reached[2] = {false, false};
  bool held = false;
  std::uint32_t flags_after_calibration = 0;  ///< OR of the unit flags after the last step
  bool record_flags = false;
};

void on_frame(gk_device *, const gk_frame *frame, void *payload) {
  auto &g = *static_cast<StepGate *>(payload);
  std::unique_lock lock(g.mutex);
  const int s = frame->side;
  if (g.first_us[s] < 0) g.first_us[s] = frame->device_time_us;
  if (g.record_flags) {
    for (const gk_unit_sample &u : frame->units) g.flags_after_calibration |= u.flags;
  }
  const double t_s = static_cast<double>(frame->device_time_us - g.first_us[s]) * 1e-6;
  if (g.open || t_s < g.boundary_s) return;
  g.reached[s] = true;
  if (!(g.reached[0] && g.reached[1])) return;
  g.held = true;
  g.cv.notify_all();
  const double boundary = g.boundary_s;
  g.cv.wait(lock, [&] { return g.open || g.boundary_s != boundary; });
}

/// Waits until the gloves are held at the boundary.
::testing::AssertionResult wait_held(StepGate &g) {
  std::unique_lock lock(g.mutex);
  if (!g.cv.wait_for(lock, std::chrono::seconds(60), [&] { return g.held; })) {
    return ::testing::AssertionFailure() << "the gloves did not reach " << g.boundary_s << " s";
  }
  return ::testing::AssertionSuccess();
}

/// Lets the gloves run on to @p boundary_s.
void run_to(StepGate &g, double boundary_s) {
  std::lock_guard lock(g.mutex);
  g.boundary_s = boundary_s;
  g.held = false;
  g.reached[0] = g.reached[1] = false;
  g.cv.notify_all();
}

TEST(GuidedCalibration, SensorsThenGyroBiasThenPoseRemoveTheSensorErrors) {
  ASSERT_EQ(gk_init(nullptr), GK_OK);
  const std::string uri = "sim://?motion=wizard&seed=1&realtime=0";
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, uri.c_str()), GK_OK);
  Tips tips;
  StepGate gate;
  // On an early exit (a failed ASSERT) the gate opens and the device is closed before `tips`
  // and `gate` go away.
  struct Close {
    gk_device *device;
    StepGate &gate;
    ~Close() {
      {
        std::lock_guard lock(gate.mutex);
        gate.open = true;
      }
      gate.cv.notify_all();
      if (device != nullptr) gk_device_close(device);
    }
  } close_on_exit{d, gate};
  ASSERT_EQ(gk_device_set_pose_callback(d, on_pose, &tips), GK_OK);
  ASSERT_EQ(gk_device_set_frame_callback(d, on_frame, &gate), GK_OK);

  // Step 1: sensors, from the first frame to the end of the sweep (56.5 s in the script).
  ASSERT_EQ(gk_calibration_start(d, GK_CALIBRATION_SENSORS, GK_CALIBRATION_FLAG_AUTO_FINISH),
            GK_ERROR_INVALID_ARGUMENT);  // automatic finish is for the pose only
  ASSERT_EQ(gk_calibration_start(d, GK_CALIBRATION_SENSORS, 0), GK_OK);
  run_to(gate, 56.6);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  ASSERT_TRUE(wait_held(gate));
  for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    gk_calibration_status st{};
    st.struct_size = sizeof st;
    ASSERT_EQ(gk_calibration_get_status(d, side, &st), GK_OK);
    EXPECT_EQ(st.done, 1u) << "side " << side << ": every unit has enough coverage after the sweep";
  }
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  ASSERT_EQ(gk_calibration_finish(d, &report), GK_OK) << gk_last_error_message();
  EXPECT_EQ(report.kind, GK_CALIBRATION_SENSORS);
  for (int s = 0; s < 2; ++s) {
    for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      EXPECT_EQ(report.units[s][u].accepted, 1u) << report.units[s][u].reason;
      EXPECT_LT(report.units[s][u].residual, 0.01f);
    }
  }

  // Step 2: keep still (56.5-60.5 s).
  ASSERT_EQ(gk_calibration_start(d, GK_CALIBRATION_GYRO_BIAS, 0), GK_OK);
  run_to(gate, 60.4);
  ASSERT_TRUE(wait_held(gate));
  ASSERT_EQ(gk_calibration_finish(d, &report), GK_OK) << gk_last_error_message();
  EXPECT_EQ(report.kind, GK_CALIBRATION_GYRO_BIAS);
  EXPECT_EQ(report.ok, 1u) << report.message;

  // Step 3: the pose (N-pose at 62 s, forward pose at 66.5 s), finishing by itself.
  ASSERT_EQ(gk_calibration_start(d, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH), GK_OK);
  run_to(gate, 70.0);
  ASSERT_TRUE(wait_held(gate));
  ASSERT_EQ(gk_calibration_get_report(d, &report), GK_OK) << gk_last_error_message();
  if (report.kind != GK_CALIBRATION_POSE) {
    for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
      gk_calibration_status st{};
      st.struct_size = sizeof st;
      gk_calibration_get_status(d, side, &st);
      ADD_FAILURE() << "side " << side << ": kind " << st.kind << " step " << st.step << " still "
                    << st.still_s << " s, " << st.frames << " frames";
    }
    gk_calibration_finish(d, &report);
    FAIL() << report.message;
  }
  ASSERT_EQ(report.ok, 1u) << report.message;

  // 6 s of the default motion after the calibration.
  {
    std::lock_guard lock(gate.mutex);
    gate.record_flags = true;
  }
  run_to(gate, 76.0);
  ASSERT_TRUE(wait_held(gate));
  {
    std::lock_guard lock(gate.mutex);
    gate.open = true;
  }
  gate.cv.notify_all();
  ASSERT_EQ(gk_device_stop(d), GK_OK);
  ASSERT_EQ(gk_device_set_pose_callback(d, nullptr, nullptr), GK_OK);
  ASSERT_EQ(gk_device_set_frame_callback(d, nullptr, nullptr), GK_OK);
  EXPECT_EQ(gate.flags_after_calibration & GK_UNIT_FLAG_UNCALIBRATED, 0u);

  const gk::test::FingertipScore score = gk::test::score_fingertips(uri, tips.by_index);
  ASSERT_EQ(score.error, "");
  const int n = score.tips;
  const double rmse_mm = score.rmse_mm;
  close_on_exit.device = nullptr;
  ASSERT_EQ(gk_device_close(d), GK_OK);
  ASSERT_EQ(gk_shutdown(), GK_OK);
  ASSERT_GT(n, 5 * 2 * 400);
  std::printf(
      "guided calibration through the C API, default sensor errors: fingertip RMSE "
      "%.2f mm over %d tips\n",
      rmse_mm, n);
  // The offline evaluation of the same chain over 60 s gives 3.85 mm (gk_eval_pipeline). The
  // bound catches a calibration that was not applied (nominal scales: the holds are never found).
  EXPECT_LT(rmse_mm, 12.0);
}

}  // namespace
