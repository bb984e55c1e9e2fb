/* SPDX-License-Identifier: Apache-2.0 */
/* The payloads of the public structs (docs/service-protocol.md "Payloads"), written and read
 * field by field in the same order, so that each writer and its reader can be checked against
 * each other and the document at a glance; and the REQUEST arguments and REPLY payloads by
 * operation. The primitives are in gk_service_proto_wire.c. */
#include <string.h>

#include "protocol/gk_service_proto_internal.h"

/* ---- the public structs ------------------------------------------------------------------ */

void gk_svc_write_glove_info(gk_svc_writer *w, const gk_glove_info *v) {
  gk_svc_wenum(w, (uint32_t)v->side, SVC_MAX_SIDE, "glove_info.side");
  gk_svc_wstr(w, v->serial, sizeof v->serial, "glove_info.serial");
  gk_svc_w32(w, v->firmware_version);
  gk_svc_w32(w, v->hardware_id);
  gk_svc_w32(w, v->protocol_version);
  gk_svc_w32(w, v->unit_count);
  gk_svc_wf32(w, v->rate_hz);
  gk_svc_wf32(w, v->gyro_range_rad_s);
  gk_svc_wf32(w, v->accel_range_m_s2);
}

void gk_svc_read_glove_info(gk_svc_reader *r, gk_glove_info *v) {
  memset(v, 0, sizeof *v);
  v->struct_size = (uint32_t)sizeof *v;
  v->side = (gk_side)gk_svc_renum(r, SVC_MAX_SIDE, "glove_info.side");
  gk_svc_rstr(r, v->serial, sizeof v->serial, "glove_info.serial");
  v->firmware_version = gk_svc_r32(r, "glove_info.firmware_version");
  v->hardware_id = gk_svc_r32(r, "glove_info.hardware_id");
  v->protocol_version = gk_svc_r32(r, "glove_info.protocol_version");
  v->unit_count = gk_svc_r32(r, "glove_info.unit_count");
  v->rate_hz = gk_svc_rf32(r, "glove_info.rate_hz");
  v->gyro_range_rad_s = gk_svc_rf32(r, "glove_info.gyro_range_rad_s");
  v->accel_range_m_s2 = gk_svc_rf32(r, "glove_info.accel_range_m_s2");
}

void gk_svc_write_frame(gk_svc_writer *w, const gk_frame *v) {
  size_t u;
  gk_svc_wenum(w, (uint32_t)v->side, SVC_MAX_SIDE, "FRAME.side");
  gk_svc_w64(w, v->index);
  gk_svc_w32(w, v->sequence);
  if (v->unit_count > GK_UNITS_PER_SIDE) gk_svc_w_fail(w, GK_SVC_ERR_FIELD, "FRAME.unit_count");
  gk_svc_w8(w, v->unit_count);
  gk_svc_wi64(w, v->device_time_us);
  gk_svc_wi64(w, v->t_ns);
  gk_svc_wi64(w, v->received_ns);
  /* Every unit travels, also those past unit_count: the frame arrives bit for bit. */
  for (u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    const gk_unit_sample *s = &v->units[u];
    gk_svc_wf32s(w, s->accel_m_s2, 3);
    gk_svc_wf32s(w, s->gyro_rad_s, 3);
    gk_svc_wf32s(w, s->mag_uT, 3);
    gk_svc_w32(w, s->flags);
    gk_svc_wf32s(w, s->q_world_from_imu, 4);
  }
}

void gk_svc_read_frame(gk_svc_reader *r, gk_frame *v) {
  size_t u;
  size_t at;
  memset(v, 0, sizeof *v);
  v->struct_size = (uint32_t)sizeof *v;
  v->side = (gk_side)gk_svc_renum(r, SVC_MAX_SIDE, "FRAME.side");
  v->index = gk_svc_r64(r, "FRAME.index");
  v->sequence = gk_svc_r32(r, "FRAME.sequence");
  at = r->pos;
  v->unit_count = gk_svc_r8(r, "FRAME.unit_count");
  if (v->unit_count > GK_UNITS_PER_SIDE && r->err == GK_SVC_OK) {
    r->pos = at;
    gk_svc_r_fail(r, GK_SVC_ERR_FIELD, "FRAME.unit_count");
  }
  v->device_time_us = gk_svc_ri64(r, "FRAME.device_time_us");
  v->t_ns = gk_svc_ri64(r, "FRAME.t_ns");
  v->received_ns = gk_svc_ri64(r, "FRAME.received_ns");
  for (u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    gk_unit_sample *s = &v->units[u];
    gk_svc_rf32s(r, s->accel_m_s2, 3, "FRAME.units.accel_m_s2");
    gk_svc_rf32s(r, s->gyro_rad_s, 3, "FRAME.units.gyro_rad_s");
    gk_svc_rf32s(r, s->mag_uT, 3, "FRAME.units.mag_uT");
    s->flags = gk_svc_r32(r, "FRAME.units.flags");
    gk_svc_rf32s(r, s->q_world_from_imu, 4, "FRAME.units.q_world_from_imu");
  }
}

