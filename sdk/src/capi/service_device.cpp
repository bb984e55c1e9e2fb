// SPDX-License-Identifier: Apache-2.0
// The service:// device: each entry point's namesake (capi/service_device.hpp). Streams, latest
// values, waiters and callbacks are the client's own (service/client.hpp); everything the engine
// keeps (calibration, settings, recording, statistics) is a REQUEST to glovekitd, whose REPLY
// carries the public call's result and message there.
#include <glovekit/glovekit.h>

#include <filesystem>
#include <memory>
#include <string>

#include "capi/error.hpp"
#include "capi/handles.hpp"
#include "capi/service_device.hpp"
#include "protocol/gk_service_proto.h"
#include "service/client.hpp"

namespace gk::capi::svc {
namespace {

using service::Client;
using service::Reply;

Client &client_of(const gk_device *device) { return *device->service; }

gk_svc_request_args no_args() {
  gk_svc_request_args args{};
  return args;
}

gk_svc_request_args side_args(gk_side side) {
  gk_svc_request_args args{};
  args.side = static_cast<std::uint8_t>(side);
  return args;
}

/// The service's failure as this thread's error: its result and its message (which names the
/// call, as the in-process engine's would).
gk_result service_failure(const char *function, const Reply &reply) {
  if (reply.message.empty()) {
    return failf(reply.result, "{}: the service answered {}", function,
                 gk_result_string(reply.result));
  }
  return fail(reply.result, reply.message);
}

/// A REQUEST without payload in its REPLY.
gk_result ask(const char *function, const gk_device *device, std::uint16_t op,
              const gk_svc_request_args &args, std::int64_t extra_timeout_ns = 0) {
  const Reply reply = client_of(device).call(op, args, extra_timeout_ns);
  if (reply.result != GK_OK) return service_failure(function, reply);
  return GK_OK;
}

/// GK_OK when a successful REPLY carries its operation's result, else a PROTOCOL error (a
/// zeroed payload must not pass for the service's answer).
gk_result check_payload(const char *function, const Reply &reply) {
  if (reply.has_payload) return GK_OK;
  return failf(GK_ERROR_PROTOCOL, "{}: the service's reply carries no result", function);
}

/// A REQUEST whose REPLY carries a T (@p member picks it from the payload), copied to @p out
/// (struct_size rule: the caller's prefix). Check @p out first.
template <typename T, typename Member>
gk_result ask_out(const char *function, const gk_device *device, std::uint16_t op,
                  const gk_svc_request_args &args, T *out, Member member) {
  const Reply reply = client_of(device).call(op, args);
  if (reply.result != GK_OK) return service_failure(function, reply);
  if (gk_result r = check_payload(function, reply); r != GK_OK) return r;
  T full = member(reply.body->payload);
  full.struct_size = static_cast<std::uint32_t>(sizeof(T));
  copy_out(out, full);
  return GK_OK;
}

/// INVALID_ARGUMENT for a bad side, NOT_FOUND for one the service's device lacks (as find_link).
gk_result check_glove(const char *function, const gk_device *device, const gk_side &side) {
  if (gk_result r = check_side(function, side); r != GK_OK) return r;
  if (!client_of(device).has_side(side)) {
    return failf(GK_ERROR_NOT_FOUND, "{}: the device has no {} glove", function,
                 side == GK_SIDE_LEFT ? "left" : "right");
  }
  return GK_OK;
}

/// A path for the service's machine: NULL -> "" (its default); a relative one made absolute
/// for a local service (whose working directory is not the caller's). Too long: refused.
gk_result path_arg(const char *function, const gk_device *device, const char *path,
                   const char *name, char (&out)[GK_PATH_CAPACITY]) {
  std::string text = path == nullptr ? std::string() : std::string(path);
  if (!text.empty() && !client_of(device).uri().tcp()) {
    std::error_code ec;
    const std::filesystem::path absolute = std::filesystem::absolute(text, ec);
    if (!ec) text = absolute.string();
  }
  if (text.size() >= GK_PATH_CAPACITY) {
    return failf(GK_ERROR_INVALID_ARGUMENT, "{}: {} is longer than {} bytes", function, name,
                 GK_PATH_CAPACITY - 1);
  }
  std::memcpy(out, text.data(), text.size());
  out[text.size()] = '\0';
  return GK_OK;
}

gk_result directory_arg(const char *function, const gk_device *device, const char *directory,
                        char (&out)[GK_PATH_CAPACITY]) {
  if (directory != nullptr && directory[0] == '\0') {
    return failf(GK_ERROR_INVALID_ARGUMENT,
                 "{}: directory is empty (pass NULL for the default directory)", function);
  }
  return path_arg(function, device, directory, "directory", out);
}

/// A gk_* enum argument that travels as a u8: values the engine would refuse stay refused here
/// (a 300 must not arrive as 44).
template <typename E>
gk_result check_small_enum(const char *function, const char *name, const E &value,
                           std::int32_t count) {
  const std::int32_t bits = enum_bits(value);
  if (bits < 0 || bits >= count) {
    return failf(GK_ERROR_INVALID_ARGUMENT, "{}: {} {} is not 0..{}", function, name, bits,
                 count - 1);
  }
  return GK_OK;
}

}  // namespace

gk_result device_open(gk_device **out_device, const char *uri) {
  auto handle = std::make_unique<gk_device>();
  handle->service_poses = std::make_unique<ServicePoses>();
  handle->service = Client::open(uri);
  handle->service->set_handle(handle.get());
  // Before start(): the client hands poses on only between start() and stop().
  handle->service->set_pose_sink(&ServicePoses::sink, handle->service_poses.get());
  *out_device = handle.release();
  return GK_OK;
}

int32_t device_has_side(const gk_device *device, gk_side side) {
  const std::int32_t bits = enum_bits(side);
  if (bits != GK_SIDE_LEFT && bits != GK_SIDE_RIGHT) return 0;
  return client_of(device).has_side(side) ? 1 : 0;
}

gk_result device_start(gk_device *device) {
  if (gk_result r = check_device("gk_device_start", device); r != GK_OK) return r;
  device->service_poses->clear();  // the index starts again at 1, and so does the history
  client_of(device).start();
  return GK_OK;
}

gk_result device_stop(gk_device *device) {
  if (gk_result r = check_device("gk_device_stop", device); r != GK_OK) return r;
  client_of(device).stop();
  return GK_OK;
}

gk_result device_get_glove_info(const gk_device *device, gk_side side, gk_glove_info *out_info) {
  const char *fn = "gk_device_get_glove_info";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_out(fn, "out_info", out_info); r != GK_OK) return r;
  if (gk_result r = check_glove(fn, device, side); r != GK_OK) return r;
  fill_out(out_info, [&](gk_glove_info &full) { client_of(device).glove_info(side, full); });
  return GK_OK;
}

