// SPDX-License-Identifier: Apache-2.0
// The orientation filter entry points: the engine's QEKF for offline use.
#include <glovekit/glovekit.h>

#include <memory>

#include "capi/error.hpp"
#include "capi/struct_size.hpp"
#include "fusion/qekf.hpp"
#include "fusion/status.hpp"

struct gk_orientation_filter {
  explicit gk_orientation_filter(const gk::fusion::QekfParams &p) : filter(p) {}
  gk::fusion::Qekf<double> filter;
};

namespace gk::capi {

/// Maps the filter's status bits onto the public gk_filter_flag bits.
std::uint32_t filter_flags(std::uint32_t status) {
  using namespace gk::fusion;
  std::uint32_t f = 0;
  if (status & kStatusInitialized) f |= GK_FILTER_FLAG_VALID;
  if (status & kStatusHeadingInitialized) f |= GK_FILTER_FLAG_HEADING_VALID;
  if (status & kStatusInputProblem) f |= GK_FILTER_FLAG_BAD_INPUT;
  if (status & kStatusMagDisturbed) f |= GK_FILTER_FLAG_MAG_DISTURBED;
  if (status & kStatusAtRest) f |= GK_FILTER_FLAG_AT_REST;
  return f;
}

}  // namespace gk::capi

extern "C" {

GK_API gk_result gk_orientation_filter_create(gk_orientation_filter **out_filter,
                                              const gk_filter_options *options) {
  return gk::capi::guard("gk_orientation_filter_create", [&] {
    const char *fn = "gk_orientation_filter_create";
    if (out_filter == nullptr) {
      return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT, "{}: out_filter is NULL", fn);
    }
    *out_filter = nullptr;
    gk_filter_options o = GK_FILTER_OPTIONS_INIT;
    if (options != nullptr) {
      if (gk_result r = gk::capi::check_sized(fn, "options", options); r != GK_OK) return r;
      o = gk::capi::read_in(options, o);
    }
    if (o.use_magnetometer != 0 && o.use_magnetometer != 1) {
      return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT, "{}: use_magnetometer is {}, not 0 or 1",
                             fn, o.use_magnetometer);
    }
    if (!(o.mag_delay_s >= 0.0f && o.mag_delay_s <= 0.5f)) {
      return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT, "{}: mag_delay_s {} is outside 0..0.5 s",
                             fn, o.mag_delay_s);
    }
    gk::fusion::QekfParams params;
    params.use_magnetometer = o.use_magnetometer == 1;
    params.mag_delay_s = o.mag_delay_s;
    *out_filter = new gk_orientation_filter(params);
    return GK_OK;
  });
}

GK_API gk_result gk_orientation_filter_destroy(gk_orientation_filter *filter) {
  delete filter;
  return GK_OK;
}

GK_API gk_result gk_orientation_filter_update(gk_orientation_filter *filter,
                                              double q_world_from_imu[4], uint32_t *out_flags,
                                              const double gyro_rad_s[3],
                                              const double accel_m_s2[3], const double *mag_uT,
                                              double dt_s) {
  if (filter == nullptr || q_world_from_imu == nullptr || gyro_rad_s == nullptr ||
      accel_m_s2 == nullptr) {
    return gk::capi::fail(GK_ERROR_INVALID_ARGUMENT,
                          "gk_orientation_filter_update: filter, q_world_from_imu, gyro_rad_s and "
                          "accel_m_s2 must not be NULL");
  }
  using Vec3 = gk::fusion::Qekf<double>::Vec3T;
  const Vec3 gyro(gyro_rad_s[0], gyro_rad_s[1], gyro_rad_s[2]);
  const Vec3 accel(accel_m_s2[0], accel_m_s2[1], accel_m_s2[2]);
  const double dt = dt_s;
  gk::fusion::QekfOutput<double> out;
  if (mag_uT != nullptr) {
    out = filter->filter.update(gyro, accel, Vec3(mag_uT[0], mag_uT[1], mag_uT[2]), dt);
  } else {
    out = filter->filter.update(gyro, accel, dt);
  }
  q_world_from_imu[0] = out.q_enu_from_imu.w();
  q_world_from_imu[1] = out.q_enu_from_imu.x();
  q_world_from_imu[2] = out.q_enu_from_imu.y();
  q_world_from_imu[3] = out.q_enu_from_imu.z();
  if (out_flags != nullptr) *out_flags = gk::capi::filter_flags(out.status);
  return GK_OK;
}

}  // extern "C"
