// SPDX-License-Identifier: Apache-2.0
// Discovery through the C API (gk_enumerate_devices): serial ports are listed when they answer the
// protocol's hello. Real pseudo-terminals: one driven by the simulated glove's controller logic,
// one silent, one that echoes what it is sent (a loopback plug), one speaking another protocol
// version; GLOVEKIT_SERIAL_PORTS names them beside a missing path and a file that is no tty.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "support/thread_count.hpp"
#include "transport/serial_peer.hpp"

namespace {

using gk::test::Pty;
using gk::test::SimGlovePeer;

gk::sim::SimConfig glove_config(bool autostart = false) {
  gk::sim::SimConfig c;
  c.rate_hz = 100;
  c.autostart = autostart;
  c.sides = gk::sim::SideSelection::Right;
  c.seed = 42;  // the serial number is "SIM-R-0042"
  return c;
}

/// A port with something other than a glove behind it: on every byte received it writes
/// @p reply, or echoes the bytes back when @p reply is empty (a TX-RX loopback plug).
class ScriptedPeer {
 public:
  ScriptedPeer(int fd, std::vector<std::uint8_t> reply) : fd_(fd), reply_(std::move(reply)) {
    ::fcntl(fd_, F_SETFL, ::fcntl(fd_, F_GETFL) | O_NONBLOCK);
    thread_ = std::thread([this] { run(); });
  }
  ~ScriptedPeer() {
    stop_.store(true);
    thread_.join();
  }
  ScriptedPeer(const ScriptedPeer &) = delete;
  ScriptedPeer &operator=(const ScriptedPeer &) = delete;

 private:
  void run() {
    std::uint8_t in[512];
    while (!stop_.load()) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 5) <= 0 || (p.revents & POLLIN) == 0) {
        if (p.revents != 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
        continue;
      }
      const ::ssize_t n = ::read(fd_, in, sizeof in);
      if (n <= 0) continue;
      if (reply_.empty()) {
        gk::test::write_all(fd_, in, static_cast<std::size_t>(n), stop_);
      } else {
        gk::test::write_all(fd_, reply_.data(), reply_.size(), stop_);
      }
    }
  }
  const int fd_;
  const std::vector<std::uint8_t> reply_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

/// A DEVICE_INFO frame whose version byte says protocol 2: a glove newer than this SDK.
std::vector<std::uint8_t> foreign_version_hello() {
  gk_proto_packet packet{};
  packet.type = GK_PROTO_PKT_DEVICE_INFO;
  packet.body.device_info.protocol_major = 2;
  std::snprintf(packet.body.device_info.serial, sizeof packet.body.device_info.serial, "NEW-1");
  std::uint8_t bytes[GK_PROTO_MAX_PACKET_BYTES];
  std::size_t len = 0;
  EXPECT_EQ(gk_proto_serialize(bytes, sizeof bytes, &len, &packet), GK_PROTO_OK);
  bytes[0] = 2;  // the packet header's major version
  std::vector<std::uint8_t> frame(GK_PROTO_MAX_FRAME_BYTES);
  std::size_t frame_len = 0;
  EXPECT_EQ(gk_proto_frame(frame.data(), frame.size(), &frame_len, bytes, len), GK_PROTO_OK);
  frame.resize(frame_len);
  return frame;
}

using gk::test::thread_count;

std::vector<gk_device_info> enumerate_all() {
  std::vector<gk_device_info> infos(64);
  for (auto &i : infos) i.struct_size = sizeof i;
  std::uint32_t count = 0;
  EXPECT_EQ(gk_enumerate_devices(infos.data(), static_cast<std::uint32_t>(infos.size()), &count),
            GK_OK)
      << gk_last_error_message();
  infos.resize(std::min<std::size_t>(count, infos.size()));
  return infos;
}

/// The entries whose URI names @p path.
std::vector<gk_device_info> entries_for(const std::vector<gk_device_info> &infos,
                                        const std::string &path) {
  std::vector<gk_device_info> out;
  for (const auto &i : infos) {
    if (std::string(i.uri).find(path) != std::string::npos) out.push_back(i);
  }
  return out;
}

