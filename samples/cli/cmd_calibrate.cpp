// SPDX-License-Identifier: Apache-2.0
// glovekit calibrate URI: the guided calibration wizard. For each step in order (sensor
// calibration, gyro bias, pose calibration, docs/calibration.md and docs/sensor-calibration.md)
// it prints what to do, waits for Enter (unless --yes), runs the calibration with a live progress
// view, finishes it when every side is done and prints a result table per unit. A refused step is
// offered again; at the end the calibration is saved (gk_calibration_save) and the file named.
//
// Streaming: the device streams only while a step runs (gk_calibration_start, then
// gk_device_start, ..., gk_calibration_finish, gk_device_stop), so a glove's frames between steps,
// while the user reads the next instructions, reach no run. A run started before the device
// starts sees the stream from its first frame. On sim:// the wearer's motion is a script on the
// simulator's clock (docs/cli.md "calibrate"): with realtime=0 the script waits for the wizard
// (frames are made only while the device streams), in real time it runs on during the prompts.
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "cli/body_cli.hpp"
#include "cli/cli.hpp"

namespace gk::cli {
namespace {

struct Step {
  const char *name;  ///< as given to --steps
  gk_calibration_kind kind;
  const char *title;
  const char *instructions;
  /// Seconds of stream the wizard keeps collecting after every unit is done (see kSteps).
  double extra_s;
};

// In wizard order: the holds of the pose calibration need bias-free gyro rates ("turning slower
// than 3 deg/s", docs/calibration.md), so the sensors come first, the gyro bias second.
// The sensor step goes on for 12 s of stream after every unit is done, for two reasons seen on
// the simulated sweep (sim://?motion=wizard&realtime=0):
// - "done" counts the direction cells the nominal accelerometer has hit at rest; the finish
//   checks the coverage again with the fitted calibration (at least 0.25), and a run finished
//   the moment it is done was refused in 4 of 20 runs by a hair ("coverage 0.24 < 0.25"; none
//   of 16 with a 5 s margin);
// - ended earlier (every unit is done at 39-42 s of the 56.5 s sweep), the gyro-bias step that
//   follows collects its rest from the sweep's short holds instead of one still period, and the
//   pose calibration after it was refused in 2 of 8 runs (thumb and index units off by 9-22 deg);
//   with the margin all 8 runs were accepted.
// For a wearer this is "keep turning a little longer"; the fits only gain from more data.
const Step kSteps[] = {
    {"sensors", GK_CALIBRATION_SENSORS, "sensor calibration",
     "Turn each hand and arm slowly through all orientations, pausing about 1 s in each:\n"
     "palm up, palm down, thumb up, thumb down, fingers pointing up and down, arm raised\n"
     "forward, to the side and hanging. Keep going until every unit is done and 12 s more\n"
     "(about a minute in all).",
     12.0},
    {"gyro", GK_CALIBRATION_GYRO_BIAS, "gyro bias",
     "Keep both hands and arms completely still, anywhere (resting on a table is best),\n"
     "for about 3 s. The wizard notices the rest by itself.",
     0.0},
    {"pose", GK_CALIBRATION_POSE, "pose calibration",
     "Stand up straight and face the way that is to be \"forward\".\n"
     "1. N-pose, about 2 s: arms hanging straight down beside the body, palms facing the\n"
     "   thighs, fingers straight and together, thumb against the index finger. Hold still.\n"
     "2. Forward pose, about 2 s: raise both straight arms to the front until they are\n"
     "   horizontal, palms down, fingers and thumb together. Hold still.\n"
     "The holds are found automatically; nothing to press between them.",
     0.0},
};

struct Options {
  std::string uri;
  bool yes = false;
  std::vector<std::string> steps = {"sensors", "gyro", "pose"};
  double timeout_s = 180.0;
  int attempts = 3;
  bool no_save = false;
  BodyOptions body;  // --body, --hand-length, ...: saved with the pose calibration
};

/// Thrown when Ctrl-C (or SIGTERM) ends the wizard; the run in progress has been cancelled.
struct Interrupted {};

const char *source_name(gk_calibration_source s) {
  switch (s) {
    case GK_CALIBRATION_SOURCE_FACTORY:
      return "factory (nominal scales)";
    case GK_CALIBRATION_SOURCE_HOST_FILE:
      return "host file";
    case GK_CALIBRATION_SOURCE_DEVICE:
      return "the glove's flash";
    case GK_CALIBRATION_SOURCE_SESSION:
      return "this session (not saved)";
    case GK_CALIBRATION_SOURCE_DEVICE_FACTORY:
      return "factory calibration (the glove's flash)";
    default:
      return "unknown";
  }
}

/// One line from standard input, without the newline. Ctrl-C while waiting throws Interrupted
/// (the signal handler has no SA_RESTART, so read() returns EINTR); a closed input is an error:
/// the wizard cannot go on without answers.
std::string read_answer() {
  std::string line;
  for (;;) {
    char c = 0;
    const ssize_t n = ::read(STDIN_FILENO, &c, 1);
    if (g_interrupted.load()) throw Interrupted{};
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      throw ApiError(GK_ERROR_BAD_STATE,
                     "standard input closed while waiting for an answer (pass --yes to run the "
                     "wizard without prompts)");
    }
    if (c == '\n') {
      // A terminal echoes the user's Enter; piped answers are not echoed.
      if (isatty(STDIN_FILENO) == 0) fmt::print("\n");
      return line;
    }
    line += c;
  }
}

struct SideView {
  gk_side side = GK_SIDE_LEFT;
  gk_calibration_status status{};
  uint32_t missing_mask = 0;  ///< units flagged missing in the latest frame
  bool have_frame = false;
  uint64_t frames = 0;         ///< frames of this side seen by the step
  int64_t device_time_us = 0;  ///< of the latest frame
  int64_t elapsed_us = 0;      ///< device time since the side's first frame in the wizard
  int64_t done_at_us = -1;     ///< device time when the side was first seen done, -1 before
  double extra_left_s = 0.0;   ///< of the step's margin after done
  bool ready = false;          ///< done and the margin collected
  int printed_decile = 0;      ///< non-TTY: the last 10 % mark printed
};

/// A side is done when its status says so or, for the per-unit sensor steps, when every unit
/// that answers is done: a unit that sends nothing (unplugged, broken) never collects anything,
/// and gk_calibration_finish() leaves it out ("refused: no data") without refusing the side.
bool side_done(const SideView &v) {
  if (v.status.done != 0) return true;
  if (v.status.kind == GK_CALIBRATION_POSE || !v.have_frame) return false;
  bool any = false;
  for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    if (v.missing_mask & (1u << u)) continue;
    if (v.status.units[u].done == 0) return false;
    any = true;
  }
  return any;
}

