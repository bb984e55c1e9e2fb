// SPDX-License-Identifier: Apache-2.0
// The solver on ground-truth orientations from the simulator, the projection onto joint DOFs,
// limits, bad input, and pose calibration on simulated holds.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <random>

#include "sim/glove_sim.hpp"
#include "skeleton/pose_calibration.hpp"
#include "skeleton/solver.hpp"
#include "support/quat_angle.hpp"
#include "support/true_calibration.hpp"

namespace {

using namespace gk::skeleton;
constexpr double kDeg = std::numbers::pi / 180.0;

using gk::test::angle_between;

gk::sim::SimConfig truth_config(gk::sim::MotionKind motion, std::uint64_t seed = 3) {
  gk::sim::SimConfig c;
  c.seed = seed;
  c.motion = motion;
  c.motion_duration_s = 60.0;
  c.rate_hz = 50;
  c.realtime = false;
  return c;
}

// Input from the simulator's true unit orientations and the true mountings and body frame.
using gk::test::true_calibration;

void input_from(const gk::sim::SideFrame &f, SolverInput &in) {
  in.t_ns = static_cast<std::int64_t>(std::llround(f.t_s * 1e9));
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    in.q_world_from_imu[s] = f.units[s].q_world_from_imu;
    in.valid[s] = true;
  }
}

TEST(SkeletonSolver, ReproducesTheTruthOnEveryMotionAndBothSides) {
  for (const auto motion : {gk::sim::MotionKind::Calibration, gk::sim::MotionKind::FingerWaves,
                            gk::sim::MotionKind::Fist, gk::sim::MotionKind::Pinch,
                            gk::sim::MotionKind::WristCircles, gk::sim::MotionKind::Pronation,
                            gk::sim::MotionKind::ArmSwing, gk::sim::MotionKind::SensorCalibration,
                            gk::sim::MotionKind::Rest, gk::sim::MotionKind::Default}) {
    for (const Side side : {Side::Left, Side::Right}) {
      const gk::sim::GloveSim sim(truth_config(motion), side);
      Solver solver(sim.model());
      ASSERT_FALSE(solver.set_calibration(true_calibration(sim)).has_value());
      auto frame = std::make_unique<gk::sim::SideFrame>();
      auto result = std::make_unique<SolveResult>();
      SolverInput in;
      double worst_angle = 0.0;
      double worst_pos = 0.0;
      for (double t = 0.0; t < 40.0; t += 0.37) {
        sim.truth_at(t, *frame);
        input_from(*frame, in);
        solver.solve(in, *result);
        ASSERT_TRUE(result->all_valid());
        EXPECT_EQ(result->t_ns, in.t_ns);
        for (std::size_t k = 0; k < kDofCount; ++k) {
          worst_angle = std::max(worst_angle, std::fabs(result->q.rad[k] - frame->q.rad[k]));
        }
        for (std::size_t j = 0; j < kJointCount; ++j) {
          worst_pos = std::max(
              worst_pos, (result->pose.p_body_joint_m[j] - frame->pose.p_body_joint_m[j]).norm());
          ASSERT_LT(
              angle_between(result->pose.q_body_from_joint[j], frame->pose.q_body_from_joint[j]),
              1e-6);
        }
      }
      EXPECT_LT(worst_angle, 1e-6) << gk::sim::motion_name(motion) << " " << side_name(side);
      EXPECT_LT(worst_pos, 1e-9) << gk::sim::motion_name(motion) << " " << side_name(side);
    }
  }
}

