// SPDX-License-Identifier: Apache-2.0
// glovekit export: poses to BVH or glTF 2.0 binary (--format gltf: a .glb with both arms and
// hands as one skinned skeleton and the animation, for Blender, Unity, Unreal, Godot, three.js),
// pose CSV (one side, another rate) or joint angles (--format angles: the angles CSV, one row per
// frame; from the solver for a recording or raw IMU CSV, projected from the orientations for a
// pose CSV), formats of docs/formats.md.
//
// Data flow: an input becomes a PoseSequence (per side, poses in time order; read from a pose CSV
// or solved by the engine from a .gkrec recording or a raw IMU CSV), then the sides are picked,
// put on one time grid when needed, and given to the writer. The output goes to a temporary file
// renamed over PATH at the end (util/files.hpp), so a failed export leaves no partial file.
//
// Bounds (docs/cli.md "export"): a pose CSV input is read up to pose_csv::kMaxFileBytes, --rate is
// 0.1..kMaxRateHz, and a resampled export makes at most kMaxResampledFrames frames per side. A
// resampled CSV is computed frame by frame as it is written; a resampled BVH is held in memory (the
// BVH writer fits its skeleton over all frames before the first line): 1.2 GB at the bound. A glTF
// is held as well, with its binary buffer (the GLB header gives the length first): about 9 KB
// per frame of both sides, 1.9 GB at the bound (measured: 593 MB for 60000 frames).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cli/cli.hpp"
#include "cli/pose_cli.hpp"
#include "common/angles_csv.hpp"
#include "common/bvh.hpp"
#include "common/gltf.hpp"
#include "common/pose_csv.hpp"
#include "common/raw_imu_csv.hpp"
#include "util/files.hpp"

namespace gk::cli {
namespace {

using pose_csv::SidePose;

/// The highest --rate, Hz: ten times the glove's fastest frame rate, more than any animation
/// tool plays.
constexpr double kMaxRateHz = 1000.0;
/// The most frames per side a resampled export makes: 33 minutes at 100 Hz. A BVH holds them (about
/// 3 KB per frame of both sides with its angles); a CSV of both sides is 5.6 KB per frame on disk.
constexpr std::size_t kMaxResampledFrames = 200000;
/// Positions farther than this from the body origin are no pose (a body is about 2 m tall).
constexpr double kMaxPositionM = 100.0;

struct ExportOptions {
  std::string input, format, out;
  std::string side = "both";
  double rate_hz = 0;  // 0: the input's rate
  std::string units = "m";
  bool units_given = false;
  bool rate_given = false;
  bool convention_given = false;  // --convention (--format angles; in solve.angle_convention)
  SolveOptions solve;             // --calibration, --recalibrate (.gkrec input)
};

/// The poses of an input, per side in time order: what both writers are fed from.
struct PoseSequence {
  std::string source;
  std::array<std::vector<SidePose>, 2> sides;
  std::vector<gk_side> order;  ///< the side of each pose, in arrival (file) order

