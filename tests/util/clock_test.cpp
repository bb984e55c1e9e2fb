// SPDX-License-Identifier: Apache-2.0
#include "util/clock.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <vector>

namespace {

using gk::util::ClockMapper;
using gk::util::CounterUnwrapper;

TEST(NowNs, IsMonotonic) {
  auto a = gk::util::now_ns();
  auto b = gk::util::now_ns();
  EXPECT_LE(a, b);
}

// A device clock 50 ppm fast against the host, frames at 100 Hz, transport delay 0.2-3 ms with
// occasional 20 ms spikes: the mapped time must track the true sample time within 0.5 ms.
TEST(ClockMapper, RecoversOffsetAndDriftUnderJitter) {
  std::mt19937 rng(7);
  std::exponential_distribution<double> delay_ms(1.0);
  std::uniform_real_distribution<double> spike(0, 1);
  ClockMapper mapper(500'000'000);
  const double device_rate = 1.0 + 50e-6;  // device seconds per host second
  const std::int64_t host_start = 123'456'789'000;
  double worst_after_settle_ns = 0;
  for (int i = 0; i < 100 * 30; ++i) {
    const double host_true_ns = static_cast<double>(host_start) + i * 10e6;
    const auto device_ns =
        static_cast<std::int64_t>((host_true_ns - static_cast<double>(host_start)) * device_rate);
    double d = 0.2 + delay_ms(rng);
    if (spike(rng) < 0.01) d += 20;
    const auto arrival = static_cast<std::int64_t>(host_true_ns + d * 1e6);
    const auto mapped = mapper.update(device_ns, arrival);
    if (i > 100 * 5) {
      worst_after_settle_ns = std::max(
          worst_after_settle_ns, std::abs(static_cast<double>(mapped) - host_true_ns - 0.2e6));
    }
  }
  EXPECT_LT(worst_after_settle_ns, 0.5e6);
  EXPECT_NEAR(mapper.drift(), -50e-6, 10e-6);  // host advances slower than the device
  EXPECT_GT(mapper.jitter_ns(), 0.0);
}

TEST(ClockMapper, MappedTimeNeverExceedsArrival) {
  ClockMapper mapper(100'000'000);
  for (int i = 0; i < 1000; ++i) {
    const std::int64_t device_ns = i * 1'000'000LL;
    const std::int64_t arrival = 5'000'000'000LL + device_ns + 300'000 + (i % 7) * 100'000;
    EXPECT_LE(mapper.update(device_ns, arrival), arrival + 1);
  }
}

// Window minima that differ from window to window (here by 0, 200 or 400 us in turn): the fitted
// line is their lower envelope, so no frame is mapped later than it arrived. A least-squares line
// through the minima (the mapper before the lower envelope) sat 200 us above the lowest ones.
TEST(ClockMapper, FitsTheLowerEnvelopeOfTheWindowMinima) {
  const std::int64_t window_ns = 100'000'000;
  ClockMapper mapper(window_ns);
  const std::int64_t offset_ns = 9'000'000'000LL;
  for (int i = 0; i < 3000; ++i) {  // 30 s of 100 Hz frames, 300 windows
    const std::int64_t device_ns = i * 10'000'000LL;
    const std::int64_t window = device_ns / window_ns;
    // Each window: one frame at the window's floor, the others 1 ms later.
    const std::int64_t floor_ns = 200'000 * (window % 3);
    const std::int64_t delay_ns = floor_ns + (i % 10 == 3 ? 0 : 1'000'000);
    const std::int64_t arrival = offset_ns + device_ns + delay_ns;
    const std::int64_t mapped = mapper.update(device_ns, arrival);
    if (i >= 100) {  // from 1 s on: two windows of each floor seen, the envelope is flat
      ASSERT_LE(mapped, arrival) << "frame " << i;
      ASSERT_GE(mapped, offset_ns + device_ns - 1000) << "frame " << i;
    }
  }
  EXPECT_NEAR(mapper.drift(), 0.0, 1e-9);
}

// Bluetooth-like delivery: frames leave the radio at connection events 5-30 ms apart, after a
// 2 ms floor; the device clock runs 50 ppm fast. The window minima scatter by hundreds of us, and
// every new fit moves the line: the mapping slews to it over one window, so t_ns never steps
// between two frames. Before the slew, steps of 0.2-0.5 ms at window changes were the rule here.
TEST(ClockMapper, SlewsToANewFitWithoutSteps) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> uniform(0, 1);
  ClockMapper mapper;  // 1 s windows, as Link uses
  const double rate = 1.0 + 50e-6;
  const double floor_ns = 2e6;
  const double host0 = 5e12;
  double event_ns = host0;
  double prev_mapped = 0, prev_true = 0, worst_step_ns = 0, worst_error_ns = 0;
  for (int i = 0; i < 100 * 60; ++i) {
    const double true_ns = host0 + i * 10e6;
    while (event_ns < true_ns + floor_ns) event_ns += 5e6 + 25e6 * uniform(rng);
    const auto device_ns = static_cast<std::int64_t>((true_ns - host0) * rate);
    const auto mapped =
        static_cast<double>(mapper.update(device_ns, static_cast<std::int64_t>(event_ns)));
    if (i > 100 * 10) {
      worst_step_ns =
          std::max(worst_step_ns, std::abs((mapped - prev_mapped) - (true_ns - prev_true)));
      worst_error_ns = std::max(worst_error_ns, std::abs(mapped - true_ns - floor_ns));
    }
    prev_mapped = mapped;
    prev_true = true_ns;
  }
  EXPECT_LT(worst_step_ns, 50e3);
  EXPECT_LT(worst_error_ns, 1e6);
  EXPECT_NEAR(mapper.drift(), 1.0 / rate - 1.0, 8e-6);
}

