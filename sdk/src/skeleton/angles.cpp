// SPDX-License-Identifier: Apache-2.0
#include "skeleton/angles.hpp"

#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <numbers>

namespace gk::skeleton {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double deg(double d) { return d * kPi / 180.0; }

constexpr std::array<std::string_view, kAngleConventionCount> kConventionNames = {"forward",
                                                                                  "anatomical"};

// Anatomical names: ISB (Wu et al. 2005) motions for the shoulder, elbow and wrist; the thumb and
// fingers keep the forward names (same zero, same axes) except for the sign of ring and little
// abduction (kAnatomicalSign).
constexpr std::array<std::string_view, kDofCount> kAnatomicalNames = {
    "shoulder_flexion",      "shoulder_abduction",   "shoulder_internal_rotation",
    "elbow_flexion",         "forearm_pronation",    "wrist_flexion",
    "wrist_ulnar_deviation", "thumb_cmc_flexion",    "thumb_cmc_abduction",
    "thumb_mcp_flexion",     "thumb_ip_flexion",     "index_mcp_flexion",
    "index_mcp_abduction",   "index_pip_flexion",    "index_dip_flexion",
    "middle_mcp_flexion",    "middle_mcp_abduction", "middle_pip_flexion",
    "middle_dip_flexion",    "ring_mcp_flexion",     "ring_mcp_abduction",
    "ring_pip_flexion",      "ring_dip_flexion",     "little_mcp_flexion",
    "little_mcp_abduction",  "little_pip_flexion",   "little_dip_flexion",
};

// angle(anatomical) = sign * angle(forward) for every slot but the shoulder's three (0 there).
// - elbow: forearm_pronation = -elbow_supination (Wu et al. 2005 sec. 3.4.1: pronation positive;
//   our zero is the forearm's mid-position, the clinical (AAOS) zero, where ISB's is full
//   supination: docs/joint-angles.md).
// - wrist: wrist_ulnar_deviation = -wrist_deviation (the forward + is radial; Wu et al. 2005
//   sec. 4.4.1: flexion positive, the floating-axis rotation positive for ulnar deviation).
// - fingers: MCP abduction + away from the middle finger: radial for the index (and, by
//   definition, the middle finger), ulnar for the ring and little fingers; the forward + is
//   radial for all four.
constexpr std::array<double, kDofCount> kAnatomicalSign = {
    0,  0,  0,       // shoulder: three-angle decomposition
    +1, -1,          // elbow flexion, forearm pronation
    +1, -1,          // wrist flexion, ulnar deviation
    +1, +1, +1, +1,  // thumb
    +1, +1, +1, +1,  // index
    +1, +1, +1, +1,  // middle
    +1, -1, +1, +1,  // ring
    +1, -1, +1, +1,  // little
};

// Typical adult active ranges of motion, AAOS (Greene & Heckman 1994, "The Clinical Measurement
// of Joint Motion"), degrees, in the anatomical convention (lower = the opposite motion, negative):
// shoulder flexion 180 / extension 60, abduction 180 / adduction 0, internal rotation 70 / external
// 90; elbow flexion 150 / extension 0; pronation 80 / supination 80; wrist flexion 80 / extension
// 70, ulnar deviation 30 / radial 20; thumb CMC flexion 15 / extension 20, abduction 70 /
// adduction 0, MCP flexion 50 / extension 0, IP flexion 80 / extension 20; finger MCP flexion 90 /
// extension 45, PIP 100 / 0, DIP 90 / 0. Finger MCP abduction has no AAOS norm: 20 deg away from
// the middle finger, 0 towards it (fingers together), the normal MCP abduction of clinical
// examination guides (GPnotebook, "Clinical examination of the hand: movement"; Norkin & White,
// "Measurement of Joint Motion"); the middle finger's radial (+) and ulnar (-) abduction both 20.
struct RangeDeg {
  double lower;
  double upper;
};
constexpr RangeDeg kFingerMcpFlexion = {-45, 90};
constexpr RangeDeg kFingerMcpAbduction = {0, 20};
constexpr RangeDeg kFingerPip = {0, 100};
constexpr RangeDeg kFingerDip = {0, 90};
constexpr std::array<RangeDeg, kDofCount> kAnatomicalRangeDeg = {{
    {-60, 180},                                                      // shoulder_flexion
    {0, 180},                                                        // shoulder_abduction
    {-90, 70},                                                       // shoulder_internal_rotation
    {0, 150},                                                        // elbow_flexion
    {-80, 80},                                                       // forearm_pronation
    {-70, 80},                                                       // wrist_flexion
    {-20, 30},                                                       // wrist_ulnar_deviation
    {-20, 15},                                                       // thumb_cmc_flexion
    {0, 70},                                                         // thumb_cmc_abduction
    {0, 50},                                                         // thumb_mcp_flexion
    {-20, 80},                                                       // thumb_ip_flexion
    kFingerMcpFlexion, kFingerMcpAbduction, kFingerPip, kFingerDip,  // index
    kFingerMcpFlexion, {-20, 20},           kFingerPip, kFingerDip,  // middle
    kFingerMcpFlexion, kFingerMcpAbduction, kFingerPip, kFingerDip,  // ring
    kFingerMcpFlexion, kFingerMcpAbduction, kFingerPip, kFingerDip,  // little
}};

// Forward shoulder slots: the range the model's angles take while each anatomical shoulder motion
// sweeps its AAOS range alone, starting from the neutral (forward elevation -90, abduction 0,
// rotation -90), on the branch continuous from there. With N = Rx(-90) Rz(-90) (n_pose) and the
// model's R = Rx(elevation) R(-Y)(abduction) Rz(rotation):
// - flexion t (about body +X): Rx(t) N = Rx(t - 90) Rz(-90): elevation t - 90 in [-150, 90];
// - abduction t (about body +Z): Rz(t) N = Rx(-90) R(-Y)(t) Rz(-90): abduction t in [0, 180];
// - internal rotation t (about body +Y, the hanging humerus): Ry(t) N = Rx(-90) Rz(t - 90):
//   rotation t - 90 in [-180, -20].
// Each slot's range is the union over the three arcs (the neutral value lies in each);
// angles_test.cpp checks these formulas against from_convention().
constexpr std::array<RangeDeg, 3> kForwardShoulderRangeDeg = {{
    {-150, 90},   // shoulder_elevation
    {0, 180},     // shoulder_abduction
    {-180, -20},  // shoulder_rotation
}};

bool is_shoulder(Dof dof) { return static_cast<int>(dof) < 3; }

// ISB thorax axes (Wu et al. 2005 sec. 2.3) in BODY coordinates, as rows: X anterior = -Z_body,
// Y superior = +Y_body, Z to the right = +X_body. v_isb = kIsbFromBody v_body.
const Eigen::Matrix3d &isb_from_body() {
  static const Eigen::Matrix3d m = (Eigen::Matrix3d() << 0, 0, -1, 0, 1, 0, 1, 0, 0).finished();
  return m;
}

Eigen::Matrix3d rot(const Eigen::Vector3d &axis, double angle_rad) {
  return Eigen::AngleAxisd(angle_rad, axis).toRotationMatrix();
}

// The model's shoulder rotation (model.cpp): R_body_from_upper_arm = Rx(e) R(-Y)(a) Rz(r), the
// right side's axes (the left model mirrors them with the same angles).
Eigen::Matrix3d forward_shoulder(double elevation_rad, double abduction_rad, double rotation_rad) {
  return rot(Eigen::Vector3d::UnitX(), elevation_rad) *
         rot(-Eigen::Vector3d::UnitY(), abduction_rad) *
         rot(Eigen::Vector3d::UnitZ(), rotation_rad);
}

const Eigen::Matrix3d &n_pose_shoulder() {
  static const Eigen::Matrix3d m = [] {
    const JointAngles n = JointAngles::n_pose();
    return forward_shoulder(n[Dof::ShoulderElevation], n[Dof::ShoulderAbduction],
                            n[Dof::ShoulderRotation]);
  }();
  return m;
}

double clamp_unit(double x) { return std::fmax(-1.0, std::fmin(1.0, x)); }

// Anatomical shoulder angles from the forward ones: the humerus displacement from the neutral,
// D = R(q) R(q_n)^-1 (BODY axes, fixed), expressed in ISB axes and decomposed as
// Rz(flexion) Rx(-abduction) Ry(internal_rotation): Z-X-Y, the sequence Wu et al. 2005 use for the
// elbow and wrist (sec. 3.4.1, 4.4.1) and Xsens MVN for the shoulder, instead of ISB's Y-X-Y for
// the humerus (sec. 2.4.7), which is singular in the neutral where arms rest. M = Rz(a) Rx(b) Ry(c)
// has M(2,1) = sin b, (M(0,1), M(1,1)) = cos b (-sin a, cos a), (M(2,0), M(2,2)) = cos b (-sin c,
// cos c).
void shoulder_to_anatomical(const JointAngles &q, JointAngles &out) {
  const Eigen::Matrix3d r = forward_shoulder(q[Dof::ShoulderElevation], q[Dof::ShoulderAbduction],
                                             q[Dof::ShoulderRotation]);
  const Eigen::Matrix3d d_body = r * n_pose_shoulder().transpose();
  const Eigen::Matrix3d m = isb_from_body() * d_body * isb_from_body().transpose();
  const double b = std::asin(clamp_unit(m(2, 1)));
  out[Dof::ShoulderElevation] = std::atan2(-m(0, 1), m(1, 1));
  out[Dof::ShoulderAbduction] = -b;
  out[Dof::ShoulderRotation] = std::atan2(-m(2, 0), m(2, 2));
}

// The inverse: D in ISB axes from the Z-X-Y angles, back to BODY, R = D R(q_n), then the model's
// X-(-Y)-Z angles. With b = -abduction, R = Rx(e) Ry(b) Rz(r) has R(0,2) = sin b,
// (R(1,2), R(2,2)) = cos b (-sin e, cos e), (R(0,1), R(0,0)) = cos b (-sin r, cos r).
void shoulder_to_forward(const JointAngles &a, JointAngles &out) {
  const Eigen::Matrix3d m = rot(Eigen::Vector3d::UnitZ(), a[Dof::ShoulderElevation]) *
                            rot(Eigen::Vector3d::UnitX(), -a[Dof::ShoulderAbduction]) *
                            rot(Eigen::Vector3d::UnitY(), a[Dof::ShoulderRotation]);
  const Eigen::Matrix3d d_body = isb_from_body().transpose() * m * isb_from_body();
  const Eigen::Matrix3d r = d_body * n_pose_shoulder();
  const double b = std::asin(clamp_unit(r(0, 2)));
  out[Dof::ShoulderElevation] = std::atan2(-r(1, 2), r(2, 2));
  out[Dof::ShoulderAbduction] = -b;
  out[Dof::ShoulderRotation] = std::atan2(-r(0, 1), r(0, 0));
}

std::size_t index(Dof dof) { return static_cast<std::size_t>(dof); }

}  // namespace