  /// Appends one solved or read pose; time must increase per side, positions must be finite and
  /// within kMaxPositionM of the body origin.
  void add(const SidePose &pose) {
    for (std::size_t j = 0; j < pose.joints.size(); ++j) {
      const auto &joint = pose.joints[j];
      if (!joint.present) continue;
      for (double x : joint.p_body_m) {
        if (!(std::fabs(x) <= kMaxPositionM)) {
          bad_input("export",
                    fmt::format("{}: {} {} at t_s={:.6f}: position not within {:g} m of the body "
                                "origin (not finite or not a pose)",
                                source, csv::side_name(pose.side),
                                gk_joint_name(static_cast<gk_joint>(j)), pose.t_s, kMaxPositionM));
        }
      }
    }
    auto &v = sides[static_cast<std::size_t>(pose.side)];
    if (!v.empty() && !(pose.t_s > v.back().t_s)) {
      bad_input("export", fmt::format("{}: {} poses out of time order at t_s={:.6f}", source,
                                      csv::side_name(pose.side), pose.t_s));
    }
    v.push_back(pose);
    order.push_back(pose.side);
  }
};

/// The whole pose or raw IMU CSV through the one reader: a FIFO, device or directory is refused
/// without blocking, nothing above pose_csv::kMaxFileBytes is read.
std::string read_text(const std::string &path) {
  require_input_file("export", path);  // missing: exit 1, not a regular file: 2 (docs/cli.md)
  files::ReadResult r = files::read_file(path, pose_csv::kMaxFileBytes, "export input");
  if (r.error) bad_input("export", r.error->message);
  return std::move(*r.contents);
}

/// Poses solved by the engine from a .gkrec recording or a raw IMU CSV, exactly as glovekit solve
/// does (pose calibration from the sequence at the start of the input).
PoseSequence solve_to_sequence(const std::string &path, SolveOptions &options) {
  PoseSequence seq;
  seq.source = path;
  Library library(log_level());
  try {
    solve_input(
        path,
        [&](const gk_hand_pose &pose, double t_s) {
          seq.add(pose_csv::from_joint_poses(t_s, pose.side, pose.joints));
        },
        &options);
  } catch (const ApiError &e) {
    throw ApiError(e.code, std::string("export: ") + e.what());
  }
  if (seq.order.empty())
    bad_input("export", path + ": the input has no frame after the calibration");
  return seq;
}

/// Reads INPUT: a pose CSV, or a .gkrec recording or raw IMU CSV (told by its header) solved
/// through the engine.
PoseSequence load_input(const std::string &path, SolveOptions options) {
  if (std::filesystem::path(path).extension() == ".gkrec") return solve_to_sequence(path, options);
  // The header tells the two CSV formats apart: its first line, read alone (a raw IMU CSV is read
  // again, whole, by the solver; the pose CSV below).
  if (raw_imu_csv::is_header(input_first_line("export", path))) {
    if (std::filesystem::path(path).extension() != ".csv") {
      bad_input("export",
                fmt::format("{}: a raw IMU CSV must end in .csv (glovekit solve reads it by "
                            "its name)",
                            path));
    }
    return solve_to_sequence(path, options);
  }
  const std::string text = read_text(path);
  const std::string_view first(text.data(), std::min(text.find('\n'), text.size()));
  constexpr std::string_view kPoseStart = "t_s,side,joint,";
  const bool blank = text.find_first_not_of(" \t\r\n") == std::string::npos;
  if (!blank && first.substr(0, kPoseStart.size()) != kPoseStart) {
    bad_input(
        "export",
        fmt::format("INPUT must be a pose CSV (from glovekit sim --truth or glovekit solve), a "
                    "raw IMU CSV (from glovekit sim --imu-csv) or a .gkrec recording; "
                    "{}: its first line is neither CSV header",
                    path));
  }
  pose_csv::PoseFile file;
  try {
    file = pose_csv::parse(text, path);
  } catch (const pose_csv::PoseCsvError &e) {
    bad_input("export", e.what());
  }
  if (file.frames.empty()) bad_input("export", path + ": no pose rows after the header");
  if (file.missing_total() > 0 && log_level() != GK_LOG_LEVEL_ERROR) {
    std::string list;
    for (int j = 0; j < GK_JOINT_COUNT; ++j) {
      const std::size_t m = file.missing_frames[static_cast<std::size_t>(j)];
      if (m == 0) continue;
      list += fmt::format("{}{} ({} frames)", list.empty() ? "" : ", ",
                          gk_joint_name(static_cast<gk_joint>(j)), m);
    }
    fmt::print(stderr, "export: {}: {} of {} frames lack joints: {}\n", path,
               std::count_if(file.frames.begin(), file.frames.end(),
                             [](const SidePose &f) { return f.present_count() < GK_JOINT_COUNT; }),
               file.frames.size(), list);
  }
  PoseSequence seq;
  seq.source = path;
  for (const SidePose &f : file.frames) seq.add(f);
  return seq;
}

// --- time grid ---------------------------------------------------------------------------------

double median_step_s(const std::vector<SidePose> &v) {
  std::vector<double> dt;
  for (std::size_t i = 1; i < v.size(); ++i) dt.push_back(v[i].t_s - v[i - 1].t_s);
  std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
  return dt[dt.size() / 2];
}

// Regular: every step within 0.1 % (plus the CSV's microsecond rounding) of the median.
bool is_regular(const std::vector<SidePose> &v, double step_s) {
  for (std::size_t i = 1; i < v.size(); ++i) {
    if (std::fabs(v[i].t_s - v[i - 1].t_s - step_s) > 1e-3 * step_s + 2e-6) return false;
  }
  return true;
}

// The two gloves' clocks are not one clock: frames count as simultaneous within 1 % of a step
// (the simulator's sides differ by a few microseconds).
bool same_times(const std::vector<SidePose> &a, const std::vector<SidePose> &b, double step_s) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::fabs(a[i].t_s - b[i].t_s) > 0.01 * step_s + 2e-6) return false;
  }
  return true;
}

std::array<double, 4> slerp(std::array<double, 4> a, std::array<double, 4> b, double w) {
  double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  if (dot < 0) {  // q and -q are one rotation: take the short way
    for (double &x : b) x = -x;
    dot = -dot;
  }
  double wa = 1 - w, wb = w;
  if (dot < 0.9995) {
    const double theta = std::acos(dot);
    wa = std::sin((1 - w) * theta) / std::sin(theta);
    wb = std::sin(w * theta) / std::sin(theta);
  }
  std::array<double, 4> q{};
  double n = 0;
  for (std::size_t k = 0; k < 4; ++k) {
    q[k] = wa * a[k] + wb * b[k];
    n += q[k] * q[k];
  }
  n = std::sqrt(n);
  for (double &x : q) x /= n;
  return q;
}

/// Poses of one side at increasing times: positions interpolated linearly, orientations by slerp
/// between the two input frames around each time. A joint missing from either is missing, unless
/// the time is within 1 % of a step of the one that has it.
class Resampler {
 public:
  explicit Resampler(const std::vector<SidePose> &in) : in_(in) {}
  /// The pose at @p t, no earlier than the previous call's.
  SidePose at(double t) {
    while (i_ + 2 < in_.size() && in_[i_ + 1].t_s <= t) ++i_;
    const SidePose &a = in_[i_];
    const SidePose &b = in_.size() > 1 ? in_[i_ + 1] : in_[i_];
    const double span = b.t_s - a.t_s;
    const double w = span > 0 ? std::clamp((t - a.t_s) / span, 0.0, 1.0) : 0.0;
    SidePose p;
    p.t_s = t;
    p.side = a.side;
    for (std::size_t j = 0; j < p.joints.size(); ++j) {
      const auto &ja = a.joints[j];
      const auto &jb = b.joints[j];
      auto &o = p.joints[j];
      if (ja.present && jb.present) {
        o.present = true;
        for (std::size_t c = 0; c < 3; ++c) {
          o.p_body_m[c] = (1 - w) * ja.p_body_m[c] + w * jb.p_body_m[c];
        }
        o.q_body_from_joint = slerp(ja.q_body_from_joint, jb.q_body_from_joint, w);
      } else if (ja.present && w < 0.01) {
        o = ja;  // within 1 % of a step of a frame that has the joint (clock jitter)
      } else if (jb.present && w > 0.99) {
        o = jb;
      }
    }
    return p;
  }

 private:
  const std::vector<SidePose> &in_;
  std::size_t i_ = 0;
};

/// The frames to write. Not resampled, or resampled for BVH: `arms`, one sequence per written
/// side, left first. Resampled for CSV: nothing is held; write_csv() computes frame k of each
/// side in `sources` at t0_s + k / rate_hz as it writes (memory independent of the frame count).
struct Grid {
  std::vector<std::vector<SidePose>> arms;
  std::vector<const std::vector<SidePose> *> sources;
  double rate_hz = 0;
  double t0_s = 0;
  std::size_t frames = 0;  ///< per side
  bool resampled = false;
};

