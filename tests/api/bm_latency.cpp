// SPDX-License-Identifier: Apache-2.0
// Latency from a frame's last byte reaching the engine (gk_frame::received_ns, stamped when the
// stream read returns) to the frame being readable through the C API (gk_device_wait_frame
// returning it), over real-time sim:// at 1 kHz. Reported as counters p50_us and p99_us.
#include <benchmark/benchmark.h>
#include <glovekit/glovekit.h>

#include <algorithm>
#include <vector>

namespace {

void BM_FrameLatencyCapi(benchmark::State &state) {
  gk_init(nullptr);
  gk_device *d = nullptr;
  if (gk_device_open(&d, "sim://?rate=1000&side=right") != GK_OK) {
    state.SkipWithError(gk_last_error_message());
    return;
  }
  gk_device_start(d);
  gk_frame f{};
  f.struct_size = sizeof f;
  std::vector<double> latencies_us;
  latencies_us.reserve(100000);
  std::uint64_t last = 0;
  for (auto _ : state) {
    if (gk_device_wait_frame(d, GK_SIDE_RIGHT, last, 1'000'000'000, &f) != GK_OK) {
      state.SkipWithError("no frame");
      break;
    }
    const std::int64_t now = gk_now_ns();
    last = f.index;
    latencies_us.push_back(static_cast<double>(now - f.received_ns) * 1e-3);
  }
  gk_device_close(d);
  gk_shutdown();
  if (latencies_us.empty()) return;
  std::sort(latencies_us.begin(), latencies_us.end());
  const auto at = [&](double q) {
    return latencies_us[static_cast<std::size_t>(q * static_cast<double>(latencies_us.size() - 1))];
  };
  state.counters["p50_us"] = at(0.50);
  state.counters["p99_us"] = at(0.99);
  state.counters["max_us"] = latencies_us.back();
}
BENCHMARK(BM_FrameLatencyCapi)->Iterations(3000)->UseRealTime()->Unit(benchmark::kMicrosecond);

}  // namespace
