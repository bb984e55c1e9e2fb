// SPDX-License-Identifier: Apache-2.0
// BVH (Biovision hierarchy) writer for per-side poses (docs/formats.md "BVH").
//
// Hierarchy: one ROOT `body` at the body-frame origin (6 channels, always zero) with each written
// arm as a child chain `<side>_shoulder` -> `<side>_elbow` -> `<side>_wrist` -> palm and the five
// finger chains, the tree of gk_joint_parent(). One root keeps both arms in one Blender armature
// and suits importers that take a single root. Every other joint has 3 channels
// `Zrotation Yrotation Xrotation`: the joint's rotation relative to its parent,
// q_parent_from_joint = conj(q_body_from_parent) * q_body_from_joint, as R = Rz(z) Ry(y) Rx(x)
// (Blender's XYZ Euler). X is the finger hinge axis of the joint frame, so flexion of 90 degrees
// and more stays away from the gimbal lock at |y| = 90 degrees; angles are unwrapped from frame to
// frame so the curves have no 360-degree jumps.
//
// Rest pose (all channels zero): every joint frame aligned with the body axes, i.e. the arms
// straight forward (-Z), backs of the hands up. OFFSETs are the child's position in the parent's
// joint frame, the per-component median over all frames (the skeleton is rigid, so every frame
// gives the same value up to rounding); the shoulder's OFFSET is its body-frame position.
// The body frame is Y-up, -Z forward, as BVH expects.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "common/pose_csv.hpp"

namespace gk::bvh {

struct Options {
  double frame_time_s = 0.01;  ///< the MOTION section's "Frame Time", seconds (> 0)
  double units_per_m = 1.0;    ///< 1: metres (Blender's unit), 100: centimetres
};

/// What the writer found, for the user.
struct Report {
  std::size_t frames = 0;
  int joints = 0;  ///< BVH joints, the root included (Blender makes one bone of each)
  /// Largest distance between an input joint position and the position forward kinematics gives
  /// from the OFFSETs and the written rotations, metres; 0 for a rigid skeleton up to rounding.
  double max_fk_error_m = 0.0;
  std::string max_fk_error_joint;  ///< BVH name of the joint where it is largest
  /// Rotations taken from the nearest frame with data because the joint or its parent had no row.
  std::size_t held_rotations = 0;
};

/// The BVH name of a joint: "<side>_<gk_joint_name>", e.g. "right_index_proximal".
std::string joint_name(gk_side side, int joint);

/// Where the BVH text goes, piece by piece (the export's file writer, util/files.hpp).
using Sink = std::function<void(std::string_view text)>;

/// Writes a BVH file to @p out. @p arms holds one sequence per written side (left before right),
/// all of the same length, frame k of every sequence at the same time (frame_time_s apart).
/// Throws std::invalid_argument (empty input, unequal lengths, a joint without any row) and
/// whatever @p out throws (write error).
Report write(const Sink &out, const std::vector<std::vector<pose_csv::SidePose>> &arms,
             const Options &options);

}  // namespace gk::bvh
