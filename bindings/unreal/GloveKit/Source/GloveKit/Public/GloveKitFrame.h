/* SPDX-License-Identifier: Apache-2.0 */
// GloveKit body frame -> Unreal Engine frame: the one place where the plugin changes axes, units
// and handedness. Header-only, plain C++17 structs, no Unreal and no GloveKit dependency, so that
// our own tests compile and check it (bindings/unreal/tests/frame_test.cpp).
//
// The SDK reports poses in the body frame of docs/frames.md (OpenXR convention): right-handed,
// +X to the user's right, +Y up, -Z forward (the way the user faces), metres.
// Unreal's world and component frames are left-handed: +X forward, +Y right, +Z up, centimetres.
//
// Axes. A vector v_body maps to v_unreal = M v_body with
//
//         | 0  0 -1 |     unreal +X (forward) = body -Z
//     M = | 1  0  0 |     unreal +Y (right)   = body +X
//         | 0  1  0 |     unreal +Z (up)      = body +Y
//
// det(M) = -1: M is a reflection, which is the change of handedness. Positions are also scaled
// by 100 (metres -> centimetres); directions and rotations are not.
//
// Rotations. A rotation matrix R_body maps to R_unreal = M R_body M^T: a proper rotation again.
// Write M = -P with P = -M a proper rotation (det(-M) = +1 in 3-D); then
// M R(a, angle) M^T = P R(a, angle) P^T = R(P a, angle) = R(-M a, angle). For a unit quaternion
// (w, v) that is (w, -M v):
//     q_unreal = (w, x_u, y_u, z_u) = (w_b, z_b, -x_b, -y_b).
// Unreal's FQuat rotates coordinates with the same Hamilton formula (it differs only in storing
// X, Y, Z, W), so these values go into FQuat(x, y, z, w) unchanged. Seen on screen, the
// rotation turns the other way round its (mirrored) axis, as a mirror image must.
//
// Joint frames. Converting q_body_from_joint this way also re-expresses the joint's own axes
// through M: the OpenXR joint axes +Z (back along the bone), +Y (out of the back of the hand),
// +X become the bone's local -X, +Z and +Y in Unreal. So in Unreal every bone's +X points along
// the bone towards the fingertip and +Z out of the back of the hand, and in the forward pose
// every bone has the identity rotation, as every joint frame does in the SDK.
//
// Because the whole conversion is the similarity T -> S T S^-1 (S: x -> 100 M x), it preserves
// composition: to_unreal(T_a_from_b * T_b_from_c) = to_unreal(T_a_from_b) * to_unreal(T_b_from_c),
// so parent-relative bone transforms may be taken before or after the conversion.
#pragma once

#include <cmath>