gk_result device_get_latest_frame(const gk_device *device, gk_side side, gk_frame *out_frame) {
  const char *fn = "gk_device_get_latest_frame";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_out(fn, "out_frame", out_frame); r != GK_OK) return r;
  if (gk_result r = check_glove(fn, device, side); r != GK_OK) return r;
  if (!fill_out(out_frame, [&](gk_frame &f) { return client_of(device).latest_frame(side, f); })) {
    return fail(GK_ERROR_TIMEOUT, "gk_device_get_latest_frame: no frame has arrived yet");
  }
  return GK_OK;
}

gk_result device_wait_frame(const gk_device *device, gk_side side, uint64_t after_index,
                            int64_t timeout_ns, gk_frame *out_frame) {
  const char *fn = "gk_device_wait_frame";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_out(fn, "out_frame", out_frame); r != GK_OK) return r;
  if (timeout_ns < 0) {
    return failf(GK_ERROR_INVALID_ARGUMENT, "{}: timeout_ns {} is negative", fn, timeout_ns);
  }
  if (gk_result r = check_glove(fn, device, side); r != GK_OK) return r;
  const gk_result r = fill_out(out_frame, [&](gk_frame &f) {
    return client_of(device).wait_frame(side, after_index, timeout_ns, f);
  });
  if (r == GK_ERROR_TIMEOUT) return failf(r, "{}: no frame within {} ns", fn, timeout_ns);
  if (r == GK_ERROR_DISCONNECTED) return failf(r, "{}: the stream has ended", fn);
  return r;
}

