// SPDX-License-Identifier: Apache-2.0
// The engine's types as the public structs and back (convert.hpp).
#include "capi/convert.hpp"

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <string_view>

#include "util/c_text.hpp"
#include "util/version.hpp"

namespace gk::capi {
namespace {

void vector_to_c(const Eigen::Vector3d &v, float (&out)[3]) {
  for (int a = 0; a < 3; ++a) out[a] = static_cast<float>(v[a]);
}

// (w, x, y, z): the public order of every quaternion (glovekit.h).
void quaternion_to_c(const Eigen::Quaterniond &q, float (&out)[4]) {
  out[0] = static_cast<float>(q.w());
  out[1] = static_cast<float>(q.x());
  out[2] = static_cast<float>(q.y());
  out[3] = static_cast<float>(q.z());
}

// Cut to the array (util::copy_text), and the bytes after the NUL zeroed: every byte of the C
// struct's text is written, none of an earlier call survives.
template <std::size_t N>
void text_to_c(std::string_view text, char (&out)[N]) {
  std::memset(out, 0, N);
  util::copy_text(out, text);
}

}  // namespace

void frame_to_c(const device::Frame &in, gk_frame &out) {
  out.struct_size = sizeof(gk_frame);
  out.side = in.side;
  out.index = in.index;
  out.sequence = in.sequence;
  out.unit_count = in.unit_count;
  out.device_time_us = in.device_time_us;
  out.t_ns = in.t_ns;
  out.received_ns = in.received_ns;
  for (std::size_t s = 0; s < GK_UNITS_PER_SIDE; ++s) {
    const device::FrameUnit &u = in.units[s];
    gk_unit_sample &o = out.units[s];
    vector_to_c(u.accel_m_s2, o.accel_m_s2);
    vector_to_c(u.gyro_rad_s, o.gyro_rad_s);
    vector_to_c(u.mag_uT, o.mag_uT);
    o.flags = u.flags;
    quaternion_to_c(u.q_world_from_imu, o.q_world_from_imu);
  }
}

void pose_to_c(const device::HandPose &in, gk_hand_pose &out) {
  out.struct_size = sizeof(gk_hand_pose);
  out.side = in.side;
  out.index = in.index;
  out.t_ns = in.t_ns;
  out.device_time_us = in.device_time_us;
  out.flags = in.flags;
  out.measured_units = in.measured_units;
  out.dof_valid = in.dof_valid;
  out.dof_at_limit = in.dof_at_limit;
  out.dof_beyond_limit = in.dof_beyond_limit;
  for (std::size_t d = 0; d < GK_DOF_COUNT; ++d) {
    out.joint_angles_rad[d] = static_cast<float>(in.joint_angles_rad[d]);
  }
  for (std::size_t j = 0; j < GK_JOINT_COUNT; ++j) {
    const device::JointPose &p = in.joints[j];
    gk_joint_pose &o = out.joints[j];
    vector_to_c(p.p_body_joint_m, o.position_m);
    quaternion_to_c(p.q_body_from_joint, o.orientation);
    o.radius_m = static_cast<float>(p.radius_m);
    o.valid = p.valid ? 1u : 0u;
  }
}

device::HandPose pose_from_c(const gk_hand_pose &in) {
  device::HandPose out;
  out.side = in.side;
  out.index = in.index;
  out.t_ns = in.t_ns;
  out.device_time_us = in.device_time_us;
  out.flags = in.flags;
  out.measured_units = in.measured_units;
  out.dof_valid = in.dof_valid;
  out.dof_at_limit = in.dof_at_limit;
  out.dof_beyond_limit = in.dof_beyond_limit;
  for (std::size_t d = 0; d < GK_DOF_COUNT; ++d) out.joint_angles_rad[d] = in.joint_angles_rad[d];
  for (std::size_t j = 0; j < GK_JOINT_COUNT; ++j) {
    const gk_joint_pose &p = in.joints[j];
    device::JointPose &o = out.joints[j];
    o.p_body_joint_m = Eigen::Vector3d(p.position_m[0], p.position_m[1], p.position_m[2]);
    const float *q = p.orientation;
    o.q_body_from_joint = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);  // (w, x, y, z)
    o.radius_m = p.radius_m;
    o.valid = p.valid != 0;
  }
  return out;
}

device::FrameUnit unit_from_c(const gk_unit_sample &in) {
  device::FrameUnit out;
  for (int a = 0; a < 3; ++a) {
    out.accel_m_s2[a] = in.accel_m_s2[a];
    out.gyro_rad_s[a] = in.gyro_rad_s[a];
    out.mag_uT[a] = in.mag_uT[a];
  }
  out.flags = in.flags;
  const float *q = in.q_world_from_imu;
  out.q_world_from_imu = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  return out;
}

void glove_info_to_c(const device::GloveInfo &in, gk_glove_info &out) {
  out.struct_size = sizeof(gk_glove_info);
  out.side = in.side;
  std::memset(out.serial, 0, sizeof out.serial);
  std::memcpy(out.serial, in.serial.data(), std::min(in.serial.size(), sizeof out.serial - 1));
  out.firmware_version =
      util::pack_saturated({in.firmware_major, in.firmware_minor, in.firmware_patch});
  out.hardware_id = in.hardware_id;
  out.protocol_version = GK_MAKE_VERSION(in.protocol_major, in.protocol_minor, 0);
  out.unit_count = in.unit_count;
  out.rate_hz = static_cast<float>(in.rate_hz);
  out.gyro_range_rad_s = static_cast<float>(in.gyro_range_rad_s);
  out.accel_range_m_s2 = static_cast<float>(in.accel_range_m_s2);
}

