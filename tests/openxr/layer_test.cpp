// SPDX-License-Identifier: Apache-2.0
// The GloveKit OpenXR layer through Khronos' loader against the headless test runtime: what an
// application sees (extensions, system properties, both hands in the LOCAL space, the heading
// anchor, velocities), what it gets for bad input (result codes, no stale pose marked valid, no
// glove), that xrLocateHandJointsEXT does not allocate, and that the core validation layer above
// ours is a working judge (it reports a bad call).
#include "openxr/xr_app.hpp"
#include "support/alloc_counter.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

namespace {

using gk::test::xr::App;

/// A time inside the pose history, for checks that need an active hand: 50 ms ago the engine
/// interpolates between kept frames even when a loaded machine delays the stream (a time ahead
/// is refused once the newest frame is more than 50 ms older than it).
constexpr int64_t kInHistory_ns = -50'000'000;
using gk::test::xr::xr_struct;

constexpr const char *kOurs = "XR_APILAYER_GLOVEKIT_hand_tracking";
constexpr const char *kValidation = "XR_APILAYER_LUNARG_core_validation";

/// Calibrated simulated gloves for every test (xr_app.hpp).
class Environment : public ::testing::Environment {
 public:
  void SetUp() override { ASSERT_TRUE(gk::test::xr::use_calibrated_sim()); }
};

const auto *const g_environment = ::testing::AddGlobalTestEnvironment(new Environment);

class Layer : public ::testing::Test {
 protected:
  void SetUp() override {
    gk::test::xr::use_loader_environment(kOurs);
    setenv("GLOVEKIT_OPENXR_URI", "sim://", 1);
    unsetenv("GK_XR_TEST_HEAD_YAW_DEG");
    unsetenv("GK_XR_TEST_NO_VIEW");
  }

  /// Locates hand @p h until it is active (the stream's first frames), at most 5 s, then lets
  /// 150 ms of history build up.
  static void wait_active(App &app, int h) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (std::chrono::steady_clock::now() < deadline) {
      ASSERT_EQ(app.locate_hand(h, app.now()), XR_SUCCESS);
      if (app.locations.isActive) {
        // Frames enough that kInHistory_ns lies inside the kept history.
        std::this_thread::sleep_for(std::chrono::milliseconds(150));
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    FAIL() << "hand " << h << " never became active";
  }

  static XrVector3f position(const App &app, XrHandJointEXT joint) {
    return app.joints[joint].pose.position;
  }
};

double distance(const XrVector3f &a, const XrVector3f &b) {
  return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) +
                   (a.z - b.z) * (a.z - b.z));
}

TEST_F(Layer, AdvertisesItsExtensions) {
  uint32_t count = 0;
  ASSERT_EQ(xrEnumerateInstanceExtensionProperties(nullptr, 0, &count, nullptr), XR_SUCCESS);
  std::vector<XrExtensionProperties> props(
      count, xr_struct<XrExtensionProperties>(XR_TYPE_EXTENSION_PROPERTIES));
  ASSERT_EQ(xrEnumerateInstanceExtensionProperties(nullptr, count, &count, props.data()),
            XR_SUCCESS);
  bool hand = false, range = false, aim = false;
  for (const auto &p : props) {
    aim = aim || std::strcmp(p.extensionName, XR_FB_HAND_TRACKING_AIM_EXTENSION_NAME) == 0;
    hand = hand || std::strcmp(p.extensionName, XR_EXT_HAND_TRACKING_EXTENSION_NAME) == 0;
    range =
        range || std::strcmp(p.extensionName, XR_EXT_HAND_JOINTS_MOTION_RANGE_EXTENSION_NAME) == 0;
  }
  EXPECT_TRUE(hand);
  EXPECT_TRUE(range);
  EXPECT_TRUE(aim);
}

TEST_F(Layer, SystemSupportsHandTracking) {
  App app;
  auto hand =
      xr_struct<XrSystemHandTrackingPropertiesEXT>(XR_TYPE_SYSTEM_HAND_TRACKING_PROPERTIES_EXT);
  auto props = xr_struct<XrSystemProperties>(XR_TYPE_SYSTEM_PROPERTIES, &hand);
  ASSERT_EQ(xrGetSystemProperties(app.instance, app.system, &props), XR_SUCCESS);
  EXPECT_EQ(hand.supportsHandTracking, XR_TRUE);
}

