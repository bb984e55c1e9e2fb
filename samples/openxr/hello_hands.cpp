// SPDX-License-Identifier: Apache-2.0
// hello_hands: an ordinary OpenXR application that prints both hands' joints through
// XR_EXT_hand_tracking. It knows nothing of GloveKit: with the GloveKit layer enabled
// (docs/openxr.md) the hands are the gloves'.
//
//   gk_openxr_hello [--seconds S] [--print-every N] [--require-active] [--aim]
//
// It creates an instance with XR_EXT_hand_tracking (and XR_MND_headless where the runtime has it:
// no graphics API is needed; with --aim also XR_FB_hand_tracking_aim where the headers and the
// runtime have it, whose XrHandTrackingAimStateFB it asks at every frame and prints), runs
// a session for S seconds (default 5), locates both hands at every frame's predicted display time
// in the LOCAL space and prints the palm, wrist and the index and thumb tips every N frames
// (default 45). --require-active exits 1 if a hand was never active. Exit status: 0, 1 for a failed
// OpenXR call, 2 for bad usage.
#include <openxr/openxr.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

/// An OpenXR input or output structure: zeroed, with its type (and `next` chain) set. (The
/// usual `XrFoo foo{XR_TYPE_FOO}` leaves the other members to value-initialisation too, but
/// -Wmissing-field-initializers flags it.)
template <typename T>
T xr_struct(XrStructureType type, void *next = nullptr) {
  T s{};
  s.type = type;
  s.next = next;
  return s;
}

struct Failure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

void check(XrResult r, const char *what) {
  if (XR_FAILED(r)) throw Failure(std::string(what) + " failed: XrResult " + std::to_string(r));
}

template <typename F>
F proc(XrInstance instance, const char *name) {
  PFN_xrVoidFunction f = nullptr;
  check(xrGetInstanceProcAddr(instance, name, &f), name);
  return reinterpret_cast<F>(f);
}

bool runtime_has(const char *extension) {
  uint32_t count = 0;
  check(xrEnumerateInstanceExtensionProperties(nullptr, 0, &count, nullptr),
        "xrEnumerateInstanceExtensionProperties");
  std::vector<XrExtensionProperties> props(
      count, xr_struct<XrExtensionProperties>(XR_TYPE_EXTENSION_PROPERTIES));
  check(xrEnumerateInstanceExtensionProperties(nullptr, count, &count, props.data()),
        "xrEnumerateInstanceExtensionProperties");
  for (const auto &p : props) {
    if (std::strcmp(p.extensionName, extension) == 0) return true;
  }
  return false;
}

struct Options {
  double seconds = 5.0;
  long print_every = 45;
  bool require_active = false;
  bool aim = false;
};

