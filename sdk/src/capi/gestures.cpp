// SPDX-License-Identifier: Apache-2.0
// The gesture tracker entry points (docs/gestures.md): gk_hand_pose in, the gestures stage's
// results out as gk_hand_gestures, its state changes as gk_gesture_event through the callback.
#include <glovekit/glovekit.h>

#include <cmath>
#include <exception>
#include <stdexcept>

#include "capi/error.hpp"
#include "capi/struct_size.hpp"
#include "gestures/gestures.hpp"

namespace {

constexpr std::uint32_t kTrackerMagic = 0x47455354u;  // "GEST": a pointer that is not a tracker

gk::gestures::Params params_from_c(const gk_gesture_params &c) {
  gk::gestures::Params p;
  p.pinch_closed_gap_m = c.pinch_closed_gap_m;
  p.pinch_open_gap_m = c.pinch_open_gap_m;
  p.pinch_begin_strength = c.pinch_begin_strength;
  p.pinch_end_strength = c.pinch_end_strength;
  p.grab_open_curl = c.grab_open_curl;
  p.grab_closed_curl = c.grab_closed_curl;
  p.grab_begin_strength = c.grab_begin_strength;
  p.grab_end_strength = c.grab_end_strength;
  for (int f = 0; f < 4; ++f) {
    for (int k = 0; k < 3; ++k) p.finger_curl_full_rad[f][k] = c.finger_curl_full_rad[f][k];
  }
  p.thumb_curl_full_rad = {c.thumb_curl_full_rad[0], c.thumb_curl_full_rad[1]};
  p.finger_splay_full_rad = c.finger_splay_full_rad;
  p.thumb_splay_zero_rad = c.thumb_splay_zero_rad;
  p.thumb_splay_full_rad = c.thumb_splay_full_rad;
  return p;
}

}  // namespace

struct gk_gesture_tracker {
  explicit gk_gesture_tracker(const gk_gesture_params &p) : params(p), tracker(params_from_c(p)) {}
  std::uint32_t magic = kTrackerMagic;
  gk_gesture_params params;  // as the caller gave them (floats), for get_params
  gk::gestures::Tracker tracker;
  gk_gesture_callback callback = nullptr;
  void *payload = nullptr;
  bool in_callback = false;
};

namespace {

gk_result check_tracker(const char *fn, const gk_gesture_tracker *t) {
  if (t == nullptr) return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT, "{}: tracker is NULL", fn);
  if (t->magic != kTrackerMagic) {
    return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT, "{}: tracker is not a gesture tracker", fn);
  }
  return GK_OK;
}

gk_result read_params(const char *fn, const gk_gesture_params *in, gk_gesture_params &out,
                      gk::gestures::Params &engine) {
  if (gk_result r = gk::capi::check_sized(fn, "params", in); r != GK_OK) return r;
  const gk_gesture_params defaults = GK_GESTURE_PARAMS_INIT;
  out = gk::capi::read_in(in, defaults);
  engine = params_from_c(out);
  if (auto error = gk::gestures::validate(engine)) {
    return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT, "{}: params: {}", fn, *error);
  }
  return GK_OK;
}

bool finite(const float *v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

}  // namespace

extern "C" {

GK_API gk_result gk_gesture_tracker_create(gk_gesture_tracker **out_tracker,
                                           const gk_gesture_params *params) {
  return gk::capi::guard("gk_gesture_tracker_create", [&] {
    const char *fn = "gk_gesture_tracker_create";
    if (out_tracker == nullptr) {
      return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT, "{}: out_tracker is NULL", fn);
    }
    *out_tracker = nullptr;
    gk_gesture_params c = GK_GESTURE_PARAMS_INIT;
    if (params != nullptr) {
      gk::gestures::Params engine;
      if (gk_result r = read_params(fn, params, c, engine); r != GK_OK) return r;
    }
    *out_tracker = new gk_gesture_tracker(c);
    return GK_OK;
  });
}

GK_API gk_result gk_gesture_tracker_destroy(gk_gesture_tracker *tracker) {
  if (tracker != nullptr && tracker->magic == kTrackerMagic) {
    tracker->magic = 0;
    delete tracker;
  }
  return GK_OK;
}

