// SPDX-License-Identifier: Apache-2.0
// Client: connection, greeting, reader thread, latest values and waiters, callbacks, requests,
// reconnection. The bytes of each message are client_wire.cpp's.
#include "service/client.hpp"

#include <errno.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <filesystem>

#include "service/client_wire.hpp"
#include "util/clock.hpp"
#include "util/error.hpp"
#include "util/log.hpp"

namespace gk::service {
namespace {

constexpr std::size_t kMaxEvents = 64;
constexpr std::int64_t kReadSliceNs = 200'000'000;  // the reader checks for close this often

std::string program_name() {
#ifdef __linux__
  // glibc's name of the program (errno.h, _GNU_SOURCE), e.g. "glovekit": for the service's log.
  return ::program_invocation_short_name != nullptr ? ::program_invocation_short_name : "client";
#else
  return "client";
#endif
}

const char *side_word(gk_side side) { return side == GK_SIDE_RIGHT ? "right" : "left"; }

/// The user's token for a TCP service: ?token_file=, else the per-user file (docs/service.md).
util::ServiceToken read_token(const ServiceUri &uri) {
  std::filesystem::path path;
  if (!uri.token_file.empty()) {
    path = uri.token_file;
  } else {
    const util::ServiceTokenPath found = util::default_service_token_path();
    if (!found.path) {
      util::raise(util::Errc::not_found, "no token file for {}: {}; give ?token_file=PATH",
                  uri.describe(), found.error);
    }
    path = *found.path;
  }
  util::ServiceTokenResult read = util::read_service_token(path);
  if (!read.token) {
    util::raise(util::Errc::permission_denied,
                "the token for {}: {} (copy the service user's token file here, mode 0600, or "
                "give ?token_file=PATH)",
                uri.describe(), read.error);
  }
  return *read.token;
}

}  // namespace

Client::Client(ServiceUri uri) : uri_(std::move(uri)) {}

std::unique_ptr<Client> Client::open(std::string_view text) {
  ServiceUri uri = parse_service_uri(text);
  if (uri.client_name.empty()) uri.client_name = program_name();
  std::unique_ptr<Client> client(new Client(std::move(uri)));
  if (client->uri_.tcp()) client->token_ = read_token(client->uri_);
  Welcome welcome;
  client->socket_ = client->connect_and_greet(welcome);
  client->adopt(welcome);
  client->ring_ = welcome.ring;
  client->connected_ = true;
  client->reader_ = std::thread([c = client.get()] { c->reader_loop(); });
  return client;
}

Client::~Client() {
  closing_ = true;
  {
    std::lock_guard lock(socket_mutex_);
    socket_.shutdown();
  }
  if (reader_.joinable()) reader_.join();
  {
    std::lock_guard lock(calls_mutex_);
    ++connection_;
  }
  replied_.notify_all();
}

Socket Client::connect_and_greet(Welcome &welcome) {
  Socket socket;
  try {
    socket = uri_.tcp() ? Socket::connect_tcp(uri_.host, uri_.port, uri_.timeout_ns)
                        : Socket::connect_unix(uri_.socket_path);
  } catch (const util::Error &e) {
    if (e.code() != util::Errc::not_found) throw;
    if (uri_.tcp()) {
      util::raise(util::Errc::not_found,
                  "{}; is glovekitd running there with --listen {}:{} (docs/service.md)?", e.what(),
                  uri_.host, uri_.port);
    }
    util::raise(util::Errc::not_found,
                "{}; start the service first: `glovekitd --device sim://` (or any device URI), or "
                "`systemctl --user start glovekitd` (docs/service.md)",
                e.what());
  }
  const std::uint32_t caps = !uri_.tcp() && uri_.ring ? GK_SVC_CAP_RING : 0u;
  if (!socket.send_all(wire::hello(uri_.client_name, token_, uri_.glove, caps))) {
    util::raise(util::Errc::io, "{} closed the connection before the greeting", uri_.describe());
  }
  auto reader = std::make_unique<wire::Reader>();
  const std::int64_t deadline = util::now_ns() + uri_.timeout_ns;
  std::vector<std::uint8_t> buffer(64 * 1024);
  // The ring's descriptor, and from a service of minor 3 its waiter page's after it, come with
  // the WELCOME's first byte (SCM_RIGHTS); closed on every way out, mapped (and then closed)
  // only when the WELCOME grants the ring.
  struct Fds {
    std::array<int, 2> fd{-1, -1};  // the ring, the waiter page
    ~Fds() {
      for (int f : fd) Socket::close_descriptor(f);
    }
  } ring_fds;
  for (;;) {
    const std::int64_t left = deadline - util::now_ns();
    if (left <= 0) {
      util::raise(util::Errc::timeout, "{} did not answer the greeting within {} ms",
                  uri_.describe(), uri_.timeout_ns / 1'000'000);
    }
    const long n = socket.receive(buffer, left, ring_fds.fd);
    if (n < 0) {
      util::raise(util::Errc::io, "{} closed the connection during the greeting", uri_.describe());
    }
    if (n == 0) continue;
    if (reader->greet({buffer.data(), static_cast<std::size_t>(n)}, welcome, uri_.describe()) ==
        wire::Greeting::welcomed) {
      keep_chosen_glove(welcome);
      if ((welcome.caps & GK_SVC_CAP_RING) != 0) {
        if ((caps & GK_SVC_CAP_RING) == 0) {
          util::raise(util::Errc::protocol, "{} granted a shared ring this client did not ask for",
                      uri_.describe());
        }
        if (ring_fds.fd[0] < 0) {
          util::raise(util::Errc::protocol,
                      "{} granted the shared ring but sent no descriptor with its WELCOME",
                      uri_.describe());
        }
        std::shared_ptr<gk_svc_ring_reader> ring(new gk_svc_ring_reader{},
                                                 [](gk_svc_ring_reader *r) {
                                                   gk_svc_ring_unmap(r);
                                                   delete r;
                                                 });
        gk_svc_error error{};
        if (gk_svc_ring_map(ring.get(), ring_fds.fd[0], &error) != GK_SVC_OK) {
          util::raise(util::Errc::protocol, "{} sent a shared ring that cannot be used ({} at {})",
                      uri_.describe(), gk_svc_result_string(error.result), error.field);
        }
        // Minor 3: this client announces its futex waits there, and the service wakes only when
        // a reader waits (docs/service-protocol.md "Waking", 8.). Without it such a service
        // would leave this reader to its backstop: refused, as any broken greeting.
        if (welcome.minor >= 3) {
          if (ring_fds.fd[1] < 0) {
            util::raise(util::Errc::protocol,
                        "{} granted the shared ring at protocol 1.{} but sent no waiter page",
                        uri_.describe(), welcome.minor);
          }
          if (gk_svc_ring_waiters_map(ring.get(), ring_fds.fd[1], &error) != GK_SVC_OK) {
            util::raise(util::Errc::protocol,
                        "{} sent a ring waiter page that cannot be used ({} at {})",
                        uri_.describe(), gk_svc_result_string(error.result), error.field);
          }
        }
        welcome.ring = std::move(ring);
      }
      reader_state_ = std::move(reader);
      return socket;
    }
  }
}

void Client::keep_chosen_glove(Welcome &welcome) const {
  const std::string &glove = uri_.glove;
  if (!glove.empty() && glove != "left" && glove != "right") {  // a serial number
    for (int i = 0; i < 2; ++i) {
      if (welcome.present[i] && glove != welcome.info[i].serial) welcome.present[i] = false;
    }
  }
  if (!welcome.present[0] && !welcome.present[1]) {
    util::raise(util::Errc::not_found, "{} has no glove{}{}", uri_.describe(),
                glove.empty() ? "" : " ", glove);
  }
}

void Client::adopt(const Welcome &welcome) {
  client_id_ = welcome.client_id;
  std::array<bool, 2> changed{};
  {
    std::lock_guard lock(mutex_);
    for (int i = 0; i < 2; ++i) {
      SideState &s = sides_[i];
      const bool was_present = s.present;
      s.present = welcome.present[i];
      if (!s.present) continue;
      s.info = welcome.info[i];
      changed[i] = was_present && s.state != welcome.state[i];
      s.state = welcome.state[i];
      s.rebase = true;  // the service's index starts again after its restart
    }
  }
  published_.notify_all();
  for (int i = 0; i < 2; ++i) {
    if (!changed[i]) continue;
    const gk_side side = i == 0 ? GK_SIDE_LEFT : GK_SIDE_RIGHT;
    notify_link(side, welcome.state[i], "connected to the GloveKit service again");
  }
}

void Client::reader_loop() {
  while (!closing_) {
    read_until_lost();
    if (closing_) break;
    // The service went away (restarted, crashed, stopped): try again until it is back or the
    // device is closed. Each side says RECONNECTING once.
    for (int i = 0; i < 2; ++i) {
      bool present = false;
      {
        std::lock_guard lock(mutex_);
        present = sides_[i].present;
        if (present) sides_[i].state = GK_LINK_STATE_RECONNECTING;
      }
      if (present) {
        notify_link(i == 0 ? GK_SIDE_LEFT : GK_SIDE_RIGHT, GK_LINK_STATE_RECONNECTING,
                    "reconnecting to the GloveKit service");
      }
    }
    std::int64_t backoff_ns = 100'000'000;
    while (!closing_) {
      try {
        Welcome welcome;
        Socket socket = connect_and_greet(welcome);
        {
          std::lock_guard lock(socket_mutex_);
          if (closing_) break;
          socket_ = std::move(socket);
        }
        ring_ = welcome.ring;
        connected_ = true;
        util::log_info("service: reconnected to {} as client {}", uri_.describe(),
                       welcome.client_id);
        adopt(welcome);
        break;
      } catch (const std::exception &e) {
        util::log_debug("service: reconnect failed: {}", e.what());
      }
      for (std::int64_t slept = 0; slept < backoff_ns && !closing_; slept += 50'000'000) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
      backoff_ns = std::min<std::int64_t>(backoff_ns * 2, 1'000'000'000);
    }
  }
}

void Client::read_until_lost() {
  std::vector<std::uint8_t> buffer(64 * 1024);
  // Keepalive: a service that hangs, or a network that drops the packets without a reset, leaves
  // the connection open and silent. After a third of keepalive_ns without a message the client
  // sends a PING (a live service's loop answers it at once, even while its glove is away), and
  // after keepalive_ns without one it takes the connection for dead and reconnects.
  const std::int64_t keepalive_ns = uri_.keepalive_ns;
  const std::int64_t ping_after_ns = keepalive_ns / 3;
  const std::int64_t slice_ns =
      keepalive_ns > 0 ? std::min(kReadSliceNs, std::max<std::int64_t>(ping_after_ns, 1'000'000))
                       : kReadSliceNs;
  std::int64_t last_heard_ns = util::now_ns();
  std::int64_t last_ping_ns = 0;
  // Frames and poses from the ring, on their own thread for as long as this connection lasts.
  struct RingThread {
    std::atomic<bool> stop{false};
    std::thread thread;
    ~RingThread() {
      stop = true;
      if (thread.joinable()) thread.join();
    }
  } ring_thread;
  if (ring_) {
    ring_heard_ns_ = last_heard_ns;
    {
      std::lock_guard lock(ring_order_mutex_);
      ring_running_ = true;
      ring_delivered_ = ring_->tail;  // what came before this client attached is not its
    }
    ring_thread.thread =
        std::thread([this, ring = ring_, &stop = ring_thread.stop] { ring_loop(*ring, stop); });
  }
  while (!closing_) {
    const long n = socket_.receive(buffer, slice_ns);
    if (n < 0) {
      if (!closing_) lose_connection("the GloveKit service closed the connection");
      return;
    }
    const std::int64_t now = util::now_ns();
    if (n > 0) {
      last_heard_ns = now;
      reader_state_->dispatch({buffer.data(), static_cast<std::size_t>(n)}, *this);
      continue;
    }
    if (keepalive_ns <= 0) continue;
    if (ring_) last_heard_ns = std::max(last_heard_ns, ring_heard_ns_.load());
    if (now - last_heard_ns >= keepalive_ns) {
      {
        std::lock_guard lock(socket_mutex_);
        socket_.shutdown();  // the service, if it wakes up, sees this client gone
      }
      if (!closing_) {
        lose_connection(fmt::format(
            "the GloveKit service sent nothing for {} ms, not even an answer to a PING (it hangs, "
            "or the network is down)",
            keepalive_ns / 1'000'000));
      }
      return;
    }
    if (now - last_heard_ns >= ping_after_ns && now - last_ping_ns >= ping_after_ns) {
      last_ping_ns = now;
      send(wire::ping(++pings_sent_, now));
    }
  }
}

void Client::ring_loop(gk_svc_ring_reader &ring, const std::atomic<bool> &stop) {
  auto decoder = std::make_unique<gk_svc_decoder>();
  auto message = std::make_unique<gk_svc_message>();
  std::vector<std::uint8_t> bytes(GK_SVC_MAX_FRAME_BYTES);
  const auto corrupt = [&](const std::string &why) {
    util::log_error("service: the shared ring of {} is corrupt ({}); reconnecting", uri_.describe(),
                    why);
    std::lock_guard lock(socket_mutex_);
    socket_.shutdown();  // the reader thread sees the connection end and reconnects
  };
  // The wait after a record is short (GK_SVC_RING_BACKSTOP_NS): another reader stopped between
  // its wake and its pass (docs/service-protocol.md "Waking") then delays this one by at most
  // that; while nothing comes it doubles up to kReadSliceNs, so an idle client wakes 5 times a
  // second, not 100.
  std::int64_t wait_ns = GK_SVC_RING_BACKSTOP_NS;
  // While the frames keep their rhythm the wait sleeps on this thread's own timer until just
  // after the next is due (docs/service-protocol.md "Waking", pacing): without the default
  // 50 us of slack, so that it wakes when it asked to.
  gk_svc_ring_set_timer_slack();
  while (!stop && !closing_) {
    const std::uint32_t seen = gk_svc_ring_wake_word(&ring);
    bool any = false;
    for (;;) {
      std::size_t len = 0;
      gk_svc_ring_record record{};
      gk_svc_error error{};
      const int got = gk_svc_ring_next(&ring, bytes.data(), bytes.size(), &len, &record, &error);
      if (got == GK_SVC_RING_EMPTY) {
        ring_reached(ring.tail);  // also after a lap, which moved the tail to the head
        break;
      }
      if (got < 0) {
        corrupt(fmt::format("{} at {}", gk_svc_result_string(error.result), error.field));
        return;
      }
      ring_heard_ns_ = util::now_ns();
      any = true;
      const gk_side side = record.side == 0 ? GK_SIDE_LEFT : GK_SIDE_RIGHT;
      // What the writer overtook: told as the socket's GAP would (frames; poses follow them).
      if (record.dropped > 0 && record.stream == GK_SVC_STREAM_FRAMES) {
        on_gap(side, record.dropped);
      }
      // One record, one wire frame: a fresh decoder each, so a bad one cannot run into the next.
      gk_svc_decoder_init(decoder.get(), GK_SVC_ROLE_CLIENT);
      const std::uint8_t *p = bytes.data();
      std::size_t left = len;
      const gk_svc_next next = gk_svc_decoder_next(decoder.get(), &p, &left, message.get(), &error);
      const gk_svc_type expected =
          record.stream == GK_SVC_STREAM_FRAMES ? GK_SVC_MSG_FRAME : GK_SVC_MSG_POSE;
      if (next != GK_SVC_NEXT_MESSAGE) {
        corrupt(next == GK_SVC_NEXT_REFUSED
                    ? fmt::format("a record's message: {} at {}",
                                  gk_svc_result_string(error.result), error.field)
                    : std::string("a record without a whole message"));
        return;
      }
      if (message->type != expected) {
        corrupt(fmt::format("a {} record holds {}",
                            record.stream == GK_SVC_STREAM_FRAMES ? "FRAME" : "POSE",
                            gk_svc_type_string(message->type)));
        return;
      }
      const std::uint32_t message_side = expected == GK_SVC_MSG_FRAME
                                             ? static_cast<std::uint32_t>(message->body.frame.side)
                                             : static_cast<std::uint32_t>(message->body.pose.side);
      if (message_side != record.side) {
        corrupt("a record's side is not its message's");
        return;
      }
      if (expected == GK_SVC_MSG_FRAME) {
        on_frame(message->body.frame);
      } else {
        on_pose(message->body.pose, message->minor >= 2 ? &message->pose_motion : nullptr);
      }
      ring_reached(ring.tail);
    }
    wait_ns = any ? GK_SVC_RING_BACKSTOP_NS : std::min(2 * wait_ns, kReadSliceNs);
    // Passes the wake on to the other readers when new records came (the protocol's contract).
    gk_svc_ring_wait(&ring, seen, wait_ns);
  }
}

bool Client::after_ring(std::uint64_t ring_head, std::function<void()> deliver) {
  if (ring_head == 0) return false;
  std::lock_guard lock(ring_order_mutex_);
  // Not kept when no ring thread runs, or when it is past ring_head with nothing kept before
  // (the order of the socket's own messages holds too).
  if (!ring_running_ || (after_ring_.empty() && ring_delivered_ >= ring_head)) return false;
  after_ring_.emplace_back(ring_head, std::move(deliver));
  return true;
}

void Client::ring_reached(std::uint64_t tail) {
  std::vector<std::function<void()>> ready;
  {
    std::lock_guard lock(ring_order_mutex_);
    ring_delivered_ = tail;
    while (!after_ring_.empty() && after_ring_.front().first <= tail) {
      ready.push_back(std::move(after_ring_.front().second));
      after_ring_.pop_front();
    }
  }
  for (auto &deliver : ready) deliver();
}

void Client::ring_ended() {
  std::deque<std::pair<std::uint64_t, std::function<void()>>> left;
  {
    std::lock_guard lock(ring_order_mutex_);
    ring_running_ = false;
    left.swap(after_ring_);
  }
  for (auto &kept : left) kept.second();
}

void Client::lose_connection(const std::string &why) {
  // What the service said before it went comes before the DISCONNECTED below.
  ring_ended();
  connected_ = false;
  util::log_warning("service: {} ({})", why, uri_.describe());
  {
    std::lock_guard lock(calls_mutex_);
    ++connection_;
  }
  replied_.notify_all();
  for (int i = 0; i < 2; ++i) {
    bool present = false;
    {
      std::lock_guard lock(mutex_);
      present = sides_[i].present;
      if (present) sides_[i].state = GK_LINK_STATE_DISCONNECTED;
    }
    if (present)
      notify_link(i == 0 ? GK_SIDE_LEFT : GK_SIDE_RIGHT, GK_LINK_STATE_DISCONNECTED, why);
  }
  published_.notify_all();
}

void Client::notify_link(gk_side side, gk_link_state state, std::string_view message) {
  std::lock_guard lock(callback_mutex_);
  if (link_callback_ == nullptr) return;
  const std::string text(message);
  link_callback_(handle_, side, state, text.c_str(), link_payload_);
}

void Client::start() {
  std::lock_guard lock(mutex_);
  started_ = true;
  for (SideState &s : sides_) {
    s.rebase = true;
    s.last_index = 0;
    s.frames = 0;
  }
}

void Client::stop() {
  std::lock_guard lock(mutex_);
  started_ = false;
  published_.notify_all();
}

bool Client::has_side(gk_side side) const {
  std::lock_guard lock(mutex_);
  return sides_[index_of(side)].present;
}

void Client::glove_info(gk_side side, gk_glove_info &out) const {
  std::lock_guard lock(mutex_);
  out = sides_[index_of(side)].info;
}

gk_link_state Client::link_state(gk_side side) const {
  std::lock_guard lock(mutex_);
  return sides_[index_of(side)].state;
}

bool Client::latest_frame(gk_side side, gk_frame &out) const {
  std::lock_guard lock(mutex_);
  const SideState &s = sides_[index_of(side)];
  if (!s.have_frame) return false;
  out = s.frame;
  return true;
}

gk_result Client::wait_frame(gk_side side, std::uint64_t after_index, std::int64_t timeout_ns,
                             gk_frame &out) const {
  std::unique_lock lock(mutex_);
  const SideState &s = sides_[index_of(side)];
  const auto ready = [&] {
    return (s.have_frame && s.frame.index > after_index) || s.state == GK_LINK_STATE_ENDED;
  };
  if (!ready() && timeout_ns > 0) {
    published_.wait_for(lock, std::chrono::nanoseconds(timeout_ns), ready);
  }
  if (s.have_frame && s.frame.index > after_index) {
    out = s.frame;
    return GK_OK;
  }
  return s.state == GK_LINK_STATE_ENDED ? GK_ERROR_DISCONNECTED : GK_ERROR_TIMEOUT;
}

bool Client::latest_pose(gk_side side, gk_hand_pose &out) const {
  std::lock_guard lock(mutex_);
  const SideState &s = sides_[index_of(side)];
  if (!s.have_pose) return false;
  out = s.pose;
  return true;
}

gk_result Client::wait_pose(gk_side side, std::uint64_t after_index, std::int64_t timeout_ns,
                            gk_hand_pose &out) const {
  std::unique_lock lock(mutex_);
  const SideState &s = sides_[index_of(side)];
  const auto ready = [&] {
    return (s.have_pose && s.pose.index > after_index) || s.state == GK_LINK_STATE_ENDED;
  };
  if (!ready() && timeout_ns > 0) {
    published_.wait_for(lock, std::chrono::nanoseconds(timeout_ns), ready);
  }
  if (s.have_pose && s.pose.index > after_index) {
    out = s.pose;
    return GK_OK;
  }
  return s.state == GK_LINK_STATE_ENDED ? GK_ERROR_DISCONNECTED : GK_ERROR_TIMEOUT;
}

void Client::stats(gk_side side, gk_stats &out) {
  gk_svc_request_args args{};
  args.side = static_cast<std::uint8_t>(side);
  std::optional<gk_stats> asked;
  try {
    const Reply reply = call(GK_SVC_OP_GET_STATS, args);
    if (reply.result == GK_OK && reply.has_payload) asked = reply.body->payload.stats;
  } catch (const util::Error &e) {
    util::log_debug("service: statistics: {}", e.what());
  }
  std::lock_guard lock(mutex_);
  SideState &s = sides_[index_of(side)];
  if (asked) s.service_stats = *asked;
  out = s.service_stats;
  out.struct_size = sizeof out;
  out.side = side;
  out.frames = s.frames;
  out.gaps += s.gaps;
  out.frames_lost += s.frames_dropped;
}

void Client::set_frame_callback(gk_frame_callback callback, void *payload) {
  std::lock_guard lock(callback_mutex_);
  frame_callback_ = callback;
  frame_payload_ = payload;
}

void Client::set_pose_callback(gk_pose_callback callback, void *payload) {
  std::lock_guard lock(callback_mutex_);
  pose_callback_ = callback;
  pose_payload_ = payload;
}

void Client::set_pose_sink(PoseSink sink, void *context) {
  std::lock_guard lock(callback_mutex_);
  pose_sink_ = sink;
  pose_sink_context_ = context;
}

void Client::set_link_callback(gk_link_callback callback, void *payload) {
  std::lock_guard lock(callback_mutex_);
  link_callback_ = callback;
  link_payload_ = payload;
}

void Client::on_frame(const gk_frame &received) {
  if (received.side != GK_SIDE_LEFT && received.side != GK_SIDE_RIGHT) return;
  gk_frame frame = received;
  {
    std::lock_guard lock(mutex_);
    SideState &s = sides_[index_of(frame.side)];
    if (!started_ || !s.present) return;
    if (s.rebase) {
      // Index from 1 at start(), and on after a service restart (whose index starts again).
      s.index_base = frame.index - s.last_index - 1;
      s.rebase = false;
    }
    frame.index -= s.index_base;
    s.last_index = frame.index;
    s.frame = frame;
    s.have_frame = true;
    ++s.frames;
    // A frame shows the link streams, except after ENDED: with the shared ring, frames come on
    // the ring's thread and link states on the socket's, so the source's last frames can be
    // read after the LINK_STATE that says it ended; they must not undo it. (A new stream on this
    // connection is announced by a LINK_STATE of its own.)
    if (s.state != GK_LINK_STATE_STREAMING && s.state != GK_LINK_STATE_ENDED) {
      s.state = GK_LINK_STATE_STREAMING;
    }
  }
  published_.notify_all();
  std::lock_guard lock(callback_mutex_);
  if (frame_callback_ != nullptr) frame_callback_(handle_, &frame, frame_payload_);
}

void Client::on_pose(const gk_hand_pose &received, const gk_svc_pose_motion *motion) {
  if (received.side != GK_SIDE_LEFT && received.side != GK_SIDE_RIGHT) return;
  gk_hand_pose pose = received;
  {
    std::lock_guard lock(mutex_);
    SideState &s = sides_[index_of(pose.side)];
    // A pose follows its frame: one of a frame before start() (or before the service restarted)
    // has no index on this client's count.
    if (!started_ || !s.present || s.rebase || pose.index <= s.index_base) return;
    pose.index -= s.index_base;
    s.pose = pose;
    s.have_pose = true;
  }
  published_.notify_all();
  std::lock_guard lock(callback_mutex_);
  if (pose_sink_ != nullptr) pose_sink_(pose_sink_context_, pose, motion);
  if (pose_callback_ != nullptr) pose_callback_(handle_, &pose, pose_payload_);
}

void Client::on_link_state(gk_side side, gk_link_state state, std::string_view message,
                           std::uint64_t ring_head) {
  if (after_ring(ring_head, [this, side, state, text = std::string(message)] {
        on_link_state(side, state, text);
      })) {
    return;
  }
  {
    std::lock_guard lock(mutex_);
    SideState &s = sides_[index_of(side)];
    if (!s.present || s.state == state) return;
    s.state = state;
  }
  published_.notify_all();
  notify_link(side, state, message);
}

void Client::on_gap(gk_side side, std::uint64_t frames_dropped) {
  std::lock_guard lock(mutex_);
  SideState &s = sides_[index_of(side)];
  ++s.gaps;
  s.frames_dropped += frames_dropped;
  util::log_warning(
      "service: {} glove: the service dropped {} frames for this client (it read "
      "too slowly)",
      side_word(side), frames_dropped);
}

void Client::on_event(const Event &event, std::uint64_t ring_head) {
  if (after_ring(ring_head, [this, event] { on_event(event); })) return;
  // Through the library's log: a program learns what another program did to the shared gloves.
  util::log_info("service: {} by {}{}{}{}", gk_svc_event_kind_string(event.kind),
                 event.client_id == GK_SVC_CLIENT_ID_SERVICE
                     ? std::string("the service")
                     : fmt::format("client {}", event.client_id),
                 event.result == GK_OK ? "" : fmt::format(" ({})", gk_result_string(event.result)),
                 event.text.empty() ? "" : ": ", event.text);
  std::lock_guard lock(mutex_);
  events_.push_back(event);
  if (events_.size() > kMaxEvents) events_.erase(events_.begin());
}

std::vector<Event> Client::events() const {
  std::lock_guard lock(mutex_);
  return events_;
}

void Client::on_reply(std::uint32_t request_id, Reply reply) {
  {
    std::lock_guard lock(calls_mutex_);
    const auto it = replies_.find(request_id);
    if (it == replies_.end() || it->second) return;  // a reply to a call that timed out
    it->second = std::make_unique<Reply>(std::move(reply));
  }
  replied_.notify_all();
}

bool Client::send(std::span<const std::uint8_t> bytes) {
  std::lock_guard lock(socket_mutex_);
  return connected_ && socket_.send_all(bytes);
}

void Client::on_bye(std::string_view text) {
  util::log_info("service: {} closes the connection: {}", uri_.describe(), text);
}

Reply Client::call(std::uint16_t operation, const gk_svc_request_args &args,
                   std::int64_t extra_timeout_ns) {
  std::unique_lock lock(calls_mutex_);
  if (!connected_) {
    util::raise(util::Errc::disconnected, "{} is not connected (restarting?); try again",
                uri_.describe());
  }
  const std::uint32_t id = next_request_id_++;
  const std::uint64_t connection = connection_;
  replies_[id] = nullptr;
  lock.unlock();
  const bool sent = send(wire::request(id, operation, args));
  lock.lock();
  const auto done = [&] { return replies_[id] != nullptr || connection_ != connection; };
  if (sent) {
    replied_.wait_for(lock, std::chrono::nanoseconds(uri_.timeout_ns + extra_timeout_ns), done);
  }
  std::unique_ptr<Reply> reply = std::move(replies_[id]);
  replies_.erase(id);
  if (reply && reply->body && reply->body->op != operation) {
    // The payload is decoded by the REPLY's operation: another one's would be read as this
    // call's out-struct (docs/service-protocol.md: REPLY.op is the REQUEST's).
    util::raise(util::Errc::protocol, "{} answered {} with a REPLY of {}", uri_.describe(),
                gk_svc_op_string(operation), gk_svc_op_string(reply->body->op));
  }
  if (reply) return std::move(*reply);
  if (!sent || connection_ != connection) {
    util::raise(util::Errc::disconnected, "{} went away before it answered", uri_.describe());
  }
  util::raise(util::Errc::timeout, "{} did not answer {} within {} ms", uri_.describe(),
              gk_svc_op_string(operation), (uri_.timeout_ns + extra_timeout_ns) / 1'000'000);
}

}  // namespace gk::service
