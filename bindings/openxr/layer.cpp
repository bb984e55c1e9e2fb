// SPDX-License-Identifier: Apache-2.0
// XR_APILAYER_GLOVEKIT_hand_tracking: an OpenXR API layer that gives any application
// XR_EXT_hand_tracking (and XR_EXT_hand_joints_motion_range, XR_FB_hand_tracking_aim) from
// GloveKit gloves
// (docs/openxr.md). It answers the hand-tracking calls itself and forwards everything else to the
// next layer or the runtime. What it asks of the runtime: a LOCAL and a VIEW reference space per
// session (the body frame's anchor), xrLocateSpace, and, where offered,
// XR_KHR_convert_timespec_time (the runtime's XrTime onto GloveKit's clock).
#include <ctime>
// XR_KHR_convert_timespec_time's functions take a struct timespec (openxr_platform.h).
#define XR_USE_TIMESPEC
#include <openxr/openxr.h>
#include <openxr/openxr_platform.h>

#include "glove_source.hpp"
#include "hand_math.hpp"
#include "loader_negotiation.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#if defined(_WIN32)
#define GK_XR_LAYER_EXPORT extern "C" __declspec(dllexport)
#else
#define GK_XR_LAYER_EXPORT extern "C" __attribute__((visibility("default")))
#endif

