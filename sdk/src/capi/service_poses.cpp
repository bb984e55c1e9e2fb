// SPDX-License-Identifier: Apache-2.0
#include "capi/service_poses.hpp"

#include "capi/convert.hpp"

namespace gk::capi {

void ServicePoses::sink(void *context, const gk_hand_pose &pose, const gk_svc_pose_motion *motion) {
  static_cast<ServicePoses *>(context)->push(pose, motion);
}

void ServicePoses::push(const gk_hand_pose &pose, const gk_svc_pose_motion *motion) {
  if (pose.side != GK_SIDE_LEFT && pose.side != GK_SIDE_RIGHT) return;
  if (motion == nullptr) {
    // Without the engine's rates a history would predict from finite differences only, and it
    // could not tell where the service's calibration changed: refused (pose_at.cpp) rather than
    // approximated.
    older_service_.store(true, std::memory_order_relaxed);
    return;
  }
  const std::size_t i = pose.side == GK_SIDE_RIGHT ? 1 : 0;
  device::PoseHistory &history = history_[i];
  device::JointRates &rates = rates_[i];
  const bool have_rates = (motion->flags & GK_SVC_MOTION_RATES) != 0;
  for (std::size_t j = 0; j < device::JointRates{}.measured.size(); ++j) {
    // A known rate is the service history's own rate of the joint (its gyroscope's, or its
    // finite difference there): taken as measured, so the entry gets exactly that rate.
    rates.measured[j] = have_rates && ((motion->rates_known >> j) & 1u) != 0;
    const float *w = motion->omega_body_rad_s[j];
    rates.omega_body_rad_s[j] =
        rates.measured[j] ? Eigen::Vector3d(w[0], w[1], w[2]) : Eigen::Vector3d::Zero();
  }
  if ((motion->flags & GK_SVC_MOTION_RESTART) != 0) history.clear();
  history.push(pose_from_c(pose), rates);
}

void ServicePoses::clear() {
  for (device::PoseHistory &history : history_) history.clear();
}

}  // namespace gk::capi