namespace gk::unreal {

/// Centimetres per metre: Unreal's unit of length is the centimetre.
inline constexpr double kCentimetresPerMetre = 100.0;

/// A 3-vector; its frame and unit are in the name of each variable that holds one.
struct Vec3 {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
};

/// A unit quaternion (w, x, y, z), Hamilton convention, as in the SDK. Unreal's FQuat takes the
/// same numbers in the order (x, y, z, w).
struct Quat {
  double w = 1.0;
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
};

/// A rigid transform T_a_from_b: p_a = rotation * p_b + translation. Unreal's FTransform applies
/// rotation then translation the same way (scale is 1 here).
struct Transform {
  Quat rotation;
  Vec3 translation;
};

// ---- Quaternion and transform algebra (frame-independent) ----

/// Hamilton product a * b: the rotation b first, then a (q_a_from_c = q_a_from_b * q_b_from_c).
constexpr Quat multiply(const Quat &a, const Quat &b) {
  return Quat{
      a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
      a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

/// The inverse of a unit quaternion.
constexpr Quat conjugate(const Quat &q) { return Quat{q.w, -q.x, -q.y, -q.z}; }

/// q v q^-1 for a unit quaternion q: v' = v + 2w (u x v) + 2 u x (u x v), u = (x, y, z).
constexpr Vec3 rotate(const Quat &q, const Vec3 &v) {
  const double tx = 2.0 * (q.y * v.z - q.z * v.y);
  const double ty = 2.0 * (q.z * v.x - q.x * v.z);
  const double tz = 2.0 * (q.x * v.y - q.y * v.x);
  return Vec3{v.x + q.w * tx + (q.y * tz - q.z * ty), v.y + q.w * ty + (q.z * tx - q.x * tz),
              v.z + q.w * tz + (q.x * ty - q.y * tx)};
}

/// T_a_from_c = T_a_from_b * T_b_from_c.
constexpr Transform compose(const Transform &a_from_b, const Transform &b_from_c) {
  const Vec3 t = rotate(a_from_b.rotation, b_from_c.translation);
  return Transform{multiply(a_from_b.rotation, b_from_c.rotation),
                   Vec3{t.x + a_from_b.translation.x, t.y + a_from_b.translation.y,
                        t.z + a_from_b.translation.z}};
}

/// T_b_from_a from T_a_from_b.
constexpr Transform inverse(const Transform &a_from_b) {
  const Quat r = conjugate(a_from_b.rotation);
  const Vec3 t = rotate(r, a_from_b.translation);
  return Transform{r, Vec3{-t.x, -t.y, -t.z}};
}

/// The child's pose relative to its parent, T_parent_from_child, from both poses in one frame:
/// what Unreal's Live Link animation role expects per bone.
constexpr Transform relative(const Transform &frame_from_parent,
                             const Transform &frame_from_child) {
  return compose(inverse(frame_from_parent), frame_from_child);
}

/// The quaternion scaled to unit norm; the identity for a zero or non-finite quaternion (an
/// invalid pose must not hand NaN to the engine).
inline Quat normalized(const Quat &q) {
  const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  if (!(n > 0.0) || !std::isfinite(n)) return Quat{};
  return Quat{q.w / n, q.x / n, q.y / n, q.z / n};
}

// ---- Body frame (right-handed, Y up, -Z forward, m) <-> Unreal (left-handed, Z up, cm) ----

/// A direction or any length-free vector: v_unreal = M v_body (no scaling).
constexpr Vec3 to_unreal_direction(const Vec3 &v_body) {
  return Vec3{-v_body.z, v_body.x, v_body.y};
}

/// The inverse of to_unreal_direction(): v_body = M^T v_unreal.
constexpr Vec3 to_body_direction(const Vec3 &v_unreal) {
  return Vec3{v_unreal.y, v_unreal.z, -v_unreal.x};
}

/// A position: p_unreal_cm = 100 M p_body_m.
constexpr Vec3 to_unreal_position_cm(const Vec3 &position_body_m) {
  const Vec3 v = to_unreal_direction(position_body_m);
  return Vec3{v.x * kCentimetresPerMetre, v.y * kCentimetresPerMetre, v.z * kCentimetresPerMetre};
}

/// The inverse of to_unreal_position_cm().
constexpr Vec3 to_body_position_m(const Vec3 &position_unreal_cm) {
  const Vec3 v = to_body_direction(position_unreal_cm);
  return Vec3{v.x / kCentimetresPerMetre, v.y / kCentimetresPerMetre, v.z / kCentimetresPerMetre};
}

/// A rotation: R_unreal = M R_body M^T, i.e. (w, x, y, z) -> (w, z, -x, -y) (see the top).
constexpr Quat to_unreal_rotation(const Quat &q_body) {
  return Quat{q_body.w, q_body.z, -q_body.x, -q_body.y};
}

/// The inverse of to_unreal_rotation(): (w, x, y, z) -> (w, -y, -z, x).
constexpr Quat to_body_rotation(const Quat &q_unreal) {
  return Quat{q_unreal.w, -q_unreal.y, -q_unreal.z, q_unreal.x};
}

/// A rigid transform in body axes and metres -> the same transform in Unreal axes and cm.
constexpr Transform to_unreal_transform_cm(const Transform &t_body_m) {
  return Transform{to_unreal_rotation(t_body_m.rotation),
                   to_unreal_position_cm(t_body_m.translation)};
}

/// The inverse of to_unreal_transform_cm().
constexpr Transform to_body_transform_m(const Transform &t_unreal_cm) {
  return Transform{to_body_rotation(t_unreal_cm.rotation),
                   to_body_position_m(t_unreal_cm.translation)};
}

}  // namespace gk::unreal