std::string_view convention_name(AngleConvention convention) {
  return kConventionNames[static_cast<std::size_t>(convention)];
}

std::optional<AngleConvention> convention_from_name(std::string_view name) {
  for (std::size_t i = 0; i < kConventionNames.size(); ++i) {
    if (kConventionNames[i] == name) return static_cast<AngleConvention>(i);
  }
  return std::nullopt;
}

std::string_view dof_name(Dof dof, AngleConvention convention) {
  if (convention == AngleConvention::Forward) return dof_name(dof);
  return kAnatomicalNames[index(dof)];
}

std::optional<Dof> dof_from_name(std::string_view name, AngleConvention convention) {
  if (convention == AngleConvention::Forward) return dof_from_name(name);
  for (std::size_t i = 0; i < kAnatomicalNames.size(); ++i) {
    if (kAnatomicalNames[i] == name) return static_cast<Dof>(i);
  }
  return std::nullopt;
}

JointAngles to_convention(const JointAngles &q_forward, AngleConvention convention) {
  if (convention == AngleConvention::Forward) return q_forward;
  JointAngles out;
  for (std::size_t i = 3; i < kDofCount; ++i) out.rad[i] = kAnatomicalSign[i] * q_forward.rad[i];
  shoulder_to_anatomical(q_forward, out);
  return out;
}

