// SPDX-License-Identifier: Apache-2.0
// UnitFilters on its own (device/unit_filters.hpp), fed SI samples without a link or a thread:
// the step from device times, the bridge over lost frames and the restart after a long gap, the
// orientation of a still unit, and an unknown gyro offset learnt at the first hold.
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "device/unit_filters.hpp"

namespace gk::device {
namespace {

constexpr std::int64_t kPeriodUs = 10'000;  // 100 Hz

// A level, still unit facing north: gravity up, the ENU field (0, 20, -40) uT.
calibration::UnitSample still_level(const Eigen::Vector3d &gyro_offset_rad_s = {0, 0, 0}) {
  calibration::UnitSample si;
  si.accel_m_s2 = Eigen::Vector3d(0.0, 0.0, 9.81);
  si.gyro_rad_s = gyro_offset_rad_s;
  si.mag_uT = Eigen::Vector3d(0.0, 20.0, -40.0);
  return si;
}

// Steps every unit through @p frames frames from @p t_us on; returns the time after them.
std::int64_t run(UnitFilters &filters, std::int64_t t_us, int frames,
                 const calibration::UnitSample &si, FrameUnit &last) {
  for (int i = 0; i < frames; ++i) {
    const float dt_s = filters.step(t_us);
    std::array<FrameUnit, GK_UNITS_PER_SIDE> out{};
    for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) filters.stage(u, si, out[u]);
    filters.fuse(dt_s);
    last = out[0];
    t_us += kPeriodUs;
  }
  return t_us;
}

TEST(UnitFilters, StepsFollowTheDeviceClockFromARestart) {
  UnitFilters filters;
  EXPECT_EQ(filters.last_device_time_us(), -1);
  EXPECT_EQ(filters.step(1'000'000), 0.0f);
  EXPECT_FLOAT_EQ(filters.step(1'010'000), 0.01f);
  EXPECT_EQ(filters.last_device_time_us(), 1'010'000);
  filters.restart();
  EXPECT_EQ(filters.last_device_time_us(), -1);
  EXPECT_EQ(filters.step(5'000'000), 0.0f);
}

TEST(UnitFilters, AStillUnitIsLevelAndValid) {
  UnitFilters filters;
  filters.restart_gyro_bias(100, {});
  FrameUnit out;
  run(filters, 0, 200, still_level(), out);
  EXPECT_TRUE(out.flags & GK_UNIT_FLAG_ORIENTATION_VALID);
  EXPECT_NEAR(std::abs(out.q_world_from_imu.w()), 1.0, 1e-3);
}

TEST(UnitFilters, AShortGapWidensTheAttitudeVarianceALongOneRestarts) {
  UnitFilters filters;
  filters.restart_gyro_bias(100, {});
  FrameUnit out;
  std::int64_t t_us = run(filters, 0, 200, still_level(), out);
  const float p_before = filters.filter_state(0).P(0, 0);
  // 150 ms lost: sigma = 0.15 s x 3 rad/s = 0.45 rad on each attitude axis.
  const float dt_s = filters.step(t_us - kPeriodUs + 150'000);
  EXPECT_FLOAT_EQ(dt_s, 0.15f);
  EXPECT_TRUE(filters.filter_state(0).initialized);
  EXPECT_NEAR(filters.filter_state(0).P(0, 0), p_before + 0.45f * 0.45f, 1e-6f);
  // 300 ms lost: the orientation is unknown, the filters start again from the next sample.
  t_us = filters.last_device_time_us() + 300'000;
  filters.step(t_us);
  EXPECT_FALSE(filters.filter_state(0).initialized);
}

TEST(UnitFilters, LearnsAnUnknownGyroOffsetAtTheFirstHold) {
  const Eigen::Vector3d offset_rad_s(0.03, -0.02, 0.04);  // 1.7, -1.1, 2.3 deg/s
  UnitFilters filters;
  filters.restart_gyro_bias(100, {});  // no unit trusts its bias
  FrameUnit out;
  run(filters, 0, 1000, still_level(offset_rad_s), out);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(out.gyro_rad_s[a], 0.0, 2e-3) << a;
  EXPECT_TRUE(out.flags & GK_UNIT_FLAG_AT_REST);
}

}  // namespace
}  // namespace gk::device
