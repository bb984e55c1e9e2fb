// SPDX-License-Identifier: Apache-2.0
// The device handle behind gk_device and the argument checks every device entry point shares.
#pragma once

#include <glovekit/glovekit.h>

#include <cstdint>
#include <memory>
#include <string>

#include "capi/error.hpp"
#include "capi/service_device.hpp"
#include "capi/service_poses.hpp"
#include "capi/struct_size.hpp"
#include "device/device.hpp"
#include "service/client.hpp"

struct gk_device {
  std::unique_ptr<gk::device::Device> engine;
  // service://: the received poses for gk_device_get_pose_at(). Declared before `service` so
  // that it is destroyed after it (members go in reverse): the client's threads push into it.
  std::unique_ptr<gk::capi::ServicePoses> service_poses;
  std::unique_ptr<gk::service::Client> service;  // service://: glovekitd runs the engine
  std::string uri;  // what was opened (auto:// resolved), for gk_device_get_uri()
};

namespace gk::capi {

/// The struct_size check of a caller's struct @p out of type T, input or output: not NULL, and
/// at least T's first released size (struct_size.hpp, docs/api-stability.md rule 5).
template <typename T>
gk_result check_out(const char *function, const char *name, const T *out) {
  return check_sized(function, name, out);
}

/// A service:// device (capi/service_device.hpp answers for it).
inline bool is_service(const gk_device *device) { return device != nullptr && device->service; }

inline gk_result check_device(const char *function, const gk_device *device) {
  if (device == nullptr || (!device->engine && !device->service)) {
    return failf(GK_ERROR_INVALID_ARGUMENT, "{}: device is NULL", function);
  }
  return require_initialized(function);
}

/// INVALID_ARGUMENT unless @p side is GK_SIDE_LEFT or GK_SIDE_RIGHT (read as its bits,
/// enum_bits(): by reference, so that the caller's argument is not loaded as a gk_side).
inline gk_result check_side(const char *function, const gk_side &side) {
  const std::int32_t bits = enum_bits(side);
  if (bits != GK_SIDE_LEFT && bits != GK_SIDE_RIGHT) {
    return failf(GK_ERROR_INVALID_ARGUMENT, "{}: side {} is not GK_SIDE_LEFT or GK_SIDE_RIGHT",
                 function, bits);
  }
  return GK_OK;
}

/// The link of @p side, or INVALID_ARGUMENT / NOT_FOUND with a message. @p side is checked
/// before it is used (check_side).
inline gk_result find_link(const char *function, const gk_device *device, const gk_side &side,
                           const gk::device::Link *&out) {
  if (gk_result r = check_side(function, side); r != GK_OK) return r;
  out = device->engine->link(side);
  if (out == nullptr) {
    return failf(GK_ERROR_NOT_FOUND, "{}: the device has no {} glove", function,
                 side == GK_SIDE_LEFT ? "left" : "right");
  }
  return GK_OK;
}

}  // namespace gk::capi
