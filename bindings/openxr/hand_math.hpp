// SPDX-License-Identifier: Apache-2.0
// The few rigid-body operations the layer needs to place GloveKit's joints in an OpenXR space:
// T_base_from_joint = T_base_from_local * T_local_from_body * T_body_from_joint, and the anchor
// T_local_from_body taken from a headset pose (docs/openxr.md "Anchoring the body frame").
// Header-only and allocation-free; doubles inside, floats only at the OpenXR boundary.
#pragma once

#include <openxr/openxr.h>

#include <cmath>

namespace gk::openxr {

/// An OpenXR input or output structure: zeroed, with its type (and `next` chain) set. (The
/// usual `XrFoo foo{XR_TYPE_FOO}` leaves the other members to value-initialisation too, but
/// -Wmissing-field-initializers flags it.)
template <typename T>
T xr_struct(XrStructureType type, void *next = nullptr) {
  T s{};
  s.type = type;
  s.next = next;
  return s;
}

struct Vec3 {
  double x = 0, y = 0, z = 0;
};

/// A rotation as a unit quaternion (w, x, y, z), Hamilton convention (DESIGN.md).
struct Quat {
  double w = 1, x = 0, y = 0, z = 0;
};

/// A rigid transform T_a_from_b: p_a = q * p_b + p.
struct Pose {
  Quat q;
  Vec3 p;
};

inline Quat mul(const Quat &a, const Quat &b) {
  return {
      a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
      a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

inline Quat conj(const Quat &q) { return {q.w, -q.x, -q.y, -q.z}; }

inline Quat normalized(const Quat &q) {
  const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  if (!(n > 1e-12)) return {};
  return {q.w / n, q.x / n, q.y / n, q.z / n};
}

/// v' = q v q^*, written out (t = 2 q_v x v; v' = v + w t + q_v x t).
inline Vec3 rotate(const Quat &q, const Vec3 &v) {
  const double tx = 2 * (q.y * v.z - q.z * v.y);
  const double ty = 2 * (q.z * v.x - q.x * v.z);
  const double tz = 2 * (q.x * v.y - q.y * v.x);
  return {v.x + q.w * tx + (q.y * tz - q.z * ty), v.y + q.w * ty + (q.z * tx - q.x * tz),
          v.z + q.w * tz + (q.x * ty - q.y * tx)};
}

inline Vec3 add(const Vec3 &a, const Vec3 &b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }

/// T_a_from_c = T_a_from_b * T_b_from_c.
inline Pose compose(const Pose &a_from_b, const Pose &b_from_c) {
  return {normalized(mul(a_from_b.q, b_from_c.q)), add(rotate(a_from_b.q, b_from_c.p), a_from_b.p)};
}

inline Pose from_xr(const XrPosef &pose) {
  return {
      normalized({pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z}),
      {pose.position.x, pose.position.y, pose.position.z}};
}

inline XrPosef to_xr(const Pose &pose) {
  XrPosef out{};
  out.orientation = {static_cast<float>(pose.q.x), static_cast<float>(pose.q.y),
                     static_cast<float>(pose.q.z), static_cast<float>(pose.q.w)};
  out.position = {static_cast<float>(pose.p.x), static_cast<float>(pose.p.y),
                  static_cast<float>(pose.p.z)};
  return out;
}

inline XrVector3f to_xr(const Vec3 &v) {
  return {static_cast<float>(v.x), static_cast<float>(v.y), static_cast<float>(v.z)};
}

/// Where the shoulder midpoint (the body frame's origin) lies from the eyes, in the body frame
/// (+X right, +Y up, +Z back), metres: 0.22 m below (eye height minus shoulder joint height of
/// an average adult, about 1.63 m - 1.41 m) and 0.08 m behind the eyes.
inline constexpr Vec3 kBodyOriginFromEyes_m{0.0, -0.22, 0.08};

/**
 * The body frame in the LOCAL space from one headset pose (the heading calibration): the body
 * faces where the head faces, turned about the vertical only (the user's head may be tilted;
 * the body frame stays upright, +Y up like LOCAL's), and its origin lies kBodyOriginFromEyes_m
 * from the eyes. When the user looks straight up or down, the head's own up axis gives the
 * heading instead of its (then vertical) view axis.
 * @param local_from_view The VIEW space located in LOCAL (the point between the eyes).
 */
inline Pose local_from_body_from_head(const Pose &local_from_view) {
  const Vec3 forward = rotate(local_from_view.q, {0, 0, -1});
  double fx = forward.x, fz = forward.z;
  if (fx * fx + fz * fz < 0.01) {
    const Vec3 up = rotate(local_from_view.q, {0, 1, 0});
    // Looking down, the top of the head points forward; looking up, it points backward.
    const double sign = forward.y < 0 ? 1.0 : -1.0;
    fx = sign * up.x;
    fz = sign * up.z;
  }
  // A rotation by theta about +Y maps body -Z onto (-sin theta, 0, -cos theta).
  const double theta = std::atan2(-fx, -fz);
  const Quat q_local_from_body{std::cos(theta / 2), 0, std::sin(theta / 2), 0};
  return {q_local_from_body,
          add(local_from_view.p, rotate(q_local_from_body, kBodyOriginFromEyes_m))};
}

}  // namespace gk::openxr
