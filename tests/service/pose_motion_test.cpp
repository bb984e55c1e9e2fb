// SPDX-License-Identifier: Apache-2.0
// glovekitd's POSE motion (samples/service/pose_motion.*, protocol 1.2): inside the pose
// callback of an in-process sim:// engine, every pose's motion against its definition read back
// from the engine's pose history in full (docs/service-protocol.md "POSE"): the rate of each
// joint is the exact lookup's angular velocity, it is known where the pose 1 ns ahead (predicted
// from the rates) keeps the joint valid, and RESTART says the previous pose is no longer in the
// history. Bit for bit, through a pose calibration changed while streaming.
#include "service/pose_motion.hpp"
#include "support/sim_pose_calibration.hpp"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <chrono>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>

namespace gk::service {
namespace {

using namespace std::chrono_literals;

std::string last_error() { return gk_last_error_message(); }

/// The motion by its definition: three lookups of the pose history.
struct Definition {
  std::array<bool, 2> have_previous{};
  std::array<std::int64_t, 2> previous_t_ns{};

  gk_svc_pose_motion of(const gk_device *d, const gk_hand_pose &pose) {
    const std::size_t i = pose.side == GK_SIDE_RIGHT ? 1 : 0;
    gk_svc_pose_motion m{};
    gk_hand_pose at = GK_HAND_POSE_INIT;
    if (!have_previous[i] || pose.t_ns <= previous_t_ns[i] ||
        gk_device_get_pose_at(d, pose.side, previous_t_ns[i], &at, nullptr) != GK_OK) {
      m.flags |= GK_SVC_MOTION_RESTART;
    }
    have_previous[i] = true;
    previous_t_ns[i] = pose.t_ns;
    gk_hand_velocity exact = GK_HAND_VELOCITY_INIT;
    gk_hand_pose ahead = GK_HAND_POSE_INIT;
    if (gk_device_get_pose_at(d, pose.side, pose.t_ns, &at, &exact) != GK_OK ||
        gk_device_get_pose_at(d, pose.side, pose.t_ns + 1, &ahead, nullptr) != GK_OK) {
      ADD_FAILURE() << "the callback's own pose is not in the history: " << last_error();
      return m;
    }
    m.flags |= GK_SVC_MOTION_RATES;
    for (std::uint32_t j = 0; j < GK_JOINT_COUNT; ++j) {
      if (ahead.joints[j].valid == 0) continue;
      m.rates_known |= 1u << j;
      for (int a = 0; a < 3; ++a) m.omega_body_rad_s[j][a] = exact.joints[j].angular_rad_s[a];
    }
    return m;
  }
};

/// The pose callback (one side streams, so one thread calls it): the reader's motion and the
/// definition's, compared at once; at pose `pause_at` the stream thread waits (inside the callback,
/// after both) until the test has changed the calibration, so that the change lands between two
/// poses, never inside one's read.
struct Probe {
  explicit Probe(const gk_device *d) : reader(d) {}
  PoseMotionReader reader;
  Definition definition;
  std::mutex mutex;
  std::condition_variable changed;
  int poses = 0;
  int mismatches = 0;
  int restarts = 0;
  int unknown_rates = 0;  ///< joints valid in their pose without a known rate
  int pause_at = -1;
  bool paused = false;
  bool resume = false;