gk_result device_set_frame_callback(gk_device *device, gk_frame_callback callback, void *payload) {
  if (gk_result r = check_device("gk_device_set_frame_callback", device); r != GK_OK) return r;
  client_of(device).set_frame_callback(callback, payload);
  return GK_OK;
}

gk_result device_get_stats(const gk_device *device, gk_side side, gk_stats *out_stats) {
  const char *fn = "gk_device_get_stats";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_out(fn, "out_stats", out_stats); r != GK_OK) return r;
  if (gk_result r = check_glove(fn, device, side); r != GK_OK) return r;
  // The glove's link statistics are the service's; frames, gaps and losses are this client's
  // (what reached it, and what the service dropped for it). While the service is away the last
  // statistics it gave stay readable, as a device's do while its link is down.
  fill_out(out_stats, [&](gk_stats &full) { client_of(device).stats(side, full); });
  return GK_OK;
}

gk_result device_get_link_state(const gk_device *device, gk_side side, gk_link_state *out_state) {
  const char *fn = "gk_device_get_link_state";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (out_state == nullptr) return failf(GK_ERROR_INVALID_ARGUMENT, "{}: out_state is NULL", fn);
  if (gk_result r = check_glove(fn, device, side); r != GK_OK) return r;
  *out_state = client_of(device).link_state(side);
  return GK_OK;
}

gk_result device_set_link_callback(gk_device *device, gk_link_callback callback, void *payload) {
  if (gk_result r = check_device("gk_device_set_link_callback", device); r != GK_OK) return r;
  client_of(device).set_link_callback(callback, payload);
  return GK_OK;
}

gk_result device_record_start(gk_device *device, const char *path) {
  const char *fn = "gk_device_record_start";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (path == nullptr || *path == '\0') {
    return fail(GK_ERROR_INVALID_ARGUMENT, "gk_device_record_start: path is NULL or empty");
  }
  gk_svc_request_args args = no_args();
  if (gk_result r = path_arg(fn, device, path, "path", args.text); r != GK_OK) return r;
  return ask(fn, device, GK_SVC_OP_RECORD_START, args);
}

gk_result device_record_stop(gk_device *device) {
  if (gk_result r = check_device("gk_device_record_stop", device); r != GK_OK) return r;
  return ask("gk_device_record_stop", device, GK_SVC_OP_RECORD_STOP, no_args());
}

gk_result device_push_samples(gk_device *device, gk_side side, int64_t device_time_us,
                              const gk_unit_sample *units, uint32_t unit_count) {
  (void)side;
  (void)device_time_us;
  (void)units;
  (void)unit_count;
  if (gk_result r = check_device("gk_device_push_samples", device); r != GK_OK) return r;
  return failf(GK_ERROR_BAD_STATE,
               "gk_device_push_samples: {} streams its own gloves and takes no samples; push "
               "samples to a feed:// device opened in this program",
               client_of(device).uri().describe());
}

gk_result device_set_body_measurements(gk_device *device,
                                       const gk_body_measurements *measurements) {
  const char *fn = "gk_device_set_body_measurements";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_out(fn, "measurements", measurements); r != GK_OK) return r;
  gk_svc_request_args args = no_args();
  args.measurements = read_in(measurements, full_out<gk_body_measurements>());
  return ask(fn, device, GK_SVC_OP_SET_BODY_MEASUREMENTS, args);
}

gk_result device_get_body_measurements(const gk_device *device,
                                       gk_body_measurements *out_measurements) {
  const char *fn = "gk_device_get_body_measurements";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_out(fn, "out_measurements", out_measurements); r != GK_OK) return r;
  return ask_out(fn, device, GK_SVC_OP_GET_BODY_MEASUREMENTS, no_args(), out_measurements,
                 [](const auto &p) { return p.measurements; });
}