// A device clock that jumps (firmware reset of its counter base, unwrapped): the change is far
// beyond any slew and is taken at once, at the next window.
TEST(ClockMapper, StepsAtOnceForALargeChange) {
  const std::int64_t window_ns = 100'000'000;
  ClockMapper mapper(window_ns);
  std::int64_t device_ns = 0;
  for (int i = 0; i < 500; ++i, device_ns += 10'000'000) {
    mapper.update(device_ns, 1'000'000'000LL + device_ns + 100'000);
  }
  // The device's clock jumps 50 ms ahead of the host's: arrival - device drops by 50 ms.
  const std::int64_t jump_ns = 50'000'000;
  std::int64_t mapped = 0, arrival = 0;
  for (int i = 0; i < 30; ++i, device_ns += 10'000'000) {
    arrival = 1'000'000'000LL + device_ns - jump_ns + 100'000;
    mapped = mapper.update(device_ns, arrival);
  }
  EXPECT_NEAR(static_cast<double>(arrival - mapped), 0.0, 10e3);
}

// ---- Monotonic t_ns on realistic arrival sequences ---------------------------------------------
//
// Each scenario feeds (device time, arrival) pairs and knows each frame's true host sample time;
// the figures are t_ns - true - floor (the link's constant delay, which one-way timestamps cannot
// see). Every scenario asserts that t_ns strictly increases and never lies after the arrival.

// t_ns lies at most ClockMapper::kPastArrivalNs after the arrival, plus 1 ns per frame of a
// burst.
constexpr double kPastArrivalNs = static_cast<double>(ClockMapper::kPastArrivalNs) + 100;

struct Sample {
  std::int64_t device_ns;
  std::int64_t arrival_ns;
  double true_ns;  // NAN where no true sample time exists (a stream faster than real time)
};

struct RunFigures {
  std::int64_t backward = 0;       // t_ns not above the previous one
  double max_past_arrival_ns = 0;  // t_ns - arrival
  double max_abs_err_ns = 0, sum_abs_err_ns = 0;
  std::int64_t counted = 0;
  double min_interval_ns = INFINITY;
  double max_behind_ns = 0;  // arrival - t_ns
  std::uint64_t restarts = 0;
  double mean_abs_err_ns() const {
    return counted ? sum_abs_err_ns / static_cast<double>(counted) : 0;
  }
};

