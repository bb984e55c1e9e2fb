// SPDX-License-Identifier: Apache-2.0
// Two conventions for the 27 joint angles of one side (docs/joint-angles.md):
// - Forward: the model's own angles (model.hpp), zero in the forward pose, what the solver works
// in.
// - Anatomical: zero in the anatomical neutral position (JointAngles::n_pose(): arms hanging, palms
//   facing the thighs, elbow and fingers straight), the shoulder as ISB thorax-humerus angles
//   (Wu et al. 2005, J Biomech 38:981-992) in the Z-X-Y sequence, the elbow and wrist named and
//   signed as Wu et al. 2005 do.
// Both conventions use the same 27 slots (Dof); only the name, zero, axis and sign of an angle
// change. Both sides share one formula: the left model mirrors the right with the same angle
// vector (model.hpp), so a sign means the same motion on either side.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

#include "skeleton/model.hpp"

namespace gk::skeleton {

enum class AngleConvention : std::uint8_t { Forward = 0, Anatomical = 1 };
inline constexpr int kAngleConventionCount = 2;

/// "forward" or "anatomical".
std::string_view convention_name(AngleConvention convention);
std::optional<AngleConvention> convention_from_name(std::string_view name);

/// The name of slot @p dof in @p convention: the forward names are model.hpp's dof_name()
/// ("shoulder_elevation", ...); the anatomical ones are "shoulder_flexion", "shoulder_abduction",
/// "shoulder_internal_rotation", "elbow_flexion", "forearm_pronation", "wrist_flexion",
/// "wrist_ulnar_deviation", then the thumb and finger names of the forward convention.
std::string_view dof_name(Dof dof, AngleConvention convention);
std::optional<Dof> dof_from_name(std::string_view name, AngleConvention convention);

/// Forward angles (rad) to @p convention (rad), slot by slot. The anatomical shoulder slots
/// decompose the humerus displacement from the anatomical neutral; every other slot is
/// forward_sign() times the forward angle. Anatomical shoulder angles are in (-pi, pi] for
/// flexion and internal rotation and [-pi/2, pi/2] for abduction (the Z-X-Y singularity is at
/// abduction +-pi/2, docs/joint-angles.md).
JointAngles to_convention(const JointAngles &q_forward, AngleConvention convention);
/// The inverse of to_convention(): angles in @p convention (rad) to forward angles (rad). Any
/// anatomical shoulder angles are accepted; the forward shoulder angles returned are the
/// principal X-(-Y)-Z decomposition of the same humerus orientation (elevation and rotation in
/// (-pi, pi], abduction in [-pi/2, pi/2]), so forward kinematics gives the same pose.
JointAngles from_convention(const JointAngles &angles, AngleConvention convention);

/// Typical adult active range of motion of slot @p dof in @p convention, rad, from the AAOS table
/// (Greene & Heckman 1994, "The Clinical Measurement of Joint Motion"; docs/joint-angles.md cites
/// each DOF). lower_rad < upper_rad. The forward shoulder slots give the range the model's angles
/// take when each anatomical shoulder motion sweeps its own range from the neutral position.
JointLimit typical_range(Dof dof, AngleConvention convention);

/// +1 or -1 where angle(convention) = sign * angle(forward) exactly (every slot but the three
/// anatomical shoulder slots, whose angles each depend on all three forward shoulder angles:
/// nullopt there).
std::optional<double> forward_sign(Dof dof, AngleConvention convention);

}  // namespace gk::skeleton
