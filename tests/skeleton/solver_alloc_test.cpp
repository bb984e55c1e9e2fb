// SPDX-License-Identifier: Apache-2.0
// Proves that Solver::solve() and PoseCalibration::add() never allocate (STYLE.md practice 8):
// this program replaces the global operator new (support/alloc_counter.cpp) and counts calls.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>

#include "skeleton/pose_calibration.hpp"
#include "skeleton/solver.hpp"
#include "support/alloc_counter.hpp"

namespace {

using namespace gk::skeleton;

TEST(SkeletonAlloc, SolveAndPoseCalibrationAddNeverAllocate) {
  const Model model = Model::build(Side::Left);
  Solver solver(model);
  auto out = std::make_unique<SolveResult>();
  auto pc = std::make_unique<PoseCalibration>();
  auto data = std::make_unique<Data>();
  SolverInput in;
  std::array<Eigen::Vector3d, kSegmentCount> gyro{};
  JointAngles q;
  const long before = gk::test::allocations_total();
  for (int i = 0; i < 1000; ++i) {
    const double t = 0.01 * i;
    in.t_ns = 10'000'000 * static_cast<std::int64_t>(i);
    q[Dof::IndexPipFlexion] = 0.5 + 0.4 * std::sin(t);
    q[Dof::ShoulderElevation] = -0.5 + 0.3 * std::cos(t);
    forward_kinematics(model, q, *data);
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      in.q_world_from_imu[s] = data->q_body_from_segment[s];
      in.valid[s] = (i + static_cast<int>(s)) % 17 != 0;  // missing units take the other paths
      in.heading_disturbed[s] = (i + static_cast<int>(s)) % 5 == 0;  // and heading offsets
      gyro[s] = Eigen::Vector3d(0.0, 0.0, 0.4 * std::cos(t));
    }
    if (i % 50 == 0) {
      in.q_world_from_imu[3].coeffs().setConstant(std::numeric_limits<double>::quiet_NaN());
    }
    solver.solve(in, *out);
    pc->add(Side::Left, t, in.q_world_from_imu, gyro, in.valid);
  }
  EXPECT_EQ(gk::test::allocations_total() - before, 0);
  EXPECT_TRUE(std::isfinite(out->q[Dof::IndexPipFlexion]));
}

}  // namespace
