// SPDX-License-Identifier: Apache-2.0
// glovekit stream URI / glovekit replay FILE: a live table of every unit, then the statistics.
#include <fmt/format.h>
#include <unistd.h>
#if defined(_WIN32)
#ifndef NOMINMAX
#define NOMINMAX  // std::min/std::max, not the macros
#endif
#include <windows.h>
#else
#include <sys/ioctl.h>
#endif

#include <algorithm>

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

std::string flags_text(uint32_t f) {
  std::string s;
  if (f & GK_UNIT_FLAG_MISSING) s += "missing ";
  if (f & GK_UNIT_FLAG_ACCEL_SATURATED) s += "acc-sat ";
  if (f & GK_UNIT_FLAG_GYRO_SATURATED) s += "gyr-sat ";
  if (f & GK_UNIT_FLAG_MAG_SATURATED) s += "mag-sat ";
  if (f & GK_UNIT_FLAG_UNCALIBRATED) s += "uncal ";
  return s.empty() ? "ok" : s;
}

/// The unit flags in one letter each, for the compact table (its last line is the key).
std::string flags_letters(uint32_t f) {
  std::string s;
  if (f & GK_UNIT_FLAG_MISSING) s += 'M';
  if (f & GK_UNIT_FLAG_ACCEL_SATURATED) s += 'A';
  if (f & GK_UNIT_FLAG_GYRO_SATURATED) s += 'G';
  if (f & GK_UNIT_FLAG_MAG_SATURATED) s += 'B';
  if (f & GK_UNIT_FLAG_UNCALIBRATED) s += 'U';
  return s.empty() ? "ok" : s;
}

float norm3(const float v[3]) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

/// The terminal's size in characters; 80x24 when it does not say (a pty nobody sized).
struct TerminalSize {
  int columns = 80;
  int rows = 24;
};