/// What the stream threads see of a running step, read by the main thread for the display.
///
/// The step is watched from the frame callback, on the glove's own clock, not by polling: a
/// stream faster than real time (sim:// realtime=0 runs the wearer's script at a hundred times
/// real time and more) would run seconds of the script past "done" between two polls, into the
/// part the next step needs. Each side's status is read every kStatusEvery frames; when every
/// side is ready the callback holds the stream threads (they share the device's callback lock)
/// until the main thread has seen it and stops the device. Polling the status from the main
/// thread would also contend with the stream threads for the calibration's lock.
///
/// The two gloves stream on two threads, each as fast as it is scheduled, so on a stream faster
/// than real time one glove's script can run tens of seconds ahead of the other's, past what the
/// next step needs, while the run waits for the slower side. The callback therefore keeps the
/// gloves together on their own clocks (time since each one's first frame): a side more than
/// kLeadUs ahead waits 1 ms per frame. The callbacks of both sides run under one lock of the
/// device, so the other side delivers at most one frame per wait: the lead stops growing, and a
/// side ahead is held to 1000 frames/s, far above any real glove's rate, so a real-time stream
/// never waits (not even when the other glove stalls).
struct StepWatch {
  static constexpr uint64_t kStatusEvery = 5;
  /// A glove whose stream is further than this ahead of the other's is slowed down (below).
  static constexpr int64_t kLeadUs = 100'000;
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<SideView> views;
  /// Per gk_side: device time of the side's first frame in the wizard, INT64_MIN before.
  std::array<int64_t, 2> *origin_us = nullptr;
  int64_t extra_us = 0;
  bool all_ready = false;
  bool released = false;  ///< the callback returns at once (set before the device stops)
};