void gk_svc_write_pose(gk_svc_writer *w, const gk_hand_pose *v) {
  size_t j;
  gk_svc_wenum(w, (uint32_t)v->side, SVC_MAX_SIDE, "POSE.side");
  gk_svc_w64(w, v->index);
  gk_svc_wi64(w, v->t_ns);
  gk_svc_wi64(w, v->device_time_us);
  gk_svc_w32(w, v->flags);
  gk_svc_w32(w, v->measured_units);
  gk_svc_w32(w, v->dof_valid);
  gk_svc_w32(w, v->dof_at_limit);
  gk_svc_w32(w, v->dof_beyond_limit);
  gk_svc_wf32s(w, v->joint_angles_rad, GK_DOF_COUNT);
  for (j = 0; j < GK_JOINT_COUNT; ++j) {
    const gk_joint_pose *p = &v->joints[j];
    gk_svc_wf32s(w, p->position_m, 3);
    gk_svc_wf32s(w, p->orientation, 4);
    gk_svc_wf32(w, p->radius_m);
    gk_svc_w32(w, p->valid);
  }
}

void gk_svc_read_pose(gk_svc_reader *r, gk_hand_pose *v) {
  size_t j;
  memset(v, 0, sizeof *v);
  v->struct_size = (uint32_t)sizeof *v;
  v->side = (gk_side)gk_svc_renum(r, SVC_MAX_SIDE, "POSE.side");
  v->index = gk_svc_r64(r, "POSE.index");
  v->t_ns = gk_svc_ri64(r, "POSE.t_ns");
  v->device_time_us = gk_svc_ri64(r, "POSE.device_time_us");
  v->flags = gk_svc_r32(r, "POSE.flags");
  v->measured_units = gk_svc_r32(r, "POSE.measured_units");
  v->dof_valid = gk_svc_r32(r, "POSE.dof_valid");
  v->dof_at_limit = gk_svc_r32(r, "POSE.dof_at_limit");
  v->dof_beyond_limit = gk_svc_r32(r, "POSE.dof_beyond_limit");
  gk_svc_rf32s(r, v->joint_angles_rad, GK_DOF_COUNT, "POSE.joint_angles_rad");
  for (j = 0; j < GK_JOINT_COUNT; ++j) {
    gk_joint_pose *p = &v->joints[j];
    gk_svc_rf32s(r, p->position_m, 3, "POSE.joints.position_m");
    gk_svc_rf32s(r, p->orientation, 4, "POSE.joints.orientation");
    p->radius_m = gk_svc_rf32(r, "POSE.joints.radius_m");
    p->valid = gk_svc_r32(r, "POSE.joints.valid");
  }
}

void gk_svc_write_stats(gk_svc_writer *w, const gk_stats *v) {
  size_t u;
  gk_svc_wenum(w, (uint32_t)v->side, SVC_MAX_SIDE, "stats.side");
  gk_svc_w64(w, v->frames);
  gk_svc_w64(w, v->bytes);
  gk_svc_w64(w, v->crc_errors);
  gk_svc_w64(w, v->framing_errors);
  gk_svc_w64(w, v->bytes_skipped);
  gk_svc_w64(w, v->gaps);
  gk_svc_w64(w, v->frames_lost);
  gk_svc_w64(w, v->disconnects);
  gk_svc_wf64(w, v->rate_hz);
  for (u = 0; u < GK_UNITS_PER_SIDE; ++u) gk_svc_w32(w, v->unit_flags[u]);
}

void gk_svc_read_stats(gk_svc_reader *r, gk_stats *v) {
  size_t u;
  memset(v, 0, sizeof *v);
  v->struct_size = (uint32_t)sizeof *v;
  v->side = (gk_side)gk_svc_renum(r, SVC_MAX_SIDE, "stats.side");
  v->frames = gk_svc_r64(r, "stats.frames");
  v->bytes = gk_svc_r64(r, "stats.bytes");
  v->crc_errors = gk_svc_r64(r, "stats.crc_errors");
  v->framing_errors = gk_svc_r64(r, "stats.framing_errors");
  v->bytes_skipped = gk_svc_r64(r, "stats.bytes_skipped");
  v->gaps = gk_svc_r64(r, "stats.gaps");
  v->frames_lost = gk_svc_r64(r, "stats.frames_lost");
  v->disconnects = gk_svc_r64(r, "stats.disconnects");
  v->rate_hz = gk_svc_rf64(r, "stats.rate_hz");
  for (u = 0; u < GK_UNITS_PER_SIDE; ++u) v->unit_flags[u] = gk_svc_r32(r, "stats.unit_flags");
}

