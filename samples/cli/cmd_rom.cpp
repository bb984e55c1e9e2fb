// SPDX-License-Identifier: Apache-2.0
// glovekit rom RECORDING: the range of motion of every joint angle, per side: the smallest and the
// largest angle, their difference and the time of each, in degrees, in the chosen convention
// (docs/joint-angles.md). RECORDING is a .gkrec recording or raw IMU CSV (solved as glovekit solve
// does), a pose CSV (its orientations projected onto the joints' axes, as export --format angles
// does) or an angles CSV (glovekit export --format angles). Only frames where an angle is valid
// (it rests on two measured segments) count; a held angle adds nothing new.
#include <fmt/format.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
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

/// An angles CSV is read up to this size (33 minutes of both sides at 100 Hz is about 200 MB).
constexpr std::size_t kMaxAnglesFileBytes = std::size_t{1} << 30;
/// An angle is flagged beyond its typical range when it passes an end by more than this: the
/// accuracy the solver is held to (issue 20: joint orientation RMSE <= 1 deg), so that sensor
/// noise at a range's end (a straight elbow reading -0.2 deg) is no finding.
constexpr double kBeyondMarginDeg = 1.0;

struct RomOptions {
  std::string input;
  bool convention_given = false;  // --convention (in solve.angle_convention)
  bool csv = false;
  bool json = false;
  SolveOptions solve;
};

/// The range of one angle of one side.
struct DofRange {
  std::size_t valid_frames = 0;
  double min_deg = HUGE_VAL, max_deg = -HUGE_VAL;
  double t_min_s = 0, t_max_s = 0;
  double typical_lo_deg = 0, typical_hi_deg = 0;  ///< gk_typical_range()
  bool below() const { return valid_frames > 0 && min_deg < typical_lo_deg - kBeyondMarginDeg; }
  bool above() const { return valid_frames > 0 && max_deg > typical_hi_deg + kBeyondMarginDeg; }
};

struct SideRom {
  gk_side side = GK_SIDE_LEFT;
  std::size_t frames = 0;
  double t0_s = 0, t1_s = 0;
  std::array<DofRange, GK_DOF_COUNT> dofs{};
};

SideRom side_rom(gk_side side, const angles_csv::SideSeries &series, std::uint32_t convention) {
  SideRom r;
  r.side = side;
  for (std::uint32_t d = 0; d < GK_DOF_COUNT; ++d) {
    float lo = 0, hi = 0;
    check(gk_typical_range(static_cast<gk_angle_convention>(convention), d, &lo, &hi),
          "gk_typical_range");
    r.dofs[d].typical_lo_deg = static_cast<double>(lo) * kRadToDeg;
    r.dofs[d].typical_hi_deg = static_cast<double>(hi) * kRadToDeg;
  }
  r.frames = series.size();
  if (!series.empty()) {
    r.t0_s = series.front().t_s;
    r.t1_s = series.back().t_s;
  }
  for (const angles_csv::SideAngles &f : series) {
    for (std::uint32_t d = 0; d < GK_DOF_COUNT; ++d) {
      if ((f.dof_valid & (1u << d)) == 0) continue;
      DofRange &x = r.dofs[d];
      ++x.valid_frames;
      // The first time of each extreme: strict comparisons.
      if (f.angles_deg[d] < x.min_deg) {
        x.min_deg = f.angles_deg[d];
        x.t_min_s = f.t_s;
      }
      if (f.angles_deg[d] > x.max_deg) {
        x.max_deg = f.angles_deg[d];
        x.t_max_s = f.t_s;
      }
    }
  }
  return r;
}

