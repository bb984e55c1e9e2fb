// SPDX-License-Identifier: Apache-2.0
// glTF 2.0 binary (.glb) writer for per-side poses: both arms and hands as one skinned skeleton
// with the animation (docs/formats.md "glTF"). Spec: https://registry.khronos.org/glTF/specs/2.0/
//
// Nodes: a root `body` (the body-frame origin) holding each written side's 28 joints as the tree
// of gk_joint_parent(), names `<side>_<gk_joint_name>` as in the BVH, then one mesh node
// `glovekit_arms` at the scene root. The skeleton is the one the BVH writer fits (rig.hpp): a
// joint's rest translation is its median offset in its parent's joint frame, its rest rotation
// the identity (every joint frame along the body axes: arms straight forward, backs of the hands
// up). The animation gives every joint a LINEAR rotation channel, q_parent_from_joint per frame,
// and translation channels only where the skeleton is not rigid (kRigidTolerance_m). Frame k is
// at time k / rate_hz, seconds.
//
// Axes: glTF is +Y up with the asset's front facing +Z; the body frame is +Y up, -Z forward. The
// `body` node therefore turns the body frame half a turn about +Y, once, and everything under it
// stays in body-frame coordinates (metres): glTF (x, y, z) = body (-x, y, -z).
//
// Skin: the joints are `body` and every joint node; the inverse bind matrices are those of the
// rest pose. The mesh is one octahedral bone shape per parent-child pair (as Blender draws bones),
// rigidly bound to the parent joint (weight 1), one primitive and material per side, so that any
// viewer shows the hands moving.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "common/pose_csv.hpp"

namespace gk::gltf {

/// The skeleton is rigid (rest translations only) unless its forward kinematics misses the input
/// by more than this; then every joint whose offset from its parent varies by more than an eighth
/// of it gets a translation channel. Half the 0.1 mm an export may be off; above the CSV's
/// micrometre rounding and the 0.03 mm by which resampling (linear positions) bends a rigid
/// skeleton, so that only data that is not rigid (edited, foreign) is animated so.
inline constexpr double kRigidTolerance_m = 5e-5;

struct Options {
  double rate_hz = 100.0;  ///< frame k is at k / rate_hz seconds (> 0)
  double t0_s = 0.0;       ///< the input time of frame 0, kept in the asset's extras
  std::string generator;   ///< asset.generator, e.g. "GloveKit 0.11.0 glovekit export"
};

/// What the writer found, for the user.
struct Report {
  std::size_t frames = 0;
  int joints = 0;                ///< skin joints, the body root included
  int translation_channels = 0;  ///< joints with an animated translation (non-rigid offset)
  std::size_t bytes = 0;         ///< size of the .glb
  /// Largest distance between an input joint position and the one the file gives (its rest
  /// translations and animated values as the 32-bit floats written), metres.
  double max_fk_error_m = 0.0;
  std::string max_fk_error_joint;  ///< node name of the joint where it is largest
  std::size_t held_rotations = 0;  ///< rotations held from a neighbouring frame (joint missing)
};

/// Where the .glb bytes go, piece by piece (the export's file writer, util/files.hpp).
using Sink = std::function<void(std::string_view bytes)>;

/// Writes a .glb to @p out. @p arms holds one sequence per written side (left before right), all of
/// the same length, frame k of every sequence at time k / rate_hz. Throws std::invalid_argument
/// (empty input, unequal lengths, a joint without any row, a file past GLB's 4 GiB) and whatever
/// @p out throws.
Report write(const Sink &out, const std::vector<std::vector<pose_csv::SidePose>> &arms,
             const Options &options);

}  // namespace gk::gltf
