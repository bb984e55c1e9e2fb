// SPDX-License-Identifier: Apache-2.0
// Benchmarks of the pose history (gk_device_get_pose_at's engine): the stream thread's cost per
// frame (the gyro rates and the push) and a lookup between frames and ahead of the newest, on the
// simulator's true poses of the default motion at 100 Hz with its measured-like unit rates.
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "device/pose_history.hpp"
#include "sim/glove_sim.hpp"

namespace {

using gk::device::HandPose;
using gk::device::PoseHistory;

struct Recorded {
  std::vector<HandPose> poses;
  std::vector<gk::device::Frame> frames;
  std::unique_ptr<gk::sim::GloveSim> sim;
};

const Recorded &recorded() {
  static const Recorded r = [] {
    Recorded out;
    gk::sim::SimConfig c;
    c.realtime = false;
    out.sim = std::make_unique<gk::sim::GloveSim>(c, gk::skeleton::Side::Right);
    gk::sim::SideFrame f;
    for (int i = 0; i < 1000; ++i) {
      out.sim->next_frame(f);
      HandPose p;
      p.side = GK_SIDE_RIGHT;
      p.t_ns = static_cast<std::int64_t>(f.t_s * 1e9);
      p.flags = GK_POSE_FLAG_ALL_VALID;
      p.measured_units = (1u << gk::skeleton::kSegmentCount) - 1;
      gk::device::Frame frame;
      for (std::size_t j = 0; j < gk::skeleton::kJointCount; ++j) {
        p.joints[j].p_body_joint_m = f.pose.p_body_joint_m[j];
        p.joints[j].q_body_from_joint = f.pose.q_body_from_joint[j];
        p.joints[j].valid = true;
      }
      for (std::size_t s = 0; s < gk::skeleton::kSegmentCount; ++s) {
        frame.units[s].flags = GK_UNIT_FLAG_ORIENTATION_VALID;
        frame.units[s].q_world_from_imu = f.units[s].q_world_from_imu;
        frame.units[s].gyro_rad_s = f.units[s].sample.gyro_rad_s;
      }
      out.poses.push_back(p);
      out.frames.push_back(frame);
    }
    return out;
  }();
  return r;
}

void BM_PoseHistoryPushWithGyroRates(benchmark::State &state) {
  const Recorded &r = recorded();
  auto history = std::make_unique<PoseHistory>();
  gk::device::JointRates rates;
  std::size_t i = 0;
  std::int64_t shift = 0;
  for (auto _ : state) {
    HandPose pose = r.poses[i];
    pose.t_ns += shift;  // keeps time increasing when the recording wraps
    gk::device::gyro_joint_rates(r.frames[i], pose, r.sim->model(), r.sim->q_world_from_body(),
                                 rates);
    history->push(pose, rates);
    if (++i == r.poses.size()) {
      i = 0;
      shift += r.poses.back().t_ns + 10'000'000;
    }
  }
}
BENCHMARK(BM_PoseHistoryPushWithGyroRates);

void BM_PoseHistoryAt(benchmark::State &state) {
  const Recorded &r = recorded();
  auto history = std::make_unique<PoseHistory>();
  gk::device::JointRates rates;
  for (std::size_t i = 0; i < PoseHistory::kCapacity; ++i) {
    gk::device::gyro_joint_rates(r.frames[i], r.poses[i], r.sim->model(),
                                 r.sim->q_world_from_body(), rates);
    history->push(r.poses[i], rates);
  }
  const std::int64_t newest = r.poses[PoseHistory::kCapacity - 1].t_ns;
  // 0: between the two newest frames; 1: 20 ms ahead of the newest.
  const std::int64_t t_ns = state.range(0) == 0 ? newest - 4'000'000 : newest + 20'000'000;
  HandPose out;
  gk::device::HandVelocity velocity;
  for (auto _ : state) {
    benchmark::DoNotOptimize(history->at(t_ns, out, &velocity));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_PoseHistoryAt)->Arg(0)->Arg(1);

}  // namespace
