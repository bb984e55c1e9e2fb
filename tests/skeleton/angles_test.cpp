// SPDX-License-Identifier: Apache-2.0
// The two angle conventions (skeleton/angles.hpp, docs/joint-angles.md): names, the anatomical
// neutral, the sign of each motion checked against the model's own poses on both sides, the round
// trips, and the round trip of the solver's angles on simulated sensor data with its default
// errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <random>
#include <set>
#include <string>

#include "calibration/sensor_model.hpp"
#include "fusion/qekf.hpp"
#include "sim/factory_calibration.hpp"
#include "sim/glove_sim.hpp"
#include "skeleton/angles.hpp"
#include "skeleton/solver.hpp"
#include "store/calibration_blob.hpp"
#include "support/quat_angle.hpp"
#include "support/raw_counts.hpp"

namespace {

using namespace gk::skeleton;
namespace cal = gk::calibration;
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr AngleConvention kBoth[] = {AngleConvention::Forward, AngleConvention::Anatomical};
constexpr Side kSides[] = {Side::Left, Side::Right};

using gk::test::angle_between;

Dof dof_at(int i) { return static_cast<Dof>(i); }

// The largest orientation difference over all segments and position difference over all joints
// of two poses.
struct PoseDiff {
  double angle_rad = 0.0;
  double position_m = 0.0;
};
PoseDiff pose_diff(const Data &a, const Data &b) {
  PoseDiff d;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    d.angle_rad =
        std::max(d.angle_rad, angle_between(a.q_body_from_segment[s], b.q_body_from_segment[s]));
  }
  for (std::size_t j = 0; j < kJointCount; ++j) {
    d.position_m = std::max(d.position_m, (a.p_body_joint_m[j] - b.p_body_joint_m[j]).norm());
  }
  return d;
}

Data fk(const Model &model, const JointAngles &q) {
  Data d;
  forward_kinematics(model, q, d);
  return d;
}

TEST(AngleConventions, NamesRoundTripAndAreUniquePerConvention) {
  for (const AngleConvention c : kBoth) {
    EXPECT_EQ(convention_from_name(convention_name(c)), c);
    std::set<std::string_view> seen;
    for (int i = 0; i < kDofCount; ++i) {
      const std::string_view name = dof_name(dof_at(i), c);
      EXPECT_FALSE(name.empty());
      EXPECT_TRUE(seen.insert(name).second) << name;
      EXPECT_EQ(dof_from_name(name, c), dof_at(i)) << name;
    }
    EXPECT_FALSE(dof_from_name("shoulder", c).has_value());
    EXPECT_FALSE(dof_from_name("", c).has_value());
  }
  EXPECT_EQ(convention_name(AngleConvention::Forward), "forward");
  EXPECT_EQ(convention_name(AngleConvention::Anatomical), "anatomical");
  EXPECT_FALSE(convention_from_name("Anatomical").has_value());
  EXPECT_FALSE(convention_from_name("isb").has_value());
  for (int i = 0; i < kDofCount; ++i) {
    EXPECT_EQ(dof_name(dof_at(i), AngleConvention::Forward), dof_name(dof_at(i)));
  }
  EXPECT_EQ(dof_name(Dof::ShoulderElevation, AngleConvention::Anatomical), "shoulder_flexion");
  EXPECT_EQ(dof_name(Dof::ShoulderRotation, AngleConvention::Anatomical),
            "shoulder_internal_rotation");
  EXPECT_EQ(dof_name(Dof::ElbowSupination, AngleConvention::Anatomical), "forearm_pronation");
  EXPECT_EQ(dof_name(Dof::WristDeviation, AngleConvention::Anatomical), "wrist_ulnar_deviation");
  // Forward-only names are not anatomical names and the other way round.
  EXPECT_FALSE(dof_from_name("shoulder_elevation", AngleConvention::Anatomical).has_value());
  EXPECT_FALSE(dof_from_name("forearm_pronation", AngleConvention::Forward).has_value());
}

