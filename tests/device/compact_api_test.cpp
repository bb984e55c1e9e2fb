// SPDX-License-Identifier: Apache-2.0
// Compact mode through the C API on the simulated glove (sim://?mode=compact): the engine asks
// for it after the hello, the frames carry the glove's own orientations (the simulator runs the
// firmware's code, so they are the firmware's on-device QEKF output: a second gk_sim from the same
// URI gives the same frames, against which what the engine received is compared, and its ground
// truth, against which the poses are), the pose calibration and the solver run on them, and what
// compact mode cannot do is refused with a message that says so.
//
// The engine's unit orientations against the frames the glove sent: the same Q14 numbers, so
// only float arithmetic (~1e-7 rad) separates them; bound 1.3e-4 rad, the wire's quantisation
// (each quaternion component rounded by at most 0.5 / 16384 = 3.05e-5: 2 * asin(2 * 3.05e-5) =
// 1.22e-4 rad), which a frame decoded otherwise than sent would exceed.
// The poses against the truth: the on-device filter's orientation error (firmware/README.md
// "Figures": the firmware's compact mode on its own calibrated units) sets them, not the wire.
// Joint angles are read from two units' orientations, fingertips hang about 0.8 m from the
// shoulder at the end of 7 joints in series; the bounds below are the figures this test prints
// at seed 3 with a margin of about 1.5 (before issue 21 the simulator sent the true orientations
// and the bounds were the quantisation's: rms 4.9e-4 rad, worst 6e-3 rad, fingertip 3 mm; it
// printed rms 1.38e-4, worst 1.16e-3 rad, 0.30 mm). Raw mode through the same engine has 8 mm
// (tests/api/pose_test.cpp).
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include "protocol/gk_protocol.h"

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace {

constexpr double kUnitBoundRad = 1.3e-4;  // against the frames sent
// Printed at seed 3 over the first 300 poses: rms 2.50e-3 rad, worst 1.07e-2 rad, fingertip
// 8.4 mm; unit orientations within 3.9e-2 rad of the truth (the filter's own error, not bounded
// here: the poses are).
constexpr double kJointRmsBoundRad = 4e-3;
constexpr double kJointBoundRad = 1.4e-2;
constexpr double kTipBoundM = 13e-3;

class CompactApi : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(gk_init(nullptr), GK_OK); }
  void TearDown() override {
    if (device_ != nullptr) {
      gk_device_set_frame_callback(device_, nullptr, nullptr);
      gk_device_set_pose_callback(device_, nullptr, nullptr);
      EXPECT_EQ(gk_device_close(device_), GK_OK);
    }
    ASSERT_EQ(gk_shutdown(), GK_OK);
  }
  gk_device *device_ = nullptr;
};

std::string last_error() { return gk_last_error_message(); }

double angle_rad(const float *a, const float *b) {
  // The rotation between the two from its vector and scalar parts (exact 0 for equal ones).
  const double aw = a[0], ax = a[1], ay = a[2], az = a[3];
  const double bw = b[0], bx = b[1], by = b[2], bz = b[3];
  const double rw = aw * bw + ax * bx + ay * by + az * bz;
  const double rx = aw * bx - ax * bw - ay * bz + az * by;
  const double ry = aw * by + ax * bz - ay * bw - az * bx;
  const double rz = aw * bz - ax * by + ay * bx - az * bw;
  return 2.0 * std::atan2(std::sqrt(rx * rx + ry * ry + rz * rz), std::abs(rw));
}

struct Collected {
  std::mutex mutex;
  std::map<std::uint64_t, std::array<std::array<float, 4>, GK_UNITS_PER_SIDE>> q_by_index;
  std::map<std::uint64_t, gk_hand_pose> poses_by_index;
  std::atomic<std::uint64_t> poses{0};
  std::atomic<std::uint64_t> bad_flags{0};
};

