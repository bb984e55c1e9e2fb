// SPDX-License-Identifier: Apache-2.0
// The re-centre math (skeleton/recentre.hpp) on the simulator's true orientations: the answer is
// exact on error-free input, and each refusal names its side and unit. The figure on realistic
// sensors comes from gk_eval_recentre (tests/eval/recentre_eval.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <string>

#include "sim/glove_sim.hpp"
#include "skeleton/recentre.hpp"
#include "skeleton/solver.hpp"
#include "support/quat_angle.hpp"
#include "support/true_calibration.hpp"

namespace {

using namespace gk::skeleton;

constexpr double kDeg = std::numbers::pi / 180.0;

using gk::test::angle_between;

gk::sim::SimConfig config(double heading_deg, std::uint64_t seed) {
  gk::sim::SimConfig c;
  c.seed = seed;
  c.motion = gk::sim::MotionKind::Calibration;  // starts with the N-pose held
  c.motion_duration_s = 20.0;
  c.rate_hz = 50;
  c.realtime = false;
  c.environment.heading_deg = heading_deg;
  return c;
}

using gk::test::true_calibration;

using Edit = void (*)(double t_s, std::array<Eigen::Quaterniond, kSegmentCount> &q);

/// Streams @p sim's true unit orientations from @p t0_s for @p duration_s into @p r.
void stream(const gk::sim::GloveSim &sim, Recentre &r, double t0_s, double duration_s,
            Edit edit = nullptr) {
  auto frame = std::make_unique<gk::sim::SideFrame>();
  std::array<Eigen::Quaterniond, kSegmentCount> q{};
  std::array<bool, kSegmentCount> valid{};
  valid.fill(true);
  for (double t = t0_s; t < t0_s + duration_s; t += 0.02) {
    sim.truth_at(t, *frame);
    for (std::size_t s = 0; s < kSegmentCount; ++s) q[s] = frame->units[s].q_world_from_imu;
    if (edit != nullptr) edit(t - t0_s, q);
    r.add(sim.side(), t, q, valid);
  }
}

TEST(SkeletonRecentre, TurnsTheBodyFrameToTheNewHeadingKeepingUpAndMountings) {
  for (const std::uint64_t seed : {1u, 2u, 3u}) {
    // Calibrated facing 35 deg; the user now faces 80 deg (and, for seed 3, -60 deg).
    const double new_heading_deg = seed == 3 ? -60.0 : 80.0;
    const gk::sim::GloveSim old_left(config(35.0, seed), Side::Left);
    const gk::sim::GloveSim old_right(config(35.0, seed), Side::Right);
    const gk::sim::GloveSim left(config(new_heading_deg, seed), Side::Left);
    const gk::sim::GloveSim right(config(new_heading_deg, seed), Side::Right);
    const Model &ml = left.model();
    const Model &mr = right.model();
    Recentre r({&ml, &mr}, {true_calibration(old_left), true_calibration(old_right)});
    EXPECT_FALSE(r.complete());
    stream(left, r, 1.0, 1.0);
    EXPECT_FALSE(r.complete());  // the right side has not been seen
    stream(right, r, 1.0, 1.0);
    ASSERT_TRUE(r.complete());
    const RecentreResult res = r.finish();
    ASSERT_TRUE(res.ok) << res.message;
    EXPECT_NEAR(res.heading_change_rad,
                std::remainder((new_heading_deg - 35.0) * kDeg, 2 * std::numbers::pi), 0.05 * kDeg);
    for (const gk::sim::GloveSim *sim : {&left, &right}) {
      const auto sd = static_cast<std::size_t>(sim->side());
      ASSERT_TRUE(res.side_used[sd]);
      EXPECT_LT(angle_between(res.calibration[sd].q_world_from_body, sim->q_world_from_body()),
                0.05 * kDeg)
          << "seed " << seed << " " << side_name(sim->side());
      const SideCalibration before = true_calibration(*sim);
      for (std::size_t s = 0; s < kSegmentCount; ++s) {
        EXPECT_EQ(res.calibration[sd].q_segment_from_imu[s].coeffs(),
                  before.q_segment_from_imu[s].coeffs());
      }
      for (const RecentreUnit &u : res.units[sd]) {
        EXPECT_TRUE(u.used);
        EXPECT_LT(u.spread_rad, 0.5 * kDeg);  // the N-pose hold is still
      }
    }
  }
}

TEST(SkeletonRecentre, LeavesASideWithoutCalibrationAloneAndRefusesWithoutAny) {
  const gk::sim::GloveSim old_right(config(35.0, 1), Side::Right);
  const gk::sim::GloveSim right(config(80.0, 1), Side::Right);
  const Model &m = right.model();
  {
    Recentre r({nullptr, &m}, {std::nullopt, true_calibration(old_right)});
    stream(right, r, 1.0, 1.0);
    ASSERT_TRUE(r.complete());
    const RecentreResult res = r.finish();
    ASSERT_TRUE(res.ok) << res.message;
    EXPECT_FALSE(res.side_used[0]);
    EXPECT_NEAR(res.heading_change_rad, 45.0 * kDeg, 0.05 * kDeg);
  }
  {
    Recentre r({nullptr, &m}, {std::nullopt, std::nullopt});
    stream(right, r, 1.0, 1.0);
    EXPECT_FALSE(r.complete());
    const RecentreResult res = r.finish();
    EXPECT_FALSE(res.ok);
    EXPECT_NE(res.message.find("no pose calibration yet"), std::string::npos) << res.message;
  }
}

TEST(SkeletonRecentre, RefusesAMovingUnitNamingItWithTheFigure) {
  const gk::sim::GloveSim old_right(config(35.0, 2), Side::Right);
  const gk::sim::GloveSim right(config(80.0, 2), Side::Right);
  const Model &m = right.model();
  Recentre r({nullptr, &m}, {std::nullopt, true_calibration(old_right)});
  // The forearm swings 10 deg about its long axis during the second.
  stream(right, r, 1.0, 1.0, [](double t_s, std::array<Eigen::Quaterniond, kSegmentCount> &q) {
    auto &fa = q[static_cast<std::size_t>(Segment::Forearm)];
    fa = fa * Eigen::Quaterniond(Eigen::AngleAxisd(10.0 * kDeg * t_s, Eigen::Vector3d::UnitZ()));
  });
  const RecentreResult res = r.finish();
  EXPECT_FALSE(res.ok);
  EXPECT_NE(res.message.find("right side, unit forearm: moved 9."), std::string::npos)
      << res.message;
  EXPECT_EQ(res.message.find("upper_arm"), std::string::npos) << res.message;
}

TEST(SkeletonRecentre, RefusesArmsThatDoNotHang) {
  // The forward pose of the calibration motion (arms straight forward) is 90 deg from hanging.
  const gk::sim::GloveSim old_left(config(35.0, 1), Side::Left);
  const gk::sim::GloveSim left(config(80.0, 1), Side::Left);
  const Model &m = left.model();
  Recentre r({&m, nullptr}, {true_calibration(old_left), std::nullopt});
  double t_forward = -1.0;
  for (const gk::sim::MotionPhase &p : left.motion().phases()) {
    if (p.label == "forward_pose") t_forward = p.t_begin_s + 0.5;
  }
  ASSERT_GT(t_forward, 0.0);
  stream(left, r, t_forward, 1.0);
  const RecentreResult res = r.finish();
  EXPECT_FALSE(res.ok);
  EXPECT_NE(res.message.find("left side, unit upper_arm: 90 deg from hanging"), std::string::npos)
      << res.message;
}

TEST(SkeletonRecentre, RefusesBadParams) {
  RecentreParams p;
  p.duration_s = 0.0;
  EXPECT_EQ(validate(p).value_or(""), "duration_s must be finite and positive");
  p = RecentreParams{};
  p.world_up = Eigen::Vector3d(0.0, 0.0, 2.0);
  EXPECT_TRUE(validate(p).has_value());
  EXPECT_THROW(Recentre({nullptr, nullptr}, {std::nullopt, std::nullopt}, p),
               std::invalid_argument);
}

}  // namespace
