// SPDX-License-Identifier: Apache-2.0
// The engine's frame and pose as the public structs (convert.hpp).
#include "capi/convert.hpp"

#include <cstddef>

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

}  // namespace gk::capi
