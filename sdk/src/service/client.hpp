// SPDX-License-Identifier: Apache-2.0
// The client of glovekitd behind a service:// gk_device: one connection, a reader thread that keeps
// each side's latest frame and pose, callbacks, requests with ids and timeouts, and reconnection
// after a service restart. It speaks the service protocol (protocol/gk_service_proto.h) and hands
// out the public structs; it knows nothing of the engine (sdk/src/device).
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "protocol/gk_service_proto.h"
#include "protocol/gk_service_proto_ring.h"
#include "service/service_uri.hpp"
#include "service/socket.hpp"
#include "util/service_token.hpp"

namespace gk::service {

namespace wire {
class Reader;
}

/// The answer to one request: the service's result, its message and the operation's payload.
struct Reply {
  gk_result result = GK_OK;
  std::string message;
  bool has_payload = false;
  std::shared_ptr<const gk_svc_reply> body;  ///< The decoded REPLY (payload: its operation's).
};

/// An event another client caused (a calibration started, a recording stopped, ...).
struct Event {
  std::uint32_t kind = 0;
  std::uint32_t client_id = 0;
  gk_result result = GK_OK;
  std::string text;
};

class Client {
 public:
  /// Connects to the service that @p uri names and reads its welcome. Throws util::Error:
  /// NOT_FOUND (no service there; the message says how to start one), BAD_STATE (the service is
  /// full or busy), PERMISSION_DENIED-type refusals (token), VERSION_MISMATCH, TIMEOUT, IO.
  static std::unique_ptr<Client> open(std::string_view uri);
  ~Client();
  Client(const Client &) = delete;
  Client &operator=(const Client &) = delete;

  /// The handle passed to the callbacks.
  void set_handle(gk_device *handle) { handle_ = handle; }
  const ServiceUri &uri() const { return uri_; }
  std::uint32_t client_id() const { return client_id_.load(); }

  /// Frames and poses reach the latest values, the waiters and the callbacks between start() and
  /// stop(); each side's gk_frame::index counts from 1 at start() (the service's own index minus
  /// a constant, so frames stay comparable between clients).
  void start();
  void stop();

  bool has_side(gk_side side) const;
  void glove_info(gk_side side, gk_glove_info &out) const;
  gk_link_state link_state(gk_side side) const;
  bool latest_frame(gk_side side, gk_frame &out) const;
  gk_result wait_frame(gk_side side, std::uint64_t after_index, std::int64_t timeout_ns,
                       gk_frame &out) const;
  bool latest_pose(gk_side side, gk_hand_pose &out) const;
  gk_result wait_pose(gk_side side, std::uint64_t after_index, std::int64_t timeout_ns,
                      gk_hand_pose &out) const;
  /// The glove's statistics: the service's link figures (asked for; the last ones while the
  /// service is away), with `frames` what reached this client since start() and `gaps` /
  /// `frames_lost` adding what the service dropped for it (GAP: it read too slowly).
  void stats(gk_side side, gk_stats &out);

  void set_frame_callback(gk_frame_callback callback, void *payload);
  void set_pose_callback(gk_pose_callback callback, void *payload);
  /// Receives every pose that reaches the pose callback, just before it (so that a pose
  /// callback finds its pose in the sink's history), with the service engine's joint rates of
  /// it: @p motion is null when the service's POSE had none (a service of minor 1 or older).
  /// capi keeps the poses for gk_device_get_pose_at() (docs/pose.md); set once after open().
  using PoseSink = void (*)(void *context, const gk_hand_pose &pose,
                            const gk_svc_pose_motion *motion);
  void set_pose_sink(PoseSink sink, void *context);
  void set_link_callback(gk_link_callback callback, void *payload);

  /// Sends REQUEST @p operation (a gk_svc_op) with @p args and waits for its REPLY. Throws
  /// util::Error (TIMEOUT: no reply within the URI's timeout; DISCONNECTED: the service went away).
  /// @p extra_timeout_ns: added to the wait (an operation that itself waits, RECENTER).
  Reply call(std::uint16_t operation, const gk_svc_request_args &args,
             std::int64_t extra_timeout_ns = 0);

  /// The events received so far from other clients, oldest first (the last 64).
  std::vector<Event> events() const;

  /// Called by the message glue (client_wire.cpp) for each decoded message.
  struct Welcome {
    std::uint32_t client_id = 0;
    std::array<bool, 2> present{};
    std::array<gk_glove_info, 2> info{};
    std::array<gk_link_state, 2> state{};
    std::uint32_t caps = 0;                    ///< GK_SVC_CAP_* the service granted
    std::uint8_t minor = 0;                    ///< the WELCOME's minor (3: a waiter page too)
    std::shared_ptr<gk_svc_ring_reader> ring;  ///< mapped when the ring was granted
  };
  void on_frame(const gk_frame &frame);
  /// @p motion: the POSE's minor-2 motion, or null from an older service.
  void on_pose(const gk_hand_pose &pose, const gk_svc_pose_motion *motion);
  /// @p ring_head (LINK_STATE, EVENT): the service's ring position when it sent the message; a
  /// ring client takes the message once its ring thread has delivered every record before it.
  void on_link_state(gk_side side, gk_link_state state, std::string_view message,
                     std::uint64_t ring_head = 0);
  void on_gap(gk_side side, std::uint64_t frames_dropped);
  void on_event(const Event &event, std::uint64_t ring_head = 0);
  void on_reply(std::uint32_t request_id, Reply reply);
  void on_bye(std::string_view text);
  /// Sends @p bytes on the current connection (PONG, REQUEST); false when it is down.
  bool send(std::span<const std::uint8_t> bytes);

