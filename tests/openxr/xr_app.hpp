// SPDX-License-Identifier: Apache-2.0
// A minimal OpenXR application for the layer's tests and benchmark: Khronos' loader, the test
// runtime of tests/openxr and the layers a test names, set up through the loader's environment
// variables before the instance is made (the loader reads them in xrCreateInstance).
#pragma once

#include <ctime>
#define XR_USE_TIMESPEC
#include <openxr/openxr.h>
#include <openxr/openxr_platform.h>

#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

namespace gk::test::xr {

template <typename T>
T xr_struct(XrStructureType type, void *next = nullptr) {
  T s{};
  s.type = type;
  s.next = next;
  return s;
}

/// Points the loader at the test runtime and the layer manifests of this build (paths compiled
/// in by tests/openxr/CMakeLists.txt), with @p layers enabled in that order (nearest the app
/// first), and no implicit layer from the home directory.
inline void use_loader_environment(const std::string &layers) {
  setenv("XR_RUNTIME_JSON", GK_XR_RUNTIME_JSON, 1);
  setenv("XR_API_LAYER_PATH", GK_XR_EXPLICIT_DIR ":" GK_XR_VALIDATION_DIR, 1);
  setenv("XR_ENABLE_API_LAYERS", layers.c_str(), 1);
  for (const char *v : {"XDG_CONFIG_HOME", "XDG_DATA_HOME", "XDG_CONFIG_DIRS", "XDG_DATA_DIRS"}) {
    setenv(v, GK_XR_EMPTY_DIR, 1);
  }
}

/// Calibrated simulated gloves: a pose calibration of sim:// stored once per build tree
/// (gk_openxr_store_calibration runs the simulator's calibration script faster than real time)
/// in GK_XR_CONFIG_DIR, which becomes GLOVEKIT_CONFIG_DIR, so that the layer's sim:// is
/// tracking from its first frame. Returns false if the helper failed.
inline bool use_calibrated_sim() {
  // (Literal paths glued with snprintf: GCC 12 warns falsely on std::string + literal here.)
  mkdir(GK_XR_CONFIG_DIR, 0700);
  const char *marker = GK_XR_CONFIG_DIR "/stored";
  struct stat st {};
  if (stat(marker, &st) != 0) {
    if (std::system(GK_XR_STORE_CALIBRATION " " GK_XR_CONFIG_DIR) != 0) return false;
    std::FILE *f = std::fopen(marker, "w");
    if (f == nullptr) return false;
    std::fclose(f);
  }
  setenv("GLOVEKIT_CONFIG_DIR", GK_XR_CONFIG_DIR, 1);
  setenv("GLOVEKIT_OPENXR_URI", "sim://", 1);
  return true;
}

inline void check(XrResult r, const char *what) {
  if (XR_FAILED(r)) {
    char message[256];
    std::snprintf(message, sizeof message, "%s: XrResult %d", what, static_cast<int>(r));
    throw std::runtime_error(message);
  }
}

/// An instance with XR_EXT_hand_tracking (and the given extra extensions), a headless session,
/// a LOCAL space and a tracker per hand.
class App {
 public:
  explicit App(std::vector<const char *> extra_extensions = {}) {
    std::vector<const char *> ext{XR_EXT_HAND_TRACKING_EXTENSION_NAME,
                                  XR_MND_HEADLESS_EXTENSION_NAME,
                                  XR_KHR_CONVERT_TIMESPEC_TIME_EXTENSION_NAME};
    ext.insert(ext.end(), extra_extensions.begin(), extra_extensions.end());
    auto info = xr_struct<XrInstanceCreateInfo>(XR_TYPE_INSTANCE_CREATE_INFO);
    std::snprintf(info.applicationInfo.applicationName, XR_MAX_APPLICATION_NAME_SIZE,
                  "gk_openxr_tests");
    info.applicationInfo.apiVersion = XR_CURRENT_API_VERSION;
    info.enabledExtensionCount = static_cast<uint32_t>(ext.size());
    info.enabledExtensionNames = ext.data();
    check(xrCreateInstance(&info, &instance), "xrCreateInstance");
    auto get = xr_struct<XrSystemGetInfo>(XR_TYPE_SYSTEM_GET_INFO);
    get.formFactor = XR_FORM_FACTOR_HEAD_MOUNTED_DISPLAY;
    check(xrGetSystem(instance, &get, &system), "xrGetSystem");
    auto session_info = xr_struct<XrSessionCreateInfo>(XR_TYPE_SESSION_CREATE_INFO);
    session_info.systemId = system;
    check(xrCreateSession(instance, &session_info, &session), "xrCreateSession");
    auto space_info = xr_struct<XrReferenceSpaceCreateInfo>(XR_TYPE_REFERENCE_SPACE_CREATE_INFO);
    space_info.referenceSpaceType = XR_REFERENCE_SPACE_TYPE_LOCAL;
    space_info.poseInReferenceSpace.orientation.w = 1.0f;
    check(xrCreateReferenceSpace(session, &space_info, &local), "xrCreateReferenceSpace");
    proc("xrCreateHandTrackerEXT", create_tracker);
    proc("xrDestroyHandTrackerEXT", destroy_tracker);
    proc("xrLocateHandJointsEXT", locate);
    proc("xrConvertTimespecTimeToTimeKHR", to_time);
    for (int h = 0; h < 2; ++h) {
      auto t = xr_struct<XrHandTrackerCreateInfoEXT>(XR_TYPE_HAND_TRACKER_CREATE_INFO_EXT);
      t.hand = h == 0 ? XR_HAND_LEFT_EXT : XR_HAND_RIGHT_EXT;
      t.handJointSet = XR_HAND_JOINT_SET_DEFAULT_EXT;
      check(create_tracker(session, &t, &trackers[h]), "xrCreateHandTrackerEXT");
    }
  }
  ~App() {
    if (instance != XR_NULL_HANDLE) xrDestroyInstance(instance);  // Children go with it.
  }
  App(const App &) = delete;
  App &operator=(const App &) = delete;

