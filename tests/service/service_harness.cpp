// SPDX-License-Identifier: Apache-2.0
#include "service/service_harness.hpp"

#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

#include "protocol/gk_protocol.h"

namespace gk::test {
namespace {

std::filesystem::path fresh_dir() {
  static int counter = 0;
  std::filesystem::path base = std::filesystem::temp_directory_path();
  for (;;) {
    std::filesystem::path p =
        base / ("gk_service_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    std::error_code ec;
    if (std::filesystem::create_directory(p, ec)) {
      std::filesystem::permissions(p, std::filesystem::perms::owner_all);
      return p;
    }
  }
}

}  // namespace

ServiceProcess::ServiceProcess(const std::string &glovekitd, const std::vector<std::string> &args)
    : dir_(fresh_dir()), socket_path_((dir_ / "service.sock").string()) {
  std::vector<std::string> argv_strings = {glovekitd, "--foreground", "--ready-file",
                                           (dir_ / "ready").string()};
  auto given = std::find(args.begin(), args.end(), "--socket");
  if (given != args.end() && given + 1 != args.end()) {
    socket_path_ = *(given + 1);
  } else {
    argv_strings.push_back("--socket");
    argv_strings.push_back(socket_path_);
  }
  argv_strings.insert(argv_strings.end(), args.begin(), args.end());
  std::string log_path = (dir_ / "service.log").string();
  pid_ = ::fork();
  if (pid_ == 0) {
    int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (log_fd >= 0) {
      ::dup2(log_fd, STDERR_FILENO);
      ::dup2(log_fd, STDOUT_FILENO);
    }
    std::vector<char *> argv;
    for (auto &s : argv_strings) argv.push_back(s.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  // A TSan build of glovekitd on a loaded 2-core machine took more than 10 s to listen.
  auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < deadline) {
    std::ifstream in(dir_ / "ready");
    std::string word;
    if (in >> word && word == "ready") {
      unsigned port;
      while (in >> port) ports_.push_back(port);
      ready_ = true;
      return;
    }
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      pid_ = -1;
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

ServiceProcess::~ServiceProcess() {
  stop();
  std::error_code ec;
  std::filesystem::remove_all(dir_, ec);
}

std::string ServiceProcess::log() const {
  std::ifstream in(dir_ / "service.log");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int ServiceProcess::wait_exit(double timeout_s) {
  if (pid_ < 0) return status_;
  auto deadline = std::chrono::steady_clock::now() +
                  std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000));
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      pid_ = -1;
      return status_;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return -1;
}

int ServiceProcess::stop() {
  if (pid_ < 0) return status_;
  ::kill(pid_, SIGTERM);
  int code = wait_exit(10.0);
  if (code < 0) {
    ::kill(pid_, SIGKILL);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }
  return code;
}

TestClient::TestClient(int fd) : fd_(fd), decoder_(std::make_unique<gk_svc_decoder>()) {
  gk_svc_decoder_init(decoder_.get(), GK_SVC_ROLE_CLIENT);
}

TestClient::~TestClient() {
  if (fd_ >= 0) ::close(fd_);
  for (int fd : received_fds) ::close(fd);
  gk_svc_ring_unmap(&ring_);
}

std::unique_ptr<TestClient> TestClient::connect_unix(const std::string &path, int rcvbuf_bytes) {
  int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return nullptr;
  if (rcvbuf_bytes > 0) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf_bytes, sizeof rcvbuf_bytes);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  if (::connect(fd, reinterpret_cast<sockaddr *>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return nullptr;
  }
  return std::unique_ptr<TestClient>(new TestClient(fd));
}

std::unique_ptr<TestClient> TestClient::connect_tcp(unsigned port) {
  int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return nullptr;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr *>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return nullptr;
  }
  int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return std::unique_ptr<TestClient>(new TestClient(fd));
}

bool TestClient::send_bytes(const void *bytes, size_t len) {
  const auto *p = static_cast<const uint8_t *>(bytes);
  while (len > 0) {
    ssize_t n = ::send(fd_, p, len, MSG_NOSIGNAL);
    if (n <= 0) return false;
    p += n;
    len -= static_cast<size_t>(n);
  }
  return true;
}

bool TestClient::send(const gk_svc_message &message) {
  std::vector<uint8_t> bytes(GK_SVC_MAX_FRAME_BYTES);
  size_t len = 0;
  if (gk_svc_encode_as(bytes.data(), bytes.size(), &len, &message, minor) != GK_SVC_OK)
    return false;
  return send_bytes(bytes.data(), len);
}

bool TestClient::hello(uint32_t wants, uint32_t sides, const uint8_t *token, const char *name,
                       uint32_t caps) {
  auto m = std::make_unique<gk_svc_message>();
  m->type = GK_SVC_MSG_HELLO;
  m->body.hello.wants = wants;
  m->body.hello.sides = sides;
  if (token != nullptr) {
    m->body.hello.has_token = 1;
    std::memcpy(m->body.hello.token, token, GK_SVC_TOKEN_BYTES);
  }
  std::strncpy(m->body.hello.client_name, name, sizeof m->body.hello.client_name - 1);
  m->body.hello.caps = caps;
  if (!send(*m)) return false;
  if (!next(m.get(), 5.0)) return false;
  if (m->type == GK_SVC_MSG_WELCOME) {
    welcome = m->body.welcome;
    if ((welcome.caps & GK_SVC_CAP_RING) != 0 && !received_fds.empty()) {
      int fd = received_fds.front();
      received_fds.erase(received_fds.begin());
      gk_svc_ring_map(&ring_, fd, &ring_error);
      ::close(fd);
      // Minor 3: the waiter page follows; this client announces its futex waits in it.
      if (has_ring() && minor >= 3 && m->minor >= 3 && !received_fds.empty()) {
        fd = received_fds.front();
        received_fds.erase(received_fds.begin());
        gk_svc_ring_waiters_map(&ring_, fd, &ring_error);
        ::close(fd);
      }
      ring_decoder_ = std::make_unique<gk_svc_decoder>();
      ring_bytes_.resize(GK_SVC_MAX_FRAME_BYTES);
    }
    return true;
  }
  if (m->type == GK_SVC_MSG_REFUSED) {
    refused = m->body.refused;
    was_refused = true;
  }
  return false;
}

bool TestClient::next(gk_svc_message *out, double timeout_s) {
  auto deadline = std::chrono::steady_clock::now() +
                  std::chrono::microseconds(static_cast<int64_t>(timeout_s * 1e6));
  for (;;) {
    if (pending_off_ < pending_.size()) {
      const uint8_t *cursor = pending_.data() + pending_off_;
      size_t left = pending_.size() - pending_off_;
      gk_svc_next r = gk_svc_decoder_next(decoder_.get(), &cursor, &left, out, &last_error);
      pending_off_ = pending_.size() - left;
      if (r == GK_SVC_NEXT_MESSAGE) return true;
      if (r == GK_SVC_NEXT_REFUSED) return false;
      continue;
    }
    pending_.clear();
    pending_off_ = 0;
    auto now = std::chrono::steady_clock::now();
    if (now >= deadline) return false;
    pollfd p{fd_, POLLIN, 0};
    int ms = static_cast<int>(
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now).count() + 1);
    if (::poll(&p, 1, ms) <= 0) return false;
    uint8_t buffer[65536];
    iovec iov{buffer, sizeof buffer};
    alignas(cmsghdr) char control[CMSG_SPACE(4 * sizeof(int))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    ssize_t n = ::recvmsg(fd_, &msg, MSG_CMSG_CLOEXEC);
    for (cmsghdr *cm = CMSG_FIRSTHDR(&msg); cm != nullptr; cm = CMSG_NXTHDR(&msg, cm)) {
      if (cm->cmsg_level != SOL_SOCKET || cm->cmsg_type != SCM_RIGHTS) continue;
      for (size_t i = 0; i < (cm->cmsg_len - CMSG_LEN(0)) / sizeof(int); ++i) {
        int fd = -1;
        std::memcpy(&fd, CMSG_DATA(cm) + i * sizeof(int), sizeof fd);
        received_fds.push_back(fd);
      }
    }
    if (n <= 0) return false;
    pending_.assign(buffer, buffer + n);
  }
}

bool TestClient::next_stream(gk_svc_message *out, double timeout_s) {
  if (!has_ring()) return next(out, timeout_s);
  const int64_t deadline = gk_now_ns() + static_cast<int64_t>(timeout_s * 1e9);
  for (;;) {
    if (!ring_pending_) {
      uint32_t seen = gk_svc_ring_wake_word(&ring_);
      gk_svc_ring_record record{};
      int got = gk_svc_ring_next(&ring_, ring_bytes_.data(), ring_bytes_.size(), &ring_pending_len_,
                                 &record, &ring_error);
      if (got < 0) return false;
      if (got == GK_SVC_RING_EMPTY) {
        int64_t left = deadline - gk_now_ns();
        if (left <= 0) return false;
        if (minor < 2) {
          // As 0.12.0's client: no backstop, no pass (its wait was untagged, which wakes alike:
          // its tag is never that of a value it has not seen).
          ring_.pass_wakes = 0;
          gk_svc_ring_wait(&ring_, seen, std::min<int64_t>(left, 200'000'000));
          continue;
        }
        // As the SDK's client: a short wait after a record (the backstop against a reader that
        // swallowed a wake), longer while nothing comes; the wait passes the wake on.
        if (gk_svc_ring_wait(&ring_, seen, std::min(left, ring_wait_ns_)) == 0)
          ring_wait_ns_ = std::min<int64_t>(2 * ring_wait_ns_, 200'000'000);
        continue;
      }
      ring_pending_ = true;
      ring_wait_ns_ = GK_SVC_RING_BACKSTOP_NS;
      if (record.dropped > 0) {
        // What the writer overtook, as the socket's GAP says it.
        std::memset(out, 0, sizeof *out);
        out->type = GK_SVC_MSG_GAP;
        out->body.gap.side = record.side;
        out->body.gap.stream = record.stream;
        out->body.gap.dropped = record.dropped;
        return true;
      }
    }
    ring_pending_ = false;
    gk_svc_decoder_init(ring_decoder_.get(), GK_SVC_ROLE_CLIENT);
    const uint8_t *cursor = ring_bytes_.data();
    size_t left = ring_pending_len_;
    if (gk_svc_decoder_next(ring_decoder_.get(), &cursor, &left, out, &ring_error) !=
        GK_SVC_NEXT_MESSAGE)
      return false;
    return true;
  }
}

bool TestClient::request(uint16_t op, const gk_svc_request_args &args, gk_svc_reply *out_reply,
                         double timeout_s) {
  auto m = std::make_unique<gk_svc_message>();
  m->type = GK_SVC_MSG_REQUEST;
  m->body.request.request_id = next_request_id_++;
  m->body.request.op = op;
  m->body.request.args = args;
  uint32_t id = m->body.request.request_id;
  if (!send(*m)) return false;
  auto deadline = std::chrono::steady_clock::now() +
                  std::chrono::microseconds(static_cast<int64_t>(timeout_s * 1e6));
  while (std::chrono::steady_clock::now() < deadline) {
    if (!next(m.get(), timeout_s)) return false;
    if (m->type == GK_SVC_MSG_REPLY && m->body.reply.request_id == id) {
      *out_reply = m->body.reply;
      return true;
    }
    if (m->type != GK_SVC_MSG_FRAME && m->type != GK_SVC_MSG_POSE) skipped.push_back(*m);
  }
  return false;
}

bool TestClient::closed_within(double timeout_s) {
  auto deadline = std::chrono::steady_clock::now() +
                  std::chrono::microseconds(static_cast<int64_t>(timeout_s * 1e6));
  uint8_t buffer[65536];
  while (std::chrono::steady_clock::now() < deadline) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    ssize_t n = ::recv(fd_, buffer, sizeof buffer, 0);
    if (n <= 0) return true;
  }
  return false;
}

std::vector<uint8_t> frame_packet(std::vector<uint8_t> packet) {
  uint32_t crc = gk_proto_crc32c(0, packet.data(), packet.size());
  for (int i = 0; i < 4; ++i) packet.push_back(static_cast<uint8_t>(crc >> (8 * i)));
  std::vector<uint8_t> out(packet.size() + packet.size() / 254 + 8);
  size_t len = 0;
  out[0] = 0;
  gk_proto_cobs_encode(out.data() + 1, out.size() - 2, &len, packet.data(), packet.size());
  out[1 + len] = 0;
  out.resize(len + 2);
  return out;
}

}  // namespace gk::test
