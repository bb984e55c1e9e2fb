// SPDX-License-Identifier: Apache-2.0
#include "sim/motion.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <numbers>
#include <random>
#include <stdexcept>

namespace gk::sim {

using skeleton::Dof;
using skeleton::JointAngles;
using skeleton::Side;

namespace {

constexpr std::array<std::string_view, 11> kMotionNames = {
    "calibration", "finger_waves",       "fist", "pinch",   "wrist_circles", "pronation",
    "arm_swing",   "sensor_calibration", "rest", "default", "wizard",
};

// Quintic smoothstep 10u^3 - 15u^4 + 6u^5: the minimum-jerk profile; value 0 -> 1 with first and
// second derivatives zero at both ends, so pieces joined with it are C2.
double smooth5(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

Dof finger_dof(int finger,
               int k) {  // finger 0..3 (index..little), k: 0 MCP flex, 1 abd, 2 PIP, 3 DIP
  return static_cast<Dof>(static_cast<int>(Dof::IndexMcpFlexion) + 4 * finger + k);
}

void set_fingers(JointAngles &q, double mcp, double pip, double dip) {
  for (int f = 0; f < 4; ++f) {
    q[finger_dof(f, 0)] = mcp;
    q[finger_dof(f, 2)] = pip;
    q[finger_dof(f, 3)] = dip;
  }
}
void set_thumb(JointAngles &q, double cmc_flexion, double cmc_abduction, double mcp, double ip) {
  q[Dof::ThumbCmcFlexion] = cmc_flexion;
  q[Dof::ThumbCmcAbduction] = cmc_abduction;
  q[Dof::ThumbMcpFlexion] = mcp;
  q[Dof::ThumbIpFlexion] = ip;
}

// Arms hanging relaxed: elbows and fingers slightly bent.
JointAngles rest_pose() {
  JointAngles q = JointAngles::n_pose();
  q[Dof::ShoulderElevation] = -1.45;
  q[Dof::ShoulderAbduction] = 0.08;
  q[Dof::ShoulderRotation] = -1.45;
  q[Dof::ElbowFlexion] = 0.25;
  q[Dof::ElbowSupination] = 0.1;
  q[Dof::WristFlexion] = 0.1;
  set_fingers(q, 0.25, 0.35, 0.2);
  set_thumb(q, 0.1, 0.15, 0.15, 0.15);
  return q;
}

// Hands held in front of the body, elbows bent, palms roughly down: where hand motions are done.
JointAngles work_pose() {
  JointAngles q = JointAngles::n_pose();
  q[Dof::ShoulderElevation] = -0.75;
  q[Dof::ShoulderAbduction] = 0.15;
  q[Dof::ShoulderRotation] = -1.0;
  q[Dof::ElbowFlexion] = 1.5;
  q[Dof::ElbowSupination] = -0.5;
  set_fingers(q, 0.1, 0.1, 0.05);
  set_thumb(q, 0.05, 0.15, 0.05, 0.05);
  return q;
}

// A fist, the thumb tucked across the backs of the index and middle intermediate phalanges
// (its tip over their midpoints, touching them), 27 mm or more from every fingertip: solved once
// with the forward kinematics of the default hand (tests/sim/motion_test.cpp checks the gaps).
JointAngles fist_pose() {
  JointAngles q = work_pose();
  set_fingers(q, 1.35, 1.6, 0.9);
  set_thumb(q, -0.17, 0.3, 0.75, 0.84);
  return q;
}

// The fingers of the fist closed, the thumb still straight beside them: the fist closes in two
// moves, fingers first, so that the thumb never crosses the fingertips' path (it opens in the
// reverse order).
JointAngles fist_thumb_out_pose() {
  JointAngles q = fist_pose();
  q[Dof::ThumbMcpFlexion] = 0.1;
  q[Dof::ThumbIpFlexion] = 0.1;
  return q;
}

// The thumb tip meets the tip of finger f (0 index .. 3 little), the pads touching: a gap of
// 2.5 mm between the OpenXR tip spheres. Solved once (Hooke-Jeeves on the default hand's forward
// kinematics, near the previous hand-set angles, DIP about 2/3 of PIP); kept as fixed angles.
JointAngles pinch_pose(int f) {
  struct PinchAngles {
    double cmc_flexion, cmc_abduction, thumb_mcp, thumb_ip, mcp, pip, dip;
  };
  static constexpr std::array<PinchAngles, 4> kPinch = {{
      {0.072, 0.494, 0.353, 0.453, 0.832, 0.673, 0.435},
      {0.242, 0.493, 0.331, 0.411, 0.810, 0.783, 0.504},
      {0.386, 0.466, 0.395, 0.355, 0.852, 0.701, 0.457},
      {0.530, 0.400, 0.500, 0.444, 0.900, 0.678, 0.440},
  }};
  const PinchAngles &a = kPinch[static_cast<std::size_t>(f)];
  JointAngles q = work_pose();
  set_thumb(q, a.cmc_flexion, a.cmc_abduction, a.thumb_mcp, a.thumb_ip);
  for (int g = 0; g < 4; ++g) {
    q[finger_dof(g, 0)] = g == f ? a.mcp : 0.15;
    q[finger_dof(g, 2)] = g == f ? a.pip : 0.15;
    q[finger_dof(g, 3)] = g == f ? a.dip : 0.1;
  }
  return q;
}

}  // namespace

std::string_view motion_name(MotionKind kind) {
  return kMotionNames[static_cast<std::size_t>(kind)];
}

std::optional<MotionKind> motion_from_name(std::string_view name) {
  for (std::size_t i = 0; i < kMotionNames.size(); ++i) {
    if (kMotionNames[i] == name) return static_cast<MotionKind>(i);
  }
  return std::nullopt;
}

std::span<const std::string_view> motion_names() { return kMotionNames; }

double soft_limit(double x, const skeleton::JointLimit &limit, double margin) {
  // tanh continues the identity with matching first and second derivatives (tanh'' (0) = 0), so
  // the limited trajectory stays C2 and never reaches the limit itself.
  margin = std::min(margin, 0.25 * (limit.upper_rad - limit.lower_rad));
  const double hi = limit.upper_rad - margin;
  const double lo = limit.lower_rad + margin;
  if (x > hi) return hi + margin * std::tanh((x - hi) / margin);
  if (x < lo) return lo + margin * std::tanh((x - lo) / margin);
  return x;
}

// Appends pieces to a Motion, tracking the current pose of each side and the time.
class ScriptBuilder {
 public:
  struct Osc {
    Dof dof;
    double amplitude_rad;
    double freq_hz;
    double phase_rad;
  };

