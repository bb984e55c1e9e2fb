// SPDX-License-Identifier: Apache-2.0
// PoseHistory (device/pose_history.hpp): the pose at a time between frames, after the newest and
// outside the history, on poses of the model's forward kinematics with known joint motion.
#include "device/pose_history.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "skeleton/model.hpp"
#include "support/quat_angle.hpp"

namespace {

using gk::device::HandPose;
using gk::device::HandVelocity;
using gk::device::JointRates;
using gk::device::PoseAtStatus;
using gk::device::PoseHistory;
using gk::skeleton::Dof;
using gk::skeleton::Joint;
using gk::skeleton::kJointCount;

constexpr std::int64_t kFrameNs = 10'000'000;  // 100 Hz
constexpr std::int64_t kT0 = 5'000'000'000;

const gk::skeleton::Model &model() {
  static const gk::skeleton::Model m = gk::skeleton::Model::build(gk::skeleton::Side::Right);
  return m;
}

/// The angles at @p t_s of a motion: the shoulder elevating at a constant 2 rad/s (the whole arm
/// turns rigidly about one axis), the index MCP flexing and the elbow bending as sines.
gk::skeleton::JointAngles angles_at(double t_s, bool only_shoulder) {
  gk::skeleton::JointAngles q;
  q[Dof::ShoulderElevation] = -0.8 + 2.0 * t_s;
  if (!only_shoulder) {
    q[Dof::ElbowFlexion] = 0.6 + 0.4 * std::sin(3.0 * t_s);
    q[Dof::IndexMcpFlexion] = 0.5 + 0.5 * std::sin(5.0 * t_s);
  }
  return q;
}

HandPose pose_at(std::int64_t t_ns, bool only_shoulder = false) {
  gk::skeleton::Data data;
  const double t_s = static_cast<double>(t_ns - kT0) * 1e-9;
  gk::skeleton::forward_kinematics(model(), angles_at(t_s, only_shoulder), data);
  HandPose p;
  p.side = GK_SIDE_RIGHT;
  p.t_ns = t_ns;
  p.index = static_cast<std::uint64_t>((t_ns - kT0) / kFrameNs) + 1;
  p.flags = GK_POSE_FLAG_ALL_VALID;
  p.measured_units = (1u << gk::skeleton::kSegmentCount) - 1;
  p.joint_angles_rad = angles_at(t_s, only_shoulder).rad;
  for (std::size_t j = 0; j < kJointCount; ++j) {
    p.joints[j].p_body_joint_m = data.p_body_joint_m[j];
    p.joints[j].q_body_from_joint = data.q_body_from_joint[j];
    p.joints[j].radius_m = data.joint_radius_m[j];
    p.joints[j].valid = true;
  }
  return p;
}

JointRates no_gyro() { return JointRates{}; }

using gk::test::angle_between;

void fill(PoseHistory &h, int frames, bool only_shoulder = false) {
  for (int i = 0; i < frames; ++i) h.push(pose_at(kT0 + i * kFrameNs, only_shoulder), no_gyro());
}

TEST(PoseHistory, EmptyRefusesAndWritesNothing) {
  PoseHistory h;
  HandPose out;
  out.index = 77;
  EXPECT_EQ(h.at(kT0, out, nullptr).status, PoseAtStatus::Empty);
  EXPECT_EQ(out.index, 77u);
}

TEST(PoseHistory, AFrameTimeGivesThatFrameUnflagged) {
  PoseHistory h;
  fill(h, 10);
  HandPose out;
  HandVelocity v;
  ASSERT_EQ(h.at(kT0 + 4 * kFrameNs, out, &v).status, PoseAtStatus::Ok);
  const HandPose want = pose_at(kT0 + 4 * kFrameNs);
  EXPECT_EQ(out.index, want.index);
  EXPECT_EQ(out.flags, std::uint32_t{GK_POSE_FLAG_ALL_VALID});
  for (std::size_t j = 0; j < kJointCount; ++j) {
    EXPECT_EQ(out.joints[j].p_body_joint_m, want.joints[j].p_body_joint_m);
  }
  EXPECT_EQ(v.frame_t_ns[0], kT0 + 4 * kFrameNs);
  EXPECT_EQ(v.frame_t_ns[1], kT0 + 4 * kFrameNs);
  EXPECT_EQ(v.prediction_ns, 0);
}

TEST(PoseHistory, BetweenFramesFollowsTheMotionAndKeepsBoneLengths) {
  PoseHistory h;
  fill(h, 20);
  double worst_deg = 0.0;
  double worst_mm = 0.0;
  for (std::int64_t t = kT0 + 5 * kFrameNs + 1'234'567; t < kT0 + 15 * kFrameNs; t += 3'100'000) {
    HandPose out;
    HandVelocity v;
    ASSERT_EQ(h.at(t, out, &v).status, PoseAtStatus::Ok);
    if (t % kFrameNs == kT0 % kFrameNs) continue;
    EXPECT_TRUE(out.flags & GK_POSE_FLAG_INTERPOLATED);
    EXPECT_FALSE(out.flags & GK_POSE_FLAG_PREDICTED);
    EXPECT_TRUE(out.flags & GK_POSE_FLAG_ALL_VALID);
    EXPECT_EQ(out.t_ns, t);
    EXPECT_LT(v.frame_t_ns[0], t);
    EXPECT_GT(v.frame_t_ns[1], t);
    const HandPose truth = pose_at(t);
    for (std::size_t j = 0; j < kJointCount; ++j) {
      worst_deg = std::max(worst_deg, angle_between(out.joints[j].q_body_from_joint,
                                                    truth.joints[j].q_body_from_joint) *
                                          57.29577951308232);
      worst_mm = std::max(
          worst_mm, (out.joints[j].p_body_joint_m - truth.joints[j].p_body_joint_m).norm() * 1e3);
    }
    // The index finger's bones keep their lengths (positions are carried along the bones).
    const auto bone = [&](const HandPose &p, Joint a, Joint b) {
      return (p.joints[static_cast<std::size_t>(a)].p_body_joint_m -
              p.joints[static_cast<std::size_t>(b)].p_body_joint_m)
          .norm();
    };
    EXPECT_NEAR(bone(out, Joint::IndexProximal, Joint::IndexIntermediate),
                bone(truth, Joint::IndexProximal, Joint::IndexIntermediate), 1e-9);
    EXPECT_NEAR(bone(out, Joint::Elbow, Joint::Wrist), bone(truth, Joint::Elbow, Joint::Wrist),
                1e-9);
  }
  // Smooth motion sampled at 100 Hz: slerp is within a small fraction of a degree and a mm.
  EXPECT_LT(worst_deg, 0.1);
  EXPECT_LT(worst_mm, 0.3);
}

TEST(PoseHistory, PredictsARigidRotationExactlyFromTheJointRates) {
  // Only the shoulder moves, at a constant rate: every joint turns with the upper arm, so
  // prediction at constant joint rates is exact.
  PoseHistory h;
  fill(h, 5, true);
  const std::int64_t newest = kT0 + 4 * kFrameNs;
  for (std::int64_t ahead : {std::int64_t{1'000'000}, std::int64_t{20'000'000},
                             std::int64_t{GK_POSE_PREDICTION_LIMIT_NS}}) {
    HandPose out;
    HandVelocity v;
    ASSERT_EQ(h.at(newest + ahead, out, &v).status, PoseAtStatus::Ok);
    EXPECT_TRUE(out.flags & GK_POSE_FLAG_PREDICTED);
    EXPECT_FALSE(out.flags & GK_POSE_FLAG_INTERPOLATED);
    EXPECT_TRUE(out.flags & GK_POSE_FLAG_ALL_VALID);
    EXPECT_EQ(v.prediction_ns, ahead);
    const HandPose truth = pose_at(newest + ahead, true);
    for (std::size_t j = 0; j < kJointCount; ++j) {
      EXPECT_LT(angle_between(out.joints[j].q_body_from_joint, truth.joints[j].q_body_from_joint),
                1e-9)
          << j;
      EXPECT_LT((out.joints[j].p_body_joint_m - truth.joints[j].p_body_joint_m).norm(), 1e-9) << j;
      EXPECT_TRUE(v.joints[j].valid);
    }
    EXPECT_NEAR(out.joint_angles_rad[static_cast<std::size_t>(Dof::ShoulderElevation)],
                truth.joint_angles_rad[static_cast<std::size_t>(Dof::ShoulderElevation)], 1e-9);
  }
}

TEST(PoseHistory, VelocitiesAreThoseOfTheRigidRotation) {
  PoseHistory h;
  fill(h, 5, true);
  HandPose out;
  HandVelocity v;
  ASSERT_EQ(h.at(kT0 + 2 * kFrameNs + 5'000'000, out, &v).status, PoseAtStatus::Ok);
  const std::size_t shoulder = static_cast<std::size_t>(Joint::Shoulder);
  const Eigen::Vector3d omega = v.joints[shoulder].omega_body_rad_s;
  EXPECT_NEAR(omega.norm(), 2.0, 1e-9);  // the shoulder elevation's rate
  for (std::size_t j = 0; j < kJointCount; ++j) {
    ASSERT_TRUE(v.joints[j].valid);
    EXPECT_LT((v.joints[j].omega_body_rad_s - omega).norm(), 1e-9);
    const Eigen::Vector3d r = out.joints[j].p_body_joint_m - out.joints[shoulder].p_body_joint_m;
    EXPECT_LT((v.joints[j].v_body_m_s - omega.cross(r)).norm(), 1e-9) << j;
  }
}

TEST(PoseHistory, GyroRatesAreUsedWhereMeasured) {
  PoseHistory h;
  // One frame only: no finite difference is possible, so only the gyro gives rates.
  JointRates rates;
  rates.measured.fill(true);
  for (auto &w : rates.omega_body_rad_s) w = Eigen::Vector3d(0.0, 0.0, 1.5);
  h.push(pose_at(kT0), rates);
  HandPose out;
  HandVelocity v;
  ASSERT_EQ(h.at(kT0 + 10'000'000, out, &v).status, PoseAtStatus::Ok);
  const std::size_t tip = static_cast<std::size_t>(Joint::IndexTip);
  const HandPose a = pose_at(kT0);
  const Eigen::Quaterniond turned =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.015, Eigen::Vector3d::UnitZ())) *
      a.joints[tip].q_body_from_joint;
  EXPECT_LT(angle_between(out.joints[tip].q_body_from_joint, turned), 1e-9);
  EXPECT_LT((v.joints[tip].omega_body_rad_s - Eigen::Vector3d(0, 0, 1.5)).norm(), 1e-12);
}

