// SPDX-License-Identifier: Apache-2.0
// Benchmark of the body model's forward kinematics (eqs. 24-25), one side.
#include <benchmark/benchmark.h>

#include "skeleton/model.hpp"

namespace {

void BM_SkeletonForwardKinematics(benchmark::State &state) {
  const gk::skeleton::Model model = gk::skeleton::Model::build(gk::skeleton::Side::Right);
  gk::skeleton::JointAngles q = gk::skeleton::JointAngles::n_pose();
  gk::skeleton::Data data;
  double t = 0.0;
  for (auto _ : state) {
    q[gk::skeleton::Dof::IndexPipFlexion] = 0.5 + 0.1 * (t - static_cast<int>(t));
    t += 0.001;
    gk::skeleton::forward_kinematics(model, q, data);
    benchmark::DoNotOptimize(data.p_body_joint_m[10]);
  }
}
BENCHMARK(BM_SkeletonForwardKinematics);

}  // namespace
