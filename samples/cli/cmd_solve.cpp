// glovekit solve INPUT --out POSE.csv: the whole pipeline over a recording, as fast as it runs.
// Pose calibration comes from the calibration sequence at the start of the recording (N-pose,
// then forward pose, docs/calibration.md); every frame after it is solved and written as pose CSV.
#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>

#include "cli/cli.hpp"
#include "cli/pose_cli.hpp"

namespace gk::cli {
namespace {

struct SolveOptions {
  std::string input;
  std::string out;
};

/// Collects the pose CSV rows from the stream threads; the main thread writes them out.
struct PoseSink {
  std::mutex mutex;
  std::string pending;
  std::atomic<int64_t> t0_device_us{INT64_MIN};
  uint64_t poses[2] = {0, 0};
};

void on_frame(gk_device *, const gk_frame *frame, void *payload) {
  auto &sink = *static_cast<PoseSink *>(payload);
  int64_t unset = INT64_MIN;
  sink.t0_device_us.compare_exchange_strong(unset, frame->device_time_us);
}

void on_pose(gk_device *, const gk_hand_pose *pose, void *payload) {
  auto &sink = *static_cast<PoseSink *>(payload);
  std::lock_guard lock(sink.mutex);
  append_pose_csv(sink.pending, *pose, sink.t0_device_us.load());
  ++sink.poses[pose->side == GK_SIDE_LEFT ? 0 : 1];
}

void run_solve(const SolveOptions &o) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(o.input, ec)) {
    throw ApiError(GK_ERROR_NOT_FOUND, fmt::format("solve: {}: no such file", o.input));
  }
  if (fs::path(o.input).extension() != ".gkrec") {
    throw ApiError(
        GK_ERROR_INVALID_ARGUMENT,
        fmt::format("solve: {}: INPUT must be a .gkrec recording (glovekit record)", o.input));
  }
  install_signal_handlers();
  Library library(log_level());
  DeviceHandle handle("replay://" + o.input + "?realtime=0");
  gk_device *device = handle.device;
  PoseSink sink;
  check(gk_device_set_frame_callback(device, on_frame, &sink), "gk_device_set_frame_callback");
  check(gk_device_set_pose_callback(device, on_pose, &sink), "gk_device_set_pose_callback");

  // Written next to the target and renamed at the end: a failed solve leaves no partial file.
  const std::string partial = o.out + ".partial";
  std::FILE *file = std::fopen(partial.c_str(), "wb");
  if (file == nullptr) {
    throw std::runtime_error(fmt::format("solve: cannot create {}", partial));
  }
  const auto fail = [&](const std::string &why) {
    std::fclose(file);
    std::remove(partial.c_str());
    throw std::runtime_error(why);
  };
  std::fputs(pose_csv_header(), file);

  check(gk_calibration_start(device, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH),
        "gk_calibration_start");
  check(gk_device_start(device), "gk_device_start");
  gk_side sides[2];
  const int n = sides_of(device, sides);
  bool ended[2] = {false, false};
  uint64_t frames[2] = {0, 0};
  std::string chunk;
  const bool tty = isatty(STDERR_FILENO) != 0;
  int64_t next_progress = 0;
  for (;;) {
    bool all_ended = true;
    for (int i = 0; i < n; ++i) {
      if (ended[i]) continue;
      gk_frame f{};
      f.struct_size = sizeof f;
      const gk_result r = gk_device_wait_frame(device, sides[i], frames[i], 20'000'000, &f);
      if (r == GK_OK) {
        frames[i] = f.index;
      } else if (r == GK_ERROR_DISCONNECTED) {
        ended[i] = true;
      } else if (r != GK_ERROR_TIMEOUT) {
        check(r, "gk_device_wait_frame");
      }
      all_ended = all_ended && ended[i];
    }
    {
      std::lock_guard lock(sink.mutex);
      chunk.swap(sink.pending);
    }
    if (!chunk.empty() && std::fwrite(chunk.data(), 1, chunk.size(), file) != chunk.size()) {
      fail(fmt::format("solve: cannot write {}", partial));
    }
    chunk.clear();
    if (tty && gk_now_ns() >= next_progress) {
      std::fprintf(stderr, "\rsolving: %llu frames", static_cast<unsigned long long>(frames[0]));
      next_progress = gk_now_ns() + 200'000'000;
    }
    if (all_ended || g_interrupted.load()) break;
  }
  if (tty) std::fputc('\n', stderr);
  check(gk_device_stop(device), "gk_device_stop");
  check(gk_device_set_pose_callback(device, nullptr, nullptr), "gk_device_set_pose_callback");
  {
    std::lock_guard lock(sink.mutex);
    chunk.swap(sink.pending);
  }
  if (!chunk.empty() && std::fwrite(chunk.data(), 1, chunk.size(), file) != chunk.size()) {
    fail(fmt::format("solve: cannot write {}", partial));
  }
  if (g_interrupted.load()) fail("solve: interrupted; nothing written");
  gk_calibration_report report{};
  if (!last_calibration_report(device, report) || report.ok == 0) {
    const std::string status = pose_calibration_prompt(device);
    fail(fmt::format(
        "solve: {}: no usable pose calibration sequence at the start of the recording (hold the "
        "N-pose about 2 s, then the forward pose about 2 s; docs/calibration.md){}{}",
        o.input, report.message[0] != '\0' ? ":\n" : "",
        report.message[0] != '\0' ? report.message : ("\nlast state: " + status).c_str()));
  }
  if (std::fclose(file) != 0) {
    std::remove(partial.c_str());
    throw std::runtime_error(fmt::format("solve: cannot write {}", partial));
  }
  fs::rename(partial, o.out, ec);
  if (ec) {
    std::remove(partial.c_str());
    throw std::runtime_error(
        fmt::format("solve: cannot rename {} to {}: {}", partial, o.out, ec.message()));
  }
  for (int i = 0; i < n; ++i) {
    fmt::print("{}: {} frames, {} poses\n", side_name(sides[i]), frames[i],
               sink.poses[sides[i] == GK_SIDE_LEFT ? 0 : 1]);
  }
  fmt::print("pose calibration: facing {:.0f} deg from north; wrote {}\n",
             report.heading_rad * 57.29577951308232, o.out);
}

}  // namespace

void register_solve(CLI::App &app) {
  auto o = std::make_shared<SolveOptions>();
  auto *cmd = app.add_subcommand(
      "solve", "Solve every frame of a recording into hand poses (pose CSV, docs/formats.md)");
  cmd->add_option("input", o->input, "A .gkrec recording that starts with the calibration poses")
      ->required();
  cmd->add_option("--out", o->out, "Pose CSV to write")->required();
  cmd->callback([o] { run_solve(*o); });
}

}  // namespace gk::cli
