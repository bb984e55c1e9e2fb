// SPDX-License-Identifier: Apache-2.0
// The angle conventions through the C API (docs/joint-angles.md): names and typical ranges of
// both conventions, every refusal, and the device reporting anatomical angles end to end on the
// simulated gloves with their default sensor errors, scored against the simulator's truth
// converted by the skeleton's own to_convention() (a second gk_sim from the same URI produces the
// same frames).
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "skeleton/angles.hpp"

namespace {

namespace sk = gk::skeleton;
constexpr double kDeg = std::numbers::pi / 180.0;

std::string last_error() { return gk_last_error_message(); }

class AngleConventionApi : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(gk_init(nullptr), GK_OK); }
  void TearDown() override {
    if (device_ != nullptr) {
      gk_device_set_pose_callback(device_, nullptr, nullptr);
      EXPECT_EQ(gk_device_close(device_), GK_OK);
    }
    ASSERT_EQ(gk_shutdown(), GK_OK);
  }
  gk_device *device_ = nullptr;
};

TEST(AngleConventionNames, BothConventionsNameEveryAngleAsTheSkeletonDoes) {
  EXPECT_STREQ(gk_dof_name_in(GK_ANGLE_CONVENTION_FORWARD, 0), "shoulder_elevation");
  EXPECT_STREQ(gk_dof_name_in(GK_ANGLE_CONVENTION_ANATOMICAL, 0), "shoulder_flexion");
  EXPECT_STREQ(gk_dof_name_in(GK_ANGLE_CONVENTION_ANATOMICAL, 2), "shoulder_internal_rotation");
  EXPECT_STREQ(gk_dof_name_in(GK_ANGLE_CONVENTION_ANATOMICAL, 4), "forearm_pronation");
  EXPECT_STREQ(gk_dof_name_in(GK_ANGLE_CONVENTION_ANATOMICAL, 6), "wrist_ulnar_deviation");
  for (std::uint32_t d = 0; d < GK_DOF_COUNT; ++d) {
    EXPECT_STREQ(gk_dof_name_in(GK_ANGLE_CONVENTION_FORWARD, d), gk_dof_name(d));
    for (const auto c : {sk::AngleConvention::Forward, sk::AngleConvention::Anatomical}) {
      const auto cc = static_cast<gk_angle_convention>(c);
      EXPECT_EQ(std::string(gk_dof_name_in(cc, d)), sk::dof_name(static_cast<sk::Dof>(d), c));
      float lo = 0.0f;
      float hi = 0.0f;
      ASSERT_EQ(gk_typical_range(cc, d, &lo, &hi), GK_OK) << last_error();
      const sk::JointLimit r = sk::typical_range(static_cast<sk::Dof>(d), c);
      EXPECT_EQ(lo, static_cast<float>(r.lower_rad));
      EXPECT_EQ(hi, static_cast<float>(r.upper_rad));
      EXPECT_LT(lo, hi);
    }
  }
  // Out of range: "" as gk_dof_name gives.
  EXPECT_STREQ(gk_dof_name_in(GK_ANGLE_CONVENTION_ANATOMICAL, GK_DOF_COUNT), "");
  EXPECT_STREQ(gk_dof_name_in(static_cast<gk_angle_convention>(2), 0), "");
  EXPECT_STREQ(gk_dof_name_in(GK_ANGLE_CONVENTION_MAX_ENUM, 0), "");
}

TEST(AngleConventionNames, TypicalRangeRefusesBadInputWithAMessageAndWritesNothing) {
  float lo = 123.0f;
  float hi = 456.0f;
  EXPECT_EQ(gk_typical_range(static_cast<gk_angle_convention>(7), 0, &lo, &hi),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("convention 7 is not a gk_angle_convention"), std::string::npos)
      << last_error();
  EXPECT_EQ(gk_typical_range(GK_ANGLE_CONVENTION_ANATOMICAL, GK_DOF_COUNT, &lo, &hi),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("dof 27 is not 0..26"), std::string::npos) << last_error();
  EXPECT_EQ(gk_typical_range(GK_ANGLE_CONVENTION_FORWARD, 0, nullptr, &hi),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("out_lower_rad is NULL"), std::string::npos) << last_error();
  EXPECT_EQ(gk_typical_range(GK_ANGLE_CONVENTION_FORWARD, 0, &lo, nullptr),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("out_upper_rad is NULL"), std::string::npos) << last_error();
  EXPECT_EQ(lo, 123.0f);
  EXPECT_EQ(hi, 456.0f);
}

