// SPDX-License-Identifier: Apache-2.0
// A headless OpenXR runtime for the layer's tests only (it is never installed): it answers the
// calls that the layer forwards and that a minimal application makes, no more. Judges are the
// Khronos loader and core validation layer; this runtime only has to be a plausible peer:
//
// - one system (a head-mounted display), sessions under XR_MND_headless, the session state
//   machine IDLE -> READY -> SYNCHRONIZED -> VISIBLE -> FOCUSED -> STOPPING -> IDLE -> EXITING;
// - frames paced at 90 Hz by xrWaitFrame, predicted display time one period ahead;
// - VIEW, LOCAL and STAGE reference spaces: LOCAL 1.6 m above STAGE's origin, the head at LOCAL's
//   origin turned GK_XR_TEST_HEAD_YAW_DEG about +Y (default 0); GK_XR_TEST_NO_VIEW=1 makes the
//   VIEW space unlocatable (the layer's fallback anchor);
// - XR_KHR_convert_timespec_time with XrTime = CLOCK_MONOTONIC + 1000 s, so that a layer that
//   skipped the conversion would be 1000 s off and see no fresh pose.
#include <ctime>
// XR_KHR_convert_timespec_time's functions take a struct timespec (openxr_platform.h).
#define XR_USE_TIMESPEC
#include <openxr/openxr.h>
#include <openxr/openxr_platform.h>

#include "openxr/loader_negotiation.h"

#include <openxr/openxr_reflection.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <deque>
#include <mutex>
#include <string_view>
#include <thread>

#if defined(_WIN32)
#define GK_XR_RUNTIME_EXPORT extern "C" __declspec(dllexport)
#else
#define GK_XR_RUNTIME_EXPORT extern "C" __attribute__((visibility("default")))
#endif

