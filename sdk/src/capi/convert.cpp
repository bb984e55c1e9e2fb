// SPDX-License-Identifier: Apache-2.0
// The engine's frame and pose as the public structs (convert.hpp).
#include "capi/convert.hpp"

#include <algorithm>
#include <cstddef>
#include <cstring>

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

}  // namespace gk::capi