  static void on_pose(gk_device *d, const gk_hand_pose *pose, void *payload) {
    auto *self = static_cast<Probe *>(payload);
    gk_svc_pose_motion got;
    self->reader.read(*pose, got);
    const gk_svc_pose_motion want = self->definition.of(d, *pose);
    std::unique_lock lock(self->mutex);
    if (std::memcmp(&got, &want, sizeof got) != 0) {
      if (++self->mismatches <= 5) {
        ADD_FAILURE() << "pose " << pose->index << " side " << pose->side << ": flags " << got.flags
                      << " vs " << want.flags << ", known " << got.rates_known << " vs "
                      << want.rates_known;
      }
    }
    if ((want.flags & GK_SVC_MOTION_RESTART) != 0) ++self->restarts;
    for (std::uint32_t j = 0; j < GK_JOINT_COUNT; ++j) {
      if (pose->joints[j].valid != 0 && ((want.rates_known >> j) & 1u) == 0) ++self->unknown_rates;
    }
    if (++self->poses == self->pause_at) {
      self->paused = true;
      self->changed.notify_all();
      self->changed.wait_for(lock, 30s, [self] { return self->resume; });
    }
  }
};

class PoseMotion : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(gk_init(nullptr), GK_OK);
    // Under the system's temporary directory ($TMPDIR, else /tmp), unique to this process.
    std::string pattern = (std::filesystem::temp_directory_path() / "gkmotion-XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr) << pattern;
    dir_ = pattern;
  }
  void TearDown() override {
    if (device_ != nullptr) gk_device_close(device_);
    gk_shutdown();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

  /// The simulator's pose calibration, run faster than real time, saved in dir_.
  void store_pose_calibration(const char *uri) {
    ASSERT_EQ(gk::test::store_sim_pose_calibration(uri, dir_), "");
  }

  /// Streams @p uri with the stored calibration; at pose @p pause_at loads it again (a new pose
  /// calibration: the engine's history starts afresh), then runs to @p total poses.
  void stream(const char *uri, int pause_at, int total, Probe **out_probe) {
    ASSERT_EQ(gk_device_open(&device_, uri), GK_OK) << last_error();
    probe_ = std::make_unique<Probe>(device_);
    probe_->pause_at = pause_at;
    *out_probe = probe_.get();
    ASSERT_EQ(gk_device_set_pose_callback(device_, Probe::on_pose, probe_.get()), GK_OK);
    ASSERT_EQ(gk_calibration_load(device_, dir_.c_str()), GK_OK) << last_error();
    ASSERT_EQ(gk_device_start(device_), GK_OK) << last_error();
    {
      std::unique_lock lock(probe_->mutex);
      ASSERT_TRUE(probe_->changed.wait_for(lock, 60s, [this] { return probe_->paused; }));
    }
    ASSERT_EQ(gk_calibration_load(device_, dir_.c_str()), GK_OK) << last_error();
    {
      std::lock_guard lock(probe_->mutex);
      probe_->resume = true;
    }
    probe_->changed.notify_all();
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    for (;;) {
      {
        std::lock_guard lock(probe_->mutex);
        if (probe_->poses >= total) break;
      }
      ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "the stream stopped";
      std::this_thread::sleep_for(5ms);
    }
    ASSERT_EQ(gk_device_stop(device_), GK_OK);
  }

  std::string dir_;
  gk_device *device_ = nullptr;
  std::unique_ptr<Probe> probe_;
};

TEST_F(PoseMotion, IsTheHistorysRatesAndRestartsBitForBitThroughACalibrationChange) {
  ASSERT_NO_FATAL_FAILURE(store_pose_calibration("sim://?realtime=0"));
  Probe *probe = nullptr;
  ASSERT_NO_FATAL_FAILURE(stream("sim://?realtime=0&side=left", 100, 300, &probe));
  std::lock_guard lock(probe->mutex);
  EXPECT_EQ(probe->mismatches, 0);
  EXPECT_EQ(probe->restarts, 2);  // the first pose, and the first after the change
}

// Compact frames carry no gyroscope samples: every rate is the history's finite difference, so
// none is known on a side's first pose after a restart, and the root's linear velocity (what
// says a previous pose is there) is invalid then.
TEST_F(PoseMotion, IsTheHistorysFiniteDifferencesInCompactMode) {
  ASSERT_NO_FATAL_FAILURE(store_pose_calibration("sim://?realtime=0"));
  Probe *probe = nullptr;
  ASSERT_NO_FATAL_FAILURE(stream("sim://?realtime=0&side=left&mode=compact", 60, 200, &probe));
  std::lock_guard lock(probe->mutex);
  EXPECT_EQ(probe->mismatches, 0);
  EXPECT_EQ(probe->restarts, 2);
  EXPECT_GT(probe->unknown_rates, 0);  // the first poses' joints: valid, no rate yet
}

}  // namespace
}  // namespace gk::service
