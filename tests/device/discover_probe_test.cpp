// SPDX-License-Identifier: Apache-2.0
// Discovery's probe threads when a port's open() does not return (device/discover.cpp, "Why
// probe threads are kept on a registry"): the port is a FIFO with no writer, whose open() for
// reading blocks in the kernel until a writer comes (a real stand-in for a driver that sleeps in
// open(): rfcomm paging an absent glove, a USB adapter mid-reset). Behind the FIFO is a real
// pseudo-terminal, so that a probe that went on talking after it was abandoned would be seen.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <string>
#include <thread>

#include "device/discover.hpp"
#include "support/thread_count.hpp"
#include "transport/serial_peer.hpp"
#include "transport/serial_stream.hpp"
#include "util/error.hpp"

namespace {

using gk::test::Pty;
using gk::test::SimGlovePeer;
using namespace std::chrono_literals;

using gk::test::thread_count;

/// A FIFO in a directory of its own; open() for reading blocks until release() opens it for
/// writing.
class BlockingPort {
 public:
  BlockingPort() {
    char tmpl[] = "/tmp/gk-probe-XXXXXX";
    if (::mkdtemp(tmpl) == nullptr) throw std::runtime_error("mkdtemp failed");
    dir_ = tmpl;
    path_ = dir_ + "/rfcomm-hung";  // an rfcomm name: tried at one rate, as a Bluetooth port
    if (::mkfifo(path_.c_str(), 0600) != 0) throw std::runtime_error("mkfifo failed");
  }
  ~BlockingPort() {
    if (writer_ < 0) release();  // a failed test must not leave a probe blocked for good
    if (writer_ >= 0) ::close(writer_);
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  const std::string &path() const { return path_; }
  /// A writer opens the FIFO: a reader blocked in open() returns. Non-blocking open for writing
  /// succeeds only when a reader is there: true says the probe was inside open().
  bool release() {
    writer_ = ::open(path_.c_str(), O_WRONLY | O_NONBLOCK | O_CLOEXEC);
    return writer_ >= 0;
  }

 private:
  std::string dir_;
  std::string path_;
  int writer_ = -1;
};

gk::sim::SimConfig glove_config() {
  gk::sim::SimConfig c;
  c.rate_hz = 100;
  c.autostart = false;
  c.sides = gk::sim::SideSelection::Right;
  c.seed = 42;
  return c;
}

/// Bytes waiting on @p fd (a pty master), read without waiting.
std::size_t bytes_waiting(int fd) {
  std::size_t total = 0;
  std::uint8_t buffer[256];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 0) <= 0 || (p.revents & POLLIN) == 0) return total;
    const ::ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n <= 0) return total;
    total += static_cast<std::size_t>(n);
  }
}

class DiscoverProbes : public ::testing::Test {
 protected:
  // A sanitizer runtime starts its own helper thread at the first thread the process makes.
  static void SetUpTestSuite() {
    std::thread([] {}).join();
  }
  void SetUp() override {
    ASSERT_EQ(gk::device::probes_outstanding(), 0u);
    threads_before_ = thread_count();
  }
  void TearDown() override {
    EXPECT_EQ(gk::device::wait_for_probes(5s), 0u);
    EXPECT_EQ(thread_count(), threads_before_) << "a probe thread outlived the test";
  }
  int threads_before_ = 0;
};

TEST_F(DiscoverProbes, AHungOpenIsAbandonedQuietlyAndEndsWhenOpenReturns) {
  BlockingPort hung;
  Pty behind_hung;  // what the hung port turns out to be once open() returns
  Pty glove_pty;
  SimGlovePeer glove(glove_pty.master(), glove_config());
  glove.start();
  const int with_glove = thread_count();  // the glove's own thread included

  std::atomic<int> hung_opens{0};
  gk::device::SerialProbeOptions options;
  options.platform_ports = false;
  options.extra_ports = {hung.path(), glove_pty.slave_path()};
  options.timeout = 100ms;
  options.open = [&](const std::string &path, const gk::transport::SerialOptions &serial)
      -> std::unique_ptr<gk::transport::ByteStream> {
    if (path != hung.path()) return gk::transport::SerialStream::open(path, serial);
    ++hung_opens;
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);  // blocks: no writer yet
    if (fd >= 0) ::close(fd);
    return gk::transport::SerialStream::open(behind_hung.slave_path(), serial);
  };

  // The glove is listed; the hung port is not, and does not hold the call back.
  std::vector<gk::device::ProbedGlove> gloves = gk::device::discover_serial_gloves(options);
  ASSERT_EQ(gloves.size(), 1u);
  EXPECT_EQ(gloves[0].path, glove_pty.slave_path());
  EXPECT_EQ(hung_opens.load(), 1);
  // Only the hung probe's thread is left: the glove's was joined before the call returned.
  EXPECT_EQ(gk::device::probes_outstanding(), 1u);
  EXPECT_EQ(thread_count(), with_glove + 1);

  // Again, twice: the hung port is not probed again, no thread is added; the glove still is.
  for (int i = 0; i < 2; ++i) {
    gloves = gk::device::discover_serial_gloves(options);
    ASSERT_EQ(gloves.size(), 1u);
  }
  EXPECT_EQ(hung_opens.load(), 1) << "one probe thread per port at most";
  EXPECT_EQ(gk::device::probes_outstanding(), 1u);
  EXPECT_EQ(thread_count(), with_glove + 1);

  // The shutdown wait is bounded: the probe is still inside open(), the wait returns anyway.
  EXPECT_EQ(gk::device::wait_for_probes(50ms), 1u);

  // The driver lets go: the abandoned probe closes the port without a word and ends.
  ASSERT_TRUE(hung.release()) << "the probe was not inside open()";
  EXPECT_EQ(gk::device::wait_for_probes(5s), 0u);
  EXPECT_EQ(gk::device::probes_outstanding(), 0u);
  EXPECT_EQ(thread_count(), with_glove);
  EXPECT_EQ(bytes_waiting(behind_hung.master()), 0u) << "an abandoned probe sent a command";
  // The port is free again (the probe's flock is gone).
  EXPECT_NO_THROW(gk::transport::SerialStream::open(behind_hung.slave_path(), {}));
  glove.stop();
}

TEST_F(DiscoverProbes, APortFreedByItsProbeIsProbedAgain) {
  BlockingPort hung;
  Pty behind_hung;
  std::atomic<int> hung_opens{0};
  gk::device::SerialProbeOptions options;
  options.platform_ports = false;
  options.extra_ports = {hung.path()};
  options.timeout = 50ms;
  options.open = [&](const std::string &path, const gk::transport::SerialOptions &serial)
      -> std::unique_ptr<gk::transport::ByteStream> {
    if (++hung_opens == 1) {
      const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);  // the first open hangs
      if (fd >= 0) ::close(fd);
    }
    return gk::transport::SerialStream::open(behind_hung.slave_path(), serial);
  };
  EXPECT_TRUE(gk::device::discover_serial_gloves(options).empty());
  ASSERT_TRUE(hung.release());
  EXPECT_EQ(gk::device::wait_for_probes(5s), 0u);
  EXPECT_EQ(bytes_waiting(behind_hung.master()), 0u);

  // Once the old probe ended, discovery probes the port as usual: the command reaches it (no
  // glove answers: nothing is listed).
  EXPECT_TRUE(gk::device::discover_serial_gloves(options).empty());
  EXPECT_EQ(hung_opens.load(), 2);
  EXPECT_GT(bytes_waiting(behind_hung.master()), 0u) << "the new probe asked for the hello";
}

}  // namespace
