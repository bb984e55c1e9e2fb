// SPDX-License-Identifier: Apache-2.0
// feed:// devices and gk_device_push_samples: the simulator's calibrated truth samples pushed
// through the engine come out as frames and poses on the caller's thread, reproducibly, scored
// against the simulator's own truth; every refusal names the side, unit and time and changes
// nothing.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "support/fingertip_truth.hpp"

namespace {

std::string last_error() { return gk_last_error_message(); }

class FeedApi : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(gk_init(nullptr), GK_OK); }
  void TearDown() override {
    for (gk_device *d : devices_) {
      gk_device_set_frame_callback(d, nullptr, nullptr);
      gk_device_set_pose_callback(d, nullptr, nullptr);
      EXPECT_EQ(gk_device_close(d), GK_OK);
    }
    ASSERT_EQ(gk_shutdown(), GK_OK);
  }
  gk_device *open(const std::string &uri) {
    gk_device *d = nullptr;
    EXPECT_EQ(gk_device_open(&d, uri.c_str()), GK_OK) << uri << ": " << last_error();
    if (d != nullptr) devices_.push_back(d);
    return d;
  }
  std::vector<gk_device *> devices_;
};

/// One side's frames of the simulator: its truth samples (calibrated SI, no sensor errors) as the
/// C API takes them, with the device time and the true fingertips.
struct SimFrames {
  struct Frame {
    int64_t device_time_us = 0;
    gk_unit_sample units[GK_UNITS_PER_SIDE];
    std::array<std::array<float, 3>, 5> tips{};
  };
  std::vector<Frame> frames[2];
};

SimFrames simulate(const std::string &uri, int frames_per_side) {
  SimFrames out;
  gk_sim *sim = nullptr;
  EXPECT_EQ(gk_sim_open(&sim, uri.c_str()), GK_OK) << last_error();
  if (sim == nullptr) return out;
  std::vector<uint8_t> buffer(4096);
  auto truth = std::make_unique<gk_sim_truth>();
  for (int s = 0; s < 2; ++s) {
    const auto side = static_cast<gk_side>(s);
    uint32_t len = 0;
    if (gk_sim_hello(sim, side, buffer.data(), 4096, &len) != GK_OK) continue;
    for (int i = 0; i < frames_per_side; ++i) {
      *truth = gk_sim_truth{};
      truth->struct_size = sizeof(gk_sim_truth);
      EXPECT_EQ(gk_sim_next_frame(sim, side, buffer.data(), 4096, &len, truth.get()), GK_OK);
      SimFrames::Frame f;
      f.device_time_us = std::llround(truth->t_s * 1e6);
      for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) f.units[u] = truth->units[u].sample;
      for (int k = 0; k < 5; ++k) {
        for (int a = 0; a < 3; ++a) {
          f.tips[k][a] = truth->joints[gk::test::kFingertips[k]].position_m[a];
        }
      }
      out.frames[s].push_back(f);
    }
  }
  gk_sim_close(sim);
  return out;
}

/// What the callbacks saw: counts, the thread they ran on, and every pose.
struct Seen {
  std::atomic<int> frames{0};
  std::atomic<int> poses{0};
  std::atomic<int> other_thread{0};
  std::thread::id caller = std::this_thread::get_id();
  std::vector<gk_hand_pose> pose_list;
};

void on_frame(gk_device *, const gk_frame *, void *payload) {
  auto &seen = *static_cast<Seen *>(payload);
  if (std::this_thread::get_id() != seen.caller) ++seen.other_thread;
  ++seen.frames;
}

void on_pose(gk_device *, const gk_hand_pose *pose, void *payload) {
  auto &seen = *static_cast<Seen *>(payload);
  if (std::this_thread::get_id() != seen.caller) ++seen.other_thread;
  ++seen.poses;
  seen.pose_list.push_back(*pose);
}

gk_frame new_frame() {
  gk_frame f{};
  f.struct_size = sizeof f;
  return f;
}

/// The default motion starts with the N-pose and forward-pose holds; 15 s holds them with time to
/// spare and leaves several seconds of poses.
constexpr int kFrames = 1500;
const char *const kSimUri = "sim://?seed=5";

