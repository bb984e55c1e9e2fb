// SPDX-License-Identifier: Apache-2.0
// The plugin's device stream (GloveKitStream.h) against the real libglovekit and the simulated
// gloves: the pose calibration it starts, live poses converted to Unreal's frame, the status the
// Live Link panel shows, and the refusals.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "GloveKitStream.h"

namespace {

using gk::unreal::DeviceStream;
using gk::unreal::HandBoneTransforms;
using gk::unreal::kBoneCount;
using gk::unreal::StreamOptions;
using gk::unreal::Transform;
using gk::unreal::Vec3;

/// What the sink saw: the raw poses and their conversions, a fixed number of them.
struct Collected {
  explicit Collected(size_t count) : wanted(count) {
    raw.reserve(wanted);
    bones.reserve(wanted);
  }
  void add(const gk_hand_pose &p, const HandBoneTransforms &b) {
    std::lock_guard<std::mutex> lock(mutex);
    ++calls;
    if (raw.size() < wanted) {
      raw.push_back(p);
      bones.push_back(b);
      if (raw.size() == wanted) cv.notify_all();
    }
  }
  bool wait(std::chrono::seconds timeout) {
    std::unique_lock<std::mutex> lock(mutex);
    return cv.wait_for(lock, timeout, [&] { return raw.size() == wanted; });
  }
  size_t wanted;
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<gk_hand_pose> raw;
  std::vector<HandBoneTransforms> bones;
  size_t calls = 0;
};

bool wait_until(const std::function<bool()> &done, std::chrono::seconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return done();
}

double length(const Vec3 &v) { return std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z); }