namespace gk::openxr {
namespace {

constexpr const char *kLayerName = "XR_APILAYER_GLOVEKIT_hand_tracking";

/// The next element's entry points of one instance.
struct InstanceData {
  XrInstance instance = XR_NULL_HANDLE;
  PFN_xrGetInstanceProcAddr next_gipa = nullptr;
  PFN_xrDestroyInstance destroy_instance = nullptr;
  PFN_xrGetSystemProperties get_system_properties = nullptr;
  PFN_xrCreateSession create_session = nullptr;
  PFN_xrDestroySession destroy_session = nullptr;
  PFN_xrCreateReferenceSpace create_reference_space = nullptr;
  PFN_xrDestroySpace destroy_space = nullptr;
  PFN_xrLocateSpace locate_space = nullptr;
  PFN_xrPollEvent poll_event = nullptr;
  /// Set when the runtime took XR_KHR_convert_timespec_time (the layer asks for it).
  PFN_xrConvertTimeToTimespecTimeKHR time_to_timespec = nullptr;
  bool hand_tracking_enabled = false;  ///< The application enabled XR_EXT_hand_tracking.
  bool motion_range_enabled = false;   ///< ... and XR_EXT_hand_joints_motion_range.
  bool aim_enabled = false;            ///< ... and XR_FB_hand_tracking_aim.
};

/// One session: its anchor spaces and the heading calibration.
struct SessionData {
  XrSession session = XR_NULL_HANDLE;
  InstanceData *instance = nullptr;
  XrSpace local_space = XR_NULL_HANDLE;  ///< The layer's own LOCAL space: the anchor's frame.
  XrSpace view_space = XR_NULL_HANDLE;   ///< The layer's own VIEW space: the headset.
  std::unique_ptr<GloveSource> glove;    ///< Opened with the session's first hand tracker.
  std::mutex anchor_mutex;               ///< Guards the three fields below (trackers may race).
  Pose local_from_body;                  ///< The heading calibration.
  bool anchored_to_head = false;         ///< False: the fallback (head at LOCAL's origin).
  bool recentre = true;                  ///< Take the next headset pose as the new anchor.
};

struct Tracker {
  SessionData *session = nullptr;
  gk_side side = GK_SIDE_LEFT;
  /// XR_FB_hand_tracking_aim: pinch strengths, pinch states (hysteresis) and the aim pose from
  /// the gestures stage (docs/gestures.md); null without the extension.
  gk_gesture_tracker *gestures = nullptr;
  std::mutex gestures_mutex;  ///< gk_gesture_tracker_update() is one thread at a time.
  ~Tracker() { gk_gesture_tracker_destroy(gestures); }
};

/// Every live handle the layer knows. Looked up on every call: a hash lookup under one mutex,
/// no allocation.
struct Registry {
  std::mutex mutex;
  std::unordered_map<XrInstance, std::unique_ptr<InstanceData>> instances;
  std::unordered_map<XrSession, std::unique_ptr<SessionData>> sessions;
  std::unordered_set<Tracker *> trackers;
};

Registry &registry() {
  static Registry r;
  return r;
}

InstanceData *find_instance(XrInstance instance) {
  std::lock_guard lock(registry().mutex);
  auto it = registry().instances.find(instance);
  return it == registry().instances.end() ? nullptr : it->second.get();
}

SessionData *find_session(XrSession session) {
  std::lock_guard lock(registry().mutex);
  auto it = registry().sessions.find(session);
  return it == registry().sessions.end() ? nullptr : it->second.get();
}

Tracker *find_tracker(XrHandTrackerEXT handle) {
  auto *tracker = reinterpret_cast<Tracker *>(handle);
  std::lock_guard lock(registry().mutex);
  return registry().trackers.count(tracker) != 0 ? tracker : nullptr;
}

/// The device URI: GLOVEKIT_OPENXR_URI, else auto:// (the local service, else sim://).
std::string glove_uri() {
  const char *uri = std::getenv("GLOVEKIT_OPENXR_URI");
  return uri != nullptr && uri[0] != '\0' ? uri : "auto://";
}

/// The runtime's XrTime on GloveKit's clock (gk_now_ns(): CLOCK_MONOTONIC on Linux). With
/// XR_KHR_convert_timespec_time the runtime converts; without it XrTime is taken to be
/// CLOCK_MONOTONIC nanoseconds already, as Monado's is (docs/openxr.md "Time").
int64_t to_glovekit_ns(const InstanceData &instance, XrTime time) {
  if (instance.time_to_timespec != nullptr) {
    timespec ts{};
    if (XR_SUCCEEDED(instance.time_to_timespec(instance.instance, time, &ts))) {
      return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
    }
  }
  return time;
}

template <typename T>
T *find_in_chain(void *next, XrStructureType type) {
  for (auto *s = static_cast<XrBaseOutStructure *>(next); s != nullptr; s = s->next) {
    if (s->type == type) return reinterpret_cast<T *>(s);
  }
  return nullptr;
}

template <typename T>
const T *find_in_chain(const void *next, XrStructureType type) {
  for (auto *s = static_cast<const XrBaseInStructure *>(next); s != nullptr; s = s->next) {
    if (s->type == type) return reinterpret_cast<const T *>(s);
  }
  return nullptr;
}

// ---- instance ----------------------------------------------------------------------------

XRAPI_ATTR XrResult XRAPI_CALL layer_get_instance_proc_addr(XrInstance instance, const char *name,
                                                            PFN_xrVoidFunction *function);

bool is_layer_extension(const char *name) {
  return std::strcmp(name, XR_EXT_HAND_TRACKING_EXTENSION_NAME) == 0 ||
         std::strcmp(name, XR_EXT_HAND_JOINTS_MOTION_RANGE_EXTENSION_NAME) == 0 ||
         std::strcmp(name, XR_FB_HAND_TRACKING_AIM_EXTENSION_NAME) == 0;
}

XRAPI_ATTR XrResult XRAPI_CALL
layer_create_api_layer_instance(const XrInstanceCreateInfo *info,
                                const XrApiLayerCreateInfo *layer_info, XrInstance *instance) {
  if (info == nullptr || instance == nullptr || layer_info == nullptr ||
      layer_info->structType != XR_LOADER_INTERFACE_STRUCT_API_LAYER_CREATE_INFO ||
      layer_info->nextInfo == nullptr ||
      layer_info->nextInfo->structType != XR_LOADER_INTERFACE_STRUCT_API_LAYER_NEXT_INFO ||
      std::strcmp(layer_info->nextInfo->layerName, kLayerName) != 0 ||
      layer_info->nextInfo->nextGetInstanceProcAddr == nullptr ||
      layer_info->nextInfo->nextCreateApiLayerInstance == nullptr) {
    return XR_ERROR_INITIALIZATION_FAILED;
  }
  auto data = std::make_unique<InstanceData>();
  // The extensions the layer provides are answered here, so the runtime does not see them (a
  // runtime without hand tracking would refuse the instance). The layer asks for the time
  // conversion in their place, and does without it if the runtime lacks it.
  std::vector<const char *> extensions;
  bool has_timespec = false;
  for (uint32_t i = 0; i < info->enabledExtensionCount; ++i) {
    const char *name = info->enabledExtensionNames[i];
    if (std::strcmp(name, XR_EXT_HAND_TRACKING_EXTENSION_NAME) == 0) {
      data->hand_tracking_enabled = true;
    } else if (std::strcmp(name, XR_EXT_HAND_JOINTS_MOTION_RANGE_EXTENSION_NAME) == 0) {
      data->motion_range_enabled = true;
    } else if (std::strcmp(name, XR_FB_HAND_TRACKING_AIM_EXTENSION_NAME) == 0) {
      data->aim_enabled = true;
    }
    if (is_layer_extension(name)) continue;
    has_timespec =
        has_timespec || std::strcmp(name, XR_KHR_CONVERT_TIMESPEC_TIME_EXTENSION_NAME) == 0;
    extensions.push_back(name);
  }
  const bool asked_timespec = !has_timespec;
  if (asked_timespec) extensions.push_back(XR_KHR_CONVERT_TIMESPEC_TIME_EXTENSION_NAME);

  XrApiLayerCreateInfo next_layer_info = *layer_info;
  next_layer_info.nextInfo = layer_info->nextInfo->next;
  XrInstanceCreateInfo next_info = *info;
  next_info.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  next_info.enabledExtensionNames = extensions.data();
  XrResult result =
      layer_info->nextInfo->nextCreateApiLayerInstance(&next_info, &next_layer_info, instance);
  bool timespec_enabled = has_timespec || asked_timespec;
  if (result == XR_ERROR_EXTENSION_NOT_PRESENT && asked_timespec) {
    extensions.pop_back();
    next_info.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
    result =
        layer_info->nextInfo->nextCreateApiLayerInstance(&next_info, &next_layer_info, instance);
    timespec_enabled = false;
  }
  if (XR_FAILED(result)) return result;

  data->instance = *instance;
  data->next_gipa = layer_info->nextInfo->nextGetInstanceProcAddr;
  auto resolve = [&](const char *name, auto &function) {
    PFN_xrVoidFunction f = nullptr;
    if (XR_SUCCEEDED(data->next_gipa(*instance, name, &f))) {
      function = reinterpret_cast<std::remove_reference_t<decltype(function)>>(f);
    }
  };
  resolve("xrDestroyInstance", data->destroy_instance);
  resolve("xrGetSystemProperties", data->get_system_properties);
  resolve("xrCreateSession", data->create_session);
  resolve("xrDestroySession", data->destroy_session);
  resolve("xrCreateReferenceSpace", data->create_reference_space);
  resolve("xrDestroySpace", data->destroy_space);
  resolve("xrLocateSpace", data->locate_space);
  resolve("xrPollEvent", data->poll_event);
  if (timespec_enabled) resolve("xrConvertTimeToTimespecTimeKHR", data->time_to_timespec);
  if (data->destroy_instance == nullptr || data->create_session == nullptr ||
      data->destroy_session == nullptr || data->create_reference_space == nullptr ||
      data->destroy_space == nullptr || data->locate_space == nullptr) {
    if (data->destroy_instance != nullptr) data->destroy_instance(*instance);
    *instance = XR_NULL_HANDLE;
    return XR_ERROR_INITIALIZATION_FAILED;
  }
  std::lock_guard lock(registry().mutex);
  registry().instances[data->instance] = std::move(data);
  return XR_SUCCESS;
}

XRAPI_ATTR XrResult XRAPI_CALL layer_destroy_instance(XrInstance instance) {
  InstanceData *data = find_instance(instance);
  if (data == nullptr) return XR_ERROR_HANDLE_INVALID;
  // Child handles go with the instance (the spec destroys them implicitly).
  std::vector<std::unique_ptr<SessionData>> sessions;
  std::unique_ptr<InstanceData> owned;
  {
    std::lock_guard lock(registry().mutex);
    auto &all = registry().sessions;
    for (auto it = all.begin(); it != all.end();) {
      if (it->second->instance == data) {
        for (auto t = registry().trackers.begin(); t != registry().trackers.end();) {
          if ((*t)->session == it->second.get()) {
            delete *t;
            t = registry().trackers.erase(t);
          } else {
            ++t;
          }
        }
        sessions.push_back(std::move(it->second));
        it = all.erase(it);
      } else {
        ++it;
      }
    }
    owned = std::move(registry().instances[instance]);
    registry().instances.erase(instance);
  }
  sessions.clear();  // Closes their gloves outside the registry lock.
  return owned->destroy_instance(instance);
}

XRAPI_ATTR XrResult XRAPI_CALL layer_get_system_properties(XrInstance instance,
                                                           XrSystemId system_id,
                                                           XrSystemProperties *properties) {
  InstanceData *data = find_instance(instance);
  if (data == nullptr) return XR_ERROR_HANDLE_INVALID;
  const XrResult result = data->get_system_properties(instance, system_id, properties);
  if (XR_SUCCEEDED(result) && data->hand_tracking_enabled) {
    if (auto *hand = find_in_chain<XrSystemHandTrackingPropertiesEXT>(
            properties->next, XR_TYPE_SYSTEM_HAND_TRACKING_PROPERTIES_EXT)) {
      hand->supportsHandTracking = XR_TRUE;
    }
  }
  return result;
}

// ---- session -----------------------------------------------------------------------------

XRAPI_ATTR XrResult XRAPI_CALL layer_create_session(XrInstance instance,
                                                    const XrSessionCreateInfo *info,
                                                    XrSession *session) {
  InstanceData *data = find_instance(instance);
  if (data == nullptr) return XR_ERROR_HANDLE_INVALID;
  const XrResult result = data->create_session(instance, info, session);
  if (XR_FAILED(result)) return result;
  auto s = std::make_unique<SessionData>();
  s->session = *session;
  s->instance = data;
  auto space_info = xr_struct<XrReferenceSpaceCreateInfo>(XR_TYPE_REFERENCE_SPACE_CREATE_INFO);
  space_info.poseInReferenceSpace.orientation.w = 1.0f;
  space_info.referenceSpaceType = XR_REFERENCE_SPACE_TYPE_LOCAL;
  if (XR_FAILED(data->create_reference_space(*session, &space_info, &s->local_space))) {
    s->local_space = XR_NULL_HANDLE;
  }
  space_info.referenceSpaceType = XR_REFERENCE_SPACE_TYPE_VIEW;
  if (XR_FAILED(data->create_reference_space(*session, &space_info, &s->view_space))) {
    s->view_space = XR_NULL_HANDLE;
  }
  std::lock_guard lock(registry().mutex);
  registry().sessions[*session] = std::move(s);
  return result;
}

XRAPI_ATTR XrResult XRAPI_CALL layer_destroy_session(XrSession session) {
  SessionData *data = find_session(session);
  if (data == nullptr) return XR_ERROR_HANDLE_INVALID;
  std::unique_ptr<SessionData> owned;
  {
    std::lock_guard lock(registry().mutex);
    for (auto t = registry().trackers.begin(); t != registry().trackers.end();) {
      if ((*t)->session == data) {
        delete *t;
        t = registry().trackers.erase(t);
      } else {
        ++t;
      }
    }
    owned = std::move(registry().sessions[session]);
    registry().sessions.erase(session);
  }
  InstanceData *instance = owned->instance;
  if (owned->local_space != XR_NULL_HANDLE) instance->destroy_space(owned->local_space);
  if (owned->view_space != XR_NULL_HANDLE) instance->destroy_space(owned->view_space);
  owned.reset();  // Closes the glove before the runtime's session goes.
  return instance->destroy_session(session);
}

/// Forwards events; a pending change of the LOCAL space (the user re-centred in the runtime)
/// makes the next located hand take the headset's pose as the new anchor.
XRAPI_ATTR XrResult XRAPI_CALL layer_poll_event(XrInstance instance, XrEventDataBuffer *event) {
  InstanceData *data = find_instance(instance);
  if (data == nullptr) return XR_ERROR_HANDLE_INVALID;
  const XrResult result = data->poll_event(instance, event);
  if (result == XR_SUCCESS && event->type == XR_TYPE_EVENT_DATA_REFERENCE_SPACE_CHANGE_PENDING) {
    const auto *change = reinterpret_cast<const XrEventDataReferenceSpaceChangePending *>(event);
    if (change->referenceSpaceType == XR_REFERENCE_SPACE_TYPE_LOCAL) {
      if (SessionData *s = find_session(change->session)) {
        std::lock_guard lock(s->anchor_mutex);
        s->recentre = true;
      }
    }
  }
  return result;
}

// ---- XR_EXT_hand_tracking ----------------------------------------------------------------

XRAPI_ATTR XrResult XRAPI_CALL layer_create_hand_tracker(XrSession session,
                                                         const XrHandTrackerCreateInfoEXT *info,
                                                         XrHandTrackerEXT *hand_tracker) {
  SessionData *s = find_session(session);
  if (s == nullptr) return XR_ERROR_HANDLE_INVALID;
  if (info == nullptr || hand_tracker == nullptr ||
      info->type != XR_TYPE_HAND_TRACKER_CREATE_INFO_EXT) {
    return XR_ERROR_VALIDATION_FAILURE;
  }
  if (info->hand != XR_HAND_LEFT_EXT && info->hand != XR_HAND_RIGHT_EXT) {
    return XR_ERROR_VALIDATION_FAILURE;
  }
  if (info->handJointSet != XR_HAND_JOINT_SET_DEFAULT_EXT) return XR_ERROR_VALIDATION_FAILURE;
  {
    std::lock_guard lock(s->anchor_mutex);
    if (!s->glove) {
      s->glove = std::make_unique<GloveSource>(glove_uri());
      if (!s->glove->is_open()) {
        // No glove: the trackers exist and report isActive = XR_FALSE; the app keeps running.
        std::fprintf(stderr, "%s: no glove, hands inactive: %s\n", kLayerName,
                     s->glove->error().c_str());
      }
    }
  }
  auto *tracker = new Tracker;
  tracker->session = s;
  tracker->side = info->hand == XR_HAND_LEFT_EXT ? GK_SIDE_LEFT : GK_SIDE_RIGHT;
  if (s->instance->aim_enabled && s->glove->is_open() &&
      gk_gesture_tracker_create(&tracker->gestures, nullptr) != GK_OK) {
    tracker->gestures = nullptr;  // The aim state then reports nothing computed.
  }
  {
    std::lock_guard lock(registry().mutex);
    registry().trackers.insert(tracker);
  }
  *hand_tracker = reinterpret_cast<XrHandTrackerEXT>(tracker);
  return XR_SUCCESS;
}

XRAPI_ATTR XrResult XRAPI_CALL layer_destroy_hand_tracker(XrHandTrackerEXT hand_tracker) {
  auto *tracker = reinterpret_cast<Tracker *>(hand_tracker);
  {
    std::lock_guard lock(registry().mutex);
    if (registry().trackers.erase(tracker) == 0) return XR_ERROR_HANDLE_INVALID;
  }
  delete tracker;
  return XR_SUCCESS;
}

/// The aim state of a hand with nothing computed (status 0).
void clear_aim(XrHandTrackingAimStateFB *aim) {
  if (aim == nullptr) return;
  aim->status = 0;
  aim->aimPose = {{0, 0, 0, 1}, {0, 0, 0}};
  aim->pinchStrengthIndex = aim->pinchStrengthMiddle = 0;
  aim->pinchStrengthRing = aim->pinchStrengthLittle = 0;
}

void clear_locations(XrHandJointLocationsEXT *locations, XrHandJointVelocitiesEXT *velocities,
                     XrHandTrackingAimStateFB *aim) {
  clear_aim(aim);
  locations->isActive = XR_FALSE;
  for (uint32_t j = 0; j < locations->jointCount; ++j) {
    locations->jointLocations[j] = {};
  }
  if (velocities != nullptr) {
    for (uint32_t j = 0; j < velocities->jointCount; ++j) velocities->jointVelocities[j] = {};
  }
}

/// The body frame in LOCAL: the headset's pose when the runtime gives one (taken once, and again
/// after a re-centre), else the head assumed at LOCAL's origin facing its -Z (LOCAL is defined by
/// the head pose when the app started, so this is the same calibration taken by the runtime).
Pose anchor(SessionData &s, XrTime time) {
  std::lock_guard lock(s.anchor_mutex);
  if (s.recentre || !s.anchored_to_head) {
    auto view = xr_struct<XrSpaceLocation>(XR_TYPE_SPACE_LOCATION);
    constexpr XrSpaceLocationFlags kNeeded =
        XR_SPACE_LOCATION_ORIENTATION_VALID_BIT | XR_SPACE_LOCATION_POSITION_VALID_BIT;
    if (s.view_space != XR_NULL_HANDLE && s.local_space != XR_NULL_HANDLE &&
        XR_SUCCEEDED(s.instance->locate_space(s.view_space, s.local_space, time, &view)) &&
        (view.locationFlags & kNeeded) == kNeeded) {
      s.local_from_body = local_from_body_from_head(from_xr(view.pose));
      s.anchored_to_head = true;
      s.recentre = false;
    } else if (!s.anchored_to_head) {
      s.local_from_body = local_from_body_from_head(Pose{});
    }
  }
  return s.local_from_body;
}

/// XR_FB_hand_tracking_aim from the gestures stage: its flags are the extension's bits (computed,
/// valid, the four pinching states), its pinch strengths the extension's, its aim pose in the
/// body frame placed like a joint.
void fill_aim(Tracker &tracker, const gk_hand_pose &pose, const Pose &base_from_body,
              XrHandTrackingAimStateFB &aim) {
  gk_hand_gestures gestures = GK_HAND_GESTURES_INIT;
  {
    std::lock_guard lock(tracker.gestures_mutex);
    if (tracker.gestures == nullptr ||
        gk_gesture_tracker_update(tracker.gestures, &gestures, &pose) != GK_OK) {
      clear_aim(&aim);
      return;
    }
  }
  constexpr uint32_t kFbBits = GK_GESTURE_FLAG_COMPUTED | GK_GESTURE_FLAG_AIM_VALID |
                               GK_GESTURE_FLAG_INDEX_PINCHING | GK_GESTURE_FLAG_MIDDLE_PINCHING |
                               GK_GESTURE_FLAG_RING_PINCHING | GK_GESTURE_FLAG_LITTLE_PINCHING;
  static_assert(GK_GESTURE_FLAG_COMPUTED == XR_HAND_TRACKING_AIM_COMPUTED_BIT_FB &&
                GK_GESTURE_FLAG_AIM_VALID == XR_HAND_TRACKING_AIM_VALID_BIT_FB &&
                GK_GESTURE_FLAG_INDEX_PINCHING == XR_HAND_TRACKING_AIM_INDEX_PINCHING_BIT_FB &&
                GK_GESTURE_FLAG_LITTLE_PINCHING == XR_HAND_TRACKING_AIM_LITTLE_PINCHING_BIT_FB);
  aim.status = gestures.flags & kFbBits;
  const gk_joint_pose &a = gestures.aim;
  aim.aimPose = to_xr(compose(
      base_from_body,
      Pose{normalized({a.orientation[0], a.orientation[1], a.orientation[2], a.orientation[3]}),
           {a.position_m[0], a.position_m[1], a.position_m[2]}}));
  aim.pinchStrengthIndex = gestures.pinch_strength[0];
  aim.pinchStrengthMiddle = gestures.pinch_strength[1];
  aim.pinchStrengthRing = gestures.pinch_strength[2];
  aim.pinchStrengthLittle = gestures.pinch_strength[3];
}

XRAPI_ATTR XrResult XRAPI_CALL layer_locate_hand_joints(XrHandTrackerEXT hand_tracker,
                                                        const XrHandJointsLocateInfoEXT *info,
                                                        XrHandJointLocationsEXT *locations) {
  Tracker *tracker = find_tracker(hand_tracker);
  if (tracker == nullptr) return XR_ERROR_HANDLE_INVALID;
  if (info == nullptr || locations == nullptr ||
      info->type != XR_TYPE_HAND_JOINTS_LOCATE_INFO_EXT ||
      locations->type != XR_TYPE_HAND_JOINT_LOCATIONS_EXT) {
    return XR_ERROR_VALIDATION_FAILURE;
  }
  if (info->baseSpace == XR_NULL_HANDLE) return XR_ERROR_HANDLE_INVALID;
  if (info->time <= 0) return XR_ERROR_TIME_INVALID;
  if (locations->jointCount != XR_HAND_JOINT_COUNT_EXT || locations->jointLocations == nullptr) {
    return XR_ERROR_VALIDATION_FAILURE;
  }
  auto *velocities =
      find_in_chain<XrHandJointVelocitiesEXT>(locations->next, XR_TYPE_HAND_JOINT_VELOCITIES_EXT);
  if (velocities != nullptr && (velocities->jointCount != XR_HAND_JOINT_COUNT_EXT ||
                                velocities->jointVelocities == nullptr)) {
    return XR_ERROR_VALIDATION_FAILURE;
  }
  // XR_FB_hand_tracking_aim's output rides on the locations (its registry entry: structextends
  // XrHandJointLocationsEXT).
  auto *aim =
      find_in_chain<XrHandTrackingAimStateFB>(locations->next, XR_TYPE_HAND_TRACKING_AIM_STATE_FB);
  SessionData &s = *tracker->session;
  if (aim != nullptr && !s.instance->aim_enabled) return XR_ERROR_VALIDATION_FAILURE;
  if (const auto *range = find_in_chain<XrHandJointsMotionRangeInfoEXT>(
          info->next, XR_TYPE_HAND_JOINTS_MOTION_RANGE_INFO_EXT)) {
    // The glove measures the real fingers: the unobstructed range and the range conforming to a
    // held controller are the same pose here. Only an unknown value is refused.
    if (!s.instance->motion_range_enabled ||
        (range->handJointsMotionRange != XR_HAND_JOINTS_MOTION_RANGE_UNOBSTRUCTED_EXT &&
         range->handJointsMotionRange !=
             XR_HAND_JOINTS_MOTION_RANGE_CONFORMING_TO_CONTROLLER_EXT)) {
      return XR_ERROR_VALIDATION_FAILURE;
    }
  }

  // Where the layer's LOCAL space is in the app's base space at that time; the runtime's
  // answer (an invalid base space is its error to report).
  auto local_in_base = xr_struct<XrSpaceLocation>(XR_TYPE_SPACE_LOCATION);
  if (s.local_space == XR_NULL_HANDLE) {
    clear_locations(locations, velocities, aim);
    return XR_SUCCESS;
  }
  const XrResult located =
      s.instance->locate_space(s.local_space, info->baseSpace, info->time, &local_in_base);
  if (XR_FAILED(located)) return located;

  gk_hand_pose pose = GK_HAND_POSE_INIT;
  gk_hand_velocity motion = GK_HAND_VELOCITY_INIT;
  const int64_t t_ns = to_glovekit_ns(*s.instance, info->time);
  if (!s.glove || s.glove->pose_at(tracker->side, t_ns, pose,
                                   velocities != nullptr ? &motion : nullptr) != PoseStatus::ok) {
    clear_locations(locations, velocities, aim);
    return XR_SUCCESS;
  }
  locations->isActive = XR_TRUE;
  constexpr XrSpaceLocationFlags kBaseNeeded =
      XR_SPACE_LOCATION_ORIENTATION_VALID_BIT | XR_SPACE_LOCATION_POSITION_VALID_BIT;
  if ((local_in_base.locationFlags & kBaseNeeded) != kBaseNeeded) {
    // Tracking, but the base space cannot be related to ours now: no joint is located.
    clear_aim(aim);
    for (uint32_t j = 0; j < XR_HAND_JOINT_COUNT_EXT; ++j) locations->jointLocations[j] = {};
    if (velocities != nullptr) {
      for (uint32_t j = 0; j < XR_HAND_JOINT_COUNT_EXT; ++j) velocities->jointVelocities[j] = {};
    }
    return XR_SUCCESS;
  }
  const Pose base_from_body = compose(from_xr(local_in_base.pose), anchor(s, info->time));
  const XrSpaceLocationFlags tracked_bits =
      (local_in_base.locationFlags &
       (XR_SPACE_LOCATION_ORIENTATION_TRACKED_BIT | XR_SPACE_LOCATION_POSITION_TRACKED_BIT));
  for (uint32_t j = 0; j < XR_HAND_JOINT_COUNT_EXT; ++j) {
    const gk_joint_pose &joint = pose.joints[j];
    const Pose body_from_joint{normalized({joint.orientation[0], joint.orientation[1],
                                           joint.orientation[2], joint.orientation[3]}),
                               {joint.position_m[0], joint.position_m[1], joint.position_m[2]}};
    XrHandJointLocationEXT &out = locations->jointLocations[j];
    out.pose = to_xr(compose(base_from_body, body_from_joint));
    out.radius = joint.radius_m;
    // Every joint has a pose from the model; "tracked" only where its units were measured now
    // and the base space is tracked too.
    out.locationFlags = kBaseNeeded | (joint.valid != 0 ? tracked_bits : 0);
    if (velocities != nullptr) {
      // The engine's velocities are in the body frame; the base space turns them (the anchor
      // and the base space are taken as still over the frame).
      XrHandJointVelocityEXT &v = velocities->jointVelocities[j];
      const gk_joint_velocity &jv = motion.joints[j];
      if (jv.valid != 0) {
        v.linearVelocity =
            to_xr(rotate(base_from_body.q, {jv.linear_m_s[0], jv.linear_m_s[1], jv.linear_m_s[2]}));
        v.angularVelocity = to_xr(rotate(
            base_from_body.q, {jv.angular_rad_s[0], jv.angular_rad_s[1], jv.angular_rad_s[2]}));
        v.velocityFlags = XR_SPACE_VELOCITY_LINEAR_VALID_BIT | XR_SPACE_VELOCITY_ANGULAR_VALID_BIT;
      } else {
        v = {};
      }
    }
  }
  if (aim != nullptr) fill_aim(*tracker, pose, base_from_body, *aim);
  return XR_SUCCESS;
}

// ---- dispatch ----------------------------------------------------------------------------

XRAPI_ATTR XrResult XRAPI_CALL layer_get_instance_proc_addr(XrInstance instance, const char *name,
                                                            PFN_xrVoidFunction *function) {
  if (name == nullptr || function == nullptr) return XR_ERROR_VALIDATION_FAILURE;
  *function = nullptr;
  const std::string_view n(name);
  if (n == "xrGetInstanceProcAddr") {
    *function = reinterpret_cast<PFN_xrVoidFunction>(layer_get_instance_proc_addr);
    return XR_SUCCESS;
  }
  InstanceData *data = instance != XR_NULL_HANDLE ? find_instance(instance) : nullptr;
  if (data == nullptr) {
    return instance == XR_NULL_HANDLE ? XR_ERROR_FUNCTION_UNSUPPORTED : XR_ERROR_HANDLE_INVALID;
  }
  auto give = [&](auto f) {
    *function = reinterpret_cast<PFN_xrVoidFunction>(f);
    return XR_SUCCESS;
  };
  if (n == "xrDestroyInstance") return give(layer_destroy_instance);
  if (n == "xrCreateSession") return give(layer_create_session);
  if (n == "xrDestroySession") return give(layer_destroy_session);
  if (n == "xrGetSystemProperties" && data->get_system_properties != nullptr) {
    return give(layer_get_system_properties);
  }
  if (n == "xrPollEvent" && data->poll_event != nullptr) return give(layer_poll_event);
  if (n == "xrCreateHandTrackerEXT" || n == "xrDestroyHandTrackerEXT" ||
      n == "xrLocateHandJointsEXT") {
    // The spec: functions of an extension the app did not enable are unsupported.
    if (!data->hand_tracking_enabled) return XR_ERROR_FUNCTION_UNSUPPORTED;
    if (n == "xrCreateHandTrackerEXT") return give(layer_create_hand_tracker);
    if (n == "xrDestroyHandTrackerEXT") return give(layer_destroy_hand_tracker);
    return give(layer_locate_hand_joints);
  }
  return data->next_gipa(instance, name, function);
}

}  // namespace
}  // namespace gk::openxr