gk_result device_set_hand_geometry(gk_device *device, gk_side side,
                                   const gk_hand_geometry *geometry) {
  const char *fn = "gk_device_set_hand_geometry";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_side(fn, side); r != GK_OK) return r;
  if (gk_result r = check_out(fn, "geometry", geometry); r != GK_OK) return r;
  gk_svc_request_args args = side_args(side);
  args.geometry = read_in(geometry, full_out<gk_hand_geometry>());
  return ask(fn, device, GK_SVC_OP_SET_HAND_GEOMETRY, args);
}

gk_result device_get_hand_geometry(const gk_device *device, gk_side side,
                                   gk_hand_geometry *out_geometry) {
  const char *fn = "gk_device_get_hand_geometry";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_side(fn, side); r != GK_OK) return r;
  if (gk_result r = check_out(fn, "out_geometry", out_geometry); r != GK_OK) return r;
  return ask_out(fn, device, GK_SVC_OP_GET_HAND_GEOMETRY, side_args(side), out_geometry,
                 [](const auto &p) { return p.geometry; });
}

gk_result device_get_latest_pose(const gk_device *device, gk_side side, gk_hand_pose *out_pose) {
  const char *fn = "gk_device_get_latest_pose";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_out(fn, "out_pose", out_pose); r != GK_OK) return r;
  if (gk_result r = check_glove(fn, device, side); r != GK_OK) return r;
  if (!fill_out(out_pose,
                [&](gk_hand_pose &p) { return client_of(device).latest_pose(side, p); })) {
    return failf(GK_ERROR_TIMEOUT, "{}: no frame has been solved since the pose calibration", fn);
  }
  return GK_OK;
}

gk_result device_wait_pose(const gk_device *device, gk_side side, uint64_t after_index,
                           int64_t timeout_ns, gk_hand_pose *out_pose) {
  const char *fn = "gk_device_wait_pose";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_out(fn, "out_pose", out_pose); r != GK_OK) return r;
  if (timeout_ns < 0) {
    return failf(GK_ERROR_INVALID_ARGUMENT, "{}: timeout_ns {} is negative", fn, timeout_ns);
  }
  if (gk_result r = check_glove(fn, device, side); r != GK_OK) return r;
  const gk_result r = fill_out(out_pose, [&](gk_hand_pose &p) {
    return client_of(device).wait_pose(side, after_index, timeout_ns, p);
  });
  if (r == GK_ERROR_TIMEOUT) return failf(r, "{}: no pose within {} ns", fn, timeout_ns);
  if (r == GK_ERROR_DISCONNECTED) return failf(r, "{}: the stream has ended", fn);
  return r;
}

gk_result device_set_pose_callback(gk_device *device, gk_pose_callback callback, void *payload) {
  if (gk_result r = check_device("gk_device_set_pose_callback", device); r != GK_OK) return r;
  client_of(device).set_pose_callback(callback, payload);
  return GK_OK;
}

gk_result device_recenter(gk_device *device, int64_t timeout_ns, float *out_heading_change_rad) {
  const char *fn = "gk_device_recenter";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (timeout_ns <= 0) {
    return failf(GK_ERROR_INVALID_ARGUMENT, "{}: timeout_ns {} is not positive", fn, timeout_ns);
  }
  gk_svc_request_args args = no_args();
  args.timeout_ns = timeout_ns;
  // The service waits up to timeout_ns for the user to stand still: the reply may take as long.
  const Reply reply = client_of(device).call(GK_SVC_OP_RECENTER, args, timeout_ns);
  if (reply.result != GK_OK) return service_failure(fn, reply);
  if (out_heading_change_rad != nullptr && reply.has_payload) {
    *out_heading_change_rad = reply.body->payload.heading_change_rad;
  }
  return GK_OK;
}

gk_result device_set_angle_convention(gk_device *device, gk_angle_convention convention) {
  const char *fn = "gk_device_set_angle_convention";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_small_enum(fn, "convention", convention, 2); r != GK_OK) return r;
  gk_svc_request_args args = no_args();
  args.convention = static_cast<std::uint8_t>(enum_bits(convention));
  return ask(fn, device, GK_SVC_OP_SET_ANGLE_CONVENTION, args);
}

