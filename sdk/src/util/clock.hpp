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
class ClockMapper {
 public:
  static constexpr std::size_t kWindows = 32;

  explicit ClockMapper(std::int64_t window_ns = 1'000'000'000) : window_ns_(window_ns) {}

  /// Adds one (device time, host arrival time) pair and returns the mapped host time of the
  /// sample. device_ns must be non-decreasing (unwrap counters before).
  std::int64_t update(std::int64_t device_ns, std::int64_t host_arrival_ns);

  /// Maps a device time with the current estimate (no update).
  std::int64_t map(std::int64_t device_ns) const;

  /// Current drift estimate (host/device rate minus one), e.g. 20e-6 for 20 ppm.
  double drift() const { return line_.drift; }

  /// Standard deviation of the last window's arrival residuals, ns: the link's jitter.
  double jitter_ns() const { return jitter_ns_; }

  void reset();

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
  /// A window minimum this far below the line means the device clock jumped: history restarts.
  static constexpr std::int64_t kClockJumpNs = 5'000'000;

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