void on_frame(gk_device *, const gk_frame *f, void *payload) {
  auto &c = *static_cast<Collected *>(payload);
  std::array<std::array<float, 4>, GK_UNITS_PER_SIDE> q{};
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    const gk_unit_sample &s = f->units[u];
    const std::uint32_t want = GK_UNIT_FLAG_NO_SENSOR_DATA | GK_UNIT_FLAG_ORIENTATION_VALID;
    if ((s.flags & want) != want || (s.flags & GK_UNIT_FLAG_UNCALIBRATED) != 0 ||
        s.accel_m_s2[2] != 0.0f || s.gyro_rad_s[0] != 0.0f || s.mag_uT[1] != 0.0f) {
      c.bad_flags.fetch_add(1);
    }
    std::copy_n(s.q_world_from_imu, 4, q[u].begin());
  }
  std::lock_guard lock(c.mutex);
  c.q_by_index[f->index] = q;
}

void on_pose(gk_device *, const gk_hand_pose *p, void *payload) {
  auto &c = *static_cast<Collected *>(payload);
  {
    std::lock_guard lock(c.mutex);
    c.poses_by_index[p->index] = *p;
  }
  c.poses.fetch_add(1);
}

TEST_F(CompactApi, PosesFollowTheSimulatorTruthWithinTheQuantisationBound) {
  // 50 Hz, the paper's rate over 115200 baud; the pose calibration's holds end 8.5 s in.
  const std::string uri = "sim://?realtime=0&seed=3&side=right&rate=50&mode=compact";
  ASSERT_EQ(gk_device_open(&device_, uri.c_str()), GK_OK) << last_error();
  Collected c;
  ASSERT_EQ(gk_device_set_frame_callback(device_, on_frame, &c), GK_OK);
  ASSERT_EQ(gk_device_set_pose_callback(device_, on_pose, &c), GK_OK);
  ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH),
            GK_OK)
      << last_error();
  ASSERT_EQ(gk_device_start(device_), GK_OK) << last_error();
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (c.poses.load() < 300 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(gk_device_stop(device_), GK_OK);
  ASSERT_EQ(gk_device_set_frame_callback(device_, nullptr, nullptr), GK_OK);
  ASSERT_EQ(gk_device_set_pose_callback(device_, nullptr, nullptr), GK_OK);
  ASSERT_GE(c.poses.load(), 300u) << "no poses: the pose calibration did not finish";
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  ASSERT_EQ(gk_calibration_get_report(device_, &report), GK_OK);
  EXPECT_EQ(report.ok, 1u) << report.message;
  EXPECT_EQ(c.bad_flags.load(), 0u) << "compact frames must carry orientations and no samples";
  gk_stats stats{};
  stats.struct_size = sizeof stats;
  ASSERT_EQ(gk_device_get_stats(device_, GK_SIDE_RIGHT, &stats), GK_OK);
  EXPECT_EQ(stats.framing_errors, 0u);
  EXPECT_EQ(stats.frames_lost, 0u);

  gk_sim *sim = nullptr;
  ASSERT_EQ(gk_sim_open(&sim, uri.c_str()), GK_OK) << last_error();
  std::vector<std::uint8_t> buffer(4096);
  std::uint32_t len = 0;
  ASSERT_EQ(gk_sim_hello(sim, GK_SIDE_RIGHT, buffer.data(), 4096, &len), GK_OK);
  auto truth = std::make_unique<gk_sim_truth>();
  gk_proto_decoder decoder;
  gk_proto_decoder_init(&decoder);
  double worst_unit = 0.0, worst_unit_truth = 0.0, worst_joint = 0.0, worst_tip = 0.0,
         sum2_joint = 0.0;
  std::uint32_t worst_dof = 0;
  float worst_dof_truth = 0.0f;
  std::size_t units = 0, joints = 0, tips = 0;
  std::lock_guard lock(c.mutex);
  ASSERT_FALSE(c.q_by_index.empty());
  // The frames up to the 300th pose, whatever more arrived before the stop: the stream runs
  // faster than real time, so how many frames follow depends on the machine's load, and the
  // worst error over a longer run is larger (1.07e-2 rad over 8300 frames, 1.57e-2 over 11400).
  ASSERT_GE(c.poses_by_index.size(), 300u);
  const std::uint64_t last_index = std::next(c.poses_by_index.begin(), 299)->first;
  for (std::uint64_t index = 1; index <= last_index; ++index) {
    truth->struct_size = sizeof(gk_sim_truth);
    ASSERT_EQ(gk_sim_next_frame(sim, GK_SIDE_RIGHT, buffer.data(), 4096, &len, truth.get()), GK_OK);
    const auto q = c.q_by_index.find(index);
    ASSERT_NE(q, c.q_by_index.end()) << "frame " << index << " missing";
    const std::uint8_t *bytes = buffer.data();
    std::size_t left = len;
    gk_proto_packet sent{};
    ASSERT_TRUE(gk_proto_decoder_next(&decoder, &bytes, &left, &sent));
    ASSERT_EQ(sent.type, GK_PROTO_PKT_COMPACT_SAMPLES);
    for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u, ++units) {
      float q_sent[4];
      for (int k = 0; k < 4; ++k) {
        q_sent[k] = static_cast<float>(sent.body.compact.units[u].q_nav_from_imu_q14[k]) /
                    static_cast<float>(GK_PROTO_Q14_ONE);
      }
      worst_unit = std::max(worst_unit, angle_rad(q->second[u].data(), q_sent));
      worst_unit_truth = std::max(worst_unit_truth,
                                  angle_rad(q->second[u].data(), truth->units[u].q_world_from_imu));
    }
    const auto p = c.poses_by_index.find(index);
    if (p == c.poses_by_index.end()) continue;
    EXPECT_EQ(p->second.flags & GK_POSE_FLAG_ALL_VALID, GK_POSE_FLAG_ALL_VALID);
    for (std::size_t d = 0; d < GK_DOF_COUNT; ++d, ++joints) {
      const double e = std::abs(p->second.joint_angles_rad[d] - truth->joint_angles_rad[d]);
      sum2_joint += e * e;
      if (e > worst_joint) {
        worst_joint = e;
        worst_dof = static_cast<std::uint32_t>(d);
        worst_dof_truth = truth->joint_angles_rad[d];
      }
    }
    for (const gk_joint j : {GK_JOINT_THUMB_TIP, GK_JOINT_INDEX_TIP, GK_JOINT_MIDDLE_TIP,
                             GK_JOINT_RING_TIP, GK_JOINT_LITTLE_TIP}) {
      double e2 = 0.0;
      for (int a = 0; a < 3; ++a) {
        const double e = p->second.joints[j].position_m[a] - truth->joints[j].position_m[a];
        e2 += e * e;
      }
      worst_tip = std::max(worst_tip, std::sqrt(e2));
      ++tips;
    }
  }
  gk_sim_close(sim);
  ASSERT_GT(joints, 0u);
  const double rms_joint = std::sqrt(sum2_joint / static_cast<double>(joints));
  std::printf(
      "compact mode: worst unit orientation %.2e rad from the frames sent, %.2e rad from the "
      "truth, over %zu; joint angles rms %.2e rad, "
      "worst %.2e rad (%s at %.3f rad) over %zu; worst fingertip %.3f mm over %zu\n",
      worst_unit, worst_unit_truth, units, rms_joint, worst_joint, gk_dof_name(worst_dof),
      static_cast<double>(worst_dof_truth), joints, worst_tip * 1e3, tips);
  EXPECT_LT(worst_unit, kUnitBoundRad);
  EXPECT_LT(rms_joint, kJointRmsBoundRad);
  EXPECT_LT(worst_joint, kJointBoundRad);
  EXPECT_LT(worst_tip, kTipBoundM);
}

