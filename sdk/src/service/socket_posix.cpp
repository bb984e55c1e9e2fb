// SPDX-License-Identifier: Apache-2.0
// Socket on POSIX: AF_UNIX and TCP stream sockets, poll() for timeouts, shutdown() to wake a
// reader.
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

#include "service/socket.hpp"
#include "util/clock.hpp"
#include "util/error.hpp"

namespace gk::service {
namespace {

int poll_ms(std::int64_t timeout_ns) {
  if (timeout_ns <= 0) return 0;
  const std::int64_t ms = (timeout_ns + 999'999) / 1'000'000;
  return ms > 60'000 ? 60'000 : static_cast<int>(ms);
}

/// connect() on a non-blocking socket with a deadline; 0 or the errno.
int connect_within(int fd, const sockaddr *address, socklen_t length, std::int64_t timeout_ns) {
  const int flags = fcntl(fd, F_GETFL);
  fcntl(fd, F_SETFL, flags | O_NONBLOCK);
  int error = 0;
  if (::connect(fd, address, length) != 0) {
    error = errno;
    if (error == EINPROGRESS) {
      pollfd p{fd, POLLOUT, 0};
      const int n = ::poll(&p, 1, poll_ms(timeout_ns));
      if (n == 0) {
        error = ETIMEDOUT;
      } else {
        socklen_t len = sizeof error;
        if (n < 0 || getsockopt(fd, SOL_SOCKET, SO_ERROR, &error, &len) != 0) error = errno;
      }
    }
  }
  fcntl(fd, F_SETFL, flags);
  return error;
}

}  // namespace

Socket Socket::connect_unix(const std::string &path) {
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof address.sun_path) {
    util::raise(util::Errc::invalid_argument, "socket path '{}' is empty or longer than {} bytes",
                path, sizeof address.sun_path - 1);
  }
  std::memcpy(address.sun_path, path.data(), path.size());
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) util::raise(util::Errc::io, "socket(AF_UNIX): {}", std::strerror(errno));
  Socket s(fd);
  const int error = connect_within(fd, reinterpret_cast<const sockaddr *>(&address), sizeof address,
                                   2'000'000'000);
  if (error == ENOENT || error == ECONNREFUSED) {
    util::raise(util::Errc::not_found, "no GloveKit service listens at {} ({})", path,
                std::strerror(error));
  }
  if (error != 0)
    util::raise(util::Errc::io, "cannot connect to {}: {}", path, std::strerror(error));
  return s;
}

Socket Socket::connect_tcp(const std::string &host, std::uint16_t port, std::int64_t timeout_ns) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo *found = nullptr;
  const std::string service = std::to_string(port);
  if (const int r = ::getaddrinfo(host.c_str(), service.c_str(), &hints, &found); r != 0) {
    util::raise(util::Errc::not_found, "cannot resolve host '{}': {}", host, gai_strerror(r));
  }
  int last_error = ECONNREFUSED;
  for (addrinfo *a = found; a != nullptr; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) {
      last_error = errno;
      continue;
    }
    Socket s(fd);
    last_error = connect_within(fd, a->ai_addr, a->ai_addrlen, timeout_ns);
    if (last_error == 0) {
      const int one = 1;  // frames are small and latency matters: no Nagle delay
      setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      ::freeaddrinfo(found);
      return s;
    }
  }
  ::freeaddrinfo(found);
  if (last_error == ECONNREFUSED || last_error == ETIMEDOUT) {
    util::raise(util::Errc::not_found, "no GloveKit service answers at {}:{} ({})", host, port,
                std::strerror(last_error));
  }
  util::raise(util::Errc::io, "cannot connect to {}:{}: {}", host, port, std::strerror(last_error));
}

Socket::Socket(Socket &&other) noexcept : fd_(std::exchange(other.fd_, -1)) {}

Socket &Socket::operator=(Socket &&other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

Socket::~Socket() {
  if (fd_ >= 0) ::close(fd_);
}

bool Socket::send_all(std::span<const std::uint8_t> bytes) {
  std::lock_guard lock(send_mutex_);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      pollfd p{fd_, POLLOUT, 0};
      if (::poll(&p, 1, 2000) <= 0) return false;
      continue;
    }
    return false;
  }
  return true;
}

long Socket::receive(std::span<std::uint8_t> out, std::int64_t timeout_ns) {
  pollfd p{fd_, POLLIN, 0};
  int n = 0;
  do {
    n = ::poll(&p, 1, poll_ms(timeout_ns));
  } while (n < 0 && errno == EINTR);
  if (n < 0) return -1;
  if (n == 0) return 0;
  ssize_t got = 0;
  do {
    got = ::recv(fd_, out.data(), out.size(), 0);
  } while (got < 0 && errno == EINTR);
  if (got <= 0) return got < 0 && (errno == EAGAIN || errno == EWOULDBLOCK) ? 0 : -1;
  return static_cast<long>(got);
}

long Socket::receive(std::span<std::uint8_t> out, std::int64_t timeout_ns, std::span<int> out_fds) {
  pollfd p{fd_, POLLIN, 0};
  int n = 0;
  do {
    n = ::poll(&p, 1, poll_ms(timeout_ns));
  } while (n < 0 && errno == EINTR);
  if (n < 0) return -1;
  if (n == 0) return 0;
  iovec iov{out.data(), out.size()};
  alignas(cmsghdr) char control[CMSG_SPACE(4 * sizeof(int))];
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof control;
  ssize_t got = 0;
  do {
    got = ::recvmsg(fd_, &msg, MSG_CMSG_CLOEXEC);
  } while (got < 0 && errno == EINTR);
  for (cmsghdr *cm = CMSG_FIRSTHDR(&msg); cm != nullptr; cm = CMSG_NXTHDR(&msg, cm)) {
    if (cm->cmsg_level != SOL_SOCKET || cm->cmsg_type != SCM_RIGHTS) continue;
    const std::size_t count = (cm->cmsg_len - CMSG_LEN(0)) / sizeof(int);
    for (std::size_t i = 0; i < count; ++i) {
      int fd = -1;
      std::memcpy(&fd, CMSG_DATA(cm) + i * sizeof(int), sizeof fd);
      auto slot = std::find(out_fds.begin(), out_fds.end(), -1);
      if (slot != out_fds.end()) {
        *slot = fd;
      } else {
        ::close(fd);  // not asked for: never leak a descriptor a peer pushed on us
      }
    }
  }
  if (got <= 0) return got < 0 && (errno == EAGAIN || errno == EWOULDBLOCK) ? 0 : -1;
  return static_cast<long>(got);
}

void Socket::close_descriptor(int fd) {
  if (fd >= 0) ::close(fd);
}

void Socket::shutdown() {
  if (fd_ >= 0) ::shutdown(fd_, SHUT_RDWR);
}

}  // namespace gk::service
