// SPDX-License-Identifier: Apache-2.0
// Joint limits and their two modes (docs/joint-angles.md "Limits and modes"): on every DOF, a joint
// held past its limit turns no other segment by more than its excess, the estimate is continuous
// through a limit, measure mode reports and flags; and the regression of issue 20 item 3 (a small
// shoulder excess plus a disturbed forearm heading threw the elbow between its limits).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>

#include "skeleton/angles.hpp"
#include "skeleton/solver.hpp"
#include "support/quat_angle.hpp"

namespace {

using namespace gk::skeleton;
constexpr double kDeg = std::numbers::pi / 180.0;

using gk::test::angle_between;

// The defaults leave the shoulder unlimited (model.cpp): the tests give it the limits it had
// before 0.9.0 so that every DOF has two limits to cross.
JointLimits test_limits() {
  JointLimits l = JointLimits::defaults();
  l[Dof::ShoulderElevation] = {-150 * kDeg, 90 * kDeg};
  l[Dof::ShoulderAbduction] = {-40 * kDeg, 90 * kDeg};
  l[Dof::ShoulderRotation] = {-175 * kDeg, 15 * kDeg};
  return l;
}

// A relaxed pose well inside every limit: arm half raised, elbow and fingers a little bent.
JointAngles relaxed_pose() {
  JointAngles q;
  q[Dof::ShoulderElevation] = -40 * kDeg;
  q[Dof::ShoulderAbduction] = 10 * kDeg;
  q[Dof::ShoulderRotation] = -60 * kDeg;
  q[Dof::ElbowFlexion] = 50 * kDeg;
  q[Dof::ElbowSupination] = 10 * kDeg;
  q[Dof::WristFlexion] = 10 * kDeg;
  q[Dof::WristDeviation] = -5 * kDeg;
  q[Dof::ThumbCmcFlexion] = 10 * kDeg;
  q[Dof::ThumbCmcAbduction] = 20 * kDeg;
  q[Dof::ThumbMcpFlexion] = 15 * kDeg;
  q[Dof::ThumbIpFlexion] = 10 * kDeg;
  for (int f = 0; f < 4; ++f) {
    const auto base = static_cast<std::size_t>(Dof::IndexMcpFlexion) + 4 * static_cast<size_t>(f);
    q.rad[base + 0] = (20 + 5 * f) * kDeg;
    q.rad[base + 1] = (f - 1.5) * 4 * kDeg;
    q.rad[base + 2] = 30 * kDeg;
    q.rad[base + 3] = 15 * kDeg;
  }
  return q;
}

// Where a joint held @p past_rad past a limit of @p dof goes: the limit with more room and the
// angle there. The room: the projection onto a joint's axes is unique only while the second of
// two (or three) axes stays within +-90 deg (Tait-Bryan), the others within +-180; beyond, the
// same rotation has other angles, and "past the limit" would not be what the solver sees. The
// excess is cut to the room (the elbow supination, 85 deg at its upper limit, has 8 deg below).
struct Past {
  double angle_rad;
  double excess_rad;
  bool upper;
};
Past past_limit(const Model &model, Dof dof, double past_rad) {
  const JointLimit &l = model.limits()[dof];
  const SegmentInfo &joint = model.segment(model.dof_segment(dof));
  const double reach = joint.dof_count >= 2 && joint.dof[1] == dof ? 88 * kDeg : 170 * kDeg;
  const double room_up = reach - l.upper_rad;
  const double room_down = reach + l.lower_rad;
  if (room_up >= std::min(past_rad, room_down)) {
    const double x = std::min(past_rad, room_up);
    return {l.upper_rad + x, x, true};
  }
  const double x = std::min(past_rad, room_down);
  return {l.lower_rad - x, x, false};
}

void input_from_truth(const Data &truth, std::int64_t t_ns, SolverInput &in) {
  in.t_ns = t_ns;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    in.q_world_from_imu[s] = truth.q_body_from_segment[s];
    in.valid[s] = true;
    in.heading_disturbed[s] = false;
  }
}

