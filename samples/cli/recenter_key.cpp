// SPDX-License-Identifier: Apache-2.0
#include "cli/recenter_key.hpp"

#include <fmt/format.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <numbers>

#ifdef _WIN32
#include <conio.h>
#include <io.h>
#else
#include <poll.h>
#include <termios.h>
#include <unistd.h>
#endif

namespace gk::cli {
namespace {

/// gk_device_recenter: the second of frames and their delivery, ns.
constexpr std::int64_t kRecenterTimeoutNs = 3'000'000'000;

#ifndef _WIN32
static_assert(sizeof(termios) <= 128, "RecenterKey::saved_ holds a termios");
#endif

}  // namespace

RecenterKey::RecenterKey(gk_device *device) : device_(device) {
#ifndef _WIN32
  termios t{};
  if (isatty(STDIN_FILENO) != 0 && tcgetattr(STDIN_FILENO, &t) == 0) {
    std::memcpy(saved_, &t, sizeof t);
    t.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO);  // one key at a time, not shown
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    restore_terminal_ = tcsetattr(STDIN_FILENO, TCSANOW, &t) == 0;
  }
#endif
}

RecenterKey::~RecenterKey() {
  if (worker_.joinable()) worker_.join();
#ifndef _WIN32
  if (restore_terminal_) {
    termios t{};
    std::memcpy(&t, saved_, sizeof t);
    tcsetattr(STDIN_FILENO, TCSANOW, &t);
  }
#endif
}

void RecenterKey::poll() {
  while (stdin_open_) {
    int key = -1;
#ifdef _WIN32
    if (_isatty(_fileno(stdin)) == 0 || _kbhit() == 0) return;
    key = _getch();
#else
    pollfd p{STDIN_FILENO, POLLIN, 0};
    if (::poll(&p, 1, 0) <= 0) return;
    if ((p.revents & (POLLIN | POLLHUP)) == 0) return;
    unsigned char c = 0;
    const ssize_t n = ::read(STDIN_FILENO, &c, 1);
    if (n <= 0) {
      stdin_open_ = n < 0 ? stdin_open_ : false;  // end of input: stop looking
      return;
    }
    key = c;
#endif
    if (key == 'r' || key == 'R') start();
  }
}

void RecenterKey::start() {
  if (running_.load()) return;
  if (worker_.joinable()) worker_.join();
  running_.store(true);
  worker_ = std::thread([this] {
    float change_rad = 0.0f;
    const gk_result r = gk_device_recenter(device_, kRecenterTimeoutNs, &change_rad);
    std::string outcome = r == GK_OK
                              ? fmt::format("re-centred: forward turned {:+.1f} deg",
                                            change_rad * (180.0 / std::numbers::pi))
                              : fmt::format("re-centre refused: {}", gk_last_error_message());
    {
      std::lock_guard lock(mutex_);
      last_ = std::move(outcome);
    }
    running_.store(false);
    finished_.store(true);
  });
}

std::string RecenterKey::status_line() const {
  if (running_.load()) return "re-centring: face forward, arms hanging, hold still ...";
  std::lock_guard lock(mutex_);
  const char *help = "r: re-centre (face forward, arms hanging, 1 s still)";
  return last_.empty() ? help : fmt::format("{}\n{}", last_, help);
}

bool RecenterKey::take_finished() { return finished_.exchange(false); }

}  // namespace gk::cli
