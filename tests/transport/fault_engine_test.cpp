// SPDX-License-Identifier: Apache-2.0
// The fault-injecting stream around the simulated glove's wire stream, through the real engine
// (issue 7 item 5): the same simulated session (same seed, produced as fast as it is read, so
// byte for byte the same; a calibrated glove: the simulator without sensor errors, whose heading
// is meaningful) is run once clean and once with a burst of faults in its middle; the
// engine must keep streaming, count what it lost, and each unit's orientation must be back
// within a small angle of the clean run's within 1 s of the burst's end.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <thread>
#include <vector>

#include "device/device.hpp"
#include "sim/sim_stream.hpp"
#include "transport/fault_stream.hpp"

namespace {

using gk::transport::FaultConfig;
using gk::transport::FaultCounts;
using gk::transport::FaultStream;

constexpr std::uint32_t kFrames = 1500;  // 15 s of device time at 100 Hz
constexpr double kRateHz = 100.0;
// The burst: inner bytes of device seconds 3 to 8 (a raw 18-unit frame is 366 wire bytes).
constexpr std::uint64_t kFrameBytes = 366;
constexpr std::uint64_t kBurstFrom = 300 * kFrameBytes;
constexpr std::uint64_t kBurstUntil = 800 * kFrameBytes;
constexpr double kRecoveredDeg = 5.0;  // "back within a small angle"

struct Session {
  const gk::device::Link *link = nullptr;
  // By the glove's sequence number.
  std::vector<std::array<std::array<float, 4>, GK_UNITS_PER_SIDE>> q;
  std::vector<std::uint32_t> valid;  // bit per unit: ORIENTATION_VALID
  std::vector<bool> have;
  std::vector<std::uint64_t> losses;  // crc + framing errors + frames lost, when it arrived
  std::uint64_t frames = 0;
  gk::device::LinkStats stats;
  FaultCounts counts{};

  Session() : q(kFrames + 8), valid(kFrames + 8), have(kFrames + 8), losses(kFrames + 8) {}
};

void on_frame(const gk::device::Frame &f, Session &run) {
  ++run.frames;
  if (f.sequence >= run.q.size()) return;
  const std::size_t s = f.sequence;
  run.have[s] = true;
  std::uint32_t valid = 0;
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    // (w, x, y, z) in float, as the C API hands it out (the filter's own float values).
    const Eigen::Quaterniond &q = f.units[u].q_world_from_imu;
    run.q[s][u] = {static_cast<float>(q.w()), static_cast<float>(q.x()), static_cast<float>(q.y()),
                   static_cast<float>(q.z())};
    if (f.units[u].flags & GK_UNIT_FLAG_ORIENTATION_VALID) valid |= 1u << u;
  }
  run.valid[s] = valid;
  const gk::device::LinkStats st = run.link->stats();
  run.losses[s] = st.crc_errors + st.framing_errors + st.frames_lost;
}

