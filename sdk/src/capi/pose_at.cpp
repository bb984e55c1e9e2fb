// SPDX-License-Identifier: Apache-2.0
// gk_device_get_pose_at(): a side's pose at a requested time from its pose history
// (device/pose_history.hpp, docs/pose.md), and the one translation of the engine's joint
// velocities into gk_hand_velocity.
#include <glovekit/glovekit.h>

#include "capi/convert.hpp"
#include "capi/error.hpp"
#include "capi/handles.hpp"
#include "device/device.hpp"
#include "device/pose_history.hpp"

namespace {

using gk::capi::failf;

constexpr double kNsToMs = 1e-6;

void velocity_to_c(const gk::device::HandVelocity &in, gk_hand_velocity &out) {
  out.side = in.side;
  out.t_ns = in.t_ns;
  out.frame_t_ns[0] = in.frame_t_ns[0];
  out.frame_t_ns[1] = in.frame_t_ns[1];
  out.prediction_ns = in.prediction_ns;
  for (std::size_t j = 0; j < in.joints.size(); ++j) {
    const gk::device::JointVelocity &v = in.joints[j];
    gk_joint_velocity &o = out.joints[j];
    for (int i = 0; i < 3; ++i) {
      o.linear_m_s[i] = static_cast<float>(v.v_body_m_s(i));
      o.angular_rad_s[i] = static_cast<float>(v.omega_body_rad_s(i));
    }
    o.valid = v.valid ? 1u : 0u;
  }
}

/// The refusal of @p answer as a result and a sentence with the times involved.
gk_result refuse(const char *fn, std::int64_t t_ns, const gk::device::PoseAtAnswer &answer) {
  using gk::device::PoseAtStatus;
  const double newest_ms = static_cast<double>(t_ns - answer.newest_t_ns) * kNsToMs;
  switch (answer.status) {
    case PoseAtStatus::Ok:
      break;
    case PoseAtStatus::Empty:
      return failf(GK_ERROR_TIMEOUT, "{}: no frame has been solved since the pose calibration", fn);
    case PoseAtStatus::TooOld:
      return failf(GK_ERROR_NOT_FOUND,
                   "{}: t_ns is {:.1f} ms before the oldest pose kept (the last {} frames, "
                   "GK_POSE_HISTORY_FRAMES)",
                   fn, static_cast<double>(answer.oldest_t_ns - t_ns) * kNsToMs,
                   GK_POSE_HISTORY_FRAMES);
    case PoseAtStatus::TooFarAhead:
      return failf(GK_ERROR_TIMEOUT,
                   "{}: t_ns is {:.1f} ms after the newest solved frame, beyond the {:.0f} ms "
                   "prediction limit (GK_POSE_PREDICTION_LIMIT_NS): the stream is late or stopped",
                   fn, newest_ms, GK_POSE_PREDICTION_LIMIT_NS * kNsToMs);
    case PoseAtStatus::InGap:
      return failf(GK_ERROR_NOT_FOUND,
                   "{}: t_ns falls in a gap of the stream longer than {:.0f} ms "
                   "(GK_POSE_INTERPOLATION_GAP_NS), more than {:.0f} ms after the frame before it",
                   fn, GK_POSE_INTERPOLATION_GAP_NS * kNsToMs,
                   GK_POSE_PREDICTION_LIMIT_NS * kNsToMs);
  }
  return GK_ERROR_UNKNOWN;  // not reached: Ok is not a refusal
}

}  // namespace

extern "C" {

GK_API gk_result gk_device_get_pose_at(const gk_device *device, gk_side side, int64_t t_ns,
                                       gk_hand_pose *out_pose, gk_hand_velocity *out_velocity) {
  return gk::capi::guard("gk_device_get_pose_at", [&] {
    const char *fn = "gk_device_get_pose_at";
    if (gk_result r = gk::capi::check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = gk::capi::check_out(fn, "out_pose", out_pose); r != GK_OK) return r;
    if (out_velocity != nullptr) {
      if (gk_result r = gk::capi::check_out(fn, "out_velocity", out_velocity); r != GK_OK) {
        return r;
      }
    }
    const gk::device::PoseHistory *history = nullptr;
    if (gk::capi::is_service(device)) {
      // The poses the client received, with the service engine's joint rates (service_poses.hpp).
      if (gk_result r = gk::capi::check_side(fn, side); r != GK_OK) return r;
      if (!device->service->has_side(side)) {
        return failf(GK_ERROR_NOT_FOUND, "{}: the device has no {} glove", fn,
                     side == GK_SIDE_LEFT ? "left" : "right");
      }
      if (device->service_poses->older_service()) {
        return failf(GK_ERROR_BAD_STATE,
                     "{}: the GloveKit service speaks protocol 1.1 or older and sends its poses "
                     "without the joint rates a pose history needs; update glovekitd, or use "
                     "gk_device_get_latest_pose()",
                     fn);
      }
      history = &device->service_poses->history(side);
    } else {
      const gk::device::Link *link = nullptr;
      if (gk_result r = gk::capi::find_link(fn, device, side, link); r != GK_OK) return r;
      const gk::device::PoseTracker &poses = device->engine->poses();
      if (!poses.calibrated(side)) {
        return failf(GK_ERROR_BAD_STATE,
                     "{}: the {} side has no pose calibration yet: run gk_calibration_start("
                     "GK_CALIBRATION_POSE) (docs/calibration.md)",
                     fn, side == GK_SIDE_LEFT ? "left" : "right");
      }
      history = &poses.history(side);
    }
    gk::device::HandPose pose;
    gk::device::HandVelocity velocity;
    const gk::device::PoseAtAnswer answer =
        history->at(t_ns, pose, out_velocity != nullptr ? &velocity : nullptr);
    if (answer.status != gk::device::PoseAtStatus::Ok) return refuse(fn, t_ns, answer);
    gk::capi::fill_out(out_pose, [&](gk_hand_pose &full) { gk::capi::pose_to_c(pose, full); });
    if (out_velocity != nullptr) {
      gk::capi::fill_out(out_velocity,
                         [&](gk_hand_velocity &full) { velocity_to_c(velocity, full); });
    }
    return GK_OK;
  });
}

}  // extern "C"
