// SPDX-License-Identifier: Apache-2.0
// Disconnect and reconnect through a real pseudo-terminal and the C API (issue 7 item 4): the
// simulated glove's controller on the pty master, the port opened through a symlink (the way a
// udev rule names a glove's port), the glove switched off (master closed), the port removed
// (symlink gone) and brought back with the same glove or another one.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <fmt/format.h>

#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "support/thread_count.hpp"
#include "transport/serial_peer.hpp"

namespace {

using gk::test::Pty;
using gk::test::SimGlovePeer;

constexpr std::int64_t kSecondNs = 1'000'000'000;

double ms(std::int64_t ns) { return static_cast<double>(ns) * 1e-6; }

using gk::test::thread_count;

gk::sim::SimConfig glove_config(std::uint64_t seed = 1) {
  gk::sim::SimConfig c;
  c.seed = seed;
  c.rate_hz = 100;
  c.autostart = false;
  c.sides = gk::sim::SideSelection::Right;
  return c;
}

gk_frame new_frame() {
  gk_frame f{};
  f.struct_size = sizeof f;
  return f;
}

/// A directory with a symlink "glove" standing for the port.
class PortLink {
 public:
  PortLink() {
    char tmpl[] = "/tmp/gk-reconnect-XXXXXX";
    if (::mkdtemp(tmpl) == nullptr) throw std::runtime_error("mkdtemp failed");
    dir_ = tmpl;
    path_ = dir_ + "/glove";
  }
  ~PortLink() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  void point_at(const std::string &target) { std::filesystem::create_symlink(target, path_); }
  void remove() { std::filesystem::remove(path_); }
  const std::string &path() const { return path_; }
  std::string uri() const { return "serial://" + path_ + "?baud=921600"; }

 private:
  std::string dir_;
  std::string path_;
};

/// What the link callback saw, in order, with the host time of each call.
class LinkEvents {
 public:
  struct Event {
    gk_side side;
    gk_link_state state;
    std::string message;
    std::int64_t t_ns;
  };

  static void callback(gk_device *, gk_side side, gk_link_state state, const char *message,
                       void *payload) {
    auto *self = static_cast<LinkEvents *>(payload);
    const std::int64_t t = gk_now_ns();
    {
      std::lock_guard lock(self->mutex_);
      self->events_.push_back({side, state, message != nullptr ? message : "", t});
    }
    self->changed_.notify_all();
  }

  /// The first event of @p state at or after position @p from; waits up to @p timeout_ns.
  bool wait_for(gk_link_state state, std::size_t from, std::int64_t timeout_ns, Event &out,
                std::size_t *position = nullptr) {
    std::unique_lock lock(mutex_);
    std::size_t found = SIZE_MAX;
    const auto seen = [&] {
      for (std::size_t i = from; i < events_.size(); ++i) {
        if (events_[i].state == state) {
          found = i;
          return true;
        }
      }
      return false;
    };
    if (!changed_.wait_for(lock, std::chrono::nanoseconds(timeout_ns), seen)) return false;
    out = events_[found];
    if (position != nullptr) *position = found;
    return true;
  }
  std::size_t size() {
    std::lock_guard lock(mutex_);
    return events_.size();
  }
  std::vector<Event> events() {
    std::lock_guard lock(mutex_);
    return events_;
  }
  std::string describe() {
    std::string s;
    for (const Event &e : events()) s += std::string(gk_link_state_string(e.state)) + "; ";
    return s;
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<Event> events_;
};

gk_link_state state_of(const gk_device *d) {
  gk_link_state s = GK_LINK_STATE_MAX_ENUM;
  EXPECT_EQ(gk_device_get_link_state(d, GK_SIDE_RIGHT, &s), GK_OK);
  return s;
}

/// Waits for frames up to index @p until; returns the last one.
gk_frame frames_until(const gk_device *d, std::uint64_t after, std::uint64_t until) {
  gk_frame f = new_frame();
  std::uint64_t last = after;
  while (last < until) {
    const gk_result r = gk_device_wait_frame(d, GK_SIDE_RIGHT, last, 3 * kSecondNs, &f);
    EXPECT_EQ(r, GK_OK) << gk_last_error_message();
    if (r != GK_OK) break;
    last = f.index;
  }
  return f;
}

/// Closes the device when a test ends early (a failed ASSERT), before its peer and the link
/// events its callback writes to go away; a test that closes it itself sets it to nullptr.
struct CloseOnExit {
  gk_device *&device;
  ~CloseOnExit() {
    if (device != nullptr) gk_device_close(device);
  }
};

class Reconnect : public ::testing::Test {
 protected:
  // A sanitizer runtime starts its own helper thread at the first thread the process makes:
  // made here, before any baseline is counted.
  static void SetUpTestSuite() {
    std::thread([] {}).join();
  }

