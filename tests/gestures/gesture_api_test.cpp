// SPDX-License-Identifier: Apache-2.0
// The gesture tracker through the C API: a true pose of the simulator in, gestures and events
// out; every bad argument refused with a message and nothing changed.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace {

std::string last_error() { return gk_last_error_message(); }

// The simulator's true pose of the right hand at its first frame (the rest motion), as a
// gk_hand_pose.
gk_hand_pose true_pose() {
  gk_hand_pose pose = GK_HAND_POSE_INIT;
  gk_sim *sim = nullptr;
  EXPECT_EQ(gk_sim_open(&sim, "sim://?seed=3&motion=rest&side=right"), GK_OK) << last_error();
  std::vector<std::uint8_t> buffer(4096);
  std::uint32_t len = 0;
  EXPECT_EQ(gk_sim_hello(sim, GK_SIDE_RIGHT, buffer.data(), 4096, &len), GK_OK);
  auto truth = std::make_unique<gk_sim_truth>();
  truth->struct_size = sizeof(gk_sim_truth);
  EXPECT_EQ(gk_sim_next_frame(sim, GK_SIDE_RIGHT, buffer.data(), 4096, &len, truth.get()), GK_OK);
  gk_sim_close(sim);
  pose.side = GK_SIDE_RIGHT;
  pose.index = 1;
  pose.t_ns = 1000;
  std::memcpy(pose.joints, truth->joints, sizeof pose.joints);
  return pose;
}

struct Seen {
  std::vector<gk_gesture_event> events;
  gk_result nested = GK_OK;
};

void record(gk_gesture_tracker *tracker, const gk_gesture_event *event, void *payload) {
  auto &seen = *static_cast<Seen *>(payload);
  seen.events.push_back(*event);
  gk_hand_gestures g = GK_HAND_GESTURES_INIT;
  gk_hand_pose pose = GK_HAND_POSE_INIT;
  seen.nested = gk_gesture_tracker_update(tracker, &g, &pose);  // refused: inside the callback
}

class GestureApi : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(gk_gesture_tracker_create(&tracker_, nullptr), GK_OK) << last_error();
  }
  void TearDown() override { EXPECT_EQ(gk_gesture_tracker_destroy(tracker_), GK_OK); }
  gk_gesture_tracker *tracker_ = nullptr;
};

TEST_F(GestureApi, DefaultsAreTheInitMacro) {
  gk_gesture_params p{};
  p.struct_size = sizeof p;
  ASSERT_EQ(gk_gesture_tracker_get_params(tracker_, &p), GK_OK);
  const gk_gesture_params init = GK_GESTURE_PARAMS_INIT;
  EXPECT_EQ(std::memcmp(&p, &init, sizeof p), 0);
}

