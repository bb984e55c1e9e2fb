// SPDX-License-Identifier: Apache-2.0
// glovekit solve INPUT --out POSE.csv: the whole pipeline over a recording or a raw IMU CSV, as
// fast as it runs. Pose calibration comes from the calibration sequence at the start of the input
// (N-pose, then forward pose, docs/calibration.md); every frame after it is solved and written as
// pose CSV (and with --angles-out the joint angles as an angles CSV, in --convention). A .gkrec
// recording is replayed (replay://); a raw IMU CSV's samples are pushed into a
// feed:// device (gk_device_push_samples), frame by frame in time order on this thread.
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "cli/cli.hpp"
#include "cli/pose_cli.hpp"
#include "common/angles_csv.hpp"
#include "common/pose_csv.hpp"
#include "common/raw_imu_csv.hpp"
#include "util/files.hpp"

namespace gk::cli {
namespace {

/// Collects the poses from the stream threads; the main thread hands them on in order.
struct PoseQueue {
  std::mutex mutex;
  std::vector<gk_hand_pose> pending;
  /// Per side: the device time of its first frame (each glove has its own clock).
  std::atomic<int64_t> t0_device_us[2] = {INT64_MIN, INT64_MIN};
};

void on_frame(gk_device *, const gk_frame *frame, void *payload) {
  auto &queue = *static_cast<PoseQueue *>(payload);
  int64_t unset = INT64_MIN;
  queue.t0_device_us[frame->side == GK_SIDE_LEFT ? 0 : 1].compare_exchange_strong(
      unset, frame->device_time_us);
}

void on_pose(gk_device *, const gk_hand_pose *pose, void *payload) {
  auto &queue = *static_cast<PoseQueue *>(payload);
  std::lock_guard lock(queue.mutex);
  queue.pending.push_back(*pose);
}

/// The end of every solve: the pose calibration must have succeeded (else the reason, per side).
void require_pose_calibration(gk_device *device, const std::string &path, const char *input,
                              SolveSummary &summary) {
  gk_calibration_report report{};
  if (!last_calibration_report(device, report)) {
    // The run never had both holds: finishing it now gives the reason (which hold, which unit).
    report = gk_calibration_report{};
    report.struct_size = sizeof report;
    gk_calibration_finish(device, &report);
  }
  if (report.ok == 0) {
    const std::string status = pose_calibration_prompt(device);
    throw ApiError(
        GK_ERROR_CALIBRATION_FAILED,
        fmt::format("{}: no usable pose calibration sequence at the start of the {} (hold "
                    "the N-pose about 2 s, then the forward pose about 2 s; docs/calibration.md)"
                    "{}{}",
                    path, input, report.message[0] != '\0' ? ":\n" : "\nlast state: ",
                    report.message[0] != '\0' ? std::string(report.message) : status));
  }
  summary.heading_rad = report.heading_rad;
  gk_side sides[2];
  const int n = sides_of(device, sides);
  for (int i = 0; i < n; ++i) summary.present[static_cast<std::size_t>(sides[i])] = true;
}

/// Poses that the pose callback receives during one gk_device_push_samples call.
struct PushedPoses {
  std::vector<gk_hand_pose> poses;
};

void on_pushed_pose(gk_device *, const gk_hand_pose *pose, void *payload) {
  static_cast<PushedPoses *>(payload)->poses.push_back(*pose);
}

/// A raw IMU CSV through a feed:// device: the file is read and checked whole first (a bad row
/// fails before anything is solved), then its frames are pushed in time order. t_s of each pose
/// is the t_s of the input frame it was solved from.
SolveSummary solve_imu_csv(const std::string &path, const PoseSink &sink,
                           const SolveOptions &options) {
  raw_imu_csv::ImuFile file;
  try {
    file = raw_imu_csv::read(path);
  } catch (const raw_imu_csv::RawImuCsvError &e) {
    throw ApiError(GK_ERROR_INVALID_ARGUMENT, e.what());
  }
  const bool left = file.side_frames[0] > 0;
  const bool right = file.side_frames[1] > 0;
  // The rate is informational (gk_glove_info); the median frame interval of the first side.
  std::vector<std::int64_t> steps;
  const gk_side first_side = file.frames.front().side;
  std::int64_t previous = -1;
  for (const raw_imu_csv::Frame &f : file.frames) {
    if (f.side != first_side) continue;
    if (previous >= 0) steps.push_back(f.t_us - previous);
    previous = f.t_us;
  }
  long long rate_hz = 100;
  if (!steps.empty()) {
    std::nth_element(steps.begin(), steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2),
                     steps.end());
    const auto median_us = static_cast<double>(steps[steps.size() / 2]);
    rate_hz = std::clamp(std::llround(1e6 / median_us), 1LL, 10'000LL);
  }
  DeviceHandle handle(fmt::format("feed://?side={}&rate={}",
                                  left && right ? "both" : (left ? "left" : "right"), rate_hz));
  gk_device *device = handle.device;
  apply_limit_options(device, options.limits);
  check(gk_device_set_angle_convention(device, options.angle_convention),
        "gk_device_set_angle_convention");
  apply_body_options(device, options.body);
  PushedPoses pushed;
  pushed.poses.reserve(2);
  check(gk_device_set_pose_callback(device, on_pushed_pose, &pushed),
        "gk_device_set_pose_callback");
  check(gk_calibration_start(device, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH),
        "gk_calibration_start");
  check(gk_device_start(device), "gk_device_start");
  SolveSummary summary;
  const bool tty = show_progress();  // a terminal and no -q
  int64_t next_progress = 0;
  gk_unit_sample units[GK_UNITS_PER_SIDE];
  for (std::size_t i = 0; i < file.frames.size() && !g_interrupted.load(); ++i) {
    const raw_imu_csv::Frame &frame = file.frames[i];
    frame.to_units(units);
    const gk_result r =
        gk_device_push_samples(device, frame.side, frame.t_us, units, GK_UNITS_PER_SIDE);
    if (r != GK_OK) {
      throw ApiError(r, fmt::format("{}:{}: {}", path, frame.line, gk_last_error_message()));
    }
    const auto s = static_cast<std::size_t>(frame.side);
    ++summary.frames[s];
    for (const gk_hand_pose &pose : pushed.poses) {
      sink(pose, frame.t_s);
      ++summary.poses[static_cast<std::size_t>(pose.side)];
    }
    pushed.poses.clear();
    if (tty && gk_now_ns() >= next_progress) {
      std::fprintf(stderr, "\rsolving %s: %zu of %zu frames", path.c_str(), i + 1,
                   file.frames.size());
      next_progress = gk_now_ns() + 200'000'000;
    }
  }
  if (tty) std::fputc('\n', stderr);
  check(gk_device_stop(device), "gk_device_stop");
  check(gk_device_set_pose_callback(device, nullptr, nullptr), "gk_device_set_pose_callback");
  if (g_interrupted.load()) throw std::runtime_error("interrupted");
  require_pose_calibration(device, path, "input", summary);
  return summary;
}

/// @p text with the characters a URI gives a meaning to percent-encoded (device/uri.hpp decodes).
std::string uri_escape(const std::string &text) {
  std::string out;
  for (const char c : text) {
    if (c == '%' || c == '?' || c == '&' || c == '=' || c == '#') {
      out += fmt::format("%{:02X}", static_cast<unsigned char>(c));
    } else {
      out += c;
    }
  }
  return out;
}

/// Whether every glove of @p device has a pose calibration now.
bool every_side_has_pose(gk_device *device) {
  gk_side sides[2];
  const int n = sides_of(device, sides);
  for (int i = 0; i < n; ++i) {
    gk_calibration_info info{};
    info.struct_size = sizeof info;
    check(gk_calibration_get_info(device, sides[i], &info), "gk_calibration_get_info");
    if (info.has_pose == 0) return false;
  }
  return true;
}

/// A .gkrec recording replayed as fast as the engine runs; poses come from the stream threads.
/// It replays with the calibration it recorded (or --calibration's); a pose calibration run looks
/// for the holds when some glove has no pose calibration at the start, or with --recalibrate.
SolveSummary solve_gkrec(const std::string &path, const PoseSink &sink, SolveOptions &options) {
  std::string uri = "replay://" + uri_escape(path) + "?realtime=0";
  if (options.calibration_files.size() > 2) {
    throw ApiError(GK_ERROR_INVALID_ARGUMENT,
                   "--calibration: at most two files, one per glove of the recording");
  }
  for (std::size_t i = 0; i < options.calibration_files.size(); ++i) {
    uri += fmt::format("&calibration_file{}={}", i == 0 ? "" : "2",
                       uri_escape(options.calibration_files[i]));
  }
  if (options.recalibrate) uri += "&pose_calibration=none";
  DeviceHandle handle(uri);
  gk_device *device = handle.device;
  apply_limit_options(device, options.limits);
  check(gk_device_set_angle_convention(device, options.angle_convention),
        "gk_device_set_angle_convention");
  apply_body_options(device, options.body);
  PoseQueue queue;
  check(gk_device_set_frame_callback(device, on_frame, &queue), "gk_device_set_frame_callback");
  check(gk_device_set_pose_callback(device, on_pose, &queue), "gk_device_set_pose_callback");
  options.calibrated_here = options.recalibrate || !every_side_has_pose(device);
  if (options.calibrated_here) {
    check(gk_calibration_start(device, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH),
          "gk_calibration_start");
  }
  check(gk_device_start(device), "gk_device_start");
  SolveSummary summary;
  gk_side sides[2];
  const int n = sides_of(device, sides);
  bool ended[2] = {false, false};
  std::vector<gk_hand_pose> batch;
  const bool tty = show_progress();  // a terminal and no -q
  int64_t next_progress = 0;
  const auto drain = [&] {
    {
      std::lock_guard lock(queue.mutex);
      batch.swap(queue.pending);
    }
    for (const gk_hand_pose &pose : batch) {
      const int64_t t0 = queue.t0_device_us[pose.side == GK_SIDE_LEFT ? 0 : 1].load();
      sink(pose, static_cast<double>(pose.device_time_us - t0) * 1e-6);
      ++summary.poses[pose.side == GK_SIDE_LEFT ? 0 : 1];
    }
    batch.clear();
  };
  for (;;) {
    bool all_ended = true;
    for (int i = 0; i < n; ++i) {
      const auto s = static_cast<std::size_t>(sides[i]);
      if (ended[i]) continue;
      gk_frame f{};
      f.struct_size = sizeof f;
      const gk_result r = gk_device_wait_frame(device, sides[i], summary.frames[s], 20'000'000, &f);
      if (r == GK_OK) {
        summary.frames[s] = f.index;
      } else if (r == GK_ERROR_DISCONNECTED) {
        ended[i] = true;
      } else if (r != GK_ERROR_TIMEOUT) {
        check(r, "gk_device_wait_frame");
      }
      all_ended = all_ended && ended[i];
    }
    drain();
    if (tty && gk_now_ns() >= next_progress) {
      std::fprintf(
          stderr, "\rsolving %s: %llu frames", path.c_str(),
          static_cast<unsigned long long>(summary.frames[static_cast<std::size_t>(sides[0])]));
      next_progress = gk_now_ns() + 200'000'000;
    }
    if (all_ended || g_interrupted.load()) break;
  }
  if (tty) std::fputc('\n', stderr);
  check(gk_device_stop(device), "gk_device_stop");
  check(gk_device_set_pose_callback(device, nullptr, nullptr), "gk_device_set_pose_callback");
  drain();
  if (g_interrupted.load()) throw std::runtime_error("interrupted");
  gk_calibration_report report{};
  gk_calibration_status status{};
  status.struct_size = sizeof status;
  gk_calibration_get_status(device, sides[0], &status);
  // A run the recording's own pose calibration replaced (it came later in the recording): the
  // poses are the recording's from there on.
  const bool replaced = options.calibrated_here && !options.recalibrate &&
                        !last_calibration_report(device, report) &&
                        status.kind == GK_CALIBRATION_NONE && every_side_has_pose(device);
  if (replaced) options.calibrated_here = false;
  if (options.calibrated_here) {
    require_pose_calibration(device, path, "recording", summary);
  } else {
    for (int i = 0; i < n; ++i) summary.present[static_cast<std::size_t>(sides[i])] = true;
  }
  return summary;
}

}  // namespace

void add_solve_options(CLI::App *cmd, SolveOptions &options) {
  cmd->add_option("--calibration", options.calibration_files,
                  "A .gkrec recording: use this calibration file (JSON, as the store writes it; "
                  "once per glove) instead of the calibration the recording carries")
      ->expected(1)
      ->take_all()
      ->allow_extra_args(false);
  cmd->add_flag("--recalibrate", options.recalibrate,
                "A .gkrec recording: ignore its pose calibration and find the poses again from "
                "the calibration poses (N-pose, forward pose) at its start");
  add_limit_options(cmd, options.limits);
  add_body_options(cmd, options.body);
}

SolveSummary solve_input(const std::string &path, const PoseSink &sink, SolveOptions *options) {
  SolveOptions defaults;
  SolveOptions &o = options != nullptr ? *options : defaults;
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) {
    throw ApiError(GK_ERROR_NOT_FOUND, fmt::format("{}: no such file", path));
  }
  if (!fs::is_regular_file(status)) {
    // Said early and by kind; the reader (util/files.hpp) refuses it as well, without blocking.
    const char *kind = fs::is_fifo(status)             ? "a FIFO (named pipe)"
                       : fs::is_directory(status)      ? "a directory"
                       : fs::is_character_file(status) ? "a character device"
                       : fs::is_block_file(status)     ? "a block device"
                       : fs::is_socket(status)         ? "a socket"
                                                       : "a special file";
    throw ApiError(GK_ERROR_INVALID_ARGUMENT,
                   fmt::format("{}: is {}, not a regular file", path, kind));
  }
  const fs::path extension = fs::path(path).extension();
  if (extension == ".gkrec") return solve_gkrec(path, sink, o);
  if (!o.calibration_files.empty() || o.recalibrate) {
    throw ApiError(GK_ERROR_INVALID_ARGUMENT,
                   fmt::format("{}: --calibration and --recalibrate are for .gkrec recordings (a "
                               "raw IMU CSV is always pose-calibrated from its holds)",
                               path));
  }
  o.calibrated_here = true;
  if (extension == ".csv") return solve_imu_csv(path, sink, o);
  throw ApiError(GK_ERROR_INVALID_ARGUMENT,
                 fmt::format("{}: INPUT must be a .gkrec recording (glovekit record) or a raw IMU "
                             "CSV ending in .csv (docs/formats.md)",
                             path));
}