void gk_svc_write_calibration_status(gk_svc_writer *w, const gk_calibration_status *v) {
  size_t u;
  gk_svc_wenum(w, (uint32_t)v->kind, SVC_MAX_CALIBRATION_KIND, "calibration_status.kind");
  gk_svc_wenum(w, (uint32_t)v->side, SVC_MAX_SIDE, "calibration_status.side");
  gk_svc_w32(w, v->step);
  gk_svc_wf32(w, v->progress);
  gk_svc_wf32(w, v->still_s);
  gk_svc_w32(w, v->done);
  gk_svc_w64(w, v->frames);
  for (u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    gk_svc_wf32(w, v->units[u].progress);
    gk_svc_w32(w, v->units[u].done);
  }
  gk_svc_wstr(w, v->reason, sizeof v->reason, "calibration_status.reason");
}

void gk_svc_read_calibration_status(gk_svc_reader *r, gk_calibration_status *v) {
  size_t u;
  memset(v, 0, sizeof *v);
  v->struct_size = (uint32_t)sizeof *v;
  v->kind =
      (gk_calibration_kind)gk_svc_renum(r, SVC_MAX_CALIBRATION_KIND, "calibration_status.kind");
  v->side = (gk_side)gk_svc_renum(r, SVC_MAX_SIDE, "calibration_status.side");
  v->step = gk_svc_r32(r, "calibration_status.step");
  v->progress = gk_svc_rf32(r, "calibration_status.progress");
  v->still_s = gk_svc_rf32(r, "calibration_status.still_s");
  v->done = gk_svc_r32(r, "calibration_status.done");
  v->frames = gk_svc_r64(r, "calibration_status.frames");
  for (u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    v->units[u].progress = gk_svc_rf32(r, "calibration_status.units.progress");
    v->units[u].done = gk_svc_r32(r, "calibration_status.units.done");
  }
  gk_svc_rstr(r, v->reason, sizeof v->reason, "calibration_status.reason");
}

void gk_svc_write_calibration_report(gk_svc_writer *w, const gk_calibration_report *v) {
  size_t s, u;
  gk_svc_wenum(w, (uint32_t)v->kind, SVC_MAX_CALIBRATION_KIND, "calibration_report.kind");
  gk_svc_w32(w, v->ok);
  gk_svc_wf32(w, v->heading_rad);
  gk_svc_wstr(w, v->message, sizeof v->message, "calibration_report.message");
  gk_svc_w32(w, v->side_present[0]);
  gk_svc_w32(w, v->side_present[1]);
  for (s = 0; s < 2; ++s) {
    for (u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      const gk_calibration_unit_result *x = &v->units[s][u];
      gk_svc_w32(w, x->accepted);
      gk_svc_wf32(w, x->residual);
      gk_svc_wstr(w, x->reason, sizeof x->reason, "calibration_report.units.reason");
    }
  }
}

void gk_svc_read_calibration_report(gk_svc_reader *r, gk_calibration_report *v) {
  size_t s, u;
  memset(v, 0, sizeof *v);
  v->struct_size = (uint32_t)sizeof *v;
  v->kind =
      (gk_calibration_kind)gk_svc_renum(r, SVC_MAX_CALIBRATION_KIND, "calibration_report.kind");
  v->ok = gk_svc_r32(r, "calibration_report.ok");
  v->heading_rad = gk_svc_rf32(r, "calibration_report.heading_rad");
  gk_svc_rstr(r, v->message, sizeof v->message, "calibration_report.message");
  v->side_present[0] = gk_svc_r32(r, "calibration_report.side_present");
  v->side_present[1] = gk_svc_r32(r, "calibration_report.side_present");
  for (s = 0; s < 2; ++s) {
    for (u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      gk_calibration_unit_result *x = &v->units[s][u];
      x->accepted = gk_svc_r32(r, "calibration_report.units.accepted");
      x->residual = gk_svc_rf32(r, "calibration_report.units.residual");
      gk_svc_rstr(r, x->reason, sizeof x->reason, "calibration_report.units.reason");
    }
  }
}

