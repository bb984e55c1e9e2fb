// SPDX-License-Identifier: Apache-2.0
// Exact (bit for bit, as doubles compare) equality of the engine's frames and poses
// (device/engine_types.hpp), for the tests that compare two paths through the engine.
#pragma once

#include <cstddef>

#include "device/engine_types.hpp"

namespace gk::device::test {

inline bool same_unit(const FrameUnit &a, const FrameUnit &b) {
  return a.accel_m_s2 == b.accel_m_s2 && a.gyro_rad_s == b.gyro_rad_s && a.mag_uT == b.mag_uT &&
         a.flags == b.flags && a.q_world_from_imu.coeffs() == b.q_world_from_imu.coeffs();
}

inline bool same_frame(const Frame &a, const Frame &b) {
  if (a.side != b.side || a.index != b.index || a.sequence != b.sequence ||
      a.unit_count != b.unit_count || a.device_time_us != b.device_time_us || a.t_ns != b.t_ns ||
      a.received_ns != b.received_ns) {
    return false;
  }
  for (std::size_t s = 0; s < a.units.size(); ++s) {
    if (!same_unit(a.units[s], b.units[s])) return false;
  }
  return true;
}

inline bool same_pose(const HandPose &a, const HandPose &b) {
  if (a.side != b.side || a.index != b.index || a.t_ns != b.t_ns ||
      a.device_time_us != b.device_time_us || a.flags != b.flags ||
      a.measured_units != b.measured_units || a.dof_valid != b.dof_valid ||
      a.dof_at_limit != b.dof_at_limit || a.dof_beyond_limit != b.dof_beyond_limit ||
      a.joint_angles_rad != b.joint_angles_rad) {
    return false;
  }
  for (std::size_t j = 0; j < a.joints.size(); ++j) {
    const JointPose &p = a.joints[j];
    const JointPose &q = b.joints[j];
    if (p.p_body_joint_m != q.p_body_joint_m ||
        p.q_body_from_joint.coeffs() != q.q_body_from_joint.coeffs() || p.radius_m != q.radius_m ||
        p.valid != q.valid) {
      return false;
    }
  }
  return true;
}

}  // namespace gk::device::test