int run(const Options &opt) {
  if (!runtime_has(XR_EXT_HAND_TRACKING_EXTENSION_NAME)) {
    std::fprintf(stderr,
                 "hello_hands: no %s here: enable the GloveKit layer (GLOVEKIT_OPENXR=1, "
                 "docs/openxr.md)\n",
                 XR_EXT_HAND_TRACKING_EXTENSION_NAME);
    return 1;
  }
  std::vector<const char *> extensions{XR_EXT_HAND_TRACKING_EXTENSION_NAME};
  const bool headless = runtime_has(XR_MND_HEADLESS_EXTENSION_NAME);
  if (headless) extensions.push_back(XR_MND_HEADLESS_EXTENSION_NAME);
#ifdef XR_FB_hand_tracking_aim
  const bool aim = opt.aim && runtime_has(XR_FB_HAND_TRACKING_AIM_EXTENSION_NAME);
  if (aim) {
    extensions.push_back(XR_FB_HAND_TRACKING_AIM_EXTENSION_NAME);
    std::printf("aim: %s enabled\n", XR_FB_HAND_TRACKING_AIM_EXTENSION_NAME);
  }
#endif

  auto create = xr_struct<XrInstanceCreateInfo>(XR_TYPE_INSTANCE_CREATE_INFO);
  std::snprintf(create.applicationInfo.applicationName, XR_MAX_APPLICATION_NAME_SIZE,
                "gk_openxr_hello");
  create.applicationInfo.apiVersion = XR_CURRENT_API_VERSION;
  create.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  create.enabledExtensionNames = extensions.data();
  XrInstance instance = XR_NULL_HANDLE;
  check(xrCreateInstance(&create, &instance), "xrCreateInstance");

  int status = 0;
  try {
    auto system_info = xr_struct<XrSystemGetInfo>(XR_TYPE_SYSTEM_GET_INFO);
    system_info.formFactor = XR_FORM_FACTOR_HEAD_MOUNTED_DISPLAY;
    XrSystemId system = XR_NULL_SYSTEM_ID;
    check(xrGetSystem(instance, &system_info, &system), "xrGetSystem");
    auto hand_props =
        xr_struct<XrSystemHandTrackingPropertiesEXT>(XR_TYPE_SYSTEM_HAND_TRACKING_PROPERTIES_EXT);
    auto props = xr_struct<XrSystemProperties>(XR_TYPE_SYSTEM_PROPERTIES, &hand_props);
    check(xrGetSystemProperties(instance, system, &props), "xrGetSystemProperties");
    std::printf("system \"%s\", hand tracking %s\n", props.systemName,
                hand_props.supportsHandTracking ? "supported" : "NOT supported");
    if (!hand_props.supportsHandTracking) throw Failure("the system has no hand tracking");
    if (!headless) throw Failure("this sample runs headless only (XR_MND_headless)");

    auto session_info = xr_struct<XrSessionCreateInfo>(XR_TYPE_SESSION_CREATE_INFO);
    session_info.systemId = system;
    XrSession session = XR_NULL_HANDLE;
    check(xrCreateSession(instance, &session_info, &session), "xrCreateSession");
    auto space_info = xr_struct<XrReferenceSpaceCreateInfo>(XR_TYPE_REFERENCE_SPACE_CREATE_INFO);
    space_info.referenceSpaceType = XR_REFERENCE_SPACE_TYPE_LOCAL;
    space_info.poseInReferenceSpace.orientation.w = 1.0f;
    XrSpace local = XR_NULL_HANDLE;
    check(xrCreateReferenceSpace(session, &space_info, &local), "xrCreateReferenceSpace");

    auto create_tracker = proc<PFN_xrCreateHandTrackerEXT>(instance, "xrCreateHandTrackerEXT");
    auto destroy_tracker = proc<PFN_xrDestroyHandTrackerEXT>(instance, "xrDestroyHandTrackerEXT");
    auto locate_joints = proc<PFN_xrLocateHandJointsEXT>(instance, "xrLocateHandJointsEXT");
    XrHandTrackerEXT trackers[2] = {XR_NULL_HANDLE, XR_NULL_HANDLE};
    const char *names[2] = {"left", "right"};
    for (int h = 0; h < 2; ++h) {
      auto info = xr_struct<XrHandTrackerCreateInfoEXT>(XR_TYPE_HAND_TRACKER_CREATE_INFO_EXT);
      info.hand = h == 0 ? XR_HAND_LEFT_EXT : XR_HAND_RIGHT_EXT;
      info.handJointSet = XR_HAND_JOINT_SET_DEFAULT_EXT;
      check(create_tracker(session, &info, &trackers[h]), "xrCreateHandTrackerEXT");
    }

    bool running = false, done = false, exit_requested = false;
    long frames = 0, active[2] = {0, 0};
    long first_active[2] = {-1, -1}, dropouts[2] = {0, 0};  // inactive after the first active
    XrTime first_time = 0;
    while (!done) {
      auto event = xr_struct<XrEventDataBuffer>(XR_TYPE_EVENT_DATA_BUFFER);
      while (xrPollEvent(instance, &event) == XR_SUCCESS) {
        if (event.type == XR_TYPE_EVENT_DATA_SESSION_STATE_CHANGED) {
          const auto &changed = *reinterpret_cast<XrEventDataSessionStateChanged *>(&event);
          if (changed.state == XR_SESSION_STATE_READY) {
            auto begin = xr_struct<XrSessionBeginInfo>(XR_TYPE_SESSION_BEGIN_INFO);
            begin.primaryViewConfigurationType = XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO;
            check(xrBeginSession(session, &begin), "xrBeginSession");
            running = true;
          } else if (changed.state == XR_SESSION_STATE_STOPPING) {
            check(xrEndSession(session), "xrEndSession");
            running = false;
          } else if (changed.state == XR_SESSION_STATE_EXITING ||
                     changed.state == XR_SESSION_STATE_LOSS_PENDING) {
            done = true;
          }
        }
        event = xr_struct<XrEventDataBuffer>(XR_TYPE_EVENT_DATA_BUFFER);
      }
      if (!running) continue;

      auto wait = xr_struct<XrFrameWaitInfo>(XR_TYPE_FRAME_WAIT_INFO);
      auto frame = xr_struct<XrFrameState>(XR_TYPE_FRAME_STATE);
      check(xrWaitFrame(session, &wait, &frame), "xrWaitFrame");
      auto begin = xr_struct<XrFrameBeginInfo>(XR_TYPE_FRAME_BEGIN_INFO);
      check(xrBeginFrame(session, &begin), "xrBeginFrame");
      if (first_time == 0) first_time = frame.predictedDisplayTime;
      const double t_s = static_cast<double>(frame.predictedDisplayTime - first_time) * 1e-9;
      const bool print = frames % opt.print_every == 0;
      for (int h = 0; h < 2; ++h) {
        XrHandJointLocationEXT joints[XR_HAND_JOINT_COUNT_EXT];
        XrHandJointVelocityEXT velocities[XR_HAND_JOINT_COUNT_EXT];
        auto velocity_info = xr_struct<XrHandJointVelocitiesEXT>(XR_TYPE_HAND_JOINT_VELOCITIES_EXT);
        velocity_info.jointCount = XR_HAND_JOINT_COUNT_EXT;
        velocity_info.jointVelocities = velocities;
        auto locations =
            xr_struct<XrHandJointLocationsEXT>(XR_TYPE_HAND_JOINT_LOCATIONS_EXT, &velocity_info);
        locations.jointCount = XR_HAND_JOINT_COUNT_EXT;
        locations.jointLocations = joints;
        auto locate = xr_struct<XrHandJointsLocateInfoEXT>(XR_TYPE_HAND_JOINTS_LOCATE_INFO_EXT);
        locate.baseSpace = local;
        locate.time = frame.predictedDisplayTime;
        check(locate_joints(trackers[h], &locate, &locations), "xrLocateHandJointsEXT");
#ifdef XR_FB_hand_tracking_aim
        // The aim state in a locate of its own, chained straight to the locations: Khronos' core
        // validation layer (1.0.20) checks each chained structure's own next chain against the
        // structures that extend it, so XrHandTrackingAimStateFB after XrHandJointVelocitiesEXT
        // (or the other way round) is reported as invalid although both extend the locations.
        auto aim_state = xr_struct<XrHandTrackingAimStateFB>(XR_TYPE_HAND_TRACKING_AIM_STATE_FB);
        if (aim) {
          XrHandJointLocationEXT aim_joints[XR_HAND_JOINT_COUNT_EXT];
          auto aim_locations =
              xr_struct<XrHandJointLocationsEXT>(XR_TYPE_HAND_JOINT_LOCATIONS_EXT, &aim_state);
          aim_locations.jointCount = XR_HAND_JOINT_COUNT_EXT;
          aim_locations.jointLocations = aim_joints;
          check(locate_joints(trackers[h], &locate, &aim_locations), "xrLocateHandJointsEXT (aim)");
        }
#endif
        if (locations.isActive) {
          ++active[h];
          if (first_active[h] < 0) first_active[h] = frames;
        } else if (first_active[h] >= 0) {
          ++dropouts[h];
        }
        if (!print) continue;
        if (!locations.isActive) {
          std::printf("t=%6.2f s %-5s inactive\n", t_s, names[h]);
          continue;
        }
        std::printf("t=%6.2f s %-5s", t_s, names[h]);
        const struct {
          XrHandJointEXT joint;
          const char *name;
        } shown[] = {{XR_HAND_JOINT_PALM_EXT, "palm"},
                     {XR_HAND_JOINT_WRIST_EXT, "wrist"},
                     {XR_HAND_JOINT_THUMB_TIP_EXT, "thumb_tip"},
                     {XR_HAND_JOINT_INDEX_TIP_EXT, "index_tip"}};
        for (const auto &s : shown) {
          const XrHandJointLocationEXT &j = joints[s.joint];
          if ((j.locationFlags & XR_SPACE_LOCATION_POSITION_VALID_BIT) == 0) {
            std::printf(" %s -", s.name);
          } else {
            std::printf(" %s %+.3f %+.3f %+.3f", s.name, j.pose.position.x, j.pose.position.y,
                        j.pose.position.z);
          }
        }
        const XrHandJointVelocityEXT &v = velocities[XR_HAND_JOINT_INDEX_TIP_EXT];
        if (v.velocityFlags & XR_SPACE_VELOCITY_LINEAR_VALID_BIT) {
          std::printf(" index_tip_v %+.2f %+.2f %+.2f m/s", v.linearVelocity.x, v.linearVelocity.y,
                      v.linearVelocity.z);
        }
#ifdef XR_FB_hand_tracking_aim
        if (aim && (aim_state.status & XR_HAND_TRACKING_AIM_VALID_BIT_FB) != 0) {
          std::printf(" aim %+.3f %+.3f %+.3f pinch_index %.2f", aim_state.aimPose.position.x,
                      aim_state.aimPose.position.y, aim_state.aimPose.position.z,
                      aim_state.pinchStrengthIndex);
        }
#endif
        std::printf("\n");
      }
      auto end = xr_struct<XrFrameEndInfo>(XR_TYPE_FRAME_END_INFO);
      end.displayTime = frame.predictedDisplayTime;
      end.environmentBlendMode = XR_ENVIRONMENT_BLEND_MODE_OPAQUE;
      check(xrEndFrame(session, &end), "xrEndFrame");
      ++frames;
      if (!exit_requested && t_s >= opt.seconds) {
        check(xrRequestExitSession(session), "xrRequestExitSession");
        exit_requested = true;
      }
    }
    std::printf("frames %ld over %.1f s; active: left %ld, right %ld\n", frames, opt.seconds,
                active[0], active[1]);
    for (int h = 0; h < 2; ++h) {
      std::printf("%s: first active at frame %ld, inactive in %ld frames after it\n", names[h],
                  first_active[h], dropouts[h]);
    }
    for (XrHandTrackerEXT t : trackers) check(destroy_tracker(t), "xrDestroyHandTrackerEXT");
    check(xrDestroySpace(local), "xrDestroySpace");
    check(xrDestroySession(session), "xrDestroySession");
    if (opt.require_active && (active[0] == 0 || active[1] == 0)) {
      std::fprintf(stderr, "hello_hands: a hand was never active (--require-active)\n");
      status = 1;
    }
  } catch (const Failure &e) {
    std::fprintf(stderr, "hello_hands: %s\n", e.what());
    status = 1;
  }
  xrDestroyInstance(instance);
  return status;
}

}  // namespace

int main(int argc, char **argv) {
  Options opt;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    char *end = nullptr;
    if (arg == "--seconds" && i + 1 < argc) {
      opt.seconds = std::strtod(argv[++i], &end);
      if (*end != '\0' || !(opt.seconds > 0)) {
        std::fprintf(stderr, "hello_hands: --seconds needs a positive number\n");
        return 2;
      }
    } else if (arg == "--print-every" && i + 1 < argc) {
      opt.print_every = std::strtol(argv[++i], &end, 10);
      if (*end != '\0' || opt.print_every <= 0) {
        std::fprintf(stderr, "hello_hands: --print-every needs a positive whole number\n");
        return 2;
      }
    } else if (arg == "--require-active") {
      opt.require_active = true;
    } else if (arg == "--aim") {
      opt.aim = true;
    } else {
      std::fprintf(stderr,
                   "usage: gk_openxr_hello [--seconds S] [--print-every N] [--require-active] "
                   "[--aim]\n");
      return 2;
    }
  }
  try {
    return run(opt);
  } catch (const Failure &e) {
    std::fprintf(stderr, "hello_hands: %s\n", e.what());
    return 1;
  }
}
