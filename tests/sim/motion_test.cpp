// SPDX-License-Identifier: Apache-2.0
// Tests of the scripted motions: deterministic for a seed, inside the joint limits, C2-smooth
// (bounded jerk), calibration poses held exactly, and the sensor-calibration sweep covering the
// sphere of directions.
#include "sim/motion.hpp"

#include "sim/glove_sim.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace gk::sim {
namespace {

using skeleton::Dof;
using skeleton::JointAngles;
using skeleton::Side;

constexpr Side kSides[] = {Side::Left, Side::Right};

TEST(SimMotion, NamesRoundTrip) {
  EXPECT_EQ(motion_names().size(), 11u);
  for (std::size_t i = 0; i < motion_names().size(); ++i) {
    EXPECT_EQ(motion_from_name(motion_names()[i]), static_cast<MotionKind>(i));
    EXPECT_EQ(motion_name(static_cast<MotionKind>(i)), motion_names()[i]);
  }
  EXPECT_EQ(motion_from_name("sensor_calibration"), MotionKind::SensorCalibration);
  EXPECT_EQ(motion_from_name("wizard"), MotionKind::Wizard);
  EXPECT_FALSE(motion_from_name("dance").has_value());
}

TEST(SimMotion, RejectsBadDurationAndLimits) {
  EXPECT_THROW((void)Motion::build({MotionKind::Fist, 1, 0.0}, skeleton::JointLimits::defaults()),
               std::invalid_argument);
  EXPECT_THROW(
      (void)Motion::build({MotionKind::Fist, 1, std::nan("")}, skeleton::JointLimits::defaults()),
      std::invalid_argument);
  skeleton::JointLimits bad = skeleton::JointLimits::defaults();
  bad[Dof::WristFlexion] = {1.0, -1.0};
  EXPECT_THROW((void)Motion::build({MotionKind::Fist, 1, 10.0}, bad), std::invalid_argument);
}

TEST(SimMotion, DeterministicForASeed) {
  const auto limits = skeleton::JointLimits::defaults();
  const Motion a = Motion::build({MotionKind::Default, 42, 120.0}, limits);
  const Motion b = Motion::build({MotionKind::Default, 42, 120.0}, limits);
  const Motion c = Motion::build({MotionKind::Default, 43, 120.0}, limits);
  double max_diff_c = 0.0;
  for (double t = 0.0; t < 120.0; t += 0.37) {
    for (Side side : kSides) {
      JointAngles qa, qb, qc;
      a.evaluate(t, side, qa);
      b.evaluate(t, side, qb);
      c.evaluate(t, side, qc);
      EXPECT_EQ(qa.rad, qb.rad) << t;
      for (std::size_t i = 0; i < skeleton::kDofCount; ++i) {
        max_diff_c = std::max(max_diff_c, std::abs(qa.rad[i] - qc.rad[i]));
      }
    }
  }
  EXPECT_GT(max_diff_c, 0.1);  // another seed is another motion
}

TEST(SimMotion, EveryMotionStaysInsideTheLimitsAndIsSmooth) {
  const auto limits = skeleton::JointLimits::defaults();
  const skeleton::Model model = skeleton::Model::build(Side::Right);
  for (std::size_t k = 0; k < motion_names().size(); ++k) {
    const auto kind = static_cast<MotionKind>(k);
    const Motion m = Motion::build({kind, 7, 60.0}, limits);
    ASSERT_GT(m.script_duration_s(), 5.0) << motion_name(kind);
    // Third differences at h = 1 ms: a jump of the acceleration a would show as a/h, so a bound
    // of 500 rad/s^3 proves C2 (any step > 0.5 rad/s^2 fails) and bounds the jerk.
    const double h = 1e-3;
    double max_jerk = 0.0;
    double max_rate = 0.0;
    for (Side side : kSides) {
      for (double t = h; t + 2 * h < m.script_duration_s(); t += 0.0071) {
        JointAngles q0, q1, q2, q3;
        m.evaluate(t - h, side, q0);
        m.evaluate(t, side, q1);
        m.evaluate(t + h, side, q2);
        m.evaluate(t + 2 * h, side, q3);
        ASSERT_TRUE(model.within_limits(q1)) << motion_name(kind) << " t=" << t;
        for (std::size_t i = 0; i < skeleton::kDofCount; ++i) {
          const double jerk = (q3.rad[i] - 3 * q2.rad[i] + 3 * q1.rad[i] - q0.rad[i]) / (h * h * h);
          max_jerk = std::max(max_jerk, std::abs(jerk));
          max_rate = std::max(max_rate, std::abs(q2.rad[i] - q1.rad[i]) / h);
        }
      }
    }
    EXPECT_LT(max_jerk, 500.0) << motion_name(kind);
    EXPECT_LT(max_rate, 8.0) << motion_name(kind);   // rad/s: human joint speeds
    EXPECT_GT(max_rate, 0.02) << motion_name(kind);  // and it does move
  }
}

TEST(SimMotion, SoftLimitIsIdentityInsideAndNeverReachesTheLimit) {
  const skeleton::JointLimit l{-1.0, 1.0};
  EXPECT_DOUBLE_EQ(soft_limit(0.5, l, 0.03), 0.5);
  EXPECT_DOUBLE_EQ(soft_limit(0.97, l, 0.03), 0.97);
  EXPECT_LT(soft_limit(1.05, l, 0.03), 1.0);
  EXPECT_GT(soft_limit(1.05, l, 0.03), 0.99);
  EXPECT_GT(soft_limit(-1.05, l, 0.03), -1.0);
  EXPECT_LE(soft_limit(50.0, l, 0.03), 1.0);  // far outside: at the limit, never beyond
  EXPECT_GE(soft_limit(-50.0, l, 0.03), -1.0);
  // C1 at the joint: the slope just outside is ~1.
  EXPECT_NEAR((soft_limit(0.9701, l, 0.03) - soft_limit(0.97, l, 0.03)) / 1e-4, 1.0, 1e-3);
}

TEST(SimMotion, CalibrationHoldsTheExactPoses) {
  const Motion m =
      Motion::build({MotionKind::Calibration, 3, 30.0}, skeleton::JointLimits::defaults());
  int n_pose = 0;
  int forward = 0;
  for (const MotionPhase &p : m.phases()) {
    const bool is_n = p.label == "n_pose";
    const bool is_f = p.label == "forward_pose";
    if (!is_n && !is_f) continue;
    EXPECT_GE(p.t_end_s - p.t_begin_s, 2.0);
    (is_n ? n_pose : forward)++;
    const JointAngles expected = is_n ? JointAngles::n_pose() : JointAngles::forward_pose();
    for (double t = p.t_begin_s; t <= p.t_end_s; t += 0.1) {
      for (Side side : kSides) {
        JointAngles q;
        m.evaluate(t, side, q);
        for (std::size_t i = 0; i < skeleton::kDofCount; ++i) {
          EXPECT_NEAR(q.rad[i], expected.rad[i], 1e-12) << p.label << " " << i;
        }
      }
    }
  }
  EXPECT_EQ(n_pose, 1);
  EXPECT_EQ(forward, 1);
  // The N-pose comes first, then the forward pose.
  ASSERT_GE(m.phases().size(), 2u);
  EXPECT_EQ(m.phases()[0].label, "n_pose");
  EXPECT_EQ(m.phases()[1].label, "forward_pose");
  EXPECT_NEAR(m.phases()[0].t_begin_s, 1.5, 1e-12);
}

TEST(SimMotion, DefaultStartsWithCalibrationAndMixesTheOthers) {
  const Motion m =
      Motion::build({MotionKind::Default, 9, 200.0}, skeleton::JointLimits::defaults());
  ASSERT_GE(m.phases().size(), 5u);
  EXPECT_EQ(m.phases()[0].label, "n_pose");
  EXPECT_EQ(m.phases()[1].label, "forward_pose");
  EXPECT_EQ(m.phases()[2].label, "sensor_calibration");
  for (std::string_view name :
       {"finger_waves", "fist", "pinch", "wrist_circles", "pronation", "arm_swing", "rest"}) {
    bool found = false;
    for (const MotionPhase &p : m.phases()) found = found || p.label == name;
    EXPECT_TRUE(found) << name;
  }
  EXPECT_GE(m.script_duration_s(), 200.0);
}

TEST(SimMotion, SensorCalibrationTurnsTheHandThroughAllDirections) {
  // Gravity seen from the hand and the forearm must come from every side: the six axis directions
  // and the eight octant diagonals each within 35 deg of some sample.
  const Motion m =
      Motion::build({MotionKind::SensorCalibration, 5, 40.0}, skeleton::JointLimits::defaults());
  for (Side side : kSides) {
    const skeleton::Model model = skeleton::Model::build(side);
    for (skeleton::Segment seg :
         {skeleton::Segment::Hand, skeleton::Segment::Forearm, skeleton::Segment::IndexDistal}) {
      std::vector<Eigen::Vector3d> targets;
      for (int a = 0; a < 3; ++a) {
        for (double s : {-1.0, 1.0}) {
          Eigen::Vector3d v = Eigen::Vector3d::Zero();
          v(a) = s;
          targets.push_back(v);
        }
      }
      for (int o = 0; o < 8; ++o) {
        targets.push_back(
            Eigen::Vector3d(o & 1 ? 1 : -1, o & 2 ? 1 : -1, o & 4 ? 1 : -1).normalized());
      }
      std::vector<double> best(targets.size(), -1.0);
      skeleton::Data d;
      for (double t = 0.0; t < m.script_duration_s(); t += 0.05) {
        JointAngles q;
        m.evaluate(t, side, q);
        skeleton::forward_kinematics(model, q, d);
        const Eigen::Vector3d g_seg =
            d.q_body_from_segment[static_cast<std::size_t>(seg)].conjugate() *
            Eigen::Vector3d(0, -1, 0);
        for (std::size_t i = 0; i < targets.size(); ++i)
          best[i] = std::max(best[i], g_seg.dot(targets[i]));
      }
      for (std::size_t i = 0; i < targets.size(); ++i) {
        EXPECT_GT(best[i], std::cos(35.0 * M_PI / 180.0))
            << skeleton::side_name(side) << " " << skeleton::segment_name(seg) << " direction "
            << targets[i].transpose();
      }
    }
  }
}

TEST(SimMotion, SensorCalibrationHoldsStillInManyOrientations) {
  // The accelerometer ellipsoid fit takes rest samples only: the motion must hold still (exactly,
  // in the ground truth) for about a second in each of many orientations of the hand.
  const Motion m =
      Motion::build({MotionKind::SensorCalibration, 5, 40.0}, skeleton::JointLimits::defaults());
  const skeleton::Model model = skeleton::Model::build(Side::Right);
  const double dt = 0.01;
  std::vector<Eigen::Vector3d> hold_gravity_hand;
  int still_steps = 0;
  JointAngles previous;
  m.evaluate(0.0, Side::Right, previous);
  for (double t = dt; t < m.script_duration_s(); t += dt) {
    JointAngles q;
    m.evaluate(t, Side::Right, q);
    double change = 0.0;
    for (std::size_t i = 0; i < skeleton::kDofCount; ++i) {
      change = std::max(change, std::abs(q.rad[i] - previous.rad[i]));
    }
    previous = q;
    still_steps = change > 1e-12 ? 0 : still_steps + 1;
    if (still_steps == 90) {  // still for 0.9 s: one hold
      skeleton::Data d;
      skeleton::forward_kinematics(model, q, d);
      hold_gravity_hand.push_back(
          d.q_body_from_segment[static_cast<std::size_t>(skeleton::Segment::Hand)].conjugate() *
          Eigen::Vector3d(0, -1, 0));
    }
  }
  ASSERT_GE(hold_gravity_hand.size(), 16u);
  // Distinct orientations: each hold's gravity direction differs from every earlier one by more
  // than 20 deg for most holds, and they span all three axes both ways.
  std::size_t distinct = 0;
  for (std::size_t i = 0; i < hold_gravity_hand.size(); ++i) {
    bool is_new = true;
    for (std::size_t j = 0; j < i; ++j) {
      is_new =
          is_new && hold_gravity_hand[i].dot(hold_gravity_hand[j]) < std::cos(20.0 * M_PI / 180);
    }
    distinct += is_new ? 1 : 0;
  }
  EXPECT_GE(distinct, 12u);
  for (int a = 0; a < 3; ++a) {
    double lo = 1.0;
    double hi = -1.0;
    for (const Eigen::Vector3d &g : hold_gravity_hand) {
      lo = std::min(lo, g(a));
      hi = std::max(hi, g(a));
    }
    EXPECT_LT(lo, -0.7) << "axis " << a;
    EXPECT_GT(hi, 0.7) << "axis " << a;
  }
}

// The calibration wizard's script: the sensor-calibration holds, 4 s perfectly still for the gyro
// bias, then the default motion (pose calibration first), in that order and with those lengths.
TEST(SimMotion, WizardRunsTheCalibrationStepsInOrder) {
  const auto limits = skeleton::JointLimits::defaults();
  const Motion w = Motion::build({MotionKind::Wizard, 4, 120.0}, limits);
  ASSERT_GE(w.phases().size(), 6u);
  const MotionPhase &sweep = w.phases()[0];
  const MotionPhase &still = w.phases()[1];
  const MotionPhase &n_pose = w.phases()[2];
  const MotionPhase &forward = w.phases()[3];
  EXPECT_EQ(sweep.label, "sensor_calibration");
  EXPECT_EQ(still.label, "gyro_bias");
  EXPECT_EQ(n_pose.label, "n_pose");
  EXPECT_EQ(forward.label, "forward_pose");
  // 20 holds of 1.25 s with 1.5 s moves, and the move back to rest: 56.5 s.
  EXPECT_NEAR(sweep.t_begin_s, 0.0, 1e-12);
  EXPECT_NEAR(sweep.t_end_s, 56.5, 1e-9);
  EXPECT_NEAR(still.t_begin_s, sweep.t_end_s, 1e-12);
  EXPECT_NEAR(still.t_end_s - still.t_begin_s, 4.0, 1e-9);
  // The pose calibration as the default motion starts: 1.5 s move, N-pose 2.5 s, 2 s move,
  // forward pose 2.5 s.
  EXPECT_NEAR(n_pose.t_begin_s, still.t_end_s + 1.5, 1e-9);
  EXPECT_NEAR(n_pose.t_end_s - n_pose.t_begin_s, 2.5, 1e-9);
  EXPECT_NEAR(forward.t_begin_s, n_pose.t_end_s + 2.0, 1e-9);
  EXPECT_NEAR(forward.t_end_s - forward.t_begin_s, 2.5, 1e-9);
  EXPECT_GE(w.script_duration_s(), 120.0);

  // The holds are those of the sensor_calibration motion, and what follows the still step is the
  // default motion of the same seed, shifted.
  const Motion holds = Motion::build({MotionKind::SensorCalibration, 4, 50.0}, limits);
  const Motion def = Motion::build({MotionKind::Default, 4, 120.0}, limits);
  const double shift = still.t_end_s;
  double max_diff = 0.0;
  for (Side side : kSides) {
    JointAngles a, b;
    for (double t = 0.0; t < sweep.t_end_s; t += 0.37) {
      w.evaluate(t, side, a);
      holds.evaluate(t, side, b);
      for (std::size_t i = 0; i < skeleton::kDofCount; ++i) {
        max_diff = std::max(max_diff, std::abs(a.rad[i] - b.rad[i]));
      }
    }
    // From the N-pose on: Default starts in it, the wizard moves there from the rest pose.
    for (double t = 1.5; t < 55.0; t += 0.41) {
      w.evaluate(t + shift, side, a);
      def.evaluate(t, side, b);
      for (std::size_t i = 0; i < skeleton::kDofCount; ++i) {
        max_diff = std::max(max_diff, std::abs(a.rad[i] - b.rad[i]));
      }
    }
  }
  EXPECT_LT(max_diff, 1e-9);
}

TEST(SimMotion, WizardGyroBiasStepIsPerfectlyStill) {
  const Motion w = Motion::build({MotionKind::Wizard, 2, 100.0}, skeleton::JointLimits::defaults());
  const MotionPhase &still = w.phases()[1];
  ASSERT_EQ(still.label, "gyro_bias");
  for (Side side : kSides) {
    JointAngles q0, q;
    w.evaluate(still.t_begin_s, side, q0);
    for (double t = still.t_begin_s; t <= still.t_end_s; t += 0.05) {
      w.evaluate(t, side, q);
      for (std::size_t i = 0; i < skeleton::kDofCount; ++i) {
        ASSERT_EQ(q.rad[i], q0.rad[i]) << "t=" << t << " dof " << i;
      }
    }
  }
  // At the sensors: no rotation and gravity alone, every unit of both gloves, while the motion
  // before and after the step does move.
  SimConfig c;
  c.motion = MotionKind::Wizard;
  c.motion_duration_s = 100.0;
  c.realtime = false;
  for (Side side : kSides) {
    GloveSim glove(c, side);
    SideFrame f;
    double max_still_rate = 0.0;
    double max_rate_after = 0.0;
    double max_specific_force_error = 0.0;
    for (double t = still.t_begin_s - 1.0; t < still.t_end_s + 3.0; t += 0.01) {
      glove.truth_at(t, f);
      for (const UnitTruth &u : f.units) {
        const double rate = u.sample.gyro_rad_s.norm();
        // (The truth's rates are finite differences: keep clear of the phase's edges.)
        if (t >= still.t_begin_s + 0.01 && t <= still.t_end_s - 0.01) {
          max_still_rate = std::max(max_still_rate, rate);
          max_specific_force_error =
              std::max(max_specific_force_error,
                       std::abs(u.sample.accel_m_s2.norm() - c.environment.gravity_m_s2));
        } else if (t > still.t_end_s) {
          max_rate_after = std::max(max_rate_after, rate);
        }
      }
    }
    EXPECT_LT(max_still_rate, 1e-9) << skeleton::side_name(side);
    EXPECT_LT(max_specific_force_error, 1e-9) << skeleton::side_name(side);
    EXPECT_GT(max_rate_after, 0.1) << skeleton::side_name(side);  // the default motion moves
  }
}

}  // namespace
}  // namespace gk::sim