void stats_to_c(const device::LinkStats &in, gk_stats &out) {
  out.struct_size = sizeof(gk_stats);
  out.side = in.side;
  out.frames = in.frames;
  out.bytes = in.bytes;
  out.crc_errors = in.crc_errors;
  out.framing_errors = in.framing_errors;
  out.bytes_skipped = in.bytes_skipped;
  out.gaps = in.gaps;
  out.frames_lost = in.frames_lost;
  out.disconnects = in.disconnects;
  out.rate_hz = in.rate_hz;
  for (std::size_t s = 0; s < GK_UNITS_PER_SIDE; ++s) out.unit_flags[s] = in.unit_flags[s];
}

device::CalibrationKind kind_from_c(gk_calibration_kind in) {
  return static_cast<device::CalibrationKind>(static_cast<std::uint32_t>(in));
}

gk_calibration_kind kind_to_c(device::CalibrationKind in) {
  return static_cast<gk_calibration_kind>(static_cast<std::uint32_t>(in));
}

gk_calibration_source source_to_c(device::CalibrationSource in) {
  return static_cast<gk_calibration_source>(static_cast<std::uint32_t>(in));
}

device::CalibrationOptions options_from_c(std::uint32_t flags) {
  device::CalibrationOptions out;
  out.auto_finish = (flags & GK_CALIBRATION_FLAG_AUTO_FINISH) != 0;
  out.factory = (flags & GK_CALIBRATION_FLAG_FACTORY) != 0;
  return out;
}

void calibration_status_to_c(const device::CalibrationStatus &in, gk_calibration_status &out) {
  out.struct_size = sizeof(gk_calibration_status);
  out.kind = kind_to_c(in.kind);
  out.side = in.side;
  out.step = in.step;
  out.progress = static_cast<float>(in.fraction);
  out.still_s = static_cast<float>(in.still_s);
  out.done = in.done ? 1u : 0u;
  out.frames = in.frames;
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    out.units[u].progress = static_cast<float>(in.units[u].fraction);
    out.units[u].done = in.units[u].done ? 1u : 0u;
  }
  text_to_c(in.reason, out.reason);
}

void calibration_report_to_c(const device::CalibrationReport &in, gk_calibration_report &out) {
  out.struct_size = sizeof(gk_calibration_report);
  out.kind = kind_to_c(in.kind);
  out.ok = in.ok ? 1u : 0u;
  out.heading_rad = static_cast<float>(in.heading_rad);
  text_to_c(in.message, out.message);
  for (std::size_t s = 0; s < 2; ++s) {
    out.side_present[s] = in.side_present[s] ? 1u : 0u;
    for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      const device::UnitResult &r = in.units[s][u];
      gk_calibration_unit_result &o = out.units[s][u];
      o.accepted = r.accepted ? 1u : 0u;
      o.residual = static_cast<float>(r.residual);
      text_to_c(r.reason, o.reason);
    }
  }
}

void unit_detail_to_c(const device::UnitCalibrationDetail &in, gk_calibration_unit_detail &out) {
  out.struct_size = sizeof(gk_calibration_unit_detail);
  out.side = in.side;
  out.segment = static_cast<gk_segment>(in.segment);
  out.kind = kind_to_c(in.kind);
  out.progress = static_cast<float>(in.fraction);
  out.done = in.done ? 1u : 0u;
  out.samples = in.samples;
  out.accel_coverage = static_cast<float>(in.accel_coverage);
  out.mag_coverage = static_cast<float>(in.mag_coverage);
  out.rest_samples = in.rest_samples;
  out.result_kind = kind_to_c(in.result_kind);
  out.accepted = in.accepted ? 1u : 0u;
  out.accel_residual = static_cast<float>(in.accel_residual);
  out.mag_residual = static_cast<float>(in.mag_residual);
  out.result_accel_coverage = static_cast<float>(in.result_accel_coverage);
  out.result_mag_coverage = static_cast<float>(in.result_mag_coverage);
  vector_to_c(in.gyro_bias_rad_s, out.gyro_bias_rad_s);
  out.gyro_bias_std_rad_s = static_cast<float>(in.gyro_bias_std_rad_s);
  text_to_c(in.reason, out.reason);
}

void calibration_info_to_c(const device::CalibrationInfo &in, gk_calibration_info &out) {
  out.struct_size = sizeof(gk_calibration_info);
  out.side = in.side;
  out.source = source_to_c(in.source);
  out.calibrated_units = in.calibrated_units;
  out.pose_source = source_to_c(in.pose_source);
  out.has_pose = in.has_pose ? 1u : 0u;
  out.unsaved = in.unsaved ? 1u : 0u;
  text_to_c(in.created_utc, out.created_utc);
  text_to_c(in.path, out.path);
  out.device_copy = in.device_copy ? 1u : 0u;
  text_to_c(in.message, out.message);
}

void device_info_to_c(const device::FoundDevice &in, gk_device_info &out) {
  out.struct_size = sizeof(gk_device_info);
  text_to_c(in.uri, out.uri);
  text_to_c(in.name, out.name);
  text_to_c(in.serial, out.serial);
}

}  // namespace gk::capi