TEST(SkeletonSolver, ProjectionIsExactOnReachableRotationsAndDropsTheRest) {
  const Model model = Model::build(Side::Left);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int s = 0; s < kSegmentCount; ++s) {
    const SegmentInfo &joint = model.segment(static_cast<Segment>(s));
    for (int trial = 0; trial < 50; ++trial) {
      std::array<double, kMaxJointDofs> theta = {0.0, 0.0, 0.0};
      Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
      for (int k = 0; k < joint.dof_count; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        const JointLimit &l = model.limits()[joint.dof[kk]];
        theta[kk] =
            0.5 * (l.lower_rad + l.upper_rad) + 0.5 * (l.upper_rad - l.lower_rad) * u(rng) * 0.95;
        if (joint.dof_count == 3 && k == 1) theta[kk] = std::clamp(theta[kk], -1.4, 1.4);
        q = q * Eigen::Quaterniond(Eigen::AngleAxisd(theta[kk], joint.axis[kk]));
      }
      std::array<double, kMaxJointDofs> got{};
      project_onto_axes(q, joint, got);
      for (int k = 0; k < joint.dof_count; ++k) {
        EXPECT_NEAR(got[static_cast<std::size_t>(k)], theta[static_cast<std::size_t>(k)], 1e-9)
            << segment_name(static_cast<Segment>(s));
      }
      if (joint.dof_count == 1) {
        // A rotation about a perpendicular axis adds nothing to the hinge angle.
        const Eigen::Vector3d perp = joint.axis[0].unitOrthogonal();
        std::array<double, kMaxJointDofs> got2{};
        project_onto_axes(q * Eigen::Quaterniond(Eigen::AngleAxisd(0.2, perp)), joint, got2);
        EXPECT_NEAR(got2[0], theta[0], 0.02);
      }
    }
  }
}

TEST(SkeletonSolver, ClampsToTheLimitsAndFlagsIt) {
  const Model model = Model::build(Side::Right);
  Solver solver(model);
  SolverInput in;
  JointAngles q;
  q[Dof::IndexPipFlexion] = 2.5;  // beyond 110 deg
  Data data;
  forward_kinematics(model, q, data);
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    in.q_world_from_imu[s] = data.q_body_from_segment[s];
    in.valid[s] = true;
  }
  auto out = std::make_unique<SolveResult>();
  solver.solve(in, *out);
  EXPECT_DOUBLE_EQ(out->q[Dof::IndexPipFlexion], model.limits()[Dof::IndexPipFlexion].upper_rad);
  EXPECT_TRUE(out->dof_at_limit[static_cast<std::size_t>(Dof::IndexPipFlexion)]);
  EXPECT_FALSE(out->dof_at_limit[static_cast<std::size_t>(Dof::IndexDipFlexion)]);
  EXPECT_TRUE(out->dof_beyond_limit[static_cast<std::size_t>(Dof::IndexPipFlexion)]);
  EXPECT_FALSE(out->dof_beyond_limit[static_cast<std::size_t>(Dof::IndexDipFlexion)]);
  // The distal is solved relative to the unclamped intermediate: the DIP keeps its own angle
  // (0) and the distal turns with the clamped intermediate, by the excess and no more.
  const double excess = 2.5 - model.limits()[Dof::IndexPipFlexion].upper_rad;
  EXPECT_NEAR(out->q[Dof::IndexDipFlexion], 0.0, 1e-9);
  EXPECT_NEAR(out->constraint_residual_rad(Segment::IndexIntermediate), 0.0, 1e-9);
  for (const Segment s : {Segment::IndexIntermediate, Segment::IndexDistal}) {
    EXPECT_NEAR(angle_between(out->pose.q_body_from_segment[static_cast<std::size_t>(s)],
                              data.q_body_from_segment[static_cast<std::size_t>(s)]),
                excess, 1e-9);
  }
}

