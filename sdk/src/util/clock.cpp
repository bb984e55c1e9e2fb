// SPDX-License-Identifier: Apache-2.0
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
  // The device's clock went back: it rebooted (its counter starts at 0 again) or was set back.
  // The old line would date the new samples in the past; the estimate starts afresh here.
  const bool went_back = have_last_device_ && device_ns < last_device_ns_;
  if (went_back) {
    restart_estimate();
  } else if (have_fit_ && line_value(line_, device_ns) - host_arrival_ns > kClockJumpNs) {
    // A sample far below the line cannot be a shorter delay (delays are never negative and the
    // line lies on the lowest ones): the device clock jumped ahead, or runs faster than the
    // host's (a stream faster than real time). The history of the old clock would bend the
    // envelope for kWindows windows; it starts afresh from this sample instead.
    restart_estimate();
  }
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
    minima_[minima_next_] = current_;
    minima_next_ = (minima_next_ + 1) % kWindows;
    if (minima_count_ < kWindows) ++minima_count_;
    const double mean = res_sum_ / static_cast<double>(res_count_);
    jitter_ns_ =
        std::sqrt(std::max(0.0, res_sum_sq_ / static_cast<double>(res_count_) - mean * mean));
    have_current_ = false;
    fit(device_ns);
  }

  // The estimate moves back between two samples when it restarts (above) or when a fit steps
  // (fit()): by the link's jitter after a restart or the first fits, by up to kClockJumpNs when
  // the clock jumped ahead. Users order, difference and interpolate t_ns (animation, recording,
  // sync with other streams), so t_ns runs slow instead until the estimate catches up. A move
  // ahead is taken at once: it is forward, and towards the truth. An estimate far past the
  // arrival is wrong by at least that much (the clock jumped ahead, by less than kClockJumpNs,
  // or runs faster than the host's): it is held at kPastArrivalNs past the arrival, which the
  // estimate's own error (a drift extrapolated over a window, a new lowest delay) stays below.
  const std::int64_t estimate_ns = std::min(map(device_ns), host_arrival_ns + kPastArrivalNs);
  std::int64_t t_ns = estimate_ns;
  if (have_output_) {
    // Device time since the last sample on the host's rate, slowed; none across a restart of the
    // device clock, whose old and new times are unrelated. Not past the arrival: the sample was
    // taken before it arrived, and an estimate that restarted lies on the arrivals. In double: a
    // device clock that jumped far ahead would overflow, and is bounded by the arrival anyway.
    const double elapsed_ns =
        have_last_device_ && !went_back ? static_cast<double>(device_ns - last_device_ns_) : 0.0;
    const double rate = std::max(0.0, (1.0 - kSlowdown) * (1.0 + line_.drift));
    const double slowed_ns = std::min(static_cast<double>(last_t_ns_) + rate * elapsed_ns,
                                      static_cast<double>(host_arrival_ns));
    t_ns = std::max(estimate_ns, static_cast<std::int64_t>(slowed_ns));
    // Strictly increasing: a later sample has a later time, also for samples that share one
    // arrival (one read of a burst) or a device time. The 1 ns per sample this may place a
    // sample past its arrival is far below any clock's resolution of interest.
    t_ns = std::max(t_ns, last_t_ns_ + 1);
  }
  have_output_ = true;
  have_last_device_ = true;
  last_device_ns_ = device_ns;
  last_t_ns_ = t_ns;
  return t_ns;
}

void ClockMapper::restart_estimate() {
  minima_count_ = 0;
  minima_next_ = 0;
  have_current_ = false;
  have_fit_ = false;
  slewing_ = false;
  ++restarts_;
}

void ClockMapper::restart() {
  restart_estimate();
  have_last_device_ = false;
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
  // is taken at once: a slow slew would only keep the error longer. Where that step is back,
  // update() keeps t_ns from following it at once.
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
