// SPDX-License-Identifier: Apache-2.0
// gk_device_get_pose_at() on a service:// device (docs/pose.md): a real glovekitd on sim:// with a
// pose calibration, a service:// client, its pose history of the poses it received with the
// service engine's joint rates (protocol 1.2's POSE motion). Through the public C API only.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "service/service_client_harness.hpp"
#include "support/sim_pose_calibration.hpp"

namespace {

using gk::test::ServiceProcess;
using namespace std::chrono_literals;

constexpr std::int64_t kMs = 1'000'000;

std::string last_error() { return gk_last_error_message(); }

/// The simulated gloves' pose calibration (sim://?realtime=0: the same seed and serials as the
/// service's sim://), saved in @p dir.
void store_pose_calibration(const std::string &dir) {
  ASSERT_EQ(gk::test::store_sim_pose_calibration("sim://?realtime=0", dir), "");
}

/// What the pose callback saw, in order, and what pose_at answered inside it for its own time
/// + 5 ms on the very first pose (then the history's only one: no finite difference possible).
struct Seen {
  std::mutex mutex;
  std::vector<gk_hand_pose> poses;
  gk_result first_ahead_result = GK_ERROR_UNKNOWN;
  gk_hand_pose first_ahead = GK_HAND_POSE_INIT;
  static void on_pose(gk_device *d, const gk_hand_pose *p, void *payload) {
    auto *self = static_cast<Seen *>(payload);
    if (p->side != GK_SIDE_LEFT) return;
    std::lock_guard lock(self->mutex);
    if (self->poses.empty()) {
      self->first_ahead_result =
          gk_device_get_pose_at(d, GK_SIDE_LEFT, p->t_ns + 5 * kMs, &self->first_ahead, nullptr);
    }
    self->poses.push_back(*p);
  }
};

/// slerp(a, b, s) of unit quaternions (w, x, y, z) in double, the shorter way.
void slerp(const float *a, const float *b, double s, double *out) {
  double dot = 0;
  for (int i = 0; i < 4; ++i) dot += static_cast<double>(a[i]) * b[i];
  const double sign = dot < 0 ? -1.0 : 1.0;
  dot = std::min(1.0, std::fabs(dot));
  const double theta = std::acos(dot);
  double wa = 1.0 - s, wb = s;
  if (theta > 1e-9) {
    wa = std::sin((1.0 - s) * theta) / std::sin(theta);
    wb = std::sin(s * theta) / std::sin(theta);
  }
  for (int i = 0; i < 4; ++i) out[i] = wa * a[i] + wb * sign * b[i];
}

class ServicePoseAt : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(gk_init(nullptr), GK_OK); }
  void TearDown() override {
    if (device_ != nullptr) gk_device_close(device_);
    gk_shutdown();
  }
  ServiceProcess service_;
  gk_device *device_ = nullptr;
};