TEST(SkeletonSolver, ADisturbedPhalanxHeadingDoesNotTwistTheFinger) {
  // The index intermediate's heading is off by 20 deg (a magnet near it); gravity still says
  // where it points. The PIP angle follows the tilt, not the heading.
  const Model model = Model::build(Side::Right);
  Solver solver(model);
  JointAngles q = JointAngles::forward_pose();
  q[Dof::IndexMcpFlexion] = 0.4;
  q[Dof::IndexPipFlexion] = 0.6;
  q[Dof::IndexDipFlexion] = 0.3;
  Data data;
  forward_kinematics(model, q, data);
  SolverInput in;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    in.q_world_from_imu[s] = data.q_body_from_segment[s];
    in.valid[s] = true;
  }
  const auto inter = static_cast<std::size_t>(Segment::IndexIntermediate);
  in.q_world_from_imu[inter] =
      Eigen::Quaterniond(Eigen::AngleAxisd(20.0 * kDeg, Eigen::Vector3d::UnitY())) *
      in.q_world_from_imu[inter];
  auto out = std::make_unique<SolveResult>();
  solver.solve(in, *out);
  EXPECT_NEAR(out->q[Dof::IndexPipFlexion], 0.6, 0.2 * kDeg);
  EXPECT_NEAR(out->q[Dof::IndexDipFlexion], 0.3, 0.2 * kDeg);
  EXPECT_LT((out->pose.p_body_joint_m[static_cast<std::size_t>(Joint::IndexTip)] -
             data.p_body_joint_m[static_cast<std::size_t>(Joint::IndexTip)])
                .norm(),
            0.5e-3);
}

TEST(SkeletonSolver, AFlaggedUnitsHeadingOffsetConvergesToTheJointConstraints) {
  // The hand's heading is off by 25 deg (a magnet in the hand) and the fusion flags it: the hand
  // is pitched down by the wrist so that the wrist's axes pin its heading to the forearm's, and the
  // heading offset must cancel the error; unflagged, the offsets stay zero.
  const Model model = Model::build(Side::Right);
  JointAngles q = JointAngles::forward_pose();
  q[Dof::ShoulderElevation] = -0.6;
  q[Dof::WristFlexion] = 0.5;
  q[Dof::IndexMcpFlexion] = 0.4;
  Data data;
  forward_kinematics(model, q, data);
  const auto hand = static_cast<std::size_t>(Segment::Hand);
  const Eigen::Quaterniond error(Eigen::AngleAxisd(25.0 * kDeg, Eigen::Vector3d::UnitY()));
  SolverInput in;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    in.q_world_from_imu[s] = data.q_body_from_segment[s];
    in.valid[s] = true;
  }
  in.q_world_from_imu[hand] = error * in.q_world_from_imu[hand];
  auto out = std::make_unique<SolveResult>();
  for (const bool flagged : {false, true}) {
    Solver solver(model);
    in.heading_disturbed[hand] = flagged;
    for (int i = 0; i < 1000; ++i) {  // 10 s at 100 Hz, ten heading_track_tau_s
      in.t_ns = 10'000'000 * static_cast<std::int64_t>(i);
      solver.solve(in, *out);
    }
    const double offset = solver.state().heading_offset_rad[hand];
    if (!flagged) {
      EXPECT_EQ(offset, 0.0);
      continue;
    }
    EXPECT_NEAR(offset, -25.0 * kDeg, 0.5 * kDeg);
    EXPECT_NEAR(out->q[Dof::WristFlexion], 0.5, 0.2 * kDeg);
    EXPECT_NEAR(out->q[Dof::WristDeviation], 0.0, 0.2 * kDeg);
    EXPECT_NEAR(out->constraint_residual_rad(Segment::Hand), 25.0 * kDeg, 0.5 * kDeg);
    EXPECT_LT((out->pose.p_body_joint_m[static_cast<std::size_t>(Joint::IndexTip)] -
               data.p_body_joint_m[static_cast<std::size_t>(Joint::IndexTip)])
                  .norm(),
              1e-3);
  }
}