TEST(AngleConventions, AnatomicalNeutralReadsAllZeros) {
  const JointAngles a = to_convention(JointAngles::n_pose(), AngleConvention::Anatomical);
  for (int i = 0; i < kDofCount; ++i) {
    EXPECT_NEAR(a.rad[static_cast<std::size_t>(i)], 0.0, 1e-12)
        << dof_name(dof_at(i), AngleConvention::Anatomical);
  }
  // The forward pose, anatomically: the arm flexed 90 deg and the humerus turned inwards 90 deg
  // (model.hpp), nothing else.
  const JointAngles f = to_convention(JointAngles::forward_pose(), AngleConvention::Anatomical);
  EXPECT_NEAR(f[Dof::ShoulderElevation], 90 * kDeg, 1e-9);
  EXPECT_NEAR(f[Dof::ShoulderAbduction], 0.0, 1e-9);
  EXPECT_NEAR(f[Dof::ShoulderRotation], 90 * kDeg, 1e-9);
  for (int i = 3; i < kDofCount; ++i) EXPECT_EQ(f.rad[static_cast<std::size_t>(i)], 0.0);
  // Forward is the identity.
  const JointAngles n = to_convention(JointAngles::n_pose(), AngleConvention::Forward);
  EXPECT_EQ(n.rad, JointAngles::n_pose().rad);
}

// A pose given in anatomical angles (degrees, others zero), in forward angles for the model.
JointAngles anatomical_pose(std::initializer_list<std::pair<Dof, double>> deg) {
  JointAngles a;
  for (const auto &[d, v] : deg) a[d] = v * kDeg;
  return from_convention(a, AngleConvention::Anatomical);
}

// Body axes as seen by the wearer: +1 on the right, -1 on the left for "lateral" (+X is the
// right arm's outside).
double lateral_sign(Side side) { return side == Side::Right ? 1.0 : -1.0; }
const Eigen::Vector3d kUp = Eigen::Vector3d::UnitY();
const Eigen::Vector3d kForward = -Eigen::Vector3d::UnitZ();

std::size_t j(Joint joint) { return static_cast<std::size_t>(joint); }
std::size_t s(Segment segment) { return static_cast<std::size_t>(segment); }

TEST(AngleConventions, ShoulderMotionsReadTheirClinicalSignOnBothSides) {
  for (const Side side : kSides) {
    const Model model = Model::build(side);
    const Eigen::Vector3d lateral = lateral_sign(side) * Eigen::Vector3d::UnitX();
    const Data neutral = fk(model, JointAngles::n_pose());
    const auto humerus = [](const Data &d) {
      return (d.p_body_joint_m[j(Joint::Elbow)] - d.p_body_joint_m[j(Joint::Shoulder)])
          .normalized();
    };
    EXPECT_LT((humerus(neutral) + kUp).norm(), 1e-9) << "the arm hangs in the neutral";
    {
      // Arm raised forward 30 deg: the elbow moves forwards, not sideways.
      const JointAngles q = anatomical_pose({{Dof::ShoulderElevation, 30}});
      const Eigen::Vector3d h = humerus(fk(model, q));
      EXPECT_NEAR(h.dot(kForward), std::sin(30 * kDeg), 1e-9) << side_name(side);
      EXPECT_NEAR(h.dot(lateral), 0.0, 1e-9);
      // The same motion made with the model's angles reads +30 flexion and nothing else.
      JointAngles qf = JointAngles::n_pose();
      qf[Dof::ShoulderElevation] += 30 * kDeg;
      EXPECT_LT(pose_diff(fk(model, qf), fk(model, q)).angle_rad, 1e-9);
      const JointAngles a = to_convention(qf, AngleConvention::Anatomical);
      EXPECT_NEAR(a[Dof::ShoulderElevation], 30 * kDeg, 1e-9);
      EXPECT_NEAR(a[Dof::ShoulderAbduction], 0.0, 1e-9);
      EXPECT_NEAR(a[Dof::ShoulderRotation], 0.0, 1e-9);
    }
    {
      // Arm out sideways 30 deg: the elbow moves away from the body.
      const JointAngles q = anatomical_pose({{Dof::ShoulderAbduction, 30}});
      const Eigen::Vector3d h = humerus(fk(model, q));
      EXPECT_NEAR(h.dot(lateral), std::sin(30 * kDeg), 1e-9) << side_name(side);
      EXPECT_NEAR(h.dot(kForward), 0.0, 1e-9);
      JointAngles qf = JointAngles::n_pose();
      qf[Dof::ShoulderAbduction] = 30 * kDeg;
      const JointAngles a = to_convention(qf, AngleConvention::Anatomical);
      EXPECT_NEAR(a[Dof::ShoulderElevation], 0.0, 1e-9);
      EXPECT_NEAR(a[Dof::ShoulderAbduction], 30 * kDeg, 1e-9);
      EXPECT_NEAR(a[Dof::ShoulderRotation], 0.0, 1e-9);
    }
    {
      // Humerus turned inwards 30 deg with the elbow bent 90 deg: the hand swings towards the
      // belly (medially) and the humerus stays where it hangs.
      const JointAngles q0 = anatomical_pose({{Dof::ElbowFlexion, 90}});
      const JointAngles q = anatomical_pose({{Dof::ShoulderRotation, 30}, {Dof::ElbowFlexion, 90}});
      const Data d0 = fk(model, q0);
      const Data d = fk(model, q);
      const Eigen::Vector3d forearm0 =
          (d0.p_body_joint_m[j(Joint::Wrist)] - d0.p_body_joint_m[j(Joint::Elbow)]).normalized();
      const Eigen::Vector3d forearm =
          (d.p_body_joint_m[j(Joint::Wrist)] - d.p_body_joint_m[j(Joint::Elbow)]).normalized();
      EXPECT_NEAR(forearm0.dot(kForward), 1.0, 1e-9) << "elbow flexion bends forwards";
      EXPECT_NEAR(forearm.dot(-lateral), std::sin(30 * kDeg), 1e-9) << side_name(side);
      EXPECT_LT((humerus(d) + kUp).norm(), 1e-9);
      JointAngles qf = JointAngles::n_pose();
      qf[Dof::ShoulderRotation] += 30 * kDeg;
      const JointAngles a = to_convention(qf, AngleConvention::Anatomical);
      EXPECT_NEAR(a[Dof::ShoulderElevation], 0.0, 1e-9);
      EXPECT_NEAR(a[Dof::ShoulderAbduction], 0.0, 1e-9);
      EXPECT_NEAR(a[Dof::ShoulderRotation], 30 * kDeg, 1e-9);
    }
    {
      // Extension (arm backwards) and adduction read negative.
      const JointAngles back = anatomical_pose({{Dof::ShoulderElevation, -30}});
      EXPECT_NEAR(humerus(fk(model, back)).dot(kForward), -std::sin(30 * kDeg), 1e-9);
      const JointAngles in = anatomical_pose({{Dof::ShoulderAbduction, -10}});
      EXPECT_NEAR(humerus(fk(model, in)).dot(lateral), -std::sin(10 * kDeg), 1e-9);
    }
  }
}

