// SPDX-License-Identifier: Apache-2.0
// docs/openxr.md read as an outsider (ctest labels `openxr` and `docs`): what an application gets
// from xrLocateHandJointsEXT through Khronos' loader, the layer and the headless test runtime,
// against what the doc derives from GloveKit's C API. A second sim:// device of the same URI in
// this process (the same seed, stored calibration and slow `rest` motion, opened right before the
// layer's, matched in phase by matching_pose()) gives the C API's pose, which the doc's anchor
// must place in LOCAL:
//   - XR joint j is gk_joint j (the doc: GloveKit reports OpenXR's order and joint frames);
//   - with the head at LOCAL's origin turned by yaw about +Y, T_local_from_body is that yaw and
//     the body origin lies 0.22 m below and 0.08 m behind the eyes; without a headset pose the
//     head is taken at LOCAL's origin facing -Z;
//   - the radius of each joint is gk_hand_geometry::joint_radius_m;
//   - velocities are turned into the base space with the positions (the rigid chain holds);
//   - each bone runs along its joint frame's -Z in LOCAL too, the frames are not mirrored.
#include "openxr/xr_app.hpp"

#include <glovekit/glovekit.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

namespace {

using gk::test::xr::App;

struct V3 {
  double x, y, z;
};

V3 rotate_y(double yaw, V3 v) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return {c * v.x + s * v.z, v.y, -s * v.x + c * v.z};
}

/// v turned by the unit quaternion (w, x, y, z).
V3 rotate(double w, double x, double y, double z, V3 v) {
  // t = 2 q_vec x v; v' = v + w t + q_vec x t
  const V3 t{2 * (y * v.z - z * v.y), 2 * (z * v.x - x * v.z), 2 * (x * v.y - y * v.x)};
  return {v.x + w * t.x + (y * t.z - z * t.y), v.y + w * t.y + (z * t.x - x * t.z),
          v.z + w * t.z + (x * t.y - y * t.x)};
}

class Environment : public ::testing::Environment {
 public:
  void SetUp() override { ASSERT_TRUE(gk::test::xr::use_calibrated_sim()); }
};

const auto *const g_environment = ::testing::AddGlobalTestEnvironment(new Environment);

constexpr const char *kUri = "sim://?motion=rest";

/// Our device is opened just before the layer's, so the layer's stream runs some milliseconds
/// (more on a loaded machine) behind ours in the script. The C API pose that matches the layer's
/// at @p t_ns is ours at t_ns - lag: found as the time in our history, 0 to 1.2 s back, whose
/// body-frame wrist lies nearest @p wrist_body_m and moves most like @p wrist_body_m_s (the
/// layer's wrist and its velocity taken back through the documented anchor; the velocity tells
/// the two sides of a turning point apart). Over the slow `rest` motion a wrong anchor
/// (centimetres, decimetres) cannot be mistaken for a lag, and a match within 5 mm leaves only
/// the phase out.
bool matching_pose(const gk_device *device, gk_side side, int64_t t_ns, const V3 &wrist_body_m,
                   const V3 &wrist_body_m_s, gk_hand_pose &pose, gk_hand_velocity &velocity) {
  double best = 1e9;
  int64_t best_t = 0;
  for (int64_t lag = 0; lag <= 1'200'000'000; lag += 2'000'000) {
    gk_hand_pose p = GK_HAND_POSE_INIT;
    gk_hand_velocity v{};
    v.struct_size = sizeof v;
    if (gk_device_get_pose_at(device, side, t_ns - lag, &p, &v) != GK_OK) continue;
    const float *w = p.joints[GK_JOINT_WRIST].position_m;
    const float *u = v.joints[GK_JOINT_WRIST].linear_m_s;
    const double d =
        std::hypot(w[0] - wrist_body_m.x, w[1] - wrist_body_m.y, w[2] - wrist_body_m.z) +
        0.2 * std::hypot(u[0] - wrist_body_m_s.x, u[1] - wrist_body_m_s.y, u[2] - wrist_body_m_s.z);
    if (d < best) {
      best = d;
      best_t = t_ns - lag;
    }
  }
  if (best > 0.5) return false;
  pose = GK_HAND_POSE_INIT;
  velocity = gk_hand_velocity{};
  velocity.struct_size = sizeof velocity;
  return gk_device_get_pose_at(device, side, best_t, &pose, &velocity) == GK_OK;
}