GK_API gk_result gk_gesture_tracker_set_params(gk_gesture_tracker *tracker,
                                               const gk_gesture_params *params) {
  return gk::capi::guard("gk_gesture_tracker_set_params", [&] {
    const char *fn = "gk_gesture_tracker_set_params";
    if (gk_result r = check_tracker(fn, tracker); r != GK_OK) return r;
    gk_gesture_params c;
    gk::gestures::Params engine;
    if (gk_result r = read_params(fn, params, c, engine); r != GK_OK) return r;
    tracker->tracker.set_params(engine);
    tracker->params = c;
    return GK_OK;
  });
}

GK_API gk_result gk_gesture_tracker_get_params(const gk_gesture_tracker *tracker,
                                               gk_gesture_params *out_params) {
  return gk::capi::guard("gk_gesture_tracker_get_params", [&] {
    const char *fn = "gk_gesture_tracker_get_params";
    if (gk_result r = check_tracker(fn, tracker); r != GK_OK) return r;
    if (gk_result r = gk::capi::check_sized(fn, "out_params", out_params); r != GK_OK) return r;
    gk::capi::copy_out(out_params, tracker->params);
    return GK_OK;
  });
}

GK_API gk_result gk_gesture_tracker_set_callback(gk_gesture_tracker *tracker,
                                                 gk_gesture_callback callback, void *payload) {
  return gk::capi::guard("gk_gesture_tracker_set_callback", [&] {
    const char *fn = "gk_gesture_tracker_set_callback";
    if (gk_result r = check_tracker(fn, tracker); r != GK_OK) return r;
    if (tracker->in_callback) {
      return gk::capi::failf(GK_ERROR_BAD_STATE, "{}: called from the tracker's callback", fn);
    }
    tracker->callback = callback;
    tracker->payload = payload;
    return GK_OK;
  });
}