TEST_F(FeedApi, PushedSamplesBecomeFramesAndPosesOnTheCallersThread) {
  const SimFrames sim = simulate(kSimUri, kFrames);
  ASSERT_EQ(sim.frames[0].size(), static_cast<size_t>(kFrames));
  gk_device *device = open("feed://?side=both&rate=100");
  ASSERT_NE(device, nullptr);
  gk_glove_info info{};
  info.struct_size = sizeof info;
  ASSERT_EQ(gk_device_get_glove_info(device, GK_SIDE_LEFT, &info), GK_OK);
  EXPECT_STREQ(info.serial, "feed");
  EXPECT_EQ(info.side, GK_SIDE_LEFT);
  EXPECT_EQ(info.unit_count, static_cast<uint32_t>(GK_UNITS_PER_SIDE));
  EXPECT_FLOAT_EQ(info.rate_hz, 100.0f);
  EXPECT_EQ(info.firmware_version, 0u);
  EXPECT_EQ(gk_device_has_side(device, GK_SIDE_RIGHT), 1);

  Seen seen;
  ASSERT_EQ(gk_device_set_frame_callback(device, on_frame, &seen), GK_OK);
  ASSERT_EQ(gk_device_set_pose_callback(device, on_pose, &seen), GK_OK);
  ASSERT_EQ(gk_calibration_start(device, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH),
            GK_OK);
  ASSERT_EQ(gk_device_start(device), GK_OK);
  gk::test::FingertipsByIndex solved[2];
  double sum2 = 0.0;
  int tips = 0;
  int first_pose_frame = -1;
  int64_t previous_t_ns[2] = {0, 0};
  for (int i = 0; i < kFrames; ++i) {
    for (int s = 0; s < 2; ++s) {
      const auto side = static_cast<gk_side>(s);
      const SimFrames::Frame &in = sim.frames[s][static_cast<size_t>(i)];
      const int poses_before = seen.poses.load();
      ASSERT_EQ(
          gk_device_push_samples(device, side, in.device_time_us, in.units, GK_UNITS_PER_SIDE),
          GK_OK)
          << last_error();
      // The callbacks have run when the call returns.
      ASSERT_EQ(seen.frames.load(), 2 * i + s + 1);
      gk_frame f = new_frame();
      ASSERT_EQ(gk_device_get_latest_frame(device, side, &f), GK_OK);
      ASSERT_EQ(f.index, static_cast<uint64_t>(i + 1));
      ASSERT_EQ(f.device_time_us, in.device_time_us);
      ASSERT_EQ(f.unit_count, static_cast<uint32_t>(GK_UNITS_PER_SIDE));
      // The pushed rate less the engine's online gyro bias: exact samples have none, and what the
      // estimator blends in from the quiet ends of moves stays far below 0.01 deg/s.
      ASSERT_NEAR(f.units[GK_SEGMENT_HAND].gyro_rad_s[1], in.units[GK_SEGMENT_HAND].gyro_rad_s[1],
                  1.7e-4);
      if (i > 0) {
        // t_ns keeps the device time's spacing, whatever the pace of the calls.
        const SimFrames::Frame &prev = sim.frames[s][static_cast<size_t>(i - 1)];
        ASSERT_EQ(f.t_ns - previous_t_ns[s], (in.device_time_us - prev.device_time_us) * 1000);
        gk_frame again = new_frame();
        ASSERT_EQ(gk_device_wait_frame(device, side, f.index - 1, 0, &again), GK_OK);
        ASSERT_EQ(again.index, f.index);
      }
      previous_t_ns[s] = f.t_ns;
      if (seen.poses.load() > poses_before) {
        if (first_pose_frame < 0) first_pose_frame = i;
        const gk_hand_pose &p = seen.pose_list.back();
        ASSERT_EQ(p.side, side);
        ASSERT_EQ(p.device_time_us, in.device_time_us);
        gk::test::keep_fingertips(p, solved[s]);
        for (int k = 0; k < 5; ++k) {
          for (int a = 0; a < 3; ++a) {
            const double e = p.joints[gk::test::kFingertips[k]].position_m[a] - in.tips[k][a];
            sum2 += e * e / 3.0;
          }
          ++tips;
        }
      }
    }
  }
  EXPECT_EQ(seen.other_thread.load(), 0) << "callbacks ran on another thread";
  ASSERT_GE(first_pose_frame, 0) << "the pose calibration never finished";
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  ASSERT_EQ(gk_calibration_get_report(device, &report), GK_OK);
  EXPECT_EQ(report.ok, 1u) << report.message;
  // From the automatic finish on (the frame that completed the holds), every frame has its pose.
  for (const gk::test::FingertipsByIndex &side : solved) {
    ASSERT_FALSE(side.empty());
    EXPECT_EQ(side.rbegin()->first, static_cast<uint64_t>(kFrames));
    EXPECT_EQ(side.size(), side.rbegin()->first - side.begin()->first + 1)
        << "a frame lacks a pose";
    EXPECT_LE(side.begin()->first, static_cast<uint64_t>(first_pose_frame) + 2);
  }
  gk_hand_pose latest{};
  latest.struct_size = sizeof latest;
  ASSERT_EQ(gk_device_get_latest_pose(device, GK_SIDE_RIGHT, &latest), GK_OK);
  EXPECT_EQ(latest.index, static_cast<uint64_t>(kFrames));
  EXPECT_EQ(latest.flags & GK_POSE_FLAG_ALL_VALID, GK_POSE_FLAG_ALL_VALID);
  ASSERT_EQ(gk_device_wait_pose(device, GK_SIDE_LEFT, kFrames - 1, 0, &latest), GK_OK);
  gk_stats stats{};
  stats.struct_size = sizeof stats;
  ASSERT_EQ(gk_device_get_stats(device, GK_SIDE_LEFT, &stats), GK_OK);
  EXPECT_EQ(stats.frames, static_cast<uint64_t>(kFrames));
  EXPECT_EQ(stats.bytes, 0u);

  ASSERT_GT(tips, 5 * 2 * 500);
  const double rmse_mm = std::sqrt(sum2 / tips) * 1000.0;
  std::printf(
      "fingertip RMSE of pushed truth samples: %.2f mm over %d tips (poses from frame %d)\n",
      rmse_mm, tips, first_pose_frame);
  // The samples are exact, so this is the pose calibration and the solver alone; the 5 mm target
  // of the whole pipeline holds with room.
  EXPECT_LT(rmse_mm, 5.0);

  // After stop: pushes are refused, waiters see the end.
  ASSERT_EQ(gk_device_stop(device), GK_OK);
  const SimFrames::Frame &last = sim.frames[0].back();
  EXPECT_EQ(gk_device_push_samples(device, GK_SIDE_LEFT, last.device_time_us + 10'000, last.units,
                                   GK_UNITS_PER_SIDE),
            GK_ERROR_BAD_STATE);
  gk_frame f = new_frame();
  EXPECT_EQ(gk_device_wait_frame(device, GK_SIDE_LEFT, kFrames, 1'000'000, &f),
            GK_ERROR_DISCONNECTED);
}

