// SPDX-License-Identifier: Apache-2.0
#include "service/pose_motion.hpp"

namespace gk::service {

void PoseMotionReader::read(const gk_hand_pose &pose, gk_svc_pose_motion &motion) {
  Side &s = sides_[index(pose.side)];
  motion = gk_svc_pose_motion{};
  const bool follows = s.have_previous && pose.t_ns > s.previous_t_ns;
  const std::int64_t previous_t_ns = s.previous_t_ns;
  s.have_previous = true;
  s.previous_t_ns = pose.t_ns;

  // The pose's own entry of the engine's history, which holds it since before the callback
  // (docs/pose.md): its joint velocities carry the rates the history predicts with. A joint
  // velocity is valid only with a known rate (and its chain's linear velocity), so where every
  // valid joint has a valid velocity, the known rates are exactly the valid joints'.
  gk_hand_pose at = GK_HAND_POSE_INIT;
  gk_hand_velocity velocity = GK_HAND_VELOCITY_INIT;
  if (gk_device_get_pose_at(device_, pose.side, pose.t_ns, &at, &velocity) != GK_OK) {
    // The history was emptied after this pose entered it (a pose calibration changed
    // meanwhile): no rates, and neither this pose nor the next continues the one before.
    motion.flags = GK_SVC_MOTION_RESTART;
    s.have_previous = false;
    return;
  }
  bool any_velocity = false;
  bool rates_unclear = false;  // a valid joint without a velocity: its rate may still be known
  for (uint32_t j = 0; j < GK_JOINT_COUNT; ++j) {
    const bool moving = velocity.joints[j].valid != 0;
    any_velocity = any_velocity || moving;
    if (at.joints[j].valid == 0) continue;
    if (moving) {
      motion.rates_known |= 1u << j;
    } else {
      rates_unclear = true;
    }
  }
  if (rates_unclear) {
    // Then the pose 1 ns ahead says it: predicted at each joint's rate, a joint stays valid only
    // where the rate is known.
    gk_hand_pose ahead = GK_HAND_POSE_INIT;
    if (gk_device_get_pose_at(device_, pose.side, pose.t_ns + 1, &ahead, nullptr) != GK_OK) {
      motion = gk_svc_pose_motion{};
      motion.flags = GK_SVC_MOTION_RESTART;  // emptied meanwhile, as above
      s.have_previous = false;
      return;
    }
    motion.rates_known = 0;
    for (uint32_t j = 0; j < GK_JOINT_COUNT; ++j) {
      if (ahead.joints[j].valid != 0) motion.rates_known |= 1u << j;
    }
  }
  motion.flags = GK_SVC_MOTION_RATES;
  for (uint32_t j = 0; j < GK_JOINT_COUNT; ++j) {
    if (((motion.rates_known >> j) & 1u) == 0) continue;
    for (int a = 0; a < 3; ++a) motion.omega_body_rad_s[j][a] = velocity.joints[j].angular_rad_s[a];
  }

  // Whether the history started afresh since the previous pose (a new pose calibration, a
  // re-centre): a valid joint velocity says it did not. Every linear velocity descends from the
  // root's, the shoulder's change since the history's previous frame (within
  // GK_POSE_INTERPOLATION_GAP_NS), and that frame is the previous pose: only this stream thread
  // adds to the history, and each pose it adds comes to this callback. Without one (the first
  // pose after a gap or a restart, an invalid shoulder) the previous pose's own time is asked.
  if (!follows) {
    motion.flags |= GK_SVC_MOTION_RESTART;
  } else if (!any_velocity &&
             gk_device_get_pose_at(device_, pose.side, previous_t_ns, &at, nullptr) != GK_OK) {
    motion.flags |= GK_SVC_MOTION_RESTART;
  }
}

}  // namespace gk::service