void gk_svc_write_unit_detail(gk_svc_writer *w, const gk_calibration_unit_detail *v) {
  gk_svc_wenum(w, (uint32_t)v->side, SVC_MAX_SIDE, "unit_detail.side");
  gk_svc_wenum(w, (uint32_t)v->segment, SVC_MAX_SEGMENT, "unit_detail.segment");
  gk_svc_wenum(w, (uint32_t)v->kind, SVC_MAX_CALIBRATION_KIND, "unit_detail.kind");
  gk_svc_wf32(w, v->progress);
  gk_svc_w32(w, v->done);
  gk_svc_w32(w, v->samples);
  gk_svc_wf32(w, v->accel_coverage);
  gk_svc_wf32(w, v->mag_coverage);
  gk_svc_w32(w, v->rest_samples);
  gk_svc_wenum(w, (uint32_t)v->result_kind, SVC_MAX_CALIBRATION_KIND, "unit_detail.result_kind");
  gk_svc_w32(w, v->accepted);
  gk_svc_wf32(w, v->accel_residual);
  gk_svc_wf32(w, v->mag_residual);
  gk_svc_wf32(w, v->result_accel_coverage);
  gk_svc_wf32(w, v->result_mag_coverage);
  gk_svc_wf32s(w, v->gyro_bias_rad_s, 3);
  gk_svc_wf32(w, v->gyro_bias_std_rad_s);
  gk_svc_wstr(w, v->reason, sizeof v->reason, "unit_detail.reason");
}

void gk_svc_read_unit_detail(gk_svc_reader *r, gk_calibration_unit_detail *v) {
  memset(v, 0, sizeof *v);
  v->struct_size = (uint32_t)sizeof *v;
  v->side = (gk_side)gk_svc_renum(r, SVC_MAX_SIDE, "unit_detail.side");
  v->segment = (gk_segment)gk_svc_renum(r, SVC_MAX_SEGMENT, "unit_detail.segment");
  v->kind = (gk_calibration_kind)gk_svc_renum(r, SVC_MAX_CALIBRATION_KIND, "unit_detail.kind");
  v->progress = gk_svc_rf32(r, "unit_detail.progress");
  v->done = gk_svc_r32(r, "unit_detail.done");
  v->samples = gk_svc_r32(r, "unit_detail.samples");
  v->accel_coverage = gk_svc_rf32(r, "unit_detail.accel_coverage");
  v->mag_coverage = gk_svc_rf32(r, "unit_detail.mag_coverage");
  v->rest_samples = gk_svc_r32(r, "unit_detail.rest_samples");
  v->result_kind =
      (gk_calibration_kind)gk_svc_renum(r, SVC_MAX_CALIBRATION_KIND, "unit_detail.result_kind");
  v->accepted = gk_svc_r32(r, "unit_detail.accepted");
  v->accel_residual = gk_svc_rf32(r, "unit_detail.accel_residual");
  v->mag_residual = gk_svc_rf32(r, "unit_detail.mag_residual");
  v->result_accel_coverage = gk_svc_rf32(r, "unit_detail.result_accel_coverage");
  v->result_mag_coverage = gk_svc_rf32(r, "unit_detail.result_mag_coverage");
  gk_svc_rf32s(r, v->gyro_bias_rad_s, 3, "unit_detail.gyro_bias_rad_s");
  v->gyro_bias_std_rad_s = gk_svc_rf32(r, "unit_detail.gyro_bias_std_rad_s");
  gk_svc_rstr(r, v->reason, sizeof v->reason, "unit_detail.reason");
}

void gk_svc_write_calibration_info(gk_svc_writer *w, const gk_calibration_info *v) {
  gk_svc_wenum(w, (uint32_t)v->side, SVC_MAX_SIDE, "calibration_info.side");
  gk_svc_wenum(w, (uint32_t)v->source, SVC_MAX_CALIBRATION_SOURCE, "calibration_info.source");
  gk_svc_w32(w, v->calibrated_units);
  gk_svc_wenum(w, (uint32_t)v->pose_source, SVC_MAX_CALIBRATION_SOURCE,
               "calibration_info.pose_source");
  gk_svc_w32(w, v->has_pose);
  gk_svc_w32(w, v->unsaved);
  gk_svc_wstr(w, v->created_utc, sizeof v->created_utc, "calibration_info.created_utc");
  gk_svc_wstr(w, v->path, sizeof v->path, "calibration_info.path");
  gk_svc_w32(w, v->device_copy);
  gk_svc_wstr(w, v->message, sizeof v->message, "calibration_info.message");
}