 private:
  struct SideState {
    bool present = false;
    gk_glove_info info{};
    gk_link_state state = GK_LINK_STATE_DISCONNECTED;
    gk_frame frame{};
    gk_hand_pose pose{};
    bool have_frame = false;
    bool have_pose = false;
    bool rebase = true;            // the next frame sets index_base
    std::uint64_t index_base = 0;  // service index - client index
    std::uint64_t last_index = 0;  // this client's index of the latest frame
    std::uint64_t frames = 0;      // received since open
    std::uint64_t gaps = 0;
    std::uint64_t frames_dropped = 0;
    gk_stats service_stats{};  // the last GET_STATS answer
  };

  explicit Client(ServiceUri uri);
  /// Connects, says HELLO and reads WELCOME or REFUSED; throws util::Error as open() says.
  Socket connect_and_greet(Welcome &welcome);
  /// Drops the sides the URI's GLOVE does not name; NOT_FOUND when none is left.
  void keep_chosen_glove(Welcome &welcome) const;
  void adopt(const Welcome &welcome);
  void reader_loop();
  /// Reads and dispatches until the connection ends; returns when it did (or on close).
  void read_until_lost();
  /// The ring's reader thread of one connection (docs/service-protocol.md "The ring"): FRAME and
  /// POSE from the shared memory, until @p stop; a corrupt ring ends the connection.
  void ring_loop(gk_svc_ring_reader &ring, const std::atomic<bool> &stop);
  /// Cross-channel order: true when @p deliver was kept for the ring thread, which runs it once it
  /// has delivered the records before @p ring_head; false: the caller delivers now.
  bool after_ring(std::uint64_t ring_head, std::function<void()> deliver);
  /// The ring thread: every record before @p tail is delivered; runs what waited for that.
  void ring_reached(std::uint64_t tail);
  /// Runs what still waits for the ring (the connection ends) and stops keeping more.
  void ring_ended();
  void lose_connection(const std::string &why);
  void notify_link(gk_side side, gk_link_state state, std::string_view message);
  static int index_of(gk_side side) { return side == GK_SIDE_RIGHT ? 1 : 0; }

  const ServiceUri uri_;
  std::optional<util::ServiceToken> token_;  // TCP only; never logged
  gk_device *handle_ = nullptr;

  Socket socket_;
  std::unique_ptr<wire::Reader> reader_state_;  // the reader thread's decoder of socket_
  std::mutex socket_mutex_;  // guards replacing socket_ (the reader thread reconnects)
  std::thread reader_;
  std::atomic<bool> closing_{false};
  std::atomic<bool> connected_{false};
  std::atomic<std::uint32_t> client_id_{0};
  std::uint64_t pings_sent_ = 0;                // the reader thread's: the keepalive PINGs' nonce
  std::shared_ptr<gk_svc_ring_reader> ring_;    // the reader thread's: this connection's ring
  std::atomic<std::int64_t> ring_heard_ns_{0};  // the last record from the ring (keepalive)
  std::mutex ring_order_mutex_;                 // the three below
  bool ring_running_ = false;                   // a ring thread delivers this connection's records
  std::uint64_t ring_delivered_ = 0;            // every record before it has been delivered
  std::deque<std::pair<std::uint64_t, std::function<void()>>> after_ring_;  // in arrival order

  mutable std::mutex mutex_;  // sides_, started_, events_
  mutable std::condition_variable published_;
  std::array<SideState, 2> sides_{};
  bool started_ = false;
  std::vector<Event> events_;

  std::mutex callback_mutex_;  // held while a callback runs: set_* waits for it to end
  gk_frame_callback frame_callback_ = nullptr;
  void *frame_payload_ = nullptr;
  gk_pose_callback pose_callback_ = nullptr;
  void *pose_payload_ = nullptr;
  PoseSink pose_sink_ = nullptr;
  void *pose_sink_context_ = nullptr;
  gk_link_callback link_callback_ = nullptr;
  void *link_payload_ = nullptr;

  std::mutex calls_mutex_;
  std::condition_variable replied_;
  std::uint32_t next_request_id_ = 1;
  std::map<std::uint32_t, std::unique_ptr<Reply>> replies_;  // id -> reply (null: waiting)
  std::uint64_t connection_ = 0;  // bumped on every loss: pending calls fail
};

}  // namespace gk::service