SolverParams mode_params(LimitMode mode) {
  SolverParams p;
  p.limit_mode = mode;
  return p;
}

// The DOFs from the shoulder down to segment @p s (its joint and every ancestor's).
template <typename F>
void for_chain_dofs(const Model &model, Segment s, F &&f) {
  for (int seg = static_cast<int>(s); seg >= 0;
       seg = model.segment(static_cast<Segment>(seg)).parent) {
    const SegmentInfo &info = model.segment(static_cast<Segment>(seg));
    for (int k = 0; k < info.dof_count; ++k) f(info.dof[static_cast<std::size_t>(k)]);
  }
}

TEST(SkeletonLimits, EveryDefaultRangeContainsThePublishedRange) {
  // The typical ranges (angles.hpp: the AAOS table) in the forward DOFs: every default limit
  // holds them, so motion within the textbook range is never clamped or flagged.
  const JointLimits l = JointLimits::defaults();
  for (int d = 0; d < kDofCount; ++d) {
    const auto dof = static_cast<Dof>(d);
    const JointLimit typical = typical_range(dof, AngleConvention::Forward);
    EXPECT_LE(l[dof].lower_rad, typical.lower_rad + 1e-12) << dof_name(dof);
    EXPECT_GE(l[dof].upper_rad, typical.upper_rad - 1e-12) << dof_name(dof);
  }
  EXPECT_FALSE(validate(l).has_value());
}

TEST(SkeletonLimits, AJointPastItsLimitTurnsNoOtherSegmentByMoreThanItsExcess) {
  for (const Side side : {Side::Left, Side::Right}) {
    const Model model = Model::build(side, {}, test_limits());
    for (int d = 0; d < kDofCount; ++d) {
      const auto dof = static_cast<Dof>(d);
      for (const double past_deg : {2.0, 10.0, 25.0}) {
        const Past p = past_limit(model, dof, past_deg * kDeg);
        const double past = p.excess_rad;
        ASSERT_GE(past, std::min(past_deg, 2.9) * kDeg) << dof_name(dof);
        JointAngles q = relaxed_pose();
        q[dof] = p.angle_rad;
        Data truth;
        forward_kinematics(model, q, truth);
        SolverInput in;
        input_from_truth(truth, 0, in);
        Solver clamp(model, mode_params(LimitMode::Clamp));
        Solver measure(model, mode_params(LimitMode::Measure));
        auto rc = std::make_unique<SolveResult>();
        auto rm = std::make_unique<SolveResult>();
        clamp.solve(in, *rc);
        measure.solve(in, *rm);
        const auto dd = static_cast<std::size_t>(d);
        // Measure mode: the angle as it is (a clinic sees the hypermobility), flagged, unclamped.
        EXPECT_NEAR(rm->q[dof], q[dof], 1e-6) << dof_name(dof);
        EXPECT_TRUE(rm->dof_beyond_limit[dd]) << dof_name(dof);
        EXPECT_FALSE(rm->dof_at_limit[dd]) << dof_name(dof);
        // Clamp mode: at the limit, both bits; every other angle as in measure mode.
        EXPECT_TRUE(rc->dof_at_limit[dd] && rc->dof_beyond_limit[dd]) << dof_name(dof);
        EXPECT_TRUE(model.within_limits(rc->q)) << dof_name(dof);
        for (std::size_t k = 0; k < kDofCount; ++k) {
          if (k == dd) continue;
          EXPECT_NEAR(rc->q.rad[k], rm->q.rad[k], 1e-9)
              << dof_name(dof) << " moved " << dof_name(static_cast<Dof>(k));
          EXPECT_FALSE(rc->dof_beyond_limit[k] || rm->dof_beyond_limit[k]);
        }
        const Segment own = model.dof_segment(dof);
        for (std::size_t s = 0; s < kSegmentCount; ++s) {
          const double turn =
              angle_between(rc->pose.q_body_from_segment[s], rm->pose.q_body_from_segment[s]);
          if (static_cast<Segment>(s) == own) {
            EXPECT_NEAR(turn, past, 1e-6) << dof_name(dof);
          } else {
            EXPECT_LE(turn, past + 1e-9)
                << dof_name(dof) << " " << past_deg << " deg past turned "
                << segment_name(static_cast<Segment>(s)) << " by " << turn / kDeg << " deg";
          }
        }
      }
    }
  }
}