/// The session through the engine, with @p faults on its wire stream (nullptr: clean).
Session run_session(const FaultConfig *faults) {
  gk::sim::SimConfig config = gk::sim::parse_sim_uri(
      "sim://?side=right&realtime=0&seed=7&errors=0&frames=" + std::to_string(kFrames));
  config.autostart = false;
  auto sims = gk::sim::make_sim_streams(config);
  std::unique_ptr<gk::transport::ByteStream> stream = std::move(sims.front());
  FaultStream *fault = nullptr;
  if (faults != nullptr) {
    auto wrapped = std::make_unique<FaultStream>(std::move(stream), *faults);
    fault = wrapped.get();
    stream = std::move(wrapped);
  }
  std::vector<std::unique_ptr<gk::transport::ByteStream>> streams;
  streams.push_back(std::move(stream));
  auto device = gk::device::Device::from_streams(std::move(streams), {}, false);
  auto run = std::make_unique<Session>();
  run->link = device->link(GK_SIDE_RIGHT);
  EXPECT_NE(run->link, nullptr);
  device->set_frame_listener([&run = *run](const gk::device::Frame &f) { on_frame(f, run); });
  device->start();
  for (int i = 0; i < 6000 && run->link->link_state() != GK_LINK_STATE_ENDED; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(run->link->link_state(), GK_LINK_STATE_ENDED) << "the session did not end in 60 s";
  device->stop();
  run->stats = run->link->stats();
  if (fault != nullptr) run->counts = fault->counts();
  return std::move(*run);
}

const Session &clean_run() {
  static const Session run = run_session(nullptr);
  return run;
}

double angle_deg(const std::array<float, 4> &a, const std::array<float, 4> &b) {
  // The rotation between the two, r = conj(a) * b, from its vector part and scalar part: exact
  // zero for equal quaternions (acos of a float dot product is not: |q|^2 is 1 - 1e-7).
  const double aw = a[0], ax = a[1], ay = a[2], az = a[3];
  const double bw = b[0], bx = b[1], by = b[2], bz = b[3];
  const double rw = aw * bw + ax * bx + ay * by + az * bz;
  const double rx = aw * bx - ax * bw - ay * bz + az * by;
  const double ry = aw * by + ax * bz - ay * bw - az * bx;
  const double rz = aw * bz - ax * by + ay * bx - az * bw;
  return 2.0 * std::atan2(std::sqrt(rx * rx + ry * ry + rz * rz), std::abs(rw)) * 180.0 / M_PI;
}

struct Comparison {
  std::uint32_t first_fault = 0;  // sequence of the first frame that saw a loss counted
  std::uint32_t last_fault = 0;   // ... and of the last one
  double max_during_deg = 0.0;    // worst unit, frames between the two
  double max_after_deg = 0.0;     // worst unit from 1 s after the last fault to the end
  double recovery_s = 0.0;        // from the last fault to staying within kRecoveredDeg
  std::uint32_t frames_in_burst = 0;
  std::uint32_t invalid_in_burst = 0;  // frames where only one run had a valid orientation
};

Comparison compare(const Session &clean, const Session &faulty) {
  Comparison c;
  bool seen = false;
  std::uint64_t previous = 0;
  for (std::uint32_t s = 0; s < kFrames; ++s) {
    if (!faulty.have[s]) continue;
    if (faulty.losses[s] != previous) {
      if (!seen) c.first_fault = s;
      seen = true;
      c.last_fault = s;
      previous = faulty.losses[s];
    }
  }
  std::uint32_t last_bad = c.last_fault;
  for (std::uint32_t s = 0; s < kFrames; ++s) {
    if (!faulty.have[s] || !clean.have[s]) continue;
    double worst = 0.0;
    for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      // A unit both runs call valid; an invalid orientation (a restarted filter) is the bigger
      // fault and counts as far off.
      const bool both = (clean.valid[s] & faulty.valid[s] & (1u << u)) != 0;
      const bool either = ((clean.valid[s] | faulty.valid[s]) & (1u << u)) != 0;
      if (both) {
        worst = std::max(worst, angle_deg(clean.q[s][u], faulty.q[s][u]));
      } else if (either) {
        worst = 180.0;
      }
    }
    if (s >= c.first_fault && s <= c.last_fault) {
      // A filter restarted by a gap is valid at once; the bound is on the orientations.
      if (worst < 180.0) c.max_during_deg = std::max(c.max_during_deg, worst);
      if (worst >= 180.0) ++c.invalid_in_burst;
      ++c.frames_in_burst;
    }
    if (s > c.last_fault && worst >= kRecoveredDeg) last_bad = s;
    if (s >= c.last_fault + static_cast<std::uint32_t>(kRateHz))
      c.max_after_deg = std::max(c.max_after_deg, worst);
  }
  c.recovery_s = static_cast<double>(last_bad - c.last_fault) / kRateHz;
  return c;
}

void print(const char *what, const Session &run, const Comparison &c) {
  std::printf(
      "[figure] %s: frames %llu of %u, lost %llu (gaps %llu), crc errors %llu, framing errors "
      "%llu, bytes skipped %llu; injected: %llu dropped, %llu corrupted, %llu duplicated, %llu "
      "delays in %llu bytes; faults seen seq %u..%u (%u frames through, %u valid in one run only); "
      "worst unit during "
      "%.2f deg, after +1 s %.3f deg; recovery to < %.1f deg: %.2f s\n",
      what, static_cast<unsigned long long>(run.stats.frames), kFrames,
      static_cast<unsigned long long>(run.stats.frames_lost),
      static_cast<unsigned long long>(run.stats.gaps),
      static_cast<unsigned long long>(run.stats.crc_errors),
      static_cast<unsigned long long>(run.stats.framing_errors),
      static_cast<unsigned long long>(run.stats.bytes_skipped),
      static_cast<unsigned long long>(run.counts.dropped),
      static_cast<unsigned long long>(run.counts.corrupted),
      static_cast<unsigned long long>(run.counts.duplicated),
      static_cast<unsigned long long>(run.counts.delays),
      static_cast<unsigned long long>(run.counts.bytes_in), c.first_fault, c.last_fault,
      c.frames_in_burst, c.invalid_in_burst, c.max_during_deg, c.max_after_deg, kRecoveredDeg,
      c.recovery_s);
}