TEST(AngleConventions, ElbowWristAndFingerMotionsReadTheirClinicalSignOnBothSides) {
  for (const Side side : kSides) {
    const Model model = Model::build(side);
    const Eigen::Vector3d lateral = lateral_sign(side) * Eigen::Vector3d::UnitX();
    const Data n = fk(model, JointAngles::n_pose());
    const Eigen::Quaterniond q_body_from_hand0 = n.q_body_from_segment[s(Segment::Hand)];
    // In the neutral the palm faces the thigh (medially) and the thumb points forwards.
    const Eigen::Vector3d palm_normal0 = q_body_from_hand0 * -Eigen::Vector3d::UnitY();
    EXPECT_NEAR(palm_normal0.dot(-lateral), 1.0, 1e-9) << side_name(side);
    // The hand's long axis (wrist to fingers) and its radial direction (towards the thumb, in the
    // palm plane: across the knuckles, without their stagger along the long axis).
    const Eigen::Vector3d long0 = q_body_from_hand0 * -Eigen::Vector3d::UnitZ();
    Eigen::Vector3d radial0 =
        n.p_body_joint_m[j(Joint::IndexProximal)] - n.p_body_joint_m[j(Joint::LittleProximal)];
    radial0 = (radial0 - radial0.dot(long0) * long0).normalized();
    EXPECT_NEAR(long0.dot(-kUp), 1.0, 1e-9);
    EXPECT_NEAR(radial0.dot(kForward), 1.0, 1e-9) << "thumb side forwards";

    {
      // Elbow flexion: the forearm swings forwards.
      const Data d = fk(model, anatomical_pose({{Dof::ElbowFlexion, 30}}));
      const Eigen::Vector3d f =
          (d.p_body_joint_m[j(Joint::Wrist)] - d.p_body_joint_m[j(Joint::Elbow)]).normalized();
      EXPECT_NEAR(f.dot(kForward), std::sin(30 * kDeg), 1e-9);
    }
    {
      // Pronation with the elbow bent 90 deg (the clinical test position, thumb up): the palm
      // turns down.
      const Data d0 = fk(model, anatomical_pose({{Dof::ElbowFlexion, 90}}));
      const Data d =
          fk(model, anatomical_pose({{Dof::ElbowFlexion, 90}, {Dof::ElbowSupination, 30}}));
      const Eigen::Vector3d palm0 = d0.q_body_from_segment[s(Segment::Hand)] * -kUp;
      const Eigen::Vector3d palm = d.q_body_from_segment[s(Segment::Hand)] * -kUp;
      EXPECT_NEAR(palm0.dot(-lateral), 1.0, 1e-9);
      EXPECT_NEAR(palm.dot(-kUp), std::sin(30 * kDeg), 1e-9) << side_name(side);
      JointAngles qf = JointAngles::n_pose();
      qf[Dof::ElbowSupination] = -30 * kDeg;  // the forward + turns the palm up
      EXPECT_NEAR(to_convention(qf, AngleConvention::Anatomical)[Dof::ElbowSupination], 30 * kDeg,
                  1e-12);
    }
    const auto hand_long_axis = [](const Data &d) {
      return Eigen::Vector3d(d.q_body_from_segment[s(Segment::Hand)] * -Eigen::Vector3d::UnitZ());
    };
    {
      // Wrist flexion: the hand bends towards the palm.
      const Data d = fk(model, anatomical_pose({{Dof::WristFlexion, 30}}));
      EXPECT_NEAR(hand_long_axis(d).dot(palm_normal0), std::sin(30 * kDeg), 1e-9);
    }
    {
      // Ulnar deviation: the hand bends towards the little finger's side.
      const Data d = fk(model, anatomical_pose({{Dof::WristDeviation, 20}}));
      EXPECT_NEAR(hand_long_axis(d).dot(-radial0), std::sin(20 * kDeg), 1e-9) << side_name(side);
      EXPECT_NEAR(hand_long_axis(d).dot(palm_normal0), 0.0, 1e-9);
      JointAngles qf = JointAngles::n_pose();
      qf[Dof::WristDeviation] = 20 * kDeg;  // the forward + is radial
      EXPECT_NEAR(to_convention(qf, AngleConvention::Anatomical)[Dof::WristDeviation], -20 * kDeg,
                  1e-12);
    }
    // Fingers: flexion curls towards the palm; abduction moves away from the middle finger
    // (the middle finger itself: towards the thumb).
    const std::array<Joint, 4> tips = {Joint::IndexTip, Joint::MiddleTip, Joint::RingTip,
                                       Joint::LittleTip};
    for (int f = 0; f < 4; ++f) {
      const auto mcp = static_cast<Dof>(static_cast<int>(Dof::IndexMcpFlexion) + 4 * f);
      const auto abd = static_cast<Dof>(static_cast<int>(mcp) + 1);
      const auto pip = static_cast<Dof>(static_cast<int>(mcp) + 2);
      const Joint tip = tips[static_cast<std::size_t>(f)];
      const Data flexed = fk(model, anatomical_pose({{mcp, 30}, {pip, 30}}));
      EXPECT_GT((flexed.p_body_joint_m[j(tip)] - n.p_body_joint_m[j(tip)]).dot(palm_normal0), 0.01)
          << dof_name(mcp, AngleConvention::Anatomical);
      const Data spread = fk(model, anatomical_pose({{abd, 15}}));
      const Eigen::Vector3d moved = spread.p_body_joint_m[j(tip)] - n.p_body_joint_m[j(tip)];
      // Away from the middle finger: radial for the index and middle, ulnar for ring and little.
      const double away = f <= 1 ? moved.dot(radial0) : -moved.dot(radial0);
      EXPECT_GT(away, 0.01) << dof_name(abd, AngleConvention::Anatomical) << " " << side_name(side);
      if (f == 0 || f >= 2) {
        const double before =
            (n.p_body_joint_m[j(tip)] - n.p_body_joint_m[j(Joint::MiddleTip)]).norm();
        const double after =
            (spread.p_body_joint_m[j(tip)] - spread.p_body_joint_m[j(Joint::MiddleTip)]).norm();
        EXPECT_GT(after, before + 0.01) << dof_name(abd, AngleConvention::Anatomical);
      }
    }
  }
}

