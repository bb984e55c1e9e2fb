// SPDX-License-Identifier: Apache-2.0
// The motion glovekitd sends with each POSE (protocol 1.2, gk_svc_pose_motion): the joint rates
// the service's engine keeps with the pose in its pose history, and whether that history started
// afresh with it (docs/service-protocol.md "POSE"), read back through the public C API
// (gk_device_get_pose_at) from inside the pose callback, where the pose is the history's newest.
//
// Threads: read() and forget() for a side on that side's stream thread only (the pose callback);
// the two sides' states are apart. Nothing is allocated.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <cstdint>

#include "protocol/gk_service_proto.h"

namespace gk::service {

class PoseMotionReader {
 public:
  /// @p device: the open device whose pose callback calls read(); it outlives the reader.
  explicit PoseMotionReader(const gk_device *device) : device_(device) {}

  /// The motion of @p pose, which the pose callback is handing out now. One history lookup per
  /// pose, at its own time, while its valid joints have valid velocities (a stream of valid
  /// frames); more only where that cannot tell which rates are known (1 ns ahead) or whether the
  /// history continued from the previous pose (its time): the first pose after a gap or a
  /// restart, an invalid shoulder.
  void read(const gk_hand_pose &pose, gk_svc_pose_motion &motion);
  /// The next pose of @p side says RESTART (no client saw the poses in between).
  void forget(gk_side side) { sides_[index(side)].have_previous = false; }

 private:
  struct Side {
    bool have_previous = false;
    std::int64_t previous_t_ns = 0;  ///< the sample time of the previous pose read
  };
  static std::size_t index(gk_side side) { return side == GK_SIDE_RIGHT ? 1 : 0; }

  const gk_device *device_;
  std::array<Side, 2> sides_{};
};

}  // namespace gk::service