namespace gk::sim {
namespace {

// The wearer through a sequence of cues, some closer together than a blend: C2 and inside the
// limits throughout (the third-difference bound of EveryMotionStaysInsideTheLimitsAndIsSmooth),
// each task reached once its blend is over, and back on the motion at its own time at the end.
TEST(SimWearer, FollowsEveryCueSmoothlyAndReturnsToTheMotion) {
  const auto limits = skeleton::JointLimits::defaults();
  const skeleton::Model model = skeleton::Model::build(Side::Right);
  const MotionParams params{MotionKind::FingerWaves, 3, 200.0};
  Wearer w(params, limits);
  const Motion alone = Motion::build(params, limits);
  const struct {
    WearerTask task;
    double t_s;
  } cues[] = {
      {WearerTask::SensorSweep, 2.0},
      {WearerTask::FollowMotion, 9.3},
      {WearerTask::KeepStill, 10.0},  // inside the previous blend
      {WearerTask::NPose, 20.0},
      {WearerTask::ForwardPose, 22.0},  // ignored: already doing it
      {WearerTask::FollowMotion, 40.0},
  };
  for (const auto &c : cues) w.cue(c.task, c.t_s);
  EXPECT_EQ(w.task(), WearerTask::FollowMotion);
  const double h = 1e-3;
  double max_jerk = 0.0;
  for (Side side : kSides) {
    for (double t = h; t < 45.0; t += 0.0037) {
      JointAngles q0, q1, q2, q3;
      w.evaluate(t - h, side, q0);
      w.evaluate(t, side, q1);
      w.evaluate(t + h, side, q2);
      w.evaluate(t + 2 * h, side, q3);
      ASSERT_TRUE(model.within_limits(q1)) << "t=" << t;
      for (std::size_t i = 0; i < skeleton::kDofCount; ++i) {
        const double jerk = (q3.rad[i] - 3 * q2.rad[i] + 3 * q1.rad[i] - q0.rad[i]) / (h * h * h);
        max_jerk = std::max(max_jerk, std::abs(jerk));
      }
    }
  }
  EXPECT_LT(max_jerk, 500.0);
  // Before the first cue, and a blend after the last: the motion itself.
  JointAngles a, b;
  for (double t : {0.5, 1.9, 41.6, 44.0}) {
    w.evaluate(t, Side::Left, a);
    alone.evaluate(t, Side::Left, b);
    for (std::size_t i = 0; i < skeleton::kDofCount; ++i) EXPECT_EQ(a.rad[i], b.rad[i]) << t;
  }
  // Keeping still: no joint moves between two times after the blend.
  w.evaluate(12.0, Side::Right, a);
  w.evaluate(19.5, Side::Right, b);
  for (std::size_t i = 0; i < skeleton::kDofCount; ++i) EXPECT_EQ(a.rad[i], b.rad[i]);
  // The pose sequence: the N-pose held 1.5..4 s after its cue, the forward pose 6..8.5 s.
  w.evaluate(23.0, Side::Right, a);
  EXPECT_NEAR(a[skeleton::Dof::ShoulderElevation],
              JointAngles::n_pose()[skeleton::Dof::ShoulderElevation], 0.05);
  w.evaluate(27.0, Side::Right, a);
  EXPECT_NEAR(a[skeleton::Dof::ShoulderElevation], 0.0, 0.05);
}

TEST(SimWearer, ACueCannotRewriteThePast) {
  const auto limits = skeleton::JointLimits::defaults();
  Wearer w({MotionKind::Rest, 1, 100.0}, limits);
  w.cue(WearerTask::SensorSweep, 5.0);
  w.cue(WearerTask::KeepStill, 3.0);  // earlier than the last cue: taken at 5 s
  JointAngles a, b;
  w.evaluate(4.9, Side::Left, a);
  Wearer rest({MotionKind::Rest, 1, 100.0}, limits);
  rest.evaluate(4.9, Side::Left, b);
  for (std::size_t i = 0; i < skeleton::kDofCount; ++i) EXPECT_EQ(a.rad[i], b.rad[i]);
  EXPECT_THROW(w.cue(WearerTask::NPose, std::nan("")), std::invalid_argument);
}

}  // namespace
}  // namespace gk::sim

