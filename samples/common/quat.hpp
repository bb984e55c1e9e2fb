// SPDX-License-Identifier: Apache-2.0
// The few quaternion operations the samples' file writers and senders need (BVH, VMC), defined
// once. (w, x, y, z), Hamilton convention, double (DESIGN.md "Frames, units, time").
#pragma once

namespace gk::samples {

struct Quat {
  double w = 1, x = 0, y = 0, z = 0;
};

/// a * b: the rotation b, then a (q_a_from_c = q_a_from_b * q_b_from_c).
inline Quat mul(const Quat &a, const Quat &b) {
  return {
      a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
      a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

/// The conjugate: the inverse of a unit quaternion.
inline Quat conj(const Quat &q) { return {q.w, -q.x, -q.y, -q.z}; }

}  // namespace gk::samples