FaultConfig burst() {
  FaultConfig f;
  f.seed = 2024;
  f.active_from_byte = kBurstFrom;
  f.active_until_byte = kBurstUntil;
  return f;
}

/// The checks every lossy burst must pass.
void expect_recovers(const char *what, const Session &run) {
  const Session &clean = clean_run();
  ASSERT_EQ(clean.stats.frames, kFrames);
  ASSERT_EQ(clean.stats.crc_errors + clean.stats.framing_errors + clean.stats.frames_lost, 0u);
  const Comparison c = compare(clean, run);
  print(what, run, c);
  // The engine kept streaming: frames came through the burst and every frame after it.
  EXPECT_GT(c.frames_in_burst, 0u);
  for (std::uint32_t s = c.last_fault + 1; s < kFrames; ++s) EXPECT_TRUE(run.have[s]) << s;
  // It counted what it lost: every frame is either received or counted lost (the first frames
  // before the start cannot be missed: the sequence is tracked from the first one).
  EXPECT_GT(run.stats.frames_lost, 0u);
  EXPECT_EQ(run.stats.frames + run.stats.frames_lost, kFrames);
  // Bounded during, recovered within 1 s after.
  EXPECT_LT(c.max_during_deg, 30.0);  // measured 8 to 13 degrees
  EXPECT_LE(c.recovery_s, 1.0);
  EXPECT_LT(c.max_after_deg, kRecoveredDeg);
}

TEST(FaultEngine, OnePercentCorruptedBytes) {
  FaultConfig f = burst();
  f.corrupt_rate = 0.01;
  const Session run = run_session(&f);
  EXPECT_GT(run.counts.corrupted, 0u);
  EXPECT_GT(run.stats.crc_errors + run.stats.framing_errors, 0u);
  expect_recovers("1 % corrupted bytes", run);
}

TEST(FaultEngine, OnePercentDroppedBytes) {
  FaultConfig f = burst();
  f.drop_rate = 0.01;
  const Session run = run_session(&f);
  EXPECT_GT(run.counts.dropped, 0u);
  expect_recovers("1 % dropped bytes", run);
}

TEST(FaultEngine, OnePercentDuplicatedBytes) {
  FaultConfig f = burst();
  f.duplicate_rate = 0.01;
  const Session run = run_session(&f);
  EXPECT_GT(run.counts.duplicated, 0u);
  expect_recovers("1 % duplicated bytes", run);
}

TEST(FaultEngine, DelaysLoseNothingAndChangeNoOrientation) {
  FaultConfig f = burst();
  f.delay_rate = 0.0001;
  f.delay = std::chrono::milliseconds(20);
  const Session run = run_session(&f);
  const Session &clean = clean_run();
  EXPECT_GT(run.counts.delays, 0u);
  EXPECT_EQ(run.stats.frames, kFrames);
  EXPECT_EQ(run.stats.crc_errors + run.stats.framing_errors + run.stats.frames_lost, 0u);
  // The filters step on the device's clock, not on arrival: the same frames give the same
  // orientations, however late they come.
  double worst = 0.0;
  for (std::uint32_t s = 0; s < kFrames; ++s) {
    ASSERT_TRUE(run.have[s]) << s;
    ASSERT_EQ(run.valid[s], clean.valid[s]) << s;
    for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u)
      worst = std::max(worst, angle_deg(clean.q[s][u], run.q[s][u]));
  }
  std::printf(
      "[figure] delays: %llu holds of 20 ms, frames %llu of %u, worst unit difference "
      "%.6f deg\n",
      static_cast<unsigned long long>(run.counts.delays),
      static_cast<unsigned long long>(run.stats.frames), kFrames, worst);
  EXPECT_LT(worst, 1e-3);
}

TEST(FaultEngine, TheCleanSessionIsReproducible) {
  // The premise of the comparisons above: the same seed gives the same orientations.
  const Session again = run_session(nullptr);
  const Session &clean = clean_run();
  double worst = 0.0;
  std::uint32_t first_diff = kFrames;
  for (std::uint32_t s = 0; s < kFrames; ++s) {
    ASSERT_TRUE(again.have[s] && clean.have[s]) << s;
    for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      const double a = angle_deg(clean.q[s][u], again.q[s][u]);
      if (a > 0.0 && first_diff == kFrames) first_diff = s;
      worst = std::max(worst, a);
    }
  }
  std::printf("[figure] two clean runs: worst unit difference %.6f deg (first at seq %u)\n", worst,
              first_diff);
  EXPECT_LT(worst, 1e-3);
}

}  // namespace
