// SPDX-License-Identifier: Apache-2.0
#include "service/sockets.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

#include <fmt/format.h>

namespace gk::service {
namespace {
std::string os_error(const char *what, const std::string &subject) {
  return fmt::format("{} {}: {}", what, subject, std::strerror(errno));
}
}  // namespace

std::string default_socket_path() {
  const char *runtime = std::getenv("XDG_RUNTIME_DIR");
  if (runtime != nullptr && runtime[0] == '/')
    return std::string(runtime) + "/glovekit/service.sock";
  return fmt::format("/tmp/glovekit-{}/service.sock", static_cast<unsigned>(geteuid()));
}

std::string ensure_private_dir(const std::string &dir) {
  if (::mkdir(dir.c_str(), 0700) != 0 && errno != EEXIST) return os_error("cannot create", dir);
  struct stat st {};
  if (::lstat(dir.c_str(), &st) != 0) return os_error("cannot stat", dir);
  if (!S_ISDIR(st.st_mode)) return fmt::format("{} is not a directory (a symlink?)", dir);
  if (st.st_uid != geteuid())
    return fmt::format("{} belongs to uid {}, not to us ({})", dir,
                       static_cast<unsigned>(st.st_uid), static_cast<unsigned>(geteuid()));
  if ((st.st_mode & 077) != 0)
    return fmt::format("{} has mode {:o}: group or others could reach the socket (want 0700)", dir,
                       st.st_mode & 0777);
  return "";
}

int take_lock(const std::string &path, std::string *error) {
  // files-check: allow (a lock held open for flock; its content, the pid, is only a hint)
  int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0600);
  if (fd < 0) {
    *error = os_error("cannot open the lock file", path);
    return -1;
  }
  // Something else placed at the lock's path (a FIFO, a device): refuse it rather than lock it.
  struct stat lock_st {};
  if (::fstat(fd, &lock_st) != 0 || !S_ISREG(lock_st.st_mode)) {
    ::close(fd);
    *error = fmt::format("the lock file {} is not a regular file; remove it", path);
    return -1;
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    int err = errno;
    char pid_text[32] = {0};
    ssize_t n = ::pread(fd, pid_text, sizeof pid_text - 1, 0);
    std::string who = n > 0 ? fmt::format(", pid {}", std::string(pid_text, static_cast<size_t>(n)))
                            : std::string();
    ::close(fd);
    if (err == EWOULDBLOCK) {
      *error = fmt::format("another glovekitd is running for this socket (lock {}{})", path, who);
    } else {
      errno = err;
      *error = os_error("cannot lock", path);
    }
    return -1;
  }
  std::string pid = fmt::format("{}", static_cast<long>(getpid()));
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) < 0) {
    // The pid is only for the message of a second service; the lock itself holds.
  }
  return fd;
}

int listen_unix(const std::string &path, std::string *error) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.size() >= sizeof addr.sun_path) {
    *error = fmt::format("socket path too long ({} bytes, at most {}): {}", path.size(),
                         sizeof addr.sun_path - 1, path);
    return -1;
  }
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      *error = fmt::format("{} exists and is not a socket; not replacing it", path);
      return -1;
    }
    ::unlink(path.c_str());  // stale: we hold the lock
  }
  int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    *error = os_error("cannot create a socket for", path);
    return -1;
  }
  // Bound with a umask of 0177: bind() creates the socket file 0777 & ~umask, so this makes it
  // 0600 (077 gave 0700), as its directory is 0700.
  mode_t old_mask = ::umask(0177);
  int rc = ::bind(fd, reinterpret_cast<const sockaddr *>(&addr), sizeof addr);
  ::umask(old_mask);
  if (rc != 0 || ::listen(fd, 128) != 0) {
    *error = os_error("cannot listen on", path);
    ::close(fd);
    return -1;
  }
  return fd;
}

bool parse_host_port(const std::string &text, std::string *host, unsigned *port) {
  size_t colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 >= text.size()) return false;
  std::string h = text.substr(0, colon);
  if (h.front() == '[') {
    if (h.back() != ']' || h.size() < 3) return false;
    h = h.substr(1, h.size() - 2);
  }
  const std::string p = text.substr(colon + 1);
  if (p.size() > 5 || p.find_first_not_of("0123456789") != std::string::npos) return false;
  unsigned long value = std::strtoul(p.c_str(), nullptr, 10);
  if (value > 65535) return false;
  *host = h;
  *port = static_cast<unsigned>(value);
  return true;
}

bool is_loopback_host(const std::string &host) {
  if (host == "localhost" || host == "::1") return true;
  in_addr a{};
  if (::inet_pton(AF_INET, host.c_str(), &a) == 1) return (ntohl(a.s_addr) >> 24) == 127;
  return false;
}

int listen_tcp(const std::string &host, unsigned port, unsigned *out_port, std::string *error) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo *found = nullptr;
  std::string port_text = fmt::format("{}", port);
  int gai = ::getaddrinfo(host.c_str(), port_text.c_str(), &hints, &found);
  if (gai != 0) {
    *error = fmt::format("cannot resolve {}: {}", host, gai_strerror(gai));
    return -1;
  }
  int fd = -1;
  std::string last = "no address";
  for (addrinfo *ai = found; ai != nullptr; ai = ai->ai_next) {
    fd = ::socket(ai->ai_family, ai->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, ai->ai_protocol);
    if (fd < 0) continue;
    int one = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (::bind(fd, ai->ai_addr, ai->ai_addrlen) == 0 && ::listen(fd, 128) == 0) break;
    last = std::strerror(errno);
    ::close(fd);
    fd = -1;
  }
  ::freeaddrinfo(found);
  if (fd < 0) {
    *error = fmt::format("cannot listen on {}:{}: {}", host, port, last);
    return -1;
  }
  sockaddr_storage bound{};
  socklen_t len = sizeof bound;
  ::getsockname(fd, reinterpret_cast<sockaddr *>(&bound), &len);
  *out_port = bound.ss_family == AF_INET6
                  ? ntohs(reinterpret_cast<sockaddr_in6 *>(&bound)->sin6_port)
                  : ntohs(reinterpret_cast<sockaddr_in *>(&bound)->sin_port);
  return fd;
}

bool peer_is_user(int fd, unsigned service_uid, unsigned *peer_uid) {
  ucred cred{};
  socklen_t len = sizeof cred;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) != 0 || len != sizeof cred)
    return false;
  *peer_uid = static_cast<unsigned>(cred.uid);
  return static_cast<unsigned>(cred.uid) == service_uid;
}

}  // namespace gk::service
