// SPDX-License-Identifier: Apache-2.0
// Calibration storage entry points: which calibration is active and from where, save, load, reset
// to factory (docs/calibration.md "Where the calibration is kept").
#include <glovekit/glovekit.h>

#include <optional>
#include <string>

#include "capi/convert.hpp"
#include "capi/error.hpp"
#include "capi/handles.hpp"
#include "device/device.hpp"

namespace {

using gk::capi::check_device;
using gk::capi::check_out;
using gk::capi::failf;
using gk::capi::find_link;
using gk::capi::guard;

/// NULL: the default directory; "" is refused (it would be the working directory by accident).
gk_result directory_of(const char *function, const char *directory,
                       std::optional<std::string> &out) {
  if (directory == nullptr) {
    out.reset();
    return GK_OK;
  }
  if (directory[0] == '\0') {
    return failf(GK_ERROR_INVALID_ARGUMENT,
                 "{}: directory is empty (pass NULL for the default directory)", function);
  }
  out = std::string(directory);
  return GK_OK;
}

}  // namespace

extern "C" {

GK_API gk_result gk_calibration_get_info(const gk_device *device, gk_side side,
                                         gk_calibration_info *out_info) {
  return guard("gk_calibration_get_info", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::calibration_get_info(device, side, out_info);
    const char *fn = "gk_calibration_get_info";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = check_out(fn, "out_info", out_info); r != GK_OK) return r;
    const gk::device::Link *link = nullptr;
    if (gk_result r = find_link(fn, device, side, link); r != GK_OK) return r;
    gk::capi::fill_out(out_info, [&](gk_calibration_info &full) {
      gk::capi::calibration_info_to_c(device->engine->calibration_info(side), full);
    });
    return GK_OK;
  });
}

GK_API gk_result gk_calibration_save(gk_device *device, const char *directory) {
  return guard("gk_calibration_save", [&] {
    if (gk::capi::is_service(device)) return gk::capi::svc::calibration_save(device, directory);
    const char *fn = "gk_calibration_save";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    std::optional<std::string> dir;
    if (gk_result r = directory_of(fn, directory, dir); r != GK_OK) return r;
    device->engine->calibration_save(dir);
    return GK_OK;
  });
}

GK_API gk_result gk_calibration_load(gk_device *device, const char *directory) {
  return guard("gk_calibration_load", [&] {
    if (gk::capi::is_service(device)) return gk::capi::svc::calibration_load(device, directory);
    const char *fn = "gk_calibration_load";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    std::optional<std::string> dir;
    if (gk_result r = directory_of(fn, directory, dir); r != GK_OK) return r;
    device->engine->calibration_load(dir);
    return GK_OK;
  });
}

GK_API gk_result gk_calibration_reset(gk_device *device, const char *directory) {
  return guard("gk_calibration_reset", [&] {
    if (gk::capi::is_service(device)) return gk::capi::svc::calibration_reset(device, directory);
    const char *fn = "gk_calibration_reset";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    std::optional<std::string> dir;
    if (gk_result r = directory_of(fn, directory, dir); r != GK_OK) return r;
    device->engine->calibration_reset(dir);
    return GK_OK;
  });
}

}  // extern "C"
