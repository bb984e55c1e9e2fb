// SPDX-License-Identifier: Apache-2.0
#include "service/server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/epoll.h>
#include <sys/mman.h>
#include <sys/signalfd.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <utility>

#include "service/client.hpp"
#include "service/log.hpp"
#include "service/sockets.hpp"
#include "service/wire.hpp"
#include "util/files.hpp"
#include "util/service_token.hpp"

namespace gk::service {
namespace {

// epoll tags: listening sockets and the signalfd carry small integers, clients their pointer.
constexpr uint64_t kTagSignal = 1;
constexpr uint64_t kTagUnix = 2;
constexpr uint64_t kTagTcpBase = 16;  // + index into tcp_fds_
constexpr uint64_t kTagClientMin = 4096;
// Refused connections that linger (below): no user-space pointer has these top bits.
constexpr uint64_t kTagLinger = 0xFFFF000000000000ull;
// How long a refused connection may take to read its REFUSED, and how many may wait at once.
constexpr int64_t kLingerNs = 500'000'000;
constexpr size_t kMaxLingering = 256;
constexpr size_t kHandshakeSlack = 8;
// Messages handed to one sendmsg() (IOV_MAX is 1024; 64 frames are about 64 KiB, what a Unix
// socket takes at once anyway).
constexpr size_t kMaxIov = 64;

// One message (LINK_STATE, EVENT) in each negotiated minor that a client needs (Client::minor),
// each encoded once, when the first client of that minor needs it.
template <typename Encode>
class PerMinor {
 public:
  explicit PerMinor(Encode encode) : encode_(std::move(encode)) {}
  /// The bytes for a client of @p minor (at most ours); a length of 0: not encodable (logged).
  std::pair<const uint8_t *, size_t> get(uint8_t minor) {
    Slot &slot = slots_[std::min<size_t>(minor, GK_SVC_VERSION_MINOR)];
    if (!slot.made) {
      slot.len = encode_(minor, slot.bytes, sizeof slot.bytes);
      slot.made = true;
    }
    return {slot.bytes, slot.len};
  }

 private:
  struct Slot {
    bool made = false;
    size_t len = 0;
    uint8_t bytes[1024];
  };
  Encode encode_;
  std::array<Slot, GK_SVC_VERSION_MINOR + 1> slots_{};
};

void frame_trampoline(gk_device *, const gk_frame *frame, void *payload) {
  static_cast<Server *>(payload)->on_frame(frame);
}
void pose_trampoline(gk_device *, const gk_hand_pose *pose, void *payload) {
  static_cast<Server *>(payload)->on_pose(pose);
}
void link_trampoline(gk_device *, gk_side side, gk_link_state state, const char *message,
                     void *payload) {
  static_cast<Server *>(payload)->on_link(side, state, message);
}

std::string describe_peer(int fd, bool tcp) {
  if (!tcp) {
    ucred cred{};
    socklen_t len = sizeof cred;
    if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) == 0)
      return fmt::format("pid {} uid {}", static_cast<long>(cred.pid),
                         static_cast<unsigned>(cred.uid));
    return "unix peer";
  }
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  if (::getpeername(fd, reinterpret_cast<sockaddr *>(&addr), &len) != 0) return "tcp peer";
  char host[INET6_ADDRSTRLEN] = {0};
  unsigned port = 0;
  if (addr.ss_family == AF_INET6) {
    auto *a = reinterpret_cast<sockaddr_in6 *>(&addr);
    ::inet_ntop(AF_INET6, &a->sin6_addr, host, sizeof host);
    port = ntohs(a->sin6_port);
    return fmt::format("[{}]:{}", host, port);
  }
  auto *a = reinterpret_cast<sockaddr_in *>(&addr);
  ::inet_ntop(AF_INET, &a->sin_addr, host, sizeof host);
  port = ntohs(a->sin_port);
  return fmt::format("{}:{}", host, port);
}

std::string dir_of(const std::string &path) {
  size_t slash = path.rfind('/');
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

}  // namespace

Server::Server(Options options) : options_(std::move(options)) {}

Server::~Server() {
  {
    std::lock_guard<std::mutex> lock(jobs_mu_);
    stopping_ = true;
  }
  jobs_cv_.notify_all();
  if (request_thread_.joinable()) request_thread_.join();
  if (device_ != nullptr) {
    gk_device_stop(device_);
    gk_device_set_frame_callback(device_, nullptr, nullptr);
    gk_device_set_pose_callback(device_, nullptr, nullptr);
    gk_device_set_link_callback(device_, nullptr, nullptr);
    gk_device_close(device_);
  }
  for (auto &c : clients_)
    if (c->fd >= 0) ::close(c->fd);
  for (auto &l : lingering_) ::close(l.first);
  for (int fd : tcp_fds_) ::close(fd);
  if (unix_fd_ >= 0) {
    ::close(unix_fd_);
    ::unlink(socket_path_.c_str());
  }
  if (epoll_fd_ >= 0) ::close(epoll_fd_);
  if (lock_fd_ >= 0) ::close(lock_fd_);
  if (ring_mem_ != nullptr) {
    // How often the writer's wake was needed (docs/service.md "Figures": the bench reads it).
    logf(LogLevel::info, "the ring: a wake after {} records, none after {} (no reader waiting)",
         ring_wakes_, ring_wakes_skipped_);
    ::munmap(ring_mem_, ring_len_);
  }
  if (ring_fd_ >= 0) ::close(ring_fd_);
}