void on_step_frame(gk_device *device, const gk_frame *frame, void *payload) {
  auto &w = *static_cast<StepWatch *>(payload);
  std::unique_lock lock(w.mutex);
  if (w.released) return;
  auto it = std::find_if(w.views.begin(), w.views.end(),
                         [&](const SideView &v) { return v.side == frame->side; });
  if (it == w.views.end()) return;
  SideView &v = *it;
  int64_t &origin = (*w.origin_us)[static_cast<size_t>(v.side)];
  if (origin == INT64_MIN) origin = frame->device_time_us;
  v.have_frame = true;
  v.device_time_us = frame->device_time_us;
  v.elapsed_us = frame->device_time_us - origin;
  for (const SideView &other : w.views) {
    if (&other == &v || !other.have_frame || v.elapsed_us - other.elapsed_us <= StepWatch::kLeadUs)
      continue;
    if (w.cv.wait_for(lock, std::chrono::milliseconds(1), [&] { return w.released; })) return;
  }
  v.missing_mask = 0;
  for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    if (frame->units[u].flags & GK_UNIT_FLAG_MISSING) v.missing_mask |= 1u << u;
  }
  if (v.frames++ % StepWatch::kStatusEvery != 0) return;
  gk_calibration_status st{};
  st.struct_size = sizeof st;
  if (gk_calibration_get_status(device, v.side, &st) != GK_OK) return;
  v.status = st;
  if (v.done_at_us < 0 && side_done(v)) v.done_at_us = v.device_time_us;
  // Done, and the margin collected on the glove's own clock (whatever the stream's pace).
  const int64_t collected_us = v.done_at_us < 0 ? 0 : v.device_time_us - v.done_at_us;
  v.extra_left_s =
      v.done_at_us < 0
          ? 0.0
          : static_cast<double>(std::max<int64_t>(0, w.extra_us - collected_us)) * 1e-6;
  v.ready = v.done_at_us >= 0 && collected_us >= w.extra_us;
  w.all_ready =
      std::all_of(w.views.begin(), w.views.end(), [](const SideView &x) { return x.ready; });
  if (!w.all_ready) return;
  w.cv.notify_all();
  w.cv.wait(lock, [&] { return w.released; });
}

/// Owns what a running step holds: the frame callback, the calibration run and the streaming
/// device. Whatever ends the step early (Ctrl-C, timeout, an error) cancels the run, so nothing
/// changes.
class StepRun {
 public:
  StepRun(gk_device *device, gk_calibration_kind kind, StepWatch &watch)
      : device_(device), watch_(watch) {
    check(gk_device_set_frame_callback(device_, on_step_frame, &watch_),
          "gk_device_set_frame_callback");
    callback_ = true;
    check(gk_calibration_start(device_, kind, 0), "gk_calibration_start");
    running_ = true;
    check(gk_device_start(device_), "gk_device_start");
  }
  ~StepRun() {
    stop_stream();
    if (running_) gk_calibration_cancel(device_);
  }
  StepRun(const StepRun &) = delete;
  StepRun &operator=(const StepRun &) = delete;

  /// Stops the stream, then gk_calibration_finish(); true when applied. The run sees the frames
  /// up to the moment every side was ready (solving the sensor fits takes a while, and the
  /// stream must not run on meanwhile). Either way the run ends here: a refused run (which the
  /// engine starts over) is cancelled, and the next attempt starts afresh once the user is
  /// ready again.
  bool finish(gk_calibration_report &report) {
    stop_stream();
    report = gk_calibration_report{};
    report.struct_size = sizeof report;
    const gk_result r = gk_calibration_finish(device_, &report);
    if (r == GK_OK) {
      running_ = false;
      return true;
    }
    if (r != GK_ERROR_CALIBRATION_FAILED) check(r, "gk_calibration_finish");
    cancel();
    return false;
  }