/// Feeds @p samples one by one; errors count where @p count_error(i) holds.
RunFigures feed(ClockMapper &mapper, const std::vector<Sample> &samples, double floor_ns,
                const std::function<bool(std::size_t)> &count_error,
                const std::function<void(std::size_t)> &before = {}) {
  RunFigures run;
  std::int64_t prev = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (before) before(i);
    const Sample &s = samples[i];
    const std::int64_t t_ns = mapper.update(s.device_ns, s.arrival_ns);
    if (i > 0) {
      if (t_ns <= prev) ++run.backward;
      run.min_interval_ns = std::min(run.min_interval_ns, static_cast<double>(t_ns - prev));
    }
    run.max_past_arrival_ns =
        std::max(run.max_past_arrival_ns, static_cast<double>(t_ns - s.arrival_ns));
    run.max_behind_ns = std::max(run.max_behind_ns, static_cast<double>(s.arrival_ns - t_ns));
    if (!std::isnan(s.true_ns) && count_error(i)) {
      const double err = std::abs(static_cast<double>(t_ns) - s.true_ns - floor_ns);
      run.max_abs_err_ns = std::max(run.max_abs_err_ns, err);
      run.sum_abs_err_ns += err;
      ++run.counted;
    }
    prev = t_ns;
  }
  run.restarts = mapper.restarts();
  return run;
}

void print(const char *name, const RunFigures &r) {
  std::printf(
      "[ figures  ] %s: |err| mean %.1f us, max %.1f us; backward %lld; min interval %.1f us; "
      "past arrival max %.1f us; restarts %llu\n",
      name, r.mean_abs_err_ns() / 1e3, r.max_abs_err_ns / 1e3, static_cast<long long>(r.backward),
      r.min_interval_ns / 1e3, r.max_past_arrival_ns / 1e3,
      static_cast<unsigned long long>(r.restarts));
}

/// USB full-speed-like delivery: 125 us floor, the 1 ms poll phase, host scheduling.
std::int64_t usb_arrival(double true_ns, std::mt19937 &rng) {
  std::uniform_real_distribution<double> poll(0, 1e6);
  std::gamma_distribution<double> sched(2.0, 50e3);
  return static_cast<std::int64_t>(true_ns + 125e3 + poll(rng) + sched(rng));
}

/// Bluetooth SPP-like delivery: connection events 5-30 ms apart after a 2 ms floor, 0.3 % of
/// them stalled 50-200 ms; frames ready by an event leave together (one arrival for a burst).
std::vector<std::int64_t> bt_arrivals(const std::vector<double> &true_ns, std::mt19937 &rng) {
  std::uniform_real_distribution<double> uniform(0, 1);
  std::vector<std::int64_t> out(true_ns.size());
  double event_ns = true_ns.front();
  std::size_t i = 0;
  while (i < true_ns.size()) {
    event_ns += 5e6 + 25e6 * uniform(rng);
    if (uniform(rng) < 0.003) event_ns += 50e6 + 150e6 * uniform(rng);
    while (i < true_ns.size() && true_ns[i] + 2e6 <= event_ns) {
      out[i++] = static_cast<std::int64_t>(event_ns);
    }
  }
  return out;
}

// Bluetooth from the first frame on, a device clock 200 ppm fast: the first fits and every
// window change move the estimate, stalls bunch frames. t_ns never goes back, and its error is
// what the estimate's is (docs/transports.md "Clock mapping": p99 <= 1 ms after 5 s).
TEST(ClockMapperMonotonic, BluetoothJitterNeverGoesBack) {
  std::mt19937 rng(3);
  const double host0 = 2e12, rate = 1.0 + 200e-6;
  std::vector<double> true_ns(100 * 120);
  for (std::size_t i = 0; i < true_ns.size(); ++i)
    true_ns[i] = host0 + static_cast<double>(i) * 10e6;
  const std::vector<std::int64_t> arrival = bt_arrivals(true_ns, rng);
  std::vector<Sample> samples;
  for (std::size_t i = 0; i < true_ns.size(); ++i) {
    samples.push_back({static_cast<std::int64_t>((true_ns[i] - host0) * rate) / 1000 * 1000,
                       arrival[i], true_ns[i]});
  }
  ClockMapper mapper;
  const RunFigures r = feed(mapper, samples, 2e6, [](std::size_t i) { return i >= 100 * 5; });
  print("bluetooth 200 ppm", r);
  EXPECT_EQ(r.backward, 0);
  EXPECT_LE(r.max_past_arrival_ns, kPastArrivalNs);
  EXPECT_LT(r.max_abs_err_ns, 1e6);
  EXPECT_LT(r.mean_abs_err_ns(), 0.3e6);
  EXPECT_EQ(r.restarts, 0u);  // jitter is no clock jump
}