/// The layer's wrist in LOCAL taken back to the body frame through the documented anchor.
V3 wrist_in_body(const XrHandJointLocationEXT *joints, double yaw) {
  const XrVector3f &p = joints[XR_HAND_JOINT_WRIST_EXT].pose.position;
  const V3 r = rotate_y(-yaw, {p.x, p.y, p.z});
  return {r.x, r.y + 0.22, r.z - 0.08};
}

/// ... and its velocity (0 where the layer gives none).
V3 wrist_velocity_in_body(const XrHandJointVelocityEXT *velocities, double yaw) {
  const XrHandJointVelocityEXT &v = velocities[XR_HAND_JOINT_WRIST_EXT];
  if ((v.velocityFlags & XR_SPACE_VELOCITY_LINEAR_VALID_BIT) == 0) return {0, 0, 0};
  return rotate_y(-yaw, {v.linearVelocity.x, v.linearVelocity.y, v.linearVelocity.z});
}

class OpenXrDocs : public ::testing::TestWithParam<int> {
 protected:
  void SetUp() override {
    gk::test::xr::use_loader_environment("XR_APILAYER_GLOVEKIT_hand_tracking");
    setenv("GLOVEKIT_OPENXR_URI", kUri, 1);
    unsetenv("GK_XR_TEST_NO_VIEW");
    ASSERT_EQ(gk_init(nullptr), GK_OK);
  }
};