TEST_F(CompactApi, SensorAndGyroBiasCalibrationAreRefusedWithAMessageThePoseCalibrationIsNot) {
  ASSERT_EQ(gk_device_open(&device_, "sim://?realtime=0&side=left&mode=compact"), GK_OK)
      << last_error();
  for (const gk_calibration_kind kind : {GK_CALIBRATION_SENSORS, GK_CALIBRATION_GYRO_BIAS}) {
    EXPECT_EQ(gk_calibration_start(device_, kind, 0), GK_ERROR_BAD_STATE);
    const std::string why = last_error();
    EXPECT_NE(why.find("compact frames"), std::string::npos) << why;
    EXPECT_NE(why.find("no raw samples"), std::string::npos) << why;
    EXPECT_NE(why.find("without mode=compact"), std::string::npos) << why;
    EXPECT_NE(why.find("left glove"), std::string::npos) << why;
  }
  gk_calibration_status st{};
  st.struct_size = sizeof st;
  ASSERT_EQ(gk_calibration_get_status(device_, GK_SIDE_LEFT, &st), GK_OK);
  EXPECT_EQ(st.kind, GK_CALIBRATION_NONE);  // nothing was started
  EXPECT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, 0), GK_OK) << last_error();
  EXPECT_EQ(gk_calibration_cancel(device_), GK_OK);
  EXPECT_EQ(gk_device_close(device_), GK_OK);
  device_ = nullptr;
  // The same glove in raw mode (the default, and spelled out) calibrates.
  for (const char *uri : {"sim://?realtime=0&side=left", "sim://?realtime=0&side=left&mode=raw"}) {
    ASSERT_EQ(gk_device_open(&device_, uri), GK_OK) << last_error();
    EXPECT_EQ(gk_calibration_start(device_, GK_CALIBRATION_GYRO_BIAS, 0), GK_OK) << last_error();
    EXPECT_EQ(gk_calibration_cancel(device_), GK_OK);
    EXPECT_EQ(gk_device_close(device_), GK_OK);
    device_ = nullptr;
  }
}

