// SPDX-License-Identifier: Apache-2.0
// serial://: POSIX termios backend (Linux, macOS). Compiled on every non-Windows build; what it
// shares with serial_win32.cpp (options, messages, call bookkeeping) is in serial_common.cpp.
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#if defined(__APPLE__)
#include <IOKit/serial/ioss.h>  // IOSSIOSPEED: rates above 230400, which macOS has no B-constant for
#endif

#include <algorithm>
#include <cstring>
#include <utility>

#include "transport/serial_common.hpp"
#include "transport/serial_stream.hpp"
#include "util/error.hpp"

namespace gk::transport {
namespace {

// The termios code of a rate; nullopt where this platform has none (macOS above 230400: set
// through IOSSIOSPEED instead).
std::optional<speed_t> termios_speed(std::uint32_t baud) {
  switch (baud) {
    case 1200:
      return B1200;
    case 2400:
      return B2400;
    case 4800:
      return B4800;
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
#if defined(B460800)
    case 460800:
      return B460800;
#endif
#if defined(B921600)
    case 921600:
      return B921600;
#endif
    default:
      return std::nullopt;
  }
}

std::string errno_text(int e) { return std::strerror(e); }

#if defined(__linux__)
constexpr const char *kPermissionHint =
    "add yourself to the dialout group: sudo usermod -aG dialout $USER, then log in again";
#else
constexpr const char *kPermissionHint = "check the permissions of the device file";
#endif

// Closes a descriptor on scope exit unless released: open() has many ways to fail.
class FdGuard {
 public:
  explicit FdGuard(int fd) : fd_(fd) {}
  ~FdGuard() {
    if (fd_ >= 0) ::close(fd_);
  }
  FdGuard(const FdGuard &) = delete;
  FdGuard &operator=(const FdGuard &) = delete;
  int get() const { return fd_; }
  int release() { return std::exchange(fd_, -1); }

