// SPDX-License-Identifier: Apache-2.0
// Tests of the arm-hand body model and its forward kinematics: DESIGN.md's frame consequences
// (forward pose, N-pose), the left-right mirror, limits, and FK against independent computations
// (a separately written 4x4 homogeneous-matrix chain, eq. 24, and finite differences).
#include "skeleton/model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

namespace gk::skeleton {
namespace {

constexpr Side kSides[] = {Side::Left, Side::Right};

Eigen::Matrix3d R(const Eigen::Quaterniond &q) { return q.toRotationMatrix(); }

JointAngles random_angles(const Model &model, std::mt19937_64 &rng) {
  JointAngles q;
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const JointLimit &l = model.limits().dof[i];
    q.rad[i] = std::uniform_real_distribution<double>(l.lower_rad, l.upper_rad)(rng);
  }
  return q;
}

TEST(SkeletonNames, TablesRoundTripInProtocolAndOpenXrOrder) {
  EXPECT_EQ(segment_name(Segment::UpperArm), "upper_arm");
  EXPECT_EQ(segment_name(Segment::ThumbMetacarpal), "thumb_metacarpal");
  EXPECT_EQ(segment_name(Segment::IndexProximal), "index_proximal");
  EXPECT_EQ(segment_name(Segment::LittleDistal), "little_distal");
  EXPECT_EQ(joint_name(Joint::Palm), "palm");
  EXPECT_EQ(joint_name(Joint::ThumbTip), "thumb_tip");
  EXPECT_EQ(static_cast<int>(Joint::ThumbTip), 5);    // XR_HAND_JOINT_THUMB_TIP_EXT
  EXPECT_EQ(static_cast<int>(Joint::LittleTip), 25);  // XR_HAND_JOINT_LITTLE_TIP_EXT
  EXPECT_EQ(joint_name(Joint::Elbow), "elbow");
  for (int i = 0; i < kSegmentCount; ++i) {
    EXPECT_EQ(segment_from_name(segment_name(static_cast<Segment>(i))), static_cast<Segment>(i));
  }
  for (int i = 0; i < kJointCount; ++i) {
    EXPECT_EQ(joint_from_name(joint_name(static_cast<Joint>(i))), static_cast<Joint>(i));
  }
  for (int i = 0; i < kDofCount; ++i) {
    EXPECT_EQ(dof_from_name(dof_name(static_cast<Dof>(i))), static_cast<Dof>(i));
  }
  EXPECT_FALSE(segment_from_name("thumb").has_value());
  EXPECT_FALSE(joint_from_name("").has_value());
  EXPECT_FALSE(dof_from_name("knee_flexion").has_value());
  EXPECT_EQ(side_name(Side::Left), "left");
}

TEST(SkeletonNames, JointParentsFormOneTreeRootedAtTheShoulder) {
  EXPECT_FALSE(joint_parent(Joint::Shoulder).has_value());
  EXPECT_EQ(joint_parent(Joint::Elbow), Joint::Shoulder);
  EXPECT_EQ(joint_parent(Joint::Wrist), Joint::Elbow);
  EXPECT_EQ(joint_parent(Joint::Palm), Joint::Wrist);
  EXPECT_EQ(joint_parent(Joint::ThumbMetacarpal), Joint::Wrist);
  EXPECT_EQ(joint_parent(Joint::ThumbTip), Joint::ThumbDistal);
  EXPECT_EQ(joint_parent(Joint::IndexMetacarpal), Joint::Wrist);
  EXPECT_EQ(joint_parent(Joint::IndexProximal), Joint::IndexMetacarpal);
  EXPECT_EQ(joint_parent(Joint::LittleTip), Joint::LittleDistal);
  // Every chain reaches the shoulder, and along it the forward pose's joints come nearer the body
  // (the arm points along -Z there), so the hierarchy follows the model's geometry.
  const Model m = Model::build(Side::Right);
  Data d;
  forward_kinematics(m, JointAngles::forward_pose(), d);
  for (int i = 0; i < kJointCount; ++i) {
    Joint j = static_cast<Joint>(i);
    int steps = 0;
    while (auto parent = joint_parent(j)) {
      const auto c = static_cast<std::size_t>(j), p = static_cast<std::size_t>(*parent);
      EXPECT_GE(d.p_body_joint_m[p].z(), d.p_body_joint_m[c].z() - 1e-9)
          << joint_name(j) << " lies behind its parent " << joint_name(*parent);
      j = *parent;
      ASSERT_LT(++steps, 8) << "cycle at " << joint_name(static_cast<Joint>(i));
    }
    EXPECT_EQ(j, Joint::Shoulder);
  }
}

TEST(SkeletonModel, DofCountsFollowThePaper) {
  const Model m = Model::build(Side::Right);
  EXPECT_EQ(m.segment(Segment::UpperArm).dof_count, 3);
  EXPECT_EQ(m.segment(Segment::Forearm).dof_count, 2);
  EXPECT_EQ(m.segment(Segment::Hand).dof_count, 2);
  EXPECT_EQ(m.segment(Segment::ThumbMetacarpal).dof_count, 2);
  EXPECT_EQ(m.segment(Segment::ThumbProximal).dof_count, 1);
  EXPECT_EQ(m.segment(Segment::ThumbDistal).dof_count, 1);
  for (int f = 0; f < 4; ++f) {
    const auto prox = static_cast<Segment>(static_cast<int>(Segment::IndexProximal) + 3 * f);
    EXPECT_EQ(m.segment(prox).dof_count, 2);
    EXPECT_EQ(m.segment(static_cast<Segment>(static_cast<int>(prox) + 1)).dof_count, 1);
    EXPECT_EQ(m.segment(static_cast<Segment>(static_cast<int>(prox) + 2)).dof_count, 1);
  }
  int total = 0;
  for (int s = 0; s < kSegmentCount; ++s) total += m.segment(static_cast<Segment>(s)).dof_count;
  EXPECT_EQ(total, kDofCount);
}

TEST(SkeletonFk, ForwardPoseGivesIdentityFramesOnBothSides) {
  for (Side side : kSides) {
    const Model m = Model::build(side);
    Data d;
    forward_kinematics(m, JointAngles::forward_pose(), d);
    for (int s = 0; s < kSegmentCount; ++s) {
      EXPECT_TRUE(R(d.q_body_from_segment[static_cast<std::size_t>(s)]).isIdentity(1e-12))
          << side_name(side) << " " << segment_name(static_cast<Segment>(s));
    }
    for (int j = 0; j < kJointCount; ++j) {
      EXPECT_TRUE(R(d.q_body_from_joint[static_cast<std::size_t>(j)]).isIdentity(1e-12))
          << side_name(side) << " " << joint_name(static_cast<Joint>(j));
    }
    // Arms straight forward: the whole chain lies in front of its shoulder at shoulder height.
    const double sx = (side == Side::Right ? 0.5 : -0.5) * m.measurements().shoulder_width_m;
    const auto &shoulder = d.p_body_joint_m[static_cast<std::size_t>(Joint::Shoulder)];
    EXPECT_TRUE(shoulder.isApprox(Eigen::Vector3d(sx, 0, 0)));
    const auto &tip = d.p_body_joint_m[static_cast<std::size_t>(Joint::MiddleTip)];
    const BodyMeasurements &b = m.measurements();
    EXPECT_NEAR(tip.z(), -(b.upper_arm_length_m + b.forearm_length_m + b.hand_length_m), 1e-9);
    EXPECT_NEAR(tip.y(), 0.0, 1e-12);
    // The thumb is on the body-midline side of the hand when the palms face down.
    const auto &thumb = d.p_body_joint_m[static_cast<std::size_t>(Joint::ThumbTip)];
    const auto &little = d.p_body_joint_m[static_cast<std::size_t>(Joint::LittleTip)];
    EXPECT_LT(std::abs(thumb.x()), std::abs(little.x())) << side_name(side);
  }
}

TEST(SkeletonFk, NPoseGivesTheDesignFramesOnEachSide) {
  // DESIGN.md: right +Z = body +Y, +Y = body +X, +X = body +Z; left +Z = +Y, +Y = -X, +X = -Z.
  for (Side side : kSides) {
    const Model m = Model::build(side);
    ASSERT_TRUE(m.within_limits(JointAngles::n_pose()));
    Data d;
    forward_kinematics(m, JointAngles::n_pose(), d);
    const double s = side == Side::Right ? 1.0 : -1.0;
    Eigen::Matrix3d expected;
    expected.col(0) = Eigen::Vector3d(0, 0, s);
    expected.col(1) = Eigen::Vector3d(s, 0, 0);
    expected.col(2) = Eigen::Vector3d(0, 1, 0);
    for (int j = 0; j < kJointCount; ++j) {
      EXPECT_TRUE(R(d.q_body_from_joint[static_cast<std::size_t>(j)]).isApprox(expected, 1e-12))
          << side_name(side) << " " << joint_name(static_cast<Joint>(j)) << "\n"
          << R(d.q_body_from_joint[static_cast<std::size_t>(j)]);
    }
    const BodyMeasurements &b = m.measurements();
    const auto &tip = d.p_body_joint_m[static_cast<std::size_t>(Joint::MiddleTip)];
    EXPECT_NEAR(tip.y(), -(b.upper_arm_length_m + b.forearm_length_m + b.hand_length_m), 1e-9);
    // Palms face the thighs: the thumb is in front of the little finger (-Z forward).
    EXPECT_LT(d.p_body_joint_m[static_cast<std::size_t>(Joint::ThumbTip)].z(),
              d.p_body_joint_m[static_cast<std::size_t>(Joint::LittleTip)].z());
  }
}

TEST(SkeletonFk, AngleSignsMeanTheSameOnBothSides) {
  for (Side side : kSides) {
    const Model m = Model::build(side);
    Data d0;
    Data d1;
    forward_kinematics(m, JointAngles::forward_pose(), d0);
    const auto tip = static_cast<std::size_t>(Joint::IndexTip);
    const auto wrist_tip = static_cast<std::size_t>(Joint::MiddleTip);
    const double outward = side == Side::Right ? 1.0 : -1.0;

    JointAngles q;
    q[Dof::IndexMcpFlexion] = 0.5;  // fingers curl towards the palm (palm down: -Y)
    forward_kinematics(m, q, d1);
    EXPECT_LT(d1.p_body_joint_m[tip].y(), d0.p_body_joint_m[tip].y() - 0.01);

    q = {};
    q[Dof::WristDeviation] = 0.3;  // radial: towards the thumb, i.e. the body midline
    forward_kinematics(m, q, d1);
    EXPECT_LT(outward * d1.p_body_joint_m[wrist_tip].x(),
              outward * d0.p_body_joint_m[wrist_tip].x());

    q = {};
    q[Dof::ShoulderAbduction] = 0.3;  // outwards
    forward_kinematics(m, q, d1);
    EXPECT_GT(outward * d1.p_body_joint_m[wrist_tip].x(),
              outward * d0.p_body_joint_m[wrist_tip].x());

    q = {};
    q[Dof::ElbowFlexion] = 0.5;  // humerus rotated inwards: the forearm swings to the midline
    forward_kinematics(m, q, d1);
    EXPECT_LT(outward * d1.p_body_joint_m[wrist_tip].x(),
              outward * d0.p_body_joint_m[wrist_tip].x() - 0.05);
    EXPECT_NEAR(d1.p_body_joint_m[wrist_tip].y(), 0.0, 1e-12);

    q = JointAngles::n_pose();  // from the N-pose, elbow flexion brings the hand forwards
    q[Dof::ElbowFlexion] = 1.5;
    forward_kinematics(m, q, d1);
    EXPECT_LT(d1.p_body_joint_m[wrist_tip].z(), -0.15);

    q = {};
    q[Dof::ElbowSupination] = 1.4;  // towards palm up: the thumb rises, the back turns outwards
    forward_kinematics(m, q, d1);
    const Eigen::Vector3d back =
        R(d1.q_body_from_joint[static_cast<std::size_t>(Joint::Palm)]).col(1);
    EXPECT_GT(outward * back.x(), 0.9);

    q = {};
    q[Dof::ThumbMcpFlexion] = 0.5;  // thumb curls towards the palm centre
    forward_kinematics(m, q, d1);
    const auto ttip = static_cast<std::size_t>(Joint::ThumbTip);
    EXPECT_LT(d1.p_body_joint_m[ttip].y(), d0.p_body_joint_m[ttip].y());
    EXPECT_GT(outward * d1.p_body_joint_m[ttip].x(), outward * d0.p_body_joint_m[ttip].x());
  }
}

// eq. (24) written independently: 4x4 homogeneous transforms from Rodrigues' formula, chained
// from the torso, using only the model's tables (offsets, axes, Dof ids).
Eigen::Matrix4d homogeneous(const Eigen::Matrix3d &rot, const Eigen::Vector3d &t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = rot;
  T.topRightCorner<3, 1>() = t;
  return T;
}
Eigen::Matrix3d rodrigues(const Eigen::Vector3d &axis, double angle) {
  Eigen::Matrix3d K;
  K << 0, -axis.z(), axis.y(), axis.z(), 0, -axis.x(), -axis.y(), axis.x(), 0;
  return Eigen::Matrix3d::Identity() + std::sin(angle) * K + (1.0 - std::cos(angle)) * K * K;
}

TEST(SkeletonFk, MatchesAnIndependentHomogeneousMatrixChain) {
  std::mt19937_64 rng(7);
  for (Side side : kSides) {
    const Model m = Model::build(side);
    for (int trial = 0; trial < 50; ++trial) {
      const JointAngles q = random_angles(m, rng);
      Data d;
      forward_kinematics(m, q, d);
      std::array<Eigen::Matrix4d, kSegmentCount> T_body_from_segment;
      for (int s = 0; s < kSegmentCount; ++s) {
        const SegmentInfo &info = m.segment(static_cast<Segment>(s));
        Eigen::Matrix4d T = info.parent < 0
                                ? Eigen::Matrix4d::Identity()
                                : T_body_from_segment[static_cast<std::size_t>(info.parent)];
        T = T * homogeneous(Eigen::Matrix3d::Identity(), info.p_parent_joint_m);
        for (int k = 0; k < info.dof_count; ++k) {
          const auto kk = static_cast<std::size_t>(k);
          T = T * homogeneous(rodrigues(info.axis[kk], q[info.dof[kk]]), Eigen::Vector3d::Zero());
        }
        T_body_from_segment[static_cast<std::size_t>(s)] = T;
        const Eigen::Matrix3d rot = T.block<3, 3>(0, 0);
        const Eigen::Vector3d t = T.block<3, 1>(0, 3);
        EXPECT_LT((rot - R(d.q_body_from_segment[static_cast<std::size_t>(s)])).norm(), 1e-12);
        EXPECT_LT((t - d.p_body_segment_m[static_cast<std::size_t>(s)]).norm(), 1e-12);
      }
      for (int j = 0; j < kJointCount; ++j) {
        const JointSite &site = m.joint(static_cast<Joint>(j));
        const Eigen::Vector4d p = T_body_from_segment[static_cast<std::size_t>(site.segment)] *
                                  site.p_segment_joint_m.homogeneous();
        EXPECT_LT((p.head<3>() - d.p_body_joint_m[static_cast<std::size_t>(j)]).norm(), 1e-12);
      }
    }
  }
}

bool is_ancestor_or_self(const Model &m, Segment ancestor, Segment s) {
  for (int i = static_cast<int>(s); i >= 0; i = m.segment(static_cast<Segment>(i)).parent) {
    if (i == static_cast<int>(ancestor)) return true;
  }
  return false;
}

TEST(SkeletonFk, JointVelocitiesMatchFiniteDifferences) {
  // d p_joint / d q_k = axis_k x (p_joint - centre_k) for joints below Dof k, 0 elsewhere; and the
  // joint frame's angular rate about axis_k.
  std::mt19937_64 rng(11);
  const double h = 1e-6;
  for (Side side : kSides) {
    const Model m = Model::build(side);
    for (int trial = 0; trial < 10; ++trial) {
      const JointAngles q = random_angles(m, rng);
      Data d;
      forward_kinematics(m, q, d);
      for (int k = 0; k < kDofCount; ++k) {
        const auto dof = static_cast<Dof>(k);
        JointAngles qp = q;
        JointAngles qm = q;
        qp[dof] += h;
        qm[dof] -= h;
        Data dp;
        Data dm;
        forward_kinematics(m, qp, dp);
        forward_kinematics(m, qm, dm);
        const Eigen::Vector3d &axis = d.dof_axis_body[static_cast<std::size_t>(k)];
        const Eigen::Vector3d &centre =
            d.p_body_segment_m[static_cast<std::size_t>(m.dof_segment(dof))];
        for (int j = 0; j < kJointCount; ++j) {
          const auto jj = static_cast<std::size_t>(j);
          const bool moves =
              is_ancestor_or_self(m, m.dof_segment(dof), m.joint(static_cast<Joint>(j)).segment);
          const Eigen::Vector3d fd = (dp.p_body_joint_m[jj] - dm.p_body_joint_m[jj]) / (2 * h);
          const Eigen::Vector3d analytic =
              moves ? Eigen::Vector3d(axis.cross(d.p_body_joint_m[jj] - centre))
                    : Eigen::Vector3d::Zero();
          EXPECT_LT((fd - analytic).norm(), 1e-7)
              << dof_name(dof) << " " << joint_name(static_cast<Joint>(j));
          const Eigen::AngleAxisd turn(dp.q_body_from_joint[jj] *
                                       dm.q_body_from_joint[jj].inverse());
          const Eigen::Vector3d omega = turn.axis() * turn.angle() / (2 * h);
          const Eigen::Vector3d expected = moves ? axis : Eigen::Vector3d::Zero();
          EXPECT_LT((omega - expected).norm(), 1e-6)
              << dof_name(dof) << " " << joint_name(static_cast<Joint>(j));
        }
      }
    }
  }
}

TEST(SkeletonFk, LeftIsTheMirrorOfRight) {
  const Model right = Model::build(Side::Right);
  const Model left = Model::build(Side::Left);
  const Eigen::Matrix3d M = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 50; ++trial) {
    const JointAngles q = random_angles(right, rng);
    Data dr;
    Data dl;
    forward_kinematics(right, q, dr);
    forward_kinematics(left, q, dl);
    for (std::size_t j = 0; j < kJointCount; ++j) {
      EXPECT_TRUE((M * dr.p_body_joint_m[j]).isApprox(dl.p_body_joint_m[j], 1e-12));
      EXPECT_TRUE((M * R(dr.q_body_from_joint[j]) * M).isApprox(R(dl.q_body_from_joint[j]), 1e-12));
      EXPECT_DOUBLE_EQ(dr.joint_radius_m[j], dl.joint_radius_m[j]);
    }
  }
}

