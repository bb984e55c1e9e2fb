// SPDX-License-Identifier: Apache-2.0
// A glovekitd process and a small client written on the service protocol codec
// (sdk/src/protocol/gk_service_proto.h), for the service's tests and its bench
// (tests/service/server_test.cpp, samples/service/bench). Real processes, real sockets.
#pragma once

#include <glovekit/glovekit.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "protocol/gk_service_proto.h"
#include "protocol/gk_service_proto_ring.h"

namespace gk::test {

/// glovekitd --foreground with a socket in its own scratch directory; stderr goes to a file
/// (log()). Stopped with SIGTERM on destruction.
class ServiceProcess {
 public:
  /// Starts @p glovekitd with @p args after `--foreground --ready-file DIR/ready` and
  /// `--socket DIR/service.sock` unless @p args has a --socket; waits (up to 30 s) until it is
  /// listening or has exited.
  ServiceProcess(const std::string &glovekitd, const std::vector<std::string> &args);
  ~ServiceProcess();
  ServiceProcess(const ServiceProcess &) = delete;
  ServiceProcess &operator=(const ServiceProcess &) = delete;

  bool ready() const { return ready_; }
  pid_t pid() const { return pid_; }
  const std::string &socket_path() const { return socket_path_; }
  const std::filesystem::path &dir() const { return dir_; }
  /// The TCP ports from the ready file, in --listen order.
  const std::vector<unsigned> &tcp_ports() const { return ports_; }
  /// Everything the service logged so far.
  std::string log() const;
  /// SIGTERM and wait; the exit status (exit code, or 128 + signal). -1 if it did not end in 10 s.
  int stop();
  /// Waits for the process to end on its own (up to @p timeout_s); exit code or -1.
  int wait_exit(double timeout_s);

 private:
  std::filesystem::path dir_;
  std::string socket_path_;
  pid_t pid_ = -1;
  bool ready_ = false;
  int status_ = -1;
  std::vector<unsigned> ports_;
};

/// A connection speaking the codec. Blocking reads with a timeout.
class TestClient {
 public:
  /// Connects to a Unix socket; @p rcvbuf_bytes > 0 shrinks the receive buffer (a stalled
  /// client then fills its service queue sooner).
  static std::unique_ptr<TestClient> connect_unix(const std::string &path, int rcvbuf_bytes = 0);
  static std::unique_ptr<TestClient> connect_tcp(unsigned port);
  ~TestClient();

  /// Sends HELLO (our version) and reads the answer: WELCOME, or REFUSED (in `refused`).
  /// @p caps: GK_SVC_CAP_* asked for; a granted ring is mapped (ring_error says why not).
  bool hello(uint32_t wants = GK_SVC_WANT_ALL, uint32_t sides = GK_SVC_SIDES_ALL,
             const uint8_t *token = nullptr, const char *name = "test client", uint32_t caps = 0);
  /// The next FRAME or POSE (or a GAP for what the ring's writer overtook) from the ring when one
  /// is mapped, else next(). False at a timeout or a corrupt ring (ring_error).
  bool next_stream(gk_svc_message *out, double timeout_s);
  bool has_ring() const { return ring_.mem != nullptr; }
  /// The mapped ring's reader (pass_wakes: how many waiters this client wakes on; 0 for a client
  /// that does not pass the wake on, as a test's misbehaving reader).
  gk_svc_ring_reader &ring() { return ring_; }
  /// The minor this client speaks (set before hello()): what it sends is encoded as it; below 2
  /// its ring reader waits as 0.12.0's (protocol 1.1) did: no backstop (up to 200 ms), and it
  /// passes no wake on; below 3 it gets no waiter page and announces no wait (as 0.12.2's).
  /// From 3 a granted ring's waiter page is mapped too (ring().waiters_mem).
  uint8_t minor = GK_SVC_VERSION_MINOR;
  /// Descriptors that came with the service's messages (SCM_RIGHTS), in order, not yet used.
  std::vector<int> received_fds;
  gk_svc_error ring_error{};
  /// Writes raw bytes.
  bool send_bytes(const void *bytes, size_t len);
  bool send(const gk_svc_message &message);
  /// The next message within @p timeout_s; false at a timeout, the peer closing, or a refused
  /// frame (`last_error`).
  bool next(gk_svc_message *out, double timeout_s);
  /// Sends a REQUEST and waits for its REPLY (other messages on the way are kept in `skipped`).
  bool request(uint16_t op, const gk_svc_request_args &args, gk_svc_reply *out_reply,
               double timeout_s = 5.0);
  /// Whether the peer has closed (reads EOF within @p timeout_s, discarding messages).
  bool closed_within(double timeout_s);

  int fd() const { return fd_; }
  gk_svc_welcome welcome{};
  gk_svc_refused refused{};
  bool was_refused = false;
  gk_svc_error last_error{};
  std::vector<gk_svc_message> skipped;  ///< stream messages seen while waiting for a REPLY

 private:
  explicit TestClient(int fd);
  int fd_;
  std::unique_ptr<gk_svc_decoder> decoder_;
  std::vector<uint8_t> pending_;
  size_t pending_off_ = 0;
  uint32_t next_request_id_ = 1;
  gk_svc_ring_reader ring_{};
  std::unique_ptr<gk_svc_decoder> ring_decoder_;
  std::vector<uint8_t> ring_bytes_;
  bool ring_pending_ = false;  // a record read, its GAP delivered, its message not yet
  size_t ring_pending_len_ = 0;
  int64_t ring_wait_ns_ = GK_SVC_RING_BACKSTOP_NS;  // the next futex wait's longest
};

/// Frames a packet whose header says @p major (the codec writes only ours): for the
/// "future version" case. @p packet starts with the 3-byte header.
std::vector<uint8_t> frame_packet(std::vector<uint8_t> packet);

}  // namespace gk::test
