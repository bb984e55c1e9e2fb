// SPDX-License-Identifier: Apache-2.0
// glovekitd's server: owns one gk_device through the public C API and serves its frames, poses,
// link states and requests to local (Unix socket) and remote (TCP + token) clients over the one
// service protocol (docs/service-protocol.md, sdk/src/protocol/gk_service_proto.h).
//
// Threads (docs/service.md "Threads"):
// - the loop thread (run()): accepts, reads and decodes client messages, flushes queues that the
//   kernel would not take at once, times out silent handshakes, handles SIGTERM/SIGINT;
// - the device's stream threads: the frame/pose/link callbacks encode each message once and hand
//   it to every subscribed client's bounded queue (a non-blocking send when the queue is empty);
//   a full queue drops the frame and counts it: they never wait for a client;
// - the request thread: runs REQUESTs on the device (some block: recenter, calibration finish)
//   and queues the REPLY, and broadcasts the EVENT a change makes to the other clients.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#ifdef GK_HAVE_VMC
#include "vmc/vmc_sender.hpp"
#endif
#include "protocol/gk_service_proto_ring.h"
#include "service/client.hpp"
#include "service/out_queue.hpp"
#include "service/pose_motion.hpp"

namespace gk::service {

struct Options {
  std::string device_uri = "sim://";
  std::string socket_path;               ///< "" = default_socket_path()
  std::vector<std::string> listen;       ///< TCP HOST:PORT endpoints
  bool allow_remote = false;             ///< bind --listen to a non-loopback address
  std::string token_file;                ///< "" = the codec's per-user default
  std::vector<std::string> vmc_targets;  ///< HOST:PORT
  unsigned max_clients = 16;
  double connect_rate_per_s = 50.0;  ///< accepted connections per second (sustained)
  unsigned connect_burst = 32;       ///< ... and in a burst
  unsigned queue_kib = 1024;         ///< per-client queue, KiB (about 1000 frames or poses)
  unsigned ring_kib = 1024;  ///< the local clients' shared ring, KiB (power of two; 0: none)
  /// Wake a ring reader after every record, as before minor 3, even when no reader announced a
  /// wait (--ring-always-wake: the bench's before, in the same build).
  bool ring_always_wake = false;
  int64_t hello_timeout_ns = 2'000'000'000;
  std::string ready_file;  ///< written with the TCP ports once listening (tests, scripts)
};

class Server {
 public:
  explicit Server(Options options);
  ~Server();
  Server(const Server &) = delete;
  Server &operator=(const Server &) = delete;

  /// Opens the lock, the sockets, the device; "" on success, else why not (for the exit
  /// message). @p signal_fd: a signalfd for SIGTERM/SIGINT (blocked by the caller).
  std::string start(int signal_fd);
  /// Serves until SIGTERM/SIGINT; then closes every client and the device. Exit code.
  int run();

  // Entry points of the device callbacks (public for the C callbacks' trampolines).
  void on_frame(const gk_frame *frame);
  void on_pose(const gk_hand_pose *pose);
  void on_link(gk_side side, gk_link_state state, const char *message);

 private:
  void accept_ready(int listen_fd, bool tcp);
  void read_ready(const std::shared_ptr<Client> &client);
  void write_ready(const std::shared_ptr<Client> &client);
  void handle_message(const std::shared_ptr<Client> &client);
  void handle_hello(const std::shared_ptr<Client> &client);
  void refuse(const std::shared_ptr<Client> &client, uint32_t reason, const std::string &text);
  void say_bye(const std::shared_ptr<Client> &client, uint32_t reason, const std::string &text);
  void send_refusal_now(int fd, uint32_t reason, const std::string &text);
  void drop_client(const std::shared_ptr<Client> &client, const std::string &why);
  void expire_handshakes();
  void linger_close(int fd);
  void linger_ready(int fd);
  void expire_lingering();
  bool rate_allows();

