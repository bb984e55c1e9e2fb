// SPDX-License-Identifier: Apache-2.0
// The gesture tracker's per-pose path allocates nothing (STYLE.md practice 8): its own program,
// because it replaces the global allocator to count.
#include <gtest/gtest.h>

#include "gestures/gestures.hpp"
#include "skeleton/model.hpp"
#include "support/alloc_counter.hpp"

namespace {

TEST(GesturesAlloc, UpdateAllocatesNothing) {
  const gk::skeleton::Model model = gk::skeleton::Model::build(gk::skeleton::Side::Left);
  gk::skeleton::Data data;
  gk::skeleton::JointAngles q = gk::skeleton::JointAngles::forward_pose();
  gk::gestures::Tracker tracker;
  gk::gestures::HandGestures g;
  gk::gestures::Events events;
  int event_count = 0;
  const long before = gk::test::allocations_this_thread();
  for (int i = 0; i < 200; ++i) {
    // Fingers closing and opening: grab events on the way, pinch strengths changing.
    const double flex = 1.4 * (i % 50) / 49.0;
    const auto first = static_cast<std::size_t>(gk::skeleton::Dof::IndexMcpFlexion);
    for (std::size_t d = first; d < gk::skeleton::kDofCount; ++d) {
      q.rad[d] = (d - first) % 4 == 1 ? 0.0 : flex;  // abduction slots stay 0
    }
    gk::skeleton::forward_kinematics(model, q, data);
    tracker.update(gk::gestures::joints_from(gk::skeleton::Side::Left, data), g, events);
    event_count += events.count;
  }
  EXPECT_EQ(gk::test::allocations_this_thread() - before, 0);
  EXPECT_GT(event_count, 0);  // the path that reports events ran
}

}  // namespace