TEST_P(OpenXrDocs, JointsAreTheCApisPlacedByTheDocumentedAnchor) {
  // -1: no headset pose; the layer takes the head at LOCAL's origin facing its -Z (yaw 0).
  const int yaw_deg = GetParam() < 0 ? 0 : GetParam();
  setenv("GK_XR_TEST_HEAD_YAW_DEG", std::to_string(GetParam() < 0 ? 45 : yaw_deg).c_str(), 1);
  if (GetParam() < 0) setenv("GK_XR_TEST_NO_VIEW", "1", 1);
  const double yaw = yaw_deg * M_PI / 180.0;
  gk_device *device = nullptr;
  ASSERT_EQ(gk_device_open(&device, kUri), GK_OK) << gk_last_error_message();
  ASSERT_EQ(gk_device_start(device), GK_OK) << gk_last_error_message();
  App app;  // the trackers open the layer's glove
  // Past the filters' first frames (both devices' estimates converge alike).
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  int compared = 0;
  int chained = 0;
  for (int h = 0; h < 2; ++h) {
    const gk_side side = h == 0 ? GK_SIDE_LEFT : GK_SIDE_RIGHT;
    gk_hand_geometry geometry = GK_HAND_GEOMETRY_INIT;
    ASSERT_EQ(gk_device_get_hand_geometry(device, side, &geometry), GK_OK);
    // 50 ms in the past: both devices interpolate between kept frames.
    const int64_t t_ns = gk_now_ns() - 50'000'000;
    const XrTime xr_time = app.now(-50'000'000);
    ASSERT_EQ(app.locate_hand(h, xr_time), XR_SUCCESS);
    ASSERT_TRUE(app.locations.isActive) << "hand " << h;
    gk_hand_pose pose = GK_HAND_POSE_INIT;
    gk_hand_velocity velocity{};
    ASSERT_TRUE(matching_pose(device, side, t_ns, wrist_in_body(app.joints, yaw),
                              wrist_velocity_in_body(app.velocity, yaw), pose, velocity))
        << "no pose of ours within 0.5 m of the layer's wrist, 0 to 1.2 s back";
    for (int j = 0; j < XR_HAND_JOINT_COUNT_EXT; ++j) {
      SCOPED_TRACE(::testing::Message() << "yaw " << yaw_deg << ", hand " << h << ", joint "
                                        << gk_joint_name(static_cast<gk_joint>(j)));
      const gk_joint_pose &b = pose.joints[j];
      const XrHandJointLocationEXT &x = app.joints[j];
      // p_local = R_y(yaw) (p_body + (0, -0.22, +0.08)): the body origin below and behind the
      // eyes, the eyes at LOCAL's origin.
      const V3 want =
          rotate_y(yaw, {b.position_m[0], b.position_m[1] - 0.22, b.position_m[2] + 0.08});
      EXPECT_NEAR(x.pose.position.x, want.x, 0.005);
      EXPECT_NEAR(x.pose.position.y, want.y, 0.005);
      EXPECT_NEAR(x.pose.position.z, want.z, 0.005);
      // q_local = q_y(yaw) q_body: compare the turned axes (sign-free).
      const XrQuaternionf &q = x.pose.orientation;
      for (const V3 axis : {V3{1, 0, 0}, V3{0, 1, 0}, V3{0, 0, 1}}) {
        const V3 got = rotate(q.w, q.x, q.y, q.z, axis);
        const V3 w = rotate_y(yaw, rotate(b.orientation[0], b.orientation[1], b.orientation[2],
                                          b.orientation[3], axis));
        EXPECT_NEAR(got.x * w.x + got.y * w.y + got.z * w.z, 1.0, 2e-3);
      }
      EXPECT_FLOAT_EQ(x.radius, geometry.joint_radius_m[j]);
      EXPECT_EQ(x.locationFlags & (XR_SPACE_LOCATION_POSITION_VALID_BIT |
                                   XR_SPACE_LOCATION_ORIENTATION_VALID_BIT),
                XR_SPACE_LOCATION_POSITION_VALID_BIT | XR_SPACE_LOCATION_ORIENTATION_VALID_BIT);
      EXPECT_EQ(app.velocity[j].velocityFlags,
                velocity.joints[j].valid
                    ? XR_SPACE_VELOCITY_LINEAR_VALID_BIT | XR_SPACE_VELOCITY_ANGULAR_VALID_BIT
                    : 0u);
      // The velocities turned into LOCAL with the positions: the layer's own joints keep the
      // body's rigid-chain relation v_joint = v_parent + omega_parent x (p_joint - p_parent)
      // (docs/pose.md), which holds only when the linear and angular velocities are turned by
      // the rotation the positions are. (Our device's velocities are no yardstick: its phase
      // differs from the layer's, and the velocity of two streams at a turning point with it.)
      const int parent = gk_joint_parent(static_cast<gk_joint>(j));
      if (parent >= 0 && parent < XR_HAND_JOINT_COUNT_EXT && app.velocity[j].velocityFlags != 0 &&
          app.velocity[parent].velocityFlags != 0) {
        const XrHandJointVelocityEXT &vj = app.velocity[j];
        const XrHandJointVelocityEXT &vp = app.velocity[parent];
        const XrVector3f &pj = app.joints[j].pose.position;
        const XrVector3f &pp = app.joints[parent].pose.position;
        const XrVector3f &w = vp.angularVelocity;
        const V3 r{pj.x - pp.x, pj.y - pp.y, pj.z - pp.z};
        const V3 chain{vp.linearVelocity.x + w.y * r.z - w.z * r.y,
                       vp.linearVelocity.y + w.z * r.x - w.x * r.z,
                       vp.linearVelocity.z + w.x * r.y - w.y * r.x};
        EXPECT_NEAR(vj.linearVelocity.x, chain.x, 2e-3);
        EXPECT_NEAR(vj.linearVelocity.y, chain.y, 2e-3);
        EXPECT_NEAR(vj.linearVelocity.z, chain.z, 2e-3);
        ++chained;
      }
      ++compared;
    }
    // The bones of the XR joints: a finger joint's child lies along the joint's -Z in LOCAL, at
    // the model's length (the order is OpenXR's: metacarpal, proximal, ... tip).
    for (int f = 0; f < 4; ++f) {
      for (int k = 0; k < 3; ++k) {
        const int parent = XR_HAND_JOINT_INDEX_PROXIMAL_EXT + 5 * f + k;
        const XrPosef &p = app.joints[parent].pose;
        const XrVector3f &c = app.joints[parent + 1].pose.position;
        const V3 bone = rotate(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z,
                               {0, 0, -geometry.finger_phalanx_length_m[f][k]});
        EXPECT_NEAR(c.x - p.position.x, bone.x, 5e-4) << "finger " << f << " bone " << k;
        EXPECT_NEAR(c.y - p.position.y, bone.y, 5e-4) << "finger " << f << " bone " << k;
        EXPECT_NEAR(c.z - p.position.z, bone.z, 5e-4) << "finger " << f << " bone " << k;
      }
    }
    // Not mirrored: in the wrist's frame the thumb's CMC is on -X for the right hand, +X for the
    // left, and on the palm side (-Y) of both.
    const XrPosef &w = app.joints[XR_HAND_JOINT_WRIST_EXT].pose;
    const XrVector3f &cmc = app.joints[XR_HAND_JOINT_THUMB_METACARPAL_EXT].pose.position;
    const V3 d = rotate(w.orientation.w, -w.orientation.x, -w.orientation.y, -w.orientation.z,
                        {cmc.x - w.position.x, cmc.y - w.position.y, cmc.z - w.position.z});
    if (h == 1) {
      EXPECT_LT(d.x, -0.02);
    } else {
      EXPECT_GT(d.x, 0.02);
    }
    EXPECT_LT(d.y, 0.0);
  }
  EXPECT_EQ(compared, 2 * XR_HAND_JOINT_COUNT_EXT);
  EXPECT_GT(chained, 40);
  gk_device_close(device);
}

