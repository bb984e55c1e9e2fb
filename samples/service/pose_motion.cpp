// SPDX-License-Identifier: Apache-2.0
#include "service/pose_motion.hpp"

namespace gk::service {

void PoseMotionReader::read(const gk_hand_pose &pose, gk_svc_pose_motion &motion) {
  // Read back through the public API from the engine's pose history, which holds this pose
  // since before the callback (docs/pose.md): the exact lookup gives each joint's rate, a lookup
  // 1 ns ahead says which rates are known (a predicted joint is valid only with one), and the
  // previous pose's time still being there says the history did not start afresh in between.
  Side &s = sides_[index(pose.side)];
  motion = gk_svc_pose_motion{};
  const bool continues = s.have_previous && pose.t_ns > s.previous_t_ns;
  gk_hand_pose at = GK_HAND_POSE_INIT;
  if (!continues ||
      gk_device_get_pose_at(device_, pose.side, s.previous_t_ns, &at, nullptr) != GK_OK) {
    motion.flags |= GK_SVC_MOTION_RESTART;
  }
  s.have_previous = true;
  s.previous_t_ns = pose.t_ns;
  gk_hand_velocity velocity = GK_HAND_VELOCITY_INIT;
  if (gk_device_get_pose_at(device_, pose.side, pose.t_ns, &at, &velocity) != GK_OK ||
      gk_device_get_pose_at(device_, pose.side, pose.t_ns + 1, &at, nullptr) != GK_OK) {
    return;  // the calibration changed meanwhile: no rates; the next pose says RESTART
  }
  motion.flags |= GK_SVC_MOTION_RATES;
  for (uint32_t j = 0; j < GK_JOINT_COUNT; ++j) {
    if (at.joints[j].valid == 0) continue;
    motion.rates_known |= 1u << j;
    for (int a = 0; a < 3; ++a) motion.omega_body_rad_s[j][a] = velocity.joints[j].angular_rad_s[a];
  }
}

}  // namespace gk::service
