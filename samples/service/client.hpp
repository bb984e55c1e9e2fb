// SPDX-License-Identifier: Apache-2.0
// One connection of glovekitd (server.hpp). The loop thread owns the decoder; everything the
// callback and request threads touch is under `mu`.
#pragma once

#include <glovekit/glovekit.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

#include "protocol/gk_service_proto.h"
#include "service/out_queue.hpp"

namespace gk::service {

struct Client {
  // Set once when accepted (loop thread), read-only afterwards.
  uint32_t id = 0;
  bool tcp = false;
  std::string peer;  ///< "uid 1000" or "127.0.0.1:5555", for the log
  int64_t connected_ns = 0;
  int epoll_fd = -1;

  // Loop thread only.
  std::unique_ptr<gk_svc_decoder> decoder;
  std::unique_ptr<gk_svc_message> message;  ///< decoded message (large: not on the stack)
  bool admitted = false;                    ///< HELLO accepted

  std::mutex mu;
  int fd = -1;
  std::unique_ptr<OutQueue> queue;
  bool active = false;   ///< receives streams and events
  bool closing = false;  ///< refused or saying BYE: sends what is queued, then closes
  bool broken = false;   ///< the socket failed or the client was cut off
  bool watching_out = false;
  bool ring = false;  ///< reads FRAME/POSE from the shared ring, not from its socket
  /// Its waiter page (minor 3), mapped read-write, registered with the ring's writer while set.
  void *ring_waiters = nullptr;
  std::string name;  ///< the HELLO's client name
  /// The negotiated minor: the HELLO's, at most ours. LINK_STATE and EVENT are written in it, and
  /// a ring reader below 2 makes the ring wake every reader (docs/service-protocol.md "Waking").
  uint8_t minor = 0;
  uint32_t wants = 0;
  uint32_t sides = 0;
  uint64_t pending_drops[2][2] = {{0, 0}, {0, 0}};  ///< [side][gk_svc_stream] since last GAP
  uint64_t dropped_total = 0;

  bool wants_frames(gk_side side) const {
    return (wants & GK_SVC_WANT_FRAMES) != 0 && (sides & GK_SVC_SIDE_BIT(side)) != 0;
  }
  bool wants_poses(gk_side side) const {
    return (wants & GK_SVC_WANT_POSES) != 0 && (sides & GK_SVC_SIDE_BIT(side)) != 0;
  }
};

/// A REQUEST waiting for the request thread.
struct Job {
  std::weak_ptr<Client> client;
  uint32_t client_id = 0;
  gk_svc_request request{};
};

}  // namespace gk::service
