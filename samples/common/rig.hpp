// SPDX-License-Identifier: Apache-2.0
// The skeleton that the animation file writers (BVH, glTF) fit to per-side poses, defined once.
//
// A side's 28 joints form the tree of gk_joint_parent() from the shoulder. Each joint gets an
// offset, its position in its parent's joint frame (the shoulder's: its body-frame position), as
// the per-component median over all frames (the skeleton is rigid, so every frame gives the same
// value up to rounding), and per frame its rotation relative to its parent,
// q_parent_from_joint = conj(q_body_from_parent) * q_body_from_joint. A frame that lacks a joint
// or its parent holds the nearest frame's value (the previous one, or the first later one at the
// start).
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "common/pose_csv.hpp"
#include "common/quat.hpp"

namespace gk::rig {

using Vec3 = std::array<double, 3>;

/// v' = q v q*.
Vec3 rotate(const samples::Quat &q, const Vec3 &v);
inline Vec3 sub(const Vec3 &a, const Vec3 &b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3 add(const Vec3 &a, const Vec3 &b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
double norm(const Vec3 &a);
inline samples::Quat quat_of(const std::array<double, 4> &wxyz) {
  return {wxyz[0], wxyz[1], wxyz[2], wxyz[3]};
}

/// One side's skeleton and motion, fitted by fit().
struct Arm {
  gk_side side = GK_SIDE_LEFT;
  std::array<int, GK_JOINT_COUNT> parent{};  ///< gk_joint of the parent; -1: the body root
  std::array<std::vector<int>, GK_JOINT_COUNT> children{};
  std::vector<int> order;  ///< depth first from the shoulder (parents before children)
  std::array<Vec3, GK_JOINT_COUNT> offset_m{};  ///< median offset in the parent's joint frame
  /// Per frame, per joint: q_parent_from_joint (held where the frame lacks the joint or parent).
  std::vector<std::array<samples::Quat, GK_JOINT_COUNT>> local;
  /// Per frame, per joint: that frame's offset in the parent's joint frame (held likewise).
  std::vector<std::array<Vec3, GK_JOINT_COUNT>> frame_offset_m;
  /// Rotations held from a neighbouring frame (joint or parent missing), summed over joints.
  std::size_t held_rotations = 0;
};

/// Fits the skeleton of one side to @p frames (one side, time order, at least one frame).
/// Throws std::invalid_argument naming the joint when a joint has no frame with both it and its
/// parent (@p format names the file format in the message: it needs the offset).
Arm fit(const std::vector<pose_csv::SidePose> &frames, const std::string &format);

}  // namespace gk::rig
