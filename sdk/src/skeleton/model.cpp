// SPDX-License-Identifier: Apache-2.0
#include "skeleton/model.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <initializer_list>
#include <numbers>
#include <stdexcept>

#include "protocol/gk_protocol.h"
#include "protocol/gk_skeleton_table.h"

namespace gk::skeleton {
namespace {

// The C API carries every length as a float (gk_body_measurements, gk_hand_geometry), and the
// float nearest a documented edge may lie just outside it (0.08f is 0.0799999982, -0.02f is
// -0.0199999996): a caller who types the edge must not be refused. So the range checks compare
// in float precision. Values are finite here; the clamp keeps the cast defined for any double.
float to_c_float(double v) { return static_cast<float>(std::clamp(v, -1e30, 1e30)); }
bool outside_as_c_float(double v, double lo, double hi) {
  return to_c_float(v) < to_c_float(lo) || to_c_float(v) > to_c_float(hi);
}

// The segments, DOFs and joints are protocol/gk_skeleton_table.h's (the one table that the
// firmware's scripted motion and the C API's names use too); the enums index it.
static_assert(kSegmentCount == GK_SKEL_SEGMENT_COUNT && kDofCount == GK_SKEL_DOF_COUNT &&
                  kJointCount == GK_SKEL_JOINT_COUNT &&
                  kHandJointCount == GK_SKEL_HAND_JOINT_COUNT &&
                  kMaxJointDofs == GK_SKEL_MAX_JOINT_DOFS,
              "the skeleton's counts are the table's");
#define GK_SEGMENT_IS_WIRE(seg, wire) \
  static_assert(static_cast<int>(Segment::seg) == static_cast<int>(wire), #seg)
GK_SEGMENT_IS_WIRE(UpperArm, GK_PROTO_SEG_UPPER_ARM);
GK_SEGMENT_IS_WIRE(Forearm, GK_PROTO_SEG_FOREARM);
GK_SEGMENT_IS_WIRE(Hand, GK_PROTO_SEG_HAND);
GK_SEGMENT_IS_WIRE(ThumbMetacarpal, GK_PROTO_SEG_THUMB_METACARPAL);
GK_SEGMENT_IS_WIRE(ThumbProximal, GK_PROTO_SEG_THUMB_PROXIMAL);
GK_SEGMENT_IS_WIRE(ThumbDistal, GK_PROTO_SEG_THUMB_DISTAL);
GK_SEGMENT_IS_WIRE(IndexProximal, GK_PROTO_SEG_INDEX_PROXIMAL);
GK_SEGMENT_IS_WIRE(IndexIntermediate, GK_PROTO_SEG_INDEX_INTERMEDIATE);
GK_SEGMENT_IS_WIRE(IndexDistal, GK_PROTO_SEG_INDEX_DISTAL);
GK_SEGMENT_IS_WIRE(MiddleProximal, GK_PROTO_SEG_MIDDLE_PROXIMAL);
GK_SEGMENT_IS_WIRE(MiddleIntermediate, GK_PROTO_SEG_MIDDLE_INTERMEDIATE);
GK_SEGMENT_IS_WIRE(MiddleDistal, GK_PROTO_SEG_MIDDLE_DISTAL);
GK_SEGMENT_IS_WIRE(RingProximal, GK_PROTO_SEG_RING_PROXIMAL);
GK_SEGMENT_IS_WIRE(RingIntermediate, GK_PROTO_SEG_RING_INTERMEDIATE);
GK_SEGMENT_IS_WIRE(RingDistal, GK_PROTO_SEG_RING_DISTAL);
GK_SEGMENT_IS_WIRE(LittleProximal, GK_PROTO_SEG_LITTLE_PROXIMAL);
GK_SEGMENT_IS_WIRE(LittleIntermediate, GK_PROTO_SEG_LITTLE_INTERMEDIATE);
GK_SEGMENT_IS_WIRE(LittleDistal, GK_PROTO_SEG_LITTLE_DISTAL);
static_assert(GK_PROTO_SEGMENT_COUNT == GK_SKEL_SEGMENT_COUNT, "one unit per segment");
#undef GK_SEGMENT_IS_WIRE

template <typename E, std::size_t N, typename Name>
std::optional<E> find_name(std::string_view name, Name name_of) {
  for (std::size_t i = 0; i < N; ++i) {
    if (std::string_view(name_of(i)) == name) return static_cast<E>(i);
  }
  return std::nullopt;
}
const char *segment_name_at(std::size_t i) { return gk_skel_segments[i].name; }
const char *joint_name_at(std::size_t i) { return gk_skel_joints[i].name; }
const char *dof_name_at(std::size_t i) { return gk_skel_dof_names[i]; }

constexpr double deg(double d) { return d * std::numbers::pi / 180.0; }

// Per finger (index, middle, ring, little), right hand, as fractions of hand length (HL) or hand
// width (HW). Phalanx lengths between joint centres from Buchholz, Armstrong & Goldstein (1992),
// "Anthropometric data for describing the kinematics of the human hand"; the MCP row sits so that
// MCP-to-tip of the middle finger plus the palm equals the hand length.
struct FingerGeometry {
  double mcp_x_hw;         // knuckle across the hand, right hand (thumb side is -X)
  double mcp_z_hl;         // knuckle distance from the wrist centre along -Z
  double proximal_hl;      // MCP to PIP
  double intermediate_hl;  // PIP to DIP
  double distal_hl;        // DIP to the fingertip
  double radius_scale;     // joint radius relative to the index finger
};
constexpr std::array<FingerGeometry, 4> kFingers = {{
    {-0.30, 0.440, 0.265, 0.143, 0.118, 1.00},
    {-0.08, 0.445, 0.277, 0.170, 0.108, 1.04},
    {+0.13, 0.410, 0.259, 0.165, 0.107, 0.98},
    {+0.32, 0.365, 0.206, 0.117, 0.093, 0.86},
}};

// Thumb, right hand: CMC near the wrist on the radial (-X) and palm (-Y) side.
constexpr double kThumbCmcX_hw = -0.52;
constexpr double kThumbCmcY_hw = -0.12;
constexpr double kThumbCmcZ_hl = 0.10;
constexpr double kThumbMetacarpal_hl = 0.251;
constexpr double kThumbProximal_hl = 0.196;
constexpr double kThumbDistal_hl = 0.158;

// Metacarpal joints (OpenXR *_metacarpal of the fingers): bases of the metacarpals near the wrist.
constexpr double kMetacarpalBaseZ_hl = 0.06;

}  // namespace

std::string_view side_name(Side side) { return side == Side::Left ? "left" : "right"; }

std::string_view segment_name(Segment segment) {
  return gk_skel_segments[static_cast<std::size_t>(segment)].name;
}
std::optional<Segment> segment_from_name(std::string_view name) {
  return find_name<Segment, kSegmentCount>(name, segment_name_at);
}
std::string_view joint_name(Joint joint) {
  return gk_skel_joints[static_cast<std::size_t>(joint)].name;
}

std::optional<Joint> joint_parent(Joint joint) {
  const int parent = gk_skel_joints[static_cast<std::size_t>(joint)].parent;
  if (parent < 0) return std::nullopt;
  return static_cast<Joint>(parent);
}
std::optional<Joint> joint_from_name(std::string_view name) {
  return find_name<Joint, kJointCount>(name, joint_name_at);
}
std::string_view dof_name(Dof dof) { return gk_skel_dof_names[static_cast<std::size_t>(dof)]; }
std::optional<Dof> dof_from_name(std::string_view name) {
  return find_name<Dof, kDofCount>(name, dof_name_at);
}

JointAngles JointAngles::n_pose() {
  // From the forward pose, the arm swings down about +X (palms then face backwards) and rotates
  // outwards a quarter turn about its own axis so that the palms face the thighs; the whole arm
  // turns as one, so every joint frame of the side ends in the same orientation (DESIGN.md "The
  // hand pose").
  JointAngles q;
  q[Dof::ShoulderElevation] = -std::numbers::pi / 2.0;
  q[Dof::ShoulderRotation] = -std::numbers::pi / 2.0;
  return q;
}

std::string_view limit_mode_name(LimitMode mode) {
  return mode == LimitMode::Measure ? "measure" : "clamp";
}

std::optional<LimitMode> limit_mode_from_name(std::string_view name) {
  if (name == "clamp") return LimitMode::Clamp;
  if (name == "measure") return LimitMode::Measure;
  return std::nullopt;
}

JointLimits JointLimits::defaults() {
  // Every range contains the adult active range of motion of the American Academy of Orthopaedic
  // Surgeons (Greene & Heckman 1994, "The Clinical Measurement of Joint Motion", AAOS), converted
  // into the forward DOFs (zero in the forward pose, signs in model.hpp); a range the table lies
  // inside is kept as it was. docs/joint-angles.md "Limits and modes" lists them with the table.
  //
  // The shoulder is not limited (its whole angle range): there is no torso unit, and the body
  // frame is fixed at pose calibration, so the shoulder's angles are the upper arm's orientation
  // in that frame and carry every turn, lean and shrug of the trunk since then. A user who turns
  // 60 deg to the left "abducts" the right arm 60 deg inwards; a clamp would then misplace the
  // whole arm and hand, and measure mode would flag a trunk turn as hypermobility. Set shoulder
  // limits (forward convention) only where the trunk is held still.
  JointLimits l;
  l[Dof::ShoulderElevation] = {-std::numbers::pi, std::numbers::pi};
  l[Dof::ShoulderAbduction] = {-std::numbers::pi, std::numbers::pi};
  l[Dof::ShoulderRotation] = {-std::numbers::pi, std::numbers::pi};
  l[Dof::ElbowFlexion] = {deg(-5), deg(150)};       // AAOS flexion 0-150 (-5: hyperextension)
  l[Dof::ElbowSupination] = {deg(-80), deg(85)};    // pronation 80 (-), supination 80 (+)
  l[Dof::WristFlexion] = {deg(-70), deg(80)};       // extension 70 (-), flexion 80 (+)
  l[Dof::WristDeviation] = {deg(-35), deg(20)};     // ulnar 30 (-), radial 20 (+)
  l[Dof::ThumbCmcFlexion] = {deg(-20), deg(50)};    // CMC extension 20, flexion 15 (+ opposition)
  l[Dof::ThumbCmcAbduction] = {deg(-10), deg(70)};  // CMC (palmar) abduction 70
  l[Dof::ThumbMcpFlexion] = {deg(-10), deg(60)};    // MCP flexion 50
  l[Dof::ThumbIpFlexion] = {deg(-20), deg(80)};     // IP hyperextension 20, flexion 80
  for (int f = 0; f < 4; ++f) {
    const auto base =
        static_cast<std::size_t>(Dof::IndexMcpFlexion) + 4 * static_cast<std::size_t>(f);
    l.dof[base + 0] = {deg(-45), deg(90)};  // MCP hyperextension 45, flexion 90
    l.dof[base + 1] = {deg(-20), deg(20)};  // MCP abduction 20: not in AAOS (GPnotebook)
    l.dof[base + 2] = {deg(-5), deg(110)};  // PIP flexion 100
    l.dof[base + 3] = {deg(-10), deg(90)};  // DIP flexion 90 (-10: hyperextension)
  }
  return l;
}

std::optional<std::string> validate(const BodyMeasurements &m) {
  struct Field {
    const char *name;
    double value;
    double min_m;
    double max_m;
  };
  const std::array<Field, 5> fields = {{
      {"hand_length_m", m.hand_length_m, 0.08, 0.35},
      {"hand_width_m", m.hand_width_m, 0.04, 0.16},
      {"forearm_length_m", m.forearm_length_m, 0.10, 0.45},
      {"upper_arm_length_m", m.upper_arm_length_m, 0.12, 0.50},
      {"shoulder_width_m", m.shoulder_width_m, 0.15, 0.60},
  }};
  for (const Field &f : fields) {
    if (!std::isfinite(f.value) || f.value <= 0.0) {
      return fmt::format("body measurement {} must be a positive length in metres, got {:.6g}",
                         f.name, f.value);
    }
    if (outside_as_c_float(f.value, f.min_m, f.max_m)) {
      return fmt::format("body measurement {} = {:.6g} m is outside the human range [{}, {}] m",
                         f.name, f.value, f.min_m, f.max_m);
    }
  }
  return std::nullopt;
}

std::optional<std::string> validate(Dof dof, const JointLimit &l) {
  if (!std::isfinite(l.lower_rad) || !std::isfinite(l.upper_rad)) {
    return fmt::format("joint limit of {} must be finite, got [{}, {}] rad", dof_name(dof),
                       l.lower_rad, l.upper_rad);
  }
  if (l.lower_rad < -std::numbers::pi || l.upper_rad > std::numbers::pi) {
    return fmt::format("joint limit of {} must lie within [-pi, pi] rad, got [{}, {}] rad",
                       dof_name(dof), l.lower_rad, l.upper_rad);
  }
  if (!(l.lower_rad < l.upper_rad)) {
    return fmt::format("joint limit of {} must have lower < upper, got [{}, {}] rad", dof_name(dof),
                       l.lower_rad, l.upper_rad);
  }
  return std::nullopt;
}

std::string_view finger_name(Finger finger) {
  static constexpr std::array<std::string_view, kFingerCount> kNames = {"index", "middle", "ring",
                                                                        "little"};
  return kNames[static_cast<std::size_t>(finger)];
}

HandGeometry HandGeometry::from_measurements(const BodyMeasurements &m) {
  // The same products, in the same order, as the model has always computed (so a model built
  // from the measurements alone is bit-for-bit the one of GloveKit 0.8; geometry_test checks it).
  const double hl = m.hand_length_m;
  const double hw = m.hand_width_m;
  HandGeometry g;
  for (int f = 0; f < kFingerCount; ++f) {
    const FingerGeometry &k = kFingers[static_cast<std::size_t>(f)];
    FingerLengths &out = g.finger[static_cast<std::size_t>(f)];
    out.p_hand_metacarpal_m = Eigen::Vector3d(k.mcp_x_hw * hw, 0, -kMetacarpalBaseZ_hl * hl);
    out.p_hand_mcp_m = Eigen::Vector3d(k.mcp_x_hw * hw, 0, -k.mcp_z_hl * hl);
    out.proximal_m = k.proximal_hl * hl;
    out.intermediate_m = k.intermediate_hl * hl;
    out.distal_m = k.distal_hl * hl;
    const double r = k.radius_scale * hw;
    const auto first =
        static_cast<std::size_t>(Joint::IndexMetacarpal) + 5 * static_cast<std::size_t>(f);
    g.joint_radius_m[first + 0] = 0.15 * r;
    g.joint_radius_m[first + 1] = 0.12 * r;
    g.joint_radius_m[first + 2] = 0.10 * r;
    g.joint_radius_m[first + 3] = 0.09 * r;
    g.joint_radius_m[first + 4] = 0.085 * r;
  }
  g.thumb.p_hand_cmc_m =
      Eigen::Vector3d(kThumbCmcX_hw * hw, kThumbCmcY_hw * hw, -kThumbCmcZ_hl * hl);
  g.thumb.metacarpal_m = kThumbMetacarpal_hl * hl;
  g.thumb.proximal_m = kThumbProximal_hl * hl;
  g.thumb.distal_m = kThumbDistal_hl * hl;
  const auto radius = [&g](Joint j) -> double & {
    return g.joint_radius_m[static_cast<std::size_t>(j)];
  };
  radius(Joint::Palm) = 0.25 * hw;
  radius(Joint::Wrist) = 0.25 * hw;
  radius(Joint::ThumbMetacarpal) = 0.20 * hw;
  radius(Joint::ThumbProximal) = 0.13 * hw;
  radius(Joint::ThumbDistal) = 0.115 * hw;
  radius(Joint::ThumbTip) = 0.10 * hw;
  return g;
}

std::optional<std::string> validate(const HandGeometry &g) {
  // Human ranges (docs/body-model.md "Checks"): wide enough for every hand that
  // validate(BodyMeasurements) accepts (hand length 0.08-0.35 m, width 0.04-0.16 m) scaled by the
  // default ratios, narrow enough to catch centimetres given as metres or a sign error.
  constexpr double kMinLength_m = 0.005, kMaxLength_m = 0.12;
  constexpr double kMinRadius_m = 0.001, kMaxRadius_m = 0.06;
  // The hand's box around the wrist centre, right hand: a point outside is not on the hand.
  constexpr double kMaxAbsX_m = 0.12, kMaxAbsY_m = 0.06, kMinZ_m = -0.25, kMaxZ_m = 0.05;
  // Knuckles lie distal of the wrist.
  constexpr double kMaxMcpZ_m = -0.02;

  const auto length = [&](const std::string &name, double v) -> std::optional<std::string> {
    if (!std::isfinite(v) || v <= 0.0) {
      return fmt::format("hand geometry {} must be a positive length in metres, got {:.6g}", name,
                         v);
    }
    if (outside_as_c_float(v, kMinLength_m, kMaxLength_m)) {
      return fmt::format("hand geometry {} = {:.6g} m is outside the human range [{}, {}] m", name,
                         v, kMinLength_m, kMaxLength_m);
    }
    return std::nullopt;
  };
  const auto point = [&](const std::string &name,
                         const Eigen::Vector3d &p) -> std::optional<std::string> {
    for (int i = 0; i < 3; ++i) {
      if (!std::isfinite(p(i))) {
        return fmt::format("hand geometry {}[{}] must be a finite coordinate in metres, got {:.6g}",
                           name, i, p(i));
      }
    }
    const double lo[3] = {-kMaxAbsX_m, -kMaxAbsY_m, kMinZ_m};
    const double hi[3] = {kMaxAbsX_m, kMaxAbsY_m, kMaxZ_m};
    for (int i = 0; i < 3; ++i) {
      if (outside_as_c_float(p(i), lo[i], hi[i])) {
        return fmt::format(
            "hand geometry {}[{}] = {:.6g} m is outside the hand (x within +-{} m, "
            "y within +-{} m, z in [{}, {}] m of the wrist centre)",
            name, i, p(i), kMaxAbsX_m, kMaxAbsY_m, kMinZ_m, kMaxZ_m);
      }
    }
    return std::nullopt;
  };
  for (int f = 0; f < kFingerCount; ++f) {
    const FingerLengths &fl = g.finger[static_cast<std::size_t>(f)];
    const std::string at = fmt::format("fingers.{}.", finger_name(static_cast<Finger>(f)));
    if (auto e = point(at + "metacarpal_base_m", fl.p_hand_metacarpal_m)) return e;
    if (auto e = point(at + "mcp_m", fl.p_hand_mcp_m)) return e;
    if (to_c_float(fl.p_hand_mcp_m.z()) > to_c_float(kMaxMcpZ_m)) {
      return fmt::format(
          "hand geometry {}mcp_m[2] = {:.6g} m puts the knuckle outside the hand: it must lie at "
          "least {} m distal of the wrist (z <= {})",
          at, fl.p_hand_mcp_m.z(), -kMaxMcpZ_m, kMaxMcpZ_m);
    }
    if (!(fl.p_hand_metacarpal_m.z() > fl.p_hand_mcp_m.z())) {
      return fmt::format(
          "hand geometry {}metacarpal_base_m[2] = {:.6g} m must lie proximal of the knuckle "
          "({}mcp_m[2] = {:.6g} m): the metacarpal runs from the wrist towards the finger",
          at, fl.p_hand_metacarpal_m.z(), at, fl.p_hand_mcp_m.z());
    }
    if (auto e = length(at + "proximal_m", fl.proximal_m)) return e;
    if (auto e = length(at + "intermediate_m", fl.intermediate_m)) return e;
    if (auto e = length(at + "distal_m", fl.distal_m)) return e;
  }
  if (auto e = point("thumb.cmc_m", g.thumb.p_hand_cmc_m)) return e;
  if (auto e = length("thumb.metacarpal_m", g.thumb.metacarpal_m)) return e;
  if (auto e = length("thumb.proximal_m", g.thumb.proximal_m)) return e;
  if (auto e = length("thumb.distal_m", g.thumb.distal_m)) return e;
  for (int j = 0; j < kHandJointCount; ++j) {
    const double r = g.joint_radius_m[static_cast<std::size_t>(j)];
    const std::string name = fmt::format("joint_radius_m.{}", joint_name(static_cast<Joint>(j)));
    if (!std::isfinite(r) || r <= 0.0) {
      return fmt::format("hand geometry {} must be a positive radius in metres, got {:.6g}", name,
                         r);
    }
    if (outside_as_c_float(r, kMinRadius_m, kMaxRadius_m)) {
      return fmt::format("hand geometry {} = {:.6g} m is outside the human range [{}, {}] m", name,
                         r, kMinRadius_m, kMaxRadius_m);
    }
  }
  return std::nullopt;
}

bool bit_identical(const HandGeometry &a, const HandGeometry &b) {
  const auto same = [](double x, double y) {
    return std::bit_cast<std::uint64_t>(x) == std::bit_cast<std::uint64_t>(y);
  };
  const auto same3 = [&](const Eigen::Vector3d &x, const Eigen::Vector3d &y) {
    return same(x.x(), y.x()) && same(x.y(), y.y()) && same(x.z(), y.z());
  };
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    const FingerLengths &x = a.finger[f];
    const FingerLengths &y = b.finger[f];
    if (!same3(x.p_hand_metacarpal_m, y.p_hand_metacarpal_m) ||
        !same3(x.p_hand_mcp_m, y.p_hand_mcp_m) || !same(x.proximal_m, y.proximal_m) ||
        !same(x.intermediate_m, y.intermediate_m) || !same(x.distal_m, y.distal_m)) {
      return false;
    }
  }
  if (!same3(a.thumb.p_hand_cmc_m, b.thumb.p_hand_cmc_m) ||
      !same(a.thumb.metacarpal_m, b.thumb.metacarpal_m) ||
      !same(a.thumb.proximal_m, b.thumb.proximal_m) || !same(a.thumb.distal_m, b.thumb.distal_m)) {
    return false;
  }
  for (std::size_t j = 0; j < kHandJointCount; ++j) {
    if (!same(a.joint_radius_m[j], b.joint_radius_m[j])) return false;
  }
  return true;
}

std::optional<std::string> validate(const JointLimits &limits) {
  for (int i = 0; i < kDofCount; ++i) {
    if (auto error = validate(static_cast<Dof>(i), limits.dof[static_cast<std::size_t>(i)])) {
      return error;
    }
  }
  return std::nullopt;
}

Model Model::build(Side side, const BodyMeasurements &m, const JointLimits &limits) {
  if (auto error = validate(m)) throw std::invalid_argument(*error);
  return build(side, m, HandGeometry::from_measurements(m), limits);
}

Model Model::build(Side side, const BodyMeasurements &m, const HandGeometry &geometry,
                   const JointLimits &limits) {
  if (auto error = validate(m)) throw std::invalid_argument(*error);
  if (auto error = validate(geometry)) throw std::invalid_argument(*error);
  if (auto error = validate(limits)) throw std::invalid_argument(*error);

  Model model;
  model.side_ = side;
  model.measurements_ = m;
  model.geometry_ = geometry;
  model.limits_ = limits;

  // The hand width still sets the thicknesses of the hand's segments (where the simulator puts
  // its IMUs on their backs); every length and joint radius comes from the geometry.
  const double hw = m.hand_width_m;
  const HandGeometry &g = geometry;
  const auto radius = [&g](Joint j) { return g.joint_radius_m[static_cast<std::size_t>(j)]; };
  // Everything below is the right side; mirror() maps it to the left: positions x -> -x, rotation
  // axes (pseudo-vectors under the reflection M = diag(-1,1,1)) a -> -M a = (ax, -ay, -az).
  const bool left = side == Side::Left;
  auto pos = [left](double x, double y, double z) { return Eigen::Vector3d(left ? -x : x, y, z); };
  auto axis = [left](const Eigen::Vector3d &a) {
    const Eigen::Vector3d u = a.normalized();
    return left ? Eigen::Vector3d(u.x(), -u.y(), -u.z()) : u;
  };

  // Parent, DOFs and their right-side axes from the one table (protocol/gk_skeleton_table.h); the
  // offsets, lengths and radii from the measurements.
  auto set = [&](Segment s, const Eigen::Vector3d &p, double length_m, double radius_m) {
    const gk_skel_segment &row = gk_skel_segments[static_cast<std::size_t>(s)];
    SegmentInfo &info = model.segments_[static_cast<std::size_t>(s)];
    info.parent = row.parent;
    info.p_parent_joint_m = p;
    info.dof_count = 0;
    for (std::size_t k = 0; k < row.dof_count; ++k) {
      const auto dof = static_cast<Dof>(row.dof[k]);
      Eigen::Vector3d axis_right(row.axis[k][0], row.axis[k][1], row.axis[k][2]);
      // A negative unit axis is the negated positive one, (-0, -1, -0) for -Y, as the model has
      // always built it: the signed zeros keep every number of the model what it was.
      if (axis_right.cwiseAbs().sum() == 1.0 && axis_right.sum() < 0.0) {
        axis_right = -axis_right.cwiseAbs();
      }
      info.dof[k] = dof;
      info.axis[k] = axis(axis_right);
      ++info.dof_count;
      model.dof_segment_[static_cast<std::size_t>(dof)] = s;
    }
    info.length_m = length_m;
    info.radius_m = radius_m;
  };

  const double upper_arm_radius_m = 0.15 * m.upper_arm_length_m;
  const double forearm_radius_m = 0.12 * m.forearm_length_m;
  const double hand_radius_m = 0.15 * hw;
  const double middle_mcp_z_m = -g[Finger::Middle].p_hand_mcp_m.z();

  // Shoulder: ball joint, elevation about +X, abduction about -Y, axial rotation about +Z.
  set(Segment::UpperArm, pos(0.5 * m.shoulder_width_m, 0, 0), m.upper_arm_length_m,
      upper_arm_radius_m);
  // Elbow: flexion about +Y (the humerus is rotated inwards in the forward pose, see model.hpp)
  // then pronation-supination about the forearm's own axis (-Z).
  set(Segment::Forearm, pos(0, 0, -m.upper_arm_length_m), m.forearm_length_m, forearm_radius_m);
  // Wrist: flexion about -X (towards the palm) then deviation about +Y (radial).
  set(Segment::Hand, pos(0, 0, -m.forearm_length_m), middle_mcp_z_m, hand_radius_m);

  // Thumb: CMC 2 DOF (flexion across the palm, abduction out of the palm plane), MCP and IP hinges
  // whose axis is tilted 45 deg so that flexion curls the thumb towards the palm centre
  // (opposition).
  const Eigen::Vector3d &cmc = g.thumb.p_hand_cmc_m;
  set(Segment::ThumbMetacarpal, pos(cmc.x(), cmc.y(), cmc.z()), g.thumb.metacarpal_m, 0.16 * hw);
  set(Segment::ThumbProximal, pos(0, 0, -g.thumb.metacarpal_m), g.thumb.proximal_m, 0.12 * hw);
  set(Segment::ThumbDistal, pos(0, 0, -g.thumb.proximal_m), g.thumb.distal_m, 0.10 * hw);

  // Fingers: MCP abduction about +Y (radial) then flexion about -X; PIP and DIP hinges about -X.
  for (int f = 0; f < 4; ++f) {
    const FingerGeometry &k = kFingers[static_cast<std::size_t>(f)];
    const FingerLengths &fl = g.finger[static_cast<std::size_t>(f)];
    const auto prox = static_cast<Segment>(static_cast<int>(Segment::IndexProximal) + 3 * f);
    const auto inter = static_cast<Segment>(static_cast<int>(prox) + 1);
    const auto dist = static_cast<Segment>(static_cast<int>(prox) + 2);
    const double r = k.radius_scale * hw;
    const Eigen::Vector3d &knuckle = fl.p_hand_mcp_m;
    // MCP: abduction about the metacarpal's dorsal axis acts before flexion.
    set(prox, pos(knuckle.x(), knuckle.y(), knuckle.z()), fl.proximal_m, 0.11 * r);
    set(inter, pos(0, 0, -fl.proximal_m), fl.intermediate_m, 0.095 * r);
    set(dist, pos(0, 0, -fl.intermediate_m), fl.distal_m, 0.085 * r);
  }

  // Reported joints (OpenXR sites).
  auto site = [&](Joint j, Segment s, const Eigen::Vector3d &p, double radius_m) {
    model.joints_[static_cast<std::size_t>(j)] = JointSite{s, p, radius_m};
  };
  const SegmentInfo &middle_proximal = model.segment(Segment::MiddleProximal);
  site(Joint::Palm, Segment::Hand, 0.5 * middle_proximal.p_parent_joint_m, radius(Joint::Palm));
  site(Joint::Wrist, Segment::Hand, Eigen::Vector3d::Zero(), radius(Joint::Wrist));
  site(Joint::ThumbMetacarpal, Segment::ThumbMetacarpal, Eigen::Vector3d::Zero(),
       radius(Joint::ThumbMetacarpal));
  site(Joint::ThumbProximal, Segment::ThumbProximal, Eigen::Vector3d::Zero(),
       radius(Joint::ThumbProximal));
  site(Joint::ThumbDistal, Segment::ThumbDistal, Eigen::Vector3d::Zero(),
       radius(Joint::ThumbDistal));
  site(Joint::ThumbTip, Segment::ThumbDistal, Eigen::Vector3d(0, 0, -g.thumb.distal_m),
       radius(Joint::ThumbTip));
  for (int f = 0; f < 4; ++f) {
    const FingerLengths &fl = g.finger[static_cast<std::size_t>(f)];
    const auto first = static_cast<Joint>(static_cast<int>(Joint::IndexMetacarpal) + 5 * f);
    const auto prox = static_cast<Segment>(static_cast<int>(Segment::IndexProximal) + 3 * f);
    const auto inter = static_cast<Segment>(static_cast<int>(prox) + 1);
    const auto dist = static_cast<Segment>(static_cast<int>(prox) + 2);
    const auto j = [first](int k) { return static_cast<Joint>(static_cast<int>(first) + k); };
    const Eigen::Vector3d &base = fl.p_hand_metacarpal_m;
    site(j(0), Segment::Hand, pos(base.x(), base.y(), base.z()), radius(j(0)));
    site(j(1), prox, Eigen::Vector3d::Zero(), radius(j(1)));
    site(j(2), inter, Eigen::Vector3d::Zero(), radius(j(2)));
    site(j(3), dist, Eigen::Vector3d::Zero(), radius(j(3)));
    site(j(4), dist, Eigen::Vector3d(0, 0, -fl.distal_m), radius(j(4)));
  }
  site(Joint::Shoulder, Segment::UpperArm, Eigen::Vector3d::Zero(), upper_arm_radius_m);
  site(Joint::Elbow, Segment::Forearm, Eigen::Vector3d::Zero(), forearm_radius_m);
  return model;
}

bool Model::within_limits(const JointAngles &q, double tolerance_rad) const {
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const JointLimit &l = limits_.dof[i];
    if (!(q.rad[i] >= l.lower_rad - tolerance_rad && q.rad[i] <= l.upper_rad + tolerance_rad)) {
      return false;
    }
  }
  return true;
}

