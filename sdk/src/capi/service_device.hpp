// SPDX-License-Identifier: Apache-2.0
// The service:// side of every device entry point: each gk_device_* / gk_calibration_* function
// that takes a device hands a service:// device to its namesake here (one line at its top), which
// answers from the client's latest values or asks glovekitd (service/client.hpp). Same arguments,
// results and messages as the in-process engine; argument checks first, as there.
#pragma once

#include <glovekit/glovekit.h>

struct gk_device;

namespace gk::capi::svc {

/// Opens a service:// URI (gk_device_open()).
gk_result device_open(gk_device **out_device, const char *uri);
int32_t device_has_side(const gk_device *device, gk_side side);

gk_result device_start(gk_device *device);
gk_result device_stop(gk_device *device);
gk_result device_get_glove_info(const gk_device *device, gk_side side, gk_glove_info *out_info);
gk_result device_get_latest_frame(const gk_device *device, gk_side side, gk_frame *out_frame);
gk_result device_wait_frame(const gk_device *device, gk_side side, uint64_t after_index,
                            int64_t timeout_ns, gk_frame *out_frame);
gk_result device_set_frame_callback(gk_device *device, gk_frame_callback callback, void *payload);
gk_result device_get_stats(const gk_device *device, gk_side side, gk_stats *out_stats);
gk_result device_get_link_state(const gk_device *device, gk_side side, gk_link_state *out_state);
gk_result device_set_link_callback(gk_device *device, gk_link_callback callback, void *payload);
gk_result device_record_start(gk_device *device, const char *path);
gk_result device_record_stop(gk_device *device);
gk_result device_push_samples(gk_device *device, gk_side side, int64_t device_time_us,
                              const gk_unit_sample *units, uint32_t unit_count);
gk_result device_set_body_measurements(gk_device *device, const gk_body_measurements *measurements);
gk_result device_get_body_measurements(const gk_device *device,
                                       gk_body_measurements *out_measurements);
gk_result device_set_hand_geometry(gk_device *device, gk_side side,
                                   const gk_hand_geometry *geometry);
gk_result device_get_hand_geometry(const gk_device *device, gk_side side,
                                   gk_hand_geometry *out_geometry);
gk_result device_get_latest_pose(const gk_device *device, gk_side side, gk_hand_pose *out_pose);
gk_result device_wait_pose(const gk_device *device, gk_side side, uint64_t after_index,
                           int64_t timeout_ns, gk_hand_pose *out_pose);
gk_result device_set_pose_callback(gk_device *device, gk_pose_callback callback, void *payload);
gk_result device_recenter(gk_device *device, int64_t timeout_ns, float *out_heading_change_rad);
gk_result device_set_angle_convention(gk_device *device, gk_angle_convention convention);
gk_result device_set_limit_mode(gk_device *device, gk_limit_mode mode);
gk_result device_get_angle_convention(const gk_device *device, gk_angle_convention *out_convention);
gk_result device_get_limit_mode(const gk_device *device, gk_limit_mode *out_mode);
gk_result device_set_joint_limit(gk_device *device, gk_angle_convention convention, uint32_t dof,
                                 float lower_rad, float upper_rad);
gk_result device_get_joint_limit(const gk_device *device, gk_angle_convention convention,
                                 uint32_t dof, float *out_lower_rad, float *out_upper_rad);
gk_result calibration_start(gk_device *device, gk_calibration_kind kind, uint32_t flags);
gk_result calibration_get_status(const gk_device *device, gk_side side,
                                 gk_calibration_status *out_status);
gk_result calibration_get_unit_detail(const gk_device *device, gk_side side, gk_segment segment,
                                      gk_calibration_unit_detail *out_detail);
gk_result calibration_finish(gk_device *device, gk_calibration_report *out_report);
gk_result calibration_cancel(gk_device *device);
gk_result calibration_get_report(const gk_device *device, gk_calibration_report *out_report);
gk_result calibration_get_info(const gk_device *device, gk_side side,
                               gk_calibration_info *out_info);
gk_result calibration_save(gk_device *device, const char *directory);
gk_result calibration_load(gk_device *device, const char *directory);
gk_result calibration_reset(gk_device *device, const char *directory);

}  // namespace gk::capi::svc