TEST(SkeletonFk, BonesAreRigidAndScaleWithTheMeasurements) {
  BodyMeasurements big;
  big.hand_length_m = 0.2;
  big.hand_width_m = 0.1;
  big.upper_arm_length_m = 0.34;
  big.forearm_length_m = 0.28;
  big.shoulder_width_m = 0.4;
  const Model m = Model::build(Side::Right, big);
  std::mt19937_64 rng(5);
  Data d0;
  forward_kinematics(m, JointAngles::forward_pose(), d0);
  const auto dist = [](const Data &d, Joint a, Joint b) {
    return (d.p_body_joint_m[static_cast<std::size_t>(a)] -
            d.p_body_joint_m[static_cast<std::size_t>(b)])
        .norm();
  };
  EXPECT_NEAR(dist(d0, Joint::Shoulder, Joint::Elbow), 0.34, 1e-12);
  EXPECT_NEAR(dist(d0, Joint::Elbow, Joint::Wrist), 0.28, 1e-12);
  const auto &ls = d0.p_body_joint_m[static_cast<std::size_t>(Joint::Shoulder)];
  EXPECT_NEAR(ls.x(), 0.2, 1e-12);
  for (int trial = 0; trial < 20; ++trial) {
    Data d;
    forward_kinematics(m, random_angles(m, rng), d);
    for (Joint a : {Joint::IndexProximal, Joint::ThumbMetacarpal, Joint::LittleIntermediate}) {
      const auto b = static_cast<Joint>(static_cast<int>(a) + 1);
      EXPECT_NEAR(dist(d, a, b), dist(d0, a, b), 1e-12);
    }
    EXPECT_NEAR(dist(d, Joint::Wrist, Joint::Palm), dist(d0, Joint::Wrist, Joint::Palm), 1e-12);
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      EXPECT_NEAR(d.q_body_from_segment[s].norm(), 1.0, 1e-14);
    }
  }
}

