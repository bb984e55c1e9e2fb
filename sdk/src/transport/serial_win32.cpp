// SPDX-License-Identifier: Apache-2.0
// serial://: the Win32 COM port backend (serial://COM3?baud=115200). Compiled on Windows builds
// instead of serial_posix.cpp; the options, messages and call bookkeeping they share are in
// serial_common.cpp.
//
// The port is opened for overlapped I/O, so that every wait is a WaitForMultipleObjects() on the
// operation's event and on close_event_: close() from another thread wakes a blocked read() or
// write() at once, like the self-pipe of the POSIX backend. A read waits for EV_RXCHAR
// (WaitCommEvent) and then takes what the input queue holds (ClearCommError's cbInQue) with a
// ReadFile that returns at once (COMMTIMEOUTS MAXDWORD, 0, 0). The classic "return on the first
// byte" timeouts (MAXDWORD, MAXDWORD, T) were tried first: wine 8 completes such a read only when
// the buffer is full, so the last bytes of a burst never came.
#include <windows.h>

#include <algorithm>
#include <string>
#include <utility>

#include "transport/serial_common.hpp"
#include "transport/serial_stream.hpp"
#include "util/error.hpp"
#include "util/win32_error.hpp"

namespace gk::transport {
namespace {

COMMTIMEOUTS comm_timeouts(const SerialOptions &options) {
  COMMTIMEOUTS t{};
  t.ReadIntervalTimeout = MAXDWORD;  // with both totals 0: return at once with what is there
  t.ReadTotalTimeoutMultiplier = 0;
  t.ReadTotalTimeoutConstant = 0;
  t.WriteTotalTimeoutMultiplier = 0;
  t.WriteTotalTimeoutConstant = static_cast<DWORD>(options.write_timeout.count());
  return t;
}

// Closes a handle on scope exit unless released: open() has many ways to fail.
class HandleGuard {
 public:
  explicit HandleGuard(HANDLE h) : h_(h) {}
  ~HandleGuard() {
    if (h_ != nullptr && h_ != INVALID_HANDLE_VALUE) ::CloseHandle(h_);
  }
  HandleGuard(const HandleGuard &) = delete;
  HandleGuard &operator=(const HandleGuard &) = delete;
  HANDLE get() const { return h_; }
  HANDLE release() { return std::exchange(h_, nullptr); }