TEST(SkeletonSolver, AWristThatBarelySeesTheHeadingDoesNotAmplifyATiltResidual) {
  // The independent check's wrist "jump": the hand's long axis 5.7 deg below the horizontal, so
  // the heading's share in the direction the wrist cannot turn about (its twist) is s = 0.1 =
  // sqrt(lambda) for the hand's 5 deg heading sigma. A 1 deg error of the hand about that
  // direction (tilt and model error, no heading error) was turned into 5 deg of wrist angles by
  // the weighted step; with SolverParams::heading_observability_min the gain stays below 0.5.
  const Model model = Model::build(Side::Right);
  JointAngles q = JointAngles::forward_pose();
  q[Dof::WristFlexion] = std::asin(0.1);
  Data data;
  forward_kinematics(model, q, data);
  const auto hand = static_cast<std::size_t>(Segment::Hand);
  const SegmentInfo &wrist = model.segment(Segment::Hand);
  const Eigen::Vector3d n = wrist.axis[0].cross(wrist.axis[1]).normalized();
  const Eigen::Vector3d g = data.q_body_from_segment[hand].conjugate() * Eigen::Vector3d::UnitY();
  ASSERT_NEAR(std::fabs(g.dot(n)), 0.1, 0.02);
  SolverInput in;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    in.q_world_from_imu[s] = data.q_body_from_segment[s];
    in.valid[s] = true;
  }
  in.q_world_from_imu[hand] =
      in.q_world_from_imu[hand] * Eigen::Quaterniond(Eigen::AngleAxisd(1.0 * kDeg, n));
  auto out = std::make_unique<SolveResult>();
  for (const double s0 : {0.0, SolverParams{}.heading_observability_min}) {
    SolverParams p;
    p.heading_observability_min = s0;
    Solver solver(model, p);
    solver.solve(in, *out);
    const double angles_deg = (std::fabs(out->q[Dof::WristFlexion] - q[Dof::WristFlexion]) +
                               std::fabs(out->q[Dof::WristDeviation])) /
                              kDeg;
    const double hand_deg =
        angle_between(out->pose.q_body_from_segment[hand], data.q_body_from_segment[hand]) / kDeg;
    if (s0 == 0.0) {
      EXPECT_GT(angles_deg, 4.0);  // the gain 1 / (2 sqrt(lambda)) = 5 of the old weighting
      EXPECT_GT(hand_deg, 4.0);
    } else {
      EXPECT_LT(angles_deg, 0.5) << "s0 " << s0;
      EXPECT_LT(hand_deg, 0.5) << "s0 " << s0;
    }
  }
}

TEST(SkeletonSolver, PosesEqualForwardKinematicsOfTheSolvedAngles) {
  // solve() composes the poses from its solved orientations; forward_kinematics() from the angles
  // alone: the two must agree on perturbed input that no joint can match exactly.
  const Model model = Model::build(Side::Left);
  Solver solver(model);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n(0.0, 0.05);
  const gk::sim::GloveSim sim(truth_config(gk::sim::MotionKind::Default), Side::Left);
  auto frame = std::make_unique<gk::sim::SideFrame>();
  auto out = std::make_unique<SolveResult>();
  auto fk = std::make_unique<Data>();
  SolverInput in;
  for (int i = 0; i < 50; ++i) {
    sim.truth_at(5.0 + 0.3 * i, *frame);
    input_from(*frame, in);
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      in.q_world_from_imu[s] =
          Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d(n(rng), n(rng), n(rng)))) *
          in.q_world_from_imu[s];
      in.heading_disturbed[s] = (i + static_cast<int>(s)) % 4 == 0;
    }
    solver.solve(in, *out);
    forward_kinematics(model, out->q, *fk);
    for (std::size_t j = 0; j < kJointCount; ++j) {
      ASSERT_LT((out->pose.p_body_joint_m[j] - fk->p_body_joint_m[j]).norm(), 1e-12);
      ASSERT_LT(angle_between(out->pose.q_body_from_joint[j], fk->q_body_from_joint[j]), 1e-9);
    }
    for (std::size_t k = 0; k < kDofCount; ++k) {
      ASSERT_LT((out->pose.dof_axis_body[k] - fk->dof_axis_body[k]).norm(), 1e-12);
    }
  }
}

