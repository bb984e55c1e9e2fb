// SPDX-License-Identifier: Apache-2.0
// The skeleton the plugin publishes (GloveKitSkeleton.h), built from the real library's
// gk_joint_name() / gk_joint_parent(), and the conversion of a pose into bone transforms.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <set>
#include <string>

#include "GloveKitSkeleton.h"

namespace {

using gk::unreal::HandSkeleton;
using gk::unreal::kBoneCount;
using gk::unreal::Quat;
using gk::unreal::Transform;
using gk::unreal::Vec3;

HandSkeleton built() {
  HandSkeleton s;
  std::string error;
  EXPECT_TRUE(gk::unreal::build_hand_skeleton(s, error)) << error;
  return s;
}

TEST(UnrealSkeleton, EveryJointOfTheCApiIsABoneWithItsNameAndParent) {
  const HandSkeleton s = built();
  EXPECT_EQ(kBoneCount, GK_JOINT_COUNT);
  std::set<int> joints;
  for (int b = 0; b < kBoneCount; ++b) {
    const gk_joint j = s.joint_of_bone[static_cast<size_t>(b)];
    joints.insert(j);
    EXPECT_EQ(s.bone_of_joint[static_cast<size_t>(j)], b);
    EXPECT_STREQ(s.bone_name[static_cast<size_t>(b)], gk_joint_name(j));
    const int32_t parent_bone = s.parent_of_bone[static_cast<size_t>(b)];
    if (gk_joint_parent(j) == -1) {
      EXPECT_EQ(parent_bone, -1) << gk_joint_name(j);
    } else {
      ASSERT_GE(parent_bone, 0) << gk_joint_name(j);
      EXPECT_EQ(s.joint_of_bone[static_cast<size_t>(parent_bone)], gk_joint_parent(j))
          << gk_joint_name(j);
    }
  }
  EXPECT_EQ(joints.size(), static_cast<size_t>(GK_JOINT_COUNT));
}

TEST(UnrealSkeleton, TheRootComesFirstAndEveryParentBeforeItsChildren) {
  const HandSkeleton s = built();
  EXPECT_EQ(s.parent_of_bone[0], -1);
  EXPECT_EQ(s.joint_of_bone[0], GK_JOINT_SHOULDER);  // the C API's root
  for (int b = 1; b < kBoneCount; ++b) {
    EXPECT_GE(s.parent_of_bone[static_cast<size_t>(b)], 0);
    EXPECT_LT(s.parent_of_bone[static_cast<size_t>(b)], b);
  }
  // The chain the C API documents: shoulder -> elbow -> wrist -> palm, wrist -> metacarpals.
  auto parent_joint = [&](gk_joint j) {
    return s.joint_of_bone[static_cast<size_t>(
        s.parent_of_bone[static_cast<size_t>(s.bone_of_joint[j])])];
  };
  EXPECT_EQ(parent_joint(GK_JOINT_ELBOW), GK_JOINT_SHOULDER);
  EXPECT_EQ(parent_joint(GK_JOINT_WRIST), GK_JOINT_ELBOW);
  EXPECT_EQ(parent_joint(GK_JOINT_PALM), GK_JOINT_WRIST);
  EXPECT_EQ(parent_joint(GK_JOINT_INDEX_METACARPAL), GK_JOINT_WRIST);
  EXPECT_EQ(parent_joint(GK_JOINT_INDEX_TIP), GK_JOINT_INDEX_DISTAL);
}

// Malformed answers, as a broken or mismatched library could give them.
const char *name_empty_for_3(gk_joint j) { return j == 3 ? "" : gk_joint_name(j); }
const char *name_repeated(gk_joint j) {
  return j == 5 ? gk_joint_name(GK_JOINT_PALM) : gk_joint_name(j);
}
int32_t parent_two_roots(gk_joint j) { return j == GK_JOINT_PALM ? -1 : gk_joint_parent(j); }
int32_t parent_out_of_range(gk_joint j) { return j == GK_JOINT_WRIST ? 99 : gk_joint_parent(j); }
int32_t parent_self(gk_joint j) {
  return j == GK_JOINT_WRIST ? GK_JOINT_WRIST : gk_joint_parent(j);
}
int32_t parent_no_root(gk_joint j) {
  return j == GK_JOINT_SHOULDER ? GK_JOINT_ELBOW : gk_joint_parent(j);
}
int32_t parent_cycle(gk_joint j) {  // index proximal <-> intermediate, cut off from the root
  if (j == GK_JOINT_INDEX_PROXIMAL) return GK_JOINT_INDEX_INTERMEDIATE;
  return gk_joint_parent(j);
}

std::string refusal(gk::unreal::JointNameFn names, gk::unreal::JointParentFn parents) {
  HandSkeleton s;
  std::string error;
  EXPECT_FALSE(gk::unreal::build_hand_skeleton(s, error, names, parents));
  return error;
}

TEST(UnrealSkeleton, MalformedJointAnswersAreRefusedWithAMessage) {
  EXPECT_NE(refusal(name_empty_for_3, gk_joint_parent).find("gk_joint_name(3) is empty"),
            std::string::npos);
  EXPECT_NE(refusal(name_repeated, gk_joint_parent).find("both named 'palm'"), std::string::npos);
  EXPECT_NE(refusal(gk_joint_name, parent_two_roots).find("both have no parent"),
            std::string::npos);
  EXPECT_NE(refusal(gk_joint_name, parent_out_of_range).find("gk_joint_parent(1) = 99"),
            std::string::npos);
  EXPECT_NE(refusal(gk_joint_name, parent_self).find("gk_joint_parent(1) = 1"), std::string::npos);
  EXPECT_NE(refusal(gk_joint_name, parent_no_root).find("no joint is the root"), std::string::npos);
  const std::string cycle = refusal(gk_joint_name, parent_cycle);
  EXPECT_NE(cycle.find("not connected to the root 'shoulder'"), std::string::npos) << cycle;
}

/// A pose with every joint placed and turned at random (the conversion does not care whether it
/// is anatomical).
gk_hand_pose random_pose(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  gk_hand_pose p{};
  p.struct_size = sizeof p;
  p.side = GK_SIDE_RIGHT;
  p.index = 42;
  p.t_ns = 123456789;
  for (gk_joint_pose &j : p.joints) {
    Quat q{u(rng), u(rng), u(rng), u(rng)};
    q = gk::unreal::normalized(q);
    j.orientation[0] = static_cast<float>(q.w);
    j.orientation[1] = static_cast<float>(q.x);
    j.orientation[2] = static_cast<float>(q.y);
    j.orientation[3] = static_cast<float>(q.z);
    for (float &c : j.position_m) c = 0.5f * u(rng);
    j.valid = 1;
  }
  p.joints[GK_JOINT_RING_TIP].valid = 0;
  return p;
}

double distance(const Vec3 &a, const Vec3 &b) {
  return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) +
                   (a.z - b.z) * (a.z - b.z));
}