namespace {

struct SolveCommand {
  std::string input;
  std::string out;
  std::string angles_out;         // --angles-out: the angles CSV as well
  bool convention_given = false;  // --convention (of --angles-out; in solve.angle_convention)
  SolveOptions solve;
};

/// The most rows --angles-out writes: 33 minutes at 100 Hz, as export's bound.
constexpr std::size_t kMaxAngleRows = 200000;

void run_solve(SolveCommand &o) {
  install_signal_handlers();
  if (o.convention_given && o.angles_out.empty()) {
    throw ApiError(GK_ERROR_INVALID_ARGUMENT, "solve: --convention applies to --angles-out only");
  }
  if (!o.angles_out.empty() && o.angles_out == o.out) {
    throw ApiError(GK_ERROR_INVALID_ARGUMENT, "solve: --angles-out must differ from --out");
  }
  Library library(log_level());
  // Held until the end: the two sides' rows are paired (angles_csv::make_table) once both are
  // known.
  std::array<angles_csv::SideSeries, 2> angles;
  // Written to a new "OUT.tmp-<random>" next to the target (util/files.hpp) and renamed at the
  // end: a failed solve leaves no partial file, and a name planted next to OUT is never opened.
  files::OutputFile file;
  if (auto e = file.open(o.out, files::FileMode::Shared)) {
    throw std::runtime_error(fmt::format("solve: cannot create {}: {}", o.out, e->reason));
  }
  std::string rows = std::string(pose_csv::kHeader) + "\n";
  std::optional<files::FileError> write_error;
  const auto flush = [&] {
    if (!rows.empty() && !write_error) write_error = file.write(rows);
    rows.clear();
  };
  SolveSummary summary;
  try {
    summary = solve_input(
        o.input,
        [&](const gk_hand_pose &pose, double t_s) {
          pose_csv::append_rows(rows, pose_csv::from_joint_poses(t_s, pose.side, pose.joints));
          if (rows.size() > (1u << 20)) flush();
          if (!o.angles_out.empty()) {
            const angles_csv::SideAngles a = angles_csv::from_pose(pose, t_s);
            angles[static_cast<std::size_t>(pose.side)].push_back(a);
          }
        },
        &o.solve);
    flush();
  } catch (const ApiError &e) {
    throw ApiError(e.code, std::string("solve: ") + e.what());
  } catch (const std::exception &e) {
    throw std::runtime_error(std::string("solve: ") + e.what());
  }
  // The angles file first: a failure there leaves neither file.
  std::size_t angle_rows = 0;
  files::OutputFile angles_file;
  if (!o.angles_out.empty()) {
    std::vector<gk_side> sides;
    for (gk_side s : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
      if (!angles[static_cast<std::size_t>(s)].empty()) sides.push_back(s);
    }
    angles_csv::Table table;
    try {
      table = angles_csv::make_table(angles, sides, o.solve.angle_convention, 0, kMaxAngleRows);
    } catch (const std::invalid_argument &e) {
      throw ApiError(GK_ERROR_INVALID_ARGUMENT,
                     fmt::format("solve: --angles-out: {}: {}", o.input, e.what()));
    }
    if (auto e = angles_file.open(o.angles_out, files::FileMode::Shared)) {
      throw std::runtime_error(fmt::format("solve: cannot create {}: {}", o.angles_out, e->reason));
    }
    std::string text = angles_csv::header(table.sides, table.convention) + "\n";
    std::optional<files::FileError> angles_error;
    for (std::size_t k = 0; k < table.t_s.size() && !angles_error; ++k) {
      angles_csv::append_row(text, table, k);
      if (text.size() > (1u << 20)) {
        angles_error = angles_file.write(text);
        text.clear();
      }
    }
    if (!angles_error) angles_error = angles_file.write(text);
    if (!angles_error) angles_error = angles_file.commit();
    if (angles_error) {
      throw std::runtime_error(fmt::format("solve: cannot write {}", angles_error->message));
    }
    angle_rows = table.t_s.size();
  }
  if (!write_error) write_error = file.commit();
  if (write_error) {
    throw std::runtime_error(fmt::format("solve: cannot write {}", write_error->message));
  }
  if (!o.angles_out.empty()) {
    fmt::print("wrote {}: angles CSV, {} rows, {} convention, degrees\n", o.angles_out, angle_rows,
               angle_convention_name(o.solve.angle_convention));
  }
  for (std::size_t s = 0; s < 2; ++s) {
    if (!summary.present[s]) continue;
    fmt::print("{}: {} frames, {} poses\n", s == 0 ? "left" : "right", summary.frames[s],
               summary.poses[s]);
  }
  if (o.solve.calibrated_here) {
    fmt::print("pose calibration: facing {:.0f} deg from north; wrote {}\n",
               summary.heading_rad * kRadToDeg, o.out);
  } else {
    fmt::print("pose calibration: the one the recording carries; wrote {}\n", o.out);
  }
}

}  // namespace

void register_solve(CLI::App &app) {
  auto o = std::make_shared<SolveCommand>();
  auto *cmd = app.add_subcommand(
      "solve",
      "Solve every frame of a recording or raw IMU CSV into hand poses (pose CSV, "
      "docs/formats.md)");
  cmd->add_option("input", o->input,
                  "A .gkrec recording or a raw IMU CSV (.csv) that starts with the calibration "
                  "poses")
      ->required();
  cmd->add_option("--out", o->out, "Pose CSV to write")->required();
  cmd->add_option("--angles-out", o->angles_out,
                  "Also write the joint angles: one row per frame, one column per side and angle, "
                  "degrees (angles CSV, docs/formats.md)");
  auto *convention = add_convention_option(cmd, o->solve.angle_convention);
  add_solve_options(cmd, o->solve);
  cmd->callback([o, convention] {
    o->convention_given = convention->count() > 0;
    run_solve(*o);
  });
}

}  // namespace gk::cli
