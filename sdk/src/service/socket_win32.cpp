// SPDX-License-Identifier: Apache-2.0
// Socket on Windows: Winsock stream sockets, TCP and AF_UNIX (Windows 10 1803 and later),
// WSAPoll() for timeouts, shutdown() to wake a reader. glovekitd itself runs on Linux; a Windows
// program reaches one over TCP (or a Unix socket a Linux subsystem shares, ?socket=PATH).
#include <winsock2.h>
#include <ws2tcpip.h>
// winsock2.h first: afunix.h needs its types.
#include <afunix.h>

#include <cstring>
#include <mutex>
#include <string>
#include <utility>

#include "service/socket.hpp"
#include "util/error.hpp"

namespace gk::service {
namespace {

void start_winsock() {
  static std::once_flag once;
  std::call_once(once, [] {
    WSADATA data;
    if (WSAStartup(MAKEWORD(2, 2), &data) != 0) {
      util::raise(util::Errc::io, "WSAStartup failed: {}", WSAGetLastError());
    }
  });
}

int poll_ms(std::int64_t timeout_ns) {
  if (timeout_ns <= 0) return 0;
  const std::int64_t ms = (timeout_ns + 999'999) / 1'000'000;
  return ms > 60'000 ? 60'000 : static_cast<int>(ms);
}

SOCKET as_socket(int fd) { return static_cast<SOCKET>(fd); }

/// connect() on a non-blocking socket with a deadline; 0 or the WSA error.
int connect_within(SOCKET s, const sockaddr *address, int length, std::int64_t timeout_ns) {
  u_long on = 1;
  ioctlsocket(s, FIONBIO, &on);
  int error = 0;
  if (::connect(s, address, length) != 0) {
    error = WSAGetLastError();
    if (error == WSAEWOULDBLOCK) {
      WSAPOLLFD p{s, POLLOUT, 0};
      const int n = WSAPoll(&p, 1, poll_ms(timeout_ns));
      if (n == 0) {
        error = WSAETIMEDOUT;
      } else {
        int len = sizeof error;
        if (n < 0 ||
            getsockopt(s, SOL_SOCKET, SO_ERROR, reinterpret_cast<char *>(&error), &len) != 0) {
          error = WSAGetLastError();
        }
      }
    }
  }
  u_long off = 0;
  ioctlsocket(s, FIONBIO, &off);
  return error;
}

std::string wsa_text(int error) {
  char text[256] = {0};
  FormatMessageA(FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS, nullptr,
                 static_cast<DWORD>(error), 0, text, sizeof text, nullptr);
  std::string out(text);
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out.empty() ? "error " + std::to_string(error) : out;
}

}  // namespace

Socket Socket::connect_unix(const std::string &path) {
  start_winsock();
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof address.sun_path) {
    util::raise(util::Errc::invalid_argument, "socket path '{}' is empty or longer than {} bytes",
                path, sizeof address.sun_path - 1);
  }
  std::memcpy(address.sun_path, path.data(), path.size());
  const SOCKET s = ::socket(AF_UNIX, SOCK_STREAM, 0);
  if (s == INVALID_SOCKET) {
    util::raise(util::Errc::io, "socket(AF_UNIX): {}", wsa_text(WSAGetLastError()));
  }
  Socket out(static_cast<int>(s));
  const int error = connect_within(s, reinterpret_cast<const sockaddr *>(&address),
                                   static_cast<int>(sizeof address), 2'000'000'000);
  if (error == WSAECONNREFUSED || error == WSAENETDOWN || error == WSAEINVAL) {
    util::raise(util::Errc::not_found, "no GloveKit service listens at {} ({})", path,
                wsa_text(error));
  }
  if (error != 0) util::raise(util::Errc::io, "cannot connect to {}: {}", path, wsa_text(error));
  return out;
}

Socket Socket::connect_tcp(const std::string &host, std::uint16_t port, std::int64_t timeout_ns) {
  start_winsock();
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo *found = nullptr;
  const std::string service = std::to_string(port);
  if (const int r = ::getaddrinfo(host.c_str(), service.c_str(), &hints, &found); r != 0) {
    util::raise(util::Errc::not_found, "cannot resolve host '{}': {}", host, wsa_text(r));
  }
  int last_error = WSAECONNREFUSED;
  for (addrinfo *a = found; a != nullptr; a = a->ai_next) {
    const SOCKET s = ::socket(a->ai_family, a->ai_socktype, a->ai_protocol);
    if (s == INVALID_SOCKET) {
      last_error = WSAGetLastError();
      continue;
    }
    Socket out(static_cast<int>(s));
    last_error = connect_within(s, a->ai_addr, static_cast<int>(a->ai_addrlen), timeout_ns);
    if (last_error == 0) {
      const BOOL one = TRUE;  // frames are small and latency matters: no Nagle delay
      setsockopt(s, IPPROTO_TCP, TCP_NODELAY, reinterpret_cast<const char *>(&one), sizeof one);
      ::freeaddrinfo(found);
      return out;
    }
  }
  ::freeaddrinfo(found);
  if (last_error == WSAECONNREFUSED || last_error == WSAETIMEDOUT) {
    util::raise(util::Errc::not_found, "no GloveKit service answers at {}:{} ({})", host, port,
                wsa_text(last_error));
  }
  util::raise(util::Errc::io, "cannot connect to {}:{}: {}", host, port, wsa_text(last_error));
}

Socket::Socket(Socket &&other) noexcept : fd_(std::exchange(other.fd_, -1)) {}

Socket &Socket::operator=(Socket &&other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::closesocket(as_socket(fd_));
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

Socket::~Socket() {
  if (fd_ >= 0) ::closesocket(as_socket(fd_));
}

bool Socket::send_all(std::span<const std::uint8_t> bytes) {
  std::lock_guard lock(send_mutex_);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const std::size_t left = bytes.size() - done;
    const int chunk = left > 1 << 20 ? 1 << 20 : static_cast<int>(left);
    const int n =
        ::send(as_socket(fd_), reinterpret_cast<const char *>(bytes.data() + done), chunk, 0);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && WSAGetLastError() == WSAEWOULDBLOCK) {
      WSAPOLLFD p{as_socket(fd_), POLLOUT, 0};
      if (WSAPoll(&p, 1, 2000) <= 0) return false;
      continue;
    }
    return false;
  }
  return true;
}

void Socket::close_descriptor(int fd) { (void)fd; }

long Socket::receive(std::span<std::uint8_t> out, std::int64_t timeout_ns, std::span<int> out_fds) {
  (void)out_fds;  // no descriptor passing here: the ring is for Unix sockets
  return receive(out, timeout_ns);
}

long Socket::receive(std::span<std::uint8_t> out, std::int64_t timeout_ns) {
  WSAPOLLFD p{as_socket(fd_), POLLIN, 0};
  const int n = WSAPoll(&p, 1, poll_ms(timeout_ns));
  if (n < 0) return -1;
  if (n == 0) return 0;
  const int size = out.size() > 1 << 20 ? 1 << 20 : static_cast<int>(out.size());
  const int got = ::recv(as_socket(fd_), reinterpret_cast<char *>(out.data()), size, 0);
  if (got < 0 && WSAGetLastError() == WSAEWOULDBLOCK) return 0;
  if (got <= 0) return -1;
  return got;
}

void Socket::shutdown() {
  if (fd_ >= 0) ::shutdown(as_socket(fd_), SD_BOTH);
}

}  // namespace gk::service