TerminalSize terminal_size() {
  TerminalSize size;
#if defined(_WIN32)
  CONSOLE_SCREEN_BUFFER_INFO info{};
  if (GetConsoleScreenBufferInfo(GetStdHandle(STD_OUTPUT_HANDLE), &info) != 0) {
    size.columns = info.srWindow.Right - info.srWindow.Left + 1;
    size.rows = info.srWindow.Bottom - info.srWindow.Top + 1;
  }
#else
  struct winsize ws {};
  if (ioctl(STDOUT_FILENO, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0 && ws.ws_row > 0) {
    size.columns = ws.ws_col;
    size.rows = ws.ws_row;
  }
#endif
  return size;
}

/// Lines of the table drawn per frame: a unit row per side and unit below a header line per side.
constexpr int kWideTableLines = 2 * (2 + GK_UNITS_PER_SIDE) + 1;  // 41

struct SideFrame {
  gk_side side = GK_SIDE_LEFT;
  gk_frame frame{};
  gk_stats stats{};
  bool have = false;
};

std::string status_line(const SideFrame &v) {
  return fmt::format(
      "{} glove: frame {} seq {} t={:.3f} s  {:.1f} Hz  {} bytes  {} CRC errors  {} gaps",
      side_name(v.side), v.have ? v.frame.index : 0, v.have ? v.frame.sequence : 0,
      v.have ? static_cast<double>(v.frame.device_time_us) * 1e-6 : 0.0, v.stats.rate_hz,
      v.stats.bytes, v.stats.crc_errors, v.stats.gaps);
}

/// The status of one glove in at most 73 columns (the compact table's width).
std::string compact_status_line(const SideFrame &v) {
  return fmt::format("{:>5}: frame {} t={:.3f} s {:.1f} Hz {} bytes {} CRC errors {} gaps",
                     side_name(v.side), v.have ? v.frame.index : 0,
                     v.have ? static_cast<double>(v.frame.device_time_us) * 1e-6 : 0.0,
                     v.stats.rate_hz, v.stats.bytes, v.stats.crc_errors, v.stats.gaps);
}

/// Cuts @p line to @p columns characters (the table is ASCII): a narrow terminal wraps no line,
/// so the table keeps its height and redraws in place.
void add_line(std::string &out, std::string line, int columns) {
  if (static_cast<int>(line.size()) > columns) line.resize(static_cast<std::size_t>(columns));
  out += line;
  out += '\n';
}

/// The live table. On a terminal it redraws in place, so it must never be taller than the
/// terminal (a taller one scrolls and every refresh adds a screen): 41 lines (a block per glove,
/// the status in words) where the terminal has the room, else both gloves side by side in 22
/// lines and 74 columns (80x24), cut to the terminal's height and width below that. Read
/// again at every refresh, so the table grows and shrinks with the window.
void draw_table(const gk_device *device, bool tty) {
  gk_side sides[2];
  const int n = sides_of(device, sides);
  std::vector<SideFrame> views(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    SideFrame &v = views[static_cast<std::size_t>(i)];
    v.side = sides[i];
    v.frame.struct_size = sizeof v.frame;
    v.stats.struct_size = sizeof v.stats;
    gk_device_get_stats(device, sides[i], &v.stats);
    v.have = gk_device_get_latest_frame(device, sides[i], &v.frame) == GK_OK;
  }
  std::string out;
  if (!tty) {
    for (const SideFrame &v : views) out += status_line(v) + "\n";
    std::fputs(out.c_str(), stdout);
    std::fflush(stdout);
    return;
  }
  const TerminalSize term = terminal_size();
  out += "\x1b[H\x1b[J";  // home, clear: a table that refreshes in place
  // At most rows - 1 lines, each ending in a newline: the cursor stays on the screen's last
  // line and nothing scrolls.
  const int max_lines = std::max(1, term.rows - 1);
  int lines = 0;
  const auto line = [&](std::string text) {
    if (lines >= max_lines) return;
    add_line(out, std::move(text), term.columns);
    ++lines;
  };
  if (term.rows > kWideTableLines && term.columns >= 80) {
    for (const SideFrame &v : views) {
      line(status_line(v));
      line(fmt::format("  {:<20} {:>9} {:>9} {:>9}  {}", "unit", "|a| m/s2", "|w| dps", "|m| uT",
                       "status"));
      for (int u = 0; u < GK_UNITS_PER_SIDE && v.have; ++u) {
        const gk_unit_sample &x = v.frame.units[u];
        line(fmt::format("  {:<20} {:>9.2f} {:>9.1f} {:>9.1f}  {}",
                         gk_segment_name(static_cast<gk_segment>(u)), norm3(x.accel_m_s2),
                         norm3(x.gyro_rad_s) * kRadToDeg, norm3(x.mag_uT), flags_text(x.flags)));
      }
    }
    line("Ctrl-C to stop");
  } else {
    for (const SideFrame &v : views) line(compact_status_line(v));
    std::string group = fmt::format("{:<19}", "");
    std::string header = fmt::format("{:<19}", "unit");
    for (const SideFrame &v : views) {
      group += fmt::format(" |{:^25}", fmt::format("{} (m/s2, deg/s, uT)", side_name(v.side)));
      header += fmt::format(" |{:>7}{:>6}{:>7} {:<4}", "|a|", "|w|", "|m|", "st");
    }
    line(group);
    line(header);
    for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      // The last line is always the key: on a terminal shorter than 24 lines the units that do
      // not fit are counted instead of scrolling the screen.
      if (lines >= max_lines - 2 && u < GK_UNITS_PER_SIDE - 1) {
        line(fmt::format("... {} more units: a taller terminal shows them", GK_UNITS_PER_SIDE - u));
        break;
      }
      std::string row = fmt::format("{:<19}", gk_segment_name(static_cast<gk_segment>(u)));
      for (const SideFrame &v : views) {
        if (!v.have) {
          row += fmt::format(" |{:>7}{:>6}{:>7} {:<4}", "-", "-", "-", "");
          continue;
        }
        const gk_unit_sample &x = v.frame.units[u];
        row +=
            fmt::format(" |{:>7.2f}{:>6.0f}{:>7.1f} {:<4}", norm3(x.accel_m_s2),
                        norm3(x.gyro_rad_s) * kRadToDeg, norm3(x.mag_uT), flags_letters(x.flags));
      }
      line(row);
    }
    line("st: M missing, A/G/B acc/gyr/mag saturated, U uncalibrated. Ctrl-C stops");
  }
  std::fputs(out.c_str(), stdout);
  std::fflush(stdout);
}