TEST(SkeletonLimits, DefaultsHoldTheCalibrationPosesAndClampWorks) {
  const Model m = Model::build(Side::Left);
  EXPECT_FALSE(validate(JointLimits::defaults()).has_value());
  EXPECT_TRUE(m.within_limits(JointAngles::forward_pose()));
  EXPECT_TRUE(m.within_limits(JointAngles::n_pose()));
  JointAngles q;
  q[Dof::IndexPipFlexion] = 3.0;
  q[Dof::ElbowFlexion] = -1.0;
  EXPECT_FALSE(m.within_limits(q));
  const JointAngles c = m.clamp(q);
  EXPECT_TRUE(m.within_limits(c));
  EXPECT_DOUBLE_EQ(c[Dof::IndexPipFlexion], m.limits()[Dof::IndexPipFlexion].upper_rad);
  EXPECT_DOUBLE_EQ(c[Dof::ElbowFlexion], m.limits()[Dof::ElbowFlexion].lower_rad);
  JointAngles nan_q;
  nan_q[Dof::WristFlexion] = std::nan("");
  EXPECT_FALSE(m.within_limits(nan_q));
}

TEST(SkeletonLimits, CustomLimitsAreKept) {
  JointLimits l = JointLimits::defaults();
  l[Dof::IndexPipFlexion] = {0.0, 1.0};
  const Model m = Model::build(Side::Right, {}, l);
  EXPECT_DOUBLE_EQ(m.limits()[Dof::IndexPipFlexion].upper_rad, 1.0);
}

TEST(SkeletonModel, RejectsBadMeasurementsAndLimitsWithTheFieldName) {
  BodyMeasurements b;
  b.forearm_length_m = 0.0;
  try {
    (void)Model::build(Side::Right, b);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument &e) {
    EXPECT_NE(std::string(e.what()).find("forearm_length_m"), std::string::npos) << e.what();
  }
  b = {};
  b.hand_width_m = std::nan("");
  EXPECT_THROW((void)Model::build(Side::Right, b), std::invalid_argument);
  b = {};
  b.shoulder_width_m = 3.0;  // metres, not a human
  EXPECT_TRUE(validate(b).has_value());
  JointLimits l = JointLimits::defaults();
  l[Dof::RingDipFlexion] = {1.0, 0.5};
  try {
    (void)Model::build(Side::Left, {}, l);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument &e) {
    EXPECT_NE(std::string(e.what()).find("ring_dip_flexion"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace gk::skeleton