JointAngles Model::clamp(const JointAngles &q) const {
  JointAngles out = q;
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const JointLimit &l = limits_.dof[i];
    out.rad[i] = std::fmin(std::fmax(q.rad[i], l.lower_rad), l.upper_rad);
  }
  return out;
}

void forward_kinematics(const Model &model, const JointAngles &q, Data &data) {
  // eq. (24): T^{body,segment} = T^{body,parent} T^{parent,segment}, where T^{parent,segment} is a
  // translation to the joint centre followed by the joint's rotations about its axes.
  for (int s = 0; s < kSegmentCount; ++s) {
    const SegmentInfo &info = model.segment(static_cast<Segment>(s));
    Eigen::Quaterniond q_body_from_parent = Eigen::Quaterniond::Identity();
    Eigen::Vector3d p_body_parent_m = Eigen::Vector3d::Zero();
    if (info.parent >= 0) {
      q_body_from_parent = data.q_body_from_segment[static_cast<std::size_t>(info.parent)];
      p_body_parent_m = data.p_body_segment_m[static_cast<std::size_t>(info.parent)];
    }
    data.p_body_segment_m[static_cast<std::size_t>(s)] =
        p_body_parent_m + q_body_from_parent * info.p_parent_joint_m;
    Eigen::Quaterniond q_acc = q_body_from_parent;
    for (int k = 0; k < info.dof_count; ++k) {
      const auto dof = static_cast<std::size_t>(info.dof[static_cast<std::size_t>(k)]);
      const Eigen::Vector3d &a = info.axis[static_cast<std::size_t>(k)];
      data.dof_axis_body[dof] = q_acc * a;
      q_acc = q_acc * Eigen::Quaterniond(Eigen::AngleAxisd(q.rad[dof], a));
    }
    q_acc.normalize();
    data.q_body_from_segment[static_cast<std::size_t>(s)] = q_acc;
  }
  for (int j = 0; j < kJointCount; ++j) {
    const JointSite &site = model.joint(static_cast<Joint>(j));
    const auto s = static_cast<std::size_t>(site.segment);
    const auto jj = static_cast<std::size_t>(j);
    data.q_body_from_joint[jj] = data.q_body_from_segment[s];
    data.p_body_joint_m[jj] =
        data.p_body_segment_m[s] + data.q_body_from_segment[s] * site.p_segment_joint_m;
    data.joint_radius_m[jj] = site.radius_m;
  }
}

}  // namespace gk::skeleton