TEST(SkeletonSolver, MissingNanAndNonUnitUnitsAreFlaggedAndTheRestIsSolved) {
  const gk::sim::GloveSim sim(truth_config(gk::sim::MotionKind::FingerWaves), Side::Right);
  Solver solver(sim.model());
  ASSERT_FALSE(solver.set_calibration(true_calibration(sim)).has_value());
  auto frame = std::make_unique<gk::sim::SideFrame>();
  auto out = std::make_unique<SolveResult>();
  SolverInput in;
  sim.truth_at(5.95, *frame);
  input_from(*frame, in);
  solver.solve(in, *out);  // everything seen once, 50 ms before
  const JointAngles held = out->q;

  sim.truth_at(6.0, *frame);
  input_from(*frame, in);
  const auto mid_inter = static_cast<std::size_t>(Segment::MiddleIntermediate);
  const auto ring_dist = static_cast<std::size_t>(Segment::RingDistal);
  const auto thumb_prox = static_cast<std::size_t>(Segment::ThumbProximal);
  in.valid[mid_inter] = false;
  in.q_world_from_imu[ring_dist].coeffs().setConstant(std::numeric_limits<double>::quiet_NaN());
  in.q_world_from_imu[thumb_prox].coeffs() *= 1.1;  // not unit
  solver.solve(in, *out);
  EXPECT_EQ(out->segment_status[mid_inter], SegmentStatus::Held);
  EXPECT_EQ(out->segment_status[ring_dist], SegmentStatus::Coupled);
  EXPECT_EQ(out->segment_status[thumb_prox], SegmentStatus::Held);
  EXPECT_EQ(out->measured_segments, kSegmentCount - 3);
  EXPECT_FALSE(out->all_valid());
  EXPECT_DOUBLE_EQ(out->q[Dof::MiddlePipFlexion], held[Dof::MiddlePipFlexion]);
  EXPECT_NEAR(out->q[Dof::RingDipFlexion], 2.0 / 3.0 * out->q[Dof::RingPipFlexion], 1e-12);
  EXPECT_FALSE(out->dof_valid[static_cast<std::size_t>(Dof::MiddlePipFlexion)]);
  EXPECT_FALSE(out->dof_valid[static_cast<std::size_t>(Dof::MiddleDipFlexion)]);
  EXPECT_FALSE(out->joint_valid[static_cast<std::size_t>(Joint::MiddleTip)]);
  EXPECT_FALSE(out->joint_valid[static_cast<std::size_t>(Joint::RingTip)]);
  EXPECT_FALSE(out->joint_valid[static_cast<std::size_t>(Joint::ThumbTip)]);
  // The rest of the hand is exact.
  for (const Joint j : {Joint::IndexTip, Joint::LittleTip, Joint::Wrist, Joint::Elbow,
                        Joint::MiddleProximal, Joint::ThumbMetacarpal}) {
    const auto jj = static_cast<std::size_t>(j);
    EXPECT_TRUE(out->joint_valid[jj]) << joint_name(j);
    EXPECT_LT((out->pose.p_body_joint_m[jj] - frame->pose.p_body_joint_m[jj]).norm(), 1e-9);
  }
  for (std::size_t k = 0; k < kDofCount; ++k) EXPECT_TRUE(std::isfinite(out->q.rad[k]));
  // The middle distal is solved relative to the held intermediate (both hinges about the same
  // axis, the DIP within its limits): its orientation stays right.
  EXPECT_LT(angle_between(
                out->pose.q_body_from_segment[static_cast<std::size_t>(Segment::MiddleDistal)],
                frame->pose.q_body_from_segment[static_cast<std::size_t>(Segment::MiddleDistal)]),
            1e-6);

  // A unit that was never seen is unavailable and sits at the forward pose.
  solver.reset();
  solver.solve(in, *out);
  EXPECT_EQ(out->segment_status[mid_inter], SegmentStatus::Unavailable);
  EXPECT_DOUBLE_EQ(out->q[Dof::MiddlePipFlexion], 0.0);
}

