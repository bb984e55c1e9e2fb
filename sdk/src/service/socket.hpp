// SPDX-License-Identifier: Apache-2.0
// A connected stream socket to glovekitd (Unix or TCP) whose blocking reads another thread can end.
#pragma once

#include <cstddef>
#include <cstdint>
#include <mutex>
#include <span>
#include <string>

namespace gk::service {

class Socket {
 public:
  /// Connects to the Unix socket at @p path. Throws util::Error: NOT_FOUND when nothing listens
  /// there (no file, or ECONNREFUSED: a service that is gone), IO otherwise.
  static Socket connect_unix(const std::string &path);
  /// Connects to HOST:PORT over TCP within @p timeout_ns. Throws util::Error as connect_unix.
  static Socket connect_tcp(const std::string &host, std::uint16_t port, std::int64_t timeout_ns);

  Socket() = default;
  Socket(Socket &&other) noexcept;
  Socket &operator=(Socket &&other) noexcept;
  Socket(const Socket &) = delete;
  Socket &operator=(const Socket &) = delete;
  ~Socket();

  bool is_open() const { return fd_ >= 0; }
  /// Writes all of @p bytes (serialised between threads); false when the peer is gone or the
  /// socket took nothing for 2 s.
  bool send_all(std::span<const std::uint8_t> bytes);
  /// Reads what is there, waiting up to @p timeout_ns: > 0 bytes read, 0 timeout, -1 the peer
  /// closed, the socket failed or shutdown() was called.
  long receive(std::span<std::uint8_t> out, std::int64_t timeout_ns);
  /// receive(), and the descriptors that came with the bytes (SCM_RIGHTS, Unix sockets: the
  /// ring and its waiter page of docs/service-protocol.md), in order, into the entries of
  /// @p out_fds that are still -1; any further one is closed. Elsewhere (Windows) no descriptor
  /// ever comes.
  long receive(std::span<std::uint8_t> out, std::int64_t timeout_ns, std::span<int> out_fds);
  /// Closes a descriptor that receive() handed out.
  static void close_descriptor(int fd);
  /// Ends a receive() blocked in another thread and every later one (the descriptor stays valid
  /// until the destructor, so no thread reads a reused descriptor).
  void shutdown();

 private:
  explicit Socket(int fd) : fd_(fd) {}
  int fd_ = -1;
  std::mutex send_mutex_;
};

}  // namespace gk::service
