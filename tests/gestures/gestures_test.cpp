// SPDX-License-Identifier: Apache-2.0
// The gesture stage on poses of the model itself (forward kinematics of known angles): curl and
// splay at their zero and against the angles that made them, pinch strength against a known tip
// gap, the pinch and grab hysteresis (and an invalid frame holding it), the aim pose's frame, and
// refused parameters.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "gestures/gestures.hpp"
#include "sim/motion.hpp"
#include "skeleton/model.hpp"

namespace {

using gk::gestures::Event;
using gk::gestures::Events;
using gk::gestures::HandGestures;
using gk::gestures::HandJoints;
using gk::gestures::Params;
using gk::gestures::Tracker;
using gk::skeleton::Dof;
using gk::skeleton::Joint;
using gk::skeleton::JointAngles;
using gk::skeleton::Side;

constexpr Side kSides[] = {Side::Left, Side::Right};

HandJoints pose_at(Side side, const JointAngles &q) {
  const gk::skeleton::Model model = gk::skeleton::Model::build(side);
  gk::skeleton::Data data;
  gk::skeleton::forward_kinematics(model, q, data);
  return gk::gestures::joints_from(side, data);
}

Dof finger_dof(int finger, int k) {  // k: 0 MCP flexion, 1 abduction, 2 PIP, 3 DIP
  return static_cast<Dof>(static_cast<int>(Dof::IndexMcpFlexion) + 4 * finger + k);
}

// Moves the thumb tip to @p gap_m (surface to surface) from finger f's tip, along the line
// between them.
void set_gap(HandJoints &h, int f, double gap_m) {
  const int thumb = static_cast<int>(Joint::ThumbTip);
  const int tip = static_cast<int>(Joint::IndexTip) + 5 * f;
  const Eigen::Vector3d away = (h.p_body_joint_m[thumb] - h.p_body_joint_m[tip]).normalized();
  h.p_body_joint_m[thumb] =
      h.p_body_joint_m[tip] + away * (gap_m + h.radius_m[thumb] + h.radius_m[tip]);
}

TEST(Gestures, ForwardPoseIsStraightTogetherAndOpen) {
  for (Side side : kSides) {
    HandGestures g;
    gk::gestures::compute(Params{}, pose_at(side, JointAngles::forward_pose()), g);
    EXPECT_EQ(g.digit_valid, 0x1Fu);
    EXPECT_EQ(g.pinch_valid, 0xFu);
    EXPECT_TRUE(g.grab_valid);
    for (int d = 0; d < gk::gestures::kDigitCount; ++d) EXPECT_NEAR(g.curl[d], 0.0, 1e-9) << d;
    for (int d = 1; d < gk::gestures::kDigitCount; ++d) EXPECT_NEAR(g.splay[d], 0.0, 1e-9) << d;
    EXPECT_EQ(g.grab_strength, 0.0);
    for (int f = 0; f < 4; ++f) {
      EXPECT_GT(g.pinch_gap_m[f], 0.03) << f;  // the thumb lies apart from every fingertip
      EXPECT_LT(g.pinch_strength[f], 0.5) << f;
    }
  }
}

TEST(Gestures, CurlIsTheFlexionSumOverItsFullRange) {
  const Params p;
  for (Side side : kSides) {
    JointAngles q = JointAngles::forward_pose();
    const double flex[4][3] = {{0.2, 0.3, 0.1}, {0.6, 0.9, 0.4}, {1.2, 1.4, 0.8}, {1.5, 1.7, 1.2}};
    for (int f = 0; f < 4; ++f) {
      q[finger_dof(f, 0)] = flex[f][0];
      q[finger_dof(f, 2)] = flex[f][1];
      q[finger_dof(f, 3)] = flex[f][2];
    }
    HandGestures g;
    gk::gestures::compute(p, pose_at(side, q), g);
    double mean = 0.0;
    for (int f = 0; f < 4; ++f) {
      const double full = p.finger_curl_full_rad[f][0] + p.finger_curl_full_rad[f][1] +
                          p.finger_curl_full_rad[f][2];
      const double expected = (flex[f][0] + flex[f][1] + flex[f][2]) / full;
      EXPECT_NEAR(g.curl[f + 1], expected, 1e-9) << f;
      mean += 0.25 * expected;
    }
    EXPECT_NEAR(g.grab_strength,
                (mean - p.grab_open_curl) / (p.grab_closed_curl - p.grab_open_curl), 1e-9);
    // Hyperextension counts 0, a fist beyond the full range saturates at 1.
    q[finger_dof(0, 0)] = -0.4;
    q[finger_dof(0, 2)] = 0.0;
    q[finger_dof(0, 3)] = 0.0;
    gk::gestures::compute(p, pose_at(side, q), g);
    EXPECT_NEAR(g.curl[1], 0.0, 1e-12);
  }
}

TEST(Gestures, ThumbCurlFollowsItsMcpAndIp) {
  const Params p;
  for (Side side : kSides) {
    JointAngles q = JointAngles::forward_pose();
    // The thumb's joint frames are not its flexion axes (docs/calibration.md: the thumb's
    // orientation is the model's own), so its curl grows with MCP and IP flexion, from 0 in the
    // forward pose, but is not their sum over the range.
    double last = 0.0;
    for (double flex : {0.2, 0.4, 0.6, 0.8}) {
      q[Dof::ThumbMcpFlexion] = flex;
      q[Dof::ThumbIpFlexion] = flex;
      HandGestures g;
      gk::gestures::compute(p, pose_at(side, q), g);
      EXPECT_GT(g.curl[0], last + 0.05) << flex;
      EXPECT_LT(g.curl[0], 2.0 * flex / (p.thumb_curl_full_rad[0] + p.thumb_curl_full_rad[1]));
      last = g.curl[0];
    }
  }
}

TEST(Gestures, SplayIsTheAngleToTheNeighbourInThePalmPlane) {
  const Params p;
  for (Side side : kSides) {
    JointAngles q = JointAngles::forward_pose();
    q[finger_dof(0, 1)] = 0.2;    // index towards the thumb
    q[finger_dof(3, 1)] = -0.14;  // little away from the ring finger
    HandGestures g;
    gk::gestures::compute(p, pose_at(side, q), g);
    EXPECT_NEAR(g.splay[1], 0.2 / p.finger_splay_full_rad, 1e-6);   // index - middle
    EXPECT_NEAR(g.splay[2], 0.0, 1e-9);                             // middle - ring
    EXPECT_NEAR(g.splay[3], 0.14 / p.finger_splay_full_rad, 1e-6);  // ring - little
    EXPECT_NEAR(g.splay[4], 0.14 / p.finger_splay_full_rad, 1e-6);  // little - ring
    // Flexion does not change it (the angle is taken in the palm plane).
    q[finger_dof(0, 0)] = 0.8;
    gk::gestures::compute(p, pose_at(side, q), g);
    EXPECT_NEAR(g.splay[1], 0.2 / p.finger_splay_full_rad, 1e-6);
  }
}

TEST(Gestures, PinchStrengthIsLinearInTheTipGap) {
  const Params p;
  HandJoints h = pose_at(Side::Right, JointAngles::forward_pose());
  for (int f = 0; f < 4; ++f) {
    for (double gap : {-0.002, 0.0, 0.010, 0.020, 0.030, 0.045, 0.08}) {
      set_gap(h, f, gap);
      HandGestures g;
      gk::gestures::compute(p, h, g);
      EXPECT_NEAR(g.pinch_gap_m[f], gap, 1e-9);
      const double expected = std::clamp(
          (p.pinch_open_gap_m - gap) / (p.pinch_open_gap_m - p.pinch_closed_gap_m), 0.0, 1.0);
      EXPECT_NEAR(g.pinch_strength[f], expected, 1e-9) << f << " " << gap;
    }
  }
}

TEST(Gestures, PinchHysteresisBeginsAndEndsOnceAndHoldsOverAnInvalidFrame) {
  Tracker tracker;
  const Params &p = tracker.params();
  HandJoints h = pose_at(Side::Left, JointAngles::forward_pose());
  const auto gap_for = [&](double strength) {
    return p.pinch_open_gap_m - strength * (p.pinch_open_gap_m - p.pinch_closed_gap_m);
  };
  struct Step {
    double strength;
    bool valid;
    int begins, ends;
    bool pinching;
  };
  const Step steps[] = {
      {0.5, true, 0, 0, false},  {0.84, true, 0, 0, false}, {0.86, true, 1, 0, true},
      {0.95, true, 0, 0, true},  {0.7, true, 0, 0, true},   {0.0, false, 0, 0, true},
      {0.61, true, 0, 0, true},  {0.59, true, 0, 1, false}, {0.84, true, 0, 0, false},
      {0.9, false, 0, 0, false}, {1.0, true, 1, 0, true},
  };
  const int thumb = static_cast<int>(Joint::ThumbTip);
  // Only the middle finger's pinch is decided: the other tips are not valid (moving the thumb
  // to the middle tip brings it near the index and ring tips too).
  std::uint32_t others = 0;
  for (int f : {0, 2, 3}) others |= 1u << (static_cast<int>(Joint::IndexTip) + 5 * f);
  for (const Step &s : steps) {
    set_gap(h, 1, gap_for(s.strength));
    h.valid_joints = (s.valid ? ~0u : ~(1u << thumb)) & ~others;
    HandGestures g;
    Events events;
    tracker.update(h, g, events);
    int begins = 0;
    int ends = 0;
    for (int i = 0; i < events.count; ++i) {
      EXPECT_EQ(events.items[i].finger, 1);
      (events.items[i].kind == Event::Kind::PinchBegin ? begins : ends)++;
    }
    EXPECT_EQ(begins, s.begins) << s.strength;
    EXPECT_EQ(ends, s.ends) << s.strength;
    EXPECT_EQ((g.pinching >> 1) & 1u, s.pinching ? 1u : 0u) << s.strength;
    EXPECT_EQ(g.pinching & ~2u, 0u);
  }
  // The other side has its own state; reset forgets both without events.
  HandJoints r = pose_at(Side::Right, JointAngles::forward_pose());
  r.valid_joints &= ~others;
  HandGestures g;
  Events events;
  tracker.update(r, g, events);
  EXPECT_EQ(g.pinching, 0u);
  EXPECT_EQ(events.count, 0);
  tracker.reset();
  tracker.update(h, g, events);
  EXPECT_EQ(events.count, 1);  // begins again: the state was forgotten
  EXPECT_EQ(events.items[0].kind, Event::Kind::PinchBegin);
}

TEST(Gestures, GrabBeginsInAFistAndEndsWhenTheHandOpens) {
  Tracker tracker;
  JointAngles fist = JointAngles::forward_pose();
  for (int f = 0; f < 4; ++f) {
    fist[finger_dof(f, 0)] = 1.35;
    fist[finger_dof(f, 2)] = 1.6;
    fist[finger_dof(f, 3)] = 0.9;
  }
  HandGestures g;
  Events events;
  tracker.update(pose_at(Side::Right, fist), g, events);
  EXPECT_EQ(g.grab_strength, 1.0);
  EXPECT_TRUE(g.grabbing);
  ASSERT_EQ(events.count, 1);
  EXPECT_EQ(events.items[0].kind, Event::Kind::GrabBegin);
  tracker.update(pose_at(Side::Right, JointAngles::forward_pose()), g, events);
  EXPECT_FALSE(g.grabbing);
  ASSERT_EQ(events.count, 1);
  EXPECT_EQ(events.items[0].kind, Event::Kind::GrabEnd);
}

TEST(Gestures, AimRunsFromTheShoulderThroughTheHandWithYUp) {
  for (Side side : kSides) {
    const HandJoints h = pose_at(side, JointAngles::forward_pose());
    HandGestures g;
    gk::gestures::compute(Params{}, h, g);
    ASSERT_TRUE(g.aim.valid);
    const Eigen::Matrix3d r = g.aim.q_body_from_aim.toRotationMatrix();
    EXPECT_NEAR((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-9);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-9);
    const Eigen::Vector3d ray =
        (g.aim.p_body_aim_m - h.p_body_joint_m[static_cast<int>(Joint::Shoulder)]).normalized();
    EXPECT_NEAR((-r.col(2) - ray).norm(), 0.0, 1e-9);
    // Arms straight forward: the ray points forward (-Z), +Y up, the origin in front.
    EXPECT_LT(ray.z(), -0.95);
    EXPECT_GT(r.col(1).y(), 0.95);
    EXPECT_LT(g.aim.p_body_aim_m.z(), -0.5);
    // Curling the fingers does not swing it.
    JointAngles q = JointAngles::forward_pose();
    for (int f = 0; f < 4; ++f) q[finger_dof(f, 0)] = 1.2;
    HandGestures curled;
    gk::gestures::compute(Params{}, pose_at(side, q), curled);
    EXPECT_LT(g.aim.q_body_from_aim.angularDistance(curled.aim.q_body_from_aim), 1e-9);
  }
}

TEST(Gestures, InvalidJointsGiveNoValues) {
  HandJoints h = pose_at(Side::Right, JointAngles::forward_pose());
  h.valid_joints &= ~(1u << static_cast<int>(Joint::MiddleTip));   // pinch 1
  h.valid_joints &= ~(1u << static_cast<int>(Joint::RingDistal));  // ring curl, so the grab
  h.valid_joints &= ~(1u << static_cast<int>(Joint::Shoulder));    // the aim
  HandGestures g;
  gk::gestures::compute(Params{}, h, g);
  EXPECT_EQ(g.pinch_valid, 0xFu & ~2u);
  EXPECT_EQ(g.digit_valid, 0x1Fu & ~(1u << 3));
  EXPECT_FALSE(g.grab_valid);
  EXPECT_FALSE(g.aim.valid);
}

TEST(Gestures, BadParamsAreRefusedNamingTheField) {
  const auto refused = [](auto change, const char *field) {
    Params p;
    change(p);
    const auto error = gk::gestures::validate(p);
    ASSERT_TRUE(error.has_value()) << field;
    EXPECT_NE(error->find(field), std::string::npos) << *error;
    EXPECT_THROW(Tracker{p}, std::invalid_argument);
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  refused([&](Params &p) { p.pinch_open_gap_m = nan; }, "pinch_open_gap_m");
  refused([](Params &p) { p.pinch_closed_gap_m = 0.05; }, "pinch_closed_gap_m");
  refused([](Params &p) { p.pinch_end_strength = 0.9; }, "pinch_end_strength");
  refused([](Params &p) { p.grab_begin_strength = 1.5; }, "grab_begin_strength");
  refused([](Params &p) { p.grab_open_curl = 0.8; }, "grab curls");
  refused([](Params &p) { p.finger_curl_full_rad[2][1] = 0.0; }, "finger_curl_full_rad[2][1]");
  refused([&](Params &p) { p.thumb_curl_full_rad[1] = nan; }, "thumb_curl_full_rad[1]");
  refused([](Params &p) { p.thumb_splay_zero_rad = 1.0; }, "thumb splay");
  EXPECT_FALSE(gk::gestures::validate(Params{}).has_value());
  Tracker t;
  Params bad;
  bad.pinch_begin_strength = 0.1;
  EXPECT_THROW(t.set_params(bad), std::invalid_argument);
  EXPECT_EQ(t.params().pinch_begin_strength, Params{}.pinch_begin_strength);
}

TEST(GesturesTruth, ThePinchBlockLabelsEachHoldInOrder) {
  // The evaluation's truth (sim/motion.hpp kPinchLabels): in the pinch motion and in the default
  // mix, each pinch block holds index, middle, ring, little in turn, each hold labelled and inside
  // its block, the phases in the order of their begin times, the pose still during a hold.
  using gk::sim::MotionKind;
  for (MotionKind kind : {MotionKind::Pinch, MotionKind::Default}) {
    const gk::sim::Motion m =
        gk::sim::Motion::build({kind, 2, 300.0}, gk::skeleton::JointLimits::defaults());
    double last_begin = -1.0;
    int blocks = 0;
    int next = 0;
    double block_end = -1.0;
    for (const gk::sim::MotionPhase &ph : m.phases()) {
      EXPECT_GE(ph.t_begin_s, last_begin) << ph.label;
      last_begin = ph.t_begin_s;
      if (ph.label == "pinch") {
        EXPECT_EQ(next, 0) << "a block ended before its four holds";
        ++blocks;
        block_end = ph.t_end_s;
        continue;
      }
      if (ph.label.rfind("pinch_", 0) != 0) continue;
      EXPECT_EQ(ph.label, gk::sim::kPinchLabels[next]);
      EXPECT_LE(ph.t_end_s, block_end);
      EXPECT_NEAR(ph.t_end_s - ph.t_begin_s, 0.3, 1e-9);
      JointAngles a;
      JointAngles b;
      m.evaluate(ph.t_begin_s, Side::Right, a);
      m.evaluate(ph.t_end_s, Side::Right, b);
      for (std::size_t d = 0; d < gk::skeleton::kDofCount; ++d) {
        EXPECT_NEAR(a.rad[d], b.rad[d], 1e-12);
      }
      next = (next + 1) % 4;
    }
    EXPECT_GE(blocks, kind == MotionKind::Pinch ? 20 : 2);
    EXPECT_EQ(next, 0);
  }
}

}  // namespace