// Random angles, uniformly inside each slot's typical range of @p convention.
JointAngles random_in_typical_ranges(std::mt19937_64 &rng, AngleConvention convention) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  JointAngles a;
  for (int i = 0; i < kDofCount; ++i) {
    const JointLimit r = typical_range(dof_at(i), convention);
    a.rad[static_cast<std::size_t>(i)] = r.lower_rad + (r.upper_rad - r.lower_rad) * u(rng);
  }
  return a;
}

TEST(AngleConventions, ToAndFromRoundTripInsideTheTypicalRangesBothSides) {
  std::mt19937_64 rng(20);
  for (const Side side : kSides) {
    const Model model = Model::build(side);
    for (const AngleConvention c : kBoth) {
      double worst_angle_rad = 0.0;
      double worst_pose_rad = 0.0;
      int compared_angles = 0;
      for (int trial = 0; trial < 2000; ++trial) {
        // Angles of convention c -> forward -> c again.
        const JointAngles a = random_in_typical_ranges(rng, c);
        const JointAngles q = from_convention(a, c);
        const JointAngles back = to_convention(q, c);
        // The pose is always the same ...
        worst_pose_rad = std::max(
            worst_pose_rad, pose_diff(fk(model, q), fk(model, from_convention(back, c))).angle_rad);
        // ... and the angles too where they lie on the decomposition's principal branch: the
        // shoulder's middle angle (abduction, both conventions) within +-90 deg. Beyond it the
        // same humerus orientation reads on the other branch (docs/joint-angles.md).
        if (std::fabs(a[Dof::ShoulderAbduction]) >= 89.0 * kDeg) continue;
        ++compared_angles;
        for (std::size_t k = 0; k < kDofCount; ++k) {
          worst_angle_rad = std::max(worst_angle_rad, std::fabs(back.rad[k] - a.rad[k]));
        }
      }
      EXPECT_LT(worst_angle_rad, 1e-9) << convention_name(c) << " " << side_name(side);
      EXPECT_LT(worst_pose_rad, 1e-9) << convention_name(c) << " " << side_name(side);
      EXPECT_GT(compared_angles, 800);
    }
  }
}