TEST_F(FeedApi, TheSamePushesGiveTheSamePoses) {
  // Pose calibration, fusion and solving depend only on what is pushed: two devices, the same
  // frames, identical poses (t_ns aside: it is anchored on the host clock at the first push).
  const SimFrames sim = simulate(kSimUri, 1000);
  gk_device *a = open("feed://?side=right");
  gk_device *b = open("feed://?side=right&rate=100");
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  Seen seen_a, seen_b;
  for (auto [d, seen] : {std::pair{a, &seen_a}, std::pair{b, &seen_b}}) {
    ASSERT_EQ(gk_device_set_pose_callback(d, on_pose, seen), GK_OK);
    ASSERT_EQ(gk_calibration_start(d, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH), GK_OK);
    ASSERT_EQ(gk_device_start(d), GK_OK);
  }
  for (const SimFrames::Frame &f : sim.frames[GK_SIDE_RIGHT]) {
    ASSERT_EQ(gk_device_push_samples(a, GK_SIDE_RIGHT, f.device_time_us, f.units, 18), GK_OK);
    if (&f == &sim.frames[GK_SIDE_RIGHT][300]) {
      std::this_thread::sleep_for(std::chrono::milliseconds(30));  // the pace does not matter
    }
    ASSERT_EQ(gk_device_push_samples(b, GK_SIDE_RIGHT, f.device_time_us, f.units, 18), GK_OK);
  }
  ASSERT_GT(seen_a.pose_list.size(), 100u);
  ASSERT_EQ(seen_a.pose_list.size(), seen_b.pose_list.size());
  for (size_t i = 0; i < seen_a.pose_list.size(); ++i) {
    const gk_hand_pose &pa = seen_a.pose_list[i];
    const gk_hand_pose &pb = seen_b.pose_list[i];
    ASSERT_EQ(pa.index, pb.index);
    ASSERT_EQ(std::memcmp(pa.joints, pb.joints, sizeof pa.joints), 0) << "pose " << i;
    ASSERT_EQ(std::memcmp(pa.joint_angles_rad, pb.joint_angles_rad, sizeof pa.joint_angles_rad), 0);
  }
}

