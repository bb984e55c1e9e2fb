// SPDX-License-Identifier: Apache-2.0
// Tests of the hand geometry (docs/body-model.md): the defaults reproduce the model of GloveKit 0.8
// bit for bit, a changed length moves exactly what it should, and bad geometries are refused with
// the field's name.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "skeleton/model.hpp"

namespace gk::skeleton {
namespace {

constexpr Side kSides[] = {Side::Left, Side::Right};

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}
bool same_bits(const Eigen::Vector3d &a, const Eigen::Vector3d &b) {
  return same_bits(a.x(), b.x()) && same_bits(a.y(), b.y()) && same_bits(a.z(), b.z());
}

// The ratios and expressions of model.cpp before the geometry became settable (GloveKit 0.8),
// written out again here: the model built from measurements alone must still equal them exactly.
struct OldFinger {
  double mcp_x_hw, mcp_z_hl, proximal_hl, intermediate_hl, distal_hl, radius_scale;
};
constexpr OldFinger kOldFingers[4] = {{-0.30, 0.440, 0.265, 0.143, 0.118, 1.00},
                                      {-0.08, 0.445, 0.277, 0.170, 0.108, 1.04},
                                      {+0.13, 0.410, 0.259, 0.165, 0.107, 0.98},
                                      {+0.32, 0.365, 0.206, 0.117, 0.093, 0.86}};

void expect_old_model(const Model &model, const BodyMeasurements &m) {
  const double hl = m.hand_length_m;
  const double hw = m.hand_width_m;
  const bool left = model.side() == Side::Left;
  auto pos = [left](double x, double y, double z) { return Eigen::Vector3d(left ? -x : x, y, z); };
  const auto seg = [&](Segment s) -> const SegmentInfo & { return model.segment(s); };
  const auto site = [&](Joint j) -> const JointSite & { return model.joint(j); };

  EXPECT_TRUE(same_bits(seg(Segment::Hand).length_m, kOldFingers[1].mcp_z_hl * hl));
  EXPECT_TRUE(same_bits(seg(Segment::Hand).radius_m, 0.15 * hw));
  EXPECT_TRUE(same_bits(seg(Segment::ThumbMetacarpal).p_parent_joint_m,
                        pos(-0.52 * hw, -0.12 * hw, -0.10 * hl)));
  EXPECT_TRUE(same_bits(seg(Segment::ThumbMetacarpal).length_m, 0.251 * hl));
  EXPECT_TRUE(same_bits(seg(Segment::ThumbProximal).p_parent_joint_m, pos(0, 0, -0.251 * hl)));
  EXPECT_TRUE(same_bits(seg(Segment::ThumbProximal).length_m, 0.196 * hl));
  EXPECT_TRUE(same_bits(seg(Segment::ThumbDistal).p_parent_joint_m, pos(0, 0, -0.196 * hl)));
  EXPECT_TRUE(same_bits(seg(Segment::ThumbDistal).length_m, 0.158 * hl));
  EXPECT_TRUE(same_bits(seg(Segment::ThumbMetacarpal).radius_m, 0.16 * hw));
  EXPECT_TRUE(
      same_bits(site(Joint::ThumbTip).p_segment_joint_m, Eigen::Vector3d(0, 0, -0.158 * hl)));
  EXPECT_TRUE(same_bits(site(Joint::Palm).radius_m, 0.25 * hw));
  EXPECT_TRUE(same_bits(site(Joint::Wrist).radius_m, 0.25 * hw));
  EXPECT_TRUE(same_bits(site(Joint::ThumbMetacarpal).radius_m, 0.20 * hw));
  EXPECT_TRUE(same_bits(site(Joint::ThumbProximal).radius_m, 0.13 * hw));
  EXPECT_TRUE(same_bits(site(Joint::ThumbDistal).radius_m, 0.115 * hw));
  EXPECT_TRUE(same_bits(site(Joint::ThumbTip).radius_m, 0.10 * hw));
  EXPECT_TRUE(
      same_bits(site(Joint::Palm).p_segment_joint_m, 0.5 * pos(-0.08 * hw, 0, -0.445 * hl)));
  for (int f = 0; f < 4; ++f) {
    const OldFinger &g = kOldFingers[f];
    const auto prox = static_cast<Segment>(static_cast<int>(Segment::IndexProximal) + 3 * f);
    const auto inter = static_cast<Segment>(static_cast<int>(prox) + 1);
    const auto dist = static_cast<Segment>(static_cast<int>(prox) + 2);
    const double r = g.radius_scale * hw;
    EXPECT_TRUE(same_bits(seg(prox).p_parent_joint_m, pos(g.mcp_x_hw * hw, 0, -g.mcp_z_hl * hl)));
    EXPECT_TRUE(same_bits(seg(prox).length_m, g.proximal_hl * hl));
    EXPECT_TRUE(same_bits(seg(prox).radius_m, 0.11 * r));
    EXPECT_TRUE(same_bits(seg(inter).p_parent_joint_m, pos(0, 0, -g.proximal_hl * hl)));
    EXPECT_TRUE(same_bits(seg(inter).length_m, g.intermediate_hl * hl));
    EXPECT_TRUE(same_bits(seg(inter).radius_m, 0.095 * r));
    EXPECT_TRUE(same_bits(seg(dist).p_parent_joint_m, pos(0, 0, -g.intermediate_hl * hl)));
    EXPECT_TRUE(same_bits(seg(dist).length_m, g.distal_hl * hl));
    EXPECT_TRUE(same_bits(seg(dist).radius_m, 0.085 * r));
    const auto first = static_cast<Joint>(static_cast<int>(Joint::IndexMetacarpal) + 5 * f);
    const auto j = [first](int k) { return static_cast<Joint>(static_cast<int>(first) + k); };
    EXPECT_TRUE(same_bits(site(j(0)).p_segment_joint_m, pos(g.mcp_x_hw * hw, 0, -0.06 * hl)));
    EXPECT_TRUE(same_bits(site(j(4)).p_segment_joint_m, Eigen::Vector3d(0, 0, -g.distal_hl * hl)));
    const double radii[5] = {0.15 * r, 0.12 * r, 0.10 * r, 0.09 * r, 0.085 * r};
    for (int k = 0; k < 5; ++k) {
      EXPECT_TRUE(same_bits(site(j(k)).radius_m, radii[k])) << joint_name(j(k));
    }
  }
}

TEST(HandGeometry, DefaultModelIsBitForBitTheOldOne) {
  BodyMeasurements other;
  other.hand_length_m = 0.203;
  other.hand_width_m = 0.0917;
  for (const BodyMeasurements &m : {BodyMeasurements{}, other}) {
    for (Side side : kSides) {
      SCOPED_TRACE(fmt::format("{} hand_length {}", side_name(side), m.hand_length_m));
      const Model a = Model::build(side, m);
      expect_old_model(a, m);
      // Built with the explicit default geometry: the same bits again, FK included.
      const Model b = Model::build(side, m, HandGeometry::from_measurements(m));
      EXPECT_TRUE(bit_identical(a.geometry(), b.geometry()));
      JointAngles q = JointAngles::n_pose();
      q[Dof::IndexMcpFlexion] = 0.4;
      q[Dof::ThumbCmcAbduction] = 0.3;
      Data da, db;
      forward_kinematics(a, q, da);
      forward_kinematics(b, q, db);
      for (std::size_t jj = 0; jj < kJointCount; ++jj) {
        EXPECT_TRUE(same_bits(da.p_body_joint_m[jj], db.p_body_joint_m[jj]));
        EXPECT_TRUE(same_bits(da.joint_radius_m[jj], db.joint_radius_m[jj]));
      }
    }
  }
}

TEST(HandGeometry, DefaultsAreValidOverTheWholeHumanRangeOfMeasurements) {
  for (double hl : {0.08, 0.185, 0.35}) {
    for (double hw : {0.04, 0.085, 0.16}) {
      BodyMeasurements m;
      m.hand_length_m = hl;
      m.hand_width_m = hw;
      const auto why = validate(HandGeometry::from_measurements(m));
      EXPECT_FALSE(why.has_value()) << hl << " x " << hw << ": " << why.value_or("");
    }
  }
}

TEST(HandGeometry, ALongerPhalanxMovesTheFingertipByExactlyThatMuch) {
  const BodyMeasurements m;
  const HandGeometry base = HandGeometry::from_measurements(m);
  constexpr double kDelta_m = 0.004;
  for (Side side : kSides) {
    for (int f = 0; f < kFingerCount; ++f) {
      for (int phalanx = 0; phalanx < 3; ++phalanx) {
        HandGeometry g = base;
        FingerLengths &fl = g.finger[static_cast<std::size_t>(f)];
        double &length = phalanx == 0   ? fl.proximal_m
                         : phalanx == 1 ? fl.intermediate_m
                                        : fl.distal_m;
        length += kDelta_m;
        Data d0, d1;
        forward_kinematics(Model::build(side, m, base), JointAngles::forward_pose(), d0);
        forward_kinematics(Model::build(side, m, g), JointAngles::forward_pose(), d1);
        const auto tip =
            static_cast<std::size_t>(Joint::IndexTip) + 5 * static_cast<std::size_t>(f);
        // Forward pose: every finger points along body -Z, so the tip moves by -delta in z only.
        const Eigen::Vector3d moved = d1.p_body_joint_m[tip] - d0.p_body_joint_m[tip];
        EXPECT_NEAR(moved.x(), 0.0, 1e-15);
        EXPECT_NEAR(moved.y(), 0.0, 1e-15);
        EXPECT_NEAR(moved.z(), -kDelta_m, 1e-15);
        // Nothing proximal of the lengthened phalanx moves, nor any other finger.
        const std::size_t first_moving = tip - 3 + static_cast<std::size_t>(phalanx);
        for (std::size_t j = 0; j < kHandJointCount; ++j) {
          const bool same_finger = j >= tip - 4 && j <= tip;
          if (same_finger && j >= first_moving) continue;
          EXPECT_TRUE(same_bits(d0.p_body_joint_m[j], d1.p_body_joint_m[j]))
              << joint_name(static_cast<Joint>(j));
        }
      }
    }
    // The thumb: its tip moves by the change of the distal length, along the thumb.
    HandGeometry g = base;
    g.thumb.distal_m += kDelta_m;
    Data d0, d1;
    forward_kinematics(Model::build(side, m, base), JointAngles::forward_pose(), d0);
    forward_kinematics(Model::build(side, m, g), JointAngles::forward_pose(), d1);
    const auto tip = static_cast<std::size_t>(Joint::ThumbTip);
    EXPECT_NEAR((d1.p_body_joint_m[tip] - d0.p_body_joint_m[tip]).norm(), kDelta_m, 1e-15);
  }
}

TEST(HandGeometry, KnucklesAndTheThumbBaseGoWhereTheyAreSetMirroredOnTheLeft) {
  const BodyMeasurements m;
  HandGeometry g = HandGeometry::from_measurements(m);
  g[Finger::Ring].p_hand_mcp_m = Eigen::Vector3d(0.012, 0.003, -0.09);
  g.thumb.p_hand_cmc_m = Eigen::Vector3d(-0.04, -0.012, -0.02);
  g.joint_radius_m[static_cast<std::size_t>(Joint::RingTip)] = 0.0071;
  for (Side side : kSides) {
    const Model model = Model::build(side, m, g);
    Data d;
    forward_kinematics(model, JointAngles::forward_pose(), d);
    const double sx = side == Side::Left ? -1.0 : 1.0;
    const Eigen::Vector3d wrist = d.p_body_joint_m[static_cast<std::size_t>(Joint::Wrist)];
    const Eigen::Vector3d ring =
        d.p_body_joint_m[static_cast<std::size_t>(Joint::RingProximal)] - wrist;
    EXPECT_TRUE(ring.isApprox(Eigen::Vector3d(sx * 0.012, 0.003, -0.09), 1e-12))
        << ring.transpose();
    const Eigen::Vector3d cmc =
        d.p_body_joint_m[static_cast<std::size_t>(Joint::ThumbMetacarpal)] - wrist;
    EXPECT_TRUE(cmc.isApprox(Eigen::Vector3d(sx * -0.04, -0.012, -0.02), 1e-12)) << cmc.transpose();
    EXPECT_EQ(d.joint_radius_m[static_cast<std::size_t>(Joint::RingTip)], 0.0071);
    EXPECT_TRUE(bit_identical(model.geometry(), g));  // stored in right-hand coordinates
  }
}

std::string refusal(const HandGeometry &g) {
  try {
    (void)Model::build(Side::Right, BodyMeasurements{}, g);
  } catch (const std::invalid_argument &e) {
    EXPECT_EQ(validate(g).value_or(""), e.what());
    return e.what();
  }
  return "";
}

TEST(HandGeometry, BadFieldsAreRefusedByName) {
  const HandGeometry base = HandGeometry::from_measurements(BodyMeasurements{});
  struct Case {
    const char *field;
    void (*edit)(HandGeometry &);
  };
  const Case cases[] = {
      {"fingers.index.proximal_m", [](HandGeometry &g) { g[Finger::Index].proximal_m = 0.0; }},
      {"fingers.middle.intermediate_m",
       [](HandGeometry &g) { g[Finger::Middle].intermediate_m = std::nan(""); }},
      {"fingers.ring.distal_m", [](HandGeometry &g) { g[Finger::Ring].distal_m = -0.02; }},
      // 2.5 cm given as 2.5: centimetres for metres
      {"fingers.little.proximal_m", [](HandGeometry &g) { g[Finger::Little].proximal_m = 2.5; }},
      {"fingers.index.mcp_m[2]", [](HandGeometry &g) { g[Finger::Index].p_hand_mcp_m.z() = 0.01; }},
      {"fingers.middle.mcp_m[0]",
       [](HandGeometry &g) { g[Finger::Middle].p_hand_mcp_m.x() = 0.5; }},
      {"fingers.ring.mcp_m[1]",
       [](HandGeometry &g) { g[Finger::Ring].p_hand_mcp_m.y() = INFINITY; }},
      {"fingers.little.metacarpal_base_m[2]",
       [](HandGeometry &g) { g[Finger::Little].p_hand_metacarpal_m.z() = -0.1; }},
      {"thumb.cmc_m[1]", [](HandGeometry &g) { g.thumb.p_hand_cmc_m.y() = -0.3; }},
      {"thumb.metacarpal_m", [](HandGeometry &g) { g.thumb.metacarpal_m = 0.0; }},
      {"thumb.proximal_m", [](HandGeometry &g) { g.thumb.proximal_m = 0.5; }},
      {"thumb.distal_m", [](HandGeometry &g) { g.thumb.distal_m = std::nan(""); }},
      {"joint_radius_m.palm", [](HandGeometry &g) { g.joint_radius_m[0] = 0.0; }},
      {"joint_radius_m.little_tip", [](HandGeometry &g) { g.joint_radius_m[25] = 0.2; }},
  };
  EXPECT_EQ(refusal(base), "");
  for (const Case &c : cases) {
    HandGeometry g = base;
    c.edit(g);
    const std::string why = refusal(g);
    EXPECT_NE(why.find(c.field), std::string::npos) << c.field << ": " << why;
  }
  HandGeometry outside = base;
  outside[Finger::Index].p_hand_mcp_m.z() = 0.01;  // proximal of the wrist
  EXPECT_NE(refusal(outside).find("outside the hand"), std::string::npos) << refusal(outside);
}

/// The C API hands the lengths over as floats, and the float nearest a documented edge may lie
/// just outside it (0.08f is 0.0799999982): every edge of docs/body-model.md typed as a C float
/// is accepted, and a float just beyond it refused.
TEST(HandGeometry, TheDocumentedEdgesAreAcceptedAsCFloats) {
  const auto f = [](float v) { return static_cast<double>(v); };
  struct Edge {
    double BodyMeasurements::*field;
    float lo, hi;
  };
  const Edge edges[] = {{&BodyMeasurements::hand_length_m, 0.08f, 0.35f},
                        {&BodyMeasurements::hand_width_m, 0.04f, 0.16f},
                        {&BodyMeasurements::forearm_length_m, 0.10f, 0.45f},
                        {&BodyMeasurements::upper_arm_length_m, 0.12f, 0.50f},
                        {&BodyMeasurements::shoulder_width_m, 0.15f, 0.60f}};
  for (const Edge &e : edges) {
    for (float v : {e.lo, e.hi}) {
      BodyMeasurements m;
      m.*e.field = f(v);
      EXPECT_FALSE(validate(m).has_value()) << v << ": " << validate(m).value_or("");
    }
    for (float v : {e.lo * 0.999f, e.hi * 1.001f}) {
      BodyMeasurements m;
      m.*e.field = f(v);
      EXPECT_TRUE(validate(m).has_value()) << v;
    }
  }
  const HandGeometry base = HandGeometry::from_measurements(BodyMeasurements{});
  const auto accepted = [&](void (*edit)(HandGeometry &)) {
    HandGeometry g = base;
    edit(g);
    return refusal(g);
  };
  EXPECT_EQ(accepted([](HandGeometry &g) { g[Finger::Index].proximal_m = double{0.005f}; }), "");
  EXPECT_EQ(accepted([](HandGeometry &g) { g[Finger::Index].proximal_m = double{0.12f}; }), "");
  EXPECT_NE(accepted([](HandGeometry &g) { g[Finger::Index].proximal_m = double{0.0049f}; }), "");
  EXPECT_EQ(accepted([](HandGeometry &g) { g[Finger::Ring].p_hand_mcp_m.z() = double{-0.02f}; }),
            "");
  EXPECT_NE(accepted([](HandGeometry &g) { g[Finger::Ring].p_hand_mcp_m.z() = double{-0.019f}; }),
            "");
  EXPECT_EQ(accepted([](HandGeometry &g) { g[Finger::Index].p_hand_metacarpal_m.z() = 0.05f; }),
            "");
  EXPECT_EQ(accepted([](HandGeometry &g) { g.thumb.p_hand_cmc_m.y() = double{-0.06f}; }), "");
  EXPECT_EQ(accepted([](HandGeometry &g) { g.joint_radius_m[3] = double{0.001f}; }), "");
  EXPECT_EQ(accepted([](HandGeometry &g) { g.joint_radius_m[3] = double{0.06f}; }), "");
  EXPECT_NE(accepted([](HandGeometry &g) { g.joint_radius_m[3] = double{0.0609f}; }), "");
}

}  // namespace
}  // namespace gk::skeleton