 private:
  int fd_;
};

bool set_nonblocking_cloexec(int fd) {
  const int fl = ::fcntl(fd, F_GETFL);
  const int fdf = ::fcntl(fd, F_GETFD);
  return fl >= 0 && fdf >= 0 && ::fcntl(fd, F_SETFL, fl | O_NONBLOCK) == 0 &&
         ::fcntl(fd, F_SETFD, fdf | FD_CLOEXEC) == 0;
}

// Milliseconds for poll(), rounded up so that a wait never ends before its deadline.
int poll_ms(std::chrono::steady_clock::time_point deadline) {
  const auto left = deadline - std::chrono::steady_clock::now();
  if (left <= std::chrono::steady_clock::duration::zero()) return 0;
  const auto ms = std::chrono::ceil<std::chrono::milliseconds>(left).count();
  return static_cast<int>(std::min<decltype(ms)>(ms, 60'000));
}

bool hangup_errno(int e) { return e == EIO || e == ENXIO || e == ENODEV || e == EPIPE; }

}  // namespace

std::unique_ptr<SerialStream> SerialStream::open(const std::string &path,
                                                 const SerialOptions &options) {
  serial_detail::check_options(
      path, options, "serial:///dev/ttyUSB0?baud=115200 (or /dev/rfcomm0, /dev/ttyACM0, a pty)");
  // O_NONBLOCK: open must not wait for carrier detect, and I/O waits in poll() where close()
  // can interrupt it. O_NOCTTY: the port must never become our controlling terminal.
  FdGuard fd(::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC));
  if (fd.get() < 0) {
    const int e = errno;
    if (e == ENOENT || e == ENOTDIR) serial_detail::raise_missing(path);
    if (e == ENXIO || e == ENODEV) {
      util::raise(util::Errc::not_found,
                  "serial port '{}' has no device behind it ({}; is the glove paired and on?)",
                  path, errno_text(e));
    }
    if (e == EACCES || e == EPERM) {
      util::raise(util::Errc::permission_denied, "no permission to open serial port '{}': {}", path,
                  kPermissionHint);
    }
    if (e == EBUSY) {
      serial_detail::raise_busy(path, "holds it exclusively",
                                "another GloveKit app, a terminal program or ModemManager");
    }
    util::raise(util::Errc::io, "cannot open serial port '{}': {}", path, errno_text(e));
  }
  termios tio{};
  if (::tcgetattr(fd.get(), &tio) != 0) {
    const int e = errno;
    if (e == ENOTTY || e == EINVAL) {
      util::raise(util::Errc::invalid_argument,
                  "'{}' is not a serial port (not a terminal device); give the port's device "
                  "file, e.g. serial:///dev/ttyUSB0",
                  path);
    }
    util::raise(util::Errc::io, "cannot read the settings of serial port '{}': {}", path,
                errno_text(e));
  }
  // Two locks, as terminal programs keep them: flock() holds against every other opener that
  // asks (and against root, whom TIOCEXCL does not stop); TIOCEXCL makes other plain opens fail
  // with EBUSY.
  if (::flock(fd.get(), LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    if (e == EWOULDBLOCK) {
      serial_detail::raise_busy(path, "has it open and locked",
                                "another GloveKit app or a terminal program");
    }
    util::raise(util::Errc::io, "cannot lock serial port '{}': {}", path, errno_text(e));
  }
  if (::ioctl(fd.get(), TIOCEXCL) != 0) {
    util::raise(util::Errc::io, "cannot take serial port '{}' exclusively: {}", path,
                errno_text(errno));
  }
  // Raw 8N1: no line editing, echo, signals or CR/LF translation; the protocol is binary.
  ::cfmakeraw(&tio);
  tio.c_cflag &= static_cast<tcflag_t>(~(CSIZE | PARENB | CSTOPB | CRTSCTS));
  tio.c_cflag |= CS8 | CLOCAL | CREAD;
  if (options.flow == FlowControl::RtsCts) tio.c_cflag |= CRTSCTS;
  tio.c_iflag &= static_cast<tcflag_t>(~(IXON | IXOFF | IXANY));
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  const std::optional<speed_t> speed = termios_speed(options.baud);
  if (speed && (::cfsetispeed(&tio, *speed) != 0 || ::cfsetospeed(&tio, *speed) != 0)) {
    util::raise(util::Errc::io, "serial port '{}' refuses {} baud: {}", path, options.baud,
                errno_text(errno));
  }
  if (::tcsetattr(fd.get(), TCSANOW, &tio) != 0) {
    util::raise(util::Errc::io, "cannot configure serial port '{}' (raw 8N1, {} baud, flow {}): {}",
                path, options.baud, flow_control_name(options.flow), errno_text(errno));
  }
#if defined(__APPLE__)
  if (!speed) {
    speed_t custom = options.baud;
    if (::ioctl(fd.get(), IOSSIOSPEED, &custom) != 0) {
      util::raise(util::Errc::io, "serial port '{}' refuses {} baud: {}", path, options.baud,
                  errno_text(errno));
    }
  }
#else
  if (!speed) {
    util::raise(util::Errc::invalid_argument,
                "serial://{}: {} baud is not supported on this system", path, options.baud);
  }
#endif
  // The input queue is deliberately not flushed: the emulated firmware's boot hello waits there
  // (firmware/README.md), and a real glove's first bytes are as welcome as its later ones.
  int pipe_fds[2] = {-1, -1};
  if (::pipe(pipe_fds) != 0) {
    util::raise(util::Errc::io, "serial port '{}': cannot create the wake-up pipe: {}", path,
                errno_text(errno));
  }
  FdGuard wake_read(pipe_fds[0]);
  FdGuard wake_write(pipe_fds[1]);
  if (!set_nonblocking_cloexec(wake_read.get()) || !set_nonblocking_cloexec(wake_write.get())) {
    util::raise(util::Errc::io, "serial port '{}': cannot set up the wake-up pipe: {}", path,
                errno_text(errno));
  }
  return std::unique_ptr<SerialStream>(
      new SerialStream(path, options, fd.release(), wake_read.release(), wake_write.release()));
}

SerialStream::SerialStream(std::string path, const SerialOptions &options, int fd, int wake_read,
                           int wake_write)
    : path_(std::move(path)),
      options_(options),
      description_(serial_detail::description(path_, options)),
      fd_(fd),
      wake_read_(wake_read),
      wake_write_(wake_write) {}

SerialStream::~SerialStream() {
  std::lock_guard lock(mutex_);
  closed_ = true;
  release_locked();  // no call can be inside: destroying a stream in use is the caller's bug
}

void SerialStream::release_locked() {
  // Closing the port also drops its flock, so another program can open it at once.
  for (int *fd : {&fd_, &wake_read_, &wake_write_}) {
    if (*fd >= 0) ::close(*fd);
    *fd = -1;
  }
}

IoResult SerialStream::read(std::span<std::uint8_t> buffer, std::chrono::nanoseconds timeout) {
  if (!enter()) return {IoStatus::Closed, 0};
  struct Leave {
    SerialStream &s;
    ~Leave() { s.leave(); }
  } leave_on_return{*this};
  // fd_ and wake_read_ stay valid while we are counted in active_.
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration_cast<std::chrono::steady_clock::duration>(timeout);
  for (;;) {
    pollfd fds[2] = {{fd_, POLLIN, 0}, {wake_read_, POLLIN, 0}};
    const int r = ::poll(fds, 2, poll_ms(deadline));
    if (r < 0) {
      if (errno == EINTR) continue;
      return fail(IoStatus::Error, "poll: " + errno_text(errno));
    }
    if (fds[1].revents != 0) return {IoStatus::Closed, 0};
    if (r == 0) {
      if (std::chrono::steady_clock::now() >= deadline) return {IoStatus::Timeout, 0};
      continue;
    }
    if ((fds[0].revents & POLLNVAL) != 0) {
      return fail(IoStatus::Error, "poll: the port's descriptor is not open");
    }
    const ::ssize_t n = ::read(fd_, buffer.data(), buffer.size());
    if (n > 0) return {IoStatus::Ok, static_cast<std::size_t>(n)};
    const int e = n < 0 ? errno : 0;
    if (n < 0 && e == EINTR) continue;
    if (n < 0 && (e == EAGAIN || e == EWOULDBLOCK) && (fds[0].revents & (POLLHUP | POLLERR)) == 0) {
      continue;  // woken without data (another reader of the tty took it): wait again
    }
    if (n == 0 || hangup_errno(e) || e == EAGAIN || e == EWOULDBLOCK) {
      // A tty read gives 0 or EIO after a hang-up: the pty master was closed, the rfcomm link
      // dropped, the USB adapter was unplugged.
      return fail(IoStatus::Disconnected,
                  serial_detail::hangup_message(n < 0 ? errno_text(e) : std::string()));
    }
    return fail(IoStatus::Error, fmt::format("read: {}", errno_text(e)));
  }
}

IoResult SerialStream::write(std::span<const std::uint8_t> bytes) {
  if (!enter()) return {IoStatus::Closed, 0};
  struct Leave {
    SerialStream &s;
    ~Leave() { s.leave(); }
  } leave_on_return{*this};
  const auto deadline = std::chrono::steady_clock::now() + options_.write_timeout;
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ::ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    const int e = n < 0 ? errno : EAGAIN;
    if (e == EINTR) continue;
    if (hangup_errno(e)) {
      set_error(fmt::format("the port hung up while writing ({})", errno_text(e)));
      return {IoStatus::Disconnected, done};
    }
    if (e != EAGAIN && e != EWOULDBLOCK) {
      set_error(fmt::format("write: {}", errno_text(e)));
      return {IoStatus::Error, done};
    }
    // The transmit queue is full (a slow link, or CTS held low with flow=rtscts): wait for room.
    pollfd fds[2] = {{fd_, POLLOUT, 0}, {wake_read_, POLLIN, 0}};
    const int r = ::poll(fds, 2, poll_ms(deadline));
    if (r < 0 && errno != EINTR) {
      set_error("poll: " + errno_text(errno));
      return {IoStatus::Error, done};
    }
    if (fds[1].revents != 0) return {IoStatus::Closed, done};
    if ((fds[0].revents & (POLLHUP | POLLERR)) != 0) {
      set_error(std::string("the port hung up while writing"));
      return {IoStatus::Disconnected, done};
    }
    if (r == 0 && std::chrono::steady_clock::now() >= deadline) {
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
  // One byte in the self-pipe wakes every poll() inside read/write; it is never drained, so
  // calls that come later see it too.
  const std::uint8_t byte = 1;
  [[maybe_unused]] const ::ssize_t n = ::write(wake_write_, &byte, 1);
  if (active_ == 0) release_locked();
}

}  // namespace gk::transport
