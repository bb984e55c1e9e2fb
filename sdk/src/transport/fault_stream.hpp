// SPDX-License-Identifier: Apache-2.0
// A fault-injecting wrapper around any ByteStream, for tests of the engine's robustness (issue 7
// item 5): it drops, corrupts (one bit flipped), duplicates and delays the bytes read from the
// inner stream at given rates, decided per byte by a seeded generator, so the same seed on the
// same byte stream gives the same faults on every run and platform. Writes (host commands) pass
// through untouched: the faults model a noisy device-to-host line (a Bluetooth SPP link losing
// and garbling bytes, a UART with noise), where the stream of samples lives.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "transport/byte_stream.hpp"

namespace gk::transport {

/// What to inject. Rates are probabilities per byte read, each in [0, 1], summing to at most 1
/// (one draw per byte picks at most one fault).
struct FaultConfig {
  std::uint64_t seed = 1;
  double drop_rate = 0.0;       ///< the byte is lost
  double corrupt_rate = 0.0;    ///< one of its 8 bits is flipped (which one: the generator)
  double duplicate_rate = 0.0;  ///< the byte arrives twice
  double delay_rate = 0.0;      ///< the byte and everything after it is held back for delay
  std::chrono::nanoseconds delay{std::chrono::milliseconds(20)};
  /// Faults only for the inner stream's bytes [active_from_byte, active_until_byte): a burst of
  /// noise in the middle of a session, placed by bytes so that it does not depend on timing.
  std::uint64_t active_from_byte = 0;
  std::uint64_t active_until_byte = UINT64_MAX;
};

/// What the wrapper did so far.
struct FaultCounts {
  std::uint64_t bytes_in = 0;   ///< bytes read from the inner stream
  std::uint64_t bytes_out = 0;  ///< bytes handed to the reader
  std::uint64_t dropped = 0;
  std::uint64_t corrupted = 0;
  std::uint64_t duplicated = 0;
  std::uint64_t delays = 0;  ///< times the stream was held back
};

class FaultStream final : public ByteStream {
 public:
  /// Throws util::Error (Errc::invalid_argument) for a null @p inner, a rate outside [0, 1]
  /// or not finite, rates summing to more than 1, a negative delay or an empty active range.
  FaultStream(std::unique_ptr<ByteStream> inner, const FaultConfig &config);

  /// Reads from the inner stream and applies the faults. While a delay holds the stream back,
  /// waits (at most @p timeout) until it ends, or returns Timeout. No allocation: the buffer
  /// for duplicated bytes is reserved on the first call for the reader's buffer size.
  IoResult read(std::span<std::uint8_t> buffer, std::chrono::nanoseconds timeout) override;
  IoResult write(std::span<const std::uint8_t> bytes) override { return inner_->write(bytes); }
  void close() override;
  std::string describe() const override { return inner_->describe(); }
  std::string error_message() const override { return inner_->error_message(); }
  bool answers_commands() const override { return inner_->answers_commands(); }
  bool device_paced() const override { return inner_->device_paced(); }
  /// The inner transport's: the faults model the lost link's noise, and what comes back after a
  /// reconnect is the transport itself, without them.
  Reopener reopener() const override { return inner_->reopener(); }

  /// Any thread.
  FaultCounts counts() const;
  const FaultConfig &config() const { return config_; }

 private:
  using Clock = std::chrono::steady_clock;
  std::uint64_t next_random();  // splitmix64: the same sequence everywhere
  double next_unit();           // in [0, 1)
  void inject(std::span<const std::uint8_t> in);

  const std::unique_ptr<ByteStream> inner_;
  const FaultConfig config_;
  std::uint64_t rng_state_;
  // Bytes produced from the inner stream and not yet read; hold_at_ of them may go out before
  // the current delay ends (hold_until_).
  std::vector<std::uint8_t> pending_;
  std::size_t pending_pos_ = 0;
  std::size_t hold_at_ = SIZE_MAX;
  Clock::time_point hold_until_{};
  std::uint64_t position_ = 0;  // inner bytes seen

  mutable std::mutex counts_mutex_;
  FaultCounts counts_{};

  std::mutex close_mutex_;  // with closed_cv_: close() ends a delay wait at once
  std::condition_variable closed_cv_;
  bool closed_ = false;
};

}  // namespace gk::transport