TEST(UnrealSkeleton, BoneTransformsAreParentRelativeInUnrealCentimetres) {
  const HandSkeleton s = built();
  const gk_hand_pose pose = random_pose(7);
  gk::unreal::HandBoneTransforms bones;
  gk::unreal::to_bone_transforms(s, pose, bones);
  EXPECT_EQ(bones.side, GK_SIDE_RIGHT);
  EXPECT_EQ(bones.index, 42u);
  EXPECT_EQ(bones.t_ns, 123456789);
  for (int b = 0; b < kBoneCount; ++b) {
    const auto bi = static_cast<size_t>(b);
    const gk_joint_pose &joint = pose.joints[s.joint_of_bone[bi]];
    const Transform expected =
        gk::unreal::to_unreal_transform_cm(gk::unreal::body_transform_m(joint));
    const Transform &component = bones.component_from_bone_cm[bi];
    EXPECT_NEAR(component.translation.x, expected.translation.x, 1e-9);
    EXPECT_NEAR(component.translation.y, expected.translation.y, 1e-9);
    EXPECT_NEAR(component.translation.z, expected.translation.z, 1e-9);
    EXPECT_EQ(bones.valid[bi], joint.valid);
    const int32_t parent = s.parent_of_bone[bi];
    // Chaining the parent-relative transform onto the parent gives the bone back...
    const Transform chained =
        parent < 0 ? bones.parent_from_bone_cm[bi]
                   : gk::unreal::compose(bones.component_from_bone_cm[static_cast<size_t>(parent)],
                                         bones.parent_from_bone_cm[bi]);
    EXPECT_NEAR(distance(chained.translation, component.translation), 0.0, 1e-9);
    const double dot =
        chained.rotation.w * component.rotation.w + chained.rotation.x * component.rotation.x +
        chained.rotation.y * component.rotation.y + chained.rotation.z * component.rotation.z;
    EXPECT_NEAR(std::abs(dot), 1.0, 1e-12);
    // ...and the bone's length is the joints' distance in metres times 100.
    if (parent >= 0) {
      const gk_joint_pose &pj = pose.joints[s.joint_of_bone[static_cast<size_t>(parent)]];
      const Vec3 a{joint.position_m[0], joint.position_m[1], joint.position_m[2]};
      const Vec3 c{pj.position_m[0], pj.position_m[1], pj.position_m[2]};
      const Vec3 &t = bones.parent_from_bone_cm[bi].translation;
      EXPECT_NEAR(std::sqrt(t.x * t.x + t.y * t.y + t.z * t.z), 100.0 * distance(a, c), 1e-9);
    }
  }
  EXPECT_EQ(bones.valid[static_cast<size_t>(s.bone_of_joint[GK_JOINT_RING_TIP])], 0);
}