INSTANTIATE_TEST_SUITE_P(HeadYaw, OpenXrDocs, ::testing::Values(0, 90, -1));

/// The documented time window through the layer: 40 ms past the newest solved frame is a
/// predicted, active hand; more than 50 ms past it is inactive with no valid flags.
TEST_F(OpenXrDocs, PredictsUpTo50MsPastTheNewestFrame) {
  App app;
  gk_device *device = nullptr;
  ASSERT_EQ(gk_device_open(&device, kUri), GK_OK) << gk_last_error_message();
  ASSERT_EQ(gk_device_start(device), GK_OK);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  // The layer's device streams like ours; take our newest frame as the reference and ask well
  // inside and well outside the limit, so that the two streams' few ms of phase do not matter.
  gk_hand_pose latest = GK_HAND_POSE_INIT;
  ASSERT_EQ(gk_device_get_latest_pose(device, GK_SIDE_RIGHT, &latest), GK_OK);
  const int64_t now = gk_now_ns();
  const int64_t age = now - latest.t_ns;
  ASSERT_LT(age, 20'000'000) << "the stream is behind; cannot place the window";
  ASSERT_EQ(app.locate_hand(1, app.now(latest.t_ns + 30'000'000 - now)), XR_SUCCESS);
  EXPECT_EQ(app.locations.isActive, XR_TRUE);
  ASSERT_EQ(app.locate_hand(1, app.now(latest.t_ns + 250'000'000 - now)), XR_SUCCESS);
  EXPECT_EQ(app.locations.isActive, XR_FALSE);
  for (int j = 0; j < XR_HAND_JOINT_COUNT_EXT; ++j) {
    EXPECT_EQ(app.joints[j].locationFlags, 0u) << j;
  }
  gk_device_close(device);
}