/// Puts the chosen sides on one time grid: the input's own frames when they are regular and the
/// sides share their times, otherwise (or with --rate) resampled over the common time span.
Grid make_grid(const PoseSequence &seq, const std::vector<gk_side> &sides, double rate_hz,
               bool need_common_grid, bool materialize) {
  Grid g;
  bool regular = true;
  double step_s = 0;
  for (gk_side s : sides) {
    const auto &v = seq.sides[static_cast<std::size_t>(s)];
    if (v.size() < 2) continue;
    const double st = median_step_s(v);
    if (!(st > 0)) bad_input("export", seq.source + ": repeated time stamps");
    if (step_s == 0) step_s = st;
    regular = regular && is_regular(v, step_s);
  }
  const auto &first = seq.sides[static_cast<std::size_t>(sides.front())];
  for (gk_side s : sides) {
    regular = regular && same_times(first, seq.sides[static_cast<std::size_t>(s)], step_s);
  }
  if (rate_hz <= 0 && (regular || !need_common_grid)) {
    for (gk_side s : sides) g.arms.push_back(seq.sides[static_cast<std::size_t>(s)]);
    g.frames = first.size();
    g.rate_hz = 100.0;  // a single frame has no rate; BVH needs one
    if (first.size() > 1) {
      // The mean step; a rate within 0.1 % of whole Hz is that rate (the time stamps carry
      // microsecond rounding and clock jitter).
      g.rate_hz = static_cast<double>(first.size() - 1) / (first.back().t_s - first.front().t_s);
      if (std::fabs(g.rate_hz - std::round(g.rate_hz)) < 1e-3 * g.rate_hz) {
        g.rate_hz = std::round(g.rate_hz);
      }
    }
    return g;
  }
  g.resampled = true;
  g.rate_hz = rate_hz > 0 ? rate_hz : step_s > 0 ? std::max(1.0, std::round(1.0 / step_s)) : 100.0;
  double t0 = -HUGE_VAL, t1 = HUGE_VAL;
  for (gk_side s : sides) {
    const auto &v = seq.sides[static_cast<std::size_t>(s)];
    t0 = std::max(t0, v.front().t_s);
    t1 = std::min(t1, v.back().t_s);
  }
  if (t1 < t0)
    bad_input("export", seq.source + ": the left and right poses do not overlap in time");
  // The last grid time may pass the end by 1 % of a step (clock jitter); it takes the last pose.
  const double count_d = std::floor((t1 - t0) * g.rate_hz + 0.01) + 1;
  if (!(count_d <= static_cast<double>(kMaxResampledFrames))) {
    bad_input("export",
              fmt::format("{}: resampling {:.3f} s at {:g} Hz makes {:.0f} frames per side, more "
                          "than an export writes ({}); give a lower --rate or a shorter input",
                          seq.source, t1 - t0, g.rate_hz, count_d, kMaxResampledFrames));
  }
  const auto count = static_cast<std::size_t>(count_d);
  g.t0_s = t0;
  g.frames = count;
  for (gk_side s : sides) g.sources.push_back(&seq.sides[static_cast<std::size_t>(s)]);
  if (materialize) {
    for (const auto *source : g.sources) {
      Resampler r(*source);
      auto &arm = g.arms.emplace_back();
      arm.reserve(count);
      for (std::size_t k = 0; k < count; ++k) {
        arm.push_back(r.at(t0 + static_cast<double>(k) / g.rate_hz));
      }
    }
  }
  if (rate_hz <= 0 && log_level() != GK_LOG_LEVEL_ERROR) {
    fmt::print(stderr,
               "export: {}: the time steps are irregular or the sides' times differ; resampled "
               "to {} Hz\n",
               seq.source, g.rate_hz);
  }
  return g;
}

// --- output ------------------------------------------------------------------------------------

/// The output through the one writer (util/files.hpp): a new "PATH.tmp-<random>", renamed over
/// PATH by commit(); removed if the export fails before that.
class AtomicOutput {
 public:
  explicit AtomicOutput(std::string path) : path_(std::move(path)) {
    if (auto e = file_.open(path_, files::FileMode::Shared)) {
      throw std::runtime_error("export: cannot create " + path_ + ": " + e->message);
    }
  }
  AtomicOutput(const AtomicOutput &) = delete;
  AtomicOutput &operator=(const AtomicOutput &) = delete;
  void write(std::string_view s) {
    if (auto e = file_.write(s)) throw std::runtime_error("export: cannot write " + e->message);
  }
  void commit() {
    if (auto e = file_.commit()) throw std::runtime_error("export: cannot write " + e->message);
  }