  void cancel() {
    stop_stream();
    if (!running_) return;
    running_ = false;
    check(gk_calibration_cancel(device_), "gk_calibration_cancel");
  }

 private:
  /// Releases a held callback first: gk_device_stop() joins the stream threads.
  void stop_stream() {
    {
      std::lock_guard lock(watch_.mutex);
      watch_.released = true;
    }
    watch_.cv.notify_all();
    gk_device_stop(device_);
    if (callback_) gk_device_set_frame_callback(device_, nullptr, nullptr);
    callback_ = false;
  }

  gk_device *device_;
  StepWatch &watch_;
  bool callback_ = false;
  bool running_ = false;
};

int units_done(const SideView &v) {
  int n = 0;
  for (const gk_calibration_unit_status &u : v.status.units) n += u.done != 0 ? 1 : 0;
  return n;
}

std::string bar(float fraction) {
  constexpr int kWidth = 30;
  const int filled = std::clamp(static_cast<int>(std::lround(fraction * kWidth)), 0, kWidth);
  return "[" + std::string(static_cast<size_t>(filled), '#') +
         std::string(static_cast<size_t>(kWidth - filled), '-') + "]";
}

const char *pose_hint(const gk_calibration_status &st) {
  return st.step == 0   ? "hold the N-pose (arms hanging, palms in)"
         : st.step == 1 ? "hold the forward pose (arms forward, palms down)"
                        : "both poses found";
}

/// The side's summary after its bar: units done, or what the side is waiting for.
std::string side_summary(const SideView &v) {
  const gk_calibration_status &st = v.status;
  // The engine's reason (gk_calibration_status::reason) says why the side waits: which unit
  // moves and how much, or how long the hold has lasted.
  const std::string why = st.done == 0 && st.reason[0] != '\0' ? std::string(st.reason) : "";
  if (st.kind == GK_CALIBRATION_POSE) {
    if (!why.empty()) return why;
    return fmt::format("{}, still {:.1f} s", pose_hint(st), st.still_s);
  }
  std::string out = fmt::format("{:2}/{} units done", units_done(v), GK_UNITS_PER_SIDE);
  if (st.kind == GK_CALIBRATION_GYRO_BIAS) out += fmt::format(", still {:.1f} s", st.still_s);
  if (v.extra_left_s > 0.0)
    out += fmt::format(", keep going {:.0f} s more", std::ceil(v.extra_left_s));
  if (!why.empty()) out += " - " + why;
  return out;
}

/// The live view on a terminal: a bar per side and, for the per-unit steps, every unit's
/// progress with a mark when done; the sensor step adds each unit's sphere coverage of the
/// accelerometer and magnetometer and its sample count (gk_calibration_get_unit_detail). The pose
/// holds are whole-side events: every unit of a side shows the same figure, so the pose step
/// shows the side's hint instead.
std::string live_block(const gk_device *device, const std::vector<SideView> &views,
                       double elapsed_s, double timeout_s) {
  std::string out;
  bool sensors = false;
  for (const SideView &v : views) {
    out += fmt::format("{:>5} {} {:3.0f} %  {}\n", side_name(v.side), bar(v.status.progress),
                       v.status.progress * 100.0f, side_summary(v));
    if (v.status.kind == GK_CALIBRATION_POSE) continue;
    sensors = sensors || v.status.kind == GK_CALIBRATION_SENSORS;
    const int columns = v.status.kind == GK_CALIBRATION_SENSORS ? 2 : 3;
    const int rows = (GK_UNITS_PER_SIDE + columns - 1) / columns;
    for (int row = 0; row < rows; ++row) {
      out += ' ';
      for (int col = 0; col < columns; ++col) {
        const int u = col * rows + row;
        if (u >= GK_UNITS_PER_SIDE) break;
        const auto segment = static_cast<gk_segment>(u);
        const gk_calibration_unit_status &us = v.status.units[u];
        const bool missing = (v.missing_mask & (1u << u)) != 0;
        std::string cell =
            missing ? " --- "
                    : fmt::format("{:3.0f}%{}", us.progress * 100.0f, us.done ? '*' : ' ');
        gk_calibration_unit_detail d{};
        d.struct_size = sizeof d;
        if (!missing && v.status.kind == GK_CALIBRATION_SENSORS &&
            gk_calibration_get_unit_detail(device, v.side, segment, &d) == GK_OK) {
          cell += fmt::format(" a{:3.0f}% m{:3.0f}% {:>6}", d.accel_coverage * 100.0f,
                              d.mag_coverage * 100.0f, d.samples);
        }
        out += fmt::format("{}{:<19} {}", col == 0 ? "" : "  ", gk_segment_name(segment), cell);
      }
      out += '\n';
    }
  }
  out += fmt::format(
      "{:.0f} s of at most {:.0f} s; * = unit done; {}Ctrl-C cancels\n", elapsed_s, timeout_s,
      sensors ? "a/m = sphere covered by accelerometer/magnetometer, then samples; " : "");
  return out;
}