/// "XR_EXT_hand_tracking (version 4), XR_EXT_hand_joints_motion_range (version 1) and
/// XR_FB_hand_tracking_aim (version 1)".
TEST_F(OpenXrDocs, AdvertisesTheDocumentedExtensionVersions) {
  uint32_t count = 0;
  ASSERT_EQ(xrEnumerateInstanceExtensionProperties(nullptr, 0, &count, nullptr), XR_SUCCESS);
  std::vector<XrExtensionProperties> props(
      count, gk::test::xr::xr_struct<XrExtensionProperties>(XR_TYPE_EXTENSION_PROPERTIES));
  ASSERT_EQ(xrEnumerateInstanceExtensionProperties(nullptr, count, &count, props.data()),
            XR_SUCCESS);
  int found = 0;
  for (const auto &p : props) {
    const std::string name = p.extensionName;
    if (name == XR_EXT_HAND_TRACKING_EXTENSION_NAME) {
      EXPECT_EQ(p.extensionVersion, 4u);
      ++found;
    } else if (name == XR_EXT_HAND_JOINTS_MOTION_RANGE_EXTENSION_NAME ||
               name == XR_FB_HAND_TRACKING_AIM_EXTENSION_NAME) {
      EXPECT_EQ(p.extensionVersion, 1u) << name;
      ++found;
    }
  }
  EXPECT_EQ(found, 3);
}