/// Both gloves' poses side by side in at most 72 columns and 19 lines, for a terminal too small
/// for the full view (34 lines, 140 columns): the shown joints' positions, the finger angles as
/// a table (a row per finger, flexion, abduction and the two distal joints per side) and the
/// arm's seven angles with their names.
std::vector<std::string> compact_pose_view(const gk_hand_pose *const poses[2],
                                           gk_angle_convention convention) {
  static constexpr gk_joint kShown[] = {GK_JOINT_SHOULDER,  GK_JOINT_ELBOW,     GK_JOINT_WRIST,
                                        GK_JOINT_THUMB_TIP, GK_JOINT_INDEX_TIP, GK_JOINT_MIDDLE_TIP,
                                        GK_JOINT_RING_TIP,  GK_JOINT_LITTLE_TIP};
  // gk_dof order: the arm's 7 angles, then 4 per finger, thumb first.
  constexpr uint32_t kArmDofs = 7;
  const auto deg = [&](int side, uint32_t d) {
    return poses[side] != nullptr
               ? fmt::format("{:>+5.0f}", poses[side]->joint_angles_rad[d] * kRadToDeg)
               : std::string("    -");
  };
  const auto frame = [&](int side) {
    const gk_hand_pose *p = poses[side];
    if (p == nullptr) return std::string("no pose");
    return fmt::format("frame {}{}{}", p->index,
                       p->flags & GK_POSE_FLAG_ALL_VALID ? "" : " (some units held)",
                       p->flags & GK_POSE_FLAG_MAG_DISTURBED ? " (field disturbed)" : "");
  };
  std::vector<std::string> lines;
  lines.push_back(fmt::format("  poses: left {}, right {}", frame(0), frame(1)));
  lines.push_back(fmt::format("  {:<11} {:>21}   {:>21}", "joint, m", "left x      y      z",
                              "right x      y      z"));
  for (gk_joint j : kShown) {
    std::string row = fmt::format("  {:<11}", gk_joint_name(j));
    for (int side = 0; side < 2; ++side) {
      row += side == 0 ? " " : "   ";
      if (poses[side] == nullptr) {
        row += fmt::format("{:>21}", "-");
        continue;
      }
      const gk_joint_pose &p = poses[side]->joints[j];
      row += fmt::format("{:>+7.3f}{:>+7.3f}{:>+7.3f}", p.position_m[0], p.position_m[1],
                         p.position_m[2]);
    }
    lines.push_back(row);
  }
  // The finger table's header in the cells' own layout, so that the columns line up.
  std::string header = fmt::format("  {:<11}", "finger, deg");
  for (int side = 0; side < 2; ++side) {
    header += side == 0 ? "   " : "     ";
    for (const char *what : {"flex", "abd", "pip", "dip"}) header += fmt::format("{:>5}", what);
  }
  lines.push_back(header);
  for (uint32_t finger = 0; finger < 5; ++finger) {
    const uint32_t first = kArmDofs + 4 * finger;
    const std::string name(gk_dof_name_in(convention, first));
    std::string row = fmt::format("  {:<11}", name.substr(0, name.find('_')));
    for (int side = 0; side < 2; ++side) {
      row += side == 0 ? " " : "   ";
      row += "  ";  // the 21 columns of the positions above: 1 + 4 angles of 5
      for (uint32_t k = 0; k < 4; ++k) row += deg(side, first + k);
    }
    lines.push_back(row);
  }
  lines.push_back("  (thumb: cmc flexion, cmc abduction, mcp, ip)   arm, deg: left, right");
  for (uint32_t d = 0; d < kArmDofs; d += 2) {
    std::string row;
    for (uint32_t k = d; k < std::min(d + 2, kArmDofs); ++k) {
      row += fmt::format("  {:<26}{}{}", gk_dof_name_in(convention, k), deg(0, k), deg(1, k));
    }
    lines.push_back(row);
  }
  return lines;
}

