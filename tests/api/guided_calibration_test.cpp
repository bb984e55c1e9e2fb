// The guided calibration through the C API, end to end on the simulated glove with its default
// sensor errors, the way a user goes through it: the `wizard` motion script follows the steps
// (rotate through all orientations, keep still, N-pose, forward pose), paced in real time as a
// glove is. The sensor errors are removed by what the engine's own calibration found, never by the
// simulator's truth; poses are then scored against that truth (a second simulator from the same
// URI gives the same frames). About 75 s of wall time: label eval, not unit.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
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
  std::uint32_t uncalibrated_flags = 0;
};

void on_pose(gk_device *, const gk_hand_pose *pose, void *payload) {
  auto &t = *static_cast<Tips *>(payload);
  std::lock_guard lock(t.mutex);
  gk::test::keep_fingertips(*pose, t.by_index[pose->side]);
}

void on_frame(gk_device *, const gk_frame *frame, void *payload) {
  auto &t = *static_cast<Tips *>(payload);
  std::lock_guard lock(t.mutex);
  for (const gk_unit_sample &u : frame->units) t.uncalibrated_flags |= u.flags;
}

/// Waits until the right side's device clock passes @p t_s (seconds since its first frame).
void wait_device_time(gk_device *d, double t_s, std::int64_t t0_us) {
  gk_frame f{};
  f.struct_size = sizeof f;
  std::uint64_t after = 0;
  do {
    ASSERT_EQ(gk_device_wait_frame(d, GK_SIDE_RIGHT, after, 5'000'000'000, &f), GK_OK);
    after = f.index;
  } while (static_cast<double>(f.device_time_us - t0_us) * 1e-6 < t_s);
}

bool all_done(gk_device *d) {
  for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    gk_calibration_status st{};
    st.struct_size = sizeof st;
    if (gk_calibration_get_status(d, side, &st) != GK_OK || st.done == 0) return false;
  }
  return true;
}

TEST(GuidedCalibration, SensorsThenGyroBiasThenPoseRemoveTheSensorErrors) {
  ASSERT_EQ(gk_init(nullptr), GK_OK);
  const std::string uri = "sim://?motion=wizard&seed=1";
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, uri.c_str()), GK_OK);
  Tips tips;
  // On an early exit (a failed ASSERT) the device is closed before `tips` goes away.
  struct Close {
    gk_device *device;
    ~Close() {
      if (device != nullptr) gk_device_close(device);
    }
  } close_on_exit{d};
  ASSERT_EQ(gk_device_set_pose_callback(d, on_pose, &tips), GK_OK);

  // Step 1: sensors, from the first frame to the end of the sweep (56.5 s in the script).
  ASSERT_EQ(gk_calibration_start(d, GK_CALIBRATION_SENSORS, GK_CALIBRATION_FLAG_AUTO_FINISH),
            GK_ERROR_INVALID_ARGUMENT);  // automatic finish is for the pose only
  ASSERT_EQ(gk_calibration_start(d, GK_CALIBRATION_SENSORS, 0), GK_OK);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  gk_frame first{};
  first.struct_size = sizeof first;
  ASSERT_EQ(gk_device_wait_frame(d, GK_SIDE_RIGHT, 0, 5'000'000'000, &first), GK_OK);
  const std::int64_t t0_us =
      first.device_time_us - static_cast<std::int64_t>((first.index - 1) * 10'000);
  EXPECT_NE(first.units[GK_SEGMENT_HAND].flags & GK_UNIT_FLAG_UNCALIBRATED, 0u);
  wait_device_time(d, 56.6, t0_us);
  EXPECT_TRUE(all_done(d)) << "every unit has enough coverage after the sweep";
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
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!all_done(d) && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(gk_calibration_finish(d, &report), GK_OK) << gk_last_error_message();
  EXPECT_EQ(report.kind, GK_CALIBRATION_GYRO_BIAS);

  // Step 3: the pose (N-pose at 62 s, forward pose at 66.5 s), finishing by itself.
  ASSERT_EQ(gk_calibration_start(d, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH), GK_OK);
  wait_device_time(d, 70.0, t0_us);
  const auto until_pose = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while ((gk_calibration_get_report(d, &report) != GK_OK || report.kind != GK_CALIBRATION_POSE) &&
         std::chrono::steady_clock::now() < until_pose) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (report.kind != GK_CALIBRATION_POSE) {
    for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
      gk_calibration_status st{};
      st.struct_size = sizeof st;
      gk_calibration_get_status(d, side, &st);
      ADD_FAILURE() << "side " << side << ": kind " << st.kind << " step " << st.step << " still "
                    << st.still_s << " s, " << st.frames << " frames";
    }
    report.struct_size = sizeof report;
    gk_calibration_finish(d, &report);
    FAIL() << report.message;
  }
  ASSERT_EQ(report.ok, 1u) << report.message;
  {
    std::lock_guard lock(tips.mutex);
    tips.uncalibrated_flags = 0;
  }
  ASSERT_EQ(gk_device_set_frame_callback(d, on_frame, &tips), GK_OK);
  wait_device_time(d, 76.0, t0_us);  // 6 s of the default motion after the calibration
  ASSERT_EQ(gk_device_stop(d), GK_OK);
  ASSERT_EQ(gk_device_set_pose_callback(d, nullptr, nullptr), GK_OK);
  ASSERT_EQ(gk_device_set_frame_callback(d, nullptr, nullptr), GK_OK);
  EXPECT_EQ(tips.uncalibrated_flags & GK_UNIT_FLAG_UNCALIBRATED, 0u);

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
  // Measured 6.4-8.9 mm (the steps' timing follows the wall clock, so runs differ a little); the
  // offline evaluation of the same chain over 60 s gives 3.85 mm (gk_eval_pipeline). The bound
  // catches a calibration that was not applied (nominal scales: the holds are never found).
  EXPECT_LT(rmse_mm, 12.0);
}

}  // namespace
