// SPDX-License-Identifier: Apache-2.0
#include "transport/fault_stream.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "util/error.hpp"

namespace gk::transport {
namespace {

void check_rate(const char *name, double rate) {
  if (!std::isfinite(rate) || rate < 0.0 || rate > 1.0) {
    util::raise(util::Errc::invalid_argument, "fault stream: {} {} is not a rate in [0, 1]", name,
                rate);
  }
}

}  // namespace

FaultStream::FaultStream(std::unique_ptr<ByteStream> inner, const FaultConfig &config)
    : inner_(std::move(inner)), config_(config), rng_state_(config.seed) {
  if (!inner_) util::raise(util::Errc::invalid_argument, "fault stream: no inner stream");
  check_rate("drop_rate", config.drop_rate);
  check_rate("corrupt_rate", config.corrupt_rate);
  check_rate("duplicate_rate", config.duplicate_rate);
  check_rate("delay_rate", config.delay_rate);
  const double sum =
      config.drop_rate + config.corrupt_rate + config.duplicate_rate + config.delay_rate;
  if (sum > 1.0) {
    util::raise(util::Errc::invalid_argument,
                "fault stream: the rates sum to {} (at most one fault per byte: the sum must be "
                "at most 1)",
                sum);
  }
  if (config.delay.count() < 0) {
    util::raise(util::Errc::invalid_argument, "fault stream: delay {} ns is negative",
                config.delay.count());
  }
  if (config.active_from_byte >= config.active_until_byte) {
    util::raise(util::Errc::invalid_argument,
                "fault stream: active bytes [{}, {}) is an empty range (from must be before "
                "until)",
                config.active_from_byte, config.active_until_byte);
  }
}

std::uint64_t FaultStream::next_random() {
  // splitmix64 (Steele, Lea, Flood 2014): tiny, fast, and the same on every platform and
  // standard library, unlike std::uniform_real_distribution.
  std::uint64_t z = (rng_state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double FaultStream::next_unit() {
  return static_cast<double>(next_random() >> 11) * (1.0 / 9007199254740992.0);  // 53 bits
}

void FaultStream::inject(std::span<const std::uint8_t> in) {
  FaultCounts done{};
  const double drop = config_.drop_rate;
  const double corrupt = drop + config_.corrupt_rate;
  const double duplicate = corrupt + config_.duplicate_rate;
  const double delay = duplicate + config_.delay_rate;
  for (const std::uint8_t byte : in) {
    const bool active =
        position_ >= config_.active_from_byte && position_ < config_.active_until_byte;
    ++position_;
    if (!active) {
      pending_.push_back(byte);
      continue;
    }
    const double u = next_unit();
    if (u < drop) {
      ++done.dropped;
    } else if (u < corrupt) {
      pending_.push_back(static_cast<std::uint8_t>(byte ^ (1u << (next_random() & 7u))));
      ++done.corrupted;
    } else if (u < duplicate) {
      pending_.push_back(byte);
      pending_.push_back(byte);
      ++done.duplicated;
    } else if (u < delay && hold_at_ == SIZE_MAX) {
      // One hold at a time: a second delay drawn while one is pending passes the byte on.
      hold_at_ = pending_.size();
      hold_until_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(config_.delay);
      pending_.push_back(byte);
      ++done.delays;
    } else {
      pending_.push_back(byte);
    }
  }
  std::lock_guard lock(counts_mutex_);
  counts_.bytes_in += in.size();
  counts_.dropped += done.dropped;
  counts_.corrupted += done.corrupted;
  counts_.duplicated += done.duplicated;
  counts_.delays += done.delays;
}

IoResult FaultStream::read(std::span<std::uint8_t> buffer, std::chrono::nanoseconds timeout) {
  const Clock::time_point deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(timeout);
  // Every inner byte may come out twice; reserved once per reader buffer size, not per frame.
  if (pending_.capacity() < 2 * buffer.size()) pending_.reserve(2 * buffer.size());
  for (;;) {
    {
      std::lock_guard lock(close_mutex_);
      if (closed_) return {IoStatus::Closed, 0};
    }
    if (pending_pos_ < pending_.size()) {
      std::size_t end = pending_.size();
      if (hold_at_ != SIZE_MAX) {
        if (pending_pos_ < hold_at_) {
          end = hold_at_;  // what came before the held byte goes out now
        } else {
          std::unique_lock lock(close_mutex_);
          closed_cv_.wait_until(lock, std::min(deadline, hold_until_), [this] { return closed_; });
          if (closed_) return {IoStatus::Closed, 0};
          if (Clock::now() < hold_until_) return {IoStatus::Timeout, 0};
          hold_at_ = SIZE_MAX;
        }
      }
      const std::size_t n = std::min(buffer.size(), end - pending_pos_);
      std::copy_n(pending_.begin() + static_cast<std::ptrdiff_t>(pending_pos_), n, buffer.begin());
      pending_pos_ += n;
      if (pending_pos_ == pending_.size()) {
        pending_.clear();  // keeps the capacity
        pending_pos_ = 0;
      }
      std::lock_guard lock(counts_mutex_);
      counts_.bytes_out += n;
      return {IoStatus::Ok, n};
    }
    const Clock::time_point now = Clock::now();
    const auto left = deadline > now ? deadline - now : Clock::duration::zero();
    const IoResult r =
        inner_->read(buffer, std::chrono::duration_cast<std::chrono::nanoseconds>(left));
    if (r.status != IoStatus::Ok) return r;
    inject(buffer.first(r.bytes));
    // Everything may have been dropped: then read on while time is left.
    if (pending_.empty() && Clock::now() >= deadline) return {IoStatus::Timeout, 0};
  }
}

void FaultStream::close() {
  {
    std::lock_guard lock(close_mutex_);
    closed_ = true;
  }
  closed_cv_.notify_all();
  inner_->close();
}

FaultCounts FaultStream::counts() const {
  std::lock_guard lock(counts_mutex_);
  return counts_;
}

}  // namespace gk::transport
