// SPDX-License-Identifier: Apache-2.0
// SerialStream through a real pseudo-terminal: the simulated glove's wire bytes written into the
// master at device pace arrive unchanged on the slave, and every failure has its clear error.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <termios.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "protocol/gk_protocol.h"
#include "transport/serial_peer.hpp"
#include "transport/serial_stream.hpp"
#include "util/error.hpp"

namespace {

using gk::test::Pty;
using gk::test::SimGlovePeer;
using gk::transport::FlowControl;
using gk::transport::IoStatus;
using gk::transport::SerialOptions;
using gk::transport::SerialStream;

gk::sim::SimConfig streaming_config(std::uint16_t rate_hz) {
  gk::sim::SimConfig c;
  c.rate_hz = rate_hz;
  c.autostart = true;
  c.sides = gk::sim::SideSelection::Right;
  return c;
}

// The code and message of the util::Error that @p f throws.
template <typename F>
std::pair<std::optional<gk::util::Errc>, std::string> error_of(F &&f) {
  try {
    f();
  } catch (const gk::util::Error &e) {
    return {e.code(), e.what()};
  }
  return {std::nullopt, "no error thrown"};
}

std::unique_ptr<SerialStream> open_port(const std::string &path, std::uint32_t baud = 921600) {
  SerialOptions o;
  o.baud = baud;
  return SerialStream::open(path, o);
}

TEST(SerialStream, DeliversTheSimulatedGlovesBytesAndEveryFrameAtDevicePace) {
  Pty pty;
  auto port = open_port(pty.slave_path());  // raw mode before the peer writes (no echo)
  EXPECT_EQ(port->describe(), "serial://" + pty.slave_path() + "?baud=921600");
  constexpr std::size_t kFrames = 120;
  SimGlovePeer peer(pty.master(), streaming_config(200), 0, /*send_hello=*/true);
  peer.set_record_wire(true);
  peer.start();

  gk_proto_decoder decoder;
  gk_proto_decoder_init(&decoder);
  std::vector<std::uint8_t> received;
  std::vector<std::uint32_t> seqs;
  bool have_info = false;
  std::array<std::uint8_t, 4096> buffer{};
  int idle_reads = 0;
  while (seqs.size() < kFrames && idle_reads < 100) {  // 100 x 50 ms without a byte: give up
    const auto r = port->read(buffer, std::chrono::milliseconds(50));
    if (r.status == IoStatus::Timeout) {
      ++idle_reads;
      continue;
    }
    ASSERT_EQ(r.status, IoStatus::Ok) << port->error_message();
    idle_reads = 0;
    received.insert(received.end(), buffer.begin(), buffer.begin() + r.bytes);
    const std::uint8_t *p = buffer.data();
    std::size_t n = r.bytes;
    gk_proto_packet packet;
    while (gk_proto_decoder_next(&decoder, &p, &n, &packet)) {
      if (packet.type == GK_PROTO_PKT_DEVICE_INFO) have_info = true;
      if (packet.type == GK_PROTO_PKT_RAW_SAMPLES) {
        EXPECT_EQ(packet.body.raw.unit_count, 18u);
        seqs.push_back(packet.body.raw.seq);
      }
    }
  }
  peer.stop();
  EXPECT_TRUE(have_info);
  ASSERT_GE(seqs.size(), kFrames);
  for (std::size_t i = 1; i < seqs.size(); ++i) EXPECT_EQ(seqs[i], seqs[i - 1] + 1) << i;
  EXPECT_EQ(decoder.stats.crc_errors, 0u);
  EXPECT_EQ(decoder.stats.bytes_skipped, 0u);
  // Drain what was written after our last read, then the bytes must be the peer's, unchanged.
  for (;;) {
    const auto r = port->read(buffer, std::chrono::milliseconds(20));
    if (r.status != IoStatus::Ok) break;
    received.insert(received.end(), buffer.begin(), buffer.begin() + r.bytes);
  }
  EXPECT_EQ(received, peer.wire());
}

TEST(SerialStream, WritesReachThePeer) {
  Pty pty;
  auto port = open_port(pty.slave_path());
  const std::vector<std::uint8_t> bytes = {0x00, 0x0a, 0x0d, 0x03, 0x11, 0x13, 0x7f, 0xff, 0x00};
  const auto w = port->write(bytes);
  ASSERT_EQ(w.status, IoStatus::Ok);
  EXPECT_EQ(w.bytes, bytes.size());
  std::vector<std::uint8_t> got(bytes.size());
  std::size_t have = 0;
  while (have < got.size()) {
    pollfd p{pty.master(), POLLIN, 0};
    ASSERT_EQ(::poll(&p, 1, 5000), 1);
    const ::ssize_t n = ::read(pty.master(), got.data() + have, got.size() - have);
    ASSERT_GT(n, 0);
    have += static_cast<std::size_t>(n);
  }
  EXPECT_EQ(got, bytes);  // raw mode: no CR/LF translation, no XON/XOFF, no signals
}

TEST(SerialStream, ConfiguresRaw8N1AtTheRequestedRateAndFlowControl) {
  Pty pty;
  SerialOptions o;
  o.baud = 460800;
  o.flow = FlowControl::RtsCts;
  auto port = SerialStream::open(pty.slave_path(), o);
  EXPECT_EQ(port->describe(), "serial://" + pty.slave_path() + "?baud=460800&flow=rtscts");
  // A second descriptor of the same tty sees the settings (the lock is advisory; we only read).
  const int fd = ::open(pty.slave_path().c_str(), O_RDONLY | O_NOCTTY | O_NONBLOCK);
  if (fd < 0 && errno == EBUSY && ::geteuid() != 0) {
    return;  // TIOCEXCL keeps us out too (only root passes it): the settings cannot be read back
  }
  ASSERT_GE(fd, 0) << std::strerror(errno);
  termios tio{};
  ASSERT_EQ(::tcgetattr(fd, &tio), 0);
  ::close(fd);
  EXPECT_EQ(::cfgetispeed(&tio), static_cast<speed_t>(B460800));
  EXPECT_EQ(::cfgetospeed(&tio), static_cast<speed_t>(B460800));
  EXPECT_EQ(tio.c_cflag & CSIZE, static_cast<tcflag_t>(CS8));
  EXPECT_EQ(tio.c_cflag & (PARENB | CSTOPB), 0u);
  EXPECT_NE(tio.c_cflag & CRTSCTS, 0u);
  EXPECT_EQ(tio.c_lflag & (ICANON | ECHO | ISIG), 0u);
  EXPECT_EQ(tio.c_iflag & (IXON | ICRNL), 0u);
  EXPECT_EQ(tio.c_oflag & OPOST, 0u);
}

TEST(SerialStream, MissingPortIsNotFoundNamingThePath) {
  const auto [code, message] = error_of([] { open_port("/dev/ttyGLOVEKIT-missing"); });
  EXPECT_EQ(code, gk::util::Errc::not_found);
  EXPECT_NE(message.find("/dev/ttyGLOVEKIT-missing"), std::string::npos) << message;
  EXPECT_NE(message.find("does not exist"), std::string::npos) << message;
}

TEST(SerialStream, AFileThatIsNotATerminalIsRefused) {
  const std::string path = ::testing::TempDir() + "serial_not_a_tty.bin";
  std::ofstream(path) << "not a port";
  for (const std::string &p : {path, std::string("/dev/null")}) {
    const auto [code, message] = error_of([&] { open_port(p); });
    EXPECT_EQ(code, gk::util::Errc::invalid_argument) << p;
    EXPECT_NE(message.find("is not a serial port"), std::string::npos) << message;
    EXPECT_NE(message.find(p), std::string::npos) << message;
  }
  std::remove(path.c_str());
}

TEST(SerialStream, NonStandardBaudIsRefusedWithTheList) {
  Pty pty;
  for (const std::uint32_t baud : {0u, 12345u, 1000000u}) {
    const auto [code, message] = error_of([&] { open_port(pty.slave_path(), baud); });
    EXPECT_EQ(code, gk::util::Errc::invalid_argument) << baud;
    EXPECT_NE(message.find("baud=" + std::to_string(baud)), std::string::npos) << message;
    EXPECT_NE(message.find("115200, 230400, 460800, 921600"), std::string::npos) << message;
  }
  for (const std::uint32_t baud : gk::transport::standard_baud_rates()) {
    EXPECT_NO_THROW(open_port(pty.slave_path(), baud)) << baud;  // each opened and released
  }
}

TEST(SerialStream, FlowControlNames) {
  EXPECT_EQ(gk::transport::parse_flow_control("none"), FlowControl::None);
  EXPECT_EQ(gk::transport::parse_flow_control("rtscts"), FlowControl::RtsCts);
  EXPECT_EQ(gk::transport::parse_flow_control("xonxoff"), std::nullopt);
  EXPECT_EQ(gk::transport::parse_flow_control(""), std::nullopt);
}

TEST(SerialStream, ASecondOpenIsRefusedAsBusyUntilTheFirstCloses) {
  Pty pty;
  auto first = open_port(pty.slave_path());
  const auto [code, message] = error_of([&] { open_port(pty.slave_path()); });
  EXPECT_EQ(code, gk::util::Errc::io);
  EXPECT_NE(message.find("busy"), std::string::npos) << message;
  EXPECT_NE(message.find(pty.slave_path()), std::string::npos) << message;
  first->close();  // releases the port at once, before the object goes
  EXPECT_NO_THROW(open_port(pty.slave_path()));
}

TEST(SerialStream, PermissionDeniedCarriesTheDialoutHint) {
  const std::string path = ::testing::TempDir() + "serial_no_access";
  std::ofstream(path) << "x";
  ASSERT_EQ(::chmod(path.c_str(), 0), 0);
  auto check = [&]() -> bool {
    const auto [code, message] = error_of([&] { open_port(path); });
    return code == gk::util::Errc::permission_denied && message.find(path) != std::string::npos &&
           message.find("sudo usermod -aG dialout $USER, then log in again") != std::string::npos;
  };
  if (::geteuid() != 0) {
    EXPECT_TRUE(check());
  } else {
    // Root opens anything: check as an unprivileged user in a child process.
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      if (::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(2);
      ::_exit(check() ? 0 : 1);
    }
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << "2: could not drop privileges, 1: wrong error";
  }
  std::remove(path.c_str());
}

TEST(SerialStream, PeerClosingIsDisconnectedWithAMessage) {
  Pty pty;
  auto port = open_port(pty.slave_path());
  const std::uint8_t hello[] = {1, 2, 3};
  ASSERT_EQ(::write(pty.master(), hello, sizeof hello), 3);
  std::array<std::uint8_t, 16> buffer{};
  auto r = port->read(buffer, std::chrono::seconds(5));
  ASSERT_EQ(r.status, IoStatus::Ok);
  EXPECT_EQ(r.bytes, 3u);
  pty.close_master();
  r = port->read(buffer, std::chrono::seconds(5));
  EXPECT_EQ(r.status, IoStatus::Disconnected);
  EXPECT_NE(port->error_message().find("hung up"), std::string::npos) << port->error_message();
  EXPECT_NE(port->describe().find(pty.slave_path()), std::string::npos);  // the engine prefixes it
  // It stays disconnected (no spin on a dead port returning Ok with 0 bytes).
  EXPECT_EQ(port->read(buffer, std::chrono::milliseconds(10)).status, IoStatus::Disconnected);
  const std::uint8_t cmd[] = {0};
  EXPECT_EQ(port->write(cmd).status, IoStatus::Disconnected);
}

TEST(SerialStream, TimeoutWhenNothingArrives) {
  Pty pty;
  auto port = open_port(pty.slave_path());
  std::array<std::uint8_t, 16> buffer{};
  const auto r = port->read(buffer, std::chrono::milliseconds(1));
  EXPECT_EQ(r.status, IoStatus::Timeout);
  EXPECT_EQ(r.bytes, 0u);
}

TEST(SerialStream, CloseFromAnotherThreadWakesABlockedRead) {
  Pty pty;
  auto port = open_port(pty.slave_path());
  std::atomic<int> status{-1};
  std::atomic<bool> entered{false};
  std::thread reader([&] {
    std::array<std::uint8_t, 16> buffer{};
    entered.store(true);
    // Nothing is ever written: only close() can end this before its 60 s (then: Timeout).
    status.store(static_cast<int>(port->read(buffer, std::chrono::seconds(60)).status));
  });
  while (!entered.load()) std::this_thread::yield();
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // let it reach poll()
  port->close();
  reader.join();
  EXPECT_EQ(status.load(), static_cast<int>(IoStatus::Closed));
  std::array<std::uint8_t, 16> buffer{};
  EXPECT_EQ(port->read(buffer, std::chrono::seconds(1)).status, IoStatus::Closed);
  const std::uint8_t cmd[] = {0};
  EXPECT_EQ(port->write(cmd).status, IoStatus::Closed);
  EXPECT_NO_THROW(open_port(pty.slave_path()));  // released by the reader on its way out
}

TEST(SerialStream, WriteTimesOutWhenThePeerDoesNotRead) {
  Pty pty;
  SerialOptions o;
  o.baud = 115200;
  o.write_timeout = std::chrono::milliseconds(50);
  auto port = SerialStream::open(pty.slave_path(), o);
  // Nobody reads the master: the pty's queue fills and write() gives up after its timeout.
  std::vector<std::uint8_t> big(1 << 20, 0x55);
  const auto w = port->write(big);
  EXPECT_EQ(w.status, IoStatus::Timeout);
  EXPECT_GT(w.bytes, 0u);
  EXPECT_LT(w.bytes, big.size());
  EXPECT_NE(port->error_message().find("timed out"), std::string::npos) << port->error_message();
}

}  // namespace