void gk_svc_read_calibration_info(gk_svc_reader *r, gk_calibration_info *v) {
  memset(v, 0, sizeof *v);
  v->struct_size = (uint32_t)sizeof *v;
  v->side = (gk_side)gk_svc_renum(r, SVC_MAX_SIDE, "calibration_info.side");
  v->source =
      (gk_calibration_source)gk_svc_renum(r, SVC_MAX_CALIBRATION_SOURCE, "calibration_info.source");
  v->calibrated_units = gk_svc_r32(r, "calibration_info.calibrated_units");
  v->pose_source = (gk_calibration_source)gk_svc_renum(r, SVC_MAX_CALIBRATION_SOURCE,
                                                       "calibration_info.pose_source");
  v->has_pose = gk_svc_r32(r, "calibration_info.has_pose");
  v->unsaved = gk_svc_r32(r, "calibration_info.unsaved");
  gk_svc_rstr(r, v->created_utc, sizeof v->created_utc, "calibration_info.created_utc");
  gk_svc_rstr(r, v->path, sizeof v->path, "calibration_info.path");
  v->device_copy = gk_svc_r32(r, "calibration_info.device_copy");
  gk_svc_rstr(r, v->message, sizeof v->message, "calibration_info.message");
}

void gk_svc_write_measurements(gk_svc_writer *w, const gk_body_measurements *v) {
  gk_svc_wf32(w, v->hand_length_m);
  gk_svc_wf32(w, v->hand_width_m);
  gk_svc_wf32(w, v->forearm_length_m);
  gk_svc_wf32(w, v->upper_arm_length_m);
  gk_svc_wf32(w, v->shoulder_width_m);
}

void gk_svc_read_measurements(gk_svc_reader *r, gk_body_measurements *v) {
  memset(v, 0, sizeof *v);
  v->struct_size = (uint32_t)sizeof *v;
  v->hand_length_m = gk_svc_rf32(r, "measurements.hand_length_m");
  v->hand_width_m = gk_svc_rf32(r, "measurements.hand_width_m");
  v->forearm_length_m = gk_svc_rf32(r, "measurements.forearm_length_m");
  v->upper_arm_length_m = gk_svc_rf32(r, "measurements.upper_arm_length_m");
  v->shoulder_width_m = gk_svc_rf32(r, "measurements.shoulder_width_m");
}

void gk_svc_write_geometry(gk_svc_writer *w, const gk_hand_geometry *v) {
  size_t f;
  for (f = 0; f < GK_FINGER_COUNT; ++f) gk_svc_wf32s(w, v->finger_metacarpal_base_m[f], 3);
  for (f = 0; f < GK_FINGER_COUNT; ++f) gk_svc_wf32s(w, v->finger_mcp_m[f], 3);
  for (f = 0; f < GK_FINGER_COUNT; ++f) gk_svc_wf32s(w, v->finger_phalanx_length_m[f], 3);
  gk_svc_wf32s(w, v->thumb_cmc_m, 3);
  gk_svc_wf32s(w, v->thumb_length_m, 3);
  gk_svc_wf32s(w, v->joint_radius_m, GK_HAND_JOINT_COUNT);
}

void gk_svc_read_geometry(gk_svc_reader *r, gk_hand_geometry *v) {
  size_t f;
  memset(v, 0, sizeof *v);
  v->struct_size = (uint32_t)sizeof *v;
  for (f = 0; f < GK_FINGER_COUNT; ++f)
    gk_svc_rf32s(r, v->finger_metacarpal_base_m[f], 3, "geometry.finger_metacarpal_base_m");
  for (f = 0; f < GK_FINGER_COUNT; ++f)
    gk_svc_rf32s(r, v->finger_mcp_m[f], 3, "geometry.finger_mcp_m");
  for (f = 0; f < GK_FINGER_COUNT; ++f)
    gk_svc_rf32s(r, v->finger_phalanx_length_m[f], 3, "geometry.finger_phalanx_length_m");
  gk_svc_rf32s(r, v->thumb_cmc_m, 3, "geometry.thumb_cmc_m");
  gk_svc_rf32s(r, v->thumb_length_m, 3, "geometry.thumb_length_m");
  gk_svc_rf32s(r, v->joint_radius_m, GK_HAND_JOINT_COUNT, "geometry.joint_radius_m");
}

/* ---- REQUEST arguments and REPLY payloads, by operation ------------------------------------ */