// The ring for local clients: a sealed memfd (it can neither shrink nor grow, so a mapping never
// faults, and F_SEAL_FUTURE_WRITE leaves our mapping the only writable one: a client cannot map
// it for writing or write() it), laid out by the codec (gk_service_proto_ring.h).
std::string Server::create_ring() {
  if (options_.ring_kib == 0) return "";
  const uint32_t data_bytes = options_.ring_kib * 1024u;
  ring_len_ = gk_svc_ring_size(data_bytes);
  ring_fd_ = ::memfd_create("glovekitd-ring", MFD_CLOEXEC | MFD_ALLOW_SEALING);
  if (ring_fd_ < 0) return std::string("the client ring: memfd_create: ") + std::strerror(errno);
  if (::ftruncate(ring_fd_, static_cast<off_t>(ring_len_)) != 0)
    return std::string("the client ring: ftruncate: ") + std::strerror(errno);
  // Every page allocated and mapped writable now, not on the first pass of the stream threads:
  // there each first touch of a page was a fault (about 1000 records of 1 KiB, the first 5 s
  // of frames, cost 8 to 14 us more each; docs/service.md "Figures").
  void *mem =
      ::mmap(nullptr, ring_len_, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_POPULATE, ring_fd_, 0);
  if (mem == MAP_FAILED) return std::string("the client ring: mmap: ") + std::strerror(errno);
  ring_mem_ = mem;
  std::memset(ring_mem_, 0, ring_len_);
  if (gk_svc_ring_init(&ring_, ring_mem_, ring_len_, data_bytes) != GK_SVC_OK)
    return fmt::format("the client ring: {} KiB is not a ring size", options_.ring_kib);
  if (::fcntl(ring_fd_, F_ADD_SEALS,
              F_SEAL_SHRINK | F_SEAL_GROW | F_SEAL_FUTURE_WRITE | F_SEAL_SEAL) != 0)
    return std::string("the client ring: sealing the memfd: ") + std::strerror(errno);
  logf(LogLevel::info, "local clients may read frames and poses from a {} KiB shared ring",
       options_.ring_kib);
  return "";
}

bool Server::send_welcome_with_ring(Client &c, const uint8_t *bytes, size_t len, int waiters_fd) {
  // Called with c.mu held and nothing queued yet: the WELCOME is the connection's first message,
  // and the descriptors travel with its first byte, the ring's first (what a reader of minor 1
  // or 2 takes; it closes any further one).
  const int fds[2] = {ring_fd_, waiters_fd};
  const size_t n_fds = waiters_fd >= 0 ? 2 : 1;
  iovec iov{const_cast<uint8_t *>(bytes), len};
  alignas(cmsghdr) char control[CMSG_SPACE(2 * sizeof(int))] = {};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = CMSG_SPACE(n_fds * sizeof(int));
  cmsghdr *cm = CMSG_FIRSTHDR(&msg);
  cm->cmsg_level = SOL_SOCKET;
  cm->cmsg_type = SCM_RIGHTS;
  cm->cmsg_len = CMSG_LEN(n_fds * sizeof(int));
  std::memcpy(CMSG_DATA(cm), fds, n_fds * sizeof(int));
  ssize_t n;
  do {
    n = ::sendmsg(c.fd, &msg, MSG_NOSIGNAL | MSG_DONTWAIT);
  } while (n < 0 && errno == EINTR);
  if (n <= 0) return false;
  if (static_cast<size_t>(n) < len)
    c.queue->push(bytes + n, len - static_cast<size_t>(n), OutQueue::Kind::control);
  return true;
}

int Server::create_waiter_page(Client &c) {
  // One page per client, writable by it: what it writes there (any count) is read by the writer
  // as "wake" or "do not", and concerns no other client's reader. Sealed against shrinking and
  // growing (a mapping of it never faults), not against writing: the client announces in it.
  const int fd = ::memfd_create("glovekitd-waiters", MFD_CLOEXEC | MFD_ALLOW_SEALING);
  std::string failed;
  void *mem = MAP_FAILED;
  if (fd < 0) {
    failed = "memfd_create";
  } else if (::ftruncate(fd, GK_SVC_RING_WAITERS_BYTES) != 0) {
    failed = "ftruncate";
  } else if ((mem = ::mmap(nullptr, GK_SVC_RING_WAITERS_BYTES, PROT_READ | PROT_WRITE,
                           MAP_SHARED | MAP_POPULATE, fd, 0)) == MAP_FAILED) {
    failed = "mmap";
  } else if (gk_svc_ring_waiters_init(mem, GK_SVC_RING_WAITERS_BYTES) != GK_SVC_OK ||
             ::fcntl(fd, F_ADD_SEALS, F_SEAL_SHRINK | F_SEAL_GROW | F_SEAL_SEAL) != 0) {
    failed = "sealing";
  }
  if (!failed.empty()) {
    logf(LogLevel::warning, "client {}: its ring waiter page: {}: {}; it reads from its socket",
         c.id, failed, std::strerror(errno));
    if (mem != MAP_FAILED) ::munmap(mem, GK_SVC_RING_WAITERS_BYTES);
    if (fd >= 0) ::close(fd);
    return -1;
  }
  c.ring_waiters = mem;
  std::lock_guard<std::mutex> lock(ring_mu_);
  ring_waiter_pages_.push_back(mem);
  return fd;
}