 private:
  HANDLE h_;
};

// "COM3" -> "\\.\COM3": the device namespace, without which COM10 and above do not open (and
// which the lower ones accept too). Anything else (a "\\.\" path, a device path) is kept.
std::wstring device_name(const std::string &path) {
  std::string name = path;
  const bool com =
      name.size() > 3 && (name[0] == 'C' || name[0] == 'c') && (name[1] == 'O' || name[1] == 'o') &&
      (name[2] == 'M' || name[2] == 'm') &&
      std::all_of(name.begin() + 3, name.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (com) name = "\\\\.\\" + name;
  const int n =
      ::MultiByteToWideChar(CP_UTF8, 0, name.data(), static_cast<int>(name.size()), nullptr, 0);
  std::wstring wide(static_cast<std::size_t>(std::max(n, 0)), L'\0');
  if (n > 0) {
    ::MultiByteToWideChar(CP_UTF8, 0, name.data(), static_cast<int>(name.size()), wide.data(), n);
  }
  return wide;
}

// Errors of a read or write that mean the port itself went away: a USB adapter pulled, a
// Bluetooth SPP link dropped, the driver torn down. (ERROR_OPERATION_ABORTED is one too unless
// our own close() or timeout cancelled the operation; the callers tell those apart.)
bool port_gone(DWORD err) {
  switch (err) {
    case ERROR_OPERATION_ABORTED:
    case ERROR_DEVICE_REMOVED:
    case ERROR_DEVICE_NOT_CONNECTED:
    case ERROR_BAD_COMMAND:
    case ERROR_GEN_FAILURE:
    case ERROR_NOT_READY:
    case ERROR_ACCESS_DENIED:
    case ERROR_INVALID_HANDLE:
    case ERROR_BROKEN_PIPE:
    case ERROR_FILE_NOT_FOUND:
      return true;
    default:
      return false;
  }
}

// Milliseconds for a wait, rounded up so that it never ends before its deadline.
DWORD wait_ms(std::chrono::steady_clock::time_point deadline) {
  const auto left = deadline - std::chrono::steady_clock::now();
  if (left <= std::chrono::steady_clock::duration::zero()) return 0;
  const auto ms = std::chrono::ceil<std::chrono::milliseconds>(left).count();
  return static_cast<DWORD>(std::min<decltype(ms)>(ms, 60'000));
}

}  // namespace

std::unique_ptr<SerialStream> SerialStream::open(const std::string &path,
                                                 const SerialOptions &options) {
  serial_detail::check_options(path, options, "serial://COM3?baud=115200 (the port's COM name)");
  // No sharing (dwShareMode 0): a COM port has one owner; a second opener gets ACCESS_DENIED.
  // files-check: allow (a COM port, not a file)
  HandleGuard port(::CreateFileW(device_name(path).c_str(), GENERIC_READ | GENERIC_WRITE, 0,
                                 nullptr, OPEN_EXISTING, FILE_FLAG_OVERLAPPED, nullptr));
  if (port.get() == INVALID_HANDLE_VALUE) {
    const DWORD e = ::GetLastError();
    if (e == ERROR_FILE_NOT_FOUND || e == ERROR_PATH_NOT_FOUND || e == ERROR_BAD_NETPATH) {
      serial_detail::raise_missing(path);
    }
    if (e == ERROR_ACCESS_DENIED || e == ERROR_SHARING_VIOLATION) {
      // Windows gives COM ports no per-user permissions: access denied is the port's owner.
      serial_detail::raise_busy(path, "has the port",
                                "another GloveKit app, a terminal program or a Bluetooth tool");
    }
    if (e == ERROR_SEM_TIMEOUT || e == ERROR_DEVICE_NOT_CONNECTED || e == ERROR_GEN_FAILURE) {
      util::raise(util::Errc::not_found,
                  "serial port '{}' has no device behind it ({}; is the glove paired and on?)",
                  path, util::win32_error_text(e));
    }
    util::raise(util::Errc::io, "cannot open serial port '{}': {}", path,
                util::win32_error_text(e));
  }
  DCB dcb{};
  dcb.DCBlength = sizeof dcb;
  if (::GetFileType(port.get()) != FILE_TYPE_CHAR || ::GetCommState(port.get(), &dcb) == 0) {
    util::raise(util::Errc::invalid_argument,
                "'{}' is not a serial port (no COM port settings); give the port's name, e.g. "
                "serial://COM3",
                path);
  }
  // Raw 8N1, binary: no parity checks, no XON/XOFF, no character replacement, and errors do not
  // abort the I/O (fAbortOnError would stop every read until ClearCommError).
  dcb.BaudRate = options.baud;
  dcb.ByteSize = 8;
  dcb.Parity = NOPARITY;
  dcb.StopBits = ONESTOPBIT;
  dcb.fBinary = TRUE;
  dcb.fParity = FALSE;
  dcb.fOutxCtsFlow = options.flow == FlowControl::RtsCts ? TRUE : FALSE;
  dcb.fRtsControl =
      options.flow == FlowControl::RtsCts ? RTS_CONTROL_HANDSHAKE : RTS_CONTROL_ENABLE;
  dcb.fOutxDsrFlow = FALSE;
  dcb.fDtrControl = DTR_CONTROL_ENABLE;
  dcb.fDsrSensitivity = FALSE;
  dcb.fOutX = FALSE;
  dcb.fInX = FALSE;
  dcb.fErrorChar = FALSE;
  dcb.fNull = FALSE;
  dcb.fAbortOnError = FALSE;
  if (::SetCommState(port.get(), &dcb) == 0) {
    util::raise(util::Errc::io, "cannot configure serial port '{}' (raw 8N1, {} baud, flow {}): {}",
                path, options.baud, flow_control_name(options.flow),
                util::win32_error_text(::GetLastError()));
  }
  COMMTIMEOUTS timeouts = comm_timeouts(options);
  if (::SetCommTimeouts(port.get(), &timeouts) == 0 || ::SetCommMask(port.get(), EV_RXCHAR) == 0) {
    util::raise(util::Errc::io, "cannot set the timeouts of serial port '{}': {}", path,
                util::win32_error_text(::GetLastError()));
  }
  // The input queue is deliberately not purged: the emulated firmware's boot hello waits there
  // (firmware/README.md), as in the POSIX backend.
  HandleGuard close_event(::CreateEventW(nullptr, TRUE, FALSE, nullptr));
  HandleGuard read_event(::CreateEventW(nullptr, TRUE, FALSE, nullptr));
  HandleGuard write_event(::CreateEventW(nullptr, TRUE, FALSE, nullptr));
  if (close_event.get() == nullptr || read_event.get() == nullptr || write_event.get() == nullptr) {
    util::raise(util::Errc::io, "serial port '{}': cannot create the I/O events: {}", path,
                util::win32_error_text(::GetLastError()));
  }
  return std::unique_ptr<SerialStream>(new SerialStream(path, options, port.release(),
                                                        close_event.release(), read_event.release(),
                                                        write_event.release()));
}

SerialStream::SerialStream(std::string path, const SerialOptions &options, void *port,
                           void *close_event, void *read_event, void *write_event)
    : path_(std::move(path)),
      options_(options),
      description_(serial_detail::description(path_, options)),
      port_(port),
      close_event_(close_event),
      read_event_(read_event),
      write_event_(write_event) {}

SerialStream::~SerialStream() {
  std::lock_guard lock(mutex_);
  closed_ = true;
  release_locked();  // no call can be inside: destroying a stream in use is the caller's bug
}

void SerialStream::release_locked() {
  // Closing the port handle gives it back at once: the next CreateFileW (ours or another
  // program's) succeeds.
  for (void **h : {&port_, &close_event_, &read_event_, &write_event_}) {
    if (*h != nullptr) ::CloseHandle(static_cast<HANDLE>(*h));
    *h = nullptr;
  }
}

IoResult SerialStream::read(std::span<std::uint8_t> buffer, std::chrono::nanoseconds timeout) {
  if (!enter()) return {IoStatus::Closed, 0};
  struct Leave {
    SerialStream &s;
    ~Leave() { s.leave(); }
  } leave_on_return{*this};
  // The handles stay valid while we are counted in active_.
  const HANDLE port = static_cast<HANDLE>(port_);
  const HANDLE waits[2] = {static_cast<HANDLE>(read_event_), static_cast<HANDLE>(close_event_)};
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration_cast<std::chrono::steady_clock::duration>(timeout);
  const auto gone_or_error = [&](const char *what, DWORD e) {
    if (port_gone(e)) {
      return fail(IoStatus::Disconnected, serial_detail::hangup_message(util::win32_error_text(e)));
    }
    return fail(IoStatus::Error, std::string(what) + ": " + util::win32_error_text(e));
  };
  // How many bytes wait in the input queue; nullopt with the error when the port is gone.
  const auto queued = [&](DWORD &out_error) -> std::optional<DWORD> {
    DWORD errors = 0;
    COMSTAT stat{};
    if (::ClearCommError(port, &errors, &stat) == 0) {
      out_error = ::GetLastError();
      return std::nullopt;
    }
    return stat.cbInQue;
  };
  for (;;) {
    DWORD e = 0;
    const std::optional<DWORD> in_queue = queued(e);
    if (!in_queue) return gone_or_error("ClearCommError", e);
    if (*in_queue > 0) {
      const auto want = static_cast<DWORD>(std::min<std::size_t>(buffer.size(), *in_queue));
      OVERLAPPED ov{};
      ov.hEvent = waits[0];
      DWORD n = 0;
      if (::ReadFile(port, buffer.data(), want, nullptr, &ov) == 0 &&
          ::GetLastError() != ERROR_IO_PENDING) {
        return gone_or_error("ReadFile", ::GetLastError());
      }
      // The timeouts make this read return at once; the wait only collects its result.
      if (::GetOverlappedResult(port, &ov, &n, TRUE) == 0) {
        return gone_or_error("ReadFile", ::GetLastError());
      }
      if (n > 0) return {IoStatus::Ok, n};
    }
    if (std::chrono::steady_clock::now() >= deadline) return {IoStatus::Timeout, 0};
    // Nothing there: wait for the next byte, for close(), or for the deadline.
    OVERLAPPED ov{};
    ov.hEvent = waits[0];
    DWORD mask = 0;
    DWORD n = 0;
    if (::WaitCommEvent(port, &mask, &ov) == 0) {
      e = ::GetLastError();
      if (e != ERROR_IO_PENDING) return gone_or_error("WaitCommEvent", e);
      const DWORD w = ::WaitForMultipleObjects(2, waits, FALSE, wait_ms(deadline));
      if (w != WAIT_OBJECT_0) {
        // Ends the pending WaitCommEvent (SetCommMask completes it), then collects it.
        ::SetCommMask(port, EV_RXCHAR);
        ::GetOverlappedResult(port, &ov, &n, TRUE);
        if (w == WAIT_OBJECT_0 + 1) return {IoStatus::Closed, 0};
        if (w == WAIT_FAILED) return gone_or_error("WaitForMultipleObjects", ::GetLastError());
        continue;  // the deadline passed: the top of the loop takes a last look
      }
    }
    if (::GetOverlappedResult(port, &ov, &n, TRUE) == 0) {
      e = ::GetLastError();
      if (e != ERROR_OPERATION_ABORTED) return gone_or_error("WaitCommEvent", e);
      // Aborted without our SetCommMask: wine ends a wait this way when its queue changes. The
      // top of the loop looks at the queue again (and ClearCommError fails on a port that is
      // really gone); a short wait on close_event_ keeps this from spinning.
      if (::WaitForSingleObject(waits[1], 1) == WAIT_OBJECT_0) return {IoStatus::Closed, 0};
    }
  }
}

IoResult SerialStream::write(std::span<const std::uint8_t> bytes) {
  if (!enter()) return {IoStatus::Closed, 0};
  struct Leave {
    SerialStream &s;
    ~Leave() { s.leave(); }
  } leave_on_return{*this};
  const HANDLE port = static_cast<HANDLE>(port_);
  const HANDLE waits[2] = {static_cast<HANDLE>(write_event_), static_cast<HANDLE>(close_event_)};
  const auto deadline = std::chrono::steady_clock::now() + options_.write_timeout;
  std::size_t done = 0;
  while (done < bytes.size()) {
    OVERLAPPED ov{};
    ov.hEvent = waits[0];
    ::ResetEvent(waits[0]);
    const auto chunk = static_cast<DWORD>(std::min<std::size_t>(bytes.size() - done, 1u << 20));
    DWORD n = 0;
    bool cancelled = false;
    if (::WriteFile(port, bytes.data() + done, chunk, nullptr, &ov) == 0) {
      const DWORD e = ::GetLastError();
      if (e != ERROR_IO_PENDING) {
        set_error(port_gone(e)
                      ? "the port hung up while writing (" + util::win32_error_text(e) + ")"
                      : "WriteFile: " + util::win32_error_text(e));
        return {port_gone(e) ? IoStatus::Disconnected : IoStatus::Error, done};
      }
      const DWORD w = ::WaitForMultipleObjects(2, waits, FALSE, wait_ms(deadline));
      if (w != WAIT_OBJECT_0) {
        ::CancelIoEx(port, &ov);
        cancelled = true;
        if (w == WAIT_OBJECT_0 + 1) {
          ::GetOverlappedResult(port, &ov, &n, TRUE);
          return {IoStatus::Closed, done + n};
        }
      }
    }
    if (::GetOverlappedResult(port, &ov, &n, TRUE) == 0) {
      const DWORD e = ::GetLastError();
      if (!(e == ERROR_OPERATION_ABORTED && cancelled)) {
        set_error(port_gone(e)
                      ? "the port hung up while writing (" + util::win32_error_text(e) + ")"
                      : "WriteFile: " + util::win32_error_text(e));
        return {port_gone(e) ? IoStatus::Disconnected : IoStatus::Error, done};
      }
    }
    done += n;
    // A short write is the port's own write timeout (WriteTotalTimeoutConstant, set to
    // write_timeout at open), or our wait ending first: the transmit queue did not drain (a slow
    // link, or CTS held low with flow=rtscts).
    if (done < bytes.size() &&
        (cancelled || (n < chunk && std::chrono::steady_clock::now() >= deadline))) {
      set_error(serial_detail::write_timeout_message(options_, done, bytes.size()));
      return {IoStatus::Timeout, done};
    }
  }
  return {IoStatus::Ok, done};
}

void SerialStream::close() {
  std::lock_guard lock(mutex_);
  if (closed_) return;
  closed_ = true;
  // Manual-reset and never reset: every wait inside read/write sees it, and so do later ones.
  ::SetEvent(static_cast<HANDLE>(close_event_));
  if (active_ == 0) release_locked();
}

}  // namespace gk::transport