TEST_F(ServicePoseAt, InterpolatesAndPredictsTheReceivedPosesAndRefusesOutsideThem) {
  const std::string store = service_.dir() + "/calibration";
  std::filesystem::create_directories(store);
  ASSERT_NO_FATAL_FAILURE(store_pose_calibration(store));
  std::string why;
  ASSERT_TRUE(service_.start("sim://", false, &why)) << why;
  ASSERT_EQ(gk_device_open(&device_, service_.uri().c_str()), GK_OK) << last_error();
  gk_device *d = device_;
  gk_hand_pose pose = GK_HAND_POSE_INIT;
  gk_hand_velocity velocity = GK_HAND_VELOCITY_INIT;
  // Before any pose: nothing to give, and bad arguments as in-process.
  EXPECT_EQ(gk_device_get_pose_at(d, GK_SIDE_LEFT, gk_now_ns(), &pose, nullptr), GK_ERROR_TIMEOUT)
      << last_error();
  EXPECT_EQ(gk_device_get_pose_at(d, static_cast<gk_side>(7), 0, &pose, nullptr),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_get_pose_at(d, GK_SIDE_LEFT, 0, nullptr, nullptr), GK_ERROR_INVALID_ARGUMENT);

  Seen seen;
  ASSERT_EQ(gk_device_set_pose_callback(d, Seen::on_pose, &seen), GK_OK);
  ASSERT_EQ(gk_calibration_load(d, store.c_str()), GK_OK) << last_error();
  ASSERT_EQ(gk_device_start(d), GK_OK);
  std::uint64_t last = 0;
  for (int i = 0; i < 80; ++i) {
    ASSERT_EQ(gk_device_wait_pose(d, GK_SIDE_LEFT, last, 5'000'000'000, &pose), GK_OK)
        << last_error();
    last = pose.index;
  }
  ASSERT_EQ(gk_device_stop(d), GK_OK);  // no more poses: the history stays as it is
  std::this_thread::sleep_for(100ms);   // a pose already past the started check lands first
  std::vector<gk_hand_pose> poses;
  {
    std::lock_guard lock(seen.mutex);
    poses = seen.poses;
    // The first pose predicted with the engine's gyro rates, which only the POSE's motion gives
    // (a finite difference needs a previous pose): its joints valid, flagged predicted.
    ASSERT_EQ(seen.first_ahead_result, GK_OK) << last_error();
    EXPECT_NE(seen.first_ahead.flags & GK_POSE_FLAG_PREDICTED, 0u);
    int valid = 0;
    for (const gk_joint_pose &j : seen.first_ahead.joints) valid += j.valid != 0 ? 1 : 0;
    EXPECT_GE(valid, GK_JOINT_COUNT - 2);
  }
  ASSERT_GE(poses.size(), 60u);
  ASSERT_LT(poses.size(), static_cast<std::size_t>(GK_POSE_HISTORY_FRAMES));  // all kept

  // At a received pose's own time: that pose, bit for bit (float -> double -> float is exact).
  for (const gk_hand_pose &p : poses) {
    ASSERT_EQ(gk_device_get_pose_at(d, GK_SIDE_LEFT, p.t_ns, &pose, &velocity), GK_OK)
        << last_error();
    ASSERT_EQ(std::memcmp(&pose, &p, sizeof pose), 0) << "pose " << p.index;
    EXPECT_EQ(velocity.frame_t_ns[0], p.t_ns);
    EXPECT_EQ(velocity.prediction_ns, 0);
  }

  // Between two: each joint slerped, the root and the angles linear, flagged interpolated.
  int compared = 0;
  for (std::size_t k = 1; k + 1 < poses.size(); ++k) {
    const gk_hand_pose &a = poses[k];
    const gk_hand_pose &b = poses[k + 1];
    ASSERT_EQ(b.index, a.index + 1);
    const std::int64_t t = a.t_ns + (b.t_ns - a.t_ns) / 3;
    const double s = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
    ASSERT_EQ(gk_device_get_pose_at(d, GK_SIDE_LEFT, t, &pose, &velocity), GK_OK) << last_error();
    EXPECT_EQ(pose.t_ns, t);
    EXPECT_EQ(pose.index, b.index);
    EXPECT_NE(pose.flags & GK_POSE_FLAG_INTERPOLATED, 0u);
    EXPECT_EQ(velocity.frame_t_ns[0], a.t_ns);
    EXPECT_EQ(velocity.frame_t_ns[1], b.t_ns);
    for (int j = 0; j < GK_JOINT_COUNT; ++j) {
      double q[4];
      slerp(a.joints[j].orientation, b.joints[j].orientation, s, q);
      double dot = 0;
      for (int i = 0; i < 4; ++i) dot += q[i] * pose.joints[j].orientation[i];
      EXPECT_NEAR(std::fabs(dot), 1.0, 1e-6) << "joint " << j;
    }
    for (int i = 0; i < 3; ++i) {
      const float *pa = a.joints[GK_JOINT_SHOULDER].position_m;
      const float *pb = b.joints[GK_JOINT_SHOULDER].position_m;
      EXPECT_NEAR(pose.joints[GK_JOINT_SHOULDER].position_m[i], pa[i] + s * (pb[i] - pa[i]), 1e-6);
    }
    for (int dof = 0; dof < GK_DOF_COUNT; ++dof) {
      const float va = a.joint_angles_rad[dof], vb = b.joint_angles_rad[dof];
      EXPECT_NEAR(pose.joint_angles_rad[dof], va + s * (vb - va), 1e-6);
    }
    ++compared;
  }
  EXPECT_GT(compared, 50);

  // Ahead of the newest: predicted up to the 50 ms limit, refused beyond it.
  const gk_hand_pose &newest = poses.back();
  ASSERT_EQ(gk_device_get_pose_at(d, GK_SIDE_LEFT, newest.t_ns + 20 * kMs, &pose, &velocity), GK_OK)
      << last_error();
  EXPECT_NE(pose.flags & GK_POSE_FLAG_PREDICTED, 0u);
  EXPECT_EQ(velocity.prediction_ns, 20 * kMs);
  // The predicted orientation is the newest turned by its angular rate for 20 ms, in the body
  // frame: q_predicted q_newest^-1 = Exp(omega 0.02 s), whose vector part is omega 0.01 s.
  int predicted_joints = 0;
  for (int j = 0; j < GK_JOINT_COUNT; ++j) {
    if (velocity.joints[j].valid == 0) continue;
    const float *q = pose.joints[j].orientation;    // (w, x, y, z)
    const float *n = newest.joints[j].orientation;  // its conjugate: (w, -x, -y, -z)
    const double dw =
        double(q[0]) * n[0] + double(q[1]) * n[1] + double(q[2]) * n[2] + double(q[3]) * n[3];
    double v[3] = {
        -double(q[0]) * n[1] + double(q[1]) * n[0] - double(q[2]) * n[3] + double(q[3]) * n[2],
        -double(q[0]) * n[2] + double(q[1]) * n[3] + double(q[2]) * n[0] - double(q[3]) * n[1],
        -double(q[0]) * n[3] - double(q[1]) * n[2] + double(q[2]) * n[1] + double(q[3]) * n[0]};
    const double sign = dw < 0 ? -1.0 : 1.0;
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(sign * v[a], velocity.joints[j].angular_rad_s[a] * 0.010, 2e-6)
          << "joint " << j << " axis " << a;
    }
    ++predicted_joints;
  }
  EXPECT_GE(predicted_joints, GK_JOINT_COUNT - 2);
  EXPECT_EQ(gk_device_get_pose_at(d, GK_SIDE_LEFT, newest.t_ns + 51 * kMs, &pose, nullptr),
            GK_ERROR_TIMEOUT);
  EXPECT_NE(last_error().find("prediction limit"), std::string::npos) << last_error();
  EXPECT_EQ(gk_device_get_pose_at(d, GK_SIDE_LEFT, poses.front().t_ns - 1, &pose, nullptr),
            GK_ERROR_NOT_FOUND);
  EXPECT_NE(last_error().find("before the oldest pose"), std::string::npos) << last_error();
}

}  // namespace