// USB, a device clock that jumps 50 ms ahead at 20 s and back again at 40 s (firmware setting
// its time base): the jump ahead is seen at its first sample (mapped 50 ms after it arrived), the
// jump back by the device time going back. Each restarts the estimate; t_ns stays within the
// link's delay of the truth throughout, without a step back.
TEST(ClockMapperMonotonic, DeviceClockJumpsForwardAndBack) {
  std::mt19937 rng(5);
  const double host0 = 3e12;
  std::vector<Sample> samples;
  for (int i = 0; i < 100 * 60; ++i) {
    const double t = i * 10e6;
    const double jump_ns = (i >= 100 * 20 && i < 100 * 40) ? 50e6 : 0.0;
    samples.push_back(
        {static_cast<std::int64_t>(5e9 + t + jump_ns), usb_arrival(host0 + t, rng), host0 + t});
  }
  ClockMapper mapper;
  const RunFigures r = feed(mapper, samples, 125e3, [](std::size_t i) { return i >= 100 * 2; });
  print("usb clock jumps +50/-50 ms", r);
  EXPECT_EQ(r.backward, 0);
  EXPECT_LE(r.max_past_arrival_ns, kPastArrivalNs);
  EXPECT_LT(r.max_abs_err_ns, 1.5e6);  // at most one arrival's delay, right at a jump
  EXPECT_LT(r.mean_abs_err_ns(), 0.1e6);
  EXPECT_EQ(r.restarts, 2u);
  EXPECT_GT(r.min_interval_ns, 7e6);  // no freeze: frames 10 ms apart stay about 10 ms apart
}

// The glove reboots at 30 s on a link that stays open: no frames for 300 ms, then its clock
// counts from 0 again. Once with the device layer's restart() (a reconnection), once without
// (the mapper sees the device time go back). Either way t_ns goes on from where it was and
// follows the new clock within the link's delay at once.
TEST(ClockMapperMonotonic, RebootToZero) {
  for (const bool told : {false, true}) {
    std::mt19937 rng(9);
    const double host0 = 4e12, boot_s = 30.0, down_ns = 300e6;
    std::vector<Sample> samples;
    for (int i = 0; i < 100 * 60; ++i) {
      const double t = i * 10e6;
      const bool rebooted = t >= boot_s * 1e9;
      const double host_t = t + (rebooted ? down_ns : 0.0);
      const double device_t = rebooted ? t - boot_s * 1e9 : 12e9 + t;
      samples.push_back(
          {static_cast<std::int64_t>(device_t), usb_arrival(host0 + host_t, rng), host0 + host_t});
    }
    ClockMapper mapper;
    const std::size_t boot_index = static_cast<std::size_t>(boot_s * 100);
    const RunFigures r = feed(
        mapper, samples, 125e3, [](std::size_t i) { return i >= 100 * 2; },
        [&](std::size_t i) {
          if (told && i == boot_index) mapper.restart();
        });
    print(told ? "usb reboot, restart()" : "usb reboot, unannounced", r);
    EXPECT_EQ(r.backward, 0) << told;
    EXPECT_LE(r.max_past_arrival_ns, kPastArrivalNs) << told;
    EXPECT_LT(r.max_abs_err_ns, 1.5e6) << told;
    EXPECT_LT(r.mean_abs_err_ns(), 0.1e6) << told;
    EXPECT_EQ(r.restarts, 1u) << told;
  }
}

