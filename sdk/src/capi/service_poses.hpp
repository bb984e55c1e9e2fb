// SPDX-License-Identifier: Apache-2.0
// A service:// device's pose history (gk_device_get_pose_at, docs/pose.md): the client hands each
// received pose with the service engine's joint rates of it (the POSE's minor-2 motion,
// docs/service-protocol.md) to push(), which keeps it in the same device::PoseHistory the
// in-process engine keeps, so interpolation, prediction, velocities and flags are one code.
//
// Threads: push() on the client's reader or ring thread (Client::set_pose_sink), clear() on
// gk_device_start(), history() on any API thread; PoseHistory has its own mutex. push() does
// not allocate.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <atomic>

#include "device/pose_history.hpp"
#include "protocol/gk_service_proto.h"

namespace gk::capi {

class ServicePoses {
 public:
  /// Client::PoseSink: @p context is the ServicePoses.
  static void sink(void *context, const gk_hand_pose &pose, const gk_svc_pose_motion *motion);

  /// Keeps @p pose with @p motion's joint rates (those not known get PoseHistory's finite
  /// differences); a RESTART forgets the poses before it, as the service's history did. A pose
  /// without motion (an older service) is not kept: older_service() says so from then on.
  void push(const gk_hand_pose &pose, const gk_svc_pose_motion *motion);
  /// Forgets both sides' poses (gk_device_start: this client's index starts again).
  void clear();
  /// True once a pose came without the motion: the service is older than protocol 1.2.
  bool older_service() const { return older_service_.load(std::memory_order_relaxed); }
  const device::PoseHistory &history(gk_side side) const {
    return history_[side == GK_SIDE_RIGHT ? 1 : 0];
  }

 private:
  std::array<device::PoseHistory, 2> history_;
  std::array<device::JointRates, 2> rates_{};  // each side's scratch, on its pushing thread
  std::atomic<bool> older_service_{false};
};

}  // namespace gk::capi