TEST_F(GestureApi, APoseGivesGesturesAndAPinchGivesEvents) {
  gk_hand_pose pose = true_pose();
  Seen seen;
  ASSERT_EQ(gk_gesture_tracker_set_callback(tracker_, record, &seen), GK_OK);
  gk_hand_gestures g = GK_HAND_GESTURES_INIT;
  ASSERT_EQ(gk_gesture_tracker_update(tracker_, &g, &pose), GK_OK) << last_error();
  EXPECT_EQ(g.side, GK_SIDE_RIGHT);
  EXPECT_EQ(g.index, 1u);
  EXPECT_EQ(g.t_ns, 1000);
  EXPECT_EQ(g.flags,
            static_cast<std::uint32_t>(GK_GESTURE_FLAG_COMPUTED | GK_GESTURE_FLAG_AIM_VALID));
  EXPECT_EQ(g.pinch_valid, 0xFu);
  EXPECT_EQ(g.digit_valid, 0x1Fu);
  EXPECT_EQ(g.aim.valid, 1u);
  for (int d = 0; d < GK_DIGIT_COUNT; ++d) {
    EXPECT_GE(g.curl[d], 0.0f);
    EXPECT_LE(g.curl[d], 1.0f);
  }
  // The rest pose: fingers slightly bent (the script's 0.25, 0.35, 0.2 rad), no pinch, no grab.
  EXPECT_GT(g.curl[1], 0.1f);
  EXPECT_LT(g.curl[1], 0.25f);
  EXPECT_EQ(g.grab_strength, 0.0f);
  EXPECT_TRUE(seen.events.empty());

  // The thumb tip onto the ring tip: that pinch begins, once.
  gk_hand_pose pinch = pose;
  std::memcpy(pinch.joints[GK_JOINT_THUMB_TIP].position_m,
              pose.joints[GK_JOINT_RING_TIP].position_m, sizeof(float) * 3);
  pinch.index = 2;
  ASSERT_EQ(gk_gesture_tracker_update(tracker_, &g, &pinch), GK_OK);
  EXPECT_EQ(g.pinch_strength[2], 1.0f);
  EXPECT_LT(g.pinch_gap_m[2], 0.0f);
  EXPECT_TRUE(g.flags & GK_GESTURE_FLAG_RING_PINCHING);
  // The ring pinch begins, once; the thumb tip now also lies near the neighbouring tips, whose
  // pinches may begin with it.
  ASSERT_GE(seen.events.size(), 1u);
  int ring_begins = 0;
  for (const gk_gesture_event &e : seen.events) {
    EXPECT_EQ(e.kind, GK_GESTURE_EVENT_PINCH_BEGIN);
    EXPECT_EQ(e.side, GK_SIDE_RIGHT);
    EXPECT_EQ(e.index, 2u);
    EXPECT_TRUE(g.flags & (GK_GESTURE_FLAG_INDEX_PINCHING << e.finger));
    ring_begins += e.finger == 2 ? 1 : 0;
  }
  EXPECT_EQ(ring_begins, 1);
  EXPECT_EQ(seen.nested, GK_ERROR_BAD_STATE);
  const std::size_t begins = seen.events.size();
  ASSERT_EQ(gk_gesture_tracker_update(tracker_, &g, &pinch), GK_OK);
  EXPECT_EQ(seen.events.size(), begins);  // held: no second begin

  // An invalid thumb tip holds the pinches; the open hand ends each of them.
  gk_hand_pose invalid = pose;
  invalid.joints[GK_JOINT_THUMB_TIP].valid = 0;
  ASSERT_EQ(gk_gesture_tracker_update(tracker_, &g, &invalid), GK_OK);
  EXPECT_TRUE(g.flags & GK_GESTURE_FLAG_RING_PINCHING);
  EXPECT_EQ(g.pinch_valid, 0u);
  EXPECT_EQ(seen.events.size(), begins);
  ASSERT_EQ(gk_gesture_tracker_update(tracker_, &g, &pose), GK_OK);
  ASSERT_EQ(seen.events.size(), 2 * begins);
  for (std::size_t i = begins; i < seen.events.size(); ++i) {
    EXPECT_EQ(seen.events[i].kind, GK_GESTURE_EVENT_PINCH_END);
  }
  EXPECT_EQ(g.flags & 0x3Cu, 0u);
}