TEST(SkeletonSolver, RefusesBadParamsCalibrationsAndLengths) {
  const Model model = Model::build(Side::Right);
  SolverParams p;
  p.tilt_sigma_rad = 0.0;
  EXPECT_THROW(Solver(model, p), std::invalid_argument);
  p = SolverParams{};
  p.iterations = -1;
  EXPECT_THROW(Solver(model, p), std::invalid_argument);
  p = SolverParams{};
  p.heading_observability_min = -0.1;
  EXPECT_THROW(Solver(model, p), std::invalid_argument);
  p.heading_observability_min = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Solver(model, p), std::invalid_argument);
  Solver solver(model);
  SideCalibration c = SideCalibration::identity();
  c.q_segment_from_imu[4].coeffs() << 0.0, 0.0, 0.0, 2.0;
  const auto error = solver.set_calibration(c);
  ASSERT_TRUE(error.has_value());
  EXPECT_NE(error->find("thumb_proximal"), std::string::npos) << *error;
  c = SideCalibration::identity();
  c.q_world_from_body.coeffs().setConstant(std::numeric_limits<double>::quiet_NaN());
  EXPECT_TRUE(solver.set_calibration(c).has_value());
  // Lengths <= 0 never reach the solver: the Model refuses them with the field name.
  BodyMeasurements m;
  m.forearm_length_m = 0.0;
  try {
    (void)Model::build(Side::Left, m);
    FAIL() << "a zero forearm length was accepted";
  } catch (const std::invalid_argument &e) {
    EXPECT_NE(std::string(e.what()).find("forearm_length_m"), std::string::npos);
  }
  m = BodyMeasurements{};
  m.hand_length_m = -0.1;
  EXPECT_THROW((void)Model::build(Side::Right, m), std::invalid_argument);
}

// --- pose calibration on the simulator's true orientations (the `calibration` motion) ---

struct Streamed {
  std::array<Eigen::Quaterniond, kSegmentCount> q{};
  std::array<Eigen::Vector3d, kSegmentCount> gyro{};
  std::array<Eigen::Vector3d, kSegmentCount> accel{};
  std::array<bool, kSegmentCount> valid{};
};

/// Feeds the simulator's true orientations and rates (and, with @p with_accel, its true
/// accelerometers: the engine's form of add()).
void stream_truth(const gk::sim::GloveSim &sim, PoseCalibration &pc, double until_s,
                  const std::function<void(double, Streamed &)> &edit = {},
                  bool with_accel = false) {
  auto frame = std::make_unique<gk::sim::SideFrame>();
  Streamed st;
  for (double t = 0.0; t < until_s; t += 0.01) {
    sim.truth_at(t, *frame);
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      st.q[s] = frame->units[s].q_world_from_imu;
      st.gyro[s] = frame->units[s].sample.gyro_rad_s;
      st.accel[s] = frame->units[s].sample.accel_m_s2;
      st.valid[s] = true;
    }
    if (edit) edit(t, st);
    if (with_accel) {
      pc.add(sim.side(), t, st.q, st.gyro, st.accel, st.valid);
    } else {
      pc.add(sim.side(), t, st.q, st.gyro, st.valid);
    }
  }
}