bool has_sim(const std::vector<gk_device_info> &infos) {
  return std::any_of(infos.begin(), infos.end(),
                     [](const gk_device_info &i) { return std::string(i.uri) == "sim://"; });
}

class Discover : public ::testing::Test {
 protected:
  void SetUp() override {
    ::unsetenv("GLOVEKIT_SERIAL_PROBE_MS");
    ASSERT_EQ(gk_init(nullptr), GK_OK);
  }
  void TearDown() override {
    ::unsetenv("GLOVEKIT_SERIAL_PORTS");
    ::unsetenv("GLOVEKIT_SERIAL_PROBE_MS");
    ASSERT_EQ(gk_shutdown(), GK_OK);
  }
};

TEST_F(Discover, ListsOnlyThePortThatAnswersTheHello) {
  Pty glove_pty, silent_pty, echo_pty, foreign_pty;
  SimGlovePeer glove(glove_pty.master(), glove_config());
  glove.start();
  ScriptedPeer echo(echo_pty.master(), {});
  ScriptedPeer foreign(foreign_pty.master(), foreign_version_hello());
  const std::string not_a_tty =
      ::testing::TempDir() + "gk_discover_plain_file_" + std::to_string(::getpid());
  std::ofstream(not_a_tty) << "not a serial port\n";
  const std::string missing = "/nonexistent/gk_discover_tty";
  const std::string ports = glove_pty.slave_path() + "::" + silent_pty.slave_path() + ":" +
                            echo_pty.slave_path() + ":" + missing + ":" + not_a_tty + ":" +
                            foreign_pty.slave_path() + ":" + glove_pty.slave_path();
  ASSERT_EQ(::setenv("GLOVEKIT_SERIAL_PORTS", ports.c_str(), 1), 0);

  const int threads_before = thread_count();
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<gk_device_info> infos = enumerate_all();
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // Every probe (one thread per port) ended and was joined before the call returned.
  EXPECT_EQ(thread_count(), threads_before) << "a probe thread outlived gk_enumerate_devices";
  std::printf("gk_enumerate_devices with 6 candidate ports (one silent): %.3f s, %zu entries\n",
              elapsed_s, infos.size());
  for (const auto &i : infos) std::printf("  %-48s %-44s %s\n", i.uri, i.name, i.serial);

  const auto found = entries_for(infos, glove_pty.slave_path());
  ASSERT_EQ(found.size(), 1u) << "a port named twice is probed and listed once";
  EXPECT_EQ(std::string(found[0].uri), "serial://" + glove_pty.slave_path() + "?baud=115200");
  EXPECT_STREQ(found[0].serial, "SIM-R-0042");
  EXPECT_EQ(std::string(found[0].name), "GloveKit glove (right), firmware 0.1.0");
  EXPECT_EQ(found[0].struct_size, sizeof(gk_device_info));
  EXPECT_TRUE(entries_for(infos, silent_pty.slave_path()).empty());
  EXPECT_TRUE(entries_for(infos, echo_pty.slave_path()).empty()) << "an echo is no hello";
  EXPECT_TRUE(entries_for(infos, missing).empty());
  EXPECT_TRUE(entries_for(infos, not_a_tty).empty());
  const auto newer = entries_for(infos, foreign_pty.slave_path());
  ASSERT_EQ(newer.size(), 1u) << "a glove of another protocol version is listed, and says so";
  EXPECT_NE(std::string(newer[0].name).find("protocol v2"), std::string::npos) << newer[0].name;
  EXPECT_TRUE(has_sim(infos));
  EXPECT_STREQ(infos.back().uri, "sim://");
  // The silent port costs two attempts (115200, 921600) of 300 ms; the bound is generous for a
  // loaded CI machine and only catches probes that run one after another or never time out.
  EXPECT_LT(elapsed_s, 5.0);
  std::remove(not_a_tty.c_str());

  // What was listed opens: the URI is the one gk_device_open() takes.
  gk_device *d = nullptr;
  ASSERT_EQ(gk_device_open(&d, found[0].uri), GK_OK) << gk_last_error_message();
  gk_glove_info info{};
  info.struct_size = sizeof info;
  ASSERT_EQ(gk_device_get_glove_info(d, GK_SIDE_RIGHT, &info), GK_OK);
  EXPECT_STREQ(info.serial, "SIM-R-0042");
  EXPECT_EQ(gk_device_close(d), GK_OK);
}

