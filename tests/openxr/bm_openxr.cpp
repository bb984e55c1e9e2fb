// SPDX-License-Identifier: Apache-2.0
// xrLocateHandJointsEXT as an application calls it: through Khronos' loader and the GloveKit
// layer (no validation layer) into the headless test runtime, the simulated gloves streaming in
// real time. Issue 23's target: <= 20 us per call per hand. The figure is per call (one hand);
// `velocities` adds the XrHandJointVelocitiesEXT chain.
//
//   build/dev/tests/bench/gk_bench --benchmark_filter=OpenXR
#include "openxr/xr_app.hpp"

#include <benchmark/benchmark.h>

#include <chrono>
#include <memory>
#include <thread>

namespace {

using gk::test::xr::App;

std::unique_ptr<App> open_app() {
  if (!gk::test::xr::use_calibrated_sim()) return nullptr;
  gk::test::xr::use_loader_environment("XR_APILAYER_GLOVEKIT_hand_tracking");
  auto app = std::make_unique<App>();
  // Until both hands track (the glove's first frames).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (std::chrono::steady_clock::now() < deadline) {
    bool both = true;
    for (int h = 0; h < 2; ++h) {
      both = both && app->locate_hand(h, app->now()) == XR_SUCCESS && app->locations.isActive;
    }
    if (both) return app;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return nullptr;
}

void BM_OpenXRLocateHandJoints(benchmark::State &state) {
  auto app = open_app();
  if (!app) {
    state.SkipWithError("the layer's hands did not become active");
    return;
  }
  const bool velocities = state.range(0) != 0;
  XrTime t = 0;
  int h = 0;
  long inactive = 0, calls = 0;
  for (auto _ : state) {
    // A display time 20 ms ahead, as a frame's, renewed as a frame loop would (every 64 calls
    // here: the conversion is the runtime's cost, not the layer's).
    if ((calls++ & 63) == 0) t = app->now(20'000'000);
    XrResult r;
    if (velocities) {
      r = app->locate_hand(h, t);
    } else {
      app->locations.next = nullptr;
      auto info =
          gk::test::xr::xr_struct<XrHandJointsLocateInfoEXT>(XR_TYPE_HAND_JOINTS_LOCATE_INFO_EXT);
      info.baseSpace = app->local;
      info.time = t;
      r = app->locate(app->trackers[h], &info, &app->locations);
    }
    benchmark::DoNotOptimize(r);
    inactive += app->locations.isActive ? 0 : 1;
    h ^= 1;
  }
  // Should be 0: every call answered with a tracked hand, not the cheap inactive path.
  state.counters["inactive_calls"] = static_cast<double>(inactive);
  state.SetLabel(velocities ? "with velocities" : "locations only");
}
BENCHMARK(BM_OpenXRLocateHandJoints)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace
