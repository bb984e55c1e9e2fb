// SPDX-License-Identifier: Apache-2.0
// Pose entry points: body measurements, latest/wait pose, pose callback, and the calibration runs.
#include <glovekit/glovekit.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <numbers>
#include <optional>
#include <utility>

#include "capi/convert.hpp"
#include "capi/error.hpp"
#include "capi/handles.hpp"
#include "device/device.hpp"
#include "skeleton/angles.hpp"

namespace {

using gk::capi::check_device;
using gk::capi::check_out;
using gk::capi::fail;
using gk::capi::failf;
using gk::capi::fill_out;
using gk::capi::find_link;
using gk::capi::guard;
using gk::capi::read_in;

// The defaults of input members a caller's struct_size does not cover (read_in()).
constexpr gk_body_measurements kDefaultMeasurements = GK_BODY_MEASUREMENTS_INIT;
constexpr gk_hand_geometry kNoGeometry = GK_HAND_GEOMETRY_INIT;

// gk_hand_pose::dof_beyond_limit (0.9.0) took the struct's tail padding, so sizeof did not change
// and a 0.3.0 caller's struct_size (1168) covers it (docs/api-stability.md, rule 5).
gk_result check_pose_out(const char *fn, const gk_hand_pose *out_pose) {
  return check_out(fn, "out_pose", out_pose);
}

void copy_pose(const gk::device::HandPose &pose, gk_hand_pose *out_pose) {
  gk_hand_pose full{};
  gk::capi::pose_to_c(pose, full);
  gk::capi::copy_out(out_pose, full);
}

// The forward DOF slot of (@p convention, @p dof) and the sign that maps its angles
// (angles.hpp forward_sign()), or INVALID_ARGUMENT naming the DOF.
gk_result limit_slot(const char *fn, const gk_angle_convention &convention, std::uint32_t dof,
                     double &sign) {
  const std::int32_t bits = gk::capi::enum_bits(convention);
  if (bits != GK_ANGLE_CONVENTION_FORWARD && bits != GK_ANGLE_CONVENTION_ANATOMICAL) {
    return failf(GK_ERROR_INVALID_ARGUMENT, "{}: convention {} is not a gk_angle_convention", fn,
                 bits);
  }
  if (dof >= static_cast<std::uint32_t>(gk::skeleton::kDofCount)) {
    return failf(GK_ERROR_INVALID_ARGUMENT, "{}: dof {} is not 0..{}", fn, dof,
                 gk::skeleton::kDofCount - 1);
  }
  const auto conv = static_cast<gk::skeleton::AngleConvention>(bits);
  const auto d = static_cast<gk::skeleton::Dof>(dof);
  const std::optional<double> s = gk::skeleton::forward_sign(d, conv);
  if (!s) {
    return failf(GK_ERROR_INVALID_ARGUMENT,
                 "{}: {} (dof {}) has no limit of its own in the {} convention: each anatomical "
                 "shoulder angle depends on all three forward ones; set shoulder limits in the "
                 "forward convention ({}, ...)",
                 fn, gk::skeleton::dof_name(d, conv), dof, gk::skeleton::convention_name(conv),
                 gk::skeleton::dof_name(gk::skeleton::Dof::ShoulderElevation));
  }
  sign = *s;
  return GK_OK;
}

using gk::skeleton::kFingerCount;
using gk::skeleton::kHandJointCount;

gk::skeleton::HandGeometry from_c(const gk_hand_geometry &in) {
  gk::skeleton::HandGeometry g;
  const auto point = [](const float(&p)[3]) {
    return Eigen::Vector3d(static_cast<double>(p[0]), static_cast<double>(p[1]),
                           static_cast<double>(p[2]));
  };
  for (int f = 0; f < kFingerCount; ++f) {
    gk::skeleton::FingerLengths &fl = g.finger[static_cast<std::size_t>(f)];
    fl.p_hand_metacarpal_m = point(in.finger_metacarpal_base_m[f]);
    fl.p_hand_mcp_m = point(in.finger_mcp_m[f]);
    fl.proximal_m = static_cast<double>(in.finger_phalanx_length_m[f][0]);
    fl.intermediate_m = static_cast<double>(in.finger_phalanx_length_m[f][1]);
    fl.distal_m = static_cast<double>(in.finger_phalanx_length_m[f][2]);
  }
  g.thumb.p_hand_cmc_m = point(in.thumb_cmc_m);
  g.thumb.metacarpal_m = static_cast<double>(in.thumb_length_m[0]);
  g.thumb.proximal_m = static_cast<double>(in.thumb_length_m[1]);
  g.thumb.distal_m = static_cast<double>(in.thumb_length_m[2]);
  for (int j = 0; j < kHandJointCount; ++j) {
    g.joint_radius_m[static_cast<std::size_t>(j)] = static_cast<double>(in.joint_radius_m[j]);
  }
  return g;
}

void to_c(const gk::skeleton::HandGeometry &g, gk_hand_geometry &out) {
  const auto point = [](const Eigen::Vector3d &p, float(&o)[3]) {
    for (int i = 0; i < 3; ++i) o[i] = static_cast<float>(p(i));
  };
  for (int f = 0; f < kFingerCount; ++f) {
    const gk::skeleton::FingerLengths &fl = g.finger[static_cast<std::size_t>(f)];
    point(fl.p_hand_metacarpal_m, out.finger_metacarpal_base_m[f]);
    point(fl.p_hand_mcp_m, out.finger_mcp_m[f]);
    out.finger_phalanx_length_m[f][0] = static_cast<float>(fl.proximal_m);
    out.finger_phalanx_length_m[f][1] = static_cast<float>(fl.intermediate_m);
    out.finger_phalanx_length_m[f][2] = static_cast<float>(fl.distal_m);
  }
  point(g.thumb.p_hand_cmc_m, out.thumb_cmc_m);
  out.thumb_length_m[0] = static_cast<float>(g.thumb.metacarpal_m);
  out.thumb_length_m[1] = static_cast<float>(g.thumb.proximal_m);
  out.thumb_length_m[2] = static_cast<float>(g.thumb.distal_m);
  for (int j = 0; j < kHandJointCount; ++j) {
    out.joint_radius_m[j] = static_cast<float>(g.joint_radius_m[static_cast<std::size_t>(j)]);
  }
}

gk::skeleton::BodyMeasurements from_c(const gk_body_measurements &in) {
  gk::skeleton::BodyMeasurements m;
  m.hand_length_m = in.hand_length_m;
  m.hand_width_m = in.hand_width_m;
  m.forearm_length_m = in.forearm_length_m;
  m.upper_arm_length_m = in.upper_arm_length_m;
  m.shoulder_width_m = in.shoulder_width_m;
  return m;
}

}  // namespace

extern "C" {

GK_API gk_result gk_device_set_body_measurements(gk_device *device,
                                                 const gk_body_measurements *measurements) {
  return guard("gk_device_set_body_measurements", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_set_body_measurements(device, measurements);
    const char *fn = "gk_device_set_body_measurements";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = check_out(fn, "measurements", measurements); r != GK_OK) return r;
    const gk_body_measurements in = read_in(measurements, kDefaultMeasurements);
    gk::skeleton::BodyMeasurements m;
    m.hand_length_m = in.hand_length_m;
    m.hand_width_m = in.hand_width_m;
    m.forearm_length_m = in.forearm_length_m;
    m.upper_arm_length_m = in.upper_arm_length_m;
    m.shoulder_width_m = in.shoulder_width_m;
    device->engine->poses().set_measurements(m);
    return GK_OK;
  });
}

GK_API gk_result gk_device_get_body_measurements(const gk_device *device,
                                                 gk_body_measurements *out_measurements) {
  return guard("gk_device_get_body_measurements", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_get_body_measurements(device, out_measurements);
    const char *fn = "gk_device_get_body_measurements";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = check_out(fn, "out_measurements", out_measurements); r != GK_OK) return r;
    const gk::skeleton::BodyMeasurements m = device->engine->poses().measurements();
    gk_body_measurements out = gk::capi::full_out<gk_body_measurements>();
    out.hand_length_m = static_cast<float>(m.hand_length_m);
    out.hand_width_m = static_cast<float>(m.hand_width_m);
    out.forearm_length_m = static_cast<float>(m.forearm_length_m);
    out.upper_arm_length_m = static_cast<float>(m.upper_arm_length_m);
    out.shoulder_width_m = static_cast<float>(m.shoulder_width_m);
    gk::capi::copy_out(out_measurements, out);
    return GK_OK;
  });
}