void gk_svc_write_request_args(gk_svc_writer *w, uint32_t op, const gk_svc_request_args *a) {
  switch (op) {
    case GK_SVC_OP_GET_GLOVE_INFO:
    case GK_SVC_OP_GET_STATS:
    case GK_SVC_OP_GET_LINK_STATE:
    case GK_SVC_OP_GET_LATEST_FRAME:
    case GK_SVC_OP_GET_LATEST_POSE:
    case GK_SVC_OP_CALIB_STATUS:
    case GK_SVC_OP_CALIB_INFO:
    case GK_SVC_OP_GET_HAND_GEOMETRY:
      gk_svc_wenum(w, a->side, SVC_MAX_SIDE, "REQUEST.side");
      break;
    case GK_SVC_OP_CALIB_START:
      gk_svc_wenum(w, a->kind, SVC_MAX_CALIBRATION_KIND, "REQUEST.kind");
      gk_svc_w32(w, a->flags);
      break;
    case GK_SVC_OP_CALIB_UNIT_DETAIL:
      gk_svc_wenum(w, a->side, SVC_MAX_SIDE, "REQUEST.side");
      gk_svc_wenum(w, a->segment, SVC_MAX_SEGMENT, "REQUEST.segment");
      break;
    case GK_SVC_OP_CALIB_SAVE:
    case GK_SVC_OP_CALIB_LOAD:
    case GK_SVC_OP_CALIB_RESET:
    case GK_SVC_OP_RECORD_START:
      gk_svc_wstr(w, a->text, sizeof a->text, "REQUEST.text");
      break;
    case GK_SVC_OP_SET_BODY_MEASUREMENTS:
      gk_svc_write_measurements(w, &a->measurements);
      break;
    case GK_SVC_OP_SET_HAND_GEOMETRY:
      gk_svc_wenum(w, a->side, SVC_MAX_SIDE, "REQUEST.side");
      gk_svc_write_geometry(w, &a->geometry);
      break;
    case GK_SVC_OP_SET_ANGLE_CONVENTION:
      gk_svc_wenum(w, a->convention, SVC_MAX_ANGLE_CONVENTION, "REQUEST.convention");
      break;
    case GK_SVC_OP_SET_LIMIT_MODE:
      gk_svc_wenum(w, a->limit_mode, SVC_MAX_LIMIT_MODE, "REQUEST.limit_mode");
      break;
    case GK_SVC_OP_SET_JOINT_LIMIT:
      gk_svc_wenum(w, a->convention, SVC_MAX_ANGLE_CONVENTION, "REQUEST.convention");
      gk_svc_w32(w, a->dof);
      gk_svc_wf32(w, a->lower_rad);
      gk_svc_wf32(w, a->upper_rad);
      break;
    case GK_SVC_OP_GET_JOINT_LIMIT:
      gk_svc_wenum(w, a->convention, SVC_MAX_ANGLE_CONVENTION, "REQUEST.convention");
      gk_svc_w32(w, a->dof);
      break;
    case GK_SVC_OP_RECENTER:
      gk_svc_wi64(w, a->timeout_ns);
      break;
    case GK_SVC_OP_CALIB_FINISH:
    case GK_SVC_OP_CALIB_CANCEL:
    case GK_SVC_OP_CALIB_REPORT:
    case GK_SVC_OP_RECORD_STOP:
    case GK_SVC_OP_GET_BODY_MEASUREMENTS:
    case GK_SVC_OP_GET_ANGLE_CONVENTION:
    case GK_SVC_OP_GET_LIMIT_MODE:
      break; /* no arguments */
    default:
      gk_svc_w_fail(w, GK_SVC_ERR_UNKNOWN_OP, "REQUEST.op");
      break;
  }
}