/// The pose view of `stream --pose`: the calibration prompt until it is applied, then the poses.
/// On a terminal never taller or wider than it, as the unit table: the full view (a block per
/// glove) where it fits, else compact_pose_view(), cut to the terminal's size.
void draw_poses(const gk_device *device, bool tty, gk_angle_convention convention) {
  std::string out;
  gk_calibration_report report{};
  const bool have_report = last_calibration_report(device, report);
  std::string text;
  std::vector<std::string> compact;
  if (!have_report || report.ok == 0) {
    text = "Pose calibration: " + pose_calibration_prompt(device) + "\n";
    if (have_report) text += fmt::format("last attempt refused:\n{}\n", report.message);
  } else {
    gk_side sides[2];
    const int n = sides_of(device, sides);
    gk_hand_pose poses[2]{};
    const gk_hand_pose *shown[2] = {nullptr, nullptr};
    for (int i = 0; i < n; ++i) {
      gk_hand_pose &pose = poses[sides[i]];
      pose.struct_size = sizeof pose;
      if (gk_device_get_latest_pose(device, sides[i], &pose) == GK_OK) {
        text += pose_table(pose, convention);
        shown[sides[i]] = &pose;
      }
    }
    if (tty) compact = compact_pose_view(shown, convention);
  }
  if (!tty) {
    std::fputs(text.c_str(), stdout);
    std::fflush(stdout);
    return;
  }
  const TerminalSize term = terminal_size();
  std::vector<std::string> lines;
  std::size_t widest = 0;
  for (std::size_t start = 0; start < text.size();) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    lines.push_back(text.substr(start, end - start));
    widest = std::max(widest, end - start);
    start = end + 1;
  }
  // Below the view: "Ctrl-C to stop" and the re-centre key's line (two if it wraps).
  const int room = std::max(1, term.rows - 3);
  if (!compact.empty() &&
      (static_cast<int>(lines.size()) > room || static_cast<int>(widest) > term.columns)) {
    lines = std::move(compact);
  } else if (static_cast<int>(widest) > term.columns) {
    // The calibration prompt: wrapped, not cut, so that the second glove's part stays.
    std::vector<std::string> wrapped;
    const auto width = static_cast<std::size_t>(std::max(1, term.columns));
    for (const std::string &l : lines) {
      for (std::size_t at = 0; at == 0 || at < l.size(); at += width) {
        wrapped.push_back(l.substr(at, width));
      }
    }
    lines = std::move(wrapped);
  }
  out += "\x1b[H\x1b[J";
  for (int i = 0; i < static_cast<int>(lines.size()) && i < room; ++i) {
    add_line(out, lines[static_cast<std::size_t>(i)], term.columns);
  }
  out += "Ctrl-C to stop\n";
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
  if (!quiet()) print_calibration_sources(device, stderr);  // -q: errors only
  std::unique_ptr<RecenterKey> keys;                        // --pose: the `r` key re-centres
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
    // The last frame asked for is drawn too: the table left on the screen is the end state
    // (a realtime=0 stream may reach --frames before the first refresh period is over).
    const bool done = o.frames > 0 && last_index >= o.frames;
    if (!o.quiet_table && (now >= next_draw || ended || recentred || done)) {
      if (o.pose) {
        draw_poses(device, tty, o.convention);
        if (keys) fmt::print("{}\n", keys->status_line());
        std::fflush(stdout);
      } else {
        draw_table(device, tty);
      }
      next_draw = now + draw_period;
    }
    if (done) break;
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
  cmd->add_option("--frames", o->frames, "Stop after N frames (default: until Ctrl-C)")
      ->check(whole_number(1));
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
  cmd->add_option("--frames", o->frames, "Stop after N frames")->check(whole_number(1));
  cmd->add_option("--stats-json", o->stats_json, "Write the final statistics as JSON to PATH");
  cmd->add_flag("--no-table", o->quiet_table, "Print only the final statistics");
  cmd->callback([o, fast, path] {
    o->uri = "replay://" + *path + (*fast ? "?realtime=0" : "");
    run_stream(*o);
  });
}

}  // namespace gk::cli