// The service's history starts afresh when its pose calibration changes (here: loaded again
// while streaming); the POSE's RESTART makes the client's history do the same, so no pose of the
// old body frame is blended into the new one. A service that stops stops the answers.
TEST_F(ServicePoseAt, ForgetsThePosesBeforeTheServicesCalibrationChangedAndAStoppedService) {
  const std::string store = service_.dir() + "/calibration";
  std::filesystem::create_directories(store);
  ASSERT_NO_FATAL_FAILURE(store_pose_calibration(store));
  std::string why;
  ASSERT_TRUE(service_.start("sim://", false, &why)) << why;
  ASSERT_EQ(gk_device_open(&device_, service_.uri().c_str()), GK_OK) << last_error();
  gk_device *d = device_;
  ASSERT_EQ(gk_calibration_load(d, store.c_str()), GK_OK) << last_error();
  ASSERT_EQ(gk_device_start(d), GK_OK);
  gk_hand_pose before = GK_HAND_POSE_INIT;
  std::uint64_t last = 0;
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(gk_device_wait_pose(d, GK_SIDE_LEFT, last, 5'000'000'000, &before), GK_OK)
        << last_error();
    last = before.index;
  }
  gk_hand_pose pose = GK_HAND_POSE_INIT;
  ASSERT_EQ(gk_device_get_pose_at(d, GK_SIDE_LEFT, before.t_ns, &pose, nullptr), GK_OK)
      << last_error();
  ASSERT_EQ(gk_calibration_load(d, store.c_str()), GK_OK) << last_error();  // a new calibration
  gk_hand_pose after = GK_HAND_POSE_INIT;
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(gk_device_wait_pose(d, GK_SIDE_LEFT, last, 5'000'000'000, &after), GK_OK)
        << last_error();
    last = after.index;
  }
  ASSERT_LT(after.index - before.index + 20, static_cast<std::uint64_t>(GK_POSE_HISTORY_FRAMES));
  // Still inside 128 frames, but before the restart: gone.
  EXPECT_EQ(gk_device_get_pose_at(d, GK_SIDE_LEFT, before.t_ns, &pose, nullptr), GK_ERROR_NOT_FOUND)
      << last_error();
  EXPECT_EQ(gk_device_get_pose_at(d, GK_SIDE_LEFT, after.t_ns, &pose, nullptr), GK_OK)
      << last_error();

  // The service goes away: 50 ms after its last pose nothing is answered as current.
  ASSERT_EQ(service_.stop(), 0);
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(gk_device_get_pose_at(d, GK_SIDE_LEFT, gk_now_ns(), &pose, nullptr), GK_ERROR_TIMEOUT)
      << last_error();
}