void gk_svc_read_request_args(gk_svc_reader *r, uint32_t op, gk_svc_request_args *a) {
  memset(a, 0, sizeof *a);
  a->measurements.struct_size = (uint32_t)sizeof a->measurements;
  a->geometry.struct_size = (uint32_t)sizeof a->geometry;
  switch (op) {
    case GK_SVC_OP_GET_GLOVE_INFO:
    case GK_SVC_OP_GET_STATS:
    case GK_SVC_OP_GET_LINK_STATE:
    case GK_SVC_OP_GET_LATEST_FRAME:
    case GK_SVC_OP_GET_LATEST_POSE:
    case GK_SVC_OP_CALIB_STATUS:
    case GK_SVC_OP_CALIB_INFO:
    case GK_SVC_OP_GET_HAND_GEOMETRY:
      a->side = gk_svc_renum(r, SVC_MAX_SIDE, "REQUEST.side");
      break;
    case GK_SVC_OP_CALIB_START:
      a->kind = gk_svc_renum(r, SVC_MAX_CALIBRATION_KIND, "REQUEST.kind");
      a->flags = gk_svc_r32(r, "REQUEST.flags");
      break;
    case GK_SVC_OP_CALIB_UNIT_DETAIL:
      a->side = gk_svc_renum(r, SVC_MAX_SIDE, "REQUEST.side");
      a->segment = gk_svc_renum(r, SVC_MAX_SEGMENT, "REQUEST.segment");
      break;
    case GK_SVC_OP_CALIB_SAVE:
    case GK_SVC_OP_CALIB_LOAD:
    case GK_SVC_OP_CALIB_RESET:
    case GK_SVC_OP_RECORD_START:
      gk_svc_rstr(r, a->text, sizeof a->text, "REQUEST.text");
      break;
    case GK_SVC_OP_SET_BODY_MEASUREMENTS:
      gk_svc_read_measurements(r, &a->measurements);
      break;
    case GK_SVC_OP_SET_HAND_GEOMETRY:
      a->side = gk_svc_renum(r, SVC_MAX_SIDE, "REQUEST.side");
      gk_svc_read_geometry(r, &a->geometry);
      break;
    case GK_SVC_OP_SET_ANGLE_CONVENTION:
      a->convention = gk_svc_renum(r, SVC_MAX_ANGLE_CONVENTION, "REQUEST.convention");
      break;
    case GK_SVC_OP_SET_LIMIT_MODE:
      a->limit_mode = gk_svc_renum(r, SVC_MAX_LIMIT_MODE, "REQUEST.limit_mode");
      break;
    case GK_SVC_OP_SET_JOINT_LIMIT:
      a->convention = gk_svc_renum(r, SVC_MAX_ANGLE_CONVENTION, "REQUEST.convention");
      a->dof = gk_svc_r32(r, "REQUEST.dof");
      a->lower_rad = gk_svc_rf32(r, "REQUEST.lower_rad");
      a->upper_rad = gk_svc_rf32(r, "REQUEST.upper_rad");
      break;
    case GK_SVC_OP_GET_JOINT_LIMIT:
      a->convention = gk_svc_renum(r, SVC_MAX_ANGLE_CONVENTION, "REQUEST.convention");
      a->dof = gk_svc_r32(r, "REQUEST.dof");
      break;
    case GK_SVC_OP_RECENTER:
      a->timeout_ns = gk_svc_ri64(r, "REQUEST.timeout_ns");
      break;
    case GK_SVC_OP_CALIB_FINISH:
    case GK_SVC_OP_CALIB_CANCEL:
    case GK_SVC_OP_CALIB_REPORT:
    case GK_SVC_OP_RECORD_STOP:
    case GK_SVC_OP_GET_BODY_MEASUREMENTS:
    case GK_SVC_OP_GET_ANGLE_CONVENTION:
    case GK_SVC_OP_GET_LIMIT_MODE:
      break;
    default:
      gk_svc_r_fail(r, GK_SVC_ERR_UNKNOWN_OP, "REQUEST.op");
      break;
  }
}

int gk_svc_op_has_payload(uint32_t op) {
  switch (op) {
    case GK_SVC_OP_GET_GLOVE_INFO:
    case GK_SVC_OP_GET_STATS:
    case GK_SVC_OP_GET_LINK_STATE:
    case GK_SVC_OP_GET_LATEST_FRAME:
    case GK_SVC_OP_GET_LATEST_POSE:
    case GK_SVC_OP_CALIB_STATUS:
    case GK_SVC_OP_CALIB_FINISH:
    case GK_SVC_OP_CALIB_REPORT:
    case GK_SVC_OP_CALIB_UNIT_DETAIL:
    case GK_SVC_OP_CALIB_INFO:
    case GK_SVC_OP_GET_BODY_MEASUREMENTS:
    case GK_SVC_OP_GET_HAND_GEOMETRY:
    case GK_SVC_OP_GET_ANGLE_CONVENTION:
    case GK_SVC_OP_GET_LIMIT_MODE:
    case GK_SVC_OP_GET_JOINT_LIMIT:
    case GK_SVC_OP_RECENTER:
      return 1;
    default:
      return 0;
  }
}