GK_API gk_result gk_gesture_tracker_update(gk_gesture_tracker *tracker,
                                           gk_hand_gestures *out_gestures,
                                           const gk_hand_pose *pose) {
  return gk::capi::guard("gk_gesture_tracker_update", [&] {
    const char *fn = "gk_gesture_tracker_update";
    if (gk_result r = check_tracker(fn, tracker); r != GK_OK) return r;
    if (tracker->in_callback) {
      return gk::capi::failf(GK_ERROR_BAD_STATE, "{}: called from the tracker's callback", fn);
    }
    if (gk_result r = gk::capi::check_sized(fn, "pose", pose); r != GK_OK) return r;
    if (out_gestures != nullptr) {
      if (gk_result r = gk::capi::check_sized(fn, "out_gestures", out_gestures); r != GK_OK) {
        return r;
      }
    }
    if (pose->side != GK_SIDE_LEFT && pose->side != GK_SIDE_RIGHT) {
      return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT, "{}: pose->side is {}, not a side", fn,
                             static_cast<int>(pose->side));
    }
    gk::gestures::HandJoints h;
    h.side = pose->side == GK_SIDE_LEFT ? gk::skeleton::Side::Left : gk::skeleton::Side::Right;
    for (int j = 0; j < GK_JOINT_COUNT; ++j) {
      const gk_joint_pose &jp = pose->joints[j];
      if (!finite(jp.position_m, 3) || !finite(jp.orientation, 4) || !std::isfinite(jp.radius_m)) {
        return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT,
                               "{}: pose->joints[{}] ({}) has a value that is not finite", fn, j,
                               gk_joint_name(static_cast<gk_joint>(j)));
      }
      h.p_body_joint_m[j] = Eigen::Vector3d(jp.position_m[0], jp.position_m[1], jp.position_m[2]);
      Eigen::Quaterniond q(jp.orientation[0], jp.orientation[1], jp.orientation[2],
                           jp.orientation[3]);
      const double norm = q.norm();
      // A valid joint has a unit orientation (up to float rounding); anything else is not a
      // rotation and is treated as an invalid joint rather than normalised into a guess.
      const bool unit = std::fabs(norm - 1.0) < 1e-3;
      h.q_body_from_joint[j] = unit ? q.normalized() : Eigen::Quaterniond::Identity();
      h.radius_m[j] = jp.radius_m;
      if (jp.valid != 0 && unit) h.valid_joints |= 1u << j;
    }
    gk::gestures::HandGestures g;
    gk::gestures::Events events;
    tracker->tracker.update(h, g, events);

    if (out_gestures != nullptr) {
      gk_hand_gestures c = gk::capi::full_out<gk_hand_gestures>();
      c.side = pose->side;
      c.index = pose->index;
      c.t_ns = pose->t_ns;
      c.flags = GK_GESTURE_FLAG_COMPUTED;
      if (g.aim.valid) c.flags |= GK_GESTURE_FLAG_AIM_VALID;
      for (int f = 0; f < 4; ++f) {
        if ((g.pinching >> f) & 1u)
          c.flags |= static_cast<std::uint32_t>(GK_GESTURE_FLAG_INDEX_PINCHING) << f;
        c.pinch_strength[f] = static_cast<float>(g.pinch_strength[f]);
        c.pinch_gap_m[f] = static_cast<float>(g.pinch_gap_m[f]);
      }
      if (g.grabbing) c.flags |= GK_GESTURE_FLAG_GRABBING;
      c.pinch_valid = g.pinch_valid;
      c.grab_strength = static_cast<float>(g.grab_strength);
      for (int d = 0; d < GK_DIGIT_COUNT; ++d) {
        c.curl[d] = static_cast<float>(g.curl[d]);
        c.splay[d] = static_cast<float>(g.splay[d]);
      }
      c.digit_valid = g.digit_valid;
      for (int a = 0; a < 3; ++a) c.aim.position_m[a] = static_cast<float>(g.aim.p_body_aim_m[a]);
      c.aim.orientation[0] = static_cast<float>(g.aim.q_body_from_aim.w());
      c.aim.orientation[1] = static_cast<float>(g.aim.q_body_from_aim.x());
      c.aim.orientation[2] = static_cast<float>(g.aim.q_body_from_aim.y());
      c.aim.orientation[3] = static_cast<float>(g.aim.q_body_from_aim.z());
      c.aim.valid = g.aim.valid ? 1u : 0u;
      gk::capi::copy_out(out_gestures, c);
    }

    if (tracker->callback != nullptr) {
      tracker->in_callback = true;
      for (int i = 0; i < events.count; ++i) {
        const gk::gestures::Event &e = events.items[i];
        gk_gesture_event ce{};
        ce.struct_size = sizeof ce;
        switch (e.kind) {
          case gk::gestures::Event::Kind::PinchBegin:
            ce.kind = GK_GESTURE_EVENT_PINCH_BEGIN;
            break;
          case gk::gestures::Event::Kind::PinchEnd:
            ce.kind = GK_GESTURE_EVENT_PINCH_END;
            break;
          case gk::gestures::Event::Kind::GrabBegin:
            ce.kind = GK_GESTURE_EVENT_GRAB_BEGIN;
            break;
          case gk::gestures::Event::Kind::GrabEnd:
            ce.kind = GK_GESTURE_EVENT_GRAB_END;
            break;
        }
        ce.side = pose->side;
        ce.finger = static_cast<std::uint32_t>(e.finger);
        ce.index = pose->index;
        ce.t_ns = pose->t_ns;
        ce.strength = static_cast<float>(e.strength);
        try {
          tracker->callback(tracker, &ce, tracker->payload);
        } catch (...) {
          tracker->in_callback = false;
          throw;
        }
      }
      tracker->in_callback = false;
    }
    return GK_OK;
  });
}

GK_API gk_result gk_gesture_tracker_reset(gk_gesture_tracker *tracker) {
  return gk::capi::guard("gk_gesture_tracker_reset", [&] {
    const char *fn = "gk_gesture_tracker_reset";
    if (gk_result r = check_tracker(fn, tracker); r != GK_OK) return r;
    if (tracker->in_callback) {
      return gk::capi::failf(GK_ERROR_BAD_STATE, "{}: called from the tracker's callback", fn);
    }
    tracker->tracker.reset();
    return GK_OK;
  });
}

}  // extern "C"