TEST_F(AngleConventionApi, TheDeviceStartsForwardAndRefusesAnUnknownConvention) {
  ASSERT_EQ(gk_device_open(&device_, "sim://?realtime=0&side=right"), GK_OK);
  gk_angle_convention c = GK_ANGLE_CONVENTION_ANATOMICAL;
  ASSERT_EQ(gk_device_get_angle_convention(device_, &c), GK_OK);
  EXPECT_EQ(c, GK_ANGLE_CONVENTION_FORWARD);
  ASSERT_EQ(gk_device_set_angle_convention(device_, GK_ANGLE_CONVENTION_ANATOMICAL), GK_OK);
  EXPECT_EQ(gk_device_set_angle_convention(device_, static_cast<gk_angle_convention>(2)),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("gk_device_set_angle_convention: convention 2 is not"),
            std::string::npos)
      << last_error();
  ASSERT_EQ(gk_device_get_angle_convention(device_, &c), GK_OK);
  EXPECT_EQ(c, GK_ANGLE_CONVENTION_ANATOMICAL) << "a refused call changes nothing";
  EXPECT_EQ(gk_device_set_angle_convention(nullptr, GK_ANGLE_CONVENTION_FORWARD),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_get_angle_convention(device_, nullptr), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("out_convention is NULL"), std::string::npos) << last_error();
  EXPECT_EQ(gk_device_get_angle_convention(nullptr, &c), GK_ERROR_INVALID_ARGUMENT);
}

struct Angles {
  std::mutex mutex;
  std::map<std::uint64_t, std::array<float, GK_DOF_COUNT>> by_index;  // right side
  std::atomic<int> poses{0};
};

void collect(gk_device *, const gk_hand_pose *pose, void *payload) {
  auto &a = *static_cast<Angles *>(payload);
  if (pose->side != GK_SIDE_RIGHT) return;
  std::lock_guard lock(a.mutex);
  auto &out = a.by_index[pose->index];
  for (int d = 0; d < GK_DOF_COUNT; ++d) out[d] = pose->joint_angles_rad[d];
  ++a.poses;
}

TEST_F(AngleConventionApi, AnatomicalPosesMatchTheSimulatorsTruthInThatConvention) {
  // The default sensor errors; the engine's own sensor and pose calibration path.
  const std::string uri = "sim://?realtime=0&seed=4&side=right";
  ASSERT_EQ(gk_device_open(&device_, uri.c_str()), GK_OK);
  ASSERT_EQ(gk_device_set_angle_convention(device_, GK_ANGLE_CONVENTION_ANATOMICAL), GK_OK);
  Angles got;
  ASSERT_EQ(gk_device_set_pose_callback(device_, collect, &got), GK_OK);
  ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH),
            GK_OK);
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (got.poses.load() < 6000 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(gk_device_stop(device_), GK_OK);
  ASSERT_EQ(gk_device_set_pose_callback(device_, nullptr, nullptr), GK_OK);
  ASSERT_GE(got.poses.load(), 6000) << "no pose calibration: " << last_error();

  // The truth of the same frames, forward angles, converted.
  gk_sim *sim = nullptr;
  ASSERT_EQ(gk_sim_open(&sim, uri.c_str()), GK_OK);
  std::vector<std::uint8_t> buffer(4096);
  std::uint32_t len = 0;
  ASSERT_EQ(gk_sim_hello(sim, GK_SIDE_RIGHT, buffer.data(), 4096, &len), GK_OK);
  auto truth = std::make_unique<gk_sim_truth>();
  std::array<double, GK_DOF_COUNT> err2_converted{};
  std::array<double, GK_DOF_COUNT> err2_unconverted{};
  int frames = 0;
  for (std::uint64_t index = 1; index <= got.by_index.rbegin()->first; ++index) {
    truth->struct_size = sizeof(gk_sim_truth);
    ASSERT_EQ(gk_sim_next_frame(sim, GK_SIDE_RIGHT, buffer.data(), 4096, &len, truth.get()), GK_OK);
    const auto it = got.by_index.find(index);
    if (it == got.by_index.end()) continue;
    sk::JointAngles q;
    for (int d = 0; d < GK_DOF_COUNT; ++d) q.rad[d] = truth->joint_angles_rad[d];
    const sk::JointAngles a = sk::to_convention(q, sk::AngleConvention::Anatomical);
    for (std::size_t d = 0; d < GK_DOF_COUNT; ++d) {
      const double e = std::remainder(it->second[d] - a.rad[d], 2 * std::numbers::pi);
      const double u = std::remainder(it->second[d] - q.rad[d], 2 * std::numbers::pi);
      err2_converted[d] += e * e;
      err2_unconverted[d] += u * u;
    }
    ++frames;
  }
  gk_sim_close(sim);
  ASSERT_GT(frames, 5000);
  double worst_deg = 0.0;
  for (std::uint32_t d = 0; d < GK_DOF_COUNT; ++d) {
    const double rmse_deg = std::sqrt(err2_converted[d] / frames) / kDeg;
    const double raw_deg = std::sqrt(err2_unconverted[d] / frames) / kDeg;
    std::printf("%-28s anatomical RMSE %5.2f deg (against the unconverted truth %6.2f)\n",
                gk_dof_name_in(GK_ANGLE_CONVENTION_ANATOMICAL, d), rmse_deg, raw_deg);
    worst_deg = std::max(worst_deg, rmse_deg);
    // The shoulder's anatomical angles are far from its forward ones (the neutral is -90/-90).
    if (d < 3 && d != 1) {
      EXPECT_GT(raw_deg, 30.0) << gk_dof_name_in(GK_ANGLE_CONVENTION_ANATOMICAL, d);
    }
  }
  // The solve's own error (the pipeline evaluation's figures), not a convention mistake, which
  // would double an angle or shift it by 90 deg.
  EXPECT_LT(worst_deg, 6.0);
}

}  // namespace