  ScriptBuilder(Motion &motion, std::uint64_t seed) : m_(motion), rng_(seed) {}

  double now() const { return t_s_; }
  std::mt19937_64 &rng() { return rng_; }

  void start_at(const JointAngles &pose) { current_[0] = current_[1] = pose; }

  void move_to(const JointAngles &pose, double duration_s) {
    Motion::Piece p = begin_piece(duration_s);
    p.to[0] = p.to[1] = pose;
    end_piece(p);
  }

  void hold(double duration_s, std::string_view label) {
    const double t0 = t_s_;
    end_piece(begin_piece(duration_s));
    if (!label.empty()) m_.phases_.push_back({t0, t_s_, label});
  }

  // Sums of sinusoids around the current pose. Each side gets its own phase offset and frequency
  // scale from the seed, so the two hands move alike but not in lockstep.
  void oscillate(double duration_s, double ramp_s, std::initializer_list<Osc> oscs,
                 std::string_view label) {
    const double t0 = t_s_;
    Motion::Piece p = begin_piece(duration_s);
    p.ramp_s = ramp_s;
    std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi);
    std::uniform_real_distribution<double> scale(0.85, 1.15);
    for (int s = 0; s < 2; ++s) {
      const double side_phase = phase(rng_);
      const double side_scale = scale(rng_);
      p.osc_begin[s] = static_cast<std::uint32_t>(m_.oscillators_.size());
      for (const Osc &o : oscs) {
        m_.oscillators_.push_back({static_cast<std::uint8_t>(o.dof), o.amplitude_rad,
                                   o.freq_hz * side_scale, o.phase_rad + side_phase});
      }
      p.osc_end[s] = static_cast<std::uint32_t>(m_.oscillators_.size());
    }
    end_piece(p);
    if (!label.empty()) m_.phases_.push_back({t0, t_s_, label});
  }

