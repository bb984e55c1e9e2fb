/* SPDX-License-Identifier: Apache-2.0 */
// The hand skeleton the plugin publishes to Live Link, and one pose as bone transforms. No Unreal
// dependency: the Live Link source (GloveKitLiveLinkSource.cpp) only copies these into TArrays,
// and our own tests compile and check this file against the real library.
//
// The joint list is the C API's: bone names from gk_joint_name() and parents from
// gk_joint_parent(), for the GK_JOINT_COUNT joints of <glovekit/glovekit.h>, never a copy of our
// own. Live Link wants each bone's transform relative to its parent (the root's relative to the
// component), in Unreal's frame; GloveKitFrame.h makes that conversion.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <string>

#include "GloveKitFrame.h"

namespace gk::unreal {

/// Bones of one hand subject: every joint the C API reports (hand joints, shoulder, elbow).
inline constexpr int32_t kBoneCount = GK_JOINT_COUNT;

/// The joint names and parents of the C API, in a bone order where every parent comes before its
/// children (the root first), as skeletal consumers of Live Link prefer.
struct HandSkeleton {
  std::array<gk_joint, kBoneCount> joint_of_bone{};  ///< Bone i shows this joint.
  std::array<int32_t, kBoneCount> bone_of_joint{};   ///< Inverse of joint_of_bone.
  std::array<int32_t, kBoneCount> parent_of_bone{};  ///< Parent bone index; -1 for the root.
  /// gk_joint_name() of each bone's joint: static strings of the library, valid for the life of
  /// the process.
  std::array<const char *, kBoneCount> bone_name{};
};

/// The C API's answers, as function pointers so that tests can feed malformed ones.
using JointNameFn = const char *(*)(gk_joint);
using JointParentFn = int32_t (*)(gk_joint);

/// Builds the skeleton from gk_joint_name() and gk_joint_parent().
/// @return true; false with @p error set if the library's answers do not form one tree of
///         GK_JOINT_COUNT named joints (an empty or repeated name, a parent out of range, no
///         root or several, a cycle).
inline bool build_hand_skeleton(HandSkeleton &out, std::string &error,
                                JointNameFn name_of = gk_joint_name,
                                JointParentFn parent_of = gk_joint_parent) {
  std::array<int32_t, kBoneCount> parent_joint{};
  int32_t root = -1;
  for (int32_t j = 0; j < kBoneCount; ++j) {
    const auto joint = static_cast<gk_joint>(j);
    const char *name = name_of(joint);
    if (name == nullptr || name[0] == '\0') {
      error = "GloveKit: gk_joint_name(" + std::to_string(j) + ") is empty";
      return false;
    }
    for (int32_t k = 0; k < j; ++k) {
      if (std::strcmp(name, out.bone_name[static_cast<size_t>(k)]) == 0) {
        error = "GloveKit: joints " + std::to_string(k) + " and " + std::to_string(j) +
                " are both named '" + name + "'";
        return false;
      }
    }
    out.bone_name[static_cast<size_t>(j)] = name;  // by joint for now; reordered below
    const int32_t p = parent_of(joint);
    if (p == -1) {
      if (root != -1) {
        error = "GloveKit: joints " + std::to_string(root) + " and " + std::to_string(j) +
                " both have no parent (gk_joint_parent = -1)";
        return false;
      }
      root = j;
    } else if (p < 0 || p >= kBoneCount || p == j) {
      error = "GloveKit: gk_joint_parent(" + std::to_string(j) + ") = " + std::to_string(p) +
              " is not another joint of 0.." + std::to_string(kBoneCount - 1);
      return false;
    }
    parent_joint[static_cast<size_t>(j)] = p;
  }
  if (root == -1) {
    error = "GloveKit: no joint is the root (gk_joint_parent = -1 for none)";
    return false;
  }
  const std::array<const char *, kBoneCount> name_by_joint = out.bone_name;
  // Depth-first from the root, children in joint order: parents precede children, and a joint
  // that is never reached sits on a cycle.
  std::array<int32_t, kBoneCount> stack{};
  int32_t stack_size = 0;
  int32_t count = 0;
  stack[static_cast<size_t>(stack_size++)] = root;
  while (stack_size > 0) {
    const int32_t j = stack[static_cast<size_t>(--stack_size)];
    const auto bone = static_cast<size_t>(count++);
    out.joint_of_bone[bone] = static_cast<gk_joint>(j);
    out.bone_of_joint[static_cast<size_t>(j)] = static_cast<int32_t>(bone);
    out.bone_name[bone] = name_by_joint[static_cast<size_t>(j)];
    const int32_t p = parent_joint[static_cast<size_t>(j)];
    out.parent_of_bone[bone] = p == -1 ? -1 : out.bone_of_joint[static_cast<size_t>(p)];
    for (int32_t c = kBoneCount - 1; c >= 0; --c) {  // pushed in reverse: visited in order
      if (c != root && parent_joint[static_cast<size_t>(c)] == j) {
        stack[static_cast<size_t>(stack_size++)] = c;
      }
    }
  }
  if (count != kBoneCount) {
    error = "GloveKit: " + std::to_string(kBoneCount - count) +
            " joints are not connected to the root '" + name_by_joint[static_cast<size_t>(root)] +
            "' (gk_joint_parent has a cycle)";
    return false;
  }
  return true;
}

/// One solved pose of one hand, as Live Link's animation role wants it.
struct HandBoneTransforms {
  gk_side side = GK_SIDE_LEFT;
  uint64_t index = 0;  ///< gk_hand_pose::index.
  int64_t t_ns = 0;    ///< gk_hand_pose::t_ns: sample time on the host clock (gk_now_ns()).
  uint32_t flags = 0;  ///< gk_hand_pose::flags.
  /// Per bone (HandSkeleton order): T_parent_from_bone, Unreal axes, centimetres; for the root,
  /// T_component_from_root, the component's origin being the body origin (midway between the
  /// shoulders).
  std::array<Transform, kBoneCount> parent_from_bone_cm{};
  /// Per bone: T_component_from_bone, Unreal axes, centimetres.
  std::array<Transform, kBoneCount> component_from_bone_cm{};
  std::array<uint8_t, kBoneCount> valid{};  ///< gk_joint_pose::valid per bone.
};

/// T_body_from_joint of one joint, metres, as the SDK reports it.
inline Transform body_transform_m(const gk_joint_pose &joint) {
  return Transform{normalized(Quat{joint.orientation[0], joint.orientation[1], joint.orientation[2],
                                   joint.orientation[3]}),
                   Vec3{joint.position_m[0], joint.position_m[1], joint.position_m[2]}};
}

/// Converts a pose into bone transforms. No allocation: called on the stream thread per frame.
inline void to_bone_transforms(const HandSkeleton &skeleton, const gk_hand_pose &pose,
                               HandBoneTransforms &out) {
  out.side = pose.side;
  out.index = pose.index;
  out.t_ns = pose.t_ns;
  out.flags = pose.flags;
  for (size_t b = 0; b < static_cast<size_t>(kBoneCount); ++b) {
    const gk_joint_pose &joint = pose.joints[skeleton.joint_of_bone[b]];
    out.component_from_bone_cm[b] = to_unreal_transform_cm(body_transform_m(joint));
    out.valid[b] = joint.valid != 0 ? 1 : 0;
  }
  for (size_t b = 0; b < static_cast<size_t>(kBoneCount); ++b) {
    const int32_t parent = skeleton.parent_of_bone[b];
    out.parent_from_bone_cm[b] =
        parent < 0 ? out.component_from_bone_cm[b]
                   : relative(out.component_from_bone_cm[static_cast<size_t>(parent)],
                              out.component_from_bone_cm[b]);
  }
}

/// Whether the loaded library can serve a plugin built against this header: the same major
/// version, and at least the header's version (glovekit.h, gk_version()).
/// @return true; false with @p error naming both versions.
inline bool library_version_compatible(uint32_t library_version, std::string &error) {
  if (GK_VERSION_MAJOR_OF(library_version) == GK_VERSION_MAJOR_OF(GK_VERSION) &&
      library_version >= GK_VERSION) {
    return true;
  }
  auto text = [](uint32_t v) {
    return std::to_string(GK_VERSION_MAJOR_OF(v)) + "." + std::to_string(GK_VERSION_MINOR_OF(v)) +
           "." + std::to_string(GK_VERSION_PATCH_OF(v));
  };
  error = "GloveKit: the loaded libglovekit is version " + text(library_version) +
          ", the plugin was built against " + text(GK_VERSION) + " (needs the same major version " +
          "and at least that minor version): install the matching library";
  return false;
}

}  // namespace gk::unreal