gk_result device_set_limit_mode(gk_device *device, gk_limit_mode mode) {
  const char *fn = "gk_device_set_limit_mode";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_small_enum(fn, "mode", mode, 2); r != GK_OK) return r;
  gk_svc_request_args args = no_args();
  args.limit_mode = static_cast<std::uint8_t>(enum_bits(mode));
  return ask(fn, device, GK_SVC_OP_SET_LIMIT_MODE, args);
}

gk_result device_get_angle_convention(const gk_device *device,
                                      gk_angle_convention *out_convention) {
  const char *fn = "gk_device_get_angle_convention";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (out_convention == nullptr) {
    return failf(GK_ERROR_INVALID_ARGUMENT, "{}: out_convention is NULL", fn);
  }
  const Reply reply = client_of(device).call(GK_SVC_OP_GET_ANGLE_CONVENTION, no_args());
  if (reply.result != GK_OK) return service_failure(fn, reply);
  if (gk_result r = check_payload(fn, reply); r != GK_OK) return r;
  *out_convention = static_cast<gk_angle_convention>(reply.body->payload.value);
  return GK_OK;
}

gk_result device_get_limit_mode(const gk_device *device, gk_limit_mode *out_mode) {
  const char *fn = "gk_device_get_limit_mode";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (out_mode == nullptr) return failf(GK_ERROR_INVALID_ARGUMENT, "{}: out_mode is NULL", fn);
  const Reply reply = client_of(device).call(GK_SVC_OP_GET_LIMIT_MODE, no_args());
  if (reply.result != GK_OK) return service_failure(fn, reply);
  if (gk_result r = check_payload(fn, reply); r != GK_OK) return r;
  *out_mode = static_cast<gk_limit_mode>(reply.body->payload.value);
  return GK_OK;
}

gk_result device_set_joint_limit(gk_device *device, gk_angle_convention convention, uint32_t dof,
                                 float lower_rad, float upper_rad) {
  const char *fn = "gk_device_set_joint_limit";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_small_enum(fn, "convention", convention, 2); r != GK_OK) return r;
  gk_svc_request_args args = no_args();
  args.convention = static_cast<std::uint8_t>(enum_bits(convention));
  args.dof = dof;
  args.lower_rad = lower_rad;
  args.upper_rad = upper_rad;
  return ask(fn, device, GK_SVC_OP_SET_JOINT_LIMIT, args);
}

gk_result device_get_joint_limit(const gk_device *device, gk_angle_convention convention,
                                 uint32_t dof, float *out_lower_rad, float *out_upper_rad) {
  const char *fn = "gk_device_get_joint_limit";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (out_lower_rad == nullptr || out_upper_rad == nullptr) {
    return failf(GK_ERROR_INVALID_ARGUMENT, "{}: out_lower_rad or out_upper_rad is NULL", fn);
  }
  if (gk_result r = check_small_enum(fn, "convention", convention, 2); r != GK_OK) return r;
  gk_svc_request_args args = no_args();
  args.convention = static_cast<std::uint8_t>(enum_bits(convention));
  args.dof = dof;
  const Reply reply = client_of(device).call(GK_SVC_OP_GET_JOINT_LIMIT, args);
  if (reply.result != GK_OK) return service_failure(fn, reply);
  if (gk_result r = check_payload(fn, reply); r != GK_OK) return r;
  *out_lower_rad = reply.body->payload.limit.lower_rad;
  *out_upper_rad = reply.body->payload.limit.upper_rad;
  return GK_OK;
}

gk_result calibration_start(gk_device *device, gk_calibration_kind kind, uint32_t flags) {
  const char *fn = "gk_calibration_start";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  const std::int32_t kind_bits = enum_bits(kind);
  if (kind_bits != GK_CALIBRATION_POSE && kind_bits != GK_CALIBRATION_SENSORS &&
      kind_bits != GK_CALIBRATION_GYRO_BIAS) {
    return failf(GK_ERROR_INVALID_ARGUMENT, "{}: kind {} is not a gk_calibration_kind", fn,
                 kind_bits);
  }
  gk_svc_request_args args = no_args();
  args.kind = static_cast<std::uint8_t>(kind_bits);
  args.flags = flags;
  return ask(fn, device, GK_SVC_OP_CALIB_START, args);
}