void Server::drop_waiter_page(Client &c) {
  if (c.ring_waiters == nullptr) return;
  {
    // Out of the writer's list first: no stream thread reads it after this.
    std::lock_guard<std::mutex> lock(ring_mu_);
    ring_waiter_pages_.erase(
        std::remove(ring_waiter_pages_.begin(), ring_waiter_pages_.end(), c.ring_waiters),
        ring_waiter_pages_.end());
  }
  ::munmap(c.ring_waiters, GK_SVC_RING_WAITERS_BYTES);
  c.ring_waiters = nullptr;
}

void Server::ring_publish(gk_side side, gk_svc_stream stream, const uint8_t *bytes, size_t len) {
  // A reader of minor 1 neither passes the wake on nor, waiting untagged, can be told apart:
  // while one is attached, every reader is woken, so that it neither swallows the one wake nor
  // waits for a pass.
  const bool wake_all = ring_old_clients_.load(std::memory_order_relaxed) > 0;
  bool wake = wake_all;
  {
    std::lock_guard<std::mutex> lock(ring_mu_);
    gk_svc_ring_write(&ring_, static_cast<uint8_t>(side), static_cast<uint8_t>(stream),
                      ++ring_seq_[side][stream], bytes, len);
    // Readers of minor 3 announce their futex waits in their waiter pages; read after the write
    // raised `wake` (docs/service-protocol.md "Waking", 8.): a reader that announced itself
    // before is seen here, one that announces itself after sees this record and does not wait.
    // Readers of minor 1 and 2 do not announce: while one is attached, a wake every record.
    if (!wake) {
      wake = options_.ring_always_wake || ring_silent_clients_.load(std::memory_order_relaxed) > 0;
    }
    for (size_t i = 0; !wake && i < ring_waiter_pages_.size(); ++i)
      wake = gk_svc_ring_waiters_count(ring_waiter_pages_[i]) != 0;
    ++(wake ? ring_wakes_ : ring_wakes_skipped_);
  }
  // Readers of minor 2 and 3 pass the wake on (docs/service-protocol.md "Waking"): one system
  // call waking one of them, however many there are.
  if (wake_all) {
    gk_svc_ring_wake_all(&ring_);
  } else if (wake) {
    gk_svc_ring_wake(&ring_);
  }
}

uint64_t Server::ring_head() {
  if (ring_mem_ == nullptr) return 0;
  // Under the ring's lock: every frame and pose written before is below it, none after.
  std::lock_guard<std::mutex> lock(ring_mu_);
  return ring_.head;
}

std::string Server::start(int signal_fd) {
  signal_fd_ = signal_fd;
  socket_path_ = options_.socket_path.empty() ? default_socket_path() : options_.socket_path;
  std::string error;
  if (options_.socket_path.empty()) {
    // The default directory is ours alone; a given --socket's directory is the caller's choice
    // (the peer uid check still applies).
    error = ensure_private_dir(dir_of(socket_path_));
    if (!error.empty()) return error;
  }
  lock_fd_ = take_lock(socket_path_ + ".lock", &error);
  if (lock_fd_ < 0) return error;

  // TCP endpoints and their token before the device: a bad flag fails fast.
  std::vector<std::pair<std::string, unsigned>> endpoints;
  for (const std::string &text : options_.listen) {
    std::string host;
    unsigned port = 0;
    if (!parse_host_port(text, &host, &port))
      return "--listen " + text + ": expected HOST:PORT (e.g. 127.0.0.1:39540)";
    if (!is_loopback_host(host) && !options_.allow_remote)
      return "--listen " + text +
             ": not a loopback address; add --allow-remote to serve the network (clients then "
             "need the token)";
    endpoints.emplace_back(host, port);
  }
  if (!endpoints.empty()) {
    std::filesystem::path token_path;
    if (options_.token_file.empty()) {
      util::ServiceTokenPath found = util::default_service_token_path();
      if (!found.path) return "no token file for --listen: " + found.error + " (or --token-file)";
      token_path = *found.path;
    } else {
      token_path = options_.token_file;
    }
    util::ServiceTokenResult token = util::load_or_create_service_token(token_path);
    if (!token.token) return "token: " + token.error;
    std::memcpy(token_, token.token->data(), sizeof token_);
    have_token_ = true;
    logf(LogLevel::info, "token file {}{}", token_path.string(),
         token.created ? " (created now, mode 0600)" : "");
  }
  if (!options_.vmc_targets.empty()) {
#ifdef GK_HAVE_VMC
    vmc_ = vmc::Sender::create(options_.vmc_targets, &error);
    if (!vmc_) return "--vmc: " + error;
#else
    return "--vmc: this glovekitd was built without liblo (liblo-dev), no VMC output";
#endif
  }

  error = create_ring();
  if (!error.empty()) return error;

  gk_result r = gk_device_open(&device_, options_.device_uri.c_str());
  if (r != GK_OK)
    return "cannot open " + options_.device_uri + ": " + gk_last_error_message() + " (" +
           gk_result_string(r) + ")";
  pose_motion_ = std::make_unique<PoseMotionReader>(device_);

  unix_fd_ = listen_unix(socket_path_, &error);
  if (unix_fd_ < 0) return error;
  std::vector<unsigned> ports;
  for (const auto &[host, port] : endpoints) {
    unsigned bound = 0;
    int fd = listen_tcp(host, port, &bound, &error);
    if (fd < 0) return error;
    tcp_fds_.push_back(fd);
    ports.push_back(bound);
    logf(LogLevel::info, "listening on tcp {}:{} (token required)", host, bound);
  }

  epoll_fd_ = ::epoll_create1(EPOLL_CLOEXEC);
  auto watch = [this](int fd, uint64_t tag) {
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.u64 = tag;
    ::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &ev);
  };
  if (signal_fd_ >= 0) watch(signal_fd_, kTagSignal);
  watch(unix_fd_, kTagUnix);
  for (size_t i = 0; i < tcp_fds_.size(); ++i) watch(tcp_fds_[i], kTagTcpBase + i);

  rate_tokens_ = options_.connect_burst;
  rate_last_ns_ = gk_now_ns();
  request_thread_ = std::thread([this] { request_thread(); });