TEST(SkeletonLimits, TheEstimateIsContinuousWhenAJointSweepsThroughItsLimit) {
  constexpr double kStep = 0.25 * kDeg;
  for (const Side side : {Side::Left, Side::Right}) {
    const Model model = Model::build(side, {}, test_limits());
    for (int d = 0; d < kDofCount; ++d) {
      const auto dof = static_cast<Dof>(d);
      const JointLimit &l = model.limits()[dof];
      const Past p = past_limit(model, dof, 8 * kDeg);
      const double limit = p.upper ? l.upper_rad : l.lower_rad;
      const double dir = p.upper ? 1.0 : -1.0;
      const int steps = static_cast<int>(std::floor((8 * kDeg + p.excess_rad) / kStep));
      Solver solver(model);
      auto r = std::make_unique<SolveResult>();
      auto prev = std::make_unique<SolveResult>();
      SolverInput in;
      Data truth;
      for (int i = 0; i <= steps; ++i) {
        JointAngles q = relaxed_pose();
        q[dof] = limit + dir * (-8 * kDeg + kStep * i);  // from 8 deg inside to (up to) 8 past
        forward_kinematics(model, q, truth);
        input_from_truth(truth, 10'000'000LL * i, in);
        solver.solve(in, *r);
        if (i > 0) {
          for (std::size_t s = 0; s < kSegmentCount; ++s) {
            const double step =
                angle_between(r->pose.q_body_from_segment[s], prev->pose.q_body_from_segment[s]);
            ASSERT_LE(step, kStep + 0.01 * kDeg)
                << dof_name(dof) << " step " << i << ": " << segment_name(static_cast<Segment>(s))
                << " jumped " << step / kDeg << " deg";
          }
          for (std::size_t k = 0; k < kDofCount; ++k) {
            ASSERT_LE(std::fabs(r->q.rad[k] - prev->q.rad[k]), kStep + 0.01 * kDeg)
                << dof_name(dof) << " step " << i << ": " << dof_name(static_cast<Dof>(k));
          }
        }
        std::swap(r, prev);
      }
      EXPECT_NEAR(prev->q[dof], limit, 1e-12) << dof_name(dof);
    }
  }
}

