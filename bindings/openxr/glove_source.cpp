// SPDX-License-Identifier: Apache-2.0
#include "glove_source.hpp"

#include <cstdlib>

namespace gk::openxr {

namespace {

std::string describe(const char *what, gk_result r) {
  return std::string(what) + ": " + gk_last_error_message() + " (" + gk_result_string(r) + ")";
}

}  // namespace

GloveSource::GloveSource(const std::string &uri) {
  if (gk_result r = gk_init(nullptr); r != GK_OK) {
    error_ = describe("gk_init", r);
    return;
  }
  initialised_ = true;
  if (gk_result r = gk_device_open(&device_, uri.c_str()); r != GK_OK) {
    error_ = describe(("gk_device_open(\"" + uri + "\")").c_str(), r);
    device_ = nullptr;
    return;
  }
  // A side with no stored pose calibration calibrates now: the run starts before the stream so
  // the user's first hold is not missed, and finishes on the stream thread by itself.
  bool needs_pose = false;
  for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    if (!gk_device_has_side(device_, side)) continue;
    gk_calibration_info info = GK_CALIBRATION_INFO_INIT;
    if (gk_calibration_get_info(device_, side, &info) == GK_OK && !info.has_pose) {
      needs_pose = true;
    }
  }
  if (needs_pose) {
    if (gk_result r =
            gk_calibration_start(device_, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH);
        r != GK_OK) {
      error_ = describe("gk_calibration_start", r);
    }
  }
  if (gk_result r = gk_device_start(device_); r != GK_OK) {
    error_ = describe("gk_device_start", r);
    gk_device_close(device_);
    device_ = nullptr;
  }
}

GloveSource::~GloveSource() {
  if (device_ != nullptr) {
    gk_device_stop(device_);
    gk_device_close(device_);
  }
  if (initialised_) gk_shutdown();
}

PoseStatus GloveSource::pose_at(gk_side side, int64_t t_ns, gk_hand_pose &out,
                                gk_hand_velocity *out_velocity) const {
  if (device_ == nullptr) return PoseStatus::no_device;
  if (!gk_device_has_side(device_, side)) return PoseStatus::no_side;
  out.struct_size = sizeof out;
  if (out_velocity != nullptr) out_velocity->struct_size = sizeof *out_velocity;
  switch (gk_device_get_pose_at(device_, side, t_ns, &out, out_velocity)) {
    case GK_OK:
      return PoseStatus::ok;
    case GK_ERROR_BAD_STATE:
      return PoseStatus::calibrating;
    default:  // GK_ERROR_TIMEOUT (too far ahead, no frame yet), GK_ERROR_NOT_FOUND (not kept)
      return PoseStatus::stale;
  }
}

}  // namespace gk::openxr