TEST(AngleConventions, ForwardSignIsExactWhereItIsGiven) {
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 100; ++trial) {
    const JointAngles q = random_in_typical_ranges(rng, AngleConvention::Forward);
    for (const AngleConvention c : kBoth) {
      const JointAngles a = to_convention(q, c);
      for (int i = 0; i < kDofCount; ++i) {
        const auto sign = forward_sign(dof_at(i), c);
        if (c == AngleConvention::Anatomical && i < 3) {
          EXPECT_FALSE(sign.has_value()) << dof_name(dof_at(i), c);
          continue;
        }
        ASSERT_TRUE(sign.has_value()) << dof_name(dof_at(i), c);
        EXPECT_TRUE(*sign == 1.0 || *sign == -1.0);
        EXPECT_EQ(a.rad[static_cast<std::size_t>(i)], *sign * q.rad[static_cast<std::size_t>(i)]);
      }
    }
  }
  EXPECT_EQ(forward_sign(Dof::ElbowSupination, AngleConvention::Anatomical), -1.0);
  EXPECT_EQ(forward_sign(Dof::WristDeviation, AngleConvention::Anatomical), -1.0);
  EXPECT_EQ(forward_sign(Dof::IndexMcpAbduction, AngleConvention::Anatomical), 1.0);
  EXPECT_EQ(forward_sign(Dof::MiddleMcpAbduction, AngleConvention::Anatomical), 1.0);
  EXPECT_EQ(forward_sign(Dof::RingMcpAbduction, AngleConvention::Anatomical), -1.0);
  EXPECT_EQ(forward_sign(Dof::LittleMcpAbduction, AngleConvention::Anatomical), -1.0);
}