JointAngles from_convention(const JointAngles &angles, AngleConvention convention) {
  if (convention == AngleConvention::Forward) return angles;
  JointAngles out;
  // The signs are +-1, their own inverses.
  for (std::size_t i = 3; i < kDofCount; ++i) out.rad[i] = kAnatomicalSign[i] * angles.rad[i];
  shoulder_to_forward(angles, out);
  return out;
}

JointLimit typical_range(Dof dof, AngleConvention convention) {
  const RangeDeg a = kAnatomicalRangeDeg[index(dof)];
  if (convention == AngleConvention::Anatomical) return {deg(a.lower), deg(a.upper)};
  if (is_shoulder(dof)) {
    const RangeDeg f = kForwardShoulderRangeDeg[index(dof)];
    return {deg(f.lower), deg(f.upper)};
  }
  // forward = sign * anatomical: a negative sign swaps the bounds.
  const double s = kAnatomicalSign[index(dof)];
  return s > 0 ? JointLimit{deg(a.lower), deg(a.upper)} : JointLimit{-deg(a.upper), -deg(a.lower)};
}

std::optional<double> forward_sign(Dof dof, AngleConvention convention) {
  if (convention == AngleConvention::Forward) return 1.0;
  if (is_shoulder(dof)) return std::nullopt;
  return kAnatomicalSign[index(dof)];
}

}  // namespace gk::skeleton