/// Units of a plausible resting frame (flat, field north and down).
void resting_units(gk_unit_sample (&units)[GK_UNITS_PER_SIDE]) {
  for (gk_unit_sample &u : units) {
    u = gk_unit_sample{};
    u.accel_m_s2[2] = 9.81f;
    u.mag_uT[1] = 20.0f;
    u.mag_uT[2] = -40.0f;
  }
}

TEST_F(FeedApi, BadPushesAreRefusedNamingSideUnitAndTimeAndChangeNothing) {
  gk_device *device = open("feed://?side=left");
  ASSERT_NE(device, nullptr);
  gk_unit_sample units[GK_UNITS_PER_SIDE];
  resting_units(units);
  // Not started yet.
  EXPECT_EQ(gk_device_push_samples(device, GK_SIDE_LEFT, 0, units, 18), GK_ERROR_BAD_STATE);
  EXPECT_NE(last_error().find("not started"), std::string::npos) << last_error();
  ASSERT_EQ(gk_device_start(device), GK_OK);
  // Arguments.
  EXPECT_EQ(gk_device_push_samples(nullptr, GK_SIDE_LEFT, 0, units, 18), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_push_samples(device, static_cast<gk_side>(7), 0, units, 18),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_push_samples(device, GK_SIDE_RIGHT, 0, units, 18), GK_ERROR_NOT_FOUND);
  EXPECT_NE(last_error().find("right"), std::string::npos) << last_error();
  EXPECT_EQ(gk_device_push_samples(device, GK_SIDE_LEFT, 0, nullptr, 18),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_push_samples(device, GK_SIDE_LEFT, 0, units, 0), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_push_samples(device, GK_SIDE_LEFT, 0, units, 19), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("unit_count 19"), std::string::npos) << last_error();
  EXPECT_EQ(gk_device_push_samples(device, GK_SIDE_LEFT, -5, units, 18), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("negative"), std::string::npos) << last_error();
  gk_frame f = new_frame();
  EXPECT_EQ(gk_device_get_latest_frame(device, GK_SIDE_LEFT, &f), GK_ERROR_TIMEOUT);

  // Engine-set flags on input are ignored: the first frame has no orientation yet.
  for (gk_unit_sample &u : units) u.flags = GK_UNIT_FLAG_ORIENTATION_VALID | GK_UNIT_FLAG_AT_REST;
  ASSERT_EQ(gk_device_push_samples(device, GK_SIDE_LEFT, 10'000, units, 18), GK_OK) << last_error();
  ASSERT_EQ(gk_device_get_latest_frame(device, GK_SIDE_LEFT, &f), GK_OK);
  EXPECT_EQ(f.units[0].flags & GK_UNIT_FLAG_ORIENTATION_VALID, 0u);
  resting_units(units);
  ASSERT_EQ(gk_device_push_samples(device, GK_SIDE_LEFT, 20'000, units, 18), GK_OK);
  ASSERT_EQ(gk_device_get_latest_frame(device, GK_SIDE_LEFT, &f), GK_OK);
  EXPECT_EQ(f.index, 2u);
  EXPECT_NE(f.units[0].flags & GK_UNIT_FLAG_ORIENTATION_VALID, 0u);
  EXPECT_EQ(f.units[0].flags & GK_UNIT_FLAG_UNCALIBRATED, 0u);  // the samples are calibrated
  const gk_frame before = f;

  const auto refused = [&](int64_t t_us, const gk_unit_sample(&in)[GK_UNITS_PER_SIDE],
                           std::initializer_list<const char *> words) {
    EXPECT_EQ(gk_device_push_samples(device, GK_SIDE_LEFT, t_us, in, 18),
              GK_ERROR_INVALID_ARGUMENT);
    const std::string message = last_error();
    for (const char *w : words) EXPECT_NE(message.find(w), std::string::npos) << message;
    gk_frame now = new_frame();
    ASSERT_EQ(gk_device_get_latest_frame(device, GK_SIDE_LEFT, &now), GK_OK);
    EXPECT_EQ(now.index, before.index) << "a refused frame changed the latest frame";
    EXPECT_EQ(std::memcmp(now.units, before.units, sizeof now.units), 0);
  };
  // Time going backwards, or standing still.
  refused(15'000, units, {"left side", "15000", "20000"});
  refused(20'000, units, {"left side", "20000", "not after"});
  // Non-finite values, naming the unit.
  gk_unit_sample bad[GK_UNITS_PER_SIDE];
  resting_units(bad);
  bad[GK_SEGMENT_INDEX_DISTAL].gyro_rad_s[1] = std::numeric_limits<float>::quiet_NaN();
  refused(30'000, bad, {"left side", "index_distal", "gyro_rad_s[1]", "30000"});
  resting_units(bad);
  bad[GK_SEGMENT_FOREARM].accel_m_s2[0] = std::numeric_limits<float>::infinity();
  refused(30'000, bad, {"forearm", "accel_m_s2[0]"});
  resting_units(bad);
  bad[GK_SEGMENT_LITTLE_DISTAL].mag_uT[2] = -std::numeric_limits<float>::infinity();
  refused(30'000, bad, {"little_distal", "mag_uT[2]"});
  resting_units(bad);
  bad[GK_SEGMENT_HAND].flags = 1u << 20;
  refused(30'000, bad, {"hand", "flag"});
  // The refused frames consumed nothing: the next good one follows the last accepted.
  ASSERT_EQ(gk_device_push_samples(device, GK_SIDE_LEFT, 30'000, units, 18), GK_OK);
  ASSERT_EQ(gk_device_get_latest_frame(device, GK_SIDE_LEFT, &f), GK_OK);
  EXPECT_EQ(f.index, 3u);
  gk_stats stats{};
  stats.struct_size = sizeof stats;
  ASSERT_EQ(gk_device_get_stats(device, GK_SIDE_LEFT, &stats), GK_OK);
  EXPECT_EQ(stats.frames, 3u);

  // A missing unit's values are not looked at; short frames miss the rest.
  resting_units(bad);
  bad[GK_SEGMENT_THUMB_DISTAL].flags = GK_UNIT_FLAG_MISSING;
  bad[GK_SEGMENT_THUMB_DISTAL].gyro_rad_s[0] = std::numeric_limits<float>::quiet_NaN();
  ASSERT_EQ(gk_device_push_samples(device, GK_SIDE_LEFT, 40'000, bad, 18), GK_OK) << last_error();
  ASSERT_EQ(gk_device_get_latest_frame(device, GK_SIDE_LEFT, &f), GK_OK);
  EXPECT_NE(f.units[GK_SEGMENT_THUMB_DISTAL].flags & GK_UNIT_FLAG_MISSING, 0u);
  EXPECT_EQ(f.units[GK_SEGMENT_THUMB_DISTAL].flags & GK_UNIT_FLAG_ORIENTATION_VALID, 0u);
  EXPECT_NE(f.units[GK_SEGMENT_THUMB_PROXIMAL].flags & GK_UNIT_FLAG_ORIENTATION_VALID, 0u);
  ASSERT_EQ(gk_device_push_samples(device, GK_SIDE_LEFT, 50'000, units, 3), GK_OK);
  ASSERT_EQ(gk_device_get_latest_frame(device, GK_SIDE_LEFT, &f), GK_OK);
  EXPECT_EQ(f.unit_count, 3u);
  EXPECT_NE(f.units[GK_SEGMENT_HAND].flags & GK_UNIT_FLAG_ORIENTATION_VALID, 0u);
  EXPECT_NE(f.units[GK_SEGMENT_THUMB_METACARPAL].flags & GK_UNIT_FLAG_MISSING, 0u);
  // Caller-known flags pass through.
  resting_units(bad);
  bad[GK_SEGMENT_HAND].flags = GK_UNIT_FLAG_UNCALIBRATED | GK_UNIT_FLAG_STALE;
  ASSERT_EQ(gk_device_push_samples(device, GK_SIDE_LEFT, 60'000, bad, 18), GK_OK);
  ASSERT_EQ(gk_device_get_latest_frame(device, GK_SIDE_LEFT, &f), GK_OK);
  EXPECT_NE(f.units[GK_SEGMENT_HAND].flags & GK_UNIT_FLAG_UNCALIBRATED, 0u);
  EXPECT_NE(f.units[GK_SEGMENT_HAND].flags & GK_UNIT_FLAG_STALE, 0u);

  // What a feed cannot do.
  EXPECT_EQ(gk_calibration_start(device, GK_CALIBRATION_SENSORS, 0), GK_ERROR_BAD_STATE);
  EXPECT_NE(last_error().find("feed://"), std::string::npos) << last_error();
  EXPECT_EQ(gk_calibration_start(device, GK_CALIBRATION_GYRO_BIAS, 0), GK_ERROR_BAD_STATE);
  EXPECT_EQ(gk_device_record_start(device, "/tmp/gk_feed_never.gkrec"), GK_ERROR_BAD_STATE);
  EXPECT_EQ(gk_device_start(device), GK_ERROR_BAD_STATE);  // already started
}

TEST_F(FeedApi, OnlyFeedDevicesTakeSamples) {
  gk_device *sim = open("sim://?realtime=0&side=right");
  ASSERT_NE(sim, nullptr);
  ASSERT_EQ(gk_device_start(sim), GK_OK);
  gk_unit_sample units[GK_UNITS_PER_SIDE];
  resting_units(units);
  EXPECT_EQ(gk_device_push_samples(sim, GK_SIDE_RIGHT, 0, units, 18), GK_ERROR_BAD_STATE);
  EXPECT_NE(last_error().find("not a feed:// device"), std::string::npos) << last_error();
}

TEST_F(FeedApi, BadFeedUrisAreRefusedWithTheReason) {
  const struct {
    const char *uri;
    const char *word;
  } cases[] = {
      {"feed://?side=middle", "side=middle"}, {"feed://?rate=0", "rate=0"},
      {"feed://?rate=fast", "rate"},          {"feed://?baud=9600", "baud"},
      {"feed://somewhere", "no path"},
  };
  for (const auto &c : cases) {
    gk_device *d = nullptr;
    EXPECT_EQ(gk_device_open(&d, c.uri), GK_ERROR_INVALID_ARGUMENT) << c.uri;
    EXPECT_EQ(d, nullptr);
    EXPECT_NE(last_error().find(c.word), std::string::npos) << c.uri << ": " << last_error();
  }
  gk_device *d = open("feed://");
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(gk_device_has_side(d, GK_SIDE_LEFT), 1);
  EXPECT_EQ(gk_device_has_side(d, GK_SIDE_RIGHT), 1);
  gk_glove_info info{};
  info.struct_size = sizeof info;
  ASSERT_EQ(gk_device_get_glove_info(d, GK_SIDE_RIGHT, &info), GK_OK);
  EXPECT_FLOAT_EQ(info.rate_hz, 100.0f);  // the default
}

TEST_F(FeedApi, TwoSidesPushedFromTwoThreads) {
  // Each side's pushes are serialised by that side; the sides share the pose tracker.
  gk_device *device = open("feed://?side=both&rate=200");
  ASSERT_NE(device, nullptr);
  ASSERT_EQ(gk_device_start(device), GK_OK);
  std::atomic<int> failures{0};
  const auto pusher = [&](gk_side side) {
    gk_unit_sample units[GK_UNITS_PER_SIDE];
    resting_units(units);
    for (int i = 0; i < 400; ++i) {
      if (gk_device_push_samples(device, side, i * 5'000, units, 18) != GK_OK) ++failures;
    }
  };
  std::thread left(pusher, GK_SIDE_LEFT);
  std::thread right(pusher, GK_SIDE_RIGHT);
  gk_frame f = new_frame();
  for (int i = 0; i < 50; ++i) gk_device_get_latest_frame(device, GK_SIDE_LEFT, &f);
  left.join();
  right.join();
  EXPECT_EQ(failures.load(), 0);
  for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    ASSERT_EQ(gk_device_get_latest_frame(device, side, &f), GK_OK);
    EXPECT_EQ(f.index, 400u);
    EXPECT_EQ(f.device_time_us, 399 * 5'000);
  }
}

}  // namespace