TEST_F(GestureApi, ThresholdsAreSettableAndBadOnesRefused) {
  gk_gesture_params p = GK_GESTURE_PARAMS_INIT;
  p.pinch_open_gap_m = 0.08f;
  ASSERT_EQ(gk_gesture_tracker_set_params(tracker_, &p), GK_OK) << last_error();
  gk_gesture_params bad = p;
  bad.pinch_end_strength = 0.9f;  // not below begin
  EXPECT_EQ(gk_gesture_tracker_set_params(tracker_, &bad), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("pinch_end_strength"), std::string::npos) << last_error();
  bad = p;
  bad.grab_closed_curl = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(gk_gesture_tracker_set_params(tracker_, &bad), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("grab_closed_curl"), std::string::npos) << last_error();
  // The documented edges, typed as the C floats they are (0.2f lies above 0.2, -0.05f below
  // -0.05), are accepted.
  gk_gesture_params edge = p;
  edge.pinch_open_gap_m = 0.2f;
  edge.pinch_closed_gap_m = -0.05f;
  EXPECT_EQ(gk_gesture_tracker_set_params(tracker_, &edge), GK_OK) << last_error();
  edge.pinch_closed_gap_m = -0.051f;
  EXPECT_EQ(gk_gesture_tracker_set_params(tracker_, &edge), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("pinch_closed_gap_m"), std::string::npos) << last_error();
  ASSERT_EQ(gk_gesture_tracker_set_params(tracker_, &p), GK_OK) << last_error();
  bad = p;
  bad.struct_size = 8;
  EXPECT_EQ(gk_gesture_tracker_set_params(tracker_, &bad), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("struct_size is 8"), std::string::npos) << last_error();
  EXPECT_EQ(gk_gesture_tracker_set_params(tracker_, nullptr), GK_ERROR_INVALID_ARGUMENT);
  gk_gesture_params now{};
  now.struct_size = sizeof now;
  ASSERT_EQ(gk_gesture_tracker_get_params(tracker_, &now), GK_OK);
  EXPECT_EQ(now.pinch_open_gap_m, 0.08f);  // the last good ones stay
  EXPECT_EQ(now.pinch_end_strength, p.pinch_end_strength);

  gk_gesture_tracker *other = nullptr;
  EXPECT_EQ(gk_gesture_tracker_create(&other, &bad), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(other, nullptr);
  EXPECT_EQ(gk_gesture_tracker_create(nullptr, nullptr), GK_ERROR_INVALID_ARGUMENT);
}

TEST_F(GestureApi, BadUpdatesAreRefusedAndChangeNothing) {
  const gk_hand_pose pose = true_pose();
  gk_hand_gestures g = GK_HAND_GESTURES_INIT;
  EXPECT_EQ(gk_gesture_tracker_update(nullptr, &g, &pose), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("tracker is NULL"), std::string::npos) << last_error();
  EXPECT_EQ(gk_gesture_tracker_update(tracker_, &g, nullptr), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("pose is NULL"), std::string::npos) << last_error();
  gk_hand_pose small = pose;
  small.struct_size = 16;
  EXPECT_EQ(gk_gesture_tracker_update(tracker_, &g, &small), GK_ERROR_INVALID_ARGUMENT);
  gk_hand_pose side = pose;
  side.side = static_cast<gk_side>(7);
  EXPECT_EQ(gk_gesture_tracker_update(tracker_, &g, &side), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("side is 7"), std::string::npos) << last_error();
  gk_hand_pose nan = pose;
  nan.joints[GK_JOINT_INDEX_TIP].position_m[1] = std::numeric_limits<float>::infinity();
  nan.index = 99;
  EXPECT_EQ(gk_gesture_tracker_update(tracker_, &g, &nan), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("index_tip"), std::string::npos) << last_error();
  gk_hand_gestures tiny{};
  tiny.struct_size = 4;
  EXPECT_EQ(gk_gesture_tracker_update(tracker_, &tiny, &pose), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(g.struct_size, sizeof g);
  EXPECT_EQ(g.index, 0u);  // nothing was written by the refused calls
  // Not a tracker: the first bytes do not carry its mark.
  alignas(16) unsigned char not_tracker[256] = {};
  EXPECT_EQ(
      gk_gesture_tracker_update(reinterpret_cast<gk_gesture_tracker *>(not_tracker), &g, &pose),
      GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_gesture_tracker_reset(nullptr), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_gesture_tracker_set_callback(nullptr, nullptr, nullptr), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_gesture_tracker_destroy(nullptr), GK_OK);
}

}  // namespace
