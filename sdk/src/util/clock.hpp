// SPDX-License-Identifier: Apache-2.0
// The host's one monotonic clock, and the mapping of a device's microsecond counter onto it.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace gk::util {

/// Nanoseconds on the host's monotonic clock (steady_clock); the time base of every t_ns.
std::int64_t now_ns();

/// Maps device time (microseconds since device start) to host time (ns on now_ns()'s clock).
///
/// Model: host_ns = offset_ns + (1 + drift) * device_ns. Each sample pairs a device timestamp
/// with the host time the frame arrived; arrival = true time + transport delay, and the delay is
/// never negative, so the lower envelope of (arrival - device) is the clock offset. The mapper
/// keeps the minimum of each window of `window_ns` and fits the lower envelope of the last kWindows
/// minima: the line below all of them that is highest at their centroid (offset and drift; see
/// lower_envelope()). A new line is slewed into over one window rather than stepped (fit()).
/// Until two windows exist it uses the running minimum (drift 0). Fixed-size state: no
/// allocation per sample; a fit costs O(kWindows), once per window.
///
/// The estimate restarts when the device clock cannot be the one it learnt: a device time that
/// goes back (the device rebooted, or its clock was set back) or a sample that would be mapped
/// more than kClockJumpNs after it arrived (the clock jumped ahead; a stream faster than real
/// time does this all the time). A restart or a step of the fit moves the estimate back between
/// two samples; the t_ns that update() returns never goes back (see update()).
class ClockMapper {
 public:
  static constexpr std::size_t kWindows = 32;
  /// While the estimate lies below the last t_ns, t_ns runs this much slower than the device's
  /// clock: 10 % catches up a 5 ms correction within 50 ms, and moves each frame of a 100 Hz
  /// stream by at most 1 ms against its neighbours.
  static constexpr double kSlowdown = 0.1;
  /// t_ns lies at most this after the sample's arrival (plus 1 ns per sample of a burst).
  static constexpr std::int64_t kPastArrivalNs = 500'000;

  explicit ClockMapper(std::int64_t window_ns = 1'000'000'000) : window_ns_(window_ns) {}

  /// Adds one (device time, host arrival time) pair and returns the sample's t_ns: the estimate
  /// map(device_ns), held at most kPastArrivalNs after the arrival, where that is above the last
  /// t_ns. Where it is not, t_ns is the last one advanced by (1 - kSlowdown) times the device
  /// time since (at the host's rate), but not past the arrival: an estimate that moved back is
  /// caught up by running slow, not by a step. And at least 1 ns above the last t_ns: t_ns of
  /// one mapper strictly increases from call to call, also for samples that arrive in one read
  /// (a stream faster than real time) or repeat a device time.
  /// host_arrival_ns must be non-decreasing (one reader's clock). device_ns should be
  /// non-decreasing (unwrap counters before); a smaller one restarts the estimate.
  std::int64_t update(std::int64_t device_ns, std::int64_t host_arrival_ns);

  /// Maps a device time with the current estimate (no update, not bounded as update() is).
  std::int64_t map(std::int64_t device_ns) const;

  /// Current drift estimate (host/device rate minus one), e.g. 20e-6 for 20 ppm.
  double drift() const { return line_.drift; }

  /// Standard deviation of the last window's arrival residuals, ns: the link's jitter.
  double jitter_ns() const { return jitter_ns_; }

  /// Times the estimate restarted (device clock went back or jumped ahead), for diagnostics.
  std::uint64_t restarts() const { return restarts_; }

  /// Forgets the device clock (the device reconnected and may have rebooted): the estimate
  /// starts afresh from the next sample, while t_ns keeps increasing from its last value.
  void restart();

 private:
  struct WindowMin {
    std::int64_t device_ns;
    std::int64_t offset_ns;  // min(arrival - device) in the window
  };
  /// host = base_offset_ns + device + drift * (device - base_device_ns)
  struct Line {
    std::int64_t base_device_ns = 0;
    std::int64_t base_offset_ns = 0;
    double drift = 0.0;
  };
  /// Changes of the fitted line up to this are slewed over one window, larger ones stepped.
  static constexpr double kMaxSlewNs = 2e6;
  /// A sample this far below the line (mapped this long after it arrived) means the device clock
  /// jumped ahead: the estimate restarts.
  static constexpr std::int64_t kClockJumpNs = 5'000'000;

  void restart_estimate();

  void fit(std::int64_t now_device_ns);
  Line lower_envelope() const;
  static std::int64_t line_value(const Line &line, std::int64_t device_ns);

  std::int64_t window_ns_;
  std::array<WindowMin, kWindows> minima_{};
  std::size_t minima_count_ = 0;
  std::size_t minima_next_ = 0;
  bool have_current_ = false;
  std::int64_t current_start_device_ns_ = 0;
  WindowMin current_{};
  // Residual statistics of the current window, for the jitter figure.
  double res_sum_ = 0, res_sum_sq_ = 0;
  std::int64_t res_count_ = 0;
  Line line_;  // the fitted model
  double jitter_ns_ = 0.0;
  bool have_fit_ = false;
  // Slewing from slew_from_ to line_ over the window that starts at slew_start_device_ns_.
  bool slewing_ = false;
  Line slew_from_;
  std::int64_t slew_start_device_ns_ = 0;
  // The output (update()'s bounds): the last sample's device time and t_ns. Kept by restart().
  bool have_output_ = false;
  bool have_last_device_ = false;  // false after restart(): the next device time is unrelated
  std::int64_t last_device_ns_ = 0;
  std::int64_t last_t_ns_ = 0;
  std::uint64_t restarts_ = 0;
};

/// Extends a wrapping counter of `bits` bits (e.g. 32-bit microseconds) to 64 bits.
class CounterUnwrapper {
 public:
  explicit CounterUnwrapper(unsigned bits) : bits_(bits) {}
  std::int64_t unwrap(std::uint64_t raw);
  void reset() { have_last_ = false; }

 private:
  unsigned bits_;
  bool have_last_ = false;
  std::uint64_t last_raw_ = 0;
  std::int64_t high_ = 0;
};

}  // namespace gk::util