GK_API gk_result gk_hand_geometry_from_measurements(const gk_body_measurements *measurements,
                                                    gk_hand_geometry *out_geometry) {
  return guard("gk_hand_geometry_from_measurements", [&] {
    const char *fn = "gk_hand_geometry_from_measurements";
    if (gk_result r = check_out(fn, "measurements", measurements); r != GK_OK) return r;
    if (gk_result r = check_out(fn, "out_geometry", out_geometry); r != GK_OK) return r;
    const gk::skeleton::BodyMeasurements m = from_c(read_in(measurements, kDefaultMeasurements));
    if (auto why = gk::skeleton::validate(m)) {
      return failf(GK_ERROR_INVALID_ARGUMENT, "{}: {}", fn, *why);
    }
    const auto g = gk::skeleton::HandGeometry::from_measurements(m);
    fill_out(out_geometry, [&](gk_hand_geometry &full) { to_c(g, full); });
    return GK_OK;
  });
}

GK_API gk_result gk_device_set_hand_geometry(gk_device *device, gk_side side,
                                             const gk_hand_geometry *geometry) {
  return guard("gk_device_set_hand_geometry", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_set_hand_geometry(device, side, geometry);
    const char *fn = "gk_device_set_hand_geometry";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = gk::capi::check_side(fn, side); r != GK_OK) return r;
    if (gk_result r = check_out(fn, "geometry", geometry); r != GK_OK) return r;
    device->engine->poses().set_hand_geometry(side, from_c(read_in(geometry, kNoGeometry)));
    return GK_OK;
  });
}

GK_API gk_result gk_device_get_hand_geometry(const gk_device *device, gk_side side,
                                             gk_hand_geometry *out_geometry) {
  return guard("gk_device_get_hand_geometry", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_get_hand_geometry(device, side, out_geometry);
    const char *fn = "gk_device_get_hand_geometry";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = gk::capi::check_side(fn, side); r != GK_OK) return r;
    if (gk_result r = check_out(fn, "out_geometry", out_geometry); r != GK_OK) return r;
    fill_out(out_geometry,
             [&](gk_hand_geometry &g) { to_c(device->engine->poses().hand_geometry(side), g); });
    return GK_OK;
  });
}

GK_API gk_result gk_device_get_latest_pose(const gk_device *device, gk_side side,
                                           gk_hand_pose *out_pose) {
  return guard("gk_device_get_latest_pose", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_get_latest_pose(device, side, out_pose);
    const char *fn = "gk_device_get_latest_pose";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = check_pose_out(fn, out_pose); r != GK_OK) return r;
    const gk::device::Link *link = nullptr;
    if (gk_result r = find_link(fn, device, side, link); r != GK_OK) return r;
    gk::device::HandPose full;
    if (!device->engine->poses().latest(side, full)) {
      return failf(GK_ERROR_TIMEOUT, "{}: no frame has been solved since the pose calibration", fn);
    }
    copy_pose(full, out_pose);
    return GK_OK;
  });
}

GK_API gk_result gk_device_wait_pose(const gk_device *device, gk_side side, uint64_t after_index,
                                     int64_t timeout_ns, gk_hand_pose *out_pose) {
  return guard("gk_device_wait_pose", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_wait_pose(device, side, after_index, timeout_ns, out_pose);
    const char *fn = "gk_device_wait_pose";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = check_pose_out(fn, out_pose); r != GK_OK) return r;
    if (timeout_ns < 0) {
      return failf(GK_ERROR_INVALID_ARGUMENT, "{}: timeout_ns {} is negative", fn, timeout_ns);
    }
    const gk::device::Link *link = nullptr;
    if (gk_result r = find_link(fn, device, side, link); r != GK_OK) return r;
    gk::device::HandPose full;
    const gk::util::Result got = device->engine->poses().wait(side, after_index, timeout_ns, full);
    const gk_result r = got ? GK_OK : gk::capi::to_gk_result(got.code());
    if (r == GK_OK) copy_pose(full, out_pose);
    if (r == GK_ERROR_TIMEOUT) return failf(r, "{}: no pose within {} ns", fn, timeout_ns);
    if (r == GK_ERROR_DISCONNECTED) return failf(r, "{}: the stream has ended", fn);
    return r;
  });
}