  void SetUp() override {
    ASSERT_EQ(gk_init(nullptr), GK_OK);
    threads_before_ = thread_count();
  }
  void TearDown() override {
    ASSERT_EQ(gk_shutdown(), GK_OK);
    EXPECT_EQ(thread_count(), threads_before_) << "a thread outlived its device";
  }

  /// The glove on @p pty, opened and streaming through @p port; frames up to index 20 read.
  gk_device *open_streaming(Pty &pty, SimGlovePeer &peer, PortLink &port, LinkEvents &events) {
    port.point_at(pty.slave_path());
    peer.start();
    gk_device *d = nullptr;
    EXPECT_EQ(gk_device_open(&d, port.uri().c_str()), GK_OK) << gk_last_error_message();
    if (d == nullptr) return nullptr;
    EXPECT_EQ(state_of(d), GK_LINK_STATE_CONNECTED);
    EXPECT_EQ(gk_device_set_link_callback(d, LinkEvents::callback, &events), GK_OK);
    EXPECT_EQ(gk_device_start(d), GK_OK) << gk_last_error_message();
    EXPECT_EQ(state_of(d), GK_LINK_STATE_STREAMING);
    frames_until(d, 0, 20);
    return d;
  }

  /// The glove goes away and its port with it: DISCONNECTED is reported. Returns the figure.
  std::int64_t lose(Pty &pty, SimGlovePeer &peer, PortLink &port, LinkEvents &events) {
    const std::size_t from = events.size();
    port.remove();
    peer.stop();
    const std::int64_t t0 = gk_now_ns();
    pty.close_master();
    LinkEvents::Event e;
    EXPECT_TRUE(events.wait_for(GK_LINK_STATE_DISCONNECTED, from, 5 * kSecondNs, e))
        << events.describe();
    EXPECT_EQ(e.side, GK_SIDE_RIGHT);
    EXPECT_NE(e.message.find(port.path()), std::string::npos) << e.message;
    return e.t_ns - t0;
  }

