// SPDX-License-Identifier: Apache-2.0
// An in-process USB-HID link for tests: the host end is a transport::ReportDevice (what hidapi
// is in the library), the device end takes and gives raw reports like a USB driver's interrupt
// endpoints. Input reports queue up to a bound, like the OS's report buffer (hidraw keeps 64).
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "transport/hid_stream.hpp"

namespace gk::test {

class ReportPipe : public std::enable_shared_from_this<ReportPipe> {
 public:
  using OutReport = std::array<std::uint8_t, GK_HID_REPORT_BYTES>;

  explicit ReportPipe(std::size_t in_capacity = 64) : in_capacity_(in_capacity) {}

  // ---- device end ----
  /// Queues an input report of any size (tests send malformed ones too); waits while the
  /// queue is full (the IN endpoint stays busy until the host polls). False once unplugged or
  /// closed by the host.
  bool push_in(std::vector<std::uint8_t> report) {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] { return in_.size() < in_capacity_ || unplugged_ || host_closed_; });
    if (unplugged_ || host_closed_) return false;
    in_.push_back(std::move(report));
    changed_.notify_all();
    return true;
  }
  /// Whether push_in() would not wait.
  bool in_has_room() const {
    std::lock_guard lock(mutex_);
    return in_.size() < in_capacity_;
  }
  /// The next output report from the host, if any (waits at most @p timeout).
  std::optional<OutReport> pop_out(
      std::chrono::milliseconds timeout = std::chrono::milliseconds(0)) {
    std::unique_lock lock(mutex_);
    changed_.wait_for(lock, timeout, [&] { return !out_.empty() || host_closed_; });
    if (out_.empty()) return std::nullopt;
    OutReport r = out_.front();
    out_.pop_front();
    return r;
  }
  /// The cable is pulled: the host's reads and writes fail from now on.
  void unplug() {
    std::lock_guard lock(mutex_);
    unplugged_ = true;
    changed_.notify_all();
  }
  bool host_closed() const {
    std::lock_guard lock(mutex_);
    return host_closed_;
  }
  /// Output reports the device end has not taken yet.
  std::size_t out_pending() const {
    std::lock_guard lock(mutex_);
    return out_.size();
  }
  std::size_t out_reports_total() const {
    std::lock_guard lock(mutex_);
    return out_total_;
  }

  // ---- host end ----
  std::unique_ptr<transport::ReportDevice> host_end() {
    return std::make_unique<HostEnd>(shared_from_this());
  }

 private:
  class HostEnd final : public transport::ReportDevice {
   public:
    explicit HostEnd(std::shared_ptr<ReportPipe> pipe) : pipe_(std::move(pipe)) {}
    transport::IoResult read_report(std::span<std::uint8_t> report,
                                    std::chrono::milliseconds timeout) override {
      ReportPipe &p = *pipe_;
      std::unique_lock lock(p.mutex_);
      p.changed_.wait_for(lock, timeout, [&] { return !p.in_.empty() || p.unplugged_; });
      if (p.unplugged_) {
        error_ = "the pipe was unplugged";
        return {transport::IoStatus::Disconnected, 0};
      }
      if (p.in_.empty()) return {transport::IoStatus::Timeout, 0};
      std::vector<std::uint8_t> r = std::move(p.in_.front());
      p.in_.pop_front();
      p.changed_.notify_all();
      const std::size_t n = std::min(r.size(), report.size());
      std::copy_n(r.begin(), n, report.begin());
      return {transport::IoStatus::Ok, n};
    }
    transport::IoResult write_report(
        std::span<const std::uint8_t, GK_HID_REPORT_BYTES> report) override {
      ReportPipe &p = *pipe_;
      std::lock_guard lock(p.mutex_);
      if (p.unplugged_) {
        error_ = "the pipe was unplugged";
        return {transport::IoStatus::Disconnected, 0};
      }
      OutReport r{};
      std::copy(report.begin(), report.end(), r.begin());
      p.out_.push_back(r);
      ++p.out_total_;
      p.changed_.notify_all();
      return {transport::IoStatus::Ok, report.size()};
    }
    void close() override {
      std::lock_guard lock(pipe_->mutex_);
      pipe_->host_closed_ = true;
      pipe_->changed_.notify_all();
    }
    std::string error_message() const override {
      std::lock_guard lock(pipe_->mutex_);
      return error_;
    }

   private:
    std::shared_ptr<ReportPipe> pipe_;
    std::string error_;  // under the pipe's mutex: the reader and a writer both set it
  };

  const std::size_t in_capacity_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<std::vector<std::uint8_t>> in_;
  std::deque<OutReport> out_;
  std::size_t out_total_ = 0;
  bool unplugged_ = false;
  bool host_closed_ = false;
};

/// A well-formed input report carrying @p bytes (at most 63).
inline std::vector<std::uint8_t> in_report(const std::vector<std::uint8_t> &bytes) {
  std::vector<std::uint8_t> r(GK_HID_REPORT_BYTES);
  std::size_t taken = 0;
  gk_hid_report_pack(r.data(), &taken, bytes.data(), bytes.size());
  return r;
}

}  // namespace gk::test