TEST_F(Layer, LocatesBothHandsInTheLocalSpace) {
  App app;
  for (int h = 0; h < 2; ++h) {
    wait_active(app, h);
    for (int j = 0; j < XR_HAND_JOINT_COUNT_EXT; ++j) {
      const XrHandJointLocationEXT &joint = app.joints[j];
      EXPECT_TRUE(joint.locationFlags & XR_SPACE_LOCATION_POSITION_VALID_BIT) << "joint " << j;
      EXPECT_TRUE(joint.locationFlags & XR_SPACE_LOCATION_ORIENTATION_VALID_BIT) << "joint " << j;
      const XrQuaternionf &q = joint.pose.orientation;
      EXPECT_NEAR(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w, 1.0, 1e-4) << "joint " << j;
      EXPECT_GT(joint.radius, 0.0f) << "joint " << j;
    }
    // A hand's shape: the middle fingertip 0.12..0.25 m from the wrist; the left hand on the
    // user's left (-X of LOCAL with the head facing LOCAL's -Z), below the eyes.
    const double reach = distance(position(app, XR_HAND_JOINT_WRIST_EXT),
                                  position(app, XR_HAND_JOINT_MIDDLE_TIP_EXT));
    EXPECT_GT(reach, 0.10);
    EXPECT_LT(reach, 0.25);
    const XrVector3f palm = position(app, XR_HAND_JOINT_PALM_EXT);
    if (h == 0) {
      EXPECT_LT(palm.x, -0.05f);
    } else {
      EXPECT_GT(palm.x, 0.05f);
    }
    EXPECT_LT(palm.y, -0.1f);
  }
}

/// The body frame faces where the head faces: a head turned 90 deg to the left (about +Y) turns
/// the line from the left palm to the right palm from LOCAL's +X onto its -Z.
TEST_F(Layer, AnchorsTheBodyToTheHeadsetHeading) {
  XrVector3f across[2];
  for (int turn = 0; turn < 2; ++turn) {
    setenv("GK_XR_TEST_HEAD_YAW_DEG", turn == 0 ? "0" : "90", 1);
    App app;
    wait_active(app, 0);
    wait_active(app, 1);
    // Past the filters' first frames (their estimates still converge), then both hands at one
    // time.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    const XrTime t = app.now(kInHistory_ns);
    ASSERT_EQ(app.locate_hand(0, t), XR_SUCCESS);
    ASSERT_TRUE(app.locations.isActive);
    const XrVector3f left = position(app, XR_HAND_JOINT_PALM_EXT);
    ASSERT_EQ(app.locate_hand(1, t), XR_SUCCESS);
    ASSERT_TRUE(app.locations.isActive);
    const XrVector3f right = position(app, XR_HAND_JOINT_PALM_EXT);
    across[turn] = {right.x - left.x, right.y - left.y, right.z - left.z};
  }
  SCOPED_TRACE(::testing::Message() << "left to right palm, head at 0 deg: " << across[0].x << " "
                                    << across[0].y << " " << across[0].z << "; at 90 deg: "
                                    << across[1].x << " " << across[1].y << " " << across[1].z);
  EXPECT_GT(across[0].x, 0.2f);
  EXPECT_NEAR(across[0].z, 0.0f, 0.05f);
  EXPECT_NEAR(across[1].x, 0.0f, 0.05f);
  EXPECT_LT(across[1].z, -0.2f);
}

/// Without a headset pose the layer takes LOCAL itself as the calibration: hands still tracked.
TEST_F(Layer, FallsBackToLocalWithoutAHeadsetPose) {
  setenv("GK_XR_TEST_NO_VIEW", "1", 1);
  App app;
  wait_active(app, 1);
  EXPECT_GT(position(app, XR_HAND_JOINT_PALM_EXT).x, 0.05f);
}

TEST_F(Layer, GivesVelocitiesOnceTwoFramesWereSeen) {
  App app;
  wait_active(app, 0);
  // At an app's frame rate, past the filters' first frames (their estimates still converge).
  for (int frame = 0; frame < 50; ++frame) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_EQ(app.locate_hand(0, app.now(kInHistory_ns)), XR_SUCCESS);
  }
  ASSERT_TRUE(app.locations.isActive);
  for (int j = 0; j < XR_HAND_JOINT_COUNT_EXT; ++j) {
    EXPECT_EQ(app.velocity[j].velocityFlags,
              XR_SPACE_VELOCITY_LINEAR_VALID_BIT | XR_SPACE_VELOCITY_ANGULAR_VALID_BIT);
    // The simulator's calibration holds: the arm hangs nearly still.
    const XrVector3f &v = app.velocity[j].linearVelocity;
    EXPECT_LT(std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z), 0.5f) << "joint " << j;
    const XrVector3f &w = app.velocity[j].angularVelocity;
    EXPECT_LT(std::sqrt(w.x * w.x + w.y * w.y + w.z * w.z), 3.0f) << "joint " << j;
  }
}

