#include "util/clock.hpp"

#include <gtest/gtest.h>

#include <random>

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

TEST(CounterUnwrapper, ExtendsAcrossWraps) {
  CounterUnwrapper u(16);
  EXPECT_EQ(u.unwrap(65530), 65530);
  EXPECT_EQ(u.unwrap(65535), 65535);
  EXPECT_EQ(u.unwrap(3), 65536 + 3);
  EXPECT_EQ(u.unwrap(40000), 65536 + 40000);
  EXPECT_EQ(u.unwrap(2), 2 * 65536 + 2);
}

}  // namespace
