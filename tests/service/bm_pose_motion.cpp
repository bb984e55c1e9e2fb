// SPDX-License-Identifier: Apache-2.0
// What glovekitd's stream thread spends per pose on the POSE's motion (samples/service/
// pose_motion.*, protocol 1.2): PoseMotionReader::read() inside the pose callback of an in-process
// sim:// engine (one side, faster than real time, a stored pose calibration), timed around the
// call alone. One benchmark iteration is one pose; figures in docs/service.md "Figures".
#include <benchmark/benchmark.h>
#include <glovekit/glovekit.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>

#include "service/pose_motion.hpp"
#include "support/sim_pose_calibration.hpp"

namespace {

/// The pose callback: times read() and hands the time to the benchmark loop, one pose at a time.
struct Timed {
  explicit Timed(const gk_device *d) : reader(d) {}
  gk::service::PoseMotionReader reader;
  std::atomic<std::int64_t> read_ns{-1};  ///< the last pose's, -1 once taken
  std::atomic<bool> stop{false};
  std::atomic<std::uint32_t> known{0};

  static void on_pose(gk_device *, const gk_hand_pose *pose, void *payload) {
    auto *self = static_cast<Timed *>(payload);
    // The stream thread waits for the loop to take the previous figure: one pose per iteration,
    // and the loop's own work never overlaps a read().
    while (self->read_ns.load(std::memory_order_acquire) >= 0) {
      if (self->stop.load(std::memory_order_relaxed)) return;
      std::this_thread::yield();
    }
    gk_svc_pose_motion motion;
    const auto t0 = std::chrono::steady_clock::now();
    self->reader.read(*pose, motion);
    const auto t1 = std::chrono::steady_clock::now();
    self->known.store(motion.rates_known, std::memory_order_relaxed);
    self->read_ns.store(std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count(),
                        std::memory_order_release);
  }
};

void BM_ServicePoseMotion(benchmark::State &state) {
  gk_init(nullptr);
  // Under the system's temporary directory ($TMPDIR, else /tmp), unique to this run.
  std::string pattern = (std::filesystem::temp_directory_path() / "gkbench-motion-XXXXXX").string();
  const std::string dir = ::mkdtemp(pattern.data()) != nullptr ? pattern : "";
  constexpr const char *kUri = "sim://?realtime=0&side=left";
  gk_device *d = nullptr;
  std::string error = dir.empty() ? "mkdtemp failed"
                                  : gk::test::store_sim_pose_calibration(kUri, dir, {GK_SIDE_LEFT});
  if (error.empty() &&
      (gk_device_open(&d, kUri) != GK_OK || gk_calibration_load(d, dir.c_str()) != GK_OK)) {
    error = gk_last_error_message();
  }
  if (!error.empty()) {
    state.SkipWithError(error.c_str());
    if (d != nullptr) gk_device_close(d);
    gk_shutdown();
    return;
  }
  Timed timed(d);
  gk_device_set_pose_callback(d, Timed::on_pose, &timed);
  gk_device_start(d);
  for (auto _ : state) {
    std::int64_t ns;
    while ((ns = timed.read_ns.load(std::memory_order_acquire)) < 0) std::this_thread::yield();
    state.SetIterationTime(static_cast<double>(ns) * 1e-9);
    timed.read_ns.store(-1, std::memory_order_release);
  }
  timed.stop.store(true);
  gk_device_stop(d);
  gk_device_close(d);
  gk_shutdown();
  state.counters["rates_known"] = __builtin_popcount(timed.known.load());
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}
BENCHMARK(BM_ServicePoseMotion)->Iterations(3000)->UseManualTime()->Unit(benchmark::kMicrosecond);

}  // namespace