/// Times the pose history does not cover (2 s ago: older than the 128 frames kept; 200 ms
/// ahead: beyond the 50 ms prediction limit) give no active hand, never a stale pose marked
/// valid; times inside the history (300 ms and 50 ms ago) are active. (The present and a
/// display time ahead are what wait_active() and the sample's session show.)
TEST_F(Layer, RefusesTimesOutsideThePoseHistory) {
  App app;
  wait_active(app, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));  // history to look back into
  for (int64_t offset_ns : {-2'000'000'000LL, 200'000'000LL}) {
    ASSERT_EQ(app.locate_hand(0, app.now(offset_ns)), XR_SUCCESS);
    EXPECT_EQ(app.locations.isActive, XR_FALSE) << offset_ns << " ns";
    for (int j = 0; j < XR_HAND_JOINT_COUNT_EXT; ++j) {
      EXPECT_EQ(app.joints[j].locationFlags, 0u);
      EXPECT_EQ(app.velocity[j].velocityFlags, 0u);
    }
  }
  for (int64_t offset_ns : {int64_t{-300'000'000}, kInHistory_ns}) {
    ASSERT_EQ(app.locate_hand(0, app.now(offset_ns)), XR_SUCCESS);
    EXPECT_EQ(app.locations.isActive, XR_TRUE) << offset_ns << " ns";
  }
}

/// XR_FB_hand_tracking_aim from the gestures stage: computed and valid, an aim pose near the
/// hand, pinch strengths in 0..1; with no glove, nothing computed.
TEST_F(Layer, GivesTheAimStateOfXrFbHandTrackingAim) {
  {
    App app({XR_FB_HAND_TRACKING_AIM_EXTENSION_NAME});
    app.chain_aim = true;
    for (int h = 0; h < 2; ++h) {
      wait_active(app, h);
      ASSERT_EQ(app.locate_hand(h, app.now(kInHistory_ns)), XR_SUCCESS);
      ASSERT_TRUE(app.locations.isActive);
      EXPECT_TRUE(app.aim.status & XR_HAND_TRACKING_AIM_COMPUTED_BIT_FB);
      EXPECT_TRUE(app.aim.status & XR_HAND_TRACKING_AIM_VALID_BIT_FB);
      const XrQuaternionf &q = app.aim.aimPose.orientation;
      EXPECT_NEAR(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w, 1.0, 1e-4);
      EXPECT_LT(distance(app.aim.aimPose.position, position(app, XR_HAND_JOINT_PALM_EXT)), 0.15);
      for (float strength : {app.aim.pinchStrengthIndex, app.aim.pinchStrengthMiddle,
                             app.aim.pinchStrengthRing, app.aim.pinchStrengthLittle}) {
        EXPECT_GE(strength, 0.0f);
        EXPECT_LE(strength, 1.0f);
      }
    }
  }
  setenv("GLOVEKIT_OPENXR_URI", "serial:///nonexistent/glove", 1);  // one instance at a time
  App no_glove({XR_FB_HAND_TRACKING_AIM_EXTENSION_NAME});
  no_glove.chain_aim = true;
  ASSERT_EQ(no_glove.locate_hand(0, no_glove.now()), XR_SUCCESS);
  EXPECT_EQ(no_glove.aim.status, 0u);
}

/// No glove: the trackers exist, report isActive = XR_FALSE, and every call succeeds.
TEST_F(Layer, ReportsInactiveHandsWithoutAGlove) {
  setenv("GLOVEKIT_OPENXR_URI", "serial:///nonexistent/glove", 1);
  App app;
  for (int frame = 0; frame < 20; ++frame) {
    for (int h = 0; h < 2; ++h) {
      ASSERT_EQ(app.locate_hand(h, app.now()), XR_SUCCESS);
      EXPECT_EQ(app.locations.isActive, XR_FALSE);
      for (int j = 0; j < XR_HAND_JOINT_COUNT_EXT; ++j) {
        EXPECT_EQ(app.joints[j].locationFlags, 0u);
      }
    }
  }
}