  int threads_before_ = 0;
};

TEST_F(Reconnect, PeerClosingIsReportedAtOnceAndTheHandleStaysUsable) {
  PortLink port;
  Pty pty;
  SimGlovePeer peer(pty.master(), glove_config());
  LinkEvents events;
  gk_device *d = open_streaming(pty, peer, port, events);
  ASSERT_NE(d, nullptr);
  gk_frame before = new_frame();
  ASSERT_EQ(gk_device_get_latest_frame(d, GK_SIDE_RIGHT, &before), GK_OK);

  const std::int64_t latency_ns = lose(pty, peer, port, events);
  std::printf("[figure] hang-up to DISCONNECTED callback: %.3f ms\n", ms(latency_ns));
  // The engine is woken by the hang-up itself (poll() returns POLLHUP), so the figure is
  // scheduling only; the bound is generous for a loaded machine, the target is 100 ms.
  EXPECT_LT(latency_ns, kSecondNs);
  EXPECT_EQ(state_of(d), GK_LINK_STATE_DISCONNECTED);

  // Every read-only call works on the same handle.
  gk_glove_info info{};
  info.struct_size = sizeof info;
  EXPECT_EQ(gk_device_get_glove_info(d, GK_SIDE_RIGHT, &info), GK_OK);
  EXPECT_STREQ(info.serial, "SIM-R-0001");
  gk_frame latest = new_frame();
  ASSERT_EQ(gk_device_get_latest_frame(d, GK_SIDE_RIGHT, &latest), GK_OK);
  EXPECT_GE(latest.index, before.index);
  gk_frame f = new_frame();
  const std::int64_t t_wait = gk_now_ns();
  EXPECT_EQ(gk_device_wait_frame(d, GK_SIDE_RIGHT, latest.index, 2 * kSecondNs, &f),
            GK_ERROR_DISCONNECTED);
  EXPECT_LT(gk_now_ns() - t_wait, kSecondNs) << "wait_frame must not sit out its timeout";
  gk_stats stats{};
  stats.struct_size = sizeof stats;
  ASSERT_EQ(gk_device_get_stats(d, GK_SIDE_RIGHT, &stats), GK_OK);
  EXPECT_EQ(stats.disconnects, 1u);
  EXPECT_EQ(stats.frames, latest.index);

  EXPECT_EQ(gk_device_stop(d), GK_OK);
  EXPECT_EQ(state_of(d), GK_LINK_STATE_DISCONNECTED);  // stopping does not bring it back
  EXPECT_EQ(gk_device_close(d), GK_OK);
}

TEST_F(Reconnect, PortRemovedAndBackResumesTheSameHandle) {
  PortLink port;
  Pty pty;
  SimGlovePeer peer(pty.master(), glove_config());
  LinkEvents events;
  gk_device *d = open_streaming(pty, peer, port, events);
  ASSERT_NE(d, nullptr);
  const std::int64_t latency_ns = lose(pty, peer, port, events);
  gk_frame last = new_frame();
  ASSERT_EQ(gk_device_get_latest_frame(d, GK_SIDE_RIGHT, &last), GK_OK);

  // While the port is missing the engine keeps trying (the path does not exist) and says
  // nothing new: no RECONNECTING without a port.
  const std::size_t down_events = events.size();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(events.size(), down_events) << events.describe();
  EXPECT_EQ(state_of(d), GK_LINK_STATE_DISCONNECTED);

  // The port returns (a new pty behind the same name) with the same glove.
  Pty pty2;
  SimGlovePeer peer2(pty2.master(), glove_config());
  peer2.start();
  const std::int64_t t_back = gk_now_ns();
  port.point_at(pty2.slave_path());
  LinkEvents::Event reconnecting, streaming;
  std::size_t at_reconnecting = 0, at_streaming = 0;
  ASSERT_TRUE(events.wait_for(GK_LINK_STATE_RECONNECTING, down_events, 5 * kSecondNs, reconnecting,
                              &at_reconnecting))
      << events.describe();
  ASSERT_TRUE(events.wait_for(GK_LINK_STATE_STREAMING, at_reconnecting, 5 * kSecondNs, streaming,
                              &at_streaming))
      << events.describe();
  EXPECT_LT(at_reconnecting, at_streaming);
  std::printf(
      "[figure] hang-up to DISCONNECTED: %.3f ms; port back to STREAMING: %.1f ms "
      "(reopen back-off %d..%d ms)\n",
      ms(latency_ns), ms(streaming.t_ns - t_back), 20, 500);
  EXPECT_EQ(state_of(d), GK_LINK_STATE_STREAMING);

  // Frames resume on the same handle; the index counts on.
  const gk_frame resumed = frames_until(d, last.index, last.index + 1);
  EXPECT_GT(resumed.index, last.index);
  const gk_frame later = frames_until(d, resumed.index, resumed.index + 50);
  // The glove's clock restarted: the mapping restarted with it, so host times are now's, not
  // those of the old clock's origin.
  EXPECT_LT(std::llabs(later.t_ns - later.received_ns), 100'000'000) << later.t_ns;
  EXPECT_GT(later.t_ns, last.t_ns);
  std::uint32_t valid = 0;
  for (const gk_unit_sample &u : later.units) {
    if (u.flags & GK_UNIT_FLAG_ORIENTATION_VALID) ++valid;
  }
  EXPECT_EQ(valid, GK_UNITS_PER_SIDE);  // the restarted filters are running again
  gk_stats stats{};
  stats.struct_size = sizeof stats;
  ASSERT_EQ(gk_device_get_stats(d, GK_SIDE_RIGHT, &stats), GK_OK);
  EXPECT_EQ(stats.disconnects, 1u);
  EXPECT_EQ(stats.frames_lost, 0u);  // the glove's sequence restart is not counted as a loss
  EXPECT_EQ(stats.crc_errors, 0u);

  EXPECT_EQ(gk_device_stop(d), GK_OK);
  EXPECT_EQ(state_of(d), GK_LINK_STATE_CONNECTED);
  EXPECT_EQ(gk_device_close(d), GK_OK);
  peer2.stop();
}

TEST_F(Reconnect, AnotherGloveOnThePortIsRefusedUntilTheRightOneReturns) {
  PortLink port;
  Pty pty;
  SimGlovePeer peer(pty.master(), glove_config(1));
  LinkEvents events;
  gk_device *d = open_streaming(pty, peer, port, events);
  ASSERT_NE(d, nullptr);
  lose(pty, peer, port, events);
  const std::size_t from = events.size();
  gk_frame last = new_frame();
  ASSERT_EQ(gk_device_get_latest_frame(d, GK_SIDE_RIGHT, &last), GK_OK);

  auto other = std::make_unique<Pty>();
  auto other_peer = std::make_unique<SimGlovePeer>(other->master(), glove_config(2));
  other_peer->start();
  port.point_at(other->slave_path());
  LinkEvents::Event wrong;
  ASSERT_TRUE(events.wait_for(GK_LINK_STATE_WRONG_GLOVE, from, 5 * kSecondNs, wrong))
      << events.describe();
  std::printf("[figure] wrong glove message: %s\n", wrong.message.c_str());
  EXPECT_NE(wrong.message.find("SIM-R-0002"), std::string::npos) << wrong.message;
  EXPECT_NE(wrong.message.find("SIM-R-0001"), std::string::npos) << wrong.message;
  EXPECT_EQ(state_of(d), GK_LINK_STATE_WRONG_GLOVE);
  gk_frame f = new_frame();
  EXPECT_EQ(gk_device_wait_frame(d, GK_SIDE_RIGHT, last.index, 0, &f), GK_ERROR_DISCONNECTED);
  gk_glove_info info{};
  info.struct_size = sizeof info;
  ASSERT_EQ(gk_device_get_glove_info(d, GK_SIDE_RIGHT, &info), GK_OK);
  EXPECT_STREQ(info.serial, "SIM-R-0001");  // the other glove's hello changed nothing

  // The right glove comes back: streaming again.
  port.remove();
  other_peer->stop();
  other.reset();
  Pty back;
  SimGlovePeer back_peer(back.master(), glove_config(1));
  back_peer.start();
  port.point_at(back.slave_path());
  LinkEvents::Event streaming;
  ASSERT_TRUE(events.wait_for(GK_LINK_STATE_STREAMING, from, 5 * kSecondNs, streaming))
      << events.describe();
  frames_until(d, last.index, last.index + 10);
  EXPECT_EQ(gk_device_close(d), GK_OK);  // closed while streaming
  back_peer.stop();
}

// Issue 18 item 4: gloves swapped on a UART adapter that stays plugged in. The other glove's
// boot hello arrives in the middle of the stream; before, it relabelled the link (serial, side)
// and its data streamed on under the old glove's calibration.
TEST_F(Reconnect, AnotherGlovesHelloMidStreamIsRefused) {
  PortLink port;
  Pty pty;
  SimGlovePeer peer(pty.master(), glove_config(1));
  LinkEvents events;
  gk_device *d = open_streaming(pty, peer, port, events);
  const CloseOnExit closer{d};
  ASSERT_NE(d, nullptr);
  const std::size_t from = events.size();
  peer.swap_glove(glove_config(2), gk::skeleton::Side::Left);  // another serial and side
  LinkEvents::Event wrong;
  ASSERT_TRUE(events.wait_for(GK_LINK_STATE_WRONG_GLOVE, from, 5 * kSecondNs, wrong))
      << events.describe();
  std::printf("[figure] mid-stream wrong glove message: %s\n", wrong.message.c_str());
  EXPECT_NE(wrong.message.find("SIM-L-0002"), std::string::npos) << wrong.message;
  EXPECT_NE(wrong.message.find("SIM-R-0001"), std::string::npos) << wrong.message;
  // The link keeps its glove: the same serial and side, found as the right glove.
  EXPECT_EQ(gk_device_has_side(d, GK_SIDE_RIGHT), 1);
  EXPECT_EQ(gk_device_has_side(d, GK_SIDE_LEFT), 0);
  gk_glove_info info{};
  info.struct_size = sizeof info;
  ASSERT_EQ(gk_device_get_glove_info(d, GK_SIDE_RIGHT, &info), GK_OK);
  EXPECT_STREQ(info.serial, "SIM-R-0001");
  EXPECT_EQ(info.side, GK_SIDE_RIGHT);
  gk_frame last = new_frame();
  ASSERT_EQ(gk_device_get_latest_frame(d, GK_SIDE_RIGHT, &last), GK_OK);
  gk_frame f = new_frame();
  EXPECT_EQ(gk_device_wait_frame(d, GK_SIDE_RIGHT, last.index, 0, &f), GK_ERROR_DISCONNECTED);
  // The engine reopens the port, which the other glove answers: still WRONG_GLOVE.
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  EXPECT_EQ(state_of(d), GK_LINK_STATE_WRONG_GLOVE) << events.describe();
  // The first glove is put back: streaming again, frame index counting on.
  peer.swap_glove(glove_config(1));
  LinkEvents::Event streaming;
  ASSERT_TRUE(events.wait_for(GK_LINK_STATE_STREAMING, from, 5 * kSecondNs, streaming))
      << events.describe();
  const gk_frame resumed = frames_until(d, last.index, last.index + 10);
  EXPECT_GT(resumed.index, last.index);
  EXPECT_EQ(gk_device_close(d), GK_OK);
  d = nullptr;
  peer.stop();
}

// The same glove's hello mid-stream (it rebooted; the port stayed open) is no other glove: no
// WRONG_GLOVE, it is started again and streams on.
TEST_F(Reconnect, TheSameGlovesRebootHelloMidStreamStreamsOn) {
  PortLink port;
  Pty pty;
  SimGlovePeer peer(pty.master(), glove_config(1));
  LinkEvents events;
  gk_device *d = open_streaming(pty, peer, port, events);
  const CloseOnExit closer{d};
  ASSERT_NE(d, nullptr);
  const std::size_t from = events.size();
  gk_frame last = new_frame();
  ASSERT_EQ(gk_device_get_latest_frame(d, GK_SIDE_RIGHT, &last), GK_OK);
  peer.swap_glove(glove_config(1));  // the same glove, booted again: it waits for START
  const gk_frame resumed = frames_until(d, last.index, last.index + 100);
  EXPECT_GE(resumed.index, last.index + 100);
  EXPECT_EQ(events.size(), from) << events.describe();  // no state change at all
  EXPECT_EQ(state_of(d), GK_LINK_STATE_STREAMING);
  EXPECT_EQ(gk_device_close(d), GK_OK);
  d = nullptr;
  peer.stop();
}

// Issue 18 item 6: a glove that says hello, ACKs START and then sends nothing. Before, the link
// stayed STREAMING for ever and every wait timed out; now the data timeout (2 s at 100 Hz)
// reports it DISCONNECTED and the port is reopened as after a hang-up.
TEST_F(Reconnect, ASilentGloveIsReportedDisconnectedAfterTheDataTimeout) {
  PortLink port;
  Pty pty;
  SimGlovePeer peer(pty.master(), glove_config());
  peer.set_max_frames(0);  // hello and ACKs, never a frame
  LinkEvents events;
  port.point_at(pty.slave_path());
  peer.start();
  gk_device *d = nullptr;
  const CloseOnExit closer{d};
  ASSERT_EQ(gk_device_open(&d, port.uri().c_str()), GK_OK) << gk_last_error_message();
  ASSERT_EQ(gk_device_set_link_callback(d, LinkEvents::callback, &events), GK_OK);
  const std::int64_t t_start = gk_now_ns();
  ASSERT_EQ(gk_device_start(d), GK_OK) << gk_last_error_message();
  LinkEvents::Event down;
  std::size_t at_down = 0;
  ASSERT_TRUE(events.wait_for(GK_LINK_STATE_DISCONNECTED, 0, 10 * kSecondNs, down, &at_down))
      << events.describe();
  const std::int64_t silent_ns = down.t_ns - t_start;
  std::printf("[figure] START to DISCONNECTED of a silent glove: %.1f ms (data timeout %d ms)\n",
              ms(silent_ns), 2000);
  EXPECT_GE(silent_ns, 2 * kSecondNs - 50'000'000);  // not before the timeout (read slices)
  EXPECT_LT(silent_ns, 4 * kSecondNs);
  EXPECT_NE(down.message.find("no frame for"), std::string::npos) << down.message;
  EXPECT_NE(down.message.find("data timeout"), std::string::npos) << down.message;
  gk_frame f = new_frame();
  EXPECT_EQ(gk_device_wait_frame(d, GK_SIDE_RIGHT, 0, 0, &f), GK_ERROR_DISCONNECTED);
  gk_stats stats{};
  stats.struct_size = sizeof stats;
  ASSERT_EQ(gk_device_get_stats(d, GK_SIDE_RIGHT, &stats), GK_OK);
  EXPECT_GE(stats.disconnects, 1u);
  EXPECT_EQ(stats.frames, 0u);
  // The usual reopen follows: the port is there, the glove answers its hello and START.
  LinkEvents::Event back;
  ASSERT_TRUE(events.wait_for(GK_LINK_STATE_STREAMING, at_down, 5 * kSecondNs, back))
      << events.describe();
  EXPECT_EQ(gk_device_close(d), GK_OK);
  d = nullptr;
  peer.stop();
}

// The data timeout counts the time the stream thread waits for bytes, not the time the
// application holds it in a callback: a frame callback that takes 2.5 s once is no silence.
TEST_F(Reconnect, ASlowFrameCallbackIsNoDataTimeout) {
  PortLink port;
  Pty pty;
  SimGlovePeer peer(pty.master(), glove_config());
  LinkEvents events;
  gk_device *d = open_streaming(pty, peer, port, events);
  const CloseOnExit closer{d};
  ASSERT_NE(d, nullptr);
  const std::size_t from = events.size();
  struct Slow {
    std::atomic<int> calls{0};
    static void callback(gk_device *, const gk_frame *, void *payload) {
      auto *self = static_cast<Slow *>(payload);
      if (self->calls.fetch_add(1) == 0)
        std::this_thread::sleep_for(std::chrono::milliseconds(2500));
    }
  } slow;
  ASSERT_EQ(gk_device_set_frame_callback(d, Slow::callback, &slow), GK_OK);
  std::this_thread::sleep_for(std::chrono::milliseconds(3500));
  EXPECT_GT(slow.calls.load(), 10);
  EXPECT_EQ(events.size(), from) << events.describe();
  EXPECT_EQ(state_of(d), GK_LINK_STATE_STREAMING);
  ASSERT_EQ(gk_device_set_frame_callback(d, nullptr, nullptr), GK_OK);
  EXPECT_EQ(gk_device_close(d), GK_OK);
  d = nullptr;
  peer.stop();
}

// Issue 18 item 8: a glove of a future protocol major version. Before, gk_device_open waited
// 2 s and asked "is it a GloveKit glove?"; docs/protocol.md promises the version message.
TEST_F(Reconnect, AGloveOfAnotherProtocolVersionIsToldWhatToUpdate) {
  for (const std::uint8_t major : {std::uint8_t{2}, std::uint8_t{0}}) {
    Pty pty;
    SimGlovePeer peer(pty.master(), glove_config(), 0, /*send_hello=*/true);
    peer.set_hello_edit([major](gk_proto_device_info &info) { info.protocol_major = major; },
                        major);
    peer.start();
    gk_device *d = nullptr;
    const std::int64_t t0 = gk_now_ns();
    EXPECT_EQ(gk_device_open(&d, ("serial://" + pty.slave_path()).c_str()),
              GK_ERROR_VERSION_MISMATCH);
    EXPECT_EQ(d, nullptr);
    const std::string message = gk_last_error_message();
    std::printf("[figure] protocol %u glove: %s (%.1f ms)\n", major, message.c_str(),
                ms(gk_now_ns() - t0));
    EXPECT_NE(message.find(fmt::format("speaks protocol {}", major)), std::string::npos) << message;
    EXPECT_NE(message.find("this library 1."), std::string::npos) << message;
    EXPECT_NE(message.find(major > 1 ? "update GloveKit" : "update the glove's firmware"),
              std::string::npos)
        << message;
    EXPECT_EQ(message.find("is it a GloveKit glove"), std::string::npos) << message;
    EXPECT_LT(gk_now_ns() - t0, kSecondNs) << "told at its hello, not after the timeout";
    peer.stop();
  }
}

// Issue 18 item 8: an empty serial number was accepted and shared by every such glove (its
// calibration file, the wrong-glove check). A live glove without one is refused.
TEST_F(Reconnect, ALiveGloveWithoutASerialNumberIsRefused) {
  Pty pty;
  SimGlovePeer peer(pty.master(), glove_config());
  peer.set_hello_edit(
      [](gk_proto_device_info &info) { std::memset(info.serial, 0, sizeof info.serial); });
  peer.start();
  gk_device *d = nullptr;
  EXPECT_EQ(gk_device_open(&d, ("serial://" + pty.slave_path()).c_str()), GK_ERROR_PROTOCOL);
  EXPECT_EQ(d, nullptr);
  const std::string message = gk_last_error_message();
  std::printf("[figure] glove without a serial: %s\n", message.c_str());
  EXPECT_NE(message.find("reports no serial number"), std::string::npos) << message;
  peer.stop();
}

TEST_F(Reconnect, StopAndStartWhileDisconnected) {
  PortLink port;
  Pty pty;
  SimGlovePeer peer(pty.master(), glove_config());
  LinkEvents events;
  gk_device *d = open_streaming(pty, peer, port, events);
  ASSERT_NE(d, nullptr);
  lose(pty, peer, port, events);
  EXPECT_EQ(gk_device_stop(d), GK_OK);
  EXPECT_EQ(thread_count(), threads_before_) << "the stream thread ends with stop";
  EXPECT_EQ(state_of(d), GK_LINK_STATE_DISCONNECTED);
  const std::size_t from = events.size();
  EXPECT_EQ(gk_device_start(d), GK_OK) << gk_last_error_message();  // reconnects when it can
  EXPECT_EQ(state_of(d), GK_LINK_STATE_DISCONNECTED);
  gk_frame last = new_frame();
  ASSERT_EQ(gk_device_get_latest_frame(d, GK_SIDE_RIGHT, &last), GK_OK);

  Pty pty2;
  SimGlovePeer peer2(pty2.master(), glove_config());
  peer2.start();
  port.point_at(pty2.slave_path());
  LinkEvents::Event streaming;
  ASSERT_TRUE(events.wait_for(GK_LINK_STATE_STREAMING, from, 5 * kSecondNs, streaming))
      << events.describe();
  const gk_frame resumed = frames_until(d, last.index, last.index + 10);
  EXPECT_GT(resumed.index, last.index);
  EXPECT_EQ(gk_device_stop(d), GK_OK);
  EXPECT_EQ(gk_device_close(d), GK_OK);
  peer2.stop();
}

TEST_F(Reconnect, CloseWhileDisconnected) {
  PortLink port;
  Pty pty;
  SimGlovePeer peer(pty.master(), glove_config());
  LinkEvents events;
  gk_device *d = open_streaming(pty, peer, port, events);
  ASSERT_NE(d, nullptr);
  lose(pty, peer, port, events);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // inside the back-off wait
  const std::int64_t t0 = gk_now_ns();
  EXPECT_EQ(gk_device_close(d), GK_OK);
  const std::int64_t close_ns = gk_now_ns() - t0;
  std::printf("[figure] gk_device_close while disconnected: %.3f ms\n", ms(close_ns));
  EXPECT_LT(close_ns, kSecondNs);  // the back-off wait ends at once
}

TEST_F(Reconnect, AFiniteStreamEndsAndIsNoDisconnect) {
  // sim:// with frames=N ends like a recording: ENDED, nothing counted as a disconnect.
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, "sim://?side=right&frames=30&realtime=0"), GK_OK)
      << gk_last_error_message();
  LinkEvents events;
  ASSERT_EQ(gk_device_set_link_callback(d, LinkEvents::callback, &events), GK_OK);
  const std::string path = ::testing::TempDir() + "gk-reconnect-ended.gkrec";
  ASSERT_EQ(gk_device_record_start(d, path.c_str()), GK_OK) << gk_last_error_message();
  ASSERT_EQ(gk_device_start(d), GK_OK);
  LinkEvents::Event ended;
  ASSERT_TRUE(events.wait_for(GK_LINK_STATE_ENDED, 0, 5 * kSecondNs, ended)) << events.describe();
  EXPECT_EQ(state_of(d), GK_LINK_STATE_ENDED);
  ASSERT_EQ(gk_device_record_stop(d), GK_OK);
  ASSERT_EQ(gk_device_stop(d), GK_OK);
  EXPECT_EQ(state_of(d), GK_LINK_STATE_ENDED);  // stays ended
  gk_stats stats{};
  stats.struct_size = sizeof stats;
  ASSERT_EQ(gk_device_get_stats(d, GK_SIDE_RIGHT, &stats), GK_OK);
  EXPECT_EQ(stats.disconnects, 0u);
  EXPECT_EQ(stats.frames, 30u);
  gk_device_close(d);
  for (const auto &e : events.events()) EXPECT_NE(e.state, GK_LINK_STATE_DISCONNECTED);