void gk_svc_write_reply_payload(gk_svc_writer *w, uint32_t op, const gk_svc_reply *v) {
  switch (op) {
    case GK_SVC_OP_GET_GLOVE_INFO:
      gk_svc_write_glove_info(w, &v->payload.glove_info);
      break;
    case GK_SVC_OP_GET_STATS:
      gk_svc_write_stats(w, &v->payload.stats);
      break;
    case GK_SVC_OP_GET_LINK_STATE:
      gk_svc_wenum(w, v->payload.value, SVC_MAX_LINK_STATE, "REPLY.link_state");
      break;
    case GK_SVC_OP_GET_LATEST_FRAME:
      gk_svc_write_frame(w, &v->payload.frame);
      break;
    case GK_SVC_OP_GET_LATEST_POSE:
      gk_svc_write_pose(w, &v->payload.pose);
      break;
    case GK_SVC_OP_CALIB_STATUS:
      gk_svc_write_calibration_status(w, &v->payload.calibration_status);
      break;
    case GK_SVC_OP_CALIB_FINISH:
    case GK_SVC_OP_CALIB_REPORT:
      gk_svc_write_calibration_report(w, &v->payload.calibration_report);
      break;
    case GK_SVC_OP_CALIB_UNIT_DETAIL:
      gk_svc_write_unit_detail(w, &v->payload.unit_detail);
      break;
    case GK_SVC_OP_CALIB_INFO:
      gk_svc_write_calibration_info(w, &v->payload.calibration_info);
      break;
    case GK_SVC_OP_GET_BODY_MEASUREMENTS:
      gk_svc_write_measurements(w, &v->payload.measurements);
      break;
    case GK_SVC_OP_GET_HAND_GEOMETRY:
      gk_svc_write_geometry(w, &v->payload.geometry);
      break;
    case GK_SVC_OP_GET_ANGLE_CONVENTION:
      gk_svc_wenum(w, v->payload.value, SVC_MAX_ANGLE_CONVENTION, "REPLY.convention");
      break;
    case GK_SVC_OP_GET_LIMIT_MODE:
      gk_svc_wenum(w, v->payload.value, SVC_MAX_LIMIT_MODE, "REPLY.limit_mode");
      break;
    case GK_SVC_OP_GET_JOINT_LIMIT:
      gk_svc_wf32(w, v->payload.limit.lower_rad);
      gk_svc_wf32(w, v->payload.limit.upper_rad);
      break;
    case GK_SVC_OP_RECENTER:
      gk_svc_wf32(w, v->payload.heading_change_rad);
      break;
    default:
      gk_svc_w_fail(w, GK_SVC_ERR_FIELD, "REPLY.has_payload"); /* the operation has none */
      break;
  }
}

void gk_svc_read_reply_payload(gk_svc_reader *r, uint32_t op, gk_svc_reply *v) {
  switch (op) {
    case GK_SVC_OP_GET_GLOVE_INFO:
      gk_svc_read_glove_info(r, &v->payload.glove_info);
      break;
    case GK_SVC_OP_GET_STATS:
      gk_svc_read_stats(r, &v->payload.stats);
      break;
    case GK_SVC_OP_GET_LINK_STATE:
      v->payload.value = gk_svc_renum(r, SVC_MAX_LINK_STATE, "REPLY.link_state");
      break;
    case GK_SVC_OP_GET_LATEST_FRAME:
      gk_svc_read_frame(r, &v->payload.frame);
      break;
    case GK_SVC_OP_GET_LATEST_POSE:
      gk_svc_read_pose(r, &v->payload.pose);
      break;
    case GK_SVC_OP_CALIB_STATUS:
      gk_svc_read_calibration_status(r, &v->payload.calibration_status);
      break;
    case GK_SVC_OP_CALIB_FINISH:
    case GK_SVC_OP_CALIB_REPORT:
      gk_svc_read_calibration_report(r, &v->payload.calibration_report);
      break;
    case GK_SVC_OP_CALIB_UNIT_DETAIL:
      gk_svc_read_unit_detail(r, &v->payload.unit_detail);
      break;
    case GK_SVC_OP_CALIB_INFO:
      gk_svc_read_calibration_info(r, &v->payload.calibration_info);
      break;
    case GK_SVC_OP_GET_BODY_MEASUREMENTS:
      gk_svc_read_measurements(r, &v->payload.measurements);
      break;
    case GK_SVC_OP_GET_HAND_GEOMETRY:
      gk_svc_read_geometry(r, &v->payload.geometry);
      break;
    case GK_SVC_OP_GET_ANGLE_CONVENTION:
      v->payload.value = gk_svc_renum(r, SVC_MAX_ANGLE_CONVENTION, "REPLY.convention");
      break;
    case GK_SVC_OP_GET_LIMIT_MODE:
      v->payload.value = gk_svc_renum(r, SVC_MAX_LIMIT_MODE, "REPLY.limit_mode");
      break;
    case GK_SVC_OP_GET_JOINT_LIMIT:
      v->payload.limit.lower_rad = gk_svc_rf32(r, "REPLY.lower_rad");
      v->payload.limit.upper_rad = gk_svc_rf32(r, "REPLY.upper_rad");
      break;
    case GK_SVC_OP_RECENTER:
      v->payload.heading_change_rad = gk_svc_rf32(r, "REPLY.heading_change_rad");
      break;
    default:
      gk_svc_r_fail(r, GK_SVC_ERR_FIELD, "REPLY.has_payload");
      break;
  }
}