gk_result calibration_get_status(const gk_device *device, gk_side side,
                                 gk_calibration_status *out_status) {
  const char *fn = "gk_calibration_get_status";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_out(fn, "out_status", out_status); r != GK_OK) return r;
  if (gk_result r = check_glove(fn, device, side); r != GK_OK) return r;
  return ask_out(fn, device, GK_SVC_OP_CALIB_STATUS, side_args(side), out_status,
                 [](const auto &p) { return p.calibration_status; });
}

gk_result calibration_get_unit_detail(const gk_device *device, gk_side side, gk_segment segment,
                                      gk_calibration_unit_detail *out_detail) {
  const char *fn = "gk_calibration_get_unit_detail";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_out(fn, "out_detail", out_detail); r != GK_OK) return r;
  const std::int32_t u = enum_bits(segment);
  if (u < 0 || u >= GK_UNITS_PER_SIDE) {
    return failf(GK_ERROR_INVALID_ARGUMENT, "{}: segment {} is not 0..{}", fn, u,
                 GK_UNITS_PER_SIDE - 1);
  }
  if (gk_result r = check_glove(fn, device, side); r != GK_OK) return r;
  gk_svc_request_args args = side_args(side);
  args.segment = static_cast<std::uint8_t>(u);
  return ask_out(fn, device, GK_SVC_OP_CALIB_UNIT_DETAIL, args, out_detail,
                 [](const auto &p) { return p.unit_detail; });
}

gk_result calibration_finish(gk_device *device, gk_calibration_report *out_report) {
  const char *fn = "gk_calibration_finish";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (out_report != nullptr) {
    if (gk_result r = check_out(fn, "out_report", out_report); r != GK_OK) return r;
  }
  const Reply reply = client_of(device).call(GK_SVC_OP_CALIB_FINISH, no_args());
  if (out_report != nullptr && reply.has_payload) {  // refused ones too, as in-process
    gk_calibration_report full = reply.body->payload.calibration_report;
    full.struct_size = static_cast<std::uint32_t>(sizeof full);
    copy_out(out_report, full);
  }
  if (reply.result != GK_OK) return service_failure(fn, reply);
  return GK_OK;
}

gk_result calibration_cancel(gk_device *device) {
  if (gk_result r = check_device("gk_calibration_cancel", device); r != GK_OK) return r;
  return ask("gk_calibration_cancel", device, GK_SVC_OP_CALIB_CANCEL, no_args());
}

gk_result calibration_get_report(const gk_device *device, gk_calibration_report *out_report) {
  const char *fn = "gk_calibration_get_report";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_out(fn, "out_report", out_report); r != GK_OK) return r;
  return ask_out(fn, device, GK_SVC_OP_CALIB_REPORT, no_args(), out_report,
                 [](const auto &p) { return p.calibration_report; });
}

gk_result calibration_get_info(const gk_device *device, gk_side side,
                               gk_calibration_info *out_info) {
  const char *fn = "gk_calibration_get_info";
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  if (gk_result r = check_out(fn, "out_info", out_info); r != GK_OK) return r;
  if (gk_result r = check_glove(fn, device, side); r != GK_OK) return r;
  return ask_out(fn, device, GK_SVC_OP_CALIB_INFO, side_args(side), out_info,
                 [](const auto &p) { return p.calibration_info; });
}

namespace {

gk_result store_call(const char *fn, gk_device *device, const char *directory, std::uint16_t op) {
  if (gk_result r = check_device(fn, device); r != GK_OK) return r;
  gk_svc_request_args args = no_args();
  if (gk_result r = directory_arg(fn, device, directory, args.text); r != GK_OK) return r;
  return ask(fn, device, op, args);
}

}  // namespace

gk_result calibration_save(gk_device *device, const char *directory) {
  return store_call("gk_calibration_save", device, directory, GK_SVC_OP_CALIB_SAVE);
}

gk_result calibration_load(gk_device *device, const char *directory) {
  return store_call("gk_calibration_load", device, directory, GK_SVC_OP_CALIB_LOAD);
}

gk_result calibration_reset(gk_device *device, const char *directory) {
  return store_call("gk_calibration_reset", device, directory, GK_SVC_OP_CALIB_RESET);
}

}  // namespace gk::capi::svc