std::string not_done_units(const std::vector<SideView> &views) {
  std::string out;
  for (const SideView &v : views) {
    if (side_done(v)) continue;
    std::string names;
    if (v.status.kind == GK_CALIBRATION_POSE) {
      names = fmt::format("every unit (step: {})", pose_hint(v.status));
    } else if (!v.have_frame) {
      names = "no frame arrived";
    } else {
      for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
        if (v.status.units[u].done || (v.missing_mask & (1u << u))) continue;
        names += fmt::format("{}{} ({:.0f} %)", names.empty() ? "" : ", ",
                             gk_segment_name(static_cast<gk_segment>(u)),
                             v.status.units[u].progress * 100.0f);
      }
    }
    out += fmt::format("\n  {} side: {}", side_name(v.side), names);
  }
  return out;
}

enum class Outcome { Done, TimedOut, Ended };

/// Shows the progress of the running step until every side is ready (done, and the step's
/// margin collected), the timeout passes or the stream ends; copies the final view into
/// @p views. Ctrl-C throws Interrupted.
Outcome watch(gk_device *device, StepWatch &w, std::vector<SideView> &views, double timeout_s,
              bool tty) {
  const int64_t start_ns = gk_now_ns();
  const auto timeout_ns = static_cast<int64_t>(timeout_s * 1e9);
  int64_t next_draw_ns = 0;
  int drawn_lines = 0;
  const auto draw = [&](double elapsed_s) {
    std::string block = live_block(device, views, elapsed_s, timeout_s);
    // Back to the first line of the previous block and clear below: the block refreshes in place.
    if (drawn_lines > 0) block = fmt::format("\x1b[{}F\x1b[J", drawn_lines) + block;
    drawn_lines = static_cast<int>(std::count(block.begin(), block.end(), '\n'));
    std::fputs(block.c_str(), stdout);
    std::fflush(stdout);
  };
  for (;;) {
    if (g_interrupted.load()) throw Interrupted{};
    bool all = false;
    {
      std::unique_lock lock(w.mutex);
      w.cv.wait_for(lock, std::chrono::milliseconds(tty ? 100 : 50), [&] { return w.all_ready; });
      all = w.all_ready;
      for (size_t i = 0; i < views.size(); ++i) {
        const int decile = views[i].printed_decile;
        views[i] = w.views[i];
        views[i].printed_decile = decile;
      }
    }
    bool ended = false;
    for (const SideView &v : views) {
      gk_frame f{};
      f.struct_size = sizeof f;
      // A poll for a frame newer than any: DISCONNECTED once the stream has ended.
      ended =
          ended || gk_device_wait_frame(device, v.side, UINT64_MAX, 0, &f) == GK_ERROR_DISCONNECTED;
    }
    const int64_t now_ns = gk_now_ns();
    const double elapsed_s = static_cast<double>(now_ns - start_ns) * 1e-9;
    if (quiet()) {
      // -q: no progress, only the outcome (the result tables and errors).
    } else if (tty) {
      if (now_ns >= next_draw_ns || all) {
        draw(elapsed_s);
        next_draw_ns = now_ns + 100'000'000;
      }
    } else {
      // One line per 10 % per side, none of the carriage-return animation a pipe cannot show.
      for (SideView &v : views) {
        const int decile =
            side_done(v) ? 10 : std::clamp(static_cast<int>(v.status.progress * 10.0f), 0, 9);
        if (decile <= v.printed_decile) continue;
        v.printed_decile = decile;
        fmt::print("  {:>5} {:3} %  {}\n", side_name(v.side), decile * 10, side_summary(v));
      }
      std::fflush(stdout);
    }
    if (all) return Outcome::Done;
    if (ended) return Outcome::Ended;
    if (now_ns - start_ns >= timeout_ns) return Outcome::TimedOut;
  }
}