GK_API gk_result gk_device_set_pose_callback(gk_device *device, gk_pose_callback callback,
                                             void *payload) {
  return guard("gk_device_set_pose_callback", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_set_pose_callback(device, callback, payload);
    if (gk_result r = check_device("gk_device_set_pose_callback", device); r != GK_OK) return r;
    gk::device::PoseListener listener;
    if (callback != nullptr) {
      // The pose is made into a gk_hand_pose for the callback only (capi/convert.cpp).
      listener = [device, callback, payload](const gk::device::HandPose &pose) {
        gk_hand_pose out{};
        gk::capi::pose_to_c(pose, out);
        callback(device, &out, payload);
      };
    }
    device->engine->set_pose_listener(std::move(listener));
    return GK_OK;
  });
}

GK_API gk_result gk_device_recenter(gk_device *device, int64_t timeout_ns,
                                    float *out_heading_change_rad) {
  return guard("gk_device_recenter", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_recenter(device, timeout_ns, out_heading_change_rad);
    const char *fn = "gk_device_recenter";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (timeout_ns <= 0) {
      return failf(GK_ERROR_INVALID_ARGUMENT, "{}: timeout_ns {} is not positive", fn, timeout_ns);
    }
    device->engine->refuse_in_callback("a re-centre");  // it waits for frames this thread makes
    const double change_rad = device->engine->poses().recenter(timeout_ns);
    if (out_heading_change_rad != nullptr) {
      *out_heading_change_rad = static_cast<float>(change_rad);
    }
    return GK_OK;
  });
}

GK_API gk_result gk_device_set_angle_convention(gk_device *device, gk_angle_convention convention) {
  return guard("gk_device_set_angle_convention", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_set_angle_convention(device, convention);
    const char *fn = "gk_device_set_angle_convention";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    const std::int32_t bits = gk::capi::enum_bits(convention);
    if (bits < 0 || bits >= gk::skeleton::kAngleConventionCount) {
      return failf(GK_ERROR_INVALID_ARGUMENT,
                   "{}: convention {} is not a gk_angle_convention (0 forward, 1 anatomical)", fn,
                   bits);
    }
    device->engine->poses().set_angle_convention(static_cast<gk::skeleton::AngleConvention>(bits));
    return GK_OK;
  });
}

GK_API gk_result gk_device_set_limit_mode(gk_device *device, gk_limit_mode mode) {
  return guard("gk_device_set_limit_mode", [&] {
    if (gk::capi::is_service(device)) return gk::capi::svc::device_set_limit_mode(device, mode);
    const char *fn = "gk_device_set_limit_mode";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    const std::int32_t bits = gk::capi::enum_bits(mode);
    if (bits != GK_LIMIT_MODE_CLAMP && bits != GK_LIMIT_MODE_MEASURE) {
      return failf(GK_ERROR_INVALID_ARGUMENT, "{}: mode {} is not a gk_limit_mode", fn, bits);
    }
    device->engine->poses().set_limit_mode(bits == GK_LIMIT_MODE_MEASURE
                                               ? gk::skeleton::LimitMode::Measure
                                               : gk::skeleton::LimitMode::Clamp);
    return GK_OK;
  });
}

GK_API gk_result gk_device_get_angle_convention(const gk_device *device,
                                                gk_angle_convention *out_convention) {
  return guard("gk_device_get_angle_convention", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_get_angle_convention(device, out_convention);
    const char *fn = "gk_device_get_angle_convention";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (out_convention == nullptr) {
      return failf(GK_ERROR_INVALID_ARGUMENT, "{}: out_convention is NULL", fn);
    }
    *out_convention = static_cast<gk_angle_convention>(device->engine->poses().angle_convention());
    return GK_OK;
  });
}