TEST(UnrealLive, SimulatedPosesArriveConvertedWithTheirBoneLengthsAndParents) {
  Collected got(60);
  DeviceStream stream;
  StreamOptions options;
  // No stored calibration (GLOVEKIT_CONFIG_DIR is empty for tests): the stream starts the pose
  // calibration, which the simulator's default motion goes through.
  options.uri = "sim://?realtime=0&side=right&seed=5";
  std::string error;
  ASSERT_TRUE(stream.open(
      options, [&](const gk_hand_pose &p, const HandBoneTransforms &b) { got.add(p, b); }, error))
      << error;
  EXPECT_TRUE(stream.has_side(GK_SIDE_RIGHT));
  EXPECT_FALSE(stream.has_side(GK_SIDE_LEFT));
  ASSERT_TRUE(got.wait(std::chrono::seconds(60))) << stream.status_text();

  const gk::unreal::HandSkeleton &s = stream.skeleton();
  // Parents as the C API says.
  for (int b = 0; b < kBoneCount; ++b) {
    const gk_joint j = s.joint_of_bone[static_cast<size_t>(b)];
    const int32_t parent = gk_joint_parent(j);
    EXPECT_EQ(s.parent_of_bone[static_cast<size_t>(b)],
              parent < 0 ? -1 : s.bone_of_joint[static_cast<size_t>(parent)]);
  }
  uint64_t last_index = 0;
  for (size_t f = 0; f < got.raw.size(); ++f) {
    const gk_hand_pose &raw = got.raw[f];
    const HandBoneTransforms &bones = got.bones[f];
    EXPECT_EQ(bones.side, GK_SIDE_RIGHT);
    EXPECT_EQ(bones.index, raw.index);
    EXPECT_GT(raw.index, last_index);
    last_index = raw.index;
    for (int b = 0; b < kBoneCount; ++b) {
      const auto bi = static_cast<size_t>(b);
      const gk_joint_pose &joint = raw.joints[s.joint_of_bone[bi]];
      const Transform &local = bones.parent_from_bone_cm[bi];
      EXPECT_NEAR(std::hypot(std::hypot(local.rotation.w, local.rotation.x),
                             std::hypot(local.rotation.y, local.rotation.z)),
                  1.0, 1e-9);
      // Where the body frame puts the joint, Unreal puts it: +Y right = 100 x, +Z up = 100 y,
      // +X forward = -100 z.
      const Vec3 &c = bones.component_from_bone_cm[bi].translation;
      EXPECT_NEAR(c.y, 100.0 * joint.position_m[0], 1e-4);
      EXPECT_NEAR(c.z, 100.0 * joint.position_m[1], 1e-4);
      EXPECT_NEAR(c.x, -100.0 * joint.position_m[2], 1e-4);
      const int32_t parent = s.parent_of_bone[bi];
      if (parent < 0) continue;
      // Bone lengths: the joints' distance in metres times 100.
      const gk_joint_pose &pj = raw.joints[s.joint_of_bone[static_cast<size_t>(parent)]];
      const double d_m = std::sqrt(std::pow(joint.position_m[0] - pj.position_m[0], 2.0) +
                                   std::pow(joint.position_m[1] - pj.position_m[1], 2.0) +
                                   std::pow(joint.position_m[2] - pj.position_m[2], 2.0));
      EXPECT_NEAR(length(local.translation), 100.0 * d_m, 1e-4) << s.bone_name[bi];
    }
    // Where a joint has one child, the bone between them starts at the joint and runs along its
    // -Z in OpenXR terms (docs/frames.md): in Unreal, along the parent bone's +X, towards the
    // fingertip, as the plugin's README promises.
    for (int b = 0; b < kBoneCount; ++b) {
      const auto bi = static_cast<size_t>(b);
      const int32_t parent = s.parent_of_bone[bi];
      if (parent < 0) continue;
      int children = 0;
      for (int c = 0; c < kBoneCount; ++c)
        children += s.parent_of_bone[static_cast<size_t>(c)] == parent;
      if (children != 1) continue;
      const Vec3 &t = bones.parent_from_bone_cm[bi].translation;
      EXPECT_GT(t.x, 0.0) << s.bone_name[bi];
      EXPECT_NEAR(std::hypot(t.y, t.z), 0.0, 1e-3 * length(t) + 1e-4) << s.bone_name[bi];
    }
    // The right hand is right of the midline: +Y in Unreal.
    EXPECT_GT(
        bones.component_from_bone_cm[static_cast<size_t>(s.bone_of_joint[GK_JOINT_MIDDLE_TIP])]
            .translation.y,
        0.0);
  }
  EXPECT_TRUE(stream.is_valid());
  const std::string status = stream.status_text();
  EXPECT_EQ(status.rfind("Right: streaming, ", 0), 0u) << status;
  EXPECT_NE(status.find(" poses"), std::string::npos) << status;

  stream.close();
  size_t calls_after_close = 0;
  {
    std::lock_guard<std::mutex> lock(got.mutex);
    calls_after_close = got.calls;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::lock_guard<std::mutex> lock(got.mutex);
  EXPECT_EQ(got.calls, calls_after_close);  // no sink call once close() returned
  EXPECT_FALSE(stream.is_valid());
}

TEST(UnrealLive, BothHandsAreStreamedEachOnItsSideOfTheBody) {
  // Two subjects in Live Link: the left hand at -Y (left) in Unreal, the right hand at +Y.
  std::mutex mutex;
  std::array<int, 2> poses{};
  std::array<bool, 2> on_its_side{true, true};
  DeviceStream stream;
  StreamOptions options;
  options.uri = "sim://?realtime=0&seed=5";
  std::string error;
  ASSERT_TRUE(stream.open(
      options,
      [&](const gk_hand_pose &, const HandBoneTransforms &b) {
        const gk::unreal::HandSkeleton &s = stream.skeleton();
        const double y =
            b.component_from_bone_cm[static_cast<size_t>(s.bone_of_joint[GK_JOINT_MIDDLE_TIP])]
                .translation.y;
        std::lock_guard<std::mutex> lock(mutex);
        const auto side = static_cast<size_t>(b.side);
        ++poses[side];
        on_its_side[side] = on_its_side[side] && (b.side == GK_SIDE_LEFT ? y < 0.0 : y > 0.0);
      },
      error))
      << error;
  EXPECT_TRUE(wait_until(
      [&] {
        std::lock_guard<std::mutex> lock(mutex);
        return poses[0] >= 30 && poses[1] >= 30;
      },
      std::chrono::seconds(60)))
      << stream.status_text();
  const std::string status = stream.status_text();
  EXPECT_EQ(status.rfind("Left: streaming, ", 0), 0u) << status;
  EXPECT_NE(status.find("\nRight: streaming, "), std::string::npos) << status;
  stream.close();
  EXPECT_TRUE(on_its_side[GK_SIDE_LEFT]);
  EXPECT_TRUE(on_its_side[GK_SIDE_RIGHT]);
}

TEST(UnrealLive, APoseAtARequestedTimeIsConvertedAndNoneBeyondTheLimit) {
  // What the source's Update() pushes at Live Link's evaluation time (gk_device_get_pose_at).
  Collected got(20);
  DeviceStream stream;
  StreamOptions options;
  options.uri = "sim://?realtime=0&side=right&seed=6";
  std::string error;
  ASSERT_TRUE(stream.open(
      options, [&](const gk_hand_pose &p, const HandBoneTransforms &b) { got.add(p, b); }, error))
      << error;
  gk_hand_pose raw = GK_HAND_POSE_INIT;
  HandBoneTransforms bones;
  EXPECT_FALSE(stream.pose_at(GK_SIDE_LEFT, gk_now_ns(), raw, bones)) << "no left glove";
  ASSERT_TRUE(got.wait(std::chrono::seconds(60))) << stream.status_text();
  gk_hand_pose newest;
  {
    std::lock_guard<std::mutex> lock(got.mutex);
    newest = got.raw.back();  // a pose solved since the calibration: in the history
  }
  const int64_t t_ns = newest.t_ns + 20'000'000;  // ahead of it unless newer frames came meanwhile
  ASSERT_TRUE(stream.pose_at(GK_SIDE_RIGHT, t_ns, raw, bones));
  EXPECT_EQ(raw.t_ns, t_ns);
  EXPECT_EQ(bones.t_ns, t_ns);
  EXPECT_EQ(bones.side, GK_SIDE_RIGHT);
  EXPECT_NE(raw.flags & (GK_POSE_FLAG_INTERPOLATED | GK_POSE_FLAG_PREDICTED), 0u);
  for (const gk::unreal::Transform &t : bones.parent_from_bone_cm) {
    EXPECT_NEAR(
        std::hypot(std::hypot(t.rotation.w, t.rotation.x), std::hypot(t.rotation.y, t.rotation.z)),
        1.0, 1e-6);
  }
  stream.close();
  EXPECT_FALSE(stream.pose_at(GK_SIDE_RIGHT, t_ns, raw, bones)) << "closed";
}

TEST(UnrealLive, ABadUriIsRefusedWithTheLibrarysReason) {
  DeviceStream stream;
  StreamOptions options;
  options.uri = "sim://?rate=fast";
  std::string error;
  EXPECT_FALSE(stream.open(options, nullptr, error));
  EXPECT_NE(error.find("could not open 'sim://?rate=fast'"), std::string::npos) << error;
  // ...and the library's own words, naming the parameter.
  EXPECT_NE(error.find("'fast' is not a valid number for 'rate'"), std::string::npos) << error;
  EXPECT_EQ(stream.status_text(), error);
  EXPECT_FALSE(stream.is_open());
  EXPECT_FALSE(stream.is_valid());

  options.uri = "nosuchscheme://x";
  EXPECT_FALSE(stream.open(options, nullptr, error));
  EXPECT_NE(error.find("nosuchscheme://x"), std::string::npos) << error;
  EXPECT_EQ(gk_is_initialized(), 0);  // every failed open undoes its gk_init()
}

TEST(UnrealLive, TheStatusSaysWhatTheUserMustDo) {
  {
    DeviceStream stream;
    StreamOptions options;
    options.uri =
        "sim://?realtime=0&side=left&motion=rest&wearer=0";  // never holds the second pose
    std::string error;
    ASSERT_TRUE(stream.open(options, nullptr, error)) << error;
    EXPECT_TRUE(wait_until(
        [&] { return stream.status_text().find("Left: pose calibration: hold the") == 0; },
        std::chrono::seconds(10)))
        << stream.status_text();
  }
  {
    DeviceStream stream;
    StreamOptions options;
    options.uri = "sim://?realtime=0&side=left&motion=rest&wearer=0";
    options.auto_pose_calibration = false;
    std::string error;
    ASSERT_TRUE(stream.open(options, nullptr, error)) << error;
    EXPECT_TRUE(wait_until(
        [&] { return stream.status_text().find("Left: streaming, no pose calibration") == 0; },
        std::chrono::seconds(10)))
        << stream.status_text();
    // Re-centre turns a pose calibration's body frame: without one it says what to do.
    float turned_rad = 1.0f;
    EXPECT_FALSE(stream.recenter(turned_rad, error));
    EXPECT_NE(error.find("gk_device_recenter failed"), std::string::npos) << error;
    EXPECT_NE(error.find("no pose calibration yet"), std::string::npos) << error;
  }
  {
    DeviceStream closed;
    float turned_rad = 0.0f;
    std::string error;
    EXPECT_FALSE(closed.recenter(turned_rad, error));
    EXPECT_EQ(error, "GloveKit: re-centre: no device is open");
  }
}

TEST(UnrealLive, AFiniteStreamEndsAndTheSourceIsNoLongerValid) {
  DeviceStream stream;
  StreamOptions options;
  options.uri = "sim://?realtime=0&side=right&frames=20";
  std::string error;
  ASSERT_TRUE(stream.open(options, nullptr, error)) << error;
  EXPECT_TRUE(wait_until([&] { return !stream.is_valid(); }, std::chrono::seconds(10)))
      << stream.status_text();
  EXPECT_NE(stream.status_text().find("Right: stream ended"), std::string::npos)
      << stream.status_text();
}

}  // namespace