  template <typename F>
  void proc(const char *name, F &out) {
    PFN_xrVoidFunction f = nullptr;
    check(xrGetInstanceProcAddr(instance, name, &f), name);
    out = reinterpret_cast<F>(f);
  }

  /// The runtime's XrTime of CLOCK_MONOTONIC now, plus @p ahead_ns.
  XrTime now(int64_t ahead_ns = 0) const {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    XrTime t = 0;
    check(to_time(instance, &ts, &t), "xrConvertTimespecTimeToTimeKHR");
    return t + ahead_ns;
  }

  /// Locates hand @p h (0 left, 1 right) in LOCAL at @p time, velocities included (and the
  /// XR_FB_hand_tracking_aim state when `chain_aim` is set).
  XrResult locate_hand(int h, XrTime time) {
    aim = xr_struct<XrHandTrackingAimStateFB>(XR_TYPE_HAND_TRACKING_AIM_STATE_FB);
    velocities = xr_struct<XrHandJointVelocitiesEXT>(XR_TYPE_HAND_JOINT_VELOCITIES_EXT,
                                                     chain_aim ? &aim : nullptr);
    velocities.jointCount = XR_HAND_JOINT_COUNT_EXT;
    velocities.jointVelocities = velocity;
    locations = xr_struct<XrHandJointLocationsEXT>(XR_TYPE_HAND_JOINT_LOCATIONS_EXT, &velocities);
    locations.jointCount = XR_HAND_JOINT_COUNT_EXT;
    locations.jointLocations = joints;
    auto info = xr_struct<XrHandJointsLocateInfoEXT>(XR_TYPE_HAND_JOINTS_LOCATE_INFO_EXT);
    info.baseSpace = local;
    info.time = time;
    return locate(trackers[h], &info, &locations);
  }

  XrInstance instance = XR_NULL_HANDLE;
  XrSystemId system = XR_NULL_SYSTEM_ID;
  XrSession session = XR_NULL_HANDLE;
  XrSpace local = XR_NULL_HANDLE;
  XrHandTrackerEXT trackers[2] = {XR_NULL_HANDLE, XR_NULL_HANDLE};
  PFN_xrCreateHandTrackerEXT create_tracker = nullptr;
  PFN_xrDestroyHandTrackerEXT destroy_tracker = nullptr;
  PFN_xrLocateHandJointsEXT locate = nullptr;
  PFN_xrConvertTimespecTimeToTimeKHR to_time = nullptr;
  XrHandJointLocationEXT joints[XR_HAND_JOINT_COUNT_EXT]{};
  XrHandJointVelocityEXT velocity[XR_HAND_JOINT_COUNT_EXT]{};
  XrHandJointVelocitiesEXT velocities{};
  XrHandJointLocationsEXT locations{};
  bool chain_aim = false;
  XrHandTrackingAimStateFB aim{};
};

}  // namespace gk::test::xr
