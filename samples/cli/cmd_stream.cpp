// SPDX-License-Identifier: Apache-2.0
// glovekit stream URI / glovekit replay FILE: a live table of every unit, then the statistics.
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cli/body_cli.hpp"
#include "cli/cli.hpp"
#include "cli/pose_cli.hpp"
#include "cli/recenter_key.hpp"
#include "util/files.hpp"
#ifdef GK_HAVE_VMC
#include "vmc/vmc_sender.hpp"
#endif

namespace gk::cli {
namespace {

constexpr double kRadToDeg = 57.29577951308232;

std::string flags_text(uint32_t f) {
  std::string s;
  if (f & GK_UNIT_FLAG_MISSING) s += "missing ";
  if (f & GK_UNIT_FLAG_ACCEL_SATURATED) s += "acc-sat ";
  if (f & GK_UNIT_FLAG_GYRO_SATURATED) s += "gyr-sat ";
  if (f & GK_UNIT_FLAG_MAG_SATURATED) s += "mag-sat ";
  if (f & GK_UNIT_FLAG_UNCALIBRATED) s += "uncal ";
  return s.empty() ? "ok" : s;
}

float norm3(const float v[3]) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

void draw_table(const gk_device *device, bool tty) {
  gk_side sides[2];
  const int n = sides_of(device, sides);
  std::string out;
  if (tty) out += "\x1b[H\x1b[J";  // home, clear: a table that refreshes in place
  for (int i = 0; i < n; ++i) {
    gk_frame f{};
    f.struct_size = sizeof f;
    gk_stats s{};
    s.struct_size = sizeof s;
    gk_device_get_stats(device, sides[i], &s);
    const bool have = gk_device_get_latest_frame(device, sides[i], &f) == GK_OK;
    out += fmt::format(
        "{} glove: frame {} seq {} t={:.3f} s  {:.1f} Hz  {} bytes  {} CRC errors  {} gaps\n",
        side_name(sides[i]), have ? f.index : 0, have ? f.sequence : 0,
        have ? static_cast<double>(f.device_time_us) * 1e-6 : 0.0, s.rate_hz, s.bytes, s.crc_errors,
        s.gaps);
    if (!tty) continue;
    out += fmt::format("  {:<20} {:>9} {:>9} {:>9}  {}\n", "unit", "|a| m/s2", "|w| dps", "|m| uT",
                       "status");
    for (int u = 0; u < GK_UNITS_PER_SIDE && have; ++u) {
      const gk_unit_sample &x = f.units[u];
      out += fmt::format("  {:<20} {:>9.2f} {:>9.1f} {:>9.1f}  {}\n",
                         gk_segment_name(static_cast<gk_segment>(u)), norm3(x.accel_m_s2),
                         norm3(x.gyro_rad_s) * kRadToDeg, norm3(x.mag_uT), flags_text(x.flags));
    }
  }
  if (tty) out += "Ctrl-C to stop\n";
  std::fputs(out.c_str(), stdout);
  std::fflush(stdout);
}

/// The pose view of `stream --pose`: the calibration prompt until it is applied, then the poses.
void draw_poses(const gk_device *device, bool tty, gk_angle_convention convention) {
  std::string out;
  if (tty) out += "\x1b[H\x1b[J";
  gk_calibration_report report{};
  const bool have_report = last_calibration_report(device, report);
  if (!have_report || report.ok == 0) {
    out += "Pose calibration: " + pose_calibration_prompt(device) + "\n";
    if (have_report) out += fmt::format("last attempt refused:\n{}\n", report.message);
  } else {
    gk_side sides[2];
    const int n = sides_of(device, sides);
    for (int i = 0; i < n; ++i) {
      gk_hand_pose pose{};
      pose.struct_size = sizeof pose;
      if (gk_device_get_latest_pose(device, sides[i], &pose) == GK_OK) {
        out += pose_table(pose, convention);
      }
    }
  }
  if (tty) out += "Ctrl-C to stop\n";
  std::fputs(out.c_str(), stdout);
  std::fflush(stdout);
}

struct StreamOptions {
  std::string uri;
  bool pose = false;
  uint64_t frames = 0;  // 0: until interrupted or the stream ends
  std::string stats_json;
  bool quiet_table = false;
  gk_angle_convention convention = GK_ANGLE_CONVENTION_FORWARD;  // --convention
  LimitOptions limits;                                           // --limits, --limit (with --pose)
  BodyOptions body;              // --body, --hand-length, ... (body_cli.hpp)
  std::vector<std::string> vmc;  // --vmc HOST:PORT, repeatable (docs/vmc.md)
};

#ifdef GK_HAVE_VMC
/// `--vmc`: the sender, and the device's pose callback into it. The callback goes first, also
/// when an error leaves run_stream() with the device still streaming: gk_device_set_pose_callback()
/// returns after a running callback, so none runs on a destroyed sender.
struct VmcOutput {
  gk_device *device = nullptr;
  std::unique_ptr<vmc::Sender> sender;
  VmcOutput() = default;
  VmcOutput(const VmcOutput &) = delete;
  VmcOutput &operator=(const VmcOutput &) = delete;
  ~VmcOutput() {
    if (sender) gk_device_set_pose_callback(device, nullptr, nullptr);
  }
};

/// Every pose to each target as VMC bones; a bad target is refused before the stream starts.
std::unique_ptr<VmcOutput> make_vmc_output(gk_device *device, const StreamOptions &o) {
  if (o.vmc.empty()) return nullptr;
  std::string error;
  auto out = std::make_unique<VmcOutput>();
  out->sender = vmc::Sender::create(o.vmc, &error);
  if (!out->sender) throw ApiError(GK_ERROR_INVALID_ARGUMENT, error);
  out->device = device;
  check(gk_device_set_pose_callback(device, vmc::pose_callback, out->sender.get()),
        "gk_device_set_pose_callback");
  for (const vmc::TargetStats &t : out->sender->stats()) {
    fmt::print(stderr, "VMC: sending the poses to {}\n", t.target);
  }
  return out;
}

void print_vmc_stats(const VmcOutput *out) {
  if (out == nullptr) return;
  const vmc::Sender *sender = out->sender.get();
  for (const vmc::TargetStats &t : sender->stats()) {
    fmt::print("VMC {}: {} poses, {} bundles, {} messages, {} send failures{}\n", t.target,
               sender->poses(), t.bundles_sent, t.messages_sent, t.send_failures,
               t.last_error.empty() ? "" : " (last: " + t.last_error + ")");
  }
}
#else
/// Built without liblo: `--vmc` is refused with the reason.
struct NoVmc {};
std::unique_ptr<NoVmc> make_vmc_output(gk_device * /*device*/, const StreamOptions &o) {
  if (!o.vmc.empty()) {
    throw ApiError(GK_ERROR_INVALID_ARGUMENT,
                   "--vmc: this glovekit was built without liblo (liblo-dev), no VMC output");
  }
  return nullptr;
}
void print_vmc_stats(const NoVmc * /*sender*/) {}
#endif

void run_stream(const StreamOptions &o) {
  install_signal_handlers();
  Library library(log_level());
  DeviceHandle handle(o.uri);
  gk_device *device = handle.device;
  check(gk_device_set_angle_convention(device, o.convention), "gk_device_set_angle_convention");
  apply_limit_options(device, o.limits);
  apply_body_options(device, o.body);
  const auto vmc_output = make_vmc_output(device, o);
  if (o.pose || !o.vmc.empty()) {
    // Before the start: the calibration sees the stream from its first frame.
    check(gk_calibration_start(device, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH),
          "gk_calibration_start");
  }
  check(gk_device_start(device), "gk_device_start");
  print_calibration_sources(device, stderr);
  std::unique_ptr<RecenterKey> keys;  // --pose: the `r` key re-centres
  if (o.pose) keys = std::make_unique<RecenterKey>(device);
  gk_side sides[2];
  const int n = sides_of(device, sides);
  const bool tty = !o.quiet_table && isatty(STDOUT_FILENO) != 0;
  uint64_t last_index = 0;
  int64_t next_draw = 0;
  const int64_t draw_period = tty ? 100'000'000 : 1'000'000'000;
  bool ended = false;
  gk_link_state shown_state = GK_LINK_STATE_STREAMING;
  // With --frames N the command ends: a glove that brings no frame for this long (silent: the
  // engine's data timeout reports it DISCONNECTED after 2 s and reopens it; away; another glove
  // on its port) ends it with exit status 1 and the final statistics, where waiting would hang a
  // script for ever. Five data timeouts: a glove that a reopen brings back is back by then.
  // Without --frames it waits until Ctrl-C, as the user watching it decides.
  constexpr int64_t kGiveUpNs = 10'000'000'000;
  int64_t last_frame_ns = gk_now_ns();
  while (!g_interrupted.load() && !ended) {
    gk_frame f{};
    f.struct_size = sizeof f;
    // Pace on the first side; the table shows every side.
    const gk_result r = gk_device_wait_frame(device, sides[0], last_index, 50'000'000, &f);
    if (r == GK_OK) {
      last_index = f.index;
      last_frame_ns = gk_now_ns();
    } else if (r == GK_ERROR_DISCONNECTED) {
      // The end of a recording ends the command; a lost link is waited for: the engine reopens
      // the port and streams on when the glove is back (docs/transports.md).
      gk_link_state state = GK_LINK_STATE_ENDED;
      check(gk_device_get_link_state(device, sides[0], &state), "gk_device_get_link_state");
      if (state == GK_LINK_STATE_ENDED) {
        ended = true;
      } else {
        if (state != shown_state) {
          fmt::print(stderr, "{} glove: link {}, waiting for it to come back (Ctrl-C ends)\n",
                     side_name(sides[0]), gk_link_state_string(state));
          shown_state = state;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    } else if (r != GK_ERROR_TIMEOUT) {
      check(r, "gk_device_wait_frame");
    }
    if (r == GK_OK && shown_state != GK_LINK_STATE_STREAMING) {
      fmt::print(stderr, "{} glove: streaming again\n", side_name(sides[0]));
      shown_state = GK_LINK_STATE_STREAMING;
    }
    if (keys) keys->poll();
    const int64_t now = gk_now_ns();
    const bool recentred = keys && keys->take_finished();
    if (!o.quiet_table && (now >= next_draw || ended || recentred)) {
      if (o.pose) {
        draw_poses(device, tty, o.convention);
        if (keys) fmt::print("{}\n", keys->status_line());
        std::fflush(stdout);
      } else {
        draw_table(device, tty);
      }
      next_draw = now + draw_period;
    }
    if (o.frames > 0 && last_index >= o.frames) break;
    if (o.frames > 0 && gk_now_ns() - last_frame_ns > kGiveUpNs) {
      gk_link_state state = GK_LINK_STATE_STREAMING;
      check(gk_device_get_link_state(device, sides[0], &state), "gk_device_get_link_state");
      fmt::print(stderr, "{} glove: no frame for {} s (link {}); stopping after {} of {} frames\n",
                 side_name(sides[0]), kGiveUpNs / 1'000'000'000, gk_link_state_string(state),
                 last_index, o.frames);
      g_exit_code = kExitFailure;
      break;
    }
  }
  (void)n;
  check(gk_device_stop(device), "gk_device_stop");
  keys.reset();  // a running re-centre ends with the stop; the terminal is restored
  if (g_interrupted.load()) fmt::print(stderr, "\ninterrupted\n");
  fmt::print("final statistics:\n");
  print_stats(device, stdout);
  print_vmc_stats(vmc_output.get());
  if (!o.stats_json.empty()) {
    if (auto e = files::write_file(o.stats_json, stats_json(device), files::FileMode::Shared)) {
      throw std::runtime_error("cannot write " + e->message);
    }
  }
}

}  // namespace

void register_stream(CLI::App &app) {
  auto o = std::make_shared<StreamOptions>();
  auto *cmd =
      app.add_subcommand("stream", "Stream a device: a live table of units, then statistics");
  cmd->add_option("uri", o->uri,
                  "Device URI, e.g. sim://?motion=fist&rate=200; default auto:// (the local "
                  "service if one runs, else sim://)")
      ->default_val("auto://");
  cmd->add_option("--frames", o->frames, "Stop after N frames (default: until Ctrl-C)");
  cmd->add_option("--stats-json", o->stats_json, "Write the final statistics as JSON to PATH");
  cmd->add_flag("--no-table", o->quiet_table, "Print only the final statistics");
  cmd->add_flag("--pose", o->pose,
                "Show hand poses: pose calibration first (N-pose, then forward pose, about 2 s "
                "each), then joints and angles; the r key re-centres (face forward, arms "
                "hanging, 1 s)");
  add_convention_option(cmd, o->convention);
  add_limit_options(cmd, o->limits);
  add_body_options(cmd, o->body);
  cmd->add_option("--vmc", o->vmc,
                  "Send the poses as VMC bones (OSC over UDP) to HOST:PORT, e.g. "
                  "127.0.0.1:39539; repeatable; starts the pose calibration like --pose "
                  "(docs/vmc.md)")
      ->type_name("HOST:PORT");
  cmd->callback([o] { run_stream(*o); });
}

void register_replay(CLI::App &app) {
  auto o = std::make_shared<StreamOptions>();
  auto fast = std::make_shared<bool>(false);
  auto path = std::make_shared<std::string>();
  auto *cmd = app.add_subcommand("replay", "Replay a .gkrec recording through the engine");
  cmd->add_option("path", *path, "Recording file")->required();
  cmd->add_flag("--fast", *fast, "As fast as possible instead of real time");
  cmd->add_option("--frames", o->frames, "Stop after N frames");
  cmd->add_option("--stats-json", o->stats_json, "Write the final statistics as JSON to PATH");
  cmd->add_flag("--no-table", o->quiet_table, "Print only the final statistics");
  cmd->callback([o, fast, path] {
    o->uri = "replay://" + *path + (*fast ? "?realtime=0" : "");
    run_stream(*o);
  });
}

}  // namespace gk::cli