/// The result table of one step: a block per side, a row per unit. The sensor step shows both
/// ellipsoid residuals, the sphere coverage after calibration and the gyro bias; the gyro-bias
/// step the bias and its standard error (gk_calibration_get_unit_detail); the pose step how far
/// the two holds disagree about each unit's mounting.
void print_report(gk_device *device, const gk_calibration_report &report,
                  const std::vector<SideView> &views) {
  for (const SideView &v : views) {
    const auto s = static_cast<size_t>(v.side);
    if (report.side_present[s] == 0) continue;
    int accepted = 0;
    for (const gk_calibration_unit_result &u : report.units[s]) accepted += u.accepted ? 1 : 0;
    fmt::print("{} glove: {} of {} units accepted\n", side_name(v.side), accepted,
               GK_UNITS_PER_SIDE);
    switch (report.kind) {
      case GK_CALIBRATION_SENSORS:
        fmt::print("  {:<20} {:<9} {:>9} {:>9} {:>9} {:>9} {:>11}  {}\n", "unit", "result",
                   "accel res", "mag res", "accel cov", "mag cov", "gyro bias", "why not");
        break;
      case GK_CALIBRATION_GYRO_BIAS:
        fmt::print("  {:<20} {:<9} {:>11} {:>14}  {}\n", "unit", "result", "gyro bias",
                   "bias std error", "why not");
        break;
      default:
        fmt::print("  {:<20} {:<9} {:>14}  {}\n", "unit", "result", "pose mismatch", "why not");
        break;
    }
    for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      const gk_calibration_unit_result &r = report.units[s][u];
      const auto segment = static_cast<gk_segment>(u);
      gk_calibration_unit_detail d{};
      d.struct_size = sizeof d;
      check(gk_calibration_get_unit_detail(device, v.side, segment, &d),
            "gk_calibration_get_unit_detail");
      const double bias_dps =
          std::sqrt(static_cast<double>(d.gyro_bias_rad_s[0]) * d.gyro_bias_rad_s[0] +
                    static_cast<double>(d.gyro_bias_rad_s[1]) * d.gyro_bias_rad_s[1] +
                    static_cast<double>(d.gyro_bias_rad_s[2]) * d.gyro_bias_rad_s[2]) *
          kRadToDeg;
      const char *result = r.accepted ? "accepted" : "REFUSED";
      switch (report.kind) {
        case GK_CALIBRATION_SENSORS:
          fmt::print(
              "  {:<20} {:<9} {:>5.2f} % g {:>7.2f} % {:>7.0f} % {:>7.0f} % {:>5.2f} deg/s  {}\n",
              gk_segment_name(segment), result, d.accel_residual * 100.0f, d.mag_residual * 100.0f,
              d.result_accel_coverage * 100.0f, d.result_mag_coverage * 100.0f, bias_dps, r.reason);
          break;
        case GK_CALIBRATION_GYRO_BIAS:
          fmt::print("  {:<20} {:<9} {:>5.2f} deg/s {:>8.4f} deg/s  {}\n", gk_segment_name(segment),
                     result, bias_dps, d.gyro_bias_std_rad_s * kRadToDeg, r.reason);
          break;
        default:
          fmt::print("  {:<20} {:<9} {:>10.2f} deg  {}\n", gk_segment_name(segment), result,
                     r.residual * kRadToDeg, r.reason);
          break;
      }
    }
  }
  if (report.kind == GK_CALIBRATION_POSE && report.ok) {
    fmt::print("facing {:.0f} deg clockwise from north\n", report.heading_rad * kRadToDeg);
  }
}

