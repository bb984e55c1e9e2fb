// Test peers for serial://: a real pseudo-terminal, and the simulated glove driving its master
// side as a glove controller drives its UART (hello, replies to host commands, sample frames at
// the device's pace, or at the pace a given baud rate allows on the wire).
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "protocol/gk_protocol.h"
#include "sim/sim_stream.hpp"

namespace gk::test {

/// A pseudo-terminal pair: we keep the master, the code under test opens slave_path as its port.
class Pty {
 public:
  Pty() {
    master_ = ::posix_openpt(O_RDWR | O_NOCTTY);
    if (master_ < 0 || ::grantpt(master_) != 0 || ::unlockpt(master_) != 0) {
      throw std::runtime_error("cannot create a pseudo-terminal");
    }
    const char *name = ::ptsname(master_);
    if (name == nullptr) throw std::runtime_error("ptsname failed");
    slave_path_ = name;
  }
  ~Pty() { close_master(); }
  Pty(const Pty &) = delete;
  Pty &operator=(const Pty &) = delete;

  int master() const { return master_; }
  const std::string &slave_path() const { return slave_path_; }
  /// The other end goes away: the slave sees a hang-up.
  void close_master() {
    if (master_ >= 0) ::close(master_);
    master_ = -1;
  }

 private:
  int master_ = -1;
  std::string slave_path_;
};

inline std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// Writes all of @p bytes to the non-blocking @p fd, waiting for room; false when the other end
/// is gone or @p stop is set meanwhile.
inline bool write_all(int fd, const std::uint8_t *bytes, std::size_t size,
                      const std::atomic<bool> &stop) {
  while (size > 0) {
    const ::ssize_t n = ::write(fd, bytes, size);
    if (n > 0) {
      bytes += n;
      size -= static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN) return false;
    if (stop.load()) return false;
    pollfd p{fd, POLLOUT, 0};
    ::poll(&p, 1, 5);
  }
  return true;
}

/// One simulated glove controller on a pty master, on its own thread: answers the host's
/// commands with SimGlove (GET_INFO, START, STOP, ...) and, while streaming, writes sample
/// frames. Pacing: at the device's sample rate (wire_baud == 0), back to back as fast as a
/// UART of wire_baud would carry them (10 bits per byte, 8N1), or with kUnpaced as fast as the
/// pty takes them; the last two ignore the sample rate (the device timestamps keep it).
class SimGlovePeer {
 public:
  static constexpr std::uint32_t kUnpaced = 0xFFFFFFFFu;

  struct SentFrame {
    std::uint32_t seq;
    std::int64_t written_ns;  ///< steady clock, right after the frame's last byte was written
  };

  SimGlovePeer(int master_fd, const sim::SimConfig &config, std::uint32_t wire_baud = 0,
               bool send_hello = false)
      : fd_(master_fd),
        glove_(config, skeleton::Side::Right),
        wire_baud_(wire_baud),
        send_hello_(send_hello) {
    sent_.reserve(1 << 16);
    gk_proto_decoder_init(&decoder_);
    const int flags = ::fcntl(fd_, F_GETFL);
    ::fcntl(fd_, F_SETFL, flags | O_NONBLOCK);
  }
  ~SimGlovePeer() { stop(); }

  void start() {
    thread_ = std::thread([this] { run(); });
  }
  void stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }

  std::vector<SentFrame> sent() const {
    std::lock_guard lock(mutex_);
    return sent_;
  }
  /// Every byte written to the master, in order.
  std::vector<std::uint8_t> wire() const {
    std::lock_guard lock(mutex_);
    return wire_;
  }
  std::uint64_t commands() const { return commands_.load(); }
  void set_record_wire(bool on) { record_wire_ = on; }

 private:
  bool emit(const std::uint8_t *bytes, std::size_t n) {
    if (!write_all(fd_, bytes, n, stop_)) return false;
    if (record_wire_) {
      std::lock_guard lock(mutex_);
      wire_.insert(wire_.end(), bytes, bytes + n);
    }
    return true;
  }

  void run() {
    using namespace std::chrono;
    const std::int64_t t0_ns = steady_ns();
    const std::uint64_t dev0_us = glove_.sim().next_frame_device_us();
    auto device_now_us = [&] {
      return dev0_us + static_cast<std::uint64_t>((steady_ns() - t0_ns) / 1000);
    };
    std::int64_t wire_free_ns = t0_ns;  // when the emulated UART has sent everything so far
    std::array<std::uint8_t, sim::kMaxFrameBytes> out{};
    auto frame = std::make_unique<sim::SideFrame>();
    if (send_hello_) {
      const std::size_t n = glove_.encode_device_info(0, out);
      if (!emit(out.data(), n)) return;
    }
    std::array<std::uint8_t, 1024> in{};
    while (!stop_.load()) {
      // Next frame due: device pace, or when the wire is free.
      std::int64_t due_ns = INT64_MAX;
      if (!glove_.streaming()) wire_free_ns = steady_ns();  // the wire idles until START
      if (glove_.streaming()) {
        due_ns = wire_baud_ == kUnpaced ? 0
                 : wire_baud_ > 0
                     ? wire_free_ns
                     : t0_ns + static_cast<std::int64_t>(
                                   (glove_.sim().next_frame_device_us() - dev0_us) * 1000);
      }
      const std::int64_t now = steady_ns();
      int wait_ms = 5;
      if (due_ns != INT64_MAX) {
        wait_ms =
            due_ns <= now
                ? 0
                : static_cast<int>(std::min<std::int64_t>(5, (due_ns - now + 999'999) / 1'000'000));
      }
      pollfd p{fd_, POLLIN, 0};
      const int r = ::poll(&p, 1, wait_ms);
      if (r > 0 && (p.revents & POLLIN) != 0) {
        const ::ssize_t n = ::read(fd_, in.data(), in.size());
        if (n > 0) {
          const std::uint8_t *data = in.data();
          std::size_t len = static_cast<std::size_t>(n);
          gk_proto_packet packet;
          while (gk_proto_decoder_next(&decoder_, &data, &len, &packet)) {
            const std::size_t m = glove_.handle(packet, device_now_us(), out);
            ++commands_;
            if (m > 0 && !emit(out.data(), m)) return;
          }
        }
      } else if (r > 0) {
        // POLLHUP: no slave open (between two openers); wait for the next one.
        std::this_thread::sleep_for(milliseconds(2));
      }
      if (glove_.streaming() && steady_ns() >= due_ns) {
        const std::size_t n = glove_.encode_next_frame(*frame, out);
        if (wire_baud_ > 0 && wire_baud_ != kUnpaced) {
          // The next frame may start once the UART has shifted this one out.
          // The schedule is kept even when this thread wakes late (a UART shifts continuously),
          // so poll()'s millisecond granularity does not lower the rate.
          wire_free_ns += static_cast<std::int64_t>(n) * 10 * 1'000'000'000 / wire_baud_;
        }
        if (!emit(out.data(), n)) return;
        const std::int64_t t = steady_ns();
        std::lock_guard lock(mutex_);
        sent_.push_back({frame->raw.seq, t});
      }
    }
  }

  const int fd_;
  sim::SimGlove glove_;
  const std::uint32_t wire_baud_;
  const bool send_hello_;
  gk_proto_decoder decoder_{};
  std::atomic<bool> stop_{false};
  std::atomic<bool> record_wire_{false};
  std::atomic<std::uint64_t> commands_{0};
  mutable std::mutex mutex_;
  std::vector<SentFrame> sent_;
  std::vector<std::uint8_t> wire_;
  std::thread thread_;
};

}  // namespace gk::test