TEST(PoseHistory, APredictionWithoutRatesIsNeverMarkedValid) {
  PoseHistory h;
  h.push(pose_at(kT0), no_gyro());  // one frame, no gyro: no rate for any joint
  HandPose out;
  ASSERT_EQ(h.at(kT0 + 5'000'000, out, nullptr).status, PoseAtStatus::Ok);
  EXPECT_TRUE(out.flags & GK_POSE_FLAG_PREDICTED);
  EXPECT_FALSE(out.flags & GK_POSE_FLAG_ALL_VALID);
  for (const auto &j : out.joints) EXPECT_FALSE(j.valid);
}

TEST(PoseHistory, OutsideTheHistoryIsRefusedWithTheReason) {
  PoseHistory h;
  fill(h, 10);
  const std::int64_t newest = kT0 + 9 * kFrameNs;
  HandPose out;
  out.index = 99;
  const auto before = h.at(kT0 - 1, out, nullptr);
  EXPECT_EQ(before.status, PoseAtStatus::TooOld);
  EXPECT_EQ(before.oldest_t_ns, kT0);
  const auto ahead = h.at(newest + GK_POSE_PREDICTION_LIMIT_NS + 1, out, nullptr);
  EXPECT_EQ(ahead.status, PoseAtStatus::TooFarAhead);
  EXPECT_EQ(ahead.newest_t_ns, newest);
  EXPECT_EQ(out.index, 99u);  // nothing written on a refusal
  EXPECT_EQ(h.at(newest + GK_POSE_PREDICTION_LIMIT_NS, out, nullptr).status, PoseAtStatus::Ok);
}