bool ask_repeat() {
  fmt::print("Repeat this step? [Y/n] ");
  std::fflush(stdout);
  const std::string answer = read_answer();
  return answer.empty() || answer[0] == 'y' || answer[0] == 'Y';
}

/// Runs one step until it is accepted. Throws ApiError on a timeout, an ended stream or when
/// the user (or --attempts) gives up; Interrupted on Ctrl-C.
void run_step(gk_device *device, const Step &step, int number, int count, const Options &o,
              bool tty, std::array<int64_t, 2> &origin_us) {
  fmt::print("\nStep {} of {}: {}\n{}\n", number, count, step.title, step.instructions);
  gk_side sides[2];
  const int n_sides = sides_of(device, sides);
  for (int attempt = 1;; ++attempt) {
    if (!o.yes) {
      fmt::print("Press Enter to start (Ctrl-C quits) ");
      std::fflush(stdout);
      read_answer();
    }
    if (attempt > 1) fmt::print("attempt {} of {}\n", attempt, o.attempts);
    std::vector<SideView> views(static_cast<size_t>(n_sides));
    for (int i = 0; i < n_sides; ++i) views[static_cast<size_t>(i)].side = sides[i];
    StepWatch w;
    w.views = views;
    w.origin_us = &origin_us;
    w.extra_us = static_cast<int64_t>(step.extra_s * 1e6);
    StepRun run(device, step.kind, w);
    const Outcome outcome = watch(device, w, views, o.timeout_s, tty);
    if (outcome != Outcome::Done) {
      run.cancel();
      throw ApiError(outcome == Outcome::TimedOut ? GK_ERROR_TIMEOUT : GK_ERROR_DISCONNECTED,
                     fmt::format("{}: {}; cancelled, nothing changed. Not done:{}", step.title,
                                 outcome == Outcome::TimedOut
                                     ? fmt::format("not done after {:g} s", o.timeout_s)
                                     : std::string("the device stopped streaming"),
                                 not_done_units(views)));
    }
    if (log_level() <= GK_LOG_LEVEL_INFO) {
      // Where each glove's stream was: on sim:// the wearer's script position (docs/cli.md).
      std::string at;
      for (const SideView &v : views) {
        at += fmt::format(" {} {:.2f} s (done at {:.2f} s)", side_name(v.side),
                          static_cast<double>(v.device_time_us) * 1e-6,
                          static_cast<double>(v.done_at_us) * 1e-6);
      }
      fmt::print(stderr, "{} finished at glove time:{}\n", step.title, at);
    }
    gk_calibration_report report{};
    const bool ok = run.finish(report);
    print_report(device, report, views);
    if (ok) {
      fmt::print("{}: accepted and applied\n", step.title);
      return;
    }
    fmt::print("{}: REFUSED\n{}\n", step.title, report.message);
    const bool again = attempt < o.attempts && (o.yes || ask_repeat());
    if (!again) {
      throw ApiError(GK_ERROR_CALIBRATION_FAILED,
                     fmt::format("{} refused after {} attempt{}: {}", step.title, attempt,
                                 attempt == 1 ? "" : "s", report.message));
    }
    fmt::print("Repeating the {}.\n{}\n", step.title, step.instructions);
  }
}

void print_saved(const gk_device *device) {
  gk_side sides[2];
  const int n = sides_of(device, sides);
  for (int i = 0; i < n; ++i) {
    gk_calibration_info info{};
    info.struct_size = sizeof info;
    check(gk_calibration_get_info(device, sides[i], &info), "gk_calibration_get_info");
    fmt::print("{} glove: saved to {} (active: {}, pose: {}, made {}{})\n", side_name(sides[i]),
               info.path, source_name(info.source),
               info.has_pose ? source_name(info.pose_source) : "none", info.created_utc,
               info.device_copy ? "; a copy is in the glove's flash" : "");
  }
}

