// SPDX-License-Identifier: Apache-2.0
// The engine's one configuration (device/engine_config.hpp) reaches the filters it runs: a feed://
// device opened with the magnetometer switched off in its QEKF parameters keeps the heading it
// started with, the default one takes the heading the field gives.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "device/device.hpp"

namespace gk::device {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The heading (yaw about the vertical, ENU) of q_world_from_imu (w, x, y, z) [rad].
double yaw_of(const Eigen::Quaterniond &q) {
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  return std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
}

// Pushes one second of a level, still hand turned 90 deg to the west of north (IMU frame: the
// ENU field (0, 20, -40) uT seen rotated by -90 deg about up) and returns the last frame.
Frame still_hand_facing_west(Device &device) {
  device.start();
  std::vector<FrameUnit> units(GK_UNITS_PER_SIDE);
  for (FrameUnit &u : units) {
    u.accel_m_s2 = Eigen::Vector3d(0.0, 0.0, 9.81);
    u.mag_uT = Eigen::Vector3d(20.0, 0.0, -40.0);
  }
  for (int i = 0; i < 100; ++i) device.push_samples(GK_SIDE_LEFT, 10'000 * (i + 1), units);
  Frame frame;
  EXPECT_TRUE(device.link(GK_SIDE_LEFT)->latest(frame).ok());
  device.stop();
  return frame;
}

TEST(EngineConfig, TheDefaultFilterTakesItsHeadingFromTheField) {
  auto device = Device::open("feed://?side=left&rate=100");
  const Frame frame = still_hand_facing_west(*device);
  const FrameUnit &hand = frame.units[GK_SEGMENT_HAND];
  ASSERT_TRUE(hand.flags & GK_UNIT_FLAG_ORIENTATION_VALID);
  EXPECT_NEAR(yaw_of(hand.q_world_from_imu), kPi / 2, 0.02);
}

TEST(EngineConfig, ItsQekfParametersReachEveryFilter) {
  EngineConfig config;
  config.qekf.use_magnetometer = false;
  auto device = Device::open("feed://?side=left&rate=100", config);
  const Frame frame = still_hand_facing_west(*device);
  for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
    const FrameUnit &u = frame.units[seg];
    ASSERT_TRUE(u.flags & GK_UNIT_FLAG_ORIENTATION_VALID) << seg;
    EXPECT_NEAR(yaw_of(u.q_world_from_imu), 0.0, 0.02) << "segment " << seg;
  }
}

}  // namespace
}  // namespace gk::device