  // The recording of it ends the same way.
  ASSERT_EQ(gk_device_open(&d, ("replay://" + path + "?realtime=0").c_str()), GK_OK)
      << gk_last_error_message();
  LinkEvents replay_events;
  ASSERT_EQ(gk_device_set_link_callback(d, LinkEvents::callback, &replay_events), GK_OK);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  ASSERT_TRUE(replay_events.wait_for(GK_LINK_STATE_ENDED, 0, 5 * kSecondNs, ended))
      << replay_events.describe();
  ASSERT_EQ(gk_device_get_stats(d, GK_SIDE_RIGHT, &stats), GK_OK);
  EXPECT_EQ(stats.disconnects, 0u);
  EXPECT_EQ(stats.frames, 30u);
  const auto seen = replay_events.events();
  ASSERT_EQ(seen.size(), 2u) << replay_events.describe();  // STREAMING, ENDED
  EXPECT_EQ(seen[0].state, GK_LINK_STATE_STREAMING);
  gk_device_close(d);
  std::remove(path.c_str());
}

TEST_F(Reconnect, TheSimulatorStreamsAndStops) {
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, "sim://?side=right"), GK_OK) << gk_last_error_message();
  LinkEvents events;
  ASSERT_EQ(gk_device_set_link_callback(d, LinkEvents::callback, &events), GK_OK);
  EXPECT_EQ(state_of(d), GK_LINK_STATE_CONNECTED);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  EXPECT_EQ(state_of(d), GK_LINK_STATE_STREAMING);
  frames_until(d, 0, 20);
  ASSERT_EQ(gk_device_stop(d), GK_OK);
  EXPECT_EQ(state_of(d), GK_LINK_STATE_CONNECTED);
  const auto seen = events.events();
  ASSERT_EQ(seen.size(), 2u) << events.describe();
  EXPECT_EQ(seen[0].state, GK_LINK_STATE_STREAMING);
  EXPECT_EQ(seen[1].state, GK_LINK_STATE_CONNECTED);
  // NULL clears the callback: no more calls.
  ASSERT_EQ(gk_device_set_link_callback(d, nullptr, nullptr), GK_OK);
  ASSERT_EQ(gk_device_start(d), GK_OK);
  ASSERT_EQ(gk_device_stop(d), GK_OK);
  EXPECT_EQ(events.size(), 2u);
  gk_device_close(d);
}