TEST_F(Layer, RefusesBadArgumentsWithResultCodes) {
  App app({XR_EXT_HAND_JOINTS_MOTION_RANGE_EXTENSION_NAME});
  XrHandTrackerEXT tracker = XR_NULL_HANDLE;
  auto create = xr_struct<XrHandTrackerCreateInfoEXT>(XR_TYPE_HAND_TRACKER_CREATE_INFO_EXT);
  create.hand = static_cast<XrHandEXT>(3);
  create.handJointSet = XR_HAND_JOINT_SET_DEFAULT_EXT;
  EXPECT_EQ(app.create_tracker(app.session, &create, &tracker), XR_ERROR_VALIDATION_FAILURE);
  create.hand = XR_HAND_LEFT_EXT;
  create.handJointSet = static_cast<XrHandJointSetEXT>(7);
  EXPECT_EQ(app.create_tracker(app.session, &create, &tracker), XR_ERROR_VALIDATION_FAILURE);
  create.handJointSet = XR_HAND_JOINT_SET_DEFAULT_EXT;
  create.type = XR_TYPE_SESSION_CREATE_INFO;
  EXPECT_EQ(app.create_tracker(app.session, &create, &tracker), XR_ERROR_VALIDATION_FAILURE);

  EXPECT_EQ(app.locate_hand(0, 0), XR_ERROR_TIME_INVALID);
  EXPECT_EQ(app.locate_hand(0, -5), XR_ERROR_TIME_INVALID);

  XrHandJointLocationEXT joints[XR_HAND_JOINT_COUNT_EXT];
  auto locations = xr_struct<XrHandJointLocationsEXT>(XR_TYPE_HAND_JOINT_LOCATIONS_EXT);
  locations.jointCount = XR_HAND_JOINT_COUNT_EXT - 1;
  locations.jointLocations = joints;
  auto info = xr_struct<XrHandJointsLocateInfoEXT>(XR_TYPE_HAND_JOINTS_LOCATE_INFO_EXT);
  info.baseSpace = app.local;
  info.time = app.now();
  EXPECT_EQ(app.locate(app.trackers[0], &info, &locations), XR_ERROR_VALIDATION_FAILURE);
  locations.jointCount = XR_HAND_JOINT_COUNT_EXT;
  locations.jointLocations = nullptr;
  EXPECT_EQ(app.locate(app.trackers[0], &info, &locations), XR_ERROR_VALIDATION_FAILURE);
  locations.jointLocations = joints;

  XrHandJointVelocityEXT velocity[XR_HAND_JOINT_COUNT_EXT];
  auto velocities = xr_struct<XrHandJointVelocitiesEXT>(XR_TYPE_HAND_JOINT_VELOCITIES_EXT);
  velocities.jointCount = 3;
  velocities.jointVelocities = velocity;
  locations.next = &velocities;
  EXPECT_EQ(app.locate(app.trackers[0], &info, &locations), XR_ERROR_VALIDATION_FAILURE);
  locations.next = nullptr;

  info.baseSpace = XR_NULL_HANDLE;
  EXPECT_EQ(app.locate(app.trackers[0], &info, &locations), XR_ERROR_HANDLE_INVALID);
  info.baseSpace = app.local;
  info.type = XR_TYPE_SPACE_LOCATION;
  EXPECT_EQ(app.locate(app.trackers[0], &info, &locations), XR_ERROR_VALIDATION_FAILURE);
  info.type = XR_TYPE_HAND_JOINTS_LOCATE_INFO_EXT;

  auto range = xr_struct<XrHandJointsMotionRangeInfoEXT>(XR_TYPE_HAND_JOINTS_MOTION_RANGE_INFO_EXT);
  range.handJointsMotionRange = static_cast<XrHandJointsMotionRangeEXT>(9);
  info.next = &range;
  EXPECT_EQ(app.locate(app.trackers[0], &info, &locations), XR_ERROR_VALIDATION_FAILURE);
  range.handJointsMotionRange = XR_HAND_JOINTS_MOTION_RANGE_CONFORMING_TO_CONTROLLER_EXT;
  EXPECT_EQ(app.locate(app.trackers[0], &info, &locations), XR_SUCCESS);
  info.next = nullptr;

  // The aim state without XR_FB_hand_tracking_aim enabled.
  auto aim = xr_struct<XrHandTrackingAimStateFB>(XR_TYPE_HAND_TRACKING_AIM_STATE_FB);
  locations.next = &aim;
  EXPECT_EQ(app.locate(app.trackers[0], &info, &locations), XR_ERROR_VALIDATION_FAILURE);
  locations.next = nullptr;

  // A destroyed tracker is an invalid handle, not a crash.
  ASSERT_EQ(app.destroy_tracker(app.trackers[1]), XR_SUCCESS);
  EXPECT_EQ(app.locate(app.trackers[1], &info, &locations), XR_ERROR_HANDLE_INVALID);
  EXPECT_EQ(app.destroy_tracker(app.trackers[1]), XR_ERROR_HANDLE_INVALID);
  app.trackers[1] = XR_NULL_HANDLE;
}