GK_API gk_result gk_device_get_limit_mode(const gk_device *device, gk_limit_mode *out_mode) {
  return guard("gk_device_get_limit_mode", [&] {
    if (gk::capi::is_service(device)) return gk::capi::svc::device_get_limit_mode(device, out_mode);
    const char *fn = "gk_device_get_limit_mode";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (out_mode == nullptr) return failf(GK_ERROR_INVALID_ARGUMENT, "{}: out_mode is NULL", fn);
    *out_mode = device->engine->poses().limit_mode() == gk::skeleton::LimitMode::Measure
                    ? GK_LIMIT_MODE_MEASURE
                    : GK_LIMIT_MODE_CLAMP;
    return GK_OK;
  });
}

GK_API gk_result gk_device_set_joint_limit(gk_device *device, gk_angle_convention convention,
                                           uint32_t dof, float lower_rad, float upper_rad) {
  return guard("gk_device_set_joint_limit", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_set_joint_limit(device, convention, dof, lower_rad, upper_rad);
    const char *fn = "gk_device_set_joint_limit";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    double sign = 1.0;
    if (gk_result r = limit_slot(fn, convention, dof, sign); r != GK_OK) return r;
    const auto d = static_cast<gk::skeleton::Dof>(dof);
    // Checked in the caller's convention first, so that the message shows the caller's numbers.
    // float(pi) is a little above pi: the float nearest an end of [-pi, pi] means that end.
    const auto snap = [](float v) {
      constexpr double kPi = std::numbers::pi;
      constexpr auto kPiFloat = static_cast<double>(static_cast<float>(kPi));
      const double x = v;
      if (x > kPi && x <= kPiFloat) return kPi;
      if (x < -kPi && x >= -kPiFloat) return -kPi;
      return x;
    };
    const gk::skeleton::JointLimit given{snap(lower_rad), snap(upper_rad)};
    if (auto why = gk::skeleton::validate(d, given)) {
      const auto conv = static_cast<gk::skeleton::AngleConvention>(gk::capi::enum_bits(convention));
      return failf(GK_ERROR_INVALID_ARGUMENT, "{}: {} ({} convention), nothing changed: {}", fn,
                   gk::skeleton::dof_name(d, conv), gk::skeleton::convention_name(conv), *why);
    }
    const gk::skeleton::JointLimit forward =
        sign > 0.0 ? given : gk::skeleton::JointLimit{-given.upper_rad, -given.lower_rad};
    device->engine->poses().set_joint_limit(d, forward);
    return GK_OK;
  });
}

GK_API gk_result gk_device_get_joint_limit(const gk_device *device, gk_angle_convention convention,
                                           uint32_t dof, float *out_lower_rad,
                                           float *out_upper_rad) {
  return guard("gk_device_get_joint_limit", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_get_joint_limit(device, convention, dof, out_lower_rad,
                                                   out_upper_rad);
    const char *fn = "gk_device_get_joint_limit";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (out_lower_rad == nullptr || out_upper_rad == nullptr) {
      return failf(GK_ERROR_INVALID_ARGUMENT, "{}: out_lower_rad or out_upper_rad is NULL", fn);
    }
    double sign = 1.0;
    if (gk_result r = limit_slot(fn, convention, dof, sign); r != GK_OK) return r;
    const gk::skeleton::JointLimit l =
        device->engine->poses().joint_limit(static_cast<gk::skeleton::Dof>(dof));
    *out_lower_rad = static_cast<float>(sign > 0.0 ? l.lower_rad : -l.upper_rad);
    *out_upper_rad = static_cast<float>(sign > 0.0 ? l.upper_rad : -l.lower_rad);
    return GK_OK;
  });
}

GK_API gk_result gk_calibration_start(gk_device *device, gk_calibration_kind kind, uint32_t flags) {
  return guard("gk_calibration_start", [&] {
    if (gk::capi::is_service(device)) return gk::capi::svc::calibration_start(device, kind, flags);
    const char *fn = "gk_calibration_start";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    const std::int32_t kind_bits = gk::capi::enum_bits(kind);
    if (kind_bits != GK_CALIBRATION_POSE && kind_bits != GK_CALIBRATION_SENSORS &&
        kind_bits != GK_CALIBRATION_GYRO_BIAS) {
      return failf(GK_ERROR_INVALID_ARGUMENT, "{}: kind {} is not a gk_calibration_kind", fn,
                   kind_bits);
    }
    if ((flags & ~std::uint32_t{GK_CALIBRATION_FLAG_AUTO_FINISH | GK_CALIBRATION_FLAG_FACTORY}) !=
        0) {
      return failf(GK_ERROR_INVALID_ARGUMENT, "{}: unknown flags 0x{:x}", fn, flags);
    }
    device->engine->calibration_start(gk::capi::kind_from_c(kind), gk::capi::options_from_c(flags));
    return GK_OK;
  });
}