TEST_F(Reconnect, BadArgumentsAreRefused) {
  gk_link_state s = GK_LINK_STATE_MAX_ENUM;
  EXPECT_EQ(gk_device_get_link_state(nullptr, GK_SIDE_RIGHT, &s), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_device_set_link_callback(nullptr, nullptr, nullptr), GK_ERROR_INVALID_ARGUMENT);
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, "sim://?side=right"), GK_OK);
  EXPECT_EQ(gk_device_get_link_state(d, GK_SIDE_RIGHT, nullptr), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(gk_last_error_message()).find("out_state is NULL"), std::string::npos);
  EXPECT_EQ(gk_device_get_link_state(d, GK_SIDE_LEFT, &s), GK_ERROR_NOT_FOUND);
  EXPECT_EQ(gk_device_get_link_state(d, static_cast<gk_side>(7), &s), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(s, GK_LINK_STATE_MAX_ENUM);  // untouched on failure
  gk_device_close(d);
  EXPECT_STREQ(gk_link_state_string(GK_LINK_STATE_WRONG_GLOVE), "GK_LINK_STATE_WRONG_GLOVE");
  EXPECT_STREQ(gk_link_state_string(GK_LINK_STATE_DISCONNECTED), "GK_LINK_STATE_DISCONNECTED");
  EXPECT_STREQ(gk_link_state_string(static_cast<gk_link_state>(99)), "GK_LINK_STATE_UNRECOGNIZED");
}

}  // namespace