TEST_F(CompactApi, BadModeValuesAndTransportsWithoutAModeAreRefused) {
  EXPECT_EQ(gk_device_open(&device_, "sim://?mode=fused"), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("mode"), std::string::npos) << last_error();
  EXPECT_EQ(device_, nullptr);
  EXPECT_EQ(gk_device_open(&device_, "serial:///dev/null?mode=quick"), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("mode=quick is not raw or compact"), std::string::npos)
      << last_error();
  // A recording holds the frames it holds.
  EXPECT_EQ(gk_device_open(&device_, "replay:///nonexistent.gkrec?mode=compact"),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("'mode'"), std::string::npos) << last_error();
  EXPECT_EQ(gk_device_open(&device_, "feed://?mode=compact"), GK_ERROR_INVALID_ARGUMENT);
}

TEST_F(CompactApi, ARecordingOfACompactStreamReplaysCompactAndRefusesSensorCalibration) {
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() /
      ("gk_compact_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
       ".gkrec");
  ASSERT_EQ(gk_device_open(&device_, "sim://?realtime=0&side=right&mode=compact&frames=60"), GK_OK)
      << last_error();
  ASSERT_EQ(gk_device_record_start(device_, path.string().c_str()), GK_OK) << last_error();
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  gk_frame f{};
  f.struct_size = sizeof f;
  std::uint64_t last = 0;
  while (gk_device_wait_frame(device_, GK_SIDE_RIGHT, last, 5'000'000'000, &f) == GK_OK) {
    last = f.index;
  }
  EXPECT_EQ(last, 60u);
  ASSERT_EQ(gk_device_stop(device_), GK_OK);
  ASSERT_EQ(gk_device_record_stop(device_), GK_OK);
  ASSERT_EQ(gk_device_close(device_), GK_OK);
  device_ = nullptr;

  const std::string replay = "replay://" + path.string() + "?realtime=0";
  ASSERT_EQ(gk_device_open(&device_, replay.c_str()), GK_OK) << last_error();
  EXPECT_EQ(gk_calibration_start(device_, GK_CALIBRATION_SENSORS, 0), GK_ERROR_BAD_STATE);
  EXPECT_NE(last_error().find("compact frames"), std::string::npos) << last_error();
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  last = 0;
  while (gk_device_wait_frame(device_, GK_SIDE_RIGHT, last, 5'000'000'000, &f) == GK_OK) {
    EXPECT_NE(f.units[GK_SEGMENT_INDEX_DISTAL].flags & GK_UNIT_FLAG_NO_SENSOR_DATA, 0u);
    EXPECT_NE(f.units[GK_SEGMENT_INDEX_DISTAL].flags & GK_UNIT_FLAG_ORIENTATION_VALID, 0u);
    last = f.index;
  }
  EXPECT_EQ(last, 60u);
  std::filesystem::remove(path);
}

}  // namespace
