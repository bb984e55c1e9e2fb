// SPDX-License-Identifier: Apache-2.0
#include "gestures/gestures.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string_view>

#include <fmt/format.h>

namespace gk::gestures {

using skeleton::Joint;

namespace {

constexpr int idx(Joint j) { return static_cast<int>(j); }

// First joint (the metacarpal) of long finger f (0 index .. 3 little); the proximal,
// intermediate, distal and tip joints follow it in OpenXR's order.
constexpr int finger_base(int f) { return idx(Joint::IndexMetacarpal) + 5 * f; }

constexpr std::array<int, kPinchCount> kFingerTips = {idx(Joint::IndexTip), idx(Joint::MiddleTip),
                                                      idx(Joint::RingTip), idx(Joint::LittleTip)};

bool valid(const HandJoints &h, int joint) { return (h.valid_joints >> joint) & 1u; }

double clamp01(double v) { return std::clamp(v, 0.0, 1.0); }

// The direction a bone points in, towards the fingertip: OpenXR's joint frames have +Z back along
// the bone that starts at the joint.
Eigen::Vector3d bone_direction(const HandJoints &h, int joint) {
  return -(h.q_body_from_joint[joint] * Eigen::Vector3d::UnitZ());
}

// Flexion of the joint between the bone of frame @p parent and the bone of frame @p child, rad:
// the child's bone direction in the parent's frame, its angle about the parent's X axis, positive
// when the child bends towards the palm (-Y; +Y is the back of the hand). Abduction and twist do
// not enter it.
double flexion_rad(const HandJoints &h, int parent, int child) {
  const Eigen::Vector3d v = h.q_body_from_joint[parent].conjugate() *
                            (h.q_body_from_joint[child] * -Eigen::Vector3d::UnitZ());
  return std::atan2(-v.y(), -v.z());
}

// Angle between @p a and @p b after both are projected onto the plane normal to @p n, rad;
// 0 when a projection vanishes.
double angle_in_plane(const Eigen::Vector3d &a, const Eigen::Vector3d &b,
                      const Eigen::Vector3d &n) {
  const Eigen::Vector3d pa = a - a.dot(n) * n;
  const Eigen::Vector3d pb = b - b.dot(n) * n;
  const double na = pa.norm();
  const double nb = pb.norm();
  if (na < 1e-9 || nb < 1e-9) return 0.0;
  return std::atan2(pa.cross(pb).norm(), pa.dot(pb));
}

bool finite_positive(double v) { return std::isfinite(v) && v > 0.0; }

void compute_aim(const HandJoints &h, AimPose &aim) {
  // XR_FB_hand_tracking_aim: a ray for pointing, stable while the fingers move. As Meta's and
  // Microsoft's hand rays do, it runs from the shoulder through the hand, so that curling the
  // fingers or pinching does not swing it; we have the true shoulder joint, not an estimate.
  // The origin lies between the thumb and index knuckles, where the pinch happens.
  aim = AimPose{};
  const int thumb = idx(Joint::ThumbProximal);
  const int index = idx(Joint::IndexProximal);
  const int shoulder = idx(Joint::Shoulder);
  const int palm = idx(Joint::Palm);
  if (!valid(h, thumb) || !valid(h, index) || !valid(h, shoulder) || !valid(h, palm)) return;
  const Eigen::Vector3d origin = 0.5 * (h.p_body_joint_m[thumb] + h.p_body_joint_m[index]);
  Eigen::Vector3d dir = origin - h.p_body_joint_m[shoulder];
  if (dir.norm() < 1e-3) return;
  dir.normalize();
  // +Y as near the body's up as possible; when the ray points (almost) straight up or down, the
  // back of the hand gives it instead.
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  if (std::fabs(up.dot(dir)) > 0.98) up = h.q_body_from_joint[palm] * Eigen::Vector3d::UnitY();
  Eigen::Vector3d y = up - up.dot(dir) * dir;
  if (y.norm() < 1e-6) return;
  y.normalize();
  const Eigen::Vector3d z = -dir;
  Eigen::Matrix3d r;
  r.col(0) = y.cross(z);
  r.col(1) = y;
  r.col(2) = z;
  aim.p_body_aim_m = origin;
  aim.q_body_from_aim = Eigen::Quaterniond(r).normalized();
  aim.valid = true;
}

}  // namespace

std::optional<std::string> validate(const Params &p) {
  struct Positive {
    std::string_view name;
    double value;
  };
  const Positive positive[] = {
      {"pinch_open_gap_m", p.pinch_open_gap_m},
      {"grab_closed_curl", p.grab_closed_curl},
      {"finger_splay_full_rad", p.finger_splay_full_rad},
      {"thumb_splay_full_rad", p.thumb_splay_full_rad},
  };
  for (const Positive &v : positive) {
    if (!finite_positive(v.value)) {
      return fmt::format("{} must be finite and above its lower bound (docs/gestures.md)", v.name);
    }
  }
  // The bounds are the float values of the documented ones: the C API's parameters are floats,
  // and 0.2f lies above 0.2 (-0.05f below -0.05), so a caller who sets the documented edge in C
  // must not be refused.
  if (!(p.pinch_closed_gap_m >= static_cast<double>(-0.05f))) {
    return std::string("pinch_closed_gap_m must be finite and at least -0.05 m");
  }
  if (!(p.pinch_open_gap_m <= static_cast<double>(0.2f))) {
    return std::string("pinch_open_gap_m must be at most 0.2 m");
  }
  if (!(p.pinch_closed_gap_m < p.pinch_open_gap_m)) {
    return std::string("pinch_closed_gap_m must be below pinch_open_gap_m");
  }
  const auto strength_pair = [](std::string_view what, double begin,
                                double end) -> std::optional<std::string> {
    if (!(begin > 0.0 && begin <= 1.0 && end >= 0.0 && end < begin)) {
      return fmt::format(
          "{0}_begin_strength {1} and {0}_end_strength {2}: need 0 <= end < "
          "begin <= 1",
          what, begin, end);
    }
    return std::nullopt;
  };
  if (auto e = strength_pair("pinch", p.pinch_begin_strength, p.pinch_end_strength)) {
    return e;
  }
  if (auto e = strength_pair("grab", p.grab_begin_strength, p.grab_end_strength)) {
    return e;
  }
  if (!(p.grab_open_curl >= 0.0 && p.grab_open_curl < p.grab_closed_curl &&
        p.grab_closed_curl <= 1.0)) {
    return std::string("grab curls: need 0 <= grab_open_curl < grab_closed_curl <= 1");
  }
  for (int f = 0; f < 4; ++f) {
    for (int k = 0; k < 3; ++k) {
      const double v = p.finger_curl_full_rad[f][k];
      if (!(std::isfinite(v) && v >= 0.1 && v <= 3.0)) {
        return fmt::format("finger_curl_full_rad[{}][{}] must be within 0.1..3 rad", f, k);
      }
    }
  }
  for (int k = 0; k < 2; ++k) {
    const double v = p.thumb_curl_full_rad[k];
    if (!(std::isfinite(v) && v >= 0.1 && v <= 3.0)) {
      return fmt::format("thumb_curl_full_rad[{}] must be within 0.1..3 rad", k);
    }
  }
  if (!(p.finger_splay_full_rad <= 1.5)) {
    return std::string("finger_splay_full_rad must be at most 1.5 rad");
  }
  if (!(std::isfinite(p.thumb_splay_zero_rad) && p.thumb_splay_zero_rad >= 0.0 &&
        p.thumb_splay_zero_rad < p.thumb_splay_full_rad && p.thumb_splay_full_rad <= 3.0)) {
    return std::string("thumb splay: need 0 <= thumb_splay_zero_rad < thumb_splay_full_rad <= 3");
  }
  return std::nullopt;
}

void compute(const Params &p, const HandJoints &h, HandGestures &out) {
  out = HandGestures{};
  // Pinch: the gap between the tips' surfaces, so that the strength means the same on a small
  // and a large hand (the OpenXR tip radii are the model's fingertip thickness).
  const int thumb_tip = idx(Joint::ThumbTip);
  for (int f = 0; f < kPinchCount; ++f) {
    const int tip = kFingerTips[f];
    if (!valid(h, thumb_tip) || !valid(h, tip)) continue;
    const double gap = (h.p_body_joint_m[thumb_tip] - h.p_body_joint_m[tip]).norm() -
                       h.radius_m[thumb_tip] - h.radius_m[tip];
    out.pinch_gap_m[f] = gap;
    out.pinch_strength[f] =
        clamp01((p.pinch_open_gap_m - gap) / (p.pinch_open_gap_m - p.pinch_closed_gap_m));
    out.pinch_valid |= 1u << f;
  }

  // Curl: the flexion of the digit's joints summed, over what counts as fully curled (OpenGloves'
  // and Unity XR Hands' "full curl": 0 straight, 1 a closed fist). Hyperextension counts 0.
  const int palm = idx(Joint::Palm);
  const Eigen::Vector3d palm_normal = h.q_body_from_joint[palm] * Eigen::Vector3d::UnitY();
  for (int f = 0; f < 4; ++f) {
    const int b = finger_base(f);  // metacarpal, proximal, intermediate, distal, tip
    bool ok = valid(h, palm);
    for (int k = 0; k < 4; ++k) ok = ok && valid(h, b + k);
    if (!ok) continue;
    double flex = 0.0;
    double full = 0.0;
    for (int k = 0; k < 3; ++k) {
      flex += std::max(0.0, flexion_rad(h, b + k, b + k + 1));
      full += p.finger_curl_full_rad[f][k];
    }
    out.curl[f + 1] = clamp01(flex / full);
    // Splay, as Unity XR Hands' spread: the angle to the neighbouring finger's proximal bone in
    // the palm plane (the little finger's neighbour is the ring finger), 0 for parallel fingers.
    const int g = f < 3 ? f + 1 : 2;
    const int neighbour = finger_base(g) + 1;
    if (!valid(h, neighbour)) continue;
    const double spread =
        angle_in_plane(bone_direction(h, b + 1), bone_direction(h, neighbour), palm_normal);
    out.splay[f + 1] = clamp01(spread / p.finger_splay_full_rad);
    out.digit_valid |= 1u << (f + 1);
  }
  {
    const int m = idx(Joint::ThumbMetacarpal);
    const int index_metacarpal = finger_base(0);
    if (valid(h, palm) && valid(h, m) && valid(h, m + 1) && valid(h, m + 2) &&
        valid(h, index_metacarpal)) {
      const double flex =
          std::max(0.0, flexion_rad(h, m, m + 1)) + std::max(0.0, flexion_rad(h, m + 1, m + 2));
      out.curl[0] = clamp01(flex / (p.thumb_curl_full_rad[0] + p.thumb_curl_full_rad[1]));
      const double spread =
          angle_in_plane(bone_direction(h, m), bone_direction(h, index_metacarpal), palm_normal);
      out.splay[0] = clamp01((spread - p.thumb_splay_zero_rad) /
                             (p.thumb_splay_full_rad - p.thumb_splay_zero_rad));
      out.digit_valid |= 1u;
    }
  }

  // Grab: the mean curl of the four long fingers, between an open and a closed hand.
  if ((out.digit_valid & 0x1Eu) == 0x1Eu) {
    const double mean = 0.25 * (out.curl[1] + out.curl[2] + out.curl[3] + out.curl[4]);
    out.grab_strength =
        clamp01((mean - p.grab_open_curl) / (p.grab_closed_curl - p.grab_open_curl));
    out.grab_valid = true;
  }
  compute_aim(h, out.aim);
}

Tracker::Tracker(const Params &params) { set_params(params); }

void Tracker::set_params(const Params &params) {
  if (auto error = validate(params)) throw std::invalid_argument(*error);
  params_ = params;
}

void Tracker::reset() { state_ = {}; }

void Tracker::update(const HandJoints &joints, HandGestures &out, Events &events) {
  compute(params_, joints, out);
  events.count = 0;
  SideState &s = state_[joints.side == skeleton::Side::Left ? 0 : 1];
  for (int f = 0; f < kPinchCount; ++f) {
    if (!((out.pinch_valid >> f) & 1u)) continue;  // held: no decision on an invalid frame
    const std::uint32_t bit = 1u << f;
    const double strength = out.pinch_strength[f];
    if (!(s.pinching & bit) && strength >= params_.pinch_begin_strength) {
      s.pinching |= bit;
      events.items[events.count++] = {Event::Kind::PinchBegin, f, strength};
    } else if ((s.pinching & bit) && strength <= params_.pinch_end_strength) {
      s.pinching &= ~bit;
      events.items[events.count++] = {Event::Kind::PinchEnd, f, strength};
    }
  }
  if (out.grab_valid) {
    if (!s.grabbing && out.grab_strength >= params_.grab_begin_strength) {
      s.grabbing = true;
      events.items[events.count++] = {Event::Kind::GrabBegin, 0, out.grab_strength};
    } else if (s.grabbing && out.grab_strength <= params_.grab_end_strength) {
      s.grabbing = false;
      events.items[events.count++] = {Event::Kind::GrabEnd, 0, out.grab_strength};
    }
  }
  out.pinching = s.pinching;
  out.grabbing = s.grabbing;
}

HandJoints joints_from(skeleton::Side side, const skeleton::Data &data) {
  HandJoints h;
  h.side = side;
  h.p_body_joint_m = data.p_body_joint_m;
  h.q_body_from_joint = data.q_body_from_joint;
  h.radius_m = data.joint_radius_m;
  h.valid_joints = (1u << skeleton::kJointCount) - 1u;
  return h;
}

}  // namespace gk::gestures