/// "Flags": a located joint has ORIENTATION_VALID | POSITION_VALID plus the base space's
/// *_TRACKED bits where the joint is valid; both motion ranges give the same pose; the aim
/// state is the gestures stage's on the same pose (pinch strengths, aimPose placed like a
/// joint).
TEST_F(OpenXrDocs, FlagsMotionRangeAndAimAreTheDocumentedOnes) {
  setenv("GK_XR_TEST_HEAD_YAW_DEG", "0", 1);
  gk_device *device = nullptr;
  ASSERT_EQ(gk_device_open(&device, kUri), GK_OK) << gk_last_error_message();
  ASSERT_EQ(gk_device_start(device), GK_OK);
  App app({XR_EXT_HAND_JOINTS_MOTION_RANGE_EXTENSION_NAME, XR_FB_HAND_TRACKING_AIM_EXTENSION_NAME});
  app.chain_aim = true;
  gk_gesture_tracker *tracker = nullptr;
  ASSERT_EQ(gk_gesture_tracker_create(&tracker, nullptr), GK_OK);
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  const XrTime xr_time = app.now(-50'000'000);
  const int64_t t_ns = gk_now_ns() - 50'000'000;
  auto base = gk::test::xr::xr_struct<XrSpaceLocation>(XR_TYPE_SPACE_LOCATION);
  ASSERT_EQ(xrLocateSpace(app.local, app.local, xr_time, &base), XR_SUCCESS);
  const XrSpaceLocationFlags tracked =
      base.locationFlags &
      (XR_SPACE_LOCATION_ORIENTATION_TRACKED_BIT | XR_SPACE_LOCATION_POSITION_TRACKED_BIT);
  for (int h = 0; h < 2; ++h) {
    const gk_side side = h == 0 ? GK_SIDE_LEFT : GK_SIDE_RIGHT;
    ASSERT_EQ(app.locate_hand(h, xr_time), XR_SUCCESS);
    ASSERT_TRUE(app.locations.isActive);
    gk_hand_pose pose = GK_HAND_POSE_INIT;
    gk_hand_velocity velocity{};
    ASSERT_TRUE(matching_pose(device, side, t_ns, wrist_in_body(app.joints, 0.0),
                              wrist_velocity_in_body(app.velocity, 0.0), pose, velocity));
    XrHandJointLocationEXT unobstructed[XR_HAND_JOINT_COUNT_EXT];
    std::copy(std::begin(app.joints), std::end(app.joints), unobstructed);
    const XrHandTrackingAimStateFB aim = app.aim;
    for (int j = 0; j < XR_HAND_JOINT_COUNT_EXT; ++j) {
      const XrSpaceLocationFlags want = XR_SPACE_LOCATION_ORIENTATION_VALID_BIT |
                                        XR_SPACE_LOCATION_POSITION_VALID_BIT |
                                        (pose.joints[j].valid ? tracked : 0);
      EXPECT_EQ(app.joints[j].locationFlags, want) << "hand " << h << " joint " << j;
    }
    // The same locate with the controller motion range: the same pose.
    auto range = gk::test::xr::xr_struct<XrHandJointsMotionRangeInfoEXT>(
        XR_TYPE_HAND_JOINTS_MOTION_RANGE_INFO_EXT);
    range.handJointsMotionRange = XR_HAND_JOINTS_MOTION_RANGE_CONFORMING_TO_CONTROLLER_EXT;
    auto info = gk::test::xr::xr_struct<XrHandJointsLocateInfoEXT>(
        XR_TYPE_HAND_JOINTS_LOCATE_INFO_EXT, &range);
    info.baseSpace = app.local;
    info.time = xr_time;
    app.aim = gk::test::xr::xr_struct<XrHandTrackingAimStateFB>(XR_TYPE_HAND_TRACKING_AIM_STATE_FB);
    app.velocities.next = &app.aim;
    ASSERT_EQ(app.locate(app.trackers[h], &info, &app.locations), XR_SUCCESS);
    for (int j = 0; j < XR_HAND_JOINT_COUNT_EXT; ++j) {
      EXPECT_EQ(app.joints[j].pose.position.x, unobstructed[j].pose.position.x) << j;
      EXPECT_EQ(app.joints[j].pose.position.y, unobstructed[j].pose.position.y) << j;
      EXPECT_EQ(app.joints[j].pose.position.z, unobstructed[j].pose.position.z) << j;
    }
    // The aim state: the gestures stage on the C API's pose of the same time.
    gk_hand_gestures g = GK_HAND_GESTURES_INIT;
    ASSERT_EQ(gk_gesture_tracker_update(tracker, &g, &pose), GK_OK);
    EXPECT_EQ(
        aim.status & (XR_HAND_TRACKING_AIM_COMPUTED_BIT_FB | XR_HAND_TRACKING_AIM_VALID_BIT_FB),
        g.flags & (GK_GESTURE_FLAG_COMPUTED | GK_GESTURE_FLAG_AIM_VALID));
    const float strengths[4] = {aim.pinchStrengthIndex, aim.pinchStrengthMiddle,
                                aim.pinchStrengthRing, aim.pinchStrengthLittle};
    for (int f = 0; f < 4; ++f) EXPECT_NEAR(strengths[f], g.pinch_strength[f], 0.05) << f;
    EXPECT_NEAR(aim.aimPose.position.x, g.aim.position_m[0], 0.005);
    EXPECT_NEAR(aim.aimPose.position.y, g.aim.position_m[1] - 0.22, 0.005);
    EXPECT_NEAR(aim.aimPose.position.z, g.aim.position_m[2] + 0.08, 0.005);
    const XrQuaternionf &q = aim.aimPose.orientation;
    const float dot = q.w * g.aim.orientation[0] + q.x * g.aim.orientation[1] +
                      q.y * g.aim.orientation[2] + q.z * g.aim.orientation[3];
    EXPECT_NEAR(std::fabs(dot), 1.0f, 2e-3f);
  }
  gk_gesture_tracker_destroy(tracker);
  gk_device_close(device);
}