// Issue 20 item 3. Truth: FK of a joint-angle trajectory whose shoulder is 2 deg past a limit;
// the forearm's heading is flagged disturbed for 0.5 s and its orientation then 2 deg off about
// up (within the 2.1 deg). Before 0.9.0 the children were solved against the clamped
// shoulder and the forearm's heading-offset filter integrated the residual the clamp left (which
// no heading removes): it wound up for the 5 s hold and threw the elbow up to 23 deg off (150 deg
// with the arm hanging), the elbow at its limits.
//
// The contract checked on every measured segment s and frame (solver.hpp, SolveResult):
//   angle(reported q_body_from_segment[s], measured[s])
//       <= constraint_residual_rad(s) + sum over the DOFs from the shoulder to s of the excess
//          |theta - clamp(theta)|  (the unclamped theta: the measure-mode solve of the same input),
// and the residual itself never exceeds what the measurements are off by (here 2 deg on the
// forearm; the truth is reachable) plus 0.3 deg: the solver never moves a segment away from its
// measurement by more than its measurement error and the clamp's own excess.
TEST(SkeletonLimits, AShoulderExcessAndADisturbedForearmHeadingDoNotThrowTheElbow) {
  struct Case {
    Dof dof;
    double shoulder_deg;
    double elevation_deg;
    double elbow_deg;
  };
  const Case cases[] = {
      {Dof::ShoulderRotation, 17, 0, 120},    {Dof::ShoulderRotation, 17, 0, 60},
      {Dof::ShoulderRotation, 17, -30, 20},   {Dof::ShoulderElevation, 92, 92, 90},
      {Dof::ShoulderAbduction, -42, -30, 60}, {Dof::ShoulderRotation, -177, -80, 120},
  };
  constexpr double kHeadingError = 2.0 * kDeg;
  for (const Side side : {Side::Left, Side::Right}) {
    const Model model = Model::build(side, {}, test_limits());
    for (const Case &c : cases) {
      Solver clamp(model, mode_params(LimitMode::Clamp));
      Solver measure(model, mode_params(LimitMode::Measure));
      auto rc = std::make_unique<SolveResult>();
      auto rm = std::make_unique<SolveResult>();
      Data truth;
      SolverInput in;
      double worst_elbow = 0.0;
      double worst_contract = -1.0;
      double worst_residual = 0.0;
      for (int i = 0; i < 800; ++i) {  // 8 s at 100 Hz: 1 s, 0.5 s disturbed, the 5 s hold, 1.5 s
        const double t = 0.01 * i;
        JointAngles q = relaxed_pose();
        q[Dof::ShoulderElevation] = c.elevation_deg * kDeg;
        q[Dof::ShoulderRotation] = -60 * kDeg;
        q[c.dof] = c.shoulder_deg * kDeg;
        q[Dof::ElbowFlexion] = (c.elbow_deg + 5 * std::sin(t)) * kDeg;
        forward_kinematics(model, q, truth);
        input_from_truth(truth, 10'000'000LL * i, in);
        const bool disturbed = t >= 1.0 && t < 1.5;
        const auto fa = static_cast<std::size_t>(Segment::Forearm);
        if (disturbed) {
          in.heading_disturbed[fa] = true;
          in.q_world_from_imu[fa] =
              Eigen::Quaterniond(Eigen::AngleAxisd(kHeadingError, Eigen::Vector3d::UnitY())) *
              truth.q_body_from_segment[fa];
        }
        clamp.solve(in, *rc);
        measure.solve(in, *rm);
        ASSERT_TRUE(rc->dof_beyond_limit[static_cast<std::size_t>(c.dof)]);
        for (const Dof e : {Dof::ElbowFlexion, Dof::ElbowSupination}) {
          worst_elbow = std::max(worst_elbow, std::fabs(rc->q[e] - q[e]));
        }
        for (std::size_t s = 0; s < kSegmentCount; ++s) {
          const auto seg = static_cast<Segment>(s);
          double excess = 0.0;
          for_chain_dofs(model, seg, [&](Dof k) { excess += std::fabs(rm->q[k] - rc->q[k]); });
          const Eigen::Quaterniond &measured = in.q_world_from_imu[s];
          const double off = angle_between(rc->pose.q_body_from_segment[s], measured);
          const double residual = rc->constraint_residual_rad(seg);
          worst_contract = std::max(worst_contract, off - (residual + excess));
          EXPECT_NEAR(residual, rm->constraint_residual_rad(seg), 1e-12);
          EXPECT_LE(angle_between(rm->pose.q_body_from_segment[s], measured),
                    rm->constraint_residual_rad(seg) + 1e-9);
          worst_residual = std::max(worst_residual, residual);
        }
      }
      const std::string what = std::string(side_name(side)) + " " + std::string(dof_name(c.dof)) +
                               " " + std::to_string(c.shoulder_deg) + " elbow " +
                               std::to_string(c.elbow_deg);
      std::printf("%s: elbow worst %.2f deg off the truth, worst residual %.2f deg\n", what.c_str(),
                  worst_elbow / kDeg, worst_residual / kDeg);
      EXPECT_LE(worst_contract, 1e-9) << what;
      EXPECT_LE(worst_residual, kHeadingError + 0.3 * kDeg) << what;
      EXPECT_LE(worst_elbow, 3.0 * kDeg) << what << ": elbow " << worst_elbow / kDeg << " deg off";
    }
  }
}