#ifdef GK_HAVE_VMC
  if (vmc_) {
    for (const vmc::TargetStats &t : vmc_->stats())
      logf(LogLevel::info, "VMC: sending the poses to {}", t.target);
    // VMC needs poses, poses need a pose calibration: without a stored one, the service runs
    // one from the first frame and applies it by itself (as `glovekit stream --vmc` does).
    bool has_pose = false;
    for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
      gk_calibration_info info = GK_CALIBRATION_INFO_INIT;
      if (gk_device_has_side(device_, side) &&
          gk_calibration_get_info(device_, side, &info) == GK_OK && info.has_pose)
        has_pose = true;
    }
    if (!has_pose) {
      r = gk_calibration_start(device_, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH);
      if (r == GK_OK) set_auto_run(GK_CALIBRATION_POSE);
      logf(r == GK_OK ? LogLevel::info : LogLevel::warning,
           "no pose calibration stored: {} (hold the N-pose, then the forward pose)",
           r == GK_OK ? "running one, applied when done" : gk_last_error_message());
    }
  }
#endif
  gk_device_set_frame_callback(device_, frame_trampoline, this);
  gk_device_set_pose_callback(device_, pose_trampoline, this);
  gk_device_set_link_callback(device_, link_trampoline, this);
  r = gk_device_start(device_);
  if (r != GK_OK)
    return "cannot start " + options_.device_uri + ": " + gk_last_error_message() + " (" +
           gk_result_string(r) + ")";
  for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    if (!gk_device_has_side(device_, side)) continue;
    gk_glove_info info = GK_GLOVE_INFO_INIT;
    gk_device_get_glove_info(device_, side, &info);
    logf(LogLevel::info, "{} glove {} at {:.0f} Hz", side == GK_SIDE_LEFT ? "left" : "right",
         info.serial, info.rate_hz);
  }
  logf(LogLevel::info, "serving {} on {} (max {} clients)", options_.device_uri, socket_path_,
       options_.max_clients);
  if (!options_.ready_file.empty()) {
    std::string ready = "ready";
    for (unsigned p : ports) ready += " " + std::to_string(p);
    ready += "\n";
    if (auto failed = files::write_file(options_.ready_file, ready, files::FileMode::Shared))
      return "--ready-file: " + failed->message;
  }
  return "";
}