TEST(UnrealSkeleton, AStraightFingerInTheForwardPoseIsAlongEachBonesX) {
  // Forward pose: identity orientations, the index finger pointing forward (-Z in the body).
  // In Unreal each finger bone then sits on its parent's +X (towards the fingertip), in cm.
  const HandSkeleton s = built();
  gk_hand_pose p{};
  p.struct_size = sizeof p;
  for (gk_joint_pose &j : p.joints) j.orientation[0] = 1.0f;
  const gk_joint chain[] = {GK_JOINT_INDEX_PROXIMAL, GK_JOINT_INDEX_INTERMEDIATE,
                            GK_JOINT_INDEX_DISTAL, GK_JOINT_INDEX_TIP};
  const float z_m[] = {-0.60f, -0.65f, -0.68f, -0.70f};
  for (size_t i = 0; i < 4; ++i) {
    p.joints[chain[i]].position_m[0] = 0.25f;
    p.joints[chain[i]].position_m[2] = z_m[i];
  }
  gk::unreal::HandBoneTransforms bones;
  gk::unreal::to_bone_transforms(s, p, bones);
  for (size_t i = 1; i < 4; ++i) {
    const Transform &t = bones.parent_from_bone_cm[static_cast<size_t>(s.bone_of_joint[chain[i]])];
    EXPECT_NEAR(t.translation.x, 100.0 * (z_m[i - 1] - z_m[i]), 1e-4);
    EXPECT_NEAR(t.translation.y, 0.0, 1e-9);
    EXPECT_NEAR(t.translation.z, 0.0, 1e-9);
    EXPECT_NEAR(t.rotation.w, 1.0, 1e-12);
  }
  const Transform &proximal =
      bones.component_from_bone_cm[static_cast<size_t>(s.bone_of_joint[GK_JOINT_INDEX_PROXIMAL])];
  EXPECT_NEAR(proximal.translation.x, 60.0, 1e-4);  // 0.60 m forward
  EXPECT_NEAR(proximal.translation.y, 25.0, 1e-4);  // 0.25 m right
}

TEST(UnrealSkeleton, TheLibraryVersionMustServeTheHeader) {
  std::string error;
  EXPECT_TRUE(gk::unreal::library_version_compatible(gk_version(), error)) << error;
  EXPECT_TRUE(gk::unreal::library_version_compatible(GK_VERSION, error));
  EXPECT_TRUE(gk::unreal::library_version_compatible(
      GK_MAKE_VERSION(GK_VERSION_MAJOR, GK_VERSION_MINOR + 1, 0), error));
  EXPECT_FALSE(
      gk::unreal::library_version_compatible(GK_MAKE_VERSION(GK_VERSION_MAJOR + 1, 0, 0), error));
  EXPECT_NE(error.find(std::to_string(GK_VERSION_MAJOR + 1) + ".0.0"), std::string::npos) << error;
  EXPECT_NE(error.find(std::string("built against ") + std::to_string(GK_VERSION_MAJOR) + "." +
                       std::to_string(GK_VERSION_MINOR)),
            std::string::npos)
      << error;
  if (GK_VERSION_MINOR > 0) {
    EXPECT_FALSE(gk::unreal::library_version_compatible(
        GK_MAKE_VERSION(GK_VERSION_MAJOR, GK_VERSION_MINOR - 1, 0), error));
  }
}

}  // namespace