 private:
  std::string path_;
  files::OutputFile file_;
};

/// The sides that --side asks for and INPUT has, left before right: "both" takes every side
/// with data, a named side without data is bad input. @p per_side holds the input's data (poses
/// or angles) per side, indexed by gk_side.
template <class PerSide>
std::vector<gk_side> chosen_sides(const ExportOptions &o, const PerSide &per_side) {
  std::vector<gk_side> sides;
  for (gk_side s : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    const bool wanted = o.side == "both" || o.side == csv::side_name(s);
    if (!wanted) continue;
    if (per_side[static_cast<std::size_t>(s)].empty()) {
      if (o.side != "both") {
        bad_input("export", fmt::format("--side {}: {} has no {} poses", o.side, o.input, o.side));
      }
      continue;
    }
    sides.push_back(s);
  }
  return sides;
}

/// "left+right", "left" or "right": the sides written, for the summary line.
std::string side_list(const std::vector<gk_side> &sides) {
  std::string list;
  for (gk_side s : sides) list += std::string(list.empty() ? "" : "+") + csv::side_name(s);
  return list;
}

/// BVH and glTF: one skeleton file from the grid's arms through the format's writer
/// (bvh::write or gltf::write, which throw std::invalid_argument on input they cannot write),
/// committed only when the writer succeeded and forward kinematics stayed finite. Returns the
/// writer's report.
template <class Report, class Sink, class Options>
Report write_skeleton_file(const ExportOptions &o, const Grid &g, AtomicOutput &out,
                           Report (*write)(const Sink &,
                                           const std::vector<std::vector<pose_csv::SidePose>> &,
                                           const Options &),
                           const Options &options) {
  Report r;
  try {
    r = write([&out](std::string_view bytes) { out.write(bytes); }, g.arms, options);
  } catch (const std::invalid_argument &e) {
    bad_input("export", o.input + ": " + e.what());
  }
  if (!std::isfinite(r.max_fk_error_m)) {
    bad_input("export", o.input + ": the poses do not make a skeleton of finite size");
  }
  out.commit();
  return r;
}

void print_held_rotations(std::size_t held_rotations) {
  if (held_rotations > 0) {
    fmt::print("{} joint rotations held from a neighbouring frame (joint or parent missing)\n",
               held_rotations);
  }
}

/// Resampled: frame by frame, left first, as sim --truth writes them; otherwise in the input's
/// order (@p order, the side of each input pose).
void write_csv(const Grid &g, const std::vector<gk_side> &order, AtomicOutput &out) {
  std::string text(pose_csv::kHeader);
  text += '\n';
  out.write(text);
  if (g.resampled) {
    std::vector<Resampler> sides;
    for (const auto *source : g.sources) sides.emplace_back(*source);
    for (std::size_t k = 0; k < g.frames; ++k) {
      text.clear();
      const double t = g.t0_s + static_cast<double>(k) / g.rate_hz;
      for (Resampler &r : sides) pose_csv::append_rows(text, r.at(t));
      out.write(text);
    }
    return;
  }
  std::array<std::size_t, 2> next{};
  for (gk_side s : order) {
    for (const auto &arm : g.arms) {
      if (arm.front().side != s) continue;
      text.clear();
      pose_csv::append_rows(text, arm[next[static_cast<std::size_t>(s)]++]);
      out.write(text);
    }
  }
}

/// The joint angles of the poses of a pose CSV (read by load_input(), with its checks), per side:
/// each segment's orientation relative to its parent projected onto the joint's axes by the C
/// API (gk_joint_angles_from_joints), exact for poses the model made. A DOF is valid where both
/// its joints have rows; one that is not keeps the side's previous angle (as the solver holds).
std::array<angles_csv::SideSeries, 2> angles_of_pose_csv(const ExportOptions &o) {
  const PoseSequence seq = load_input(o.input, o.solve);
  std::array<angles_csv::SideSeries, 2> series;
  for (std::size_t s = 0; s < 2; ++s) {
    for (const SidePose &pose : seq.sides[s]) {
      const angles_csv::SideAngles *previous = series[s].empty() ? nullptr : &series[s].back();
      try {
        series[s].push_back(
            angles_csv::from_joint_orientations(pose, o.solve.angle_convention, previous));
      } catch (const std::invalid_argument &e) {
        bad_input("export", fmt::format("{}: {} pose at t_s={:.6f}: {}", o.input,
                                        csv::side_name(pose.side), pose.t_s, e.what()));
      }
    }
  }
  return series;
}