int Server::run() {
  epoll_event events[64];
  for (;;) {
    int n = ::epoll_wait(epoll_fd_, events, 64, 100);
    if (n < 0 && errno != EINTR) {
      logf(LogLevel::error, "epoll_wait: {}", std::strerror(errno));
      return 1;
    }
    for (int i = 0; i < n; ++i) {
      uint64_t tag = events[i].data.u64;
      if (tag == kTagSignal) {
        signalfd_siginfo info{};
        ssize_t got = ::read(signal_fd_, &info, sizeof info);
        if (got == static_cast<ssize_t>(sizeof info) && info.ssi_signo == SIGHUP) continue;
        logf(LogLevel::info, "{}: shutting down ({} clients)",
             got > 0 ? strsignal(static_cast<int>(info.ssi_signo)) : "signal", clients_.size());
        std::vector<std::shared_ptr<Client>> all;
        {
          std::lock_guard<std::mutex> lock(clients_mu_);
          all = clients_;
        }
        for (auto &c : all) say_bye(c, GK_SVC_BYE_SHUTDOWN, "the service is shutting down");
        return 0;
      }
      if (tag == kTagUnix) {
        accept_ready(unix_fd_, false);
      } else if (tag >= kTagTcpBase && tag < kTagTcpBase + tcp_fds_.size()) {
        accept_ready(tcp_fds_[tag - kTagTcpBase], true);
      } else if ((tag & kTagLinger) == kTagLinger) {
        linger_ready(static_cast<int>(tag & 0xFFFFFFFFu));
      } else if (tag >= kTagClientMin) {
        std::shared_ptr<Client> client;
        {
          std::lock_guard<std::mutex> lock(clients_mu_);
          for (auto &c : clients_)
            if (reinterpret_cast<uint64_t>(c.get()) == tag) client = c;
        }
        if (!client) continue;
        if (events[i].events & (EPOLLOUT | EPOLLERR | EPOLLHUP)) write_ready(client);
        if (events[i].events & (EPOLLIN | EPOLLHUP | EPOLLERR)) read_ready(client);
      }
    }
    expire_handshakes();
    expire_lingering();
  }
}

// A refused connection is not closed at once: the client's HELLO may still be unread, and closing
// a Unix socket with unread input resets it, so the client would see ECONNRESET instead of the
// reason. It half-closes (the REFUSED then EOF), reads and discards until the peer closes or
// kLingerNs pass. A flood beyond kMaxLingering is closed at once (the reason may be lost there).
void Server::linger_close(int fd) {
  ::shutdown(fd, SHUT_WR);
  if (lingering_.size() >= kMaxLingering) {
    ::close(fd);
    return;
  }
  epoll_event ev{};
  ev.events = EPOLLIN | EPOLLRDHUP;
  ev.data.u64 = kTagLinger | static_cast<uint32_t>(fd);
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &ev) != 0) {
    ::close(fd);
    return;
  }
  lingering_.push_back({fd, gk_now_ns() + kLingerNs});
}

void Server::linger_ready(int fd) {
  uint8_t sink[4096];
  ssize_t n;
  while ((n = ::recv(fd, sink, sizeof sink, MSG_DONTWAIT)) > 0) {
  }
  if (n < 0 && (errno == EAGAIN || errno == EINTR)) return;
  auto it = std::find_if(lingering_.begin(), lingering_.end(),
                         [fd](const auto &l) { return l.first == fd; });
  if (it != lingering_.end()) lingering_.erase(it);
  ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, fd, nullptr);
  ::close(fd);
}

void Server::expire_lingering() {
  int64_t now = gk_now_ns();
  while (!lingering_.empty() && lingering_.front().second <= now) {
    ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, lingering_.front().first, nullptr);
    ::close(lingering_.front().first);
    lingering_.pop_front();
  }
}

bool Server::rate_allows() {
  int64_t now = gk_now_ns();
  rate_tokens_ = std::min<double>(
      options_.connect_burst,
      rate_tokens_ + options_.connect_rate_per_s * static_cast<double>(now - rate_last_ns_) * 1e-9);
  rate_last_ns_ = now;
  if (rate_tokens_ < 1.0) return false;
  rate_tokens_ -= 1.0;
  return true;
}

void Server::accept_ready(int listen_fd, bool tcp) {
  for (;;) {
    sockaddr_storage peer{};
    socklen_t peer_len = sizeof peer;
    int fd = ::accept4(listen_fd, reinterpret_cast<sockaddr *>(&peer), &peer_len,
                       SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) {
      if (errno == EMFILE || errno == ENFILE)
        logf(LogLevel::warning, "refused a connection: out of file descriptors ({})",
             std::strerror(errno));
      return;  // EAGAIN: all taken
    }
    auto client = std::make_shared<Client>();
    client->fd = fd;
    client->tcp = tcp;
    client->id = next_client_id_++;
    client->connected_ns = gk_now_ns();
    client->peer = describe_peer(fd, tcp);
    if (!tcp) {
      unsigned uid = 0;
      if (!peer_is_user(fd, static_cast<unsigned>(geteuid()), &uid)) {
        ++refused_total_;
        logf(LogLevel::warning, "refused {}: peer uid {} is not the service's {}", client->peer,
             client->peer == "unix peer" ? std::string("unknown") : std::to_string(uid),
             static_cast<unsigned>(geteuid()));
        send_refusal_now(fd, GK_SVC_REFUSED_PERMISSION, "the service serves only its own user");
        linger_close(fd);
        continue;
      }
    } else {
      int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    }
    if (!rate_allows()) {
      ++refused_total_;
      logf(LogLevel::warning, "refused {}: busy, more than {:.0f} connections per second",
           client->peer, options_.connect_rate_per_s);
      send_refusal_now(fd, GK_SVC_REFUSED_BUSY, "busy: too many connections per second, retry");
      linger_close(fd);
      continue;
    }
    size_t count;
    {
      std::lock_guard<std::mutex> lock(clients_mu_);
      count = clients_.size();
    }
    // Clients in their handshake count too (a few more than --max-clients may be reading their
    // WELCOME or REFUSED); the HELLO is where the limit itself is applied.
    if (count >= options_.max_clients + kHandshakeSlack) {
      ++refused_total_;
      logf(LogLevel::warning, "refused {}: full, {} clients already (--max-clients)", client->peer,
           count);
      send_refusal_now(fd, GK_SVC_REFUSED_FULL,
                       "full: the service already serves " + std::to_string(count) + " clients");
      linger_close(fd);
      continue;
    }
    client->queue = std::make_unique<OutQueue>(size_t{options_.queue_kib} * 1024, 8192);
    client->decoder = std::make_unique<gk_svc_decoder>();
    gk_svc_decoder_init(client->decoder.get(), GK_SVC_ROLE_SERVICE);
    client->message = std::make_unique<gk_svc_message>();
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.u64 = reinterpret_cast<uint64_t>(client.get());
    client->epoll_fd = epoll_fd_;
    ::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &ev);
    {
      std::lock_guard<std::mutex> lock(clients_mu_);
      clients_.push_back(client);
    }
    logf(LogLevel::debug, "client {} connected from {}", client->id, client->peer);
  }
}