TEST(PoseHistory, AGapIsBridgedOnlyByPredictionUpToTheLimit) {
  PoseHistory h;
  fill(h, 3);
  const std::int64_t before_gap = kT0 + 2 * kFrameNs;
  const std::int64_t after_gap = before_gap + GK_POSE_INTERPOLATION_GAP_NS + kFrameNs;
  h.push(pose_at(after_gap), no_gyro());
  HandPose out;
  HandVelocity v;
  ASSERT_EQ(h.at(before_gap + 20'000'000, out, &v).status, PoseAtStatus::Ok);
  EXPECT_TRUE(out.flags & GK_POSE_FLAG_PREDICTED);
  EXPECT_EQ(v.frame_t_ns[0], before_gap);
  EXPECT_EQ(h.at(before_gap + GK_POSE_PREDICTION_LIMIT_NS + 1, out, nullptr).status,
            PoseAtStatus::InGap);
  // The frame after the gap has no finite-difference rate across it: its prediction is invalid.
  ASSERT_EQ(h.at(after_gap + 1'000'000, out, nullptr).status, PoseAtStatus::Ok);
  EXPECT_FALSE(out.flags & GK_POSE_FLAG_ALL_VALID);
}

TEST(PoseHistory, KeepsTheNewestFramesAndStartsAgainWhenTimeGoesBack) {
  PoseHistory h;
  const int frames = static_cast<int>(PoseHistory::kCapacity) + 30;
  fill(h, frames);
  EXPECT_EQ(h.size(), PoseHistory::kCapacity);
  HandPose out;
  EXPECT_EQ(h.at(kT0 + 29 * kFrameNs, out, nullptr).status, PoseAtStatus::TooOld);
  ASSERT_EQ(h.at(kT0 + 30 * kFrameNs, out, nullptr).status, PoseAtStatus::Ok);
  EXPECT_EQ(out.index, 31u);
  h.push(pose_at(kT0), no_gyro());  // a replay from its start
  EXPECT_EQ(h.size(), 1u);
  h.clear();
  EXPECT_EQ(h.at(kT0, out, nullptr).status, PoseAtStatus::Empty);
}

