// SPDX-License-Identifier: Apache-2.0
// glovekitd end to end (docs/service.md): a real service process on the simulator with its
// realistic sensor errors, real sockets, clients written on the service protocol codec.
#include <grp.h>
#include <gtest/gtest.h>
#include <linux/futex.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <thread>

#include "service/service_harness.hpp"
#include "util/service_token.hpp"

namespace gk::test {
namespace {

const std::string kGlovekitd = GK_GLOVEKITD_PATH;

// What one client saw of the frame stream, per side.
struct Seen {
  std::map<uint64_t, gk_frame> frames[2];
  uint64_t gaps = 0;
  uint64_t gap_dropped[2] = {0, 0};
  // Frames whose index does not follow the previous one of the side plus the drops announced by
  // the GAPs between them: each is a frame lost without being told.
  uint64_t unannounced[2] = {0, 0};
  uint64_t last_index[2] = {0, 0};
  uint64_t announced_since[2] = {0, 0};
  std::vector<gk_svc_message> others;

  void take(const gk_svc_message &m) {
    if (m.type == GK_SVC_MSG_FRAME) {
      int s = m.body.frame.side;
      uint64_t index = m.body.frame.index;
      if (last_index[s] != 0 && index != last_index[s] + 1 + announced_since[s]) ++unannounced[s];
      last_index[s] = index;
      announced_since[s] = 0;
      frames[s][index] = m.body.frame;
    } else if (m.type == GK_SVC_MSG_GAP) {
      ++gaps;
      if (m.body.gap.stream == GK_SVC_STREAM_FRAMES) {
        gap_dropped[m.body.gap.side] += m.body.gap.dropped;
        announced_since[m.body.gap.side] += m.body.gap.dropped;
      }
    } else {
      others.push_back(m);
    }
  }
};

// Reads for @p seconds on its own thread.
std::thread reader(TestClient &client, Seen &seen, double seconds) {
  return std::thread([&client, &seen, seconds] {
    auto m = std::make_unique<gk_svc_message>();
    int64_t end = gk_now_ns() + static_cast<int64_t>(seconds * 1e9);
    while (gk_now_ns() < end)
      if (client.next(m.get(), 0.2)) seen.take(*m);
  });
}

bool same_frame(const gk_frame &a, const gk_frame &b) {
  return a.side == b.side && a.index == b.index && a.sequence == b.sequence &&
         a.unit_count == b.unit_count && a.device_time_us == b.device_time_us && a.t_ns == b.t_ns &&
         a.received_ns == b.received_ns && std::memcmp(a.units, b.units, sizeof a.units) == 0;
}

std::unique_ptr<TestClient> welcomed(const ServiceProcess &service, const char *name,
                                     uint32_t wants = GK_SVC_WANT_ALL, int rcvbuf = 0) {
  auto c = TestClient::connect_unix(service.socket_path(), rcvbuf);
  if (!c || !c->hello(wants, GK_SVC_SIDES_ALL, nullptr, name)) return nullptr;
  return c;
}

// Retries until a client is welcomed: after a client leaves or a flood, the service frees the
// place or refills its connect budget in its own time.
bool welcomed_within(const ServiceProcess &service, const char *name, double seconds) {
  int64_t end = gk_now_ns() + static_cast<int64_t>(seconds * 1e9);
  while (gk_now_ns() < end) {
    if (welcomed(service, name)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

TEST(Service, TwoClientsGetTheSameFrames) {
  ServiceProcess service(kGlovekitd, {"--device", "sim://"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto a = welcomed(service, "a");
  auto b = welcomed(service, "b");
  ASSERT_TRUE(a && b) << service.log();
  EXPECT_EQ(a->welcome.side[GK_SIDE_LEFT].present, 1);
  EXPECT_EQ(a->welcome.side[GK_SIDE_RIGHT].present, 1);
  EXPECT_NE(a->welcome.client_id, b->welcome.client_id);
  EXPECT_STREQ(a->welcome.device_uri, "sim://");
  Seen seen_a, seen_b;
  std::thread ta = reader(*a, seen_a, 1.2), tb = reader(*b, seen_b, 1.2);
  ta.join();
  tb.join();
  for (int s = 0; s < 2; ++s) {
    ASSERT_GT(seen_a.frames[s].size(), 50u);
    ASSERT_GT(seen_b.frames[s].size(), 50u);
    // The range both saw: every frame in it reached both, with every field equal.
    uint64_t first = std::max(seen_a.frames[s].begin()->first, seen_b.frames[s].begin()->first);
    uint64_t last = std::min(seen_a.frames[s].rbegin()->first, seen_b.frames[s].rbegin()->first);
    ASSERT_GT(last, first + 50);
    for (uint64_t i = first; i <= last; ++i) {
      ASSERT_TRUE(seen_a.frames[s].count(i) && seen_b.frames[s].count(i)) << "index " << i;
      EXPECT_TRUE(same_frame(seen_a.frames[s][i], seen_b.frames[s][i])) << "index " << i;
    }
    EXPECT_EQ(seen_a.unannounced[s], 0u);
    EXPECT_EQ(seen_b.unannounced[s], 0u);
  }
  EXPECT_EQ(seen_a.gaps + seen_b.gaps, 0u);
}

TEST(Service, AClientOfAnotherUserIsRefusedPermissionOthersStream) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to run a client as another user";
  ServiceProcess service(kGlovekitd, {"--device", "sim://"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto own = welcomed(service, "own", GK_SVC_WANT_FRAMES);
  ASSERT_TRUE(own) << service.log();
  // The socket opened to everyone (a careless --socket directory): only SO_PEERCRED is left.
  ASSERT_EQ(::chmod(service.dir().c_str(), 0755), 0);
  ASSERT_EQ(::chmod(service.socket_path().c_str(), 0666), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    constexpr unsigned kNobody = 65534;
    if (::setgroups(0, nullptr) != 0 || ::setresgid(kNobody, kNobody, kNobody) != 0 ||
        ::setresuid(kNobody, kNobody, kNobody) != 0)
      ::_exit(2);
    auto c = TestClient::connect_unix(service.socket_path());
    if (!c) ::_exit(3);
    const bool welcomed_anyway = c->hello(GK_SVC_WANT_ALL, GK_SVC_SIDES_ALL, nullptr, "intruder");
    ::_exit(!welcomed_anyway && c->was_refused && c->refused.reason == GK_SVC_REFUSED_PERMISSION
                ? 0
                : 4);
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status)) << status;
  EXPECT_EQ(WEXITSTATUS(status), 0) << "2: could not become nobody, 3: no connection, 4: not "
                                       "refused PERMISSION\n"
                                    << service.log();
  EXPECT_NE(service.log().find("peer uid 65534 is not the service's 0"), std::string::npos)
      << service.log();
  // The service's own user streams on.
  auto m = std::make_unique<gk_svc_message>();
  bool frame = false;
  for (int i = 0; i < 50 && !frame; ++i)
    frame = own->next(m.get(), 0.2) && m->type == GK_SVC_MSG_FRAME;
  EXPECT_TRUE(frame);
}

TEST(Service, StalledClientGetsGapOthersLoseNothing) {
  // A small queue and a faster glove so that a 2 s stall overflows the queue and the socket.
  ServiceProcess service(kGlovekitd, {"--device", "sim://?rate=200", "--queue-kib", "64"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto reading = welcomed(service, "reader");
  auto stalled = welcomed(service, "stalled", GK_SVC_WANT_ALL, 4096);
  ASSERT_TRUE(reading && stalled) << service.log();
  Seen seen_reading, seen_stalled;
  std::thread t = reader(*reading, seen_reading, 3.5);
  std::this_thread::sleep_for(std::chrono::seconds(2));  // the stall: nothing read
  std::thread ts = reader(*stalled, seen_stalled, 1.3);
  t.join();
  ts.join();
  for (int s = 0; s < 2; ++s) {
    // The reader lost nothing: every index, in order, no GAP.
    const auto &f = seen_reading.frames[s];
    ASSERT_GT(f.size(), 500u);
    EXPECT_EQ(f.rbegin()->first - f.begin()->first + 1, f.size()) << "side " << s;
    EXPECT_EQ(seen_reading.unannounced[s], 0u);
    // The stalled one was told of every frame it lost, with the exact count.
    EXPECT_GT(seen_stalled.gap_dropped[s], 0u) << "side " << s;
    EXPECT_EQ(seen_stalled.unannounced[s], 0u) << "side " << s;
  }
  EXPECT_EQ(seen_reading.gaps, 0u);
  EXPECT_NE(service.log().find("GAP sent"), std::string::npos) << service.log();
}

// ---- the shared ring (protocol minor 1, docs/service-protocol.md "The ring") ---------------

// Reads FRAME/POSE/GAP from the ring (or the socket, without one) for @p seconds.
std::thread stream_reader(TestClient &client, Seen &seen, double seconds) {
  return std::thread([&client, &seen, seconds] {
    auto m = std::make_unique<gk_svc_message>();
    int64_t end = gk_now_ns() + static_cast<int64_t>(seconds * 1e9);
    while (gk_now_ns() < end)
      if (client.next_stream(m.get(), 0.2)) seen.take(*m);
  });
}

std::unique_ptr<TestClient> ring_client(const ServiceProcess &service, const char *name) {
  auto c = TestClient::connect_unix(service.socket_path());
  if (!c || !c->hello(GK_SVC_WANT_ALL, GK_SVC_SIDES_ALL, nullptr, name, GK_SVC_CAP_RING))
    return nullptr;
  return c;
}

// A ring client of @p minor (the harness's reader of that minor: 1 and 2 do not announce their
// waits, 3 does in its waiter page).
std::unique_ptr<TestClient> ring_client_of_minor(const ServiceProcess &service, uint8_t minor,
                                                 const char *name) {
  auto c = TestClient::connect_unix(service.socket_path());
  if (!c) return nullptr;
  c->minor = minor;
  if (!c->hello(GK_SVC_WANT_ALL, GK_SVC_SIDES_ALL, nullptr, name, GK_SVC_CAP_RING)) return nullptr;
  return c;
}

// Frames on the socket within @p seconds (a ring client must have none there).
int socket_frames(TestClient &c, double seconds) {
  auto m = std::make_unique<gk_svc_message>();
  int frames = 0;
  int64_t end = gk_now_ns() + static_cast<int64_t>(seconds * 1e9);
  while (gk_now_ns() < end)
    if (c.next(m.get(), 0.05) && (m->type == GK_SVC_MSG_FRAME || m->type == GK_SVC_MSG_POSE))
      ++frames;
  return frames;
}

TEST(ServiceRing, RingAndSocketClientsGetTheSameFramesBitForBit) {
  ServiceProcess service(kGlovekitd, {"--device", "sim://"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto ring = ring_client(service, "ring");
  auto sock = welcomed(service, "socket");
  ASSERT_TRUE(ring && sock) << service.log();
  EXPECT_EQ(ring->welcome.caps, GK_SVC_CAP_RING);
  ASSERT_TRUE(ring->has_ring()) << ring->ring_error.field;
  EXPECT_EQ(sock->welcome.caps, 0u);  // it did not ask
  EXPECT_FALSE(sock->has_ring());
  EXPECT_TRUE(sock->received_fds.empty());
  Seen seen_ring, seen_sock;
  std::thread tr = stream_reader(*ring, seen_ring, 1.2), ts = reader(*sock, seen_sock, 1.2);
  tr.join();
  ts.join();
  for (int s = 0; s < 2; ++s) {
    ASSERT_GT(seen_ring.frames[s].size(), 50u) << service.log();
    ASSERT_GT(seen_sock.frames[s].size(), 50u);
    uint64_t first =
        std::max(seen_ring.frames[s].begin()->first, seen_sock.frames[s].begin()->first);
    uint64_t last =
        std::min(seen_ring.frames[s].rbegin()->first, seen_sock.frames[s].rbegin()->first);
    ASSERT_GT(last, first + 50);
    for (uint64_t i = first; i <= last; ++i) {
      ASSERT_TRUE(seen_ring.frames[s].count(i) && seen_sock.frames[s].count(i)) << "index " << i;
      EXPECT_TRUE(same_frame(seen_ring.frames[s][i], seen_sock.frames[s][i])) << "index " << i;
    }
    EXPECT_EQ(seen_ring.unannounced[s], 0u);
  }
  EXPECT_EQ(seen_ring.gaps, 0u);
  // The ring client's streams come only through the ring; its socket still carries the rest
  // (a REQUEST's REPLY).
  EXPECT_EQ(socket_frames(*ring, 0.3), 0);
  gk_svc_request_args args{};
  args.side = GK_SIDE_LEFT;
  gk_svc_reply reply{};
  ASSERT_TRUE(ring->request(GK_SVC_OP_GET_GLOVE_INFO, args, &reply));
  EXPECT_EQ(reply.result, GK_OK);
  EXPECT_NE(service.log().find("welcomed (shared ring)"), std::string::npos) << service.log();
}

TEST(ServiceRing, AClientOfMinorZeroStreamsOverItsSocket) {
  ServiceProcess service(kGlovekitd, {"--device", "sim://"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto c = TestClient::connect_unix(service.socket_path());
  ASSERT_TRUE(c);
  // HELLO exactly as a 1.0 client writes it: minor 0, no caps field.
  auto hello = std::make_unique<gk_svc_message>();
  hello->type = GK_SVC_MSG_HELLO;
  hello->body.hello.wants = GK_SVC_WANT_FRAMES;
  hello->body.hello.sides = GK_SVC_SIDES_ALL;
  std::strcpy(hello->body.hello.client_name, "old client");
  std::vector<uint8_t> packet(GK_SVC_MAX_PACKET_BYTES);
  size_t len = 0;
  ASSERT_EQ(gk_svc_serialize(packet.data(), packet.size(), &len, hello.get()), GK_SVC_OK);
  packet.resize(len - 4);  // without caps
  packet[1] = 0;
  ASSERT_TRUE(c->send_bytes(frame_packet(packet).data(), frame_packet(packet).size()));
  auto m = std::make_unique<gk_svc_message>();
  ASSERT_TRUE(c->next(m.get(), 5.0));
  ASSERT_EQ(m->type, GK_SVC_MSG_WELCOME) << gk_svc_result_string(c->last_error.result);
  // A 1.0 decoder ignores the caps field a 1.1 service appends (minor newer than its own).
  EXPECT_EQ(m->minor, GK_SVC_VERSION_MINOR);
  EXPECT_EQ(m->body.welcome.caps, 0u);
  EXPECT_TRUE(c->received_fds.empty());
  EXPECT_GT(socket_frames(*c, 0.5), 50);
}

TEST(ServiceVersion, AClientOfMinorOneGetsLinkStateAndEventWithoutRingHead) {
  // ring_head (LINK_STATE, EVENT) is minor 2's: a client whose HELLO said 1.1 (0.12.0's) gets
  // both in minor 1, which ends before it; a packet of minor 1 with a byte more would not decode
  // (only a newer minor may append). A client of minor 2 or later on the ring gets the ring's
  // head, in its own minor.
  ServiceProcess service(kGlovekitd, {"--device", "sim://?frames=150"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto old = TestClient::connect_unix(service.socket_path());
  ASSERT_TRUE(old);
  old->minor = 1;
  ASSERT_TRUE(old->hello(GK_SVC_WANT_ALL, GK_SVC_SIDES_ALL, nullptr, "1.1", GK_SVC_CAP_RING));
  ASSERT_TRUE(old->has_ring()) << service.log();
  auto current = ring_client(service, "current");  // an EVENT (client connected) for the old one
  ASSERT_TRUE(current && current->has_ring()) << service.log();
  for (TestClient *c : {old.get(), current.get()}) {
    const uint8_t minor = c == old.get() ? 1 : GK_SVC_VERSION_MINOR;
    auto m = std::make_unique<gk_svc_message>();
    int ended = 0, events = 0;
    while (ended < 2 && c->next(m.get(), 5.0)) {
      if (m->type == GK_SVC_MSG_LINK_STATE) {
        EXPECT_EQ(m->minor, minor);
        if (minor == 1) {
          EXPECT_EQ(m->body.link_state.ring_head, 0u);
        } else {
          EXPECT_GT(m->body.link_state.ring_head, 0u);
        }
        ended += m->body.link_state.state == GK_LINK_STATE_ENDED ? 1 : 0;
      } else if (m->type == GK_SVC_MSG_EVENT) {
        EXPECT_EQ(m->minor, minor);
        if (minor == 1) {
          EXPECT_EQ(m->body.event.ring_head, 0u);
        }
        ++events;
      }
    }
    EXPECT_EQ(ended, 2) << "minor " << int{minor} << ": "
                        << gk_svc_result_string(c->last_error.result) << " at "
                        << (c->last_error.field != nullptr ? c->last_error.field : "");
    if (minor == 1) {
      EXPECT_GE(events, 1);
    }
  }
}

TEST(ServiceRing, AMinorOneRingReaderAmongNewOnesDelaysNoOne) {
  // A 1.1 ring reader passes no wake on and has no backstop: while it is attached the service
  // wakes every reader (docs/service-protocol.md "Waking"), so that it neither swallows the one
  // wake of a record nor keeps the others waiting for their backstop. Each gets every frame of
  // both sides, in order, no GAP, and at 100 Hz at least 95 in a second.
  ServiceProcess service(kGlovekitd, {"--device", "sim://?rate=100"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto old = TestClient::connect_unix(service.socket_path());
  ASSERT_TRUE(old);
  old->minor = 1;
  ASSERT_TRUE(old->hello(GK_SVC_WANT_ALL, GK_SVC_SIDES_ALL, nullptr, "1.1", GK_SVC_CAP_RING));
  ASSERT_TRUE(old->has_ring()) << service.log();
  std::vector<std::unique_ptr<TestClient>> readers;
  readers.push_back(std::move(old));
  for (const char *name : {"a", "b"}) {
    readers.push_back(ring_client(service, name));
    ASSERT_TRUE(readers.back() && readers.back()->has_ring()) << service.log();
  }
  Seen seen[3];
  std::vector<std::thread> threads;
  for (int i = 0; i < 3; ++i) threads.push_back(stream_reader(*readers[i], seen[i], 1.0));
  for (auto &t : threads) t.join();
  for (int i = 0; i < 3; ++i) {
    for (int s = 0; s < 2; ++s) {
      const auto &f = seen[i].frames[s];
      ASSERT_GE(f.size(), 95u) << "reader " << i << " side " << s;
      EXPECT_EQ(f.rbegin()->first - f.begin()->first + 1, f.size())
          << "reader " << i << " side " << s;
      EXPECT_EQ(seen[i].unannounced[s], 0u) << "reader " << i << " side " << s;
    }
    EXPECT_EQ(seen[i].gaps, 0u) << "reader " << i;
  }
  EXPECT_EQ(readers[0]->ring().passes, 0u);  // the old one passed nothing on
}

// Of @p probes waits on @p c's mapped ring, how many a wake of every waiter ended: each waits
// tagged as if it had seen the value after the current one (docs/service-protocol.md "Waking"),
// which the writer's wake-one and the readers' passes exclude until the word has moved twice, so
// a probe that wakes with the word moved once was woken by FUTEX_BITSET_MATCH_ANY. The wake-one
// path gives exactly 0.
int probes_woken_by_a_wake_of_all(TestClient &c, int probes) {
  constexpr size_t kWakeOffset = 32;  // the ring header's `wake` (gk_service_proto_ring.h)
  const auto *word = reinterpret_cast<const uint32_t *>(c.ring().mem + kWakeOffset);
  int woken = 0;
  for (int i = 0; i < probes; ++i) {
    const uint32_t seen = gk_svc_ring_wake_word(&c.ring());
    timespec deadline{};
    clock_gettime(CLOCK_MONOTONIC, &deadline);
    deadline.tv_sec += 1;
    const long r = ::syscall(SYS_futex, word, FUTEX_WAIT_BITSET, seen, &deadline, nullptr,
                             1u << ((seen + 1u) % 32u));
    if (r == 0 && gk_svc_ring_wake_word(&c.ring()) == seen + 1u) ++woken;
  }
  return woken;
}

TEST(ServiceRing, TheServiceWakesEveryReaderWhileOneOfMinorOneIsAttached) {
  // Wake-one while every ring reader is 1.2 (a 1.2 reader, which does not announce its waits,
  // keeps the wake after every record); every waiter while a 1.1 one is attached; wake-one
  // again once it has left.
  ServiceProcess service(kGlovekitd, {"--device", "sim://?rate=100"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto current = ring_client_of_minor(service, 2, "1.2");
  ASSERT_TRUE(current && current->has_ring()) << service.log();
  constexpr int kProbes = 40;
  EXPECT_EQ(probes_woken_by_a_wake_of_all(*current, kProbes), 0);
  auto old = TestClient::connect_unix(service.socket_path());
  ASSERT_TRUE(old);
  old->minor = 1;
  ASSERT_TRUE(old->hello(GK_SVC_WANT_ALL, GK_SVC_SIDES_ALL, nullptr, "1.1", GK_SVC_CAP_RING));
  ASSERT_TRUE(old->has_ring()) << service.log();
  Seen seen_old;
  std::thread reading = stream_reader(*old, seen_old, 0.5);
  const int woken_with_old = probes_woken_by_a_wake_of_all(*current, kProbes);
  reading.join();
  EXPECT_GE(woken_with_old, kProbes / 4) << "of " << kProbes;
  EXPECT_GT(seen_old.frames[0].size(), 0u);
  old.reset();  // it leaves: once the service has seen it go, wake-one again
  auto m = std::make_unique<gk_svc_message>();
  bool left = false;
  while (!left && current->next(m.get(), 5.0))
    left = m->type == GK_SVC_MSG_EVENT && m->body.event.kind == GK_SVC_EVENT_CLIENT_DISCONNECTED;
  ASSERT_TRUE(left) << service.log();
  EXPECT_EQ(probes_woken_by_a_wake_of_all(*current, kProbes), 0);
}

// Of @p probes futex waits on @p c's mapped ring, as a reader's (tagged with the value seen)
// but announced nowhere, how many a wake ended within 50 ms. Nobody else passes wakes on here,
// so a wake is the writer's: records come every 2.5 ms, so a writer that wakes after each
// reaches nearly every probe, one that skips the wake none.
int probes_woken_by_the_writer(TestClient &c, int probes) {
  constexpr size_t kWakeOffset = 32;  // the ring header's `wake` (gk_service_proto_ring.h)
  const auto *word = reinterpret_cast<const uint32_t *>(c.ring().mem + kWakeOffset);
  int woken = 0;
  for (int i = 0; i < probes; ++i) {
    const uint32_t seen = gk_svc_ring_wake_word(&c.ring());
    timespec deadline{};
    clock_gettime(CLOCK_MONOTONIC, &deadline);
    deadline.tv_nsec += 50'000'000;
    if (deadline.tv_nsec >= 1'000'000'000) {
      deadline.tv_nsec -= 1'000'000'000;
      ++deadline.tv_sec;
    }
    if (::syscall(SYS_futex, word, FUTEX_WAIT_BITSET, seen, &deadline, nullptr,
                  1u << (seen % 32u)) == 0)
      ++woken;
  }
  return woken;
}

TEST(ServiceRing, TheServiceWakesOnlyForAnnouncedWaitsWhileEveryReaderIsOfMinorThree) {
  // Minor 3 (docs/service-protocol.md "Waking", 8.): with only readers that announce their
  // waits attached, a record whose pages all say 0 goes without a wake; a page that says
  // otherwise gets a wake each record; a reader of minor 2, which does not announce, gets a wake
  // each record while it is attached; and --ring-always-wake wakes each record regardless.
  ServiceProcess service(kGlovekitd, {"--device", "sim://?rate=100"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto current = ring_client_of_minor(service, GK_SVC_VERSION_MINOR, "1.3");
  ASSERT_TRUE(current && current->has_ring()) << service.log();
  ASSERT_NE(current->ring().waiters_mem, nullptr) << current->ring_error.field;
  constexpr int kProbes = 20;
  EXPECT_EQ(probes_woken_by_the_writer(*current, kProbes), 0);
  auto *waiting = reinterpret_cast<std::atomic<uint32_t> *>(current->ring().waiters_mem + 16);
  waiting->store(1);  // as a reader on the futex would say
  EXPECT_GE(probes_woken_by_the_writer(*current, kProbes), kProbes * 3 / 4);
  waiting->store(0);
  EXPECT_EQ(probes_woken_by_the_writer(*current, kProbes), 0);
  {
    auto silent = ring_client_of_minor(service, 2, "1.2");
    ASSERT_TRUE(silent && silent->has_ring()) << service.log();
    EXPECT_EQ(silent->ring().waiters_mem, nullptr);  // a minor-2 client gets no page
    EXPECT_TRUE(silent->received_fds.empty());
    EXPECT_GE(probes_woken_by_the_writer(*current, kProbes), kProbes * 3 / 4);
  }
  auto m = std::make_unique<gk_svc_message>();
  bool left = false;
  while (!left && current->next(m.get(), 5.0))
    left = m->type == GK_SVC_MSG_EVENT && m->body.event.kind == GK_SVC_EVENT_CLIENT_DISCONNECTED;
  ASSERT_TRUE(left) << service.log();
  EXPECT_EQ(probes_woken_by_the_writer(*current, kProbes), 0);
  current.reset();
  ServiceProcess always(kGlovekitd, {"--device", "sim://?rate=100", "--ring-always-wake"});
  ASSERT_TRUE(always.ready()) << always.log();
  auto c = ring_client_of_minor(always, GK_SVC_VERSION_MINOR, "1.3");
  ASSERT_TRUE(c && c->has_ring() && c->ring().waiters_mem != nullptr) << always.log();
  EXPECT_GE(probes_woken_by_the_writer(*c, kProbes), kProbes * 3 / 4);
}

// Every frame of both sides, in order, no GAP, at least @p at_least a side.
void expect_every_frame(const Seen &seen, size_t at_least, const std::string &who) {
  for (int s = 0; s < 2; ++s) {
    const auto &f = seen.frames[s];
    ASSERT_GE(f.size(), at_least) << who << " side " << s;
    EXPECT_EQ(f.rbegin()->first - f.begin()->first + 1, f.size()) << who << " side " << s;
    EXPECT_EQ(seen.unannounced[s], 0u) << who << " side " << s;
  }
  EXPECT_EQ(seen.gaps, 0u) << who;
}

TEST(ServiceRing, ReadersOfMinorsOneTwoAndThreeTogetherGetEveryFrame) {
  // 1.1 (waits untagged, passes nothing), 1.2 (passes, does not announce) and two 1.3 readers
  // (announce) on one ring: each gets every frame; then the 1.3 readers alone, whose records
  // mostly go without a wake, still get every frame. The service counts the records it woke
  // for and those it did not (logged when it stops).
  ServiceProcess service(kGlovekitd, {"--device", "sim://?rate=100"});
  ASSERT_TRUE(service.ready()) << service.log();
  std::vector<std::unique_ptr<TestClient>> readers;
  const uint8_t minors[] = {1, 2, GK_SVC_VERSION_MINOR, GK_SVC_VERSION_MINOR};
  for (uint8_t minor : minors) {
    readers.push_back(ring_client_of_minor(service, minor, "mixed"));
    ASSERT_TRUE(readers.back() && readers.back()->has_ring()) << service.log();
    EXPECT_EQ(readers.back()->ring().waiters_mem != nullptr, minor >= 3) << int{minor};
  }
  {
    Seen seen[4];
    std::vector<std::thread> threads;
    for (int i = 0; i < 4; ++i) threads.push_back(stream_reader(*readers[i], seen[i], 1.0));
    for (auto &t : threads) t.join();
    for (int i = 0; i < 4; ++i)
      expect_every_frame(seen[i], 95, "minor " + std::to_string(minors[i]));
  }
  readers[0].reset();
  readers[1].reset();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the service sees them go
  {
    Seen seen[2];
    std::vector<std::thread> threads;
    for (int i = 0; i < 2; ++i) threads.push_back(stream_reader(*readers[2 + i], seen[i], 1.5));
    for (auto &t : threads) t.join();
    for (int i = 0; i < 2; ++i) expect_every_frame(seen[i], 140, "1.3 alone " + std::to_string(i));
    for (int i = 0; i < 2; ++i) EXPECT_GT(readers[2 + i]->ring().announced, 0u);
  }
  readers.clear();
  ASSERT_EQ(service.stop(), 0);
  const std::string log = service.log();
  const size_t at = log.find("the ring: a wake after ");
  ASSERT_NE(at, std::string::npos) << log;
  unsigned long long woke = 0, skipped = 0;
  ASSERT_EQ(std::sscanf(log.c_str() + at, "the ring: a wake after %llu records, none after %llu",
                        &woke, &skipped),
            2)
      << log.substr(at);
  EXPECT_GT(woke, 0u);
  EXPECT_GT(skipped, 0u);
}

TEST(ServiceRing, GarbageInAClientsWaiterPageCostsTheOthersNoFrame) {
  // A client that writes anything into its waiter page, all the time (docs/service-protocol.md
  // "Waking", 8.): the service reads a count and wakes or not, nothing else; two honest 1.3
  // readers get every frame, in order, no GAP; the hostile one loses nothing either (at worst it
  // reads at its own backstop); the service stays up.
  ServiceProcess service(kGlovekitd, {"--device", "sim://?rate=100"});
  ASSERT_TRUE(service.ready()) << service.log();
  std::vector<std::unique_ptr<TestClient>> readers;
  for (const char *name : {"hostile", "a", "b"}) {
    readers.push_back(ring_client_of_minor(service, GK_SVC_VERSION_MINOR, name));
    ASSERT_TRUE(readers.back() && readers.back()->has_ring() &&
                readers.back()->ring().waiters_mem != nullptr)
        << service.log();
  }
  std::atomic<bool> done{false};
  std::thread scribbler([&] {
    std::mt19937 random(22);
    uint8_t *page = readers[0]->ring().waiters_mem;
    while (!done) {
      // Anywhere in the page, the header too (the service never reads it), and the count.
      const size_t at = random() % 2 == 0 ? 16 : (random() % (GK_SVC_RING_WAITERS_BYTES / 4)) * 4;
      const uint32_t v = random() % 3 == 0 ? 0u : static_cast<uint32_t>(random());
      reinterpret_cast<std::atomic<uint32_t> *>(page + at)->store(v, std::memory_order_relaxed);
      if (random() % 16 == 0) std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
  });
  Seen seen[3];
  std::vector<std::thread> threads;
  for (int i = 0; i < 3; ++i) threads.push_back(stream_reader(*readers[i], seen[i], 1.5));
  for (auto &t : threads) t.join();
  done = true;
  scribbler.join();
  for (int i = 0; i < 3; ++i) expect_every_frame(seen[i], 140, i == 0 ? "hostile" : "honest");
  EXPECT_TRUE(ring_client_of_minor(service, GK_SVC_VERSION_MINOR, "after")) << service.log();
}

TEST(ServiceRing, NoRingOverTcpOrFromAServiceWithout) {
  // --ring-kib 0: a local client asking for the ring streams over its socket.
  {
    ServiceProcess service(kGlovekitd, {"--device", "sim://", "--ring-kib", "0"});
    ASSERT_TRUE(service.ready()) << service.log();
    auto c = ring_client(service, "asks");
    ASSERT_TRUE(c) << service.log();
    EXPECT_EQ(c->welcome.caps, 0u);
    EXPECT_FALSE(c->has_ring());
    EXPECT_TRUE(c->received_fds.empty());
    EXPECT_GT(socket_frames(*c, 0.5), 50);
  }
  // TCP: never offered (no descriptors cross a network).
  std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("gk_service_ring_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::string token_file = (dir / "service.token").string();
  ServiceProcess service(
      kGlovekitd, {"--device", "sim://", "--listen", "127.0.0.1:0", "--token-file", token_file});
  ASSERT_TRUE(service.ready()) << service.log();
  auto token = util::read_service_token(token_file);
  ASSERT_TRUE(token.token) << token.error;
  auto c = TestClient::connect_tcp(service.tcp_ports()[0]);
  ASSERT_TRUE(c);
  ASSERT_TRUE(
      c->hello(GK_SVC_WANT_FRAMES, GK_SVC_SIDES_ALL, token.token->data(), "tcp", GK_SVC_CAP_RING));
  EXPECT_EQ(c->welcome.caps, 0u);
  EXPECT_GT(socket_frames(*c, 0.5), 50);
  std::filesystem::remove_all(dir);
}

TEST(ServiceRing, AStalledRingReaderIsToldItsGapOthersLoseNothing) {
  // The smallest ring (64 KiB, about 60 frames) and a faster glove: a 2 s stall is lapped.
  ServiceProcess service(kGlovekitd, {"--device", "sim://?rate=200", "--ring-kib", "64"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto reading = ring_client(service, "reader");
  auto stalled = ring_client(service, "stalled");
  ASSERT_TRUE(reading && stalled && reading->has_ring() && stalled->has_ring()) << service.log();
  Seen seen_reading, seen_stalled;
  std::thread t = stream_reader(*reading, seen_reading, 3.5);
  std::this_thread::sleep_for(std::chrono::seconds(2));  // the stall: nothing read
  std::thread ts = stream_reader(*stalled, seen_stalled, 1.3);
  t.join();
  ts.join();
  for (int s = 0; s < 2; ++s) {
    const auto &f = seen_reading.frames[s];
    ASSERT_GT(f.size(), 500u);
    EXPECT_EQ(f.rbegin()->first - f.begin()->first + 1, f.size()) << "side " << s;
    EXPECT_EQ(seen_reading.unannounced[s], 0u);
    // Told of what it lost by the stream counts, the exact number, and streaming again.
    EXPECT_GT(seen_stalled.gap_dropped[s], 300u) << "side " << s;
    EXPECT_EQ(seen_stalled.unannounced[s], 0u) << "side " << s;
    EXPECT_GT(seen_stalled.frames[s].size(), 100u) << "side " << s;
  }
  EXPECT_EQ(seen_reading.gaps, 0u);
}

TEST(ServiceRing, AStoppedOrSwallowingRingReaderCostsTheOthersNoFrame) {
  // The service wakes one ring reader a record and the readers pass the wake on
  // (docs/service-protocol.md "Waking"). Against it: a reader in another process stopped and
  // continued at random points (between a wake and its pass, at times) and finally stopped for
  // good, and a reader that never passes a wake on (the worst a stopped one can do, each time).
  // The three others get every frame of both sides, in order, told of no gap.
  ServiceProcess service(kGlovekitd, {"--device", "sim://?rate=200"});
  ASSERT_TRUE(service.ready()) << service.log();
  int ready_pipe[2];
  ASSERT_EQ(::pipe(ready_pipe), 0);
  const pid_t stopped = ::fork();  // before this process has threads
  ASSERT_GE(stopped, 0);
  if (stopped == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlives the test
    ::close(ready_pipe[0]);
    auto c = ring_client(service, "stopped");
    if (!c || !c->has_ring()) ::_exit(1);
    auto m = std::make_unique<gk_svc_message>();
    bool told = false;
    for (;;) {
      if (!c->next_stream(m.get(), 0.2) || told) continue;
      told = ::write(ready_pipe[1], "r", 1) == 1;
    }
  }
  struct Reap {
    pid_t pid;
    ~Reap() {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  } reap{stopped};
  ::close(ready_pipe[1]);
  char byte = 0;
  ASSERT_EQ(::read(ready_pipe[0], &byte, 1), 1) << service.log();  // it reads the ring
  ::close(ready_pipe[0]);
  auto swallower = ring_client(service, "swallower");
  ASSERT_TRUE(swallower && swallower->has_ring());
  swallower->ring().pass_wakes = 0;
  std::vector<std::unique_ptr<TestClient>> readers;
  for (const char *name : {"a", "b", "c"}) {
    readers.push_back(ring_client(service, name));
    ASSERT_TRUE(readers.back() && readers.back()->has_ring()) << service.log();
  }
  Seen seen[3], seen_swallower;
  std::vector<std::thread> threads;
  for (int i = 0; i < 3; ++i) threads.push_back(stream_reader(*readers[i], seen[i], 2.5));
  threads.push_back(stream_reader(*swallower, seen_swallower, 2.5));
  std::mt19937 random(22);
  for (int i = 0; i < 60; ++i) {
    ::kill(stopped, SIGSTOP);
    std::this_thread::sleep_for(std::chrono::microseconds(random() % 15000));
    ::kill(stopped, SIGCONT);
    std::this_thread::sleep_for(std::chrono::microseconds(random() % 5000));
  }
  ::kill(stopped, SIGSTOP);  // and stays stopped until the others are done
  for (auto &t : threads) t.join();
  for (int i = 0; i < 3; ++i) {
    for (int s = 0; s < 2; ++s) {
      const auto &f = seen[i].frames[s];
      ASSERT_GT(f.size(), 300u) << "reader " << i << " side " << s;
      EXPECT_EQ(f.rbegin()->first - f.begin()->first + 1, f.size())
          << "reader " << i << " side " << s;
      EXPECT_EQ(seen[i].unannounced[s], 0u) << "reader " << i << " side " << s;
    }
    EXPECT_EQ(seen[i].gaps, 0u) << "reader " << i;
  }
  EXPECT_EQ(swallower->ring().passes, 0u);
}

TEST(Service, MalformedBytesAreRefusedAndDisturbNothing) {
  ServiceProcess service(kGlovekitd, {"--device", "sim://"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto reading = welcomed(service, "reader");
  ASSERT_TRUE(reading);
  Seen seen;
  std::thread t = reader(*reading, seen, 1.5);

  // Bytes that are no frame before any HELLO: REFUSED MALFORMED, then closed.
  auto bad = TestClient::connect_unix(service.socket_path());
  ASSERT_TRUE(bad);
  const uint8_t garbage[] = {0x00, 0x05, 'j', 'u', 'n', 'k', 0x13, 0x37, 0x00};
  ASSERT_TRUE(bad->send_bytes(garbage, sizeof garbage));
  auto m = std::make_unique<gk_svc_message>();
  ASSERT_TRUE(bad->next(m.get(), 3.0));
  ASSERT_EQ(m->type, GK_SVC_MSG_REFUSED);
  EXPECT_EQ(m->body.refused.reason, GK_SVC_REFUSED_MALFORMED);
  EXPECT_NE(std::string(m->body.refused.text).find("malformed"), std::string::npos);
  EXPECT_TRUE(bad->closed_within(3.0));

  // A valid message that is not HELLO first: refused.
  auto early = TestClient::connect_unix(service.socket_path());
  ASSERT_TRUE(early);
  gk_svc_message ping{};
  ping.type = GK_SVC_MSG_PING;
  ASSERT_TRUE(early->send(ping));
  ASSERT_TRUE(early->next(m.get(), 3.0));
  ASSERT_EQ(m->type, GK_SVC_MSG_REFUSED);
  EXPECT_NE(std::string(m->body.refused.text).find("HELLO"), std::string::npos);

  // Garbage after a WELCOME: BYE PROTOCOL_ERROR with the reason, then closed.
  auto later = welcomed(service, "later", 0);
  ASSERT_TRUE(later);
  ASSERT_TRUE(later->send_bytes(garbage, sizeof garbage));
  bool bye = false;
  while (later->next(m.get(), 3.0))
    if (m->type == GK_SVC_MSG_BYE) {
      bye = true;
      EXPECT_EQ(m->body.bye.reason, GK_SVC_BYE_PROTOCOL_ERROR);
      break;
    }
  EXPECT_TRUE(bye);

  t.join();
  for (int s = 0; s < 2; ++s) {
    const auto &f = seen.frames[s];
    ASSERT_GT(f.size(), 100u);
    EXPECT_EQ(f.rbegin()->first - f.begin()->first + 1, f.size());
  }
  std::string log = service.log();
  EXPECT_NE(log.find("refused client"), std::string::npos) << log;
  EXPECT_NE(log.find("malformed message"), std::string::npos) << log;
  EXPECT_NE(log.find("the first message must be HELLO"), std::string::npos) << log;
}

TEST(Service, FutureMajorVersionIsRefusedWithTheReason) {
  ServiceProcess service(kGlovekitd, {"--device", "sim://"});
  ASSERT_TRUE(service.ready()) << service.log();
  // A HELLO of our version, re-framed with major + 1 in its header.
  gk_svc_message hello{};
  hello.type = GK_SVC_MSG_HELLO;
  hello.body.hello.wants = GK_SVC_WANT_FRAMES;
  hello.body.hello.sides = GK_SVC_SIDES_ALL;
  std::vector<uint8_t> packet(GK_SVC_MAX_PACKET_BYTES);
  size_t len = 0;
  ASSERT_EQ(gk_svc_serialize(packet.data(), packet.size(), &len, &hello), GK_SVC_OK);
  packet.resize(len);
  packet[0] = GK_SVC_VERSION_MAJOR + 1;
  auto c = TestClient::connect_unix(service.socket_path());
  ASSERT_TRUE(c);
  std::vector<uint8_t> wire = frame_packet(packet);
  ASSERT_TRUE(c->send_bytes(wire.data(), wire.size()));
  auto m = std::make_unique<gk_svc_message>();
  ASSERT_TRUE(c->next(m.get(), 3.0));
  ASSERT_EQ(m->type, GK_SVC_MSG_REFUSED);
  EXPECT_EQ(m->body.refused.reason, GK_SVC_REFUSED_VERSION);
  std::string expected = std::to_string(GK_SVC_VERSION_MAJOR + 1) + ".";
  EXPECT_NE(std::string(m->body.refused.text).find(expected), std::string::npos)
      << m->body.refused.text;
  EXPECT_TRUE(c->closed_within(3.0));
  EXPECT_NE(service.log().find("is not supported"), std::string::npos) << service.log();
  // The service goes on serving.
  EXPECT_TRUE(welcomed(service, "after"));
}

TEST(Service, TcpNeedsTheTokenAndNeverLogsIt) {
  std::filesystem::path token_dir =
      std::filesystem::temp_directory_path() / ("gk_service_token_" + std::to_string(::getpid()));
  std::filesystem::remove_all(token_dir);
  std::filesystem::create_directories(token_dir);
  std::string token_file = (token_dir / "service.token").string();
  ServiceProcess service(
      kGlovekitd, {"--device", "sim://", "--listen", "127.0.0.1:0", "--token-file", token_file});
  ASSERT_TRUE(service.ready()) << service.log();
  ASSERT_EQ(service.tcp_ports().size(), 1u);
  unsigned port = service.tcp_ports()[0];
  struct stat st {};
  ASSERT_EQ(::stat(token_file.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  auto token = util::read_service_token(token_file);
  ASSERT_TRUE(token.token) << token.error;

  auto none = TestClient::connect_tcp(port);
  ASSERT_TRUE(none);
  EXPECT_FALSE(none->hello(GK_SVC_WANT_FRAMES, GK_SVC_SIDES_ALL, nullptr));
  ASSERT_TRUE(none->was_refused);
  EXPECT_EQ(none->refused.reason, GK_SVC_REFUSED_TOKEN);

  util::ServiceToken wrong = *token.token;
  wrong[31] ^= 0x01;
  auto bad = TestClient::connect_tcp(port);
  ASSERT_TRUE(bad);
  EXPECT_FALSE(bad->hello(GK_SVC_WANT_FRAMES, GK_SVC_SIDES_ALL, wrong.data()));
  ASSERT_TRUE(bad->was_refused);
  EXPECT_EQ(bad->refused.reason, GK_SVC_REFUSED_TOKEN);
  EXPECT_TRUE(bad->closed_within(3.0));

  auto good = TestClient::connect_tcp(port);
  ASSERT_TRUE(good);
  ASSERT_TRUE(good->hello(GK_SVC_WANT_FRAMES, GK_SVC_SIDES_ALL, token.token->data()))
      << good->refused.text;
  auto m = std::make_unique<gk_svc_message>();
  bool frame = false;
  for (int i = 0; i < 50 && !frame; ++i)
    frame = good->next(m.get(), 1.0) && m->type == GK_SVC_MSG_FRAME;
  EXPECT_TRUE(frame);

  std::string log = service.log();
  EXPECT_NE(log.find("no token"), std::string::npos) << log;
  EXPECT_NE(log.find("wrong token"), std::string::npos) << log;
  // Neither the token nor the wrong one, in hex either case, anywhere in the log.
  for (const auto &t : {*token.token, wrong}) {
    std::string hex = util::service_token_hex(t);
    EXPECT_EQ(log.find(hex.substr(0, 16)), std::string::npos);
    std::string upper = hex;
    for (char &ch : upper) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    EXPECT_EQ(log.find(upper.substr(0, 16)), std::string::npos);
  }
  service.stop();
  std::filesystem::remove_all(token_dir);
}

TEST(Service, ListenRefusesNonLoopbackWithoutAllowRemote) {
  ServiceProcess service(kGlovekitd, {"--device", "sim://", "--listen", "0.0.0.0:0"});
  EXPECT_FALSE(service.ready());
  EXPECT_EQ(service.wait_exit(5.0), 1);
  EXPECT_NE(service.log().find("--allow-remote"), std::string::npos) << service.log();
}

TEST(Service, BadFlagsAreRefusedAtStart) {
  ServiceProcess bad_vmc(kGlovekitd, {"--device", "sim://", "--vmc", "no-port-here"});
  EXPECT_FALSE(bad_vmc.ready());
  EXPECT_EQ(bad_vmc.wait_exit(5.0), 1);
  EXPECT_NE(bad_vmc.log().find("--vmc"), std::string::npos) << bad_vmc.log();
  ServiceProcess bad_device(kGlovekitd, {"--device", "sim://?no_such_key=1"});
  EXPECT_FALSE(bad_device.ready());
  EXPECT_EQ(bad_device.wait_exit(5.0), 1);
  EXPECT_NE(bad_device.log().find("no_such_key"), std::string::npos) << bad_device.log();
}

TEST(Service, TooManyClientsAreRefusedOthersKeepStreaming) {
  ServiceProcess service(kGlovekitd, {"--device", "sim://", "--max-clients", "2"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto a = welcomed(service, "a", GK_SVC_WANT_FRAMES);
  auto b = welcomed(service, "b", GK_SVC_WANT_FRAMES);
  ASSERT_TRUE(a && b);
  auto c = TestClient::connect_unix(service.socket_path());
  ASSERT_TRUE(c);
  EXPECT_FALSE(c->hello());
  ASSERT_TRUE(c->was_refused);
  EXPECT_EQ(c->refused.reason, GK_SVC_REFUSED_FULL);
  EXPECT_NE(std::string(c->refused.text).find("full"), std::string::npos);
  Seen seen_a, seen_b;
  std::thread ta = reader(*a, seen_a, 0.5), tb = reader(*b, seen_b, 0.5);
  ta.join();
  tb.join();
  for (int s = 0; s < 2; ++s) {
    EXPECT_GT(seen_a.frames[s].size(), 20u);
    EXPECT_GT(seen_b.frames[s].size(), 20u);
    EXPECT_EQ(seen_a.unannounced[s] + seen_b.unannounced[s], 0u);
  }
  EXPECT_NE(service.log().find("full"), std::string::npos);
  // A place freed is a place again.
  a.reset();
  EXPECT_TRUE(welcomed_within(service, "c", 3.0)) << service.log();
}

TEST(Service, ConnectFloodIsRefusedCleanly) {
  // The sustained rate at its lowest, so that the flood outruns it however fast the service
  // answers: at the default 50 a second a ThreadSanitizer build (about 90 ms a welcomed
  // connection on a loaded machine) admitted every one of the 1000 and refused none as busy.
  ServiceProcess service(kGlovekitd, {"--device", "sim://", "--connect-rate", "1"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto reading = welcomed(service, "reader", GK_SVC_WANT_FRAMES);
  ASSERT_TRUE(reading);
  Seen seen;
  std::thread t = reader(*reading, seen, 2.0);
  // 1000 connections as fast as they go (about a second here), each saying HELLO: most are
  // refused as busy (past the burst of 32), and every one gets an answer (WELCOME or REFUSED),
  // none is left hanging.
  int refused_busy = 0, answered = 0;
  for (int i = 0; i < 1000; ++i) {
    auto c = TestClient::connect_unix(service.socket_path());
    if (!c) continue;
    bool welcome = c->hello(0, GK_SVC_SIDES_ALL, nullptr, "flood");
    if (welcome || c->was_refused) ++answered;
    if (c->was_refused && c->refused.reason == GK_SVC_REFUSED_BUSY) ++refused_busy;
  }
  t.join();
  EXPECT_GT(refused_busy, 500);
  EXPECT_EQ(answered, 1000);
  for (int s = 0; s < 2; ++s) {
    const auto &f = seen.frames[s];
    ASSERT_GT(f.size(), 100u);
    EXPECT_EQ(f.rbegin()->first - f.begin()->first + 1, f.size());
  }
  EXPECT_EQ(seen.gaps, 0u);
  EXPECT_NE(service.log().find("busy"), std::string::npos);
  EXPECT_TRUE(welcomed_within(service, "after the flood", 3.0));
}

TEST(Service, RequestsRunOnTheDeviceAndOthersHearTheEvent) {
  ServiceProcess service(kGlovekitd, {"--device", "sim://"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto a = welcomed(service, "a", GK_SVC_WANT_EVENTS);
  auto b = welcomed(service, "b", GK_SVC_WANT_EVENTS);
  ASSERT_TRUE(a && b);
  gk_svc_request_args args{};
  auto reply = std::make_unique<gk_svc_reply>();
  args.side = GK_SIDE_RIGHT;
  ASSERT_TRUE(a->request(GK_SVC_OP_GET_GLOVE_INFO, args, reply.get()));
  EXPECT_EQ(reply->result, GK_OK);
  ASSERT_EQ(reply->has_payload, 1);
  EXPECT_EQ(reply->payload.glove_info.side, GK_SIDE_RIGHT);
  EXPECT_GT(std::strlen(reply->payload.glove_info.serial), 0u);
  // A refused call: its gk_result and the library's message.
  ASSERT_TRUE(a->request(GK_SVC_OP_CALIB_FINISH, args, reply.get()));
  EXPECT_EQ(reply->result, GK_ERROR_BAD_STATE);
  EXPECT_GT(std::strlen(reply->message), 0u);
  // A change: done, and the other client is told who did what.
  args.convention = GK_ANGLE_CONVENTION_ANATOMICAL;
  ASSERT_TRUE(a->request(GK_SVC_OP_SET_ANGLE_CONVENTION, args, reply.get()));
  EXPECT_EQ(reply->result, GK_OK) << reply->message;
  ASSERT_TRUE(a->request(GK_SVC_OP_GET_ANGLE_CONVENTION, args, reply.get()));
  EXPECT_EQ(reply->payload.value, static_cast<uint32_t>(GK_ANGLE_CONVENTION_ANATOMICAL));
  auto m = std::make_unique<gk_svc_message>();
  bool heard = false;
  while (!heard && b->next(m.get(), 3.0))
    heard = m->type == GK_SVC_MSG_EVENT && m->body.event.kind == GK_SVC_EVENT_SETTING_CHANGED;
  ASSERT_TRUE(heard);
  EXPECT_EQ(m->body.event.client_id, a->welcome.client_id);
  EXPECT_NE(std::string(m->body.event.text).find("anatomical"), std::string::npos);
  // The one who made the change is not told of it as an event.
  for (const auto &s : a->skipped)
    EXPECT_FALSE(s.type == GK_SVC_MSG_EVENT && s.body.event.kind == GK_SVC_EVENT_SETTING_CHANGED);
}

TEST(Service, LinkStatesAreForwarded) {
  ServiceProcess service(kGlovekitd, {"--device", "sim://?frames=150"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto c = welcomed(service, "c", GK_SVC_WANT_FRAMES);
  ASSERT_TRUE(c);
  auto m = std::make_unique<gk_svc_message>();
  int ended = 0;
  while (ended < 2 && c->next(m.get(), 5.0))
    if (m->type == GK_SVC_MSG_LINK_STATE && m->body.link_state.state == GK_LINK_STATE_ENDED)
      ++ended;
  EXPECT_EQ(ended, 2);
  // The service stays up after its source ended.
  EXPECT_TRUE(welcomed(service, "d"));
}

TEST(Service, SigtermSaysByeAndCleansUp) {
  ServiceProcess service(kGlovekitd, {"--device", "sim://"});
  ASSERT_TRUE(service.ready()) << service.log();
  auto c = welcomed(service, "c", GK_SVC_WANT_FRAMES);
  ASSERT_TRUE(c);
  ::kill(service.pid(), SIGTERM);
  auto m = std::make_unique<gk_svc_message>();
  bool bye = false;
  while (!bye && c->next(m.get(), 5.0))
    bye = m->type == GK_SVC_MSG_BYE && m->body.bye.reason == GK_SVC_BYE_SHUTDOWN;
  EXPECT_TRUE(bye);
  EXPECT_EQ(service.wait_exit(10.0), 0) << service.log();
  EXPECT_FALSE(std::filesystem::exists(service.socket_path()));
}

TEST(Service, OneServicePerSocket) {
  ServiceProcess first(kGlovekitd, {"--device", "sim://"});
  ASSERT_TRUE(first.ready()) << first.log();
  ServiceProcess second(kGlovekitd, {"--device", "sim://", "--socket", first.socket_path()});
  EXPECT_FALSE(second.ready());
  EXPECT_EQ(second.wait_exit(5.0), 1);
  EXPECT_NE(second.log().find("another glovekitd is running"), std::string::npos) << second.log();
  // The first is untouched.
  EXPECT_TRUE(welcomed(first, "still there"));
}

TEST(Service, ALockPathThatIsNotARegularFileIsRefused) {
  char dir_template[] = "/tmp/gksvc-lock-XXXXXX";
  ASSERT_NE(::mkdtemp(dir_template), nullptr);
  const std::string socket = std::string(dir_template) + "/service.sock";
  ASSERT_EQ(::mkfifo((socket + ".lock").c_str(), 0600), 0);
  ServiceProcess service(kGlovekitd, {"--device", "sim://", "--socket", socket});
  EXPECT_FALSE(service.ready());
  EXPECT_EQ(service.wait_exit(5.0), 1);
  EXPECT_NE(service.log().find("is not a regular file"), std::string::npos) << service.log();
  std::filesystem::remove_all(dir_template);
}

}  // namespace
}  // namespace gk::test
