// SPDX-License-Identifier: Apache-2.0
// docs/vmc.md "The T-pose, axes and signs" as physical postures: a pose is built from where the
// user's arm and fingers point in the body frame (docs/frames.md), and each VMC bone's rotation is
// checked by where it sends the avatar's bone in Unity's axes. The judge (vmc_judge.py) checks the
// formulas on the simulator's poses; this checks that the formulas mean what the docs say.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <string>

#include "vmc/vmc_sender.hpp"

namespace {

using Vec3 = std::array<double, 3>;

/// q_body_from_joint (w, x, y, z) of the frame whose axes, in body coordinates, are the columns
/// x, y, z (a right-handed orthonormal triple).
std::array<float, 4> quat_from_axes(const Vec3 &x, const Vec3 &y, const Vec3 &z) {
  const double m[3][3] = {{x[0], y[0], z[0]}, {x[1], y[1], z[1]}, {x[2], y[2], z[2]}};
  const double tr = m[0][0] + m[1][1] + m[2][2];
  double w, qx, qy, qz;
  if (tr > 0) {
    const double s = std::sqrt(tr + 1.0) * 2;
    w = 0.25 * s;
    qx = (m[2][1] - m[1][2]) / s;
    qy = (m[0][2] - m[2][0]) / s;
    qz = (m[1][0] - m[0][1]) / s;
  } else if (m[0][0] > m[1][1] && m[0][0] > m[2][2]) {
    const double s = std::sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2;
    w = (m[2][1] - m[1][2]) / s;
    qx = 0.25 * s;
    qy = (m[0][1] + m[1][0]) / s;
    qz = (m[0][2] + m[2][0]) / s;
  } else if (m[1][1] > m[2][2]) {
    const double s = std::sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2;
    w = (m[0][2] - m[2][0]) / s;
    qx = (m[0][1] + m[1][0]) / s;
    qy = 0.25 * s;
    qz = (m[1][2] + m[2][1]) / s;
  } else {
    const double s = std::sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2;
    w = (m[1][0] - m[0][1]) / s;
    qx = (m[0][2] + m[2][0]) / s;
    qy = (m[1][2] + m[2][1]) / s;
    qz = 0.25 * s;
  }
  return {static_cast<float>(w), static_cast<float>(qx), static_cast<float>(qy),
          static_cast<float>(qz)};
}

/// Rotates v by the VMC rotation (x, y, z, w) with Unity's own quaternion product (the matrix is
/// the same as a right-handed one: Unity's AngleAxis(90, forward) * right is up).
Vec3 rotate_xyzw(const float q[4], const Vec3 &v) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  const double m[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                          {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                          {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
  return {m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
          m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
          m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2]};
}

void expect_near(const Vec3 &got, const Vec3 &want, const std::string &what) {
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(got[i], want[i], 1e-6) << what << " axis " << i;
}

/// A pose whose every joint has the frame (x, y, z) and position 0, all valid.
gk_hand_pose uniform_pose(gk_side side, const Vec3 &x, const Vec3 &y, const Vec3 &z) {
  gk_hand_pose p{};
  p.struct_size = sizeof p;
  p.side = side;
  const std::array<float, 4> q = quat_from_axes(x, y, z);
  for (gk_joint_pose &j : p.joints) {
    std::memcpy(j.orientation, q.data(), sizeof j.orientation);
    j.valid = 1;
  }
  return p;
}

const gk::vmc::Bone &bone(const std::array<gk::vmc::Bone, gk::vmc::kBonesPerSide> &bones,
                          const std::string &name) {
  for (const gk::vmc::Bone &b : bones) {
    if (name == b.name) return b;
  }
  ADD_FAILURE() << "no bone " << name;
  return bones[0];
}

bool is_identity(const gk::vmc::Bone &b) {
  return std::abs(std::abs(b.rotation_xyzw[3]) - 1.0f) < 1e-6f;
}

// In the T-pose (each arm out to its side, palm down) every joint frame of the right side has
// +Z (back along the bone) = body -X, +Y (back of the hand) = body +Y; the left side the mirror
// direction along X with the same rule: every local rotation is identity.
TEST(VmcSigns, TheTPoseIsIdentityOnEveryBone) {
  const gk_hand_pose right = uniform_pose(GK_SIDE_RIGHT, {0, 0, 1}, {0, 1, 0}, {-1, 0, 0});
  const gk_hand_pose left = uniform_pose(GK_SIDE_LEFT, {0, 0, -1}, {0, 1, 0}, {1, 0, 0});
  for (const gk_hand_pose *p : {&right, &left}) {
    for (const gk::vmc::Bone &b : gk::vmc::bones_from_pose(*p)) {
      EXPECT_TRUE(b.valid) << b.name;
      EXPECT_TRUE(is_identity(b)) << b.name << " w=" << b.rotation_xyzw[3];
    }
  }
}

// The forward pose (every joint frame = the body frame): the upper arm turns from the side to
// the front; the avatar's arm, along Unity +X (right) or -X (left) in the T-pose, points forward,
// Unity +Z. Everything below the upper arm is straight: identity.
TEST(VmcSigns, TheForwardPosePointsTheArmsForwardInUnityPlusZ) {
  for (gk_side side : {GK_SIDE_RIGHT, GK_SIDE_LEFT}) {
    const auto bones =
        gk::vmc::bones_from_pose(uniform_pose(side, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}));
    const bool r = side == GK_SIDE_RIGHT;
    const gk::vmc::Bone &upper = bone(bones, r ? "RightUpperArm" : "LeftUpperArm");
    expect_near(rotate_xyzw(upper.rotation_xyzw, {r ? 1.0 : -1.0, 0, 0}), {0, 0, 1},
                std::string(upper.name) + " arm direction");
    // The palm stays down.
    expect_near(rotate_xyzw(upper.rotation_xyzw, {0, -1, 0}), {0, -1, 0}, "palm normal");
    for (const gk::vmc::Bone &b : bones) {
      if (&b != &upper) {
        EXPECT_TRUE(is_identity(b)) << b.name;
      }
    }
  }
}

// The N-pose of docs/frames.md (arms hanging, palms facing the thighs): right side +Z = body +Y,
// +Y = body +X, +X = body +Z; left side +Z = body +Y, +Y = body -X, +X = body -Z. The avatar's arm
// hangs (Unity -Y) with its palm towards the body's midline.
TEST(VmcSigns, TheNPoseHangsTheArmsDownWithPalmsInwards) {
  const auto right =
      gk::vmc::bones_from_pose(uniform_pose(GK_SIDE_RIGHT, {0, 0, 1}, {1, 0, 0}, {0, 1, 0}));
  const gk::vmc::Bone &ru = bone(right, "RightUpperArm");
  expect_near(rotate_xyzw(ru.rotation_xyzw, {1, 0, 0}), {0, -1, 0}, "right arm");
  expect_near(rotate_xyzw(ru.rotation_xyzw, {0, -1, 0}), {-1, 0, 0}, "right palm");
  const auto left =
      gk::vmc::bones_from_pose(uniform_pose(GK_SIDE_LEFT, {0, 0, -1}, {-1, 0, 0}, {0, 1, 0}));
  const gk::vmc::Bone &lu = bone(left, "LeftUpperArm");
  expect_near(rotate_xyzw(lu.rotation_xyzw, {-1, 0, 0}), {0, -1, 0}, "left arm");
  expect_near(rotate_xyzw(lu.rotation_xyzw, {0, -1, 0}), {1, 0, 0}, "left palm");
}

// A fist in the forward pose: the index finger's proximal phalanx flexed 90 degrees points down
// (body -Y), its back of the finger forward (+Y axis = body -Z), so +Z (back along the bone) =
// body +Y. In the avatar (T-pose hand along Unity +X for the right, -X for the left) the finger
// bone turns from along the hand to down, Unity -Y: a curl.
TEST(VmcSigns, AFlexedFingerCurlsTowardsThePalm) {
  for (gk_side side : {GK_SIDE_RIGHT, GK_SIDE_LEFT}) {
    gk_hand_pose p = uniform_pose(side, {1, 0, 0}, {0, 1, 0}, {0, 0, 1});
    const std::array<float, 4> flexed = quat_from_axes({1, 0, 0}, {0, 0, -1}, {0, 1, 0});
    std::memcpy(p.joints[GK_JOINT_INDEX_PROXIMAL].orientation, flexed.data(), sizeof flexed);
    const auto bones = gk::vmc::bones_from_pose(p);
    const bool r = side == GK_SIDE_RIGHT;
    const gk::vmc::Bone &prox = bone(bones, r ? "RightIndexProximal" : "LeftIndexProximal");
    expect_near(rotate_xyzw(prox.rotation_xyzw, {r ? 1.0 : -1.0, 0, 0}), {0, -1, 0},
                std::string(prox.name));
    // The intermediate joint kept the forward-pose frame (it points forward while its parent
    // points down): relative to the proximal phalanx it is bent back by 90 degrees.
    const gk::vmc::Bone &mid = bone(bones, r ? "RightIndexIntermediate" : "LeftIndexIntermediate");
    expect_near(rotate_xyzw(mid.rotation_xyzw, {0, -1, 0}), {r ? 1.0 : -1.0, 0, 0},
                std::string(mid.name));
    EXPECT_TRUE(is_identity(bone(bones, r ? "RightMiddleProximal" : "LeftMiddleProximal")));
  }
}

// Positions: the offset from the parent bone as it lies in the T-pose, Unity axes. In the forward
// pose with the elbow 0.3 m in front of the shoulder, the lower arm sits 0.3 m out along the
// avatar's arm (Unity +X right, -X left); the upper arm at the shoulder's body position with Z
// reversed.
TEST(VmcSigns, PositionsAreOffsetsAlongTheTPoseArm) {
  for (gk_side side : {GK_SIDE_RIGHT, GK_SIDE_LEFT}) {
    gk_hand_pose p = uniform_pose(side, {1, 0, 0}, {0, 1, 0}, {0, 0, 1});
    const float sx = side == GK_SIDE_RIGHT ? 0.18f : -0.18f;
    const float shoulder[3] = {sx, 0.0f, 0.02f};
    const float elbow[3] = {sx, 0.0f, 0.02f - 0.3f};
    std::memcpy(p.joints[GK_JOINT_SHOULDER].position_m, shoulder, sizeof shoulder);
    std::memcpy(p.joints[GK_JOINT_ELBOW].position_m, elbow, sizeof elbow);
    const auto bones = gk::vmc::bones_from_pose(p);
    const bool r = side == GK_SIDE_RIGHT;
    const gk::vmc::Bone &upper = bone(bones, r ? "RightUpperArm" : "LeftUpperArm");
    const gk::vmc::Bone &lower = bone(bones, r ? "RightLowerArm" : "LeftLowerArm");
    expect_near({upper.position_m[0], upper.position_m[1], upper.position_m[2]}, {sx, 0, -0.02f},
                "upper arm position");
    expect_near({lower.position_m[0], lower.position_m[1], lower.position_m[2]},
                {r ? 0.3 : -0.3, 0, 0}, "lower arm position");
  }
}

TEST(VmcSigns, AnInvalidJointIsNotSentAndNeitherAreItsChildrenRelativeToIt) {
  gk_hand_pose p = uniform_pose(GK_SIDE_RIGHT, {1, 0, 0}, {0, 1, 0}, {0, 0, 1});
  p.joints[GK_JOINT_RING_INTERMEDIATE].valid = 0;
  const auto bones = gk::vmc::bones_from_pose(p);
  EXPECT_FALSE(bone(bones, "RightRingIntermediate").valid);
  EXPECT_FALSE(bone(bones, "RightRingDistal").valid);  // its parent's rotation is unknown
  EXPECT_TRUE(bone(bones, "RightRingProximal").valid);
  EXPECT_TRUE(bone(bones, "RightLittleDistal").valid);
}

TEST(VmcSigns, BoneNamesAreUnitysHumanBodyBones) {
  EXPECT_STREQ(gk::vmc::bone_name(GK_SIDE_LEFT, 0), "LeftUpperArm");
  EXPECT_STREQ(gk::vmc::bone_name(GK_SIDE_RIGHT, 5), "RightThumbDistal");
  EXPECT_STREQ(gk::vmc::bone_name(GK_SIDE_LEFT, 6), "LeftIndexProximal");
  EXPECT_STREQ(gk::vmc::bone_name(GK_SIDE_RIGHT, 17), "RightLittleDistal");
  EXPECT_STREQ(gk::vmc::bone_name(GK_SIDE_RIGHT, 18), "");
  EXPECT_STREQ(gk::vmc::bone_name(GK_SIDE_RIGHT, -1), "");
}

TEST(VmcTargets, ParseAcceptsHostPortAndRefusesTheRestWithAReason) {
  std::string error;
  auto t = gk::vmc::parse_target("studio-pc:39539", &error);
  ASSERT_TRUE(t.has_value()) << error;
  EXPECT_EQ(t->host, "studio-pc");
  EXPECT_EQ(t->port, 39539);
  EXPECT_EQ(t->text(), "studio-pc:39539");
  t = gk::vmc::parse_target("[fd00::2]:9", &error);
  ASSERT_TRUE(t.has_value()) << error;
  EXPECT_EQ(t->host, "fd00::2");
  EXPECT_EQ(t->text(), "[fd00::2]:9");
  for (const char *bad : {"", "host", "host:", ":1", "host:0", "host:65536", "host:-1", "host:1x",
                          "::1:9", "[::1", "[::1]9", "[]:9"}) {
    error.clear();
    EXPECT_FALSE(gk::vmc::parse_target(bad, &error).has_value()) << bad;
    EXPECT_NE(error.find(std::string("'") + bad + "'"), std::string::npos) << error;
  }
  EXPECT_EQ(gk::vmc::Sender::create({}, &error), nullptr);
  EXPECT_NE(error.find("no target"), std::string::npos) << error;
  EXPECT_EQ(gk::vmc::Sender::create({"127.0.0.1:9", "[::1]:9"}, &error), nullptr);
  EXPECT_NE(error.find("IPv6 is not supported"), std::string::npos) << error;
}

}  // namespace
