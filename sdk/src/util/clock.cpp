#include "util/clock.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace gk::util {

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::int64_t ClockMapper::update(std::int64_t device_ns, std::int64_t host_arrival_ns) {
  const std::int64_t offset = host_arrival_ns - device_ns;
  if (!have_current_) {
    have_current_ = true;
    current_start_device_ns_ = device_ns;
    current_ = {device_ns, offset};
    res_sum_ = res_sum_sq_ = 0;
    res_count_ = 0;
    if (!have_fit_) line_ = {device_ns, offset, 0.0};
  } else if (offset < current_.offset_ns) {
    current_ = {device_ns, offset};
  }
  if (!have_fit_ && offset < line_.base_offset_ns) line_.base_offset_ns = offset;

  const double residual = static_cast<double>(host_arrival_ns - map(device_ns));
  res_sum_ += residual;
  res_sum_sq_ += residual * residual;
  ++res_count_;

  if (device_ns - current_start_device_ns_ >= window_ns_) {
    // A window minimum far below the line cannot be a shorter delay (delays are never negative
    // and the line lies on the lowest ones): the device clock jumped ahead. The history of the
    // old clock would bend the envelope for kWindows windows; it starts afresh instead.
    if (have_fit_ && current_.offset_ns < line_value(line_, current_.device_ns) -
                                              current_.device_ns - kClockJumpNs) {
      minima_count_ = 0;
      minima_next_ = 0;
    }
    minima_[minima_next_] = current_;
    minima_next_ = (minima_next_ + 1) % kWindows;
    if (minima_count_ < kWindows) ++minima_count_;
    const double mean = res_sum_ / static_cast<double>(res_count_);
    jitter_ns_ =
        std::sqrt(std::max(0.0, res_sum_sq_ / static_cast<double>(res_count_) - mean * mean));
    have_current_ = false;
    fit(device_ns);
  }
  return map(device_ns);
}

void ClockMapper::fit(std::int64_t now_device_ns) {
  const Line before = line_;
  const bool had_fit = have_fit_;
  if (minima_count_ < 2) {
    line_ = {minima_[0].device_ns, minima_[0].offset_ns, 0.0};
  } else {
    line_ = lower_envelope();
  }
  have_fit_ = true;
  // A new line moves the mapping by the difference of the two lines at this moment. Applied at
  // once that is a step in t_ns between two frames (hundreds of us on Bluetooth, where the
  // window minima spread widely); instead the mapping moves from the old line to the new one
  // across the next window. A large change (the first fits, a device that restarted its clock)
  // is taken at once: a slow slew would only keep the error longer.
  const double change_ns = std::abs(
      static_cast<double>(line_value(line_, now_device_ns) - line_value(before, now_device_ns)));
  slewing_ = had_fit && minima_count_ > 2 && change_ns <= kMaxSlewNs;
  if (slewing_) {
    slew_from_ = before;
    slew_start_device_ns_ = now_device_ns;
  }
}

ClockMapper::Line ClockMapper::lower_envelope() const {
  // The lower envelope of the window minima: transport delay is never negative, so every
  // minimum lies on or above the true offset line, and the best line is the highest one that
  // stays below all of them. Among those lines (the edges of the minima's lower convex hull) the
  // one highest at the minima's centroid minimises the summed gap, the linear-programming
  // estimate of Moon, Skelly & Towsley (1999, "Estimation and removal of clock skew from network
  // delay measurements"). A least-squares line through the minima sits in the middle of their
  // one-sided noise instead, above the lowest ones: a bias of the typical minimum's delay and a
  // drift error of their spread over the history (tests/eval/clock_eval.cpp, docs/transports.md
  // "Clock mapping").
  const std::size_t oldest = (minima_next_ + kWindows - minima_count_) % kWindows;
  const std::int64_t d0 = minima_[oldest].device_ns;
  const std::int64_t y0 = minima_[oldest].offset_ns;
  // Oldest first: the minima are in device-time order, as the monotone chain needs.
  std::array<double, kWindows> x{}, y{};
  double x_mean = 0;
  for (std::size_t k = 0; k < minima_count_; ++k) {
    const WindowMin &m = minima_[(oldest + k) % kWindows];
    x[k] = static_cast<double>(m.device_ns - d0);
    y[k] = static_cast<double>(m.offset_ns - y0);
    x_mean += x[k];
  }
  x_mean /= static_cast<double>(minima_count_);
  // Andrew's monotone chain, lower half: drop a vertex that is not below the segment from its
  // predecessor to the next point.
  std::array<std::size_t, kWindows> hull{};
  std::size_t h = 0;
  for (std::size_t k = 0; k < minima_count_; ++k) {
    while (h >= 2) {
      const std::size_t a = hull[h - 2], b = hull[h - 1];
      const double cross = (x[b] - x[a]) * (y[k] - y[a]) - (y[b] - y[a]) * (x[k] - x[a]);
      if (cross > 0) break;
      --h;
    }
    hull[h++] = k;
  }
  // The hull edge over the centroid.
  std::size_t a = hull[0], b = hull[h - 1];
  for (std::size_t e = 0; e + 1 < h; ++e) {
    if (x[hull[e + 1]] >= x_mean) {
      a = hull[e];
      b = hull[e + 1];
      break;
    }
  }
  const double slope = x[b] > x[a] ? (y[b] - y[a]) / (x[b] - x[a]) : 0.0;
  const double intercept = y[a] - slope * x[a];
  return {d0, y0 + static_cast<std::int64_t>(std::llround(intercept)), slope};
}

std::int64_t ClockMapper::line_value(const Line &line, std::int64_t device_ns) {
  const double dd = static_cast<double>(device_ns - line.base_device_ns);
  return device_ns + line.base_offset_ns + static_cast<std::int64_t>(std::llround(line.drift * dd));
}

std::int64_t ClockMapper::map(std::int64_t device_ns) const {
  const std::int64_t mapped = line_value(line_, device_ns);
  const std::int64_t into = device_ns - slew_start_device_ns_;
  if (!slewing_ || into >= window_ns_ || into < 0) return mapped;
  // Part way from the old line to the new one (see fit()).
  const double f = static_cast<double>(into) / static_cast<double>(window_ns_);
  const double old_mapped = static_cast<double>(line_value(slew_from_, device_ns));
  return static_cast<std::int64_t>(
      std::llround(old_mapped + f * (static_cast<double>(mapped) - old_mapped)));
}

void ClockMapper::reset() { *this = ClockMapper(window_ns_); }

std::int64_t CounterUnwrapper::unwrap(std::uint64_t raw) {
  const std::uint64_t span = bits_ >= 64 ? 0 : (std::uint64_t{1} << bits_);
  if (have_last_ && span != 0 && raw < last_raw_ && last_raw_ - raw > span / 2) {
    high_ += static_cast<std::int64_t>(span);
  }
  have_last_ = true;
  last_raw_ = raw;
  return high_ + static_cast<std::int64_t>(raw);
}

}  // namespace gk::util