/// The angles of RECORDING per side; @p convention is the file's for an angles CSV.
std::array<angles_csv::SideSeries, 2> load(RomOptions &o, std::uint32_t &convention) {
  const bool gkrec = std::filesystem::path(o.input).extension() == ".gkrec";
  const std::string line = gkrec ? std::string() : input_first_line("rom", o.input);
  std::array<angles_csv::SideSeries, 2> series;
  if (!gkrec && angles_csv::is_header(line)) {
    files::ReadResult r = files::read_file(o.input, kMaxAnglesFileBytes, "rom input");
    if (r.error) bad_input("rom", r.error->message);
    angles_csv::Table t;
    try {
      t = angles_csv::parse(*r.contents, o.input);
    } catch (const angles_csv::AnglesCsvError &e) {
      bad_input("rom", e.what());
    }
    if (o.convention_given && t.convention != convention) {
      bad_input("rom",
                fmt::format("{}: its angles are in the {} convention (its header); --convention "
                            "{} cannot be applied to an angles CSV",
                            o.input, angles_csv::convention_name(t.convention),
                            angles_csv::convention_name(convention)));
    }
    convention = t.convention;
    for (std::size_t s = 0; s < t.sides.size(); ++s) {
      series[static_cast<std::size_t>(t.sides[s])] = std::move(t.rows[s]);
    }
    return series;
  }
  if (!gkrec && line.rfind("t_s,side,joint,", 0) == 0) {
    // A pose CSV: the angles from its orientations (as export --format angles does).
    pose_csv::PoseFile file;
    try {
      file = pose_csv::read(o.input);
    } catch (const pose_csv::PoseCsvError &e) {
      bad_input("rom", e.what());
    }
    for (const pose_csv::SidePose &pose : file.frames) {
      auto &v = series[static_cast<std::size_t>(pose.side)];
      try {
        v.push_back(
            angles_csv::from_joint_orientations(pose, convention, v.empty() ? nullptr : &v.back()));
      } catch (const std::invalid_argument &e) {
        bad_input("rom", fmt::format("{}: {} pose at t_s={:.6f}: {}", o.input,
                                     csv::side_name(pose.side), pose.t_s, e.what()));
      }
    }
    return series;
  }
  if (!gkrec && !raw_imu_csv::is_header(line)) {
    bad_input("rom",
              fmt::format("{}: RECORDING must be a .gkrec recording, a raw IMU CSV, a pose CSV or "
                          "an angles CSV (glovekit export --format angles); its first line is "
                          "none of their headers",
                          o.input));
  }
  Library library(log_level());
  try {
    solve_input(
        o.input,
        [&](const gk_hand_pose &pose, double t_s) {
          series[static_cast<std::size_t>(pose.side)].push_back(angles_csv::from_pose(pose, t_s));
        },
        &o.solve);
  } catch (const ApiError &e) {
    if (e.code == GK_ERROR_CALIBRATION_FAILED) {
      throw ApiError(e.code,
                     fmt::format("rom: {}: no poses, so no joint angles: {}", o.input, e.what()));
    }
    throw ApiError(e.code, std::string("rom: ") + e.what());
  }
  if (series[0].empty() && series[1].empty()) {
    throw ApiError(GK_ERROR_CALIBRATION_FAILED,
                   fmt::format("rom: {}: no poses, so no joint angles: the recording ends with "
                               "its pose calibration",
                               o.input));
  }
  return series;
}

/// "-12.3" with one decimal, or "-" for a DOF with no valid frame.
std::string deg(double v, bool have) {
  if (!have) return "-";
  return fmt::format("{:.1f}", std::fabs(v) < 0.05 ? 0.0 : v);  // never "-0.0"
}