TEST_F(Discover, TwoCallIdiom) {
  Pty glove_pty;
  SimGlovePeer glove(glove_pty.master(), glove_config());
  glove.start();
  ASSERT_EQ(::setenv("GLOVEKIT_SERIAL_PORTS", glove_pty.slave_path().c_str(), 1), 0);

  std::uint32_t count = 0;
  ASSERT_EQ(gk_enumerate_devices(nullptr, 0, &count), GK_OK) << gk_last_error_message();
  ASSERT_GE(count, 2u);  // the glove and the simulator, and whatever this machine has

  std::vector<gk_device_info> infos(count);
  for (auto &i : infos) i.struct_size = sizeof i;
  std::uint32_t small_count = 0;
  EXPECT_EQ(gk_enumerate_devices(infos.data(), 1, &small_count), GK_ERROR_BUFFER_TOO_SMALL);
  EXPECT_EQ(small_count, count);
  EXPECT_NE(std::string(gk_last_error_message()).find("capacity 1"), std::string::npos)
      << gk_last_error_message();
  EXPECT_STRNE(infos[0].uri, "") << "the first entry is written even when the rest do not fit";

  std::uint32_t full_count = 0;
  ASSERT_EQ(gk_enumerate_devices(infos.data(), count, &full_count), GK_OK);
  EXPECT_EQ(full_count, count);
  EXPECT_EQ(entries_for(infos, glove_pty.slave_path()).size(), 1u);
  EXPECT_TRUE(has_sim(infos));

  // Entries the caller did not prepare are refused, not overwritten blindly.
  gk_device_info unprepared{};
  EXPECT_EQ(gk_enumerate_devices(&unprepared, 1, &count), GK_ERROR_INVALID_ARGUMENT);
}

TEST_F(Discover, ProbingLeavesAStreamingGloveStopped) {
  Pty glove_pty;
  SimGlovePeer glove(glove_pty.master(), glove_config(/*autostart=*/true));
  glove.start();
  // The glove streams with nobody listening (a crashed app left it so).
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (glove.sent().size() < 3 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_GE(glove.sent().size(), 3u);
  ASSERT_EQ(::setenv("GLOVEKIT_SERIAL_PORTS", glove_pty.slave_path().c_str(), 1), 0);
  const std::size_t commands_before = glove.commands();
  const auto infos = enumerate_all();
  ASSERT_EQ(entries_for(infos, glove_pty.slave_path()).size(), 1u);
  EXPECT_GE(glove.commands(), commands_before + 2) << "GET_INFO and STOP";
  const std::size_t frames_after_probe = glove.sent().size();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // 10 frame periods at 100 Hz
  EXPECT_EQ(glove.sent().size(), frames_after_probe) << "the glove still streams after probing";
}

TEST_F(Discover, BadProbeTimeoutKeepsTheDefault) {
  Pty glove_pty;
  SimGlovePeer glove(glove_pty.master(), glove_config());
  glove.start();
  ASSERT_EQ(::setenv("GLOVEKIT_SERIAL_PORTS", glove_pty.slave_path().c_str(), 1), 0);
  for (const char *bad : {"fast", "5", "99999", "300ms"}) {
    ASSERT_EQ(::setenv("GLOVEKIT_SERIAL_PROBE_MS", bad, 1), 0);
    EXPECT_EQ(entries_for(enumerate_all(), glove_pty.slave_path()).size(), 1u) << bad;
  }
  ASSERT_EQ(::setenv("GLOVEKIT_SERIAL_PROBE_MS", "1000", 1), 0);
  EXPECT_EQ(entries_for(enumerate_all(), glove_pty.slave_path()).size(), 1u);
}

}  // namespace
