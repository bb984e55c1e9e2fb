// SPDX-License-Identifier: Apache-2.0
// No heap allocation per pose on the plugin's stream path (DESIGN.md "Quality habits"): the
// conversion into bone transforms and the sink call, counted together with the library's own
// per-frame work on the stream thread. (Live Link's frame structs, built by the engine-side sink,
// allocate by design; they are not part of this path.)
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <string>
#include <thread>

#include "GloveKitStream.h"
#include "support/alloc_counter.hpp"

namespace {

std::atomic<uint64_t> g_poses{0};
std::atomic<double> g_checksum{0.0};

bool wait_for_poses(uint64_t count) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (g_poses.load() < count) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

TEST(UnrealAllocations, NoneWhilePosesAreConvertedAndHandedToTheSink) {
  gk::unreal::DeviceStream stream;
  gk::unreal::StreamOptions options;
  options.uri = "sim://?realtime=0&side=right&seed=5";
  std::string error;
  ASSERT_TRUE(stream.open(
      options,
      [](const gk_hand_pose &, const gk::unreal::HandBoneTransforms &bones) {
        // Reads what the engine-side sink reads.
        g_checksum.store(bones.parent_from_bone_cm[gk::unreal::kBoneCount - 1].translation.x);
        g_poses.fetch_add(1);
      },
      error))
      << error;
  ASSERT_TRUE(wait_for_poses(50)) << stream.status_text();  // calibrated and warmed up
  const long before = gk::test::allocations_total();        // every thread: the stream thread too
  const uint64_t from = g_poses.load();
  ASSERT_TRUE(wait_for_poses(from + 1000));
  const long allocations = gk::test::allocations_total() - before;
  const uint64_t poses = g_poses.load() - from;
  EXPECT_EQ(allocations, 0) << "heap allocations during " << poses << " poses";
  EXPECT_TRUE(std::isfinite(g_checksum.load()));
}

}  // namespace