void run_rom(RomOptions &o) {
  if (o.csv && o.json) bad_input("rom", "--csv and --json: give one");
  std::uint32_t convention = o.solve.angle_convention;
  const std::array<angles_csv::SideSeries, 2> series = load(o, convention);
  std::vector<SideRom> sides;
  for (gk_side s : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    if (!series[static_cast<std::size_t>(s)].empty()) {
      sides.push_back(side_rom(s, series[static_cast<std::size_t>(s)], convention));
    }
  }
  if (o.json) {
    nlohmann::ordered_json j;
    j["input"] = o.input;
    j["convention"] = angles_csv::convention_name(convention);
    j["unit"] = "deg";
    j["sides"] = nlohmann::ordered_json::array();
    for (const SideRom &r : sides) {
      nlohmann::ordered_json side;
      side["side"] = csv::side_name(r.side);
      side["frames"] = r.frames;
      side["t_first_s"] = r.t0_s;
      side["t_last_s"] = r.t1_s;
      side["dofs"] = nlohmann::ordered_json::array();
      for (std::uint32_t d = 0; d < GK_DOF_COUNT; ++d) {
        const DofRange &x = r.dofs[d];
        nlohmann::ordered_json dof;
        dof["dof"] = angles_csv::dof_name(convention, d);
        dof["valid_frames"] = x.valid_frames;
        if (x.valid_frames > 0) {
          dof["min_deg"] = x.min_deg;
          dof["t_min_s"] = x.t_min_s;
          dof["max_deg"] = x.max_deg;
          dof["t_max_s"] = x.t_max_s;
          dof["range_deg"] = x.max_deg - x.min_deg;
        }
        dof["typical_lo_deg"] = x.typical_lo_deg;
        dof["typical_hi_deg"] = x.typical_hi_deg;
        dof["beyond_typical"] = x.below() || x.above();
        side["dofs"].push_back(dof);
      }
      j["sides"].push_back(side);
    }
    fmt::print("{}\n", j.dump(2));
    return;
  }
  if (o.csv) {
    std::string out =
        "side,dof,valid_frames,min_deg,t_min_s,max_deg,t_max_s,range_deg,typical_lo_deg,"
        "typical_hi_deg,beyond_typical\n";
    for (const SideRom &r : sides) {
      for (std::uint32_t d = 0; d < GK_DOF_COUNT; ++d) {
        const DofRange &x = r.dofs[d];
        out += fmt::format("{},{},{}", csv::side_name(r.side), angles_csv::dof_name(convention, d),
                           x.valid_frames);
        if (x.valid_frames > 0) {
          out += fmt::format(",{:.4f},{:.6f},{:.4f},{:.6f},{:.4f}", x.min_deg, x.t_min_s, x.max_deg,
                             x.t_max_s, x.max_deg - x.min_deg);
        } else {
          out += ",,,,,";  // no valid frame: no range
        }
        out += fmt::format(",{:.1f},{:.1f},{}\n", x.typical_lo_deg, x.typical_hi_deg,
                           x.below() || x.above() ? 1 : 0);
      }
    }
    fmt::print("{}", out);
    return;
  }
  fmt::print(
      "range of motion of {}: {} convention, degrees (docs/joint-angles.md); times in s; typical: "
      "adult active range (AAOS)\n",
      o.input, angles_csv::convention_name(convention));
  for (const SideRom &r : sides) {
    fmt::print("\n{} side: {} frames, t_s {:.2f} to {:.2f}\n", csv::side_name(r.side), r.frames,
               r.t0_s, r.t1_s);
    fmt::print("  {:<28} {:>8} {:>8} {:>8} {:>8} {:>8}  {:<14}\n", "angle", "min", "at t_s", "max",
               "at t_s", "range", "typical");
    for (std::uint32_t d = 0; d < GK_DOF_COUNT; ++d) {
      const DofRange &x = r.dofs[d];
      const bool have = x.valid_frames > 0;
      std::string line = fmt::format(
          "  {:<28} {:>8} {:>8} {:>8} {:>8} {:>8}", angles_csv::dof_name(convention, d),
          deg(x.min_deg, have), have ? fmt::format("{:.3f}", x.t_min_s) : "-", deg(x.max_deg, have),
          have ? fmt::format("{:.3f}", x.t_max_s) : "-", deg(x.max_deg - x.min_deg, have));
      line += fmt::format("  {:<14}",
                          fmt::format("{:.0f} to {:.0f}", x.typical_lo_deg, x.typical_hi_deg));
      if (!have) line += "  no valid frame (a unit of the joint never measured)";
      // By how much, so that a clinic measuring hypermobility reads it directly.
      if (x.below()) {
        line += fmt::format("  beyond typical: {:.1f} deg below", x.typical_lo_deg - x.min_deg);
      }
      if (x.above()) {
        line += fmt::format("  beyond typical: {:.1f} deg above", x.max_deg - x.typical_hi_deg);
      }
      fmt::print("{}\n", line);
    }
  }
}

}  // namespace

void register_rom(CLI::App &app) {
  auto o = std::make_shared<RomOptions>();
  auto *cmd = app.add_subcommand(
      "rom",
      "Range of motion: per side and joint angle the min, max, range and the time of each "
      "extreme, degrees (docs/cli.md)");
  cmd->add_option("RECORDING", o->input,
                  "A .gkrec recording or raw IMU CSV (solved; it must start with the calibration "
                  "poses or carry a pose calibration), a pose CSV (glovekit solve) or an angles "
                  "CSV (glovekit export --format angles)")
      ->required();
  auto *convention = add_convention_option(cmd, o->solve.angle_convention);
  cmd->add_flag("--csv", o->csv, "One CSV row per side and angle instead of the table");
  cmd->add_flag("--json", o->json, "JSON instead of the table");
  add_solve_options(cmd, o->solve);
  cmd->callback([o, convention] {
    o->convention_given = convention->count() > 0;
    run_rom(*o);
  });
}

}  // namespace gk::cli