TEST(PoseHistory, GyroJointRatesTurnTheUnitRateIntoTheBodyFrame) {
  gk::device::Frame frame;
  const Eigen::Quaterniond q_world_from_body(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()));
  const Eigen::Quaterniond q_world_from_imu(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()));
  for (auto &u : frame.units) {
    u.flags = GK_UNIT_FLAG_ORIENTATION_VALID;
    u.q_world_from_imu = q_world_from_imu;
    u.gyro_rad_s = Eigen::Vector3d(0.1, -0.2, 0.4);
  }
  const auto hand = static_cast<std::size_t>(gk::skeleton::Segment::Hand);
  const auto index_distal = static_cast<std::size_t>(gk::skeleton::Segment::IndexDistal);
  frame.units[index_distal].flags |= GK_UNIT_FLAG_MISSING;
  HandPose pose = pose_at(kT0);
  pose.measured_units &= ~(1u << static_cast<unsigned>(gk::skeleton::Segment::Forearm));
  JointRates rates;
  gk::device::gyro_joint_rates(frame, pose, model(), q_world_from_body, rates);
  const Eigen::Vector3d want =
      q_world_from_body.conjugate() * (q_world_from_imu * Eigen::Vector3d(0.1, -0.2, 0.4));
  const auto palm = static_cast<std::size_t>(Joint::Palm);
  EXPECT_EQ(static_cast<std::size_t>(model().joint(Joint::Palm).segment), hand);
  EXPECT_TRUE(rates.measured[palm]);
  EXPECT_LT((rates.omega_body_rad_s[palm] - want).norm(), 1e-12);
  EXPECT_FALSE(rates.measured[static_cast<std::size_t>(Joint::IndexTip)]);  // missing unit
  EXPECT_FALSE(rates.measured[static_cast<std::size_t>(Joint::Elbow)]);     // not measured
}

}  // namespace