/// Without XR_EXT_hand_tracking enabled the functions are unsupported (the spec's rule).
TEST_F(Layer, HidesItsFunctionsWhenTheExtensionIsNotEnabled) {
  const char *ext[] = {XR_MND_HEADLESS_EXTENSION_NAME};
  auto info = xr_struct<XrInstanceCreateInfo>(XR_TYPE_INSTANCE_CREATE_INFO);
  std::snprintf(info.applicationInfo.applicationName, XR_MAX_APPLICATION_NAME_SIZE, "plain");
  info.applicationInfo.apiVersion = XR_CURRENT_API_VERSION;
  info.enabledExtensionCount = 1;
  info.enabledExtensionNames = ext;
  XrInstance instance = XR_NULL_HANDLE;
  ASSERT_EQ(xrCreateInstance(&info, &instance), XR_SUCCESS);
  PFN_xrVoidFunction f = nullptr;
  EXPECT_EQ(xrGetInstanceProcAddr(instance, "xrLocateHandJointsEXT", &f),
            XR_ERROR_FUNCTION_UNSUPPORTED);
  EXPECT_EQ(xrDestroyInstance(instance), XR_SUCCESS);
}

/// STYLE.md practice 8: the per-frame call allocates nothing (counted on the calling thread:
/// the layer's work happens there).
TEST_F(Layer, LocatingDoesNotAllocate) {
  App app({XR_FB_HAND_TRACKING_AIM_EXTENSION_NAME});
  app.chain_aim = true;  // the gestures stage runs per call too
  wait_active(app, 0);
  wait_active(app, 1);
  const long before = gk::test::allocations_this_thread();
  int active = 0;
  for (int i = 0; i < 2000; ++i) {
    for (int h = 0; h < 2; ++h) {
      ASSERT_EQ(app.locate_hand(h, app.now(kInHistory_ns)), XR_SUCCESS);
      active += app.locations.isActive ? 1 : 0;
    }
  }
  EXPECT_EQ(gk::test::allocations_this_thread() - before, 0);
  EXPECT_EQ(active, 4000);
}

/// The judge works: the validation layer stacked above ours reports a bad call into its log
/// (so the sample's session with an empty log means something).
TEST_F(Layer, ValidationLayerAboveReportsABadCall) {
  char log_path[512];
  std::snprintf(log_path, sizeof log_path, "%s/validation-%d.txt", GK_XR_CONFIG_DIR,
                static_cast<int>(::getpid()));
  const std::string log = log_path;
  std::remove(log.c_str());
  setenv("XR_CORE_VALIDATION_EXPORT_TYPE", "text", 1);
  setenv("XR_CORE_VALIDATION_FILE_NAME", log.c_str(), 1);
  char layers[128];
  std::snprintf(layers, sizeof layers, "%s:%s", kValidation, kOurs);
  gk::test::xr::use_loader_environment(layers);
  {
    App app;
    wait_active(app, 0);
    auto locations = xr_struct<XrHandJointLocationsEXT>(XR_TYPE_HAND_JOINT_LOCATIONS_EXT);
    locations.jointCount = XR_HAND_JOINT_COUNT_EXT;
    locations.jointLocations = app.joints;
    auto info = xr_struct<XrHandJointsLocateInfoEXT>(XR_TYPE_SPACE_LOCATION);  // wrong type
    info.baseSpace = app.local;
    info.time = app.now();
    EXPECT_NE(app.locate(app.trackers[0], &info, &locations), XR_SUCCESS);
    EXPECT_EQ(app.locate_hand(0, app.now(kInHistory_ns)), XR_SUCCESS);  // a good call works
  }
  std::ifstream in(log);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find("VALID_ERROR"), std::string::npos) << text.str();
  EXPECT_NE(text.str().find("XrHandJointsLocateInfoEXT"), std::string::npos) << text.str();
  std::remove(log.c_str());
  unsetenv("XR_CORE_VALIDATION_FILE_NAME");
}

}  // namespace