/// The joint angles of INPUT per side, in the chosen convention: solved by the engine from a
/// .gkrec recording or raw IMU CSV (gk_hand_pose::joint_angles_rad, what the solver found), or
/// projected from a pose CSV's orientations.
std::array<angles_csv::SideSeries, 2> load_angles(const ExportOptions &o) {
  const std::filesystem::path ext = std::filesystem::path(o.input).extension();
  if (ext != ".gkrec" && !raw_imu_csv::is_header(input_first_line("export", o.input))) {
    return angles_of_pose_csv(o);
  }
  std::array<angles_csv::SideSeries, 2> series;
  SolveOptions options = o.solve;
  Library library(log_level());
  try {
    solve_input(
        o.input,
        [&](const gk_hand_pose &pose, double t_s) {
          const angles_csv::SideAngles a = angles_csv::from_pose(pose, t_s);
          auto &v = series[static_cast<std::size_t>(pose.side)];
          if (!v.empty() && !(t_s > v.back().t_s)) {
            bad_input("export", fmt::format("{}: {} poses out of time order at t_s={:.6f}", o.input,
                                            csv::side_name(pose.side), t_s));
          }
          v.push_back(a);
        },
        &options);
  } catch (const ApiError &e) {
    throw ApiError(e.code, std::string("export: ") + e.what());
  }
  if (series[0].empty() && series[1].empty()) {
    bad_input("export", o.input + ": the input has no frame after the calibration");
  }
  return series;
}

/// --format angles: one row per frame, one column per side and angle (docs/formats.md "Angles
/// CSV").
void run_angles_export(const ExportOptions &o) {
  const std::array<angles_csv::SideSeries, 2> series = load_angles(o);
  const std::vector<gk_side> sides = chosen_sides(o, series);
  angles_csv::Table table;
  bool resampled = false;
  try {
    table = angles_csv::make_table(series, sides, o.solve.angle_convention, o.rate_hz,
                                   kMaxResampledFrames, &resampled);
  } catch (const std::invalid_argument &e) {
    bad_input("export", o.input + ": " + e.what());
  }
  if (resampled && o.rate_hz <= 0 && log_level() != GK_LOG_LEVEL_ERROR) {
    fmt::print(stderr, "export: {}: the sides' frames differ in number or time; resampled\n",
               o.input);
  }
  AtomicOutput out(o.out);
  std::string text = angles_csv::header(table.sides, table.convention) + "\n";
  for (std::size_t k = 0; k < table.t_s.size(); ++k) {
    angles_csv::append_row(text, table, k);
    if (text.size() > (1u << 20)) {
      out.write(text);
      text.clear();
    }
  }
  out.write(text);
  out.commit();
  fmt::print("wrote {}: angles CSV, {} rows{} ({}), {} convention, degrees\n", o.out,
             table.t_s.size(), resampled ? " (resampled)" : "", side_list(sides),
             angle_convention_name(o.solve.angle_convention));
}