/// "Every located hand uses T_base_from_joint = T_base_from_local * T_local_from_body *
/// T_body_from_joint ... so any base space works: STAGE, LOCAL, VIEW". And the Flags table: with
/// the base space not locatable now, the hand is active and no joint is located.
TEST_F(OpenXrDocs, PlacesJointsInAnyBaseSpace) {
  setenv("GK_XR_TEST_HEAD_YAW_DEG", "90", 1);
  App app;
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const XrTime t = app.now(-50'000'000);
  ASSERT_EQ(app.locate_hand(1, t), XR_SUCCESS);
  ASSERT_TRUE(app.locations.isActive);
  XrHandJointLocationEXT in_local[XR_HAND_JOINT_COUNT_EXT];
  std::copy(std::begin(app.joints), std::end(app.joints), in_local);
  for (XrReferenceSpaceType type : {XR_REFERENCE_SPACE_TYPE_STAGE, XR_REFERENCE_SPACE_TYPE_VIEW}) {
    SCOPED_TRACE(::testing::Message() << "base space type " << type);
    auto info =
        gk::test::xr::xr_struct<XrReferenceSpaceCreateInfo>(XR_TYPE_REFERENCE_SPACE_CREATE_INFO);
    info.referenceSpaceType = type;
    info.poseInReferenceSpace.orientation.w = 1.0f;
    XrSpace base = XR_NULL_HANDLE;
    ASSERT_EQ(xrCreateReferenceSpace(app.session, &info, &base), XR_SUCCESS);
    auto local_in_base = gk::test::xr::xr_struct<XrSpaceLocation>(XR_TYPE_SPACE_LOCATION);
    ASSERT_EQ(xrLocateSpace(app.local, base, t, &local_in_base), XR_SUCCESS);
    const XrPosef &lb = local_in_base.pose;
    const XrSpace saved = app.local;
    app.local = base;  // locate_hand() locates in app.local
    ASSERT_EQ(app.locate_hand(1, t), XR_SUCCESS);
    app.local = saved;
    ASSERT_TRUE(app.locations.isActive);
    for (int j = 0; j < XR_HAND_JOINT_COUNT_EXT; ++j) {
      const XrVector3f &pl = in_local[j].pose.position;
      const V3 r = rotate(lb.orientation.w, lb.orientation.x, lb.orientation.y, lb.orientation.z,
                          {pl.x, pl.y, pl.z});
      const XrVector3f &pb = app.joints[j].pose.position;
      EXPECT_NEAR(pb.x, r.x + lb.position.x, 1e-4) << j;
      EXPECT_NEAR(pb.y, r.y + lb.position.y, 1e-4) << j;
      EXPECT_NEAR(pb.z, r.z + lb.position.z, 1e-4) << j;
    }
    xrDestroySpace(base);
  }
}

TEST_F(OpenXrDocs, LocatesNoJointInABaseSpaceNotLocatableNow) {
  setenv("GK_XR_TEST_NO_VIEW", "1", 1);
  App app;
  auto info =
      gk::test::xr::xr_struct<XrReferenceSpaceCreateInfo>(XR_TYPE_REFERENCE_SPACE_CREATE_INFO);
  info.referenceSpaceType = XR_REFERENCE_SPACE_TYPE_VIEW;
  info.poseInReferenceSpace.orientation.w = 1.0f;
  XrSpace view = XR_NULL_HANDLE;
  ASSERT_EQ(xrCreateReferenceSpace(app.session, &info, &view), XR_SUCCESS);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const XrTime t = app.now(-50'000'000);
  ASSERT_EQ(app.locate_hand(0, t), XR_SUCCESS);
  ASSERT_TRUE(app.locations.isActive);  // LOCAL is locatable: the hand is there
  app.local = view;
  ASSERT_EQ(app.locate_hand(0, t), XR_SUCCESS);
  EXPECT_EQ(app.locations.isActive, XR_TRUE);
  for (int j = 0; j < XR_HAND_JOINT_COUNT_EXT; ++j) {
    EXPECT_EQ(app.joints[j].locationFlags, 0u) << j;
    EXPECT_EQ(app.velocity[j].velocityFlags, 0u) << j;
  }
}

