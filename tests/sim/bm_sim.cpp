// SPDX-License-Identifier: Apache-2.0
// Benchmarks of the simulated glove: one frame of both gloves, ground truth, sensor model and wire
// encoding included (what `sim://` costs the host per frame).
#include <benchmark/benchmark.h>

#include "sim/sim_stream.hpp"

#include <array>
#include <memory>

namespace {

void BM_SimFrame(benchmark::State &state) {
  gk::sim::SimConfig config;
  config.realtime = false;
  config.motion_duration_s = 600.0;
  gk::sim::SimGlove left(config, gk::skeleton::Side::Left);
  gk::sim::SimGlove right(config, gk::skeleton::Side::Right);
  auto frame = std::make_unique<gk::sim::SideFrame>();
  std::array<std::uint8_t, gk::sim::kMaxFrameBytes> bytes{};
  std::size_t total = 0;
  for (auto _ : state) {
    total += left.encode_next_frame(*frame, bytes);
    total += right.encode_next_frame(*frame, bytes);
    benchmark::DoNotOptimize(bytes.data());
  }
  state.counters["wire_bytes_per_frame"] =
      static_cast<double>(total) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_SimFrame);

// The same through SimStream::read, unpaced: the transport the device engine sees.
void BM_SimStreamReadFrame(benchmark::State &state) {
  gk::sim::SimConfig config;
  config.realtime = false;
  gk::sim::SimStream stream(config, gk::skeleton::Side::Right);
  std::array<std::uint8_t, 4096> buffer{};
  std::size_t total = 0;
  for (auto _ : state) {
    total += stream.read(buffer, std::chrono::nanoseconds(0)).bytes;
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(total));
}
BENCHMARK(BM_SimStreamReadFrame);

}  // namespace