void run_calibrate(const Options &o) {
  install_signal_handlers();
  Library library(log_level());
  DeviceHandle handle(o.uri);
  gk_device *device = handle.device;
  apply_body_options(device, o.body);
  const bool tty = isatty(STDOUT_FILENO) != 0;

  std::vector<const Step *> steps;
  for (const Step &s : kSteps) {
    if (std::find(o.steps.begin(), o.steps.end(), s.name) != o.steps.end()) steps.push_back(&s);
  }
  fmt::print("GloveKit calibration wizard: {}\n", o.uri);
  gk_side sides[2];
  const int n_sides = sides_of(device, sides);
  for (int i = 0; i < n_sides; ++i) {
    gk_glove_info g{};
    g.struct_size = sizeof g;
    check(gk_device_get_glove_info(device, sides[i], &g), "gk_device_get_glove_info");
    fmt::print("  {} glove {}, firmware {}.{}.{}, {} units, {:.0f} Hz\n", side_name(sides[i]),
               g.serial, GK_VERSION_MAJOR_OF(g.firmware_version),
               GK_VERSION_MINOR_OF(g.firmware_version), GK_VERSION_PATCH_OF(g.firmware_version),
               g.unit_count, g.rate_hz);
  }
  std::string names;
  for (const Step *s : steps) names += fmt::format("{}{}", names.empty() ? "" : ", ", s->title);
  fmt::print("Steps: {}. {}\n", names,
             o.no_save ? "Nothing is saved (--no-save)." : "The result is saved at the end.");
  if (!o.yes && o.uri.rfind("sim://", 0) == 0) {
    fmt::print(
        "Note: the simulated wearer follows a script in time (motion=wizard: sweep, still,\n"
        "N-pose, forward pose). In real time it moves on while a prompt waits: answer promptly\n"
        "or use --yes; with realtime=0 it waits.\n");
  }

  try {
    int number = 0;
    std::array<int64_t, 2> origin_us = {INT64_MIN, INT64_MIN};
    for (const Step *s : steps)
      run_step(device, *s, ++number, static_cast<int>(steps.size()), o, tty, origin_us);
  } catch (const Interrupted &) {
    fmt::print(
        stderr,
        "\ninterrupted: the running calibration was cancelled; nothing stored was changed\n");
    return;  // main() exits with kExitInterrupted
  }

  if (o.no_save) {
    fmt::print("\nCalibration applied for this session only (--no-save).\n");
    return;
  }
  check(gk_calibration_save(device, nullptr), "gk_calibration_save");
  fmt::print("\n");
  print_saved(device);
}

}  // namespace

void register_calibrate(CLI::App &app) {
  auto o = std::make_shared<Options>();
  auto *cmd = app.add_subcommand(
      "calibrate",
      "Guided calibration: sensors (turn through all orientations), gyro bias (keep still), pose "
      "(N-pose, forward pose); results per unit, then saved");
  cmd->add_option("uri", o->uri, "Device URI, e.g. sim://?motion=wizard")->required();
  cmd->add_flag("-y,--yes", o->yes, "No prompts: start every step at once, repeat refused ones");
  cmd->add_option("--steps", o->steps, "Steps to run, comma-separated, always in wizard order")
      ->delimiter(',')
      ->check(CLI::IsMember({"sensors", "gyro", "pose"}))
      ->default_str("sensors,gyro,pose");
  cmd->add_option("--timeout", o->timeout_s, "Longest time per step, s; then it is cancelled")
      ->default_val(180.0)
      ->check(CLI::Range(0.01, 86400.0));
  cmd->add_option("--attempts", o->attempts, "Attempts per step before giving up")
      ->default_val(3)
      ->check(CLI::Range(1, 100));
  cmd->add_flag("--no-save", o->no_save, "Apply for this session only; store nothing");
  add_body_options(cmd, o->body);
  cmd->callback([o] { run_calibrate(*o); });
}

}  // namespace gk::cli