void Server::read_ready(const std::shared_ptr<Client> &client) {
  uint8_t buffer[16384];
  for (;;) {
    ssize_t n = ::recv(client->fd, buffer, sizeof buffer, 0);
    if (n == 0) {
      drop_client(client, "closed the connection");
      return;
    }
    if (n < 0) {
      if (errno == EAGAIN || errno == EINTR) return;
      drop_client(client, std::string("read failed: ") + std::strerror(errno));
      return;
    }
    const uint8_t *cursor = buffer;
    size_t left = static_cast<size_t>(n);
    while (left > 0 && !client->closing) {
      gk_svc_error error{};
      gk_svc_next next =
          gk_svc_decoder_next(client->decoder.get(), &cursor, &left, client->message.get(), &error);
      if (next == GK_SVC_NEXT_NONE) break;
      if (next == GK_SVC_NEXT_REFUSED && client->admitted &&
          error.result == GK_SVC_ERR_UNKNOWN_TYPE && error.minor > GK_SVC_VERSION_MINOR) {
        // A type that a newer minor added (docs/service-protocol.md "Versioning": receivers
        // skip it instead of closing); the decoder is in step at the next delimiter.
        logf(LogLevel::debug, "client {}: skipped a message of type 0x{:02x} of minor {}",
             client->id, error.type, error.minor);
        continue;
      }
      if (next == GK_SVC_NEXT_REFUSED) {
        // Anything malformed ends the connection with the reason: before HELLO as REFUSED,
        // after it as BYE (a client that sends bad bytes is broken, and a REQUEST we cannot
        // read has no request id to answer).
        if (!client->admitted) {
          uint32_t reason = error.result == GK_SVC_ERR_VERSION ? GK_SVC_REFUSED_VERSION
                                                               : GK_SVC_REFUSED_MALFORMED;
          std::string text =
              error.result == GK_SVC_ERR_VERSION
                  ? fmt::format(
                        "protocol version {}.{} is not supported: this service speaks "
                        "{}.{}; update the client or the service",
                        error.major, error.minor, GK_SVC_VERSION_MAJOR, GK_SVC_VERSION_MINOR)
                  : "malformed message: " + wire::describe(error);
          refuse(client, reason, text);
        } else {
          say_bye(client, GK_SVC_BYE_PROTOCOL_ERROR, "malformed message: " + wire::describe(error));
        }
        return;
      }
      handle_message(client);
    }
    if (client->closing) return;
  }
}

void Server::write_ready(const std::shared_ptr<Client> &client) {
  bool finished;
  {
    std::lock_guard<std::mutex> lock(client->mu);
    flush_locked(*client);
    finished = client->closing && (client->queue->empty() || client->broken);
    if (client->broken && !client->closing) {
      client->closing = true;
      finished = true;
    }
  }
  if (finished) drop_client(client, client->broken ? "connection broken" : "refused");
}

void Server::flush_locked(Client &c) {
  while (!c.broken && !c.queue->empty()) {
    // Everything queued in one call (a GAP and its frame, a backlog after a stall): each call
    // costs a system call and a wake-up of the client's reader.
    iovec iov[kMaxIov];
    msghdr msg{};
    msg.msg_iov = iov;
    msg.msg_iovlen = c.queue->gather(iov, kMaxIov);
    ssize_t n = ::sendmsg(c.fd, &msg, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) {
        c.broken = true;
        break;
      }
      break;
    }
    c.queue->consume(static_cast<size_t>(n));
  }
  bool want_out = !c.queue->empty() || c.broken;
  if (want_out != c.watching_out && c.fd >= 0) {
    // epoll_ctl is safe from any thread while the loop waits; the loop flushes the rest.
    epoll_event ev{};
    ev.events = EPOLLIN | (want_out ? EPOLLOUT : 0u);
    ev.data.u64 = reinterpret_cast<uint64_t>(&c);
    ::epoll_ctl(c.epoll_fd, EPOLL_CTL_MOD, c.fd, &ev);
    c.watching_out = want_out;
  }
}

