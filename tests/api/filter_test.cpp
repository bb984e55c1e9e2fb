// SPDX-License-Identifier: Apache-2.0
// The offline orientation filter through the C API: argument checks and behaviour on bad samples.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

namespace {

TEST(OrientationFilter, RejectsBadOptionsWithAMessage) {
  gk_orientation_filter *f = nullptr;
  EXPECT_EQ(gk_orientation_filter_create(nullptr, nullptr), GK_ERROR_INVALID_ARGUMENT);
  gk_filter_options o = GK_FILTER_OPTIONS_INIT;
  o.use_magnetometer = 2;
  EXPECT_EQ(gk_orientation_filter_create(&f, &o), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(gk_last_error_message()).find("use_magnetometer"), std::string::npos);
  o = GK_FILTER_OPTIONS_INIT;
  o.mag_delay_s = -1.0f;
  EXPECT_EQ(gk_orientation_filter_create(&f, &o), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(gk_last_error_message()).find("mag_delay_s"), std::string::npos);
  o = GK_FILTER_OPTIONS_INIT;
  o.struct_size = 4;
  EXPECT_EQ(gk_orientation_filter_create(&f, &o), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(f, nullptr);
}

TEST(OrientationFilter, LevelsFromRestAndSurvivesNaN) {
  gk_orientation_filter *f = nullptr;
  ASSERT_EQ(gk_orientation_filter_create(&f, nullptr), GK_OK);
  const double gyro[3] = {0, 0, 0};
  const double accel[3] = {0, 0, 9.81};
  const double mag[3] = {0, 20, -40};  // north and down: the IMU is level, facing north
  double q[4] = {};
  uint32_t flags = 0;
  for (int i = 0; i < 200; ++i) {
    ASSERT_EQ(gk_orientation_filter_update(f, q, &flags, gyro, accel, mag, 0.01), GK_OK);
  }
  EXPECT_TRUE(flags & GK_FILTER_FLAG_VALID);
  EXPECT_TRUE(flags & GK_FILTER_FLAG_HEADING_VALID);
  EXPECT_NEAR(std::abs(q[0]), 1.0, 1e-3);  // identity: IMU axes = East, North, Up
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double bad[3] = {nan, 0, 0};
  ASSERT_EQ(gk_orientation_filter_update(f, q, &flags, bad, accel, mag, 0.01), GK_OK);
  EXPECT_TRUE(flags & GK_FILTER_FLAG_BAD_INPUT);
  EXPECT_TRUE(std::isfinite(q[0]) && std::isfinite(q[1]) && std::isfinite(q[2]) &&
              std::isfinite(q[3]));
  ASSERT_EQ(gk_orientation_filter_update(f, q, &flags, gyro, accel, mag, -0.01), GK_OK);
  EXPECT_TRUE(flags & GK_FILTER_FLAG_BAD_INPUT);
  ASSERT_EQ(gk_orientation_filter_update(f, q, &flags, gyro, accel, nullptr, 0.01), GK_OK);
  EXPECT_FALSE(flags & GK_FILTER_FLAG_BAD_INPUT);
  EXPECT_NEAR(std::abs(q[0]), 1.0, 1e-3);
  EXPECT_EQ(gk_orientation_filter_update(f, nullptr, &flags, gyro, accel, mag, 0.01),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_orientation_filter_destroy(f), GK_OK);
  EXPECT_EQ(gk_orientation_filter_destroy(nullptr), GK_OK);
}

}  // namespace