TEST(SkeletonPoseCalibration, AFilterSettlingDuringAHoldIsNoMotion) {
  // The fused orientations keep changing at 2.5 deg/s (a filter correcting, after a move, the tilt
  // that gyro scale errors left) while the gyros say the units are still. With the samples, the
  // hold's spread is the units' own integrated turn and its up direction their accelerometers':
  // the holds are found and the mountings are right. Without them (compact mode) the change is all
  // there is and ends every hold within 1.2 s.
  const gk::sim::SimConfig c = truth_config(gk::sim::MotionKind::Calibration);
  const gk::sim::GloveSim left(c, Side::Left);
  const gk::sim::GloveSim right(c, Side::Right);
  const auto settling = [](double t, Streamed &st) {
    const Eigen::Quaterniond drift(Eigen::AngleAxisd(2.5 * kDeg * t, Eigen::Vector3d::UnitX()));
    for (auto &q : st.q) q = drift * q;
  };
  for (const bool with_accel : {true, false}) {
    PoseCalibration pc;
    stream_truth(left, pc, 12.0, settling, with_accel);
    stream_truth(right, pc, 12.0, settling, with_accel);
    const PoseCalibrationResult r = pc.finish();
    if (!with_accel) {
      EXPECT_FALSE(r.ok);
      EXPECT_NE(r.message.find("no N-pose found"), std::string::npos) << r.message;
      continue;
    }
    ASSERT_TRUE(r.ok) << r.message;
    for (const gk::sim::GloveSim *sim : {&left, &right}) {
      const auto &side = r.sides[static_cast<std::size_t>(sim->side())];
      for (int s = 0; s < kSegmentCount; ++s) {
        EXPECT_LT(angle_between(side.calibration.q_segment_from_imu[static_cast<std::size_t>(s)],
                                sim->mounting(static_cast<Segment>(s)).q_segment_from_imu),
                  0.1 * kDeg)
            << side_name(sim->side()) << " " << segment_name(static_cast<Segment>(s));
      }
    }
  }
}

TEST(SkeletonPoseCalibration, RecoversRandomMountingsAndTheBodyFrame) {
  for (const std::uint64_t seed : {1u, 2u, 3u}) {
    gk::sim::SimConfig c = truth_config(gk::sim::MotionKind::Calibration, seed);
    c.environment.heading_deg = 35.0 + 40.0 * static_cast<double>(seed);
    c.imu.error_sizes.mount_tilt_deg = 10.0;  // larger than the default 4 deg
    const gk::sim::GloveSim left(c, Side::Left);
    const gk::sim::GloveSim right(c, Side::Right);
    PoseCalibration pc;
    stream_truth(left, pc, 12.0);
    stream_truth(right, pc, 12.0);
    ASSERT_EQ(pc.status(Side::Left).stage, PoseCalibrationStage::Done);
    const PoseCalibrationResult r = pc.finish();
    ASSERT_TRUE(r.ok) << r.message;
    EXPECT_LT(angle_between(r.q_world_from_body, right.q_world_from_body()), 0.05 * kDeg);
    EXPECT_NEAR(
        std::remainder(r.heading_rad - c.environment.heading_deg * kDeg, 2 * std::numbers::pi), 0.0,
        0.05 * kDeg);
    for (const gk::sim::GloveSim *sim : {&left, &right}) {
      const auto &side = r.sides[static_cast<std::size_t>(sim->side())];
      EXPECT_TRUE(side.ok);
      EXPECT_NEAR(side.n_pose_end_s - side.n_pose_begin_s, 4.0, 0.2);  // default starts in it
      for (int s = 0; s < kSegmentCount; ++s) {
        const auto ss = static_cast<std::size_t>(s);
        EXPECT_TRUE(side.units[ss].calibrated);
        EXPECT_LT(angle_between(side.calibration.q_segment_from_imu[ss],
                                sim->mounting(static_cast<Segment>(s)).q_segment_from_imu),
                  0.05 * kDeg)
            << side_name(sim->side()) << " " << segment_name(static_cast<Segment>(s));
        EXPECT_LT(side.units[ss].residual_rad, 0.05 * kDeg);
      }
    }
  }
}