bool Server::send_control(Client &c, const uint8_t *bytes, size_t len) {
  std::lock_guard<std::mutex> lock(c.mu);
  if (c.broken) return false;
  if (!c.queue->push(bytes, len, OutQueue::Kind::control)) {
    // Replies and events are never dropped silently: a client that lets even those pile up
    // is cut off (the loop closes it on the EPOLLOUT below).
    logf(LogLevel::warning, "client {} ({}): queue full of unread replies/events; disconnecting",
         c.id, c.name);
    c.broken = true;
  }
  flush_locked(c);
  return !c.broken;
}

void Server::send_stream(Client &c, gk_side side, uint32_t stream, const uint8_t *bytes,
                         size_t len) {
  std::lock_guard<std::mutex> lock(c.mu);
  if (!c.active || c.broken || c.closing || c.ring) return;
  if (stream == GK_SVC_STREAM_FRAMES ? !c.wants_frames(side) : !c.wants_poses(side)) return;
  uint64_t &pending = c.pending_drops[side][stream];
  uint8_t gap[256];
  size_t gap_len = 0;
  if (pending > 0)
    gap_len = wire::encode_gap(side, static_cast<gk_svc_stream>(stream), pending, c.dropped_total,
                               gap, sizeof gap);
  if (!c.queue->admit_stream(len, gap_len)) {
    ++pending;
    ++c.dropped_total;
    return;
  }
  if (gap_len > 0 && c.queue->push(gap, gap_len, OutQueue::Kind::control)) {
    // Told before the next message of the stream, as the protocol says.
    logf(LogLevel::info, "client {} ({}): {} {} {} dropped while it did not read; GAP sent", c.id,
         c.name, pending, side == GK_SIDE_LEFT ? "left" : "right",
         stream == GK_SVC_STREAM_FRAMES ? "frames" : "poses");
    pending = 0;
  }
  if (!c.queue->push(bytes, len, OutQueue::Kind::stream)) {
    ++pending;
    ++c.dropped_total;
  }
  flush_locked(c);
}

void Server::refuse(const std::shared_ptr<Client> &client, uint32_t reason,
                    const std::string &text) {
  ++refused_total_;
  logf(LogLevel::warning, "refused client {} ({}{}{}): {}", client->id, client->peer,
       client->name.empty() ? "" : ", ", client->name, text);
  uint8_t bytes[1024];
  size_t n = wire::encode_refused(reason, text, bytes, sizeof bytes);
  {
    std::lock_guard<std::mutex> lock(client->mu);
    client->closing = true;
    client->active = false;
    client->queue->push(bytes, n, OutQueue::Kind::control);
    flush_locked(*client);
    if (!client->queue->empty() && !client->broken) {
      // The rest goes when the socket drains; ::shutdown(SHUT_RD) stops further input.
      ::shutdown(client->fd, SHUT_RD);
      return;
    }
  }
  drop_client(client, "refused");
}

void Server::drop_client(const std::shared_ptr<Client> &client, const std::string &why) {
  {
    std::lock_guard<std::mutex> lock(clients_mu_);
    auto it = std::find(clients_.begin(), clients_.end(), client);
    if (it == clients_.end()) return;
    clients_.erase(it);
  }
  {
    // After this no callback thread touches the socket (they take the client's lock and see it).
    std::lock_guard<std::mutex> lock(client->mu);
    client->broken = true;
    ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, client->fd, nullptr);
    ::close(client->fd);
    client->fd = -1;
  }
  if (client->admitted) {
    active_clients_.fetch_sub(1, std::memory_order_relaxed);
    if (client->ring) ring_clients_.fetch_sub(1, std::memory_order_relaxed);
    if (!client->ring) socket_stream_clients_.fetch_sub(1, std::memory_order_relaxed);
    if (client->ring && client->minor < 2)
      ring_old_clients_.fetch_sub(1, std::memory_order_relaxed);
    if (client->ring && client->minor < 3)
      ring_silent_clients_.fetch_sub(1, std::memory_order_relaxed);
    drop_waiter_page(*client);
    logf(LogLevel::info, "client {} ({}) left: {}; {} messages dropped for it in all", client->id,
         client->name, why, client->dropped_total);
    broadcast_event(GK_SVC_EVENT_CLIENT_DISCONNECTED, client->id, GK_OK, client->name + ": " + why);
  } else
    logf(LogLevel::debug, "connection {} ({}) closed: {}", client->id, client->peer, why);
}

void Server::expire_handshakes() {
  int64_t now = gk_now_ns();
  std::vector<std::shared_ptr<Client>> late;
  std::vector<std::shared_ptr<Client>> stuck;
  {
    std::lock_guard<std::mutex> lock(clients_mu_);
    for (auto &c : clients_) {
      if (!c->admitted && !c->closing && now - c->connected_ns > options_.hello_timeout_ns)
        late.push_back(c);
      // A refused client that never reads its REFUSED is closed after the same time.
      if (c->closing && now - c->connected_ns > 2 * options_.hello_timeout_ns) stuck.push_back(c);
    }
  }
  for (auto &c : late)
    refuse(c, GK_SVC_REFUSED_MALFORMED,
           fmt::format("no HELLO within {} ms of connecting", options_.hello_timeout_ns / 1000000));
  for (auto &c : stuck) drop_client(c, "did not read its refusal");
}