/// The rows of "Bad input" the layer's own tests do not reach.
TEST_F(OpenXrDocs, RefusesTheDocumentedBadInput) {
  App app;  // XR_EXT_hand_joints_motion_range not enabled
  XrHandTrackerEXT tracker = XR_NULL_HANDLE;
  auto create =
      gk::test::xr::xr_struct<XrHandTrackerCreateInfoEXT>(XR_TYPE_HAND_TRACKER_CREATE_INFO_EXT);
  create.hand = XR_HAND_LEFT_EXT;
  create.handJointSet = XR_HAND_JOINT_SET_DEFAULT_EXT;
  EXPECT_EQ(app.create_tracker(reinterpret_cast<XrSession>(uintptr_t{0x5eed}), &create, &tracker),
            XR_ERROR_HANDLE_INVALID);
  EXPECT_EQ(app.create_tracker(app.session, nullptr, &tracker), XR_ERROR_VALIDATION_FAILURE);
  EXPECT_EQ(app.create_tracker(app.session, &create, nullptr), XR_ERROR_VALIDATION_FAILURE);

  XrHandJointLocationEXT joints[XR_HAND_JOINT_COUNT_EXT];
  auto locations =
      gk::test::xr::xr_struct<XrHandJointLocationsEXT>(XR_TYPE_HAND_JOINT_LOCATIONS_EXT);
  locations.jointCount = XR_HAND_JOINT_COUNT_EXT;
  locations.jointLocations = joints;
  auto info =
      gk::test::xr::xr_struct<XrHandJointsLocateInfoEXT>(XR_TYPE_HAND_JOINTS_LOCATE_INFO_EXT);
  info.baseSpace = app.local;
  info.time = app.now();
  EXPECT_EQ(app.locate(reinterpret_cast<XrHandTrackerEXT>(uintptr_t{0x5eed}), &info, &locations),
            XR_ERROR_HANDLE_INVALID);
  EXPECT_EQ(app.destroy_tracker(reinterpret_cast<XrHandTrackerEXT>(uintptr_t{0x5eed})),
            XR_ERROR_HANDLE_INVALID);
  locations.type = XR_TYPE_SPACE_LOCATION;
  EXPECT_EQ(app.locate(app.trackers[0], &info, &locations), XR_ERROR_VALIDATION_FAILURE);
  locations.type = XR_TYPE_HAND_JOINT_LOCATIONS_EXT;
  XrHandJointVelocityEXT velocity[XR_HAND_JOINT_COUNT_EXT];
  auto velocities =
      gk::test::xr::xr_struct<XrHandJointVelocitiesEXT>(XR_TYPE_HAND_JOINT_VELOCITIES_EXT);
  velocities.jointCount = XR_HAND_JOINT_COUNT_EXT;
  velocities.jointVelocities = nullptr;
  locations.next = &velocities;
  EXPECT_EQ(app.locate(app.trackers[0], &info, &locations), XR_ERROR_VALIDATION_FAILURE);
  velocities.jointVelocities = velocity;
  EXPECT_EQ(app.locate(app.trackers[0], &info, &locations), XR_SUCCESS);
  locations.next = nullptr;
  // A motion-range struct without its extension enabled.
  auto range = gk::test::xr::xr_struct<XrHandJointsMotionRangeInfoEXT>(
      XR_TYPE_HAND_JOINTS_MOTION_RANGE_INFO_EXT);
  range.handJointsMotionRange = XR_HAND_JOINTS_MOTION_RANGE_UNOBSTRUCTED_EXT;
  info.next = &range;
  EXPECT_EQ(app.locate(app.trackers[0], &info, &locations), XR_ERROR_VALIDATION_FAILURE);
}

}  // namespace