TEST(AngleConventions, TypicalRangesAgreeBetweenTheConventions) {
  for (int i = 0; i < kDofCount; ++i) {
    for (const AngleConvention c : kBoth) {
      const JointLimit r = typical_range(dof_at(i), c);
      EXPECT_LT(r.lower_rad, r.upper_rad) << dof_name(dof_at(i), c);
    }
    const auto sign = forward_sign(dof_at(i), AngleConvention::Anatomical);
    if (!sign) continue;
    // Where a slot maps one-to-one, the forward range is the anatomical one mapped.
    const JointLimit a = typical_range(dof_at(i), AngleConvention::Anatomical);
    const JointLimit f = typical_range(dof_at(i), AngleConvention::Forward);
    EXPECT_DOUBLE_EQ(std::min(*sign * a.lower_rad, *sign * a.upper_rad), f.lower_rad);
    EXPECT_DOUBLE_EQ(std::max(*sign * a.lower_rad, *sign * a.upper_rad), f.upper_rad);
  }
  // A few published values (AAOS), degrees.
  const auto deg_of = [](Dof d) {
    const JointLimit r = typical_range(d, AngleConvention::Anatomical);
    return std::pair<double, double>(r.lower_rad / kDeg, r.upper_rad / kDeg);
  };
  EXPECT_NEAR(deg_of(Dof::ShoulderElevation).first, -60, 1e-9);
  EXPECT_NEAR(deg_of(Dof::ShoulderElevation).second, 180, 1e-9);
  EXPECT_NEAR(deg_of(Dof::ElbowFlexion).second, 150, 1e-9);
  EXPECT_NEAR(deg_of(Dof::WristDeviation).first, -20, 1e-9);  // radial 20
  EXPECT_NEAR(deg_of(Dof::WristDeviation).second, 30, 1e-9);  // ulnar 30
}

TEST(AngleConventions, ForwardShoulderRangesAreTheAnatomicalArcsInModelAngles) {
  // Each anatomical shoulder motion swept alone over its typical range: the model's angles on the
  // branch continuous from the neutral are the formulas of angles.cpp, and they stay inside the
  // forward typical range.
  const Model model = Model::build(Side::Right);
  struct Arc {
    Dof anatomical;
    std::function<JointAngles(double)> forward;
  };
  const std::array<Arc, 3> arcs = {{
      {Dof::ShoulderElevation,
       [](double t) {
         JointAngles q = JointAngles::n_pose();
         q[Dof::ShoulderElevation] = t - std::numbers::pi / 2;
         return q;
       }},
      {Dof::ShoulderAbduction,
       [](double t) {
         JointAngles q = JointAngles::n_pose();
         q[Dof::ShoulderAbduction] = t;
         return q;
       }},
      {Dof::ShoulderRotation,
       [](double t) {
         JointAngles q = JointAngles::n_pose();
         q[Dof::ShoulderRotation] = t - std::numbers::pi / 2;
         return q;
       }},
  }};
  for (const Arc &arc : arcs) {
    const JointLimit r = typical_range(arc.anatomical, AngleConvention::Anatomical);
    for (int k = 0; k <= 100; ++k) {
      const double t = r.lower_rad + (r.upper_rad - r.lower_rad) * k / 100.0;
      JointAngles a;
      a[arc.anatomical] = t;
      const JointAngles q = arc.forward(t);
      EXPECT_LT(pose_diff(fk(model, from_convention(a, AngleConvention::Anatomical)), fk(model, q))
                    .angle_rad,
                1e-9)
          << dof_name(arc.anatomical, AngleConvention::Anatomical) << " " << t / kDeg;
      for (int i = 0; i < 3; ++i) {
        const JointLimit f = typical_range(dof_at(i), AngleConvention::Forward);
        EXPECT_GE(q.rad[static_cast<std::size_t>(i)], f.lower_rad - 1e-12);
        EXPECT_LE(q.rad[static_cast<std::size_t>(i)], f.upper_rad + 1e-12);
      }
    }
  }
}

// --- the round trip target on the solver's output ---

using gk::test::to_raw;