// A stream faster than real time (sim:// or replay:// with realtime=0): 10 ms of device time
// per frame, read in bursts of 50 frames 1 ms apart (500 times real time), and a replay at twice
// real time over USB. No true host time exists: t_ns must increase, stay at or before each
// arrival, and not fall far behind the arrivals.
TEST(ClockMapperMonotonic, FasterThanRealTimeStreams) {
  {
    ClockMapper mapper;
    std::int64_t prev = 0, max_behind_ns = 0;
    std::int64_t device_ns = 0;
    for (int read = 0; read < 2000; ++read) {
      const std::int64_t arrival = 7'000'000'000LL + read * 1'000'000LL;
      for (int k = 0; k < 50; ++k, device_ns += 10'000'000) {
        const std::int64_t t_ns = mapper.update(device_ns, arrival);
        if (read + k > 0) {
          ASSERT_GT(t_ns, prev) << read << " " << k;
        }
        ASSERT_LE(t_ns, arrival + k) << read << " " << k;
        max_behind_ns = std::max(max_behind_ns, arrival - t_ns);
        prev = t_ns;
      }
    }
    std::printf("[ figures  ] 500x real time in bursts: arrival - t_ns max %.1f us\n",
                static_cast<double>(max_behind_ns) / 1e3);
    EXPECT_LT(max_behind_ns, 1'000'000);  // a read's frames share one arrival: within a read
  }
  {
    std::mt19937 rng(13);
    std::vector<Sample> samples;
    for (int i = 0; i < 100 * 120; ++i) {
      const double host_t = i * 5e6;  // 10 ms frames every 5 ms
      samples.push_back(
          {static_cast<std::int64_t>(i * 10e6), usb_arrival(9e12 + host_t, rng), NAN});
    }
    ClockMapper mapper;
    const RunFigures r = feed(mapper, samples, 0, [](std::size_t) { return false; });
    print("2x real time over usb", r);
    EXPECT_EQ(r.backward, 0);
    EXPECT_LE(r.max_past_arrival_ns, kPastArrivalNs);
    std::printf("[ figures  ] 2x real time over usb: arrival - t_ns max %.1f us\n",
                r.max_behind_ns / 1e3);
    EXPECT_LT(r.max_behind_ns, 2.5e6);
  }
}

// A device clock 0.3 % fast (an untrimmed RC oscillator): until the second window the mapper
// assumes no drift, runs ahead of the truth, is held at the arrivals, and the first fit with a
// drift moves the estimate back by the delay it ran ahead. t_ns runs slow to absorb it: no
// frame interval shrinks to a freeze, none goes back, and the error settles as before.
TEST(ClockMapperMonotonic, AFitThatMovesBackIsRunIntoSlowly) {
  std::mt19937 rng(17);
  const double host0 = 6e12, rate = 1.0 + 3000e-6;
  std::vector<Sample> samples;
  for (int i = 0; i < 100 * 40; ++i) {
    const double t = i * 10e6;
    samples.push_back(
        {static_cast<std::int64_t>(t * rate), usb_arrival(host0 + t, rng), host0 + t});
  }
  ClockMapper mapper;
  const RunFigures r = feed(mapper, samples, 125e3, [](std::size_t i) { return i >= 100 * 10; });
  print("usb 3000 ppm", r);
  EXPECT_EQ(r.backward, 0);
  EXPECT_LE(r.max_past_arrival_ns, kPastArrivalNs);
  EXPECT_GT(r.min_interval_ns, 7e6);
  EXPECT_LT(r.max_abs_err_ns, 0.5e6);
  EXPECT_NEAR(mapper.drift(), 1.0 / rate - 1.0, 20e-6);
}

TEST(CounterUnwrapper, ExtendsAcrossWraps) {
  CounterUnwrapper u(16);
  EXPECT_EQ(u.unwrap(65530), 65530);
  EXPECT_EQ(u.unwrap(65535), 65535);
  EXPECT_EQ(u.unwrap(3), 65536 + 3);
  EXPECT_EQ(u.unwrap(40000), 65536 + 40000);
  EXPECT_EQ(u.unwrap(2), 2 * 65536 + 2);
}

}  // namespace