namespace {

constexpr int64_t kTimeOffset_ns = 1'000'000'000'000;  // XrTime - CLOCK_MONOTONIC
constexpr int64_t kFramePeriod_ns = 11'111'111;        // 90 Hz
constexpr XrSystemId kSystemId = 1;

int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

struct Instance {
  bool headless = false;
  bool timespec = false;
};

struct Session {
  XrSessionState state = XR_SESSION_STATE_IDLE;
  bool running = false;
  bool exit_requested = false;
  int64_t next_display_ns = 0;
};

struct Space {
  Session *session = nullptr;
  XrReferenceSpaceType type = XR_REFERENCE_SPACE_TYPE_LOCAL;
  XrPosef offset{};  ///< poseInReferenceSpace.
};

std::mutex g_mutex;
Instance *g_instance = nullptr;  // At most one instance at a time (as most runtimes).

struct Rot {
  double w, x, y, z;
};

Rot mul(const Rot &a, const Rot &b) {
  return {
      a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
      a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

struct Tf {
  Rot q{1, 0, 0, 0};
  double p[3] = {0, 0, 0};
};

Tf rotate_translate(const Rot &q, const double *v, const double *t) {
  // p = q v q* + t
  const Rot r = mul(mul(q, Rot{0, v[0], v[1], v[2]}), Rot{q.w, -q.x, -q.y, -q.z});
  Tf out;
  out.p[0] = r.x + t[0];
  out.p[1] = r.y + t[1];
  out.p[2] = r.z + t[2];
  return out;
}

Tf compose(const Tf &a, const Tf &b) {
  Tf out = rotate_translate(a.q, b.p, a.p);
  out.q = mul(a.q, b.q);
  return out;
}

Tf inverse(const Tf &a) {
  const Rot qi{a.q.w, -a.q.x, -a.q.y, -a.q.z};
  const double minus_p[3] = {-a.p[0], -a.p[1], -a.p[2]};
  const double zero[3] = {0, 0, 0};
  Tf out = rotate_translate(qi, minus_p, zero);
  out.q = qi;
  return out;
}

Tf from_xr(const XrPosef &p) {
  Tf t;
  t.q = {p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z};
  t.p[0] = p.position.x;
  t.p[1] = p.position.y;
  t.p[2] = p.position.z;
  return t;
}

double env_double(const char *name, double fallback) {
  const char *v = std::getenv(name);
  if (v == nullptr || v[0] == '\0') return fallback;
  char *end = nullptr;
  const double d = std::strtod(v, &end);
  return *end == '\0' ? d : fallback;
}

/// T_stage_from_space for a reference space type (before the space's own offset).
Tf stage_from_reference(XrReferenceSpaceType type) {
  Tf t;
  if (type == XR_REFERENCE_SPACE_TYPE_STAGE) return t;
  t.p[1] = 1.6;  // LOCAL and the head: eye height above the floor.
  if (type == XR_REFERENCE_SPACE_TYPE_VIEW) {
    const double yaw = env_double("GK_XR_TEST_HEAD_YAW_DEG", 0.0) * M_PI / 180.0;
    t.q = {std::cos(yaw / 2), 0, std::sin(yaw / 2), 0};
  }
  return t;
}

// ---- the calls ---------------------------------------------------------------------------

/// The sessions' event queue is global to the instance: remember which session created each.
struct EventQueue {
  std::mutex mutex;
  std::deque<std::pair<Session *, XrSessionState>> events;
};
EventQueue g_events;

void announce(Session *s, XrSessionState state);

XRAPI_ATTR XrResult XRAPI_CALL rt_get_instance_proc_addr(XrInstance, const char *,
                                                         PFN_xrVoidFunction *);

XrResult XRAPI_CALL rt_enumerate_instance_extension_properties(const char *layer, uint32_t capacity,
                                                               uint32_t *count,
                                                               XrExtensionProperties *props) {
  if (layer != nullptr) return XR_ERROR_API_LAYER_NOT_PRESENT;
  struct {
    const char *name;
    uint32_t version;
  } const extensions[] = {
      {XR_MND_HEADLESS_EXTENSION_NAME, XR_MND_headless_SPEC_VERSION},
      {XR_KHR_CONVERT_TIMESPEC_TIME_EXTENSION_NAME, XR_KHR_convert_timespec_time_SPEC_VERSION}};
  *count = 2;
  if (capacity == 0) return XR_SUCCESS;
  if (capacity < 2) return XR_ERROR_SIZE_INSUFFICIENT;
  for (int i = 0; i < 2; ++i) {
    std::snprintf(props[i].extensionName, sizeof props[i].extensionName, "%s", extensions[i].name);
    props[i].extensionVersion = extensions[i].version;
  }
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_create_instance(const XrInstanceCreateInfo *info, XrInstance *instance) {
  std::lock_guard lock(g_mutex);
  if (g_instance != nullptr) return XR_ERROR_LIMIT_REACHED;
  auto *inst = new Instance;
  for (uint32_t i = 0; i < info->enabledExtensionCount; ++i) {
    const std::string_view name = info->enabledExtensionNames[i];
    if (name == XR_MND_HEADLESS_EXTENSION_NAME) {
      inst->headless = true;
    } else if (name == XR_KHR_CONVERT_TIMESPEC_TIME_EXTENSION_NAME) {
      inst->timespec = true;
    } else {
      delete inst;
      return XR_ERROR_EXTENSION_NOT_PRESENT;  // Hand tracking included: the layer provides it.
    }
  }
  g_instance = inst;
  *instance = reinterpret_cast<XrInstance>(inst);
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_destroy_instance(XrInstance instance) {
  std::lock_guard lock(g_mutex);
  if (reinterpret_cast<Instance *>(instance) != g_instance) return XR_ERROR_HANDLE_INVALID;
  delete g_instance;
  g_instance = nullptr;
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_get_instance_properties(XrInstance, XrInstanceProperties *props) {
  props->runtimeVersion = XR_MAKE_VERSION(0, 1, 0);
  std::snprintf(props->runtimeName, sizeof props->runtimeName, "GloveKit headless test runtime");
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_get_system(XrInstance, const XrSystemGetInfo *info, XrSystemId *system) {
  if (info->formFactor != XR_FORM_FACTOR_HEAD_MOUNTED_DISPLAY) {
    return XR_ERROR_FORM_FACTOR_UNSUPPORTED;
  }
  *system = kSystemId;
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_get_system_properties(XrInstance, XrSystemId system,
                                             XrSystemProperties *props) {
  if (system != kSystemId) return XR_ERROR_SYSTEM_INVALID;
  props->systemId = kSystemId;
  props->vendorId = 0;
  std::snprintf(props->systemName, sizeof props->systemName, "headless test HMD");
  props->graphicsProperties = {0, 0, 0};
  props->trackingProperties = {XR_TRUE, XR_TRUE};
  return XR_SUCCESS;  // Structures it does not know in `next` are left alone (spec).
}

XrResult XRAPI_CALL rt_create_session(XrInstance instance, const XrSessionCreateInfo *info,
                                      XrSession *session) {
  auto *inst = reinterpret_cast<Instance *>(instance);
  if (info->systemId != kSystemId) return XR_ERROR_SYSTEM_INVALID;
  if (!inst->headless) return XR_ERROR_GRAPHICS_DEVICE_INVALID;  // No graphics here.
  auto *s = new Session;
  announce(s, XR_SESSION_STATE_READY);
  *session = reinterpret_cast<XrSession>(s);
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_destroy_session(XrSession session) {
  {
    // Events of a destroyed session are dropped (the spec: they are not delivered).
    std::lock_guard lock(g_events.mutex);
    std::erase_if(g_events.events,
                  [&](const auto &e) { return e.first == reinterpret_cast<Session *>(session); });
  }
  delete reinterpret_cast<Session *>(session);
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_poll_event_impl(XrInstance, XrEventDataBuffer *event) {
  std::lock_guard lock(g_events.mutex);
  if (g_events.events.empty()) return XR_EVENT_UNAVAILABLE;
  auto [session, state] = g_events.events.front();
  g_events.events.pop_front();
  session->state = state;
  auto *changed = reinterpret_cast<XrEventDataSessionStateChanged *>(event);
  changed->type = XR_TYPE_EVENT_DATA_SESSION_STATE_CHANGED;
  changed->next = nullptr;
  changed->session = reinterpret_cast<XrSession>(session);
  changed->state = state;
  changed->time = monotonic_ns() + kTimeOffset_ns;
  return XR_SUCCESS;
}

void announce(Session *s, XrSessionState state) {
  std::lock_guard lock(g_events.mutex);
  g_events.events.emplace_back(s, state);
}

XrResult XRAPI_CALL rt_begin_session(XrSession session, const XrSessionBeginInfo *) {
  auto *s = reinterpret_cast<Session *>(session);
  if (s->running) return XR_ERROR_SESSION_RUNNING;
  if (s->state != XR_SESSION_STATE_READY) return XR_ERROR_SESSION_NOT_READY;
  s->running = true;
  s->next_display_ns = monotonic_ns() + kFramePeriod_ns;
  announce(s, XR_SESSION_STATE_SYNCHRONIZED);
  announce(s, XR_SESSION_STATE_VISIBLE);
  announce(s, XR_SESSION_STATE_FOCUSED);
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_request_exit_session(XrSession session) {
  auto *s = reinterpret_cast<Session *>(session);
  if (!s->running) return XR_ERROR_SESSION_NOT_RUNNING;
  s->exit_requested = true;
  announce(s, XR_SESSION_STATE_VISIBLE);
  announce(s, XR_SESSION_STATE_SYNCHRONIZED);
  announce(s, XR_SESSION_STATE_STOPPING);
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_end_session(XrSession session) {
  auto *s = reinterpret_cast<Session *>(session);
  if (!s->running) return XR_ERROR_SESSION_NOT_RUNNING;
  if (s->state != XR_SESSION_STATE_STOPPING) return XR_ERROR_SESSION_NOT_STOPPING;
  s->running = false;
  announce(s, XR_SESSION_STATE_IDLE);
  if (s->exit_requested) announce(s, XR_SESSION_STATE_EXITING);
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_wait_frame(XrSession session, const XrFrameWaitInfo *, XrFrameState *state) {
  auto *s = reinterpret_cast<Session *>(session);
  if (!s->running) return XR_ERROR_SESSION_NOT_RUNNING;
  // Wake one period before the frame is shown, as a compositor would.
  const int64_t wake_ns = s->next_display_ns - kFramePeriod_ns;
  const int64_t now = monotonic_ns();
  if (wake_ns > now) std::this_thread::sleep_for(std::chrono::nanoseconds(wake_ns - now));
  state->predictedDisplayTime = s->next_display_ns + kTimeOffset_ns;
  state->predictedDisplayPeriod = kFramePeriod_ns;
  state->shouldRender =
      s->state == XR_SESSION_STATE_VISIBLE || s->state == XR_SESSION_STATE_FOCUSED;
  s->next_display_ns = std::max(s->next_display_ns + kFramePeriod_ns, monotonic_ns());
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_begin_frame(XrSession session, const XrFrameBeginInfo *) {
  return reinterpret_cast<Session *>(session)->running ? XR_SUCCESS : XR_ERROR_SESSION_NOT_RUNNING;
}

XrResult XRAPI_CALL rt_end_frame(XrSession session, const XrFrameEndInfo *info) {
  if (!reinterpret_cast<Session *>(session)->running) return XR_ERROR_SESSION_NOT_RUNNING;
  if (info->layerCount != 0) return XR_ERROR_LAYER_INVALID;  // Headless: nothing to compose.
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_enumerate_reference_spaces(XrSession, uint32_t capacity, uint32_t *count,
                                                  XrReferenceSpaceType *types) {
  const XrReferenceSpaceType all[] = {XR_REFERENCE_SPACE_TYPE_VIEW, XR_REFERENCE_SPACE_TYPE_LOCAL,
                                      XR_REFERENCE_SPACE_TYPE_STAGE};
  *count = 3;
  if (capacity == 0) return XR_SUCCESS;
  if (capacity < 3) return XR_ERROR_SIZE_INSUFFICIENT;
  std::memcpy(types, all, sizeof all);
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_create_reference_space(XrSession session,
                                              const XrReferenceSpaceCreateInfo *info,
                                              XrSpace *space) {
  if (info->referenceSpaceType != XR_REFERENCE_SPACE_TYPE_VIEW &&
      info->referenceSpaceType != XR_REFERENCE_SPACE_TYPE_LOCAL &&
      info->referenceSpaceType != XR_REFERENCE_SPACE_TYPE_STAGE) {
    return XR_ERROR_REFERENCE_SPACE_UNSUPPORTED;
  }
  auto *s = new Space;
  s->session = reinterpret_cast<Session *>(session);
  s->type = info->referenceSpaceType;
  s->offset = info->poseInReferenceSpace;
  *space = reinterpret_cast<XrSpace>(s);
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_destroy_space(XrSpace space) {
  delete reinterpret_cast<Space *>(space);
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_locate_space(XrSpace space, XrSpace base, XrTime time,
                                    XrSpaceLocation *location) {
  if (space == XR_NULL_HANDLE || base == XR_NULL_HANDLE) return XR_ERROR_HANDLE_INVALID;
  if (time <= 0) return XR_ERROR_TIME_INVALID;
  const auto *s = reinterpret_cast<const Space *>(space);
  const auto *b = reinterpret_cast<const Space *>(base);
  const bool no_view = env_double("GK_XR_TEST_NO_VIEW", 0.0) != 0.0;
  if (no_view &&
      (s->type == XR_REFERENCE_SPACE_TYPE_VIEW) != (b->type == XR_REFERENCE_SPACE_TYPE_VIEW)) {
    location->locationFlags = 0;
    location->pose = {{0, 0, 0, 1}, {0, 0, 0}};
    return XR_SUCCESS;
  }
  const Tf stage_from_s = compose(stage_from_reference(s->type), from_xr(s->offset));
  const Tf stage_from_b = compose(stage_from_reference(b->type), from_xr(b->offset));
  const Tf b_from_s = compose(inverse(stage_from_b), stage_from_s);
  location->pose.orientation = {static_cast<float>(b_from_s.q.x), static_cast<float>(b_from_s.q.y),
                                static_cast<float>(b_from_s.q.z), static_cast<float>(b_from_s.q.w)};
  location->pose.position = {static_cast<float>(b_from_s.p[0]), static_cast<float>(b_from_s.p[1]),
                             static_cast<float>(b_from_s.p[2])};
  location->locationFlags =
      XR_SPACE_LOCATION_ORIENTATION_VALID_BIT | XR_SPACE_LOCATION_POSITION_VALID_BIT |
      XR_SPACE_LOCATION_ORIENTATION_TRACKED_BIT | XR_SPACE_LOCATION_POSITION_TRACKED_BIT;
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_convert_time_to_timespec(XrInstance, XrTime time, timespec *out) {
  const int64_t ns = time - kTimeOffset_ns;
  if (time <= 0 || ns < 0) return XR_ERROR_TIME_INVALID;
  out->tv_sec = ns / 1'000'000'000;
  out->tv_nsec = ns % 1'000'000'000;
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_convert_timespec_to_time(XrInstance, const timespec *in, XrTime *time) {
  *time = static_cast<int64_t>(in->tv_sec) * 1'000'000'000 + in->tv_nsec + kTimeOffset_ns;
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_result_to_string(XrInstance, XrResult value,
                                        char buffer[XR_MAX_RESULT_STRING_SIZE]) {
#define GK_RESULT_CASE(name, val)                                  \
  case name:                                                       \
    std::snprintf(buffer, XR_MAX_RESULT_STRING_SIZE, "%s", #name); \
    return XR_SUCCESS;
  switch (value) { XR_LIST_ENUM_XrResult(GK_RESULT_CASE) default : break; }
#undef GK_RESULT_CASE
  std::snprintf(buffer, XR_MAX_RESULT_STRING_SIZE, "XR_UNKNOWN_%s_%d",
                value < 0 ? "FAILURE" : "SUCCESS", static_cast<int>(value));
  return XR_SUCCESS;
}

XrResult XRAPI_CALL rt_structure_type_to_string(XrInstance, XrStructureType value,
                                                char buffer[XR_MAX_STRUCTURE_NAME_SIZE]) {
#define GK_TYPE_CASE(name, val)                                     \
  case name:                                                        \
    std::snprintf(buffer, XR_MAX_STRUCTURE_NAME_SIZE, "%s", #name); \
    return XR_SUCCESS;
  switch (value) { XR_LIST_ENUM_XrStructureType(GK_TYPE_CASE) default : break; }
#undef GK_TYPE_CASE
  std::snprintf(buffer, XR_MAX_STRUCTURE_NAME_SIZE, "XR_UNKNOWN_STRUCTURE_TYPE_%d",
                static_cast<int>(value));
  return XR_SUCCESS;
}

XRAPI_ATTR XrResult XRAPI_CALL rt_get_instance_proc_addr(XrInstance instance, const char *name,
                                                         PFN_xrVoidFunction *function) {
  const std::string_view n(name);
  auto give = [&](auto f) {
    *function = reinterpret_cast<PFN_xrVoidFunction>(f);
    return XR_SUCCESS;
  };
  if (n == "xrGetInstanceProcAddr") return give(rt_get_instance_proc_addr);
  if (n == "xrEnumerateInstanceExtensionProperties") {
    return give(rt_enumerate_instance_extension_properties);
  }
  if (n == "xrCreateInstance") return give(rt_create_instance);
  if (instance == XR_NULL_HANDLE) {
    *function = nullptr;
    return XR_ERROR_HANDLE_INVALID;
  }
  if (n == "xrDestroyInstance") return give(rt_destroy_instance);
  if (n == "xrGetInstanceProperties") return give(rt_get_instance_properties);
  if (n == "xrGetSystem") return give(rt_get_system);
  if (n == "xrGetSystemProperties") return give(rt_get_system_properties);
  if (n == "xrCreateSession") return give(rt_create_session);
  if (n == "xrDestroySession") return give(rt_destroy_session);
  if (n == "xrPollEvent") return give(rt_poll_event_impl);
  if (n == "xrBeginSession") return give(rt_begin_session);
  if (n == "xrEndSession") return give(rt_end_session);
  if (n == "xrRequestExitSession") return give(rt_request_exit_session);
  if (n == "xrWaitFrame") return give(rt_wait_frame);
  if (n == "xrBeginFrame") return give(rt_begin_frame);
  if (n == "xrEndFrame") return give(rt_end_frame);
  if (n == "xrEnumerateReferenceSpaces") return give(rt_enumerate_reference_spaces);
  if (n == "xrCreateReferenceSpace") return give(rt_create_reference_space);
  if (n == "xrDestroySpace") return give(rt_destroy_space);
  if (n == "xrLocateSpace") return give(rt_locate_space);
  if (n == "xrResultToString") return give(rt_result_to_string);
  if (n == "xrStructureTypeToString") return give(rt_structure_type_to_string);
  if (reinterpret_cast<Instance *>(instance)->timespec) {
    if (n == "xrConvertTimeToTimespecTimeKHR") return give(rt_convert_time_to_timespec);
    if (n == "xrConvertTimespecTimeToTimeKHR") return give(rt_convert_timespec_to_time);
  }
  *function = nullptr;
  return XR_ERROR_FUNCTION_UNSUPPORTED;
}

}  // namespace

GK_XR_RUNTIME_EXPORT XRAPI_ATTR XrResult XRAPI_CALL xrNegotiateLoaderRuntimeInterface(
    const XrNegotiateLoaderInfo *loader_info, XrNegotiateRuntimeRequest *request) {
  if (loader_info == nullptr || request == nullptr ||
      loader_info->structType != XR_LOADER_INTERFACE_STRUCT_LOADER_INFO ||
      request->structType != XR_LOADER_INTERFACE_STRUCT_RUNTIME_REQUEST ||
      loader_info->minInterfaceVersion > GK_XR_LOADER_INTERFACE_VERSION ||
      loader_info->maxInterfaceVersion < GK_XR_LOADER_INTERFACE_VERSION) {
    return XR_ERROR_INITIALIZATION_FAILED;
  }
  request->runtimeInterfaceVersion = GK_XR_LOADER_INTERFACE_VERSION;
  request->runtimeApiVersion = XR_CURRENT_API_VERSION;
  request->getInstanceProcAddr = rt_get_instance_proc_addr;
  return XR_SUCCESS;
}
