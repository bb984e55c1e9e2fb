// SPDX-License-Identifier: Apache-2.0
// SerialStream's Win32 backend (serial_win32.cpp), built by scripts/build-windows.sh and run under
// wine by scripts/test-windows.sh. The refusals need no port. The rest runs on a COM port that
// wine maps to a Linux pty (a dosdevices symlink, comN -> /dev/pts/M) whose master is held by
// tests/transport/win32_pty_peer.py: it echoes every byte and, on the hang-up command, closes the
// master as a pulled USB adapter or a dropped Bluetooth link would. GK_TEST_COM_PORT names that
// port ("COM5"); without it those tests are skipped and say why.
#include <gtest/gtest.h>
#include <windows.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <numeric>
#include <string>
#include <thread>
#include <vector>

#include "transport/serial_stream.hpp"
#include "util/error.hpp"

namespace {

using gk::transport::IoStatus;
using gk::transport::SerialOptions;
using gk::transport::SerialStream;
using namespace std::chrono_literals;

// What win32_pty_peer.py takes for "close the master now".
constexpr std::array<std::uint8_t, 8> kHangupCommand = {0xFF, 'H', 'A', 'N', 'G', 'U', 'P', '\n'};

template <typename F>
std::pair<std::optional<gk::util::Errc>, std::string> error_of(F &&f) {
  try {
    f();
  } catch (const gk::util::Error &e) {
    return {e.code(), e.what()};
  }
  return {std::nullopt, "no error thrown"};
}

std::unique_ptr<SerialStream> open_port(const std::string &path, std::uint32_t baud = 115200) {
  SerialOptions o;
  o.baud = baud;
  return SerialStream::open(path, o);
}

std::string echo_port() {
  const char *port = std::getenv("GK_TEST_COM_PORT");
  return port != nullptr ? std::string(port) : std::string();
}

#define GK_NEED_ECHO_PORT(port)                                                        \
  const std::string port = echo_port();                                                \
  if (port.empty()) {                                                                  \
    GTEST_SKIP() << "GK_TEST_COM_PORT is not set (scripts/test-windows.sh maps a COM " \
                    "port to a pty and sets it)";                                      \
  }

// Wine exports wine_get_version from its ntdll; Windows does not.
bool under_wine() {
  const HMODULE ntdll = ::GetModuleHandleW(L"ntdll.dll");
  return ntdll != nullptr && ::GetProcAddress(ntdll, "wine_get_version") != nullptr;
}

// Reads until @p want bytes came or @p budget passed.
std::vector<std::uint8_t> read_bytes(SerialStream &port, std::size_t want,
                                     std::chrono::milliseconds budget) {
  std::vector<std::uint8_t> got;
  std::array<std::uint8_t, 512> buffer{};
  const auto deadline = std::chrono::steady_clock::now() + budget;
  while (got.size() < want && std::chrono::steady_clock::now() < deadline) {
    const auto r = port.read(buffer, 100ms);
    if (r.status == IoStatus::Ok) {
      got.insert(got.end(), buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(r.bytes));
    } else if (r.status != IoStatus::Timeout) {
      ADD_FAILURE() << "read: status " << static_cast<int>(r.status) << ": "
                    << port.error_message();
      break;
    }
  }
  return got;
}

TEST(SerialWin32, AMissingPortIsNotFoundAndNamed) {
  const auto [code, message] = error_of([] { open_port("COM219"); });
  EXPECT_EQ(code, gk::util::Errc::not_found) << message;
  EXPECT_NE(message.find("'COM219' does not exist"), std::string::npos) << message;
}

TEST(SerialWin32, BadOptionsAreRefusedBeforeThePortIsTouched) {
  const auto [baud_code, baud_message] = error_of([] { open_port("COM219", 12345); });
  EXPECT_EQ(baud_code, gk::util::Errc::invalid_argument);
  EXPECT_NE(baud_message.find("baud=12345 is not a standard rate"), std::string::npos)
      << baud_message;
  const auto [empty_code, empty_message] = error_of([] { open_port(""); });
  EXPECT_EQ(empty_code, gk::util::Errc::invalid_argument);
  EXPECT_NE(empty_message.find("serial://COM3"), std::string::npos) << empty_message;
}

TEST(SerialWin32, AFileThatIsNotAPortIsRefused) {
  // NUL is a character device but has no COM settings.
  const auto [code, message] = error_of([] { open_port("NUL"); });
  EXPECT_EQ(code, gk::util::Errc::invalid_argument) << message;
  EXPECT_NE(message.find("not a serial port"), std::string::npos) << message;
}

TEST(SerialWin32, EchoesBytesBothWaysAndDescribesItself) {
  GK_NEED_ECHO_PORT(port_name);
  auto port = open_port(port_name, 921600);
  EXPECT_EQ(port->describe(), "serial://" + port_name + "?baud=921600");
  std::vector<std::uint8_t> sent(3000);
  std::iota(sent.begin(), sent.end(), std::uint8_t{0});  // every byte value, 0x00..0xFF
  const auto w = port->write(sent);
  ASSERT_EQ(w.status, IoStatus::Ok) << port->error_message();
  EXPECT_EQ(w.bytes, sent.size());
  const std::vector<std::uint8_t> got = read_bytes(*port, sent.size(), 5000ms);
  ASSERT_EQ(got.size(), sent.size());
  EXPECT_EQ(got, sent);
}

TEST(SerialWin32, AReadWithNothingToReadTimesOut) {
  GK_NEED_ECHO_PORT(port_name);
  auto port = open_port(port_name);
  std::array<std::uint8_t, 16> buffer{};
  const auto r = port->read(buffer, 300ms);
  EXPECT_EQ(r.status, IoStatus::Timeout) << port->error_message();
  EXPECT_EQ(r.bytes, 0u);
  // Still usable after the cancelled read.
  const std::array<std::uint8_t, 3> ping = {1, 2, 3};
  ASSERT_EQ(port->write(ping).status, IoStatus::Ok) << port->error_message();
  EXPECT_EQ(read_bytes(*port, 3, 3000ms), std::vector<std::uint8_t>(ping.begin(), ping.end()));
}

TEST(SerialWin32, CloseWakesABlockedRead) {
  GK_NEED_ECHO_PORT(port_name);
  auto port = open_port(port_name);
  std::atomic<int> status{-1};
  std::thread reader([&] {
    std::array<std::uint8_t, 16> buffer{};
    // Far longer than the test: only close() can end this read before the timeout.
    status = static_cast<int>(port->read(buffer, 60s).status);
  });
  std::this_thread::sleep_for(200ms);
  port->close();
  reader.join();
  EXPECT_EQ(status.load(), static_cast<int>(IoStatus::Closed));
  std::array<std::uint8_t, 4> buffer{};
  EXPECT_EQ(port->read(buffer, 10ms).status, IoStatus::Closed);
  EXPECT_EQ(port->write(buffer).status, IoStatus::Closed);
}

TEST(SerialWin32, ASecondOpenIsBusyAndTheFirstCloseFreesThePort) {
  GK_NEED_ECHO_PORT(port_name);
  if (under_wine()) {
    // Measured with wine 8.0: a second CreateFileW of a COM port with no sharing succeeds, so
    // the exclusivity that Windows itself enforces cannot be shown here.
    GTEST_SKIP() << "wine does not enforce a COM port's exclusive open (Windows does)";
  }
  {
    auto first = open_port(port_name);
    const auto [code, message] = error_of([&] { open_port(port_name); });
    EXPECT_EQ(code, gk::util::Errc::io) << message;
    EXPECT_NE(message.find("busy"), std::string::npos) << message;
    EXPECT_NE(message.find("another program has the port"), std::string::npos) << message;
  }
  auto again = open_port(port_name);
  EXPECT_EQ(again->describe(), "serial://" + port_name + "?baud=115200");
}

// Last: the peer's pty is gone afterwards.
TEST(SerialWin32, ZzTheOtherEndHangingUpIsDisconnected) {
  GK_NEED_ECHO_PORT(port_name);
  auto port = open_port(port_name);
  ASSERT_EQ(port->write(kHangupCommand).status, IoStatus::Ok) << port->error_message();
  std::array<std::uint8_t, 64> buffer{};
  IoStatus last = IoStatus::Timeout;
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (std::chrono::steady_clock::now() < deadline) {
    last = port->read(buffer, 200ms).status;
    if (last != IoStatus::Timeout && last != IoStatus::Ok) break;
  }
  EXPECT_EQ(last, IoStatus::Disconnected) << port->error_message();
  EXPECT_NE(port->error_message().find("hung up"), std::string::npos) << port->error_message();
}

}  // namespace