TEST(AngleConventions, ExportedAnglesRebuildTheSolversPosesOnSimulatedSensorData) {
  // Simulated raw counts with the simulator's default sensor errors, converted with the glove's
  // factory unit calibration, fused by the QEKF, solved with the true mountings (a perfect pose
  // calibration). The angles a user exports (to_convention of the solver's angles), turned back
  // into poses by the model (from_convention, forward kinematics), give the solver's poses.
  for (const Side side : kSides) {
    gk::sim::SimConfig c;
    c.seed = 11;
    c.motion_duration_s = 30.0;
    c.rate_hz = 50;
    c.realtime = false;
    gk::sim::GloveSim sim(c, side);
    // The unit calibration the glove ships with (its flash's factory blob, as the engine reads it).
    const gk::sim::FactoryCalibration &factory =
        gk::sim::factory_calibration(sim.config(), side, gk::store::kDefaultBlobCapacityBytes);
    gk::store::BlobError blob_error;
    const auto record = gk::store::decode_blob(factory.blob, blob_error);
    ASSERT_TRUE(record.has_value()) << blob_error.message;
    std::array<cal::UnitConversion, kSegmentCount> conv;
    for (std::size_t k = 0; k < kSegmentCount; ++k) {
      ASSERT_TRUE(record->units[k].has_value()) << factory.problem;
      conv[k] = cal::UnitConversion::from(record->units[k]->calibration);
    }
    gk::fusion::QekfParams qp;
    qp.gyro_range_rad_s = sim.config().imu.ranges.gyro_range_dps * cal::kRadPerDeg;
    qp.accel_range_m_s2 = sim.config().imu.ranges.accel_range_g * cal::kStandardGravity_m_s2;
    std::vector<gk::fusion::Qekf<double>> filters(kSegmentCount, gk::fusion::Qekf<double>(qp));
    SideCalibration calibration;
    calibration.q_world_from_body = sim.q_world_from_body();
    for (std::size_t k = 0; k < kSegmentCount; ++k) {
      calibration.q_segment_from_imu[k] = sim.mounting(static_cast<Segment>(k)).q_segment_from_imu;
      calibration.unit_calibrated[k] = true;
    }
    const Model model = Model::build(side);
    Solver solver(model);
    ASSERT_FALSE(solver.set_calibration(calibration).has_value());

    auto frame = std::make_unique<gk::sim::SideFrame>();
    auto result = std::make_unique<SolveResult>();
    auto rebuilt = std::make_unique<Data>();
    SolverInput in;
    std::array<PoseDiff, 2> worst{};
    double worst_truth_rad = 0.0;
    int solved = 0;
    std::uint64_t last_us = 0;
    for (int i = 0; i < 20 * 50; ++i) {
      sim.next_frame(*frame);
      const double dt_s = i == 0 ? 0.02 : static_cast<double>(frame->raw.t_us - last_us) * 1e-6;
      last_us = frame->raw.t_us;
      for (std::size_t k = 0; k < kSegmentCount; ++k) {
        cal::UnitSample si;
        cal::convert_unit(to_raw(frame->raw.units[k]), conv[k], si);
        const auto out = filters[k].update(si.gyro_rad_s, si.accel_m_s2, si.mag_uT, dt_s);
        in.q_world_from_imu[k] = out.q_enu_from_imu;
        in.valid[k] = out.valid;
        in.heading_disturbed[k] = (out.status & gk::fusion::kStatusMagDisturbed) != 0;
      }
      in.t_ns = static_cast<std::int64_t>(std::llround(frame->t_s * 1e9));
      if (frame->t_s < 3.0) continue;  // the filters settle
      solver.solve(in, *result);
      ++solved;
      for (std::size_t k = 0; k < kSegmentCount; ++k) {
        worst_truth_rad = std::max(
            worst_truth_rad,
            angle_between(result->pose.q_body_from_segment[k], frame->pose.q_body_from_segment[k]));
      }
      for (std::size_t ci = 0; ci < 2; ++ci) {
        const AngleConvention conv_c = kBoth[ci];
        const JointAngles exported = to_convention(result->q, conv_c);
        forward_kinematics(model, from_convention(exported, conv_c), *rebuilt);
        const PoseDiff d = pose_diff(*rebuilt, result->pose);
        worst[ci].angle_rad = std::max(worst[ci].angle_rad, d.angle_rad);
        worst[ci].position_m = std::max(worst[ci].position_m, d.position_m);
      }
    }
    ASSERT_GT(solved, 800);
    for (std::size_t ci = 0; ci < 2; ++ci) {
      std::printf(
          "round trip %s %s: worst segment orientation %.2e deg, joint position %.2e m "
          "over %d frames (solver vs truth: worst %.1f deg)\n",
          side_name(side).data(), convention_name(kBoth[ci]).data(), worst[ci].angle_rad / kDeg,
          worst[ci].position_m, solved, worst_truth_rad / kDeg);
      EXPECT_LT(worst[ci].angle_rad, 0.01 * kDeg) << convention_name(kBoth[ci]);
      EXPECT_LT(worst[ci].position_m, 1e-6) << convention_name(kBoth[ci]);
    }
    // The data is real enough to matter: the solve follows the truth, not exactly.
    EXPECT_GT(worst_truth_rad, 0.1 * kDeg);
  }
}

}  // namespace
