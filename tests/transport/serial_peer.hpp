// SPDX-License-Identifier: Apache-2.0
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
#include <functional>
#include <memory>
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
        glove_(std::make_unique<sim::SimGlove>(config, skeleton::Side::Right)),
        wire_baud_(wire_baud),
        send_hello_(send_hello) {
    sent_.reserve(1 << 16);
    // The glove's factory calibration exists before the port opens (SimStream does the same):
    // made on the peer's thread later, it would hold the frames back past the data timeout.
    glove_->calibration_blob();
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

  /// Before start(): after @p frames sample frames the glove falls silent (it still answers
  /// every command, START included, but sends no frame again).
  void set_max_frames(std::uint64_t frames) { max_frames_ = frames; }
  /// Before start(): every DEVICE_INFO the glove sends (boot hello, replies to GET_INFO) is
  /// rewritten by @p edit, and with @p header_version != 0 sent with that version byte in its
  /// packet header (a glove of another protocol major version).
  void set_hello_edit(std::function<void(gk_proto_device_info &)> edit,
                      std::uint8_t header_version = 0) {
    edit_hello_ = std::move(edit);
    hello_version_ = header_version;
  }
  /// Another glove takes this one's place on the port, which stays open (gloves swapped on a
  /// UART adapter): it sends its boot hello and waits for START. Any thread.
  void swap_glove(const sim::SimConfig &config, skeleton::Side side = skeleton::Side::Right) {
    auto next = std::make_unique<sim::SimGlove>(config, side);
    next->calibration_blob();  // before the lock: the peer's thread keeps sending meanwhile
    std::lock_guard lock(mutex_);
    next_glove_ = std::move(next);
  }
  /// Frames sent so far.
  std::uint64_t frames_sent() const { return frames_sent_.load(); }

 private:
  // A DEVICE_INFO frame as set_hello_edit() says; any other frame unchanged.
  std::size_t rewrite_hello(std::uint8_t *bytes, std::size_t n) {
    if (!edit_hello_ && hello_version_ == 0) return n;
    gk_proto_decoder d;
    gk_proto_decoder_init(&d);
    const std::uint8_t *p = bytes;
    std::size_t left = n;
    gk_proto_packet packet;
    if (!gk_proto_decoder_next(&d, &p, &left, &packet) || packet.type != GK_PROTO_PKT_DEVICE_INFO) {
      return n;
    }
    if (edit_hello_) edit_hello_(packet.body.device_info);
    std::uint8_t raw[GK_PROTO_MAX_PACKET_BYTES];
    std::size_t raw_len = 0;
    if (gk_proto_serialize(raw, sizeof raw, &raw_len, &packet) != GK_PROTO_OK) return n;
    if (hello_version_ != 0) raw[0] = hello_version_;
    std::size_t out_len = 0;
    if (gk_proto_frame(bytes, sim::kMaxFrameBytes, &out_len, raw, raw_len) != GK_PROTO_OK) {
      return n;
    }
    return out_len;
  }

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
    const std::uint64_t dev0_us = glove_->sim().next_frame_device_us();
    auto device_now_us = [&] {
      return dev0_us + static_cast<std::uint64_t>((steady_ns() - t0_ns) / 1000);
    };
    std::int64_t wire_free_ns = t0_ns;  // when the emulated UART has sent everything so far
    std::array<std::uint8_t, sim::kMaxFrameBytes> out{};
    auto frame = std::make_unique<sim::SideFrame>();
    if (send_hello_) {
      const std::size_t n = rewrite_hello(out.data(), glove_->encode_device_info(0, out));
      if (!emit(out.data(), n)) return;
    }
    std::array<std::uint8_t, 1024> in{};
    while (!stop_.load()) {
      std::unique_ptr<sim::SimGlove> next;
      {
        std::lock_guard lock(mutex_);
        next = std::move(next_glove_);
      }
      if (next) {
        // The new glove boots: its hello, unasked (token 0); it streams after START.
        glove_ = std::move(next);
        const std::size_t n = rewrite_hello(out.data(), glove_->encode_device_info(0, out));
        if (!emit(out.data(), n)) return;
      }
      const bool sending = glove_->streaming() && frames_sent_.load() < max_frames_;
      // Next frame due: device pace, or when the wire is free.
      std::int64_t due_ns = INT64_MAX;
      if (!sending) wire_free_ns = steady_ns();  // the wire idles until START
      if (sending) {
        due_ns = wire_baud_ == kUnpaced ? 0
                 : wire_baud_ > 0
                     ? wire_free_ns
                     : t0_ns + static_cast<std::int64_t>(
                                   (glove_->sim().next_frame_device_us() - dev0_us) * 1000);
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
          // One frame at a time (up to its 0x00), so that each reply is one frame and a
          // DEVICE_INFO among them can be rewritten; the firmware keeps a partial frame.
          std::size_t at = 0;
          const auto len = static_cast<std::size_t>(n);
          while (at < len) {
            std::size_t end = at;
            while (end < len && in[end] != 0) ++end;
            const bool whole = end < len;
            if (whole) ++end;
            const std::uint64_t answered = glove_->commands();
            std::size_t m = glove_->receive(std::span<const std::uint8_t>(in.data() + at, end - at),
                                            device_now_us(), out);
            m = rewrite_hello(out.data(), m);
            commands_ += glove_->commands() - answered;
            if (m > 0 && !emit(out.data(), m)) return;
            at = end;
          }
        }
      } else if (r > 0) {
        // POLLHUP: no slave open (between two openers); wait for the next one.
        std::this_thread::sleep_for(milliseconds(2));
      }
      // A command just handled may have stopped the glove (CMD_STOP): it then sends no frame.
      if (sending && glove_->streaming() && steady_ns() >= due_ns) {
        const std::size_t n = glove_->encode_next_frame(*frame, out);
        if (wire_baud_ > 0 && wire_baud_ != kUnpaced) {
          // The next frame may start once the UART has shifted this one out.
          // The schedule is kept even when this thread wakes late (a UART shifts continuously),
          // so poll()'s millisecond granularity does not lower the rate.
          wire_free_ns += static_cast<std::int64_t>(n) * 10 * 1'000'000'000 / wire_baud_;
        }
        if (!emit(out.data(), n)) return;
        ++frames_sent_;
        const std::int64_t t = steady_ns();
        std::lock_guard lock(mutex_);
        sent_.push_back({frame->raw.seq, t});
      }
    }
  }

  const int fd_;
  std::unique_ptr<sim::SimGlove> glove_;       // replaced by swap_glove() on the peer's thread
  std::unique_ptr<sim::SimGlove> next_glove_;  // under mutex_
  std::uint64_t max_frames_ = UINT64_MAX;
  std::atomic<std::uint64_t> frames_sent_{0};
  std::function<void(gk_proto_device_info &)> edit_hello_;
  std::uint8_t hello_version_ = 0;
  const std::uint32_t wire_baud_;
  const bool send_hello_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> record_wire_{false};
  std::atomic<std::uint64_t> commands_{0};
  mutable std::mutex mutex_;
  std::vector<SentFrame> sent_;
  std::vector<std::uint8_t> wire_;
  std::thread thread_;
};

}  // namespace gk::test