// Issue 20, the independent check's case (d): a magnet at the forearm flags its heading disturbed
// for 0.5 s while its fused orientation stays good, the arm near the forward position (the elbow's
// flexion axis near vertical) and no joint at a limit. The forearm's measurement carries a 1 deg
// tilt about the elbow's constrained direction n = flexion x pronation axis (the independent
// generator's elbow is not the model's; 1 deg is the residual the solver reports there). With the
// flexion axis vertical the measured heading is the only information about flexion: the solver
// used to turn that 1 deg residual into 6.5 deg of forearm heading in the first distrusted frame
// and its heading-offset filter then integrated it (5 deg after 0.5 s), though the unit's heading
// was right (before the fix here: 23 deg off the truth). The solved forearm's heading must stay
// within 1 deg of the measurement and the forearm within 1.3 deg of the truth throughout the
// disturbance and the 5 s hold (0.59 and 0.53 deg with the fix).
TEST(SkeletonLimits, ADistrustedGoodForearmHeadingWithAVerticalElbowAxisIsKept) {
  for (const Side side : {Side::Left, Side::Right}) {
    const Model model = Model::build(side, {}, test_limits());
    Solver solver(model, mode_params(LimitMode::Clamp));
    auto r = std::make_unique<SolveResult>();
    Data truth;
    SolverInput in;
    const auto fa = static_cast<std::size_t>(Segment::Forearm);
    double worst_truth = 0.0;
    double worst_heading = 0.0;
    double min_vertical = 1.0;
    for (int i = 0; i < 700; ++i) {  // 1 s, 0.5 s disturbed, the 5 s hold, 0.5 s
      const double t = 0.01 * i;
      JointAngles q = JointAngles::forward_pose();
      q[Dof::ShoulderRotation] = -11 * kDeg;  // the flexion axis 11 deg off vertical, as in (d)
      q[Dof::ElbowFlexion] = (75 + 5 * std::sin(t)) * kDeg;
      q[Dof::ElbowSupination] = (-20 * std::sin(0.5 * t)) * kDeg;
      q[Dof::WristFlexion] = 10 * kDeg;
      forward_kinematics(model, q, truth);
      input_from_truth(truth, 10'000'000LL * i, in);
      const Eigen::Vector3d flexion_axis =
          truth.dof_axis_body[static_cast<std::size_t>(Dof::ElbowFlexion)];
      const Eigen::Vector3d n_body =
          flexion_axis.cross(truth.dof_axis_body[static_cast<std::size_t>(Dof::ElbowSupination)])
              .normalized();
      min_vertical = std::min(min_vertical, std::fabs(flexion_axis.y()));
      in.q_world_from_imu[fa] =
          Eigen::Quaterniond(Eigen::AngleAxisd(1.0 * kDeg, n_body)) * truth.q_body_from_segment[fa];
      in.heading_disturbed[fa] = t >= 1.0 && t < 1.5;
      solver.solve(in, *r);
      const Eigen::Quaterniond &solved = r->pose.q_body_from_segment[fa];
      worst_truth = std::max(worst_truth, angle_between(solved, truth.q_body_from_segment[fa]));
      // The heading part of solved vs measured: the rotation about BODY up between them.
      const Eigen::Quaterniond d = solved * in.q_world_from_imu[fa].conjugate();
      worst_heading = std::max(worst_heading, std::fabs((d.w() < 0 ? -2.0 : 2.0) * d.y()));
    }
    std::printf("%s: forearm worst %.2f deg off the truth, heading %.2f deg off the measurement\n",
                std::string(side_name(side)).c_str(), worst_truth / kDeg, worst_heading / kDeg);
    ASSERT_GT(min_vertical, 0.97) << "the setup: the flexion axis is near vertical";
    EXPECT_LE(worst_heading, 1.0 * kDeg) << side_name(side);
    EXPECT_LE(worst_truth, 1.3 * kDeg) << side_name(side);
  }
}

}  // namespace