TEST(SkeletonPoseCalibration, RefusesAMovedUnitAndAnAbsentSequenceNamingSideAndUnit) {
  const gk::sim::SimConfig c = truth_config(gk::sim::MotionKind::Calibration);
  const gk::sim::GloveSim right(c, Side::Right);
  const gk::sim::GloveSim left(c, Side::Left);
  {
    // The right ring distal keeps moving (20 deg/s about its hinge) through both holds.
    PoseCalibration pc;
    stream_truth(left, pc, 12.0);
    const auto ring = static_cast<std::size_t>(Segment::RingDistal);
    stream_truth(right, pc, 12.0, [&](double t, Streamed &st) {
      const Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
      st.q[ring] =
          st.q[ring] * Eigen::Quaterniond(Eigen::AngleAxisd(0.35 * std::sin(1.0 * t), axis));
      st.gyro[ring] += 0.35 * std::cos(1.0 * t) * axis;
    });
    const PoseCalibrationResult r = pc.finish();
    EXPECT_FALSE(r.ok);
    EXPECT_TRUE(r.sides[static_cast<std::size_t>(Side::Left)].ok);
    EXPECT_FALSE(r.sides[static_cast<std::size_t>(Side::Right)].found);
    EXPECT_NE(r.message.find("right side"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("ring_distal"), std::string::npos) << r.message;
  }
  {
    // No sequence at all: the arms only rest (the rest motion has no N-pose hold then forward).
    gk::sim::SimConfig rc = truth_config(gk::sim::MotionKind::FingerWaves);
    const gk::sim::GloveSim moving(rc, Side::Left);
    PoseCalibration pc;
    stream_truth(moving, pc, 10.0);
    stream_truth(right, pc, 12.0);
    const PoseCalibrationResult r = pc.finish();
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.message.find("left side: no N-pose found"), std::string::npos) << r.message;
    EXPECT_TRUE(r.sides[static_cast<std::size_t>(Side::Right)].ok);
  }
  {
    // Only the N-pose: the data ends before the forward pose.
    PoseCalibration pc;
    stream_truth(left, pc, 12.0);
    stream_truth(right, pc, 4.5);
    const PoseCalibrationResult r = pc.finish();
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.message.find("right side: a hold was found"), std::string::npos) << r.message;
  }
  {
    // A unit missing throughout (unplugged) is left uncalibrated; the rest of the side is
    // calibrated and the side is accepted: one dead unit must not cost the whole hand.
    PoseCalibration pc;
    stream_truth(left, pc, 12.0);
    const auto thumb = static_cast<std::size_t>(Segment::ThumbDistal);
    stream_truth(right, pc, 12.0, [&](double, Streamed &st) { st.valid[thumb] = false; });
    const PoseCalibrationResult r = pc.finish();
    EXPECT_TRUE(r.ok) << r.message;
    EXPECT_TRUE(r.sides[1].units[thumb].missing);
    EXPECT_FALSE(r.sides[1].calibration.unit_calibrated[thumb]);
    EXPECT_TRUE(r.sides[1].calibration.unit_calibrated[0]);
  }
  {
    // A unit present in the N-pose but silent in the forward pose is refused and named.
    PoseCalibration pc;
    stream_truth(left, pc, 12.0);
    const auto thumb = static_cast<std::size_t>(Segment::ThumbDistal);
    stream_truth(right, pc, 12.0, [&](double t_s, Streamed &st) { st.valid[thumb] = t_s < 5.0; });
    const PoseCalibrationResult r = pc.finish();
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.message.find("right side, unit thumb_distal: no valid orientation during the "
                             "forward-pose hold"),
              std::string::npos)
        << r.message;
    EXPECT_FALSE(r.sides[1].calibration.unit_calibrated[thumb]);
  }
  {
    // Only one glove worn and only that side required.
    PoseCalibrationParams p;
    p.required_sides = {false, true};
    PoseCalibration pc(p);
    stream_truth(right, pc, 12.0);
    const PoseCalibrationResult r = pc.finish();
    EXPECT_TRUE(r.ok) << r.message;
    EXPECT_FALSE(r.sides[0].found);
  }
}

}  // namespace
