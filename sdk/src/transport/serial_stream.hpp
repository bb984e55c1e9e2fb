// SPDX-License-Identifier: Apache-2.0
// serial://PATH?baud=N&flow=none|rtscts: a serial port (Bluetooth SPP rfcomm, USB CDC-ACM, a UART
// adapter, or the emulated firmware's pty) as a byte stream. One file per platform implements
// it: serial_posix.cpp (termios: Linux, macOS) and serial_win32.cpp (COM ports: serial://COM3),
// beside serial_common.cpp, which holds what they share.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "transport/byte_stream.hpp"

namespace gk::transport {

enum class FlowControl {
  None,    ///< no flow control (the default; Bluetooth SPP and USB CDC links do their own)
  RtsCts,  ///< hardware handshake on the RTS/CTS lines (UART adapters wired for it)
};

struct SerialOptions {
  std::uint32_t baud = 115200;  ///< line rate, bits/s; one of standard_baud_rates()
  FlowControl flow = FlowControl::None;
  /// How long write() waits for the port to take all bytes (a full transmit queue, CTS held
  /// low) before it returns IoStatus::Timeout with the bytes written so far.
  std::chrono::milliseconds write_timeout{1000};
};

/// The rates this build accepts, ascending (the standard termios rates from 1200 to 921600).
std::span<const std::uint32_t> standard_baud_rates();

/// "1200, 2400, ..., 921600": for messages that refuse a rate.
std::string baud_rate_list();

/// "none" or "rtscts"; nullopt for anything else.
std::optional<FlowControl> parse_flow_control(std::string_view text);
std::string_view flow_control_name(FlowControl flow);

/// An open serial port in raw mode, 8 data bits, no parity, 1 stop bit, held exclusively
/// (POSIX: TIOCEXCL and an flock; Windows: a COM port opened without sharing), so a second
/// GloveKit process or a terminal program cannot share it.
/// read() is for one thread; write() and close() may be called from any thread.
class SerialStream final : public ByteStream {
 public:
  /// Opens and configures @p path (POSIX: a device file; Windows: COM3, or \\.\COM12, or a
  /// device path). Throws util::Error: Errc::invalid_argument for a rate
  /// outside standard_baud_rates() or a path that is not a terminal device; Errc::not_found
  /// for a missing port (naming it); Errc::permission_denied when the OS refuses access (on
  /// Linux with the dialout-group hint); Errc::io when the port is in use by another program
  /// or the OS refuses the settings.
  static std::unique_ptr<SerialStream> open(const std::string &path, const SerialOptions &options);

  ~SerialStream() override;

  /// Waits at most @p timeout for the first byte, then returns what is there. Disconnected
  /// (with error_message()) when the port hangs up: the peer closed the pty master, the
  /// Bluetooth link dropped, the USB adapter was pulled.
  IoResult read(std::span<std::uint8_t> buffer, std::chrono::nanoseconds timeout) override;
  IoResult write(std::span<const std::uint8_t> bytes) override;
  /// Wakes a blocked read() or write() at once (POSIX: through a self-pipe; Windows: an event
  /// beside the overlapped I/O's); the port is released as soon as no call is inside it.
  void close() override;
  std::string describe() const override;
  std::string error_message() const override;
  /// Opens path() again with options(): the port a Bluetooth glove comes back on when it is in
  /// range again, or a USB adapter's node when it is plugged back in (udev gives it the same
  /// /dev/serial/by-id name).
  Reopener reopener() const override;

  const std::string &path() const { return path_; }
  const SerialOptions &options() const { return options_; }

 private:
#if defined(_WIN32)
  SerialStream(std::string path, const SerialOptions &options, void *port, void *close_event,
               void *read_event, void *write_event);
#else
  SerialStream(std::string path, const SerialOptions &options, int fd, int wake_read,
               int wake_write);
#endif
  bool enter();                         // false when closed; counts a call inside
  void leave();                         // releases the fds if closed meanwhile
  void release_locked();                // mutex_ held; per platform
  void set_error(std::string message);  // for error_message()
  IoResult fail(IoStatus status, std::string message);

  const std::string path_;
  const SerialOptions options_;
  const std::string description_;

  mutable std::mutex mutex_;  // guards the fds' (handles') lifetime, active_, closed_, error_
#if defined(_WIN32)
  // HANDLEs, kept as void * so that this header does not pull in <windows.h>.
  void *port_ = nullptr;         // the COM port, opened for overlapped I/O
  void *close_event_ = nullptr;  // manual-reset: close() sets it, every wait in read/write sees it
  void *read_event_ = nullptr;   // the OVERLAPPED events of the one reader and the one writer
  void *write_event_ = nullptr;
#else
  int fd_ = -1;
  int wake_read_ = -1;  // self-pipe: close() writes a byte, poll() in read/write sees it
  int wake_write_ = -1;
#endif
  int active_ = 0;  // read()/write() calls inside the fds
  bool closed_ = false;
  std::string error_;
};

}  // namespace gk::transport