  // Queue one message for a client (any thread); takes the client's lock.
  bool send_control(Client &client, const uint8_t *bytes, size_t len);
  void send_stream(Client &client, gk_side side, uint32_t stream, const uint8_t *bytes, size_t len);
  void flush_locked(Client &client);
  std::string create_ring();
  /// Sends the WELCOME @p bytes with the ring's descriptor (SCM_RIGHTS), and @p waiters_fd
  /// after it when not -1 (minor 3); false if the socket did not take them (the caller then
  /// queues a WELCOME without the ring).
  bool send_welcome_with_ring(Client &client, const uint8_t *bytes, size_t len, int waiters_fd);
  /// A waiter page for @p client (minor 3: docs/service-protocol.md "Waking", 8.): a sealed
  /// memfd of one page, mapped into Client::ring_waiters and registered with the ring's writer.
  /// Its descriptor, or -1 with the reason logged (the client then reads from its socket).
  int create_waiter_page(Client &client);
  /// Unregisters and unmaps @p client's waiter page (nothing if it has none).
  void drop_waiter_page(Client &client);
  /// Writes one encoded FRAME/POSE into the ring and wakes its readers (stream threads).
  void ring_publish(gk_side side, gk_svc_stream stream, const uint8_t *bytes, size_t len);
  /// The ring's head now (0 without a ring), carried by LINK_STATE and EVENT so that a ring client
  /// takes them after the frames and poses written before (docs/service-protocol.md "The ring").
  uint64_t ring_head();
  void broadcast_event(uint32_t kind, uint32_t from_client, int32_t result,
                       const std::string &text);

  void request_thread();
  void run_request(Job &job);
  void watch_auto_run();
  void set_auto_run(uint32_t kind);

  Options options_;
  gk_device *device_ = nullptr;
  // The POSE's motion (protocol 1.2): the engine's joint rates of each pose and whether its pose
  // history restarted with it, so that a client's history predicts as the engine's does. Made
  // with the device (start()); each side's on its stream thread.
  std::unique_ptr<PoseMotionReader> pose_motion_;
  int lock_fd_ = -1;
  int unix_fd_ = -1;
  std::vector<int> tcp_fds_;
  int epoll_fd_ = -1;
  int signal_fd_ = -1;
  std::string socket_path_;
  bool have_token_ = false;
  uint8_t token_[32] = {0};  // the TCP token's bytes; never logged

  std::mutex clients_mu_;
  std::vector<std::shared_ptr<Client>> clients_;  // admitted or in handshake
  uint32_t next_client_id_ = 1;

  // Connect-rate token bucket (loop thread only).
  double rate_tokens_ = 0;
  int64_t rate_last_ns_ = 0;
  uint64_t refused_total_ = 0;
  std::deque<std::pair<int, int64_t>> lingering_;  // refused fds and when to close them

  std::mutex jobs_mu_;
  std::condition_variable jobs_cv_;
  std::deque<std::unique_ptr<Job>> jobs_;
  bool stopping_ = false;
  std::thread request_thread_;
  // The kind of an AUTO_FINISH calibration run (a client's, or --vmc's pose calibration): the
  // engine finishes it by itself, so the request thread looks every 100 ms whether it has and
  // tells the end as CALIBRATION_FINISHED. GK_CALIBRATION_NONE: none. Written under jobs_mu_.
  std::atomic<uint32_t> auto_run_kind_{GK_CALIBRATION_NONE};

  // The shared ring (docs/service-protocol.md "The ring"): one writer at a time under ring_mu_.
  int ring_fd_ = -1;
  void *ring_mem_ = nullptr;
  size_t ring_len_ = 0;
  std::mutex ring_mu_;
  gk_svc_ring_writer ring_{};
  uint64_t ring_seq_[2][2] = {{0, 0}, {0, 0}};  // [side][stream]: last stream_seq written
  std::atomic<uint32_t> ring_clients_{0};       // admitted clients that read the ring
  std::atomic<uint32_t> ring_old_clients_{0};   // those of them of minor < 2: wake every reader
  // Those of minor < 3, which do not announce their waits: while there is one, a wake per record.
  std::atomic<uint32_t> ring_silent_clients_{0};
  std::vector<const void *> ring_waiter_pages_;       // under ring_mu_: the minor-3 readers' pages
  uint64_t ring_wakes_ = 0, ring_wakes_skipped_ = 0;  // under ring_mu_: records woken for, not

  std::atomic<uint64_t> frames_in_{0};
  std::atomic<uint32_t> active_clients_{0};  // admitted clients
  // Admitted clients that take FRAME and POSE from their socket (not the ring): the stream
  // threads walk the client list only while there is one. Counted before the client turns
  // active, under its lock, so that no frame it should get finds the count at 0.
  std::atomic<uint32_t> socket_stream_clients_{0};
#ifdef GK_HAVE_VMC
  std::unique_ptr<vmc::Sender> vmc_;  // --vmc: every pose to each target (docs/vmc.md)
#endif
};

}  // namespace gk::service