GK_API gk_result gk_calibration_get_status(const gk_device *device, gk_side side,
                                           gk_calibration_status *out_status) {
  return guard("gk_calibration_get_status", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::calibration_get_status(device, side, out_status);
    const char *fn = "gk_calibration_get_status";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = check_out(fn, "out_status", out_status); r != GK_OK) return r;
    const gk::device::Link *link = nullptr;
    if (gk_result r = find_link(fn, device, side, link); r != GK_OK) return r;
    fill_out(out_status, [&](gk_calibration_status &full) {
      gk::capi::calibration_status_to_c(device->engine->calibration_status(side), full);
    });
    return GK_OK;
  });
}

GK_API gk_result gk_calibration_get_unit_detail(const gk_device *device, gk_side side,
                                                gk_segment segment,
                                                gk_calibration_unit_detail *out_detail) {
  return guard("gk_calibration_get_unit_detail", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::calibration_get_unit_detail(device, side, segment, out_detail);
    const char *fn = "gk_calibration_get_unit_detail";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = check_out(fn, "out_detail", out_detail); r != GK_OK) return r;
    const std::int32_t u = gk::capi::enum_bits(segment);
    if (u < 0 || u >= GK_UNITS_PER_SIDE) {
      return failf(GK_ERROR_INVALID_ARGUMENT, "{}: segment {} is not 0..{}", fn, u,
                   GK_UNITS_PER_SIDE - 1);
    }
    const gk::device::Link *link = nullptr;
    if (gk_result r = find_link(fn, device, side, link); r != GK_OK) return r;
    fill_out(out_detail, [&](gk_calibration_unit_detail &d) {
      gk::capi::unit_detail_to_c(
          device->engine->calibration_unit_detail(side, static_cast<std::size_t>(u)), d);
    });
    return GK_OK;
  });
}

GK_API gk_result gk_calibration_finish(gk_device *device, gk_calibration_report *out_report) {
  return guard("gk_calibration_finish", [&] {
    if (gk::capi::is_service(device)) return gk::capi::svc::calibration_finish(device, out_report);
    const char *fn = "gk_calibration_finish";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (out_report != nullptr) {
      if (gk_result r = check_out(fn, "out_report", out_report); r != GK_OK) return r;
    }
    gk::device::CalibrationReport engine_report;
    const bool applied = device->engine->calibration_finish(engine_report);
    gk_calibration_report report = gk::capi::full_out<gk_calibration_report>();
    gk::capi::calibration_report_to_c(engine_report, report);
    if (out_report != nullptr) gk::capi::copy_out(out_report, report);  // refused ones too
    if (!applied) {
      return failf(GK_ERROR_CALIBRATION_FAILED, "{}: refused, nothing changed:\n{}", fn,
                   report.message);
    }
    return GK_OK;
  });
}

GK_API gk_result gk_calibration_cancel(gk_device *device) {
  return guard("gk_calibration_cancel", [&] {
    if (gk::capi::is_service(device)) return gk::capi::svc::calibration_cancel(device);
    if (gk_result r = check_device("gk_calibration_cancel", device); r != GK_OK) return r;
    device->engine->calibration_cancel();
    return GK_OK;
  });
}

GK_API gk_result gk_calibration_get_report(const gk_device *device,
                                           gk_calibration_report *out_report) {
  return guard("gk_calibration_get_report", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::calibration_get_report(device, out_report);
    const char *fn = "gk_calibration_get_report";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = check_out(fn, "out_report", out_report); r != GK_OK) return r;
    if (!fill_out(out_report, [&](gk_calibration_report &full) {
          gk::device::CalibrationReport last;
          if (!device->engine->calibration_report(last)) return false;
          gk::capi::calibration_report_to_c(last, full);
          return true;
        })) {
      return failf(GK_ERROR_NOT_FOUND, "{}: no calibration has finished on this device", fn);
    }
    return GK_OK;
  });
}

}  // extern "C"