  // Labels the script from @p t0_s to now. Inserted after every phase that begins at or before
  // t0_s, so that the phases stay in the order of their begin times when a block labels its
  // parts (the pinch holds) before the whole.
  void label_since(double t0_s, std::string_view label) {
    auto it = std::upper_bound(m_.phases_.begin(), m_.phases_.end(), t0_s,
                               [](double t, const MotionPhase &p) { return t < p.t_begin_s; });
    m_.phases_.insert(it, {t0_s, t_s_, label});
  }

 private:
  Motion::Piece begin_piece(double duration_s) {
    Motion::Piece p;
    p.t_begin_s = t_s_;
    p.t_end_s = t_s_ + duration_s;
    p.from[0] = p.to[0] = current_[0];
    p.from[1] = p.to[1] = current_[1];
    return p;
  }
  void end_piece(const Motion::Piece &p) {
    m_.pieces_.push_back(p);
    current_[0] = p.to[0];
    current_[1] = p.to[1];
    t_s_ = p.t_end_s;
  }

  Motion &m_;
  std::mt19937_64 rng_;
  JointAngles current_[2];
  double t_s_ = 0.0;
};

namespace {

using Osc = ScriptBuilder::Osc;
constexpr double kMove_s = 1.5;

void block_calibration(ScriptBuilder &b) {
  // DESIGN.md / issue 5: arms hanging, palms in, fingers straight, about 2 s; then arms straight
  // forward, palms down, fingers together, about 2 s. Held perfectly still in the ground truth.
  b.move_to(JointAngles::n_pose(), kMove_s);
  b.hold(2.5, "n_pose");
  b.move_to(JointAngles::forward_pose(), 2.0);
  b.hold(2.5, "forward_pose");
  b.move_to(rest_pose(), 2.0);
}

void block_finger_waves(ScriptBuilder &b) {
  JointAngles base = work_pose();
  set_fingers(base, 0.55, 0.65, 0.45);
  // The thumb held still, nearly straight and out of the palm: 35 mm or more from every
  // fingertip over the whole wave (solved once on the default hand; a thumb moving about the
  // palm under curling fingers would touch their tips, and those contacts are not pinches).
  set_thumb(base, 0.17, -0.07, 0.02, 0.0);
  b.move_to(base, kMove_s);
  const double f_hz = 0.7;
  const double lag = 0.9;  // rad of phase from one finger to the next: a wave across the hand
  b.oscillate(8.0, 1.0,
              {{skeleton::Dof::IndexMcpFlexion, 0.45, f_hz, 0.0},
               {skeleton::Dof::IndexPipFlexion, 0.5, f_hz, -0.3},
               {skeleton::Dof::IndexDipFlexion, 0.35, f_hz, -0.5},
               {skeleton::Dof::IndexMcpAbduction, 0.08, 0.35, 0.0},
               {skeleton::Dof::MiddleMcpFlexion, 0.45, f_hz, -lag},
               {skeleton::Dof::MiddlePipFlexion, 0.5, f_hz, -lag - 0.3},
               {skeleton::Dof::MiddleDipFlexion, 0.35, f_hz, -lag - 0.5},
               {skeleton::Dof::MiddleMcpAbduction, 0.06, 0.35, 1.0},
               {skeleton::Dof::RingMcpFlexion, 0.45, f_hz, -2 * lag},
               {skeleton::Dof::RingPipFlexion, 0.5, f_hz, -2 * lag - 0.3},
               {skeleton::Dof::RingDipFlexion, 0.35, f_hz, -2 * lag - 0.5},
               {skeleton::Dof::RingMcpAbduction, 0.06, 0.35, 2.0},
               {skeleton::Dof::LittleMcpFlexion, 0.45, f_hz, -3 * lag},
               {skeleton::Dof::LittlePipFlexion, 0.5, f_hz, -3 * lag - 0.3},
               {skeleton::Dof::LittleDipFlexion, 0.35, f_hz, -3 * lag - 0.5},
               {skeleton::Dof::LittleMcpAbduction, 0.08, 0.35, 3.0},
               {skeleton::Dof::WristFlexion, 0.1, 0.2, 0.0}},
              "finger_waves");
}

void block_fist(ScriptBuilder &b) {
  const double t0 = b.now();
  b.move_to(work_pose(), kMove_s);
  for (int i = 0; i < 3; ++i) {
    // 0.65 s for the fingers' 1.5 rad and 0.55 s for the thumb's 0.74 rad keep the peak jerk
    // of the minimum-jerk moves (60 delta / T^3) near 330 rad/s^3, as in the other blocks.
    b.move_to(fist_thumb_out_pose(), 0.65);
    b.move_to(fist_pose(), 0.55);
    b.hold(0.4, {});
    b.move_to(fist_thumb_out_pose(), 0.55);
    b.move_to(work_pose(), 0.65);
    b.hold(0.4, {});
  }
  b.label_since(t0, "fist");
}

void block_pinch(ScriptBuilder &b) {
  const double t0 = b.now();
  b.move_to(work_pose(), kMove_s);
  for (int f = 0; f < 4; ++f) {
    b.move_to(pinch_pose(f), 1.0);
    // The truth of the gesture evaluation (tests/gestures): the hold in which the thumb tip
    // touches finger f's tip.
    b.hold(0.3, kPinchLabels[static_cast<std::size_t>(f)]);
    b.move_to(work_pose(), 0.8);
  }
  b.label_since(t0, "pinch");
}

void block_wrist_circles(ScriptBuilder &b) {
  JointAngles base = work_pose();
  base[Dof::WristDeviation] = -0.1;
  b.move_to(base, kMove_s);
  b.oscillate(8.0, 1.0,
              {{Dof::WristFlexion, 0.6, 0.4, std::numbers::pi / 2.0},
               {Dof::WristDeviation, 0.22, 0.4, 0.0}},
              "wrist_circles");
}

void block_pronation(ScriptBuilder &b) {
  JointAngles base = work_pose();
  base[Dof::ElbowSupination] = 0.05;
  b.move_to(base, kMove_s);
  b.oscillate(8.0, 1.0,
              {{Dof::ElbowSupination, 1.15, 0.45, 0.0}, {Dof::WristFlexion, 0.1, 0.3, 0.0}},
              "pronation");
}

void block_arm_swing(ScriptBuilder &b) {
  JointAngles base = rest_pose();
  base[Dof::ShoulderElevation] = -0.6;
  base[Dof::ShoulderAbduction] = 0.3;
  base[Dof::ShoulderRotation] = -1.3;
  base[Dof::ElbowFlexion] = 0.5;
  base[Dof::ElbowSupination] = 0.2;
  b.move_to(base, kMove_s);
  b.oscillate(10.0, 2.0,
              {{Dof::ShoulderElevation, 0.85, 0.25, 0.0},
               {Dof::ShoulderAbduction, 0.25, 0.17, 1.0},
               {Dof::ElbowFlexion, 0.35, 0.25, 2.0},
               {Dof::ShoulderRotation, 0.25, 0.2, 0.0}},
              "arm_swing");
}

void block_sensor_calibration(ScriptBuilder &b, double duration_s) {
  // Incommensurate frequencies on the shoulder, forearm and wrist sweep the bone direction over
  // elevations from behind-down to above horizontal and the roll about the bone over +-2.4 rad:
  // the hand and forearm units see gravity and the earth field from (nearly) every direction, as
  // the ellipsoid fits of eqs. (5)-(8) need.
  JointAngles base = rest_pose();
  base[Dof::ShoulderElevation] = -0.45;
  base[Dof::ShoulderAbduction] = 0.45;
  base[Dof::ShoulderRotation] = -1.05;
  base[Dof::ElbowFlexion] = 0.35;
  base[Dof::ElbowSupination] = 0.05;
  base[Dof::WristFlexion] = 0.05;
  base[Dof::WristDeviation] = -0.12;
  set_fingers(base, 0.3, 0.35, 0.25);
  b.move_to(base, kMove_s);
  b.oscillate(duration_s, 3.0,
              {{Dof::ShoulderElevation, 1.7, 0.083, 0.0},
               {Dof::ShoulderAbduction, 0.9, 0.057, 0.5},
               {Dof::ShoulderRotation, 1.1, 0.101, 1.0},
               {Dof::ElbowSupination, 1.3, 0.139, 1.5},
               {Dof::WristFlexion, 0.9, 0.181, 2.0},
               {Dof::WristDeviation, 0.28, 0.127, 2.5},
               {Dof::IndexMcpFlexion, 0.25, 0.21, 0.0},
               {Dof::MiddleMcpFlexion, 0.25, 0.21, 0.3},
               {Dof::RingMcpFlexion, 0.25, 0.21, 0.6},
               {Dof::LittleMcpFlexion, 0.25, 0.21, 0.9},
               {Dof::IndexPipFlexion, 0.3, 0.17, 0.0},
               {Dof::MiddlePipFlexion, 0.3, 0.17, 0.3},
               {Dof::RingPipFlexion, 0.3, 0.17, 0.6},
               {Dof::LittlePipFlexion, 0.3, 0.17, 0.9},
               {Dof::ThumbCmcAbduction, 0.3, 0.15, 0.0},
               {Dof::ThumbMcpFlexion, 0.3, 0.19, 0.0}},
              "sensor_calibration");
}

// What a user does to calibrate the sensors (paper section 3.2, eqs. 5-8): hold the arm still
// for a little over a second in each of a set of orientations, turning it between them. The
// ellipsoid fit of the accelerometer needs samples at rest (gravity alone) from many directions;
// the moves in between sweep the magnetometer through the sphere for its own fit. The 20 poses were
// picked greedily from a grid of shoulder, elbow and wrist angles so that gravity, seen from every
// segment of either side, comes within as small an angle as possible of the 26 axis, edge and
// corner directions of a cube (the upper arm and forearm weighted 4x: the arm's units see the
// fewest directions and carry the whole chain). Minimum-jerk moves keep the script C2; peak
// rates stay below ~4 rad/s.
void block_sensor_calibration_holds(ScriptBuilder &b) {
  struct HoldPose {
    double shoulder_elevation, shoulder_abduction, shoulder_rotation;
    double elbow_flexion, elbow_supination, wrist_flexion;
  };
  static constexpr std::array<HoldPose, 20> kPoses = {{
      {-0.30, 0.00, 0.10, 0.30, -1.25, 0.00},  {1.40, 1.20, -1.40, 0.30, -1.25, -0.90},
      {-0.90, 1.20, 0.10, 0.30, 1.25, -0.90},  {1.40, 0.00, 0.10, 1.30, -1.25, 0.00},
      {-1.45, 0.00, -2.20, 0.30, 0.00, 0.00},  {0.90, 0.60, -0.60, 1.30, 0.00, 0.00},
      {-1.45, 1.20, 0.10, 0.30, -1.25, 0.00},  {-0.90, 1.20, -1.40, 1.30, 0.00, 0.90},
      {1.40, 1.20, -2.20, 1.30, -1.25, 0.90},  {-0.90, 0.00, -2.20, 1.30, 1.25, 0.90},
      {-0.90, 0.60, -0.60, 0.30, -1.25, 0.00}, {0.90, 0.00, 0.10, 1.30, 0.00, 0.00},
      {-0.30, 1.20, -1.40, 0.30, 1.25, -0.90}, {0.30, 1.20, -2.20, 1.30, 1.25, 0.00},
      {0.90, 0.60, -2.20, 0.30, 0.00, -0.90},  {-0.30, 0.00, -1.40, 0.30, -1.25, -0.90},
      {-0.90, 0.00, -1.40, 0.30, 0.00, 0.00},  {0.30, 1.20, -1.40, 1.30, 0.00, -0.90},
      {-0.90, 0.60, 0.10, 0.30, -1.25, 0.90},  {-0.90, 0.60, -1.40, 0.30, 0.00, -0.90},
  }};
  constexpr double kHoldMove_s = 1.5;
  constexpr double kHold_s = 1.25;
  const double t0 = b.now();
  JointAngles q = rest_pose();
  q[Dof::WristDeviation] = -0.1;
  set_fingers(q, 0.1, 0.11, 0.07);
  set_thumb(q, 0.14, 0.2, 0.25, 0.25);
  for (std::size_t i = 0; i < kPoses.size(); ++i) {
    const HoldPose &p = kPoses[i];
    q[Dof::ShoulderElevation] = p.shoulder_elevation;
    q[Dof::ShoulderAbduction] = p.shoulder_abduction;
    q[Dof::ShoulderRotation] = p.shoulder_rotation;
    q[Dof::ElbowFlexion] = p.elbow_flexion;
    q[Dof::ElbowSupination] = p.elbow_supination;
    q[Dof::WristFlexion] = p.wrist_flexion;
    // The fingers straight, half and mostly closed in turn, so the phalanges see more directions.
    const double finger = 0.1 + 0.45 * static_cast<double>(i % 3);
    set_fingers(q, finger, 1.1 * finger, 0.7 * finger);
    b.move_to(q, kHoldMove_s);
    b.hold(kHold_s, {});
  }
  b.move_to(rest_pose(), kHoldMove_s);
  b.label_since(t0, "sensor_calibration");
}

void block_rest(ScriptBuilder &b) {
  b.move_to(rest_pose(), kMove_s);
  b.oscillate(8.0, 2.0,
              {{Dof::ShoulderElevation, 0.03, 0.15, 0.0},
               {Dof::ElbowFlexion, 0.04, 0.11, 1.0},
               {Dof::IndexMcpFlexion, 0.04, 0.1, 0.0},
               {Dof::MiddleMcpFlexion, 0.04, 0.1, 0.5},
               {Dof::RingMcpFlexion, 0.04, 0.1, 1.0},
               {Dof::LittleMcpFlexion, 0.04, 0.1, 1.5}},
              "rest");
}

void block(ScriptBuilder &b, MotionKind kind) {
  switch (kind) {
    case MotionKind::Calibration:
      block_calibration(b);
      break;
    case MotionKind::FingerWaves:
      block_finger_waves(b);
      break;
    case MotionKind::Fist:
      block_fist(b);
      break;
    case MotionKind::Pinch:
      block_pinch(b);
      break;
    case MotionKind::WristCircles:
      block_wrist_circles(b);
      break;
    case MotionKind::Pronation:
      block_pronation(b);
      break;
    case MotionKind::ArmSwing:
      block_arm_swing(b);
      break;
    case MotionKind::SensorCalibration:
      block_sensor_calibration_holds(b);
      break;
    case MotionKind::Rest:
      block_rest(b);
      break;
    case MotionKind::Default:
    case MotionKind::Wizard:
      break;  // composed by Motion::build
  }
}

// The pose calibration first, then the sensor-calibration sweep, then a seeded mix until
// duration_s.
void compose_default(ScriptBuilder &b, double duration_s) {
  block_calibration(b);
  block_sensor_calibration(b, 30.0);
  std::array<MotionKind, 7> mix = {
      MotionKind::FingerWaves, MotionKind::Fist,     MotionKind::Pinch, MotionKind::WristCircles,
      MotionKind::Pronation,   MotionKind::ArmSwing, MotionKind::Rest};
  while (b.now() < duration_s) {
    std::shuffle(mix.begin(), mix.end(), b.rng());
    for (MotionKind k : mix) block(b, k);
  }
}

// Length of the wizard's still step: the gyro-bias step needs ~2 s of rest samples, and rest is
// declared 0.5 s after the unit stops; 4 s leave margin for a slower detector.
constexpr double kWizardStill_s = 4.0;

}  // namespace

Motion Motion::build(const MotionParams &params, const skeleton::JointLimits &limits) {
  if (!std::isfinite(params.duration_s) || params.duration_s <= 0.0) {
    throw std::invalid_argument("motion duration must be finite and > 0 s");
  }
  if (auto error = skeleton::validate(limits)) throw std::invalid_argument(*error);
  if (static_cast<std::size_t>(params.kind) >= kMotionNames.size()) {
    throw std::invalid_argument("unknown motion kind");
  }
  Motion m;
  m.params_ = params;
  m.limits_ = limits;
  ScriptBuilder b(m, params.seed);
  switch (params.kind) {
    case MotionKind::Calibration:
      b.start_at(JointAngles::n_pose());
      block_calibration(b);
      break;
    case MotionKind::Default:
      b.start_at(JointAngles::n_pose());
      compose_default(b, params.duration_s);
      break;
    case MotionKind::Wizard:
      // The wizard's steps in order: sensor calibration (holds covering the sphere, ending in
      // the rest pose), the gyro bias (perfectly still), then the default motion, whose first
      // block is the pose calibration (N-pose, forward pose). The holds draw nothing from the
      // seeded generator, so what follows is Default's script for the same seed, 60.5 s later.
      b.start_at(rest_pose());
      block_sensor_calibration_holds(b);
      b.hold(kWizardStill_s, "gyro_bias");
      compose_default(b, params.duration_s);
      break;
    default:
      b.start_at(params.kind == MotionKind::ArmSwing || params.kind == MotionKind::Rest ||
                         params.kind == MotionKind::SensorCalibration
                     ? rest_pose()
                     : work_pose());
      do {
        block(b, params.kind);
      } while (b.now() < params.duration_s);
      break;
  }
  return m;
}

double Motion::script_duration_s() const { return pieces_.empty() ? 0.0 : pieces_.back().t_end_s; }

void Motion::evaluate(double t_s, Side side, JointAngles &q) const {
  const int s = side == Side::Left ? 0 : 1;
  const double t = std::clamp(t_s, 0.0, script_duration_s());
  // The piece holding t: the last one that begins at or before it.
  auto it = std::upper_bound(pieces_.begin(), pieces_.end(), t,
                             [](double v, const Piece &p) { return v < p.t_begin_s; });
  const Piece &p = it == pieces_.begin() ? pieces_.front() : *(it - 1);
  const double length_s = p.t_end_s - p.t_begin_s;
  const double blend = length_s > 0.0 ? smooth5((t - p.t_begin_s) / length_s) : 1.0;
  for (std::size_t i = 0; i < skeleton::kDofCount; ++i) {
    q.rad[i] = p.from[s].rad[i] + (p.to[s].rad[i] - p.from[s].rad[i]) * blend;
  }
  if (p.osc_end[s] > p.osc_begin[s]) {
    const double envelope =
        smooth5((t - p.t_begin_s) / p.ramp_s) * smooth5((p.t_end_s - t) / p.ramp_s);
    const double tau = t - p.t_begin_s;
    for (std::uint32_t k = p.osc_begin[s]; k < p.osc_end[s]; ++k) {
      const Oscillator &o = oscillators_[k];
      q.rad[o.dof] += envelope * o.amplitude_rad *
                      std::sin(2.0 * std::numbers::pi * o.freq_hz * tau + o.phase_rad);
    }
  }
  for (std::size_t i = 0; i < skeleton::kDofCount; ++i) {
    q.rad[i] = soft_limit(q.rad[i], limits_.dof[i], kSoftLimitMarginRad);
  }
}

namespace {
constexpr std::array<std::string_view, 5> kWearerTaskNames = {
    "follow_motion", "sensor_sweep", "keep_still", "n_pose", "forward_pose"};
}  // namespace

std::string_view wearer_task_name(WearerTask task) {
  return kWearerTaskNames[std::min<std::size_t>(static_cast<std::size_t>(task),
                                                kWearerTaskNames.size() - 1)];
}

Wearer::Wearer(const MotionParams &params, const skeleton::JointLimits &limits)
    : motion_(Motion::build(params, limits)), limits_(limits) {
  // The calibration tasks' scripts, long enough for any run (a step times out long before).
  sweep_.params_ = {MotionKind::SensorCalibration, params.seed, 1.0};
  sweep_.limits_ = limits;
  {
    ScriptBuilder b(sweep_, params.seed);
    b.start_at(rest_pose());
    // Each pass starts and ends in the rest pose: the repeats join C2.
    for (int pass = 0; pass < 5; ++pass) block_sensor_calibration_holds(b);
  }
  poses_.params_ = {MotionKind::Calibration, params.seed, 1.0};
  poses_.limits_ = limits;
  {
    ScriptBuilder b(poses_, params.seed);
    b.start_at(JointAngles::n_pose());
    for (int pass = 0; pass < 20; ++pass) {
      block_calibration(b);  // N-pose 2.5 s, forward pose 2.5 s, then to rest
      b.hold(3.0, {});
    }
  }
  // The first N-pose hold ends where the move into the forward pose begins.
  for (const MotionPhase &ph : poses_.phases()) {
    if (ph.label == "n_pose") {
      n_pose_begin_s_ = ph.t_begin_s;
      forward_offset_s_ = ph.t_end_s;
      break;
    }
  }
}

std::optional<double> Wearer::aligned_origin(WearerTask task, double t_s) const {
  const std::span<const MotionPhase> phases = motion_.phases();
  switch (task) {
    case WearerTask::SensorSweep: {
      // Only the scripts of holds (the default motion's sweep is a non-stop tumble).
      const MotionKind kind = motion_.params().kind;
      if (kind != MotionKind::Wizard && kind != MotionKind::SensorCalibration) return std::nullopt;
      for (const MotionPhase &ph : phases) {
        if (ph.label == "sensor_calibration" && t_s >= ph.t_begin_s - kWearerBlend_s &&
            t_s < ph.t_end_s) {
          return ph.t_begin_s;  // sweep_ starts its holds at 0, as the motion's block does
        }
      }
      return std::nullopt;
    }
    case WearerTask::NPose:
      for (const MotionPhase &ph : phases) {
        if (ph.label == "n_pose" && t_s >= ph.t_begin_s - kWearerBlend_s && t_s < ph.t_end_s) {
          return ph.t_begin_s - n_pose_begin_s_;
        }
      }
      return std::nullopt;
    case WearerTask::ForwardPose:
      for (std::size_t i = 0; i + 1 < phases.size(); ++i) {
        if (phases[i].label != "n_pose" || phases[i + 1].label != "forward_pose") continue;
        if (t_s >= phases[i].t_end_s && t_s < phases[i + 1].t_end_s) {
          return phases[i].t_end_s - forward_offset_s_;
        }
      }
      return std::nullopt;
    case WearerTask::FollowMotion:
    case WearerTask::KeepStill:
      break;
  }
  return std::nullopt;
}

void Wearer::cue(WearerTask task, double t_s) {
  const WearerTask now = this->task();
  if (task == now) return;
  const auto pose_task = [](WearerTask k) {
    return k == WearerTask::NPose || k == WearerTask::ForwardPose;
  };
  if (pose_task(task) && pose_task(now)) return;
  if (!std::isfinite(t_s)) throw std::invalid_argument("wearer cue time must be finite");
  if (!cues_.empty()) t_s = std::max(t_s, cues_.back().t_begin_s);
  double origin_s = task == WearerTask::ForwardPose ? t_s - forward_offset_s_ : t_s;
  if (const std::optional<double> aligned = aligned_origin(task, t_s)) origin_s = *aligned;
  cues_.push_back({task, t_s, origin_s});
}

void Wearer::evaluate_task(const Cue &cue, double t_s, Side side, JointAngles &q) const {
  switch (cue.task) {
    case WearerTask::FollowMotion:
      motion_.evaluate(t_s, side, q);
      return;
    case WearerTask::SensorSweep:
      sweep_.evaluate(t_s - cue.origin_s, side, q);
      return;
    case WearerTask::NPose:
    case WearerTask::ForwardPose:
      poses_.evaluate(t_s - cue.origin_s, side, q);
      return;
    case WearerTask::KeepStill:
      q = rest_pose();
      break;
  }
  // The held pose through the scripts' limiter, so that it is where a script holding it would
  // be.
  for (std::size_t i = 0; i < skeleton::kDofCount; ++i) {
    q.rad[i] = soft_limit(q.rad[i], limits_.dof[i], kSoftLimitMarginRad);
  }
}

void Wearer::evaluate(double t_s, Side side, JointAngles &q) const {
  // The latest cue whose blend is complete at t_s hides every cue before it; the later ones
  // that have begun blend in, in order: q <- q + w_i (task_i - q), w_i = smooth5 of the time
  // since cue i over the blend length.
  std::size_t first = 0;  // index into cues_ + 1; 0: the Motion before any cue
  for (std::size_t i = cues_.size(); i > 0; --i) {
    if (t_s >= cues_[i - 1].t_begin_s + kWearerBlend_s) {
      first = i;
      break;
    }
  }
  if (first == 0) {
    motion_.evaluate(t_s, side, q);
  } else {
    evaluate_task(cues_[first - 1], t_s, side, q);
  }
  JointAngles next;
  for (std::size_t i = first; i < cues_.size() && t_s > cues_[i].t_begin_s; ++i) {
    evaluate_task(cues_[i], t_s, side, next);
    const double w = smooth5((t_s - cues_[i].t_begin_s) / kWearerBlend_s);
    for (std::size_t d = 0; d < skeleton::kDofCount; ++d) {
      q.rad[d] += w * (next.rad[d] - q.rad[d]);
    }
  }
}

}  // namespace gk::sim