namespace gk::sim {
namespace {

// A motion that does the step itself when cued is left as it is: the default motion starts with
// the N-pose and forward-pose holds, so a pose run cued at its first frame changes nothing of it
// (a separate simulator of the same seed is its truth).
TEST(SimWearer, AMotionThatDoesTheStepItselfIsLeftAsItIs) {
  const auto limits = skeleton::JointLimits::defaults();
  const MotionParams params{MotionKind::Default, 4, 100.0};
  Wearer w(params, limits);
  const Motion alone = Motion::build(params, limits);
  w.cue(WearerTask::NPose, 0.01);
  w.cue(WearerTask::ForwardPose, 4.3);   // the engine saw the N-pose hold end
  w.cue(WearerTask::FollowMotion, 8.6);  // and the forward pose's
  JointAngles a, b;
  double worst = 0.0;
  for (double t = 0.0; t < 20.0; t += 0.013) {
    w.evaluate(t, Side::Right, a);
    alone.evaluate(t, Side::Right, b);
    for (std::size_t i = 0; i < skeleton::kDofCount; ++i) {
      worst = std::max(worst, std::abs(a.rad[i] - b.rad[i]));
    }
  }
  EXPECT_LT(worst, 1e-12);
}

// The gap between the thumb tip's and finger f's tip sphere (OpenXR radii), metres, on the default
// hand: what the gesture stage calls pinch_gap_m on the true pose.
double true_tip_gap(const skeleton::Model &model, skeleton::Data &data, const JointAngles &q,
                    int f) {
  skeleton::forward_kinematics(model, q, data);
  const auto thumb = static_cast<std::size_t>(skeleton::Joint::ThumbTip);
  const auto tip =
      static_cast<std::size_t>(skeleton::Joint::IndexTip) + 5 * static_cast<std::size_t>(f);
  return (data.p_body_joint_m[thumb] - data.p_body_joint_m[tip]).norm() -
         data.joint_radius_m[thumb] - data.joint_radius_m[tip];
}

TEST(SimMotion, TheThumbTouchesAFingerTipOnlyInThePinchHolds) {
  // Physically plausible contacts, the truth of pinch detection (tests/gestures): in each labelled
  // pinch hold the thumb tip meets that finger's tip (pads touching: 0..5 mm between the tip
  // spheres, never through each other); a tip gap under 5 mm elsewhere only on the way into or
  // out of such a hold (within 0.4 s of it); and outside the pinch blocks every tip stays 15 mm
  // or more from the thumb's (no fist or finger wave brings them together: 15 mm is where the
  // default pinch begins).
  constexpr double kContact_m = 0.005;
  constexpr double kNear_s = 0.4;  // the minimum-jerk moves close the last 5 mm in <= 0.35 s
  constexpr double kClear_m = 0.015;
  const auto limits = skeleton::JointLimits::defaults();
  skeleton::Data data;
  struct Case {
    MotionKind kind;
    double duration_s;
  };
  for (const Case c : {Case{MotionKind::Default, 780.0}, Case{MotionKind::Pinch, 30.0},
                       Case{MotionKind::Fist, 30.0}, Case{MotionKind::FingerWaves, 30.0}}) {
    const Motion m = Motion::build({c.kind, 1, c.duration_s}, limits);
    std::vector<MotionPhase> holds;
    std::vector<MotionPhase> blocks;
    for (const MotionPhase &ph : m.phases()) {
      if (ph.label.rfind("pinch_", 0) == 0) holds.push_back(ph);
      if (ph.label == "pinch") blocks.push_back(ph);
    }
    ASSERT_EQ(holds.empty(), c.kind != MotionKind::Default && c.kind != MotionKind::Pinch);
    for (const Side side : kSides) {
      const skeleton::Model model = skeleton::Model::build(side);
      JointAngles q;
      int contacts_in_holds = 0;
      for (const MotionPhase &h : holds) {
        const auto f =
            static_cast<int>(std::find(std::begin(kPinchLabels), std::end(kPinchLabels), h.label) -
                             std::begin(kPinchLabels));
        ASSERT_LT(f, 4) << h.label;
        double worst_m = 0.0;
        double least_m = 1.0;
        for (double t = h.t_begin_s; t <= h.t_end_s; t += 0.01) {
          m.evaluate(t, side, q);
          const double gap = true_tip_gap(model, data, q, f);
          worst_m = std::max(worst_m, gap);
          least_m = std::min(least_m, gap);
        }
        EXPECT_LE(worst_m, kContact_m) << h.label << " at " << h.t_begin_s << " s";
        EXPECT_GE(least_m, 0.0) << h.label << " at " << h.t_begin_s << " s";
        contacts_in_holds += worst_m <= kContact_m && least_m >= 0.0;
      }
      EXPECT_EQ(contacts_in_holds, static_cast<int>(holds.size()));
      const auto within = [](const std::vector<MotionPhase> &phases, double t, double pad_s,
                             std::string_view label) {
        return std::any_of(phases.begin(), phases.end(), [&](const MotionPhase &p) {
          return (label.empty() || p.label == label) && t >= p.t_begin_s - pad_s &&
                 t <= p.t_end_s + pad_s;
        });
      };
      int stray = 0;
      double least_clear_m = 1.0;
      double least_m = 1.0;  // anywhere: the tips never pass through each other
      for (double t = 0.0; t < m.script_duration_s(); t += 0.01) {
        m.evaluate(t, side, q);
        const bool in_block = within(blocks, t, 0.0, {});
        for (int f = 0; f < 4; ++f) {
          const double gap = true_tip_gap(model, data, q, f);
          if (gap < kContact_m && !within(holds, t, kNear_s, kPinchLabels[f])) {
            if (++stray <= 5) ADD_FAILURE() << "tip contact of finger " << f << " at " << t << " s";
          }
          if (!in_block) least_clear_m = std::min(least_clear_m, gap);
          least_m = std::min(least_m, gap);
        }
      }
      EXPECT_EQ(stray, 0) << motion_name(c.kind);
      EXPECT_GE(least_clear_m, kClear_m) << motion_name(c.kind);
      EXPECT_GE(least_m, 0.0) << motion_name(c.kind);
    }
  }
}

}  // namespace
}  // namespace gk::sim