/// The loader's entry point for this layer (named in the manifest's functions or found by its
/// default name): agrees on interface version 1 and hands over the two entry points.
GK_XR_LAYER_EXPORT XRAPI_ATTR XrResult XRAPI_CALL
xrNegotiateLoaderApiLayerInterface(const XrNegotiateLoaderInfo *loader_info, const char *layer_name,
                                   XrNegotiateApiLayerRequest *request) {
  if (loader_info == nullptr || request == nullptr || layer_name == nullptr ||
      loader_info->structType != XR_LOADER_INTERFACE_STRUCT_LOADER_INFO ||
      loader_info->structVersion != GK_XR_LOADER_INFO_STRUCT_VERSION ||
      loader_info->structSize != sizeof(XrNegotiateLoaderInfo) ||
      request->structType != XR_LOADER_INTERFACE_STRUCT_API_LAYER_REQUEST ||
      request->structVersion != GK_XR_API_LAYER_INFO_STRUCT_VERSION ||
      request->structSize != sizeof(XrNegotiateApiLayerRequest) ||
      std::strcmp(layer_name, gk::openxr::kLayerName) != 0) {
    return XR_ERROR_INITIALIZATION_FAILED;
  }
  if (loader_info->minInterfaceVersion > GK_XR_LOADER_INTERFACE_VERSION ||
      loader_info->maxInterfaceVersion < GK_XR_LOADER_INTERFACE_VERSION ||
      XR_VERSION_MAJOR(loader_info->maxApiVersion) < 1 ||
      XR_VERSION_MAJOR(loader_info->minApiVersion) > 1) {
    return XR_ERROR_INITIALIZATION_FAILED;
  }
  request->layerInterfaceVersion = GK_XR_LOADER_INTERFACE_VERSION;
  request->layerApiVersion = XR_CURRENT_API_VERSION;
  request->getInstanceProcAddr = gk::openxr::layer_get_instance_proc_addr;
  request->createApiLayerInstance = gk::openxr::layer_create_api_layer_instance;
  return XR_SUCCESS;
}