void run_export(const ExportOptions &o) {
  // Checked here, not by CLI11's Range: a NaN passes every comparison of a range check.
  if (o.rate_given && !(o.rate_hz >= 0.1 && o.rate_hz <= kMaxRateHz)) {
    bad_input("export", fmt::format("--rate must be a number of Hz from 0.1 to {:g}", kMaxRateHz));
  }
  if (o.units_given && o.format != "bvh")
    bad_input("export", "--units applies to --format bvh only");
  if (o.convention_given && o.format != "angles") {
    bad_input("export", "--convention applies to --format angles only");
  }
  if (o.format == "angles") {
    run_angles_export(o);
    return;
  }
  const PoseSequence seq = load_input(o.input, o.solve);
  const std::vector<gk_side> sides = chosen_sides(o, seq.sides);
  const bool bvh = o.format == "bvh";
  const bool gltf = o.format == "gltf";
  // BVH and glTF keep both sides on one time grid (one frame list, one animation).
  const Grid g = make_grid(seq, sides, o.rate_hz, bvh || gltf, bvh || gltf);
  const char *const resampled = g.resampled ? " (resampled)" : "";

  AtomicOutput out(o.out);
  if (bvh) {
    bvh::Options bo;
    bo.frame_time_s = 1.0 / g.rate_hz;
    bo.units_per_m = o.units == "cm" ? 100.0 : 1.0;
    const bvh::Report r = write_skeleton_file(o, g, out, bvh::write, bo);
    fmt::print(
        "wrote {}: BVH, {} frames at {:.6g} Hz{}, {} joints ({}), {}; forward kinematics "
        "from the OFFSETs and rotations is within {:.4f} mm of the input (largest at {})\n",
        o.out, r.frames, g.rate_hz, resampled, r.joints, side_list(sides),
        o.units == "cm" ? "centimetres" : "metres", r.max_fk_error_m * 1e3, r.max_fk_error_joint);
    print_held_rotations(r.held_rotations);
  } else if (gltf) {
    gltf::Options go;
    go.rate_hz = g.rate_hz;
    go.t0_s = g.resampled ? g.t0_s : g.arms.front().front().t_s;
    go.generator = std::string("GloveKit ") + gk_version_string() + " glovekit export";
    const gltf::Report r = write_skeleton_file(o, g, out, gltf::write, go);
    fmt::print(
        "wrote {}: glTF binary, {} frames at {:.6g} Hz{}, {} skin joints ({}), {} bytes; joint "
        "positions from the file are within {:.4f} mm of the input (largest at {})\n",
        o.out, r.frames, g.rate_hz, resampled, r.joints, side_list(sides), r.bytes,
        r.max_fk_error_m * 1e3, r.max_fk_error_joint);
    if (r.translation_channels > 0) {
      fmt::print("{} joints have a translation channel (offset not rigid over the frames)\n",
                 r.translation_channels);
    }
    print_held_rotations(r.held_rotations);
  } else {
    write_csv(g, seq.order, out);
    out.commit();
    fmt::print("wrote {}: pose CSV, {} frames per side at {:.6g} Hz{} ({})\n", o.out, g.frames,
               g.rate_hz, resampled, side_list(sides));
  }
}

}  // namespace

void register_export(CLI::App &app) {
  auto o = std::make_shared<ExportOptions>();
  auto *cmd = app.add_subcommand(
      "export",
      "Convert poses to BVH or glTF (.glb; Blender, animation tools), pose CSV or joint angles "
      "(angles CSV, docs/formats.md)");
  cmd->add_option("INPUT", o->input,
                  "Pose CSV (from glovekit sim --truth or glovekit solve), raw IMU CSV or .gkrec "
                  "recording")
      ->required();
  cmd->add_option("--format", o->format,
                  "bvh, gltf (binary .glb, skinned skeleton), csv (pose CSV) or angles (one row "
                  "per frame, one column per side and joint angle, degrees)")
      ->required()
      ->check(CLI::IsMember({"bvh", "gltf", "csv", "angles"}));
  cmd->add_option("--out", o->out, "Output file (written only when the export succeeds)")
      ->required();
  cmd->add_option("--side", o->side, "left, right or both (every side the input has)")
      ->default_val("both")
      ->check(CLI::IsMember({"left", "right", "both"}));
  auto *rate = cmd->add_option("--rate", o->rate_hz,
                               "Resample to this rate, 0.1 to 1000 Hz (default: the input's; BVH "
                               "and glTF resample irregular input to its median rate)");
  auto *units = cmd->add_option("--units", o->units, "BVH length unit: m (Blender's) or cm")
                    ->default_val("m")
                    ->check(CLI::IsMember({"m", "cm"}));
  auto *convention = add_convention_option(cmd, o->solve.angle_convention);
  add_solve_options(cmd, o->solve);
  cmd->callback([o, units, rate, convention] {
    o->convention_given = convention->count() > 0;
    o->units_given = units->count() > 0;
    o->rate_given = rate->count() > 0;
    run_export(*o);
  });
}

}  // namespace gk::cli