void Server::broadcast_event(uint32_t kind, uint32_t from_client, int32_t result,
                             const std::string &text) {
  const uint64_t head = ring_head();
  PerMinor event([&](uint8_t minor, uint8_t *out, size_t capacity) {
    return wire::encode_event(kind, from_client, result, text, head, minor, out, capacity);
  });
  std::vector<std::shared_ptr<Client>> all;
  {
    std::lock_guard<std::mutex> lock(clients_mu_);
    all = clients_;
  }
  for (auto &c : all) {
    if (c->id == from_client) continue;
    std::lock_guard<std::mutex> lock(c->mu);
    if (!c->active || c->broken || c->closing || (c->wants & GK_SVC_WANT_EVENTS) == 0) continue;
    const auto [bytes, n] = event.get(c->minor);
    if (n == 0) continue;
    if (!c->queue->push(bytes, n, OutQueue::Kind::control)) c->broken = true;
    flush_locked(*c);
  }
  bool connection =
      kind == GK_SVC_EVENT_CLIENT_CONNECTED || kind == GK_SVC_EVENT_CLIENT_DISCONNECTED;
  logf(connection ? LogLevel::debug : LogLevel::info, "client {}: {} ({})", from_client, text,
       gk_svc_event_kind_string(kind));
}

// --- The device's callbacks (stream threads) ----------------------------------------------------

void Server::on_frame(const gk_frame *frame) {
  frames_in_.fetch_add(1, std::memory_order_relaxed);
  // One encoding per frame, shared by every client (each stream thread has its own buffer).
  // Encoded only when some client is there (the flag is a hint: a client admitted meanwhile
  // gets the next frame).
  if (active_clients_.load(std::memory_order_relaxed) == 0) return;
  thread_local std::vector<uint8_t> bytes(wire::kMaxMessage);
  size_t n = 0;
  if (gk_svc_encode_frame(bytes.data(), bytes.size(), &n, frame) != GK_SVC_OK) return;
  if (ring_clients_.load(std::memory_order_relaxed) > 0)
    ring_publish(frame->side, GK_SVC_STREAM_FRAMES, bytes.data(), n);
  // Ring clients have had the record: no per-client work (nor the list's lock, which the other
  // stream thread and the loop take) unless a client streams over its socket.
  if (socket_stream_clients_.load(std::memory_order_relaxed) == 0) return;
  std::lock_guard<std::mutex> lock(clients_mu_);
  for (auto &c : clients_) send_stream(*c, frame->side, GK_SVC_STREAM_FRAMES, bytes.data(), n);
}

void Server::on_pose(const gk_hand_pose *pose) {
#ifdef GK_HAVE_VMC
  if (vmc_) vmc_->send(*pose);
#endif
  if (active_clients_.load(std::memory_order_relaxed) == 0) {
    pose_motion_->forget(pose->side);  // the next says RESTART
    return;
  }
  thread_local std::vector<uint8_t> bytes(wire::kMaxMessage);
  gk_svc_pose_motion motion;
  pose_motion_->read(*pose, motion);
  size_t n = 0;
  if (gk_svc_encode_pose_motion(bytes.data(), bytes.size(), &n, pose, &motion) != GK_SVC_OK) {
    return;
  }
  if (ring_clients_.load(std::memory_order_relaxed) > 0)
    ring_publish(pose->side, GK_SVC_STREAM_POSES, bytes.data(), n);
  if (socket_stream_clients_.load(std::memory_order_relaxed) == 0) return;
  std::lock_guard<std::mutex> lock(clients_mu_);
  for (auto &c : clients_) send_stream(*c, pose->side, GK_SVC_STREAM_POSES, bytes.data(), n);
}

void Server::on_link(gk_side side, gk_link_state state, const char *message) {
  logf(state == GK_LINK_STATE_DISCONNECTED || state == GK_LINK_STATE_WRONG_GLOVE ? LogLevel::warning
                                                                                 : LogLevel::info,
       "{} glove: {}{}{}", side == GK_SIDE_LEFT ? "left" : "right", gk_link_state_string(state),
       message != nullptr && message[0] != '\0' ? ": " : "", message != nullptr ? message : "");
  const uint64_t head = ring_head();
  PerMinor link([&](uint8_t minor, uint8_t *out, size_t capacity) {
    return wire::encode_link_state(side, state, message, head, minor, out, capacity);
  });
  std::lock_guard<std::mutex> lock(clients_mu_);
  for (auto &c : clients_) {
    std::lock_guard<std::mutex> client_lock(c->mu);
    if (!c->active || c->broken || c->closing) continue;
    const auto [bytes, n] = link.get(c->minor);
    if (n == 0) continue;
    if (!c->queue->push(bytes, n, OutQueue::Kind::control)) c->broken = true;
    flush_locked(*c);
  }
}

}  // namespace gk::service
