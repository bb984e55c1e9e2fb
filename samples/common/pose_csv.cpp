// SPDX-License-Identifier: Apache-2.0
// Pose CSV reader and writer (docs/formats.md "Pose CSV").
#include "common/pose_csv.hpp"

#include "common/csv_text.hpp"
#include "common/side_name.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <iterator>
#include <map>
#include <optional>
#include <sstream>
#include <system_error>
#include <utility>

#include "util/files.hpp"

namespace gk::pose_csv {
namespace {

constexpr std::array<std::string_view, 10> kColumns = {"t_s",  "side", "joint", "px_m", "py_m",
                                                       "pz_m", "qw",   "qx",    "qy",   "qz"};

using csv::trim;

// The column's name for messages: "column 4 (px_m)".
std::string column_name(std::size_t c) { return fmt::format("column {} ({})", c + 1, kColumns[c]); }

}  // namespace

PoseCsvError::PoseCsvError(const std::string &source, std::size_t line, const std::string &what)
    : std::runtime_error(source + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " +
                         what),
      line_(line) {}

int SidePose::present_count() const {
  int n = 0;
  for (const JointPose &j : joints) n += j.present ? 1 : 0;
  return n;
}

std::size_t PoseFile::missing_total() const {
  std::size_t n = 0;
  for (std::size_t m : missing_frames) n += m;
  return n;
}

std::vector<SidePose> PoseFile::side_frames(gk_side side) const {
  std::vector<SidePose> out;
  for (const SidePose &f : frames) {
    if (f.side == side) out.push_back(f);
  }
  return out;
}

int joint_from_name(std::string_view name) {
  for (int j = 0; j < GK_JOINT_COUNT; ++j) {
    if (name == gk_joint_name(static_cast<gk_joint>(j))) return j;
  }
  return -1;
}

PoseFile parse(std::string_view text, const std::string &source) {
  PoseFile file;
  file.source = source;
  csv::Lines<PoseCsvError> lines(text, source);
  const auto fail = [&](const std::string &what) {
    return PoseCsvError(source, lines.number(), what);
  };

  std::string_view line;
  do {
    if (!lines.next(line)) throw PoseCsvError(source, 0, "empty input, no header line");
  } while (trim(line).empty());
  std::array<std::string_view, kColumns.size()> fields{};
  {
    const std::size_t n = csv::split_fields(line, fields);
    for (std::size_t c = 0; c < kColumns.size(); ++c) {
      if (c >= n || fields[c] != kColumns[c]) {
        throw fail(
            fmt::format("not a pose CSV header: column {} must be '{}' (the header is "
                        "'{}')",
                        c + 1, kColumns[c], kHeader));
      }
    }
    if (n != kColumns.size()) {
      throw fail(fmt::format("header has {} columns, a pose CSV has {}", n, kColumns.size()));
    }
  }

  // Where each (side, t_s) frame started, to refuse a frame split over the file.
  std::array<std::map<double, std::size_t>, 2> frame_line;
  std::array<double, 2> last_t{-HUGE_VAL, -HUGE_VAL};
  std::array<std::size_t, GK_JOINT_COUNT> joint_line{};  // line of each joint in the open frame
  SidePose *open = nullptr;
  while (lines.next(line)) {
    if (trim(line).empty()) continue;
    const std::size_t n = csv::split_fields(line, fields);
    if (n != kColumns.size()) {
      throw fail(fmt::format("{} fields, a pose CSV row has {}", n, kColumns.size()));
    }
    std::array<double, kColumns.size()> v{};
    for (std::size_t c = 0; c < kColumns.size(); ++c) {
      if (c == 1 || c == 2) continue;
      if (const std::string why = csv::parse_decimal(fields[c], v[c]); !why.empty()) {
        throw fail(fmt::format("{}: {}", column_name(c), why));
      }
      const double limit = c == 0 ? kMaxAbsTime_s : c < 6 ? kMaxAbsPosition_m : 2.0;
      if (std::fabs(v[c]) > limit) {
        throw fail(fmt::format("{}: {} is outside [-{}, {}]{}", column_name(c), v[c], limit, limit,
                               c >= 3 && c < 6 ? " m"
                               : c == 0        ? " s"
                                               : ""));
      }
    }
    const std::optional<gk_side> named_side = csv::side_from_name(fields[1]);
    if (!named_side) throw fail(fmt::format("{}: neither left nor right", column_name(1)));
    const gk_side side = *named_side;
    const int joint = joint_from_name(fields[2]);
    if (joint < 0) {
      throw fail(
          fmt::format("{}: not a joint name (names as gk_joint_name: palm, wrist, "
                      "thumb_metacarpal, ..., shoulder, elbow)",
                      column_name(2)));
    }
    const char *const side_text = csv::side_name(side);
    const char *const joint_text = gk_joint_name(static_cast<gk_joint>(joint));
    const double norm = std::sqrt(v[6] * v[6] + v[7] * v[7] + v[8] * v[8] + v[9] * v[9]);
    if (std::fabs(norm - 1.0) > kUnitNormTolerance) {
      throw fail(
          fmt::format("columns 7-10 (qw..qz): not a unit quaternion (norm {:.6g}, allowed "
                      "1 +- {})",
                      norm, kUnitNormTolerance));
    }
    const double t_s = v[0];
    const auto s = static_cast<std::size_t>(side);
    if (open == nullptr || open->side != side || open->t_s != t_s) {
      // A new frame: time must move forward on this side, and the frame must not reappear.
      if (const auto it = frame_line[s].find(t_s); it != frame_line[s].end()) {
        throw fail(
            fmt::format("column 1 (t_s): frame t_s={} side={} already appeared (from line "
                        "{}); a frame's rows must be consecutive",
                        t_s, side_text, it->second));
      }
      if (t_s < last_t[s]) {
        throw fail(
            fmt::format("column 1 (t_s): {} goes back in time on the {} side (the previous "
                        "frame is at {})",
                        t_s, side_text, last_t[s]));
      }
      last_t[s] = t_s;
      frame_line[s].emplace(t_s, lines.number());
      file.frames.emplace_back();
      open = &file.frames.back();
      open->t_s = t_s;
      open->side = side;
      joint_line.fill(0);
    }
    JointPose &jp = open->joints[static_cast<std::size_t>(joint)];
    if (jp.present) {
      throw fail(
          fmt::format("column 3 (joint): {} appears twice in frame t_s={} side={} (first "
                      "at line {})",
                      joint_text, t_s, side_text, joint_line[static_cast<std::size_t>(joint)]));
    }
    jp.present = true;
    joint_line[static_cast<std::size_t>(joint)] = lines.number();
    jp.p_body_m = {v[3], v[4], v[5]};
    jp.q_body_from_joint = {v[6] / norm, v[7] / norm, v[8] / norm, v[9] / norm};
  }
  if (file.frames.empty()) throw PoseCsvError(source, 0, "no pose rows after the header");
  for (const SidePose &f : file.frames) {
    for (std::size_t j = 0; j < f.joints.size(); ++j) {
      if (!f.joints[j].present) ++file.missing_frames[j];
    }
  }
  return file;
}

PoseFile read(const std::string &path) {
  // The one reader (util/files.hpp): regular files only, never blocking, at most kMaxFileBytes.
  files::ReadResult r = files::read_file(path, kMaxFileBytes, "pose CSV");
  if (r.error) {
    throw PoseCsvError(path, 0,
                       r.error->kind == files::FileErrorKind::NotFound
                           ? std::string("cannot open file (no such file)")
                           : r.error->reason);
  }
  return parse(*r.contents, path);
}

SidePose from_joint_poses(double t_s, gk_side side, const gk_joint_pose (&joints)[GK_JOINT_COUNT]) {
  SidePose pose;
  pose.t_s = t_s;
  pose.side = side;
  for (std::size_t j = 0; j < pose.joints.size(); ++j) {
    const gk_joint_pose &p = joints[j];
    JointPose &out = pose.joints[j];
    out.present = true;
    for (std::size_t k = 0; k < 3; ++k) out.p_body_m[k] = p.position_m[k];
    for (std::size_t k = 0; k < 4; ++k) out.q_body_from_joint[k] = p.orientation[k];
  }
  return pose;
}

void append_rows(std::string &out, const SidePose &pose) {
  for (std::size_t j = 0; j < pose.joints.size(); ++j) {
    const JointPose &p = pose.joints[j];
    if (!p.present) continue;
    fmt::format_to(std::back_inserter(out),
                   "{:.6f},{},{},{:.6f},{:.6f},{:.6f},{:.7f},{:.7f},{:.7f},{:.7f}\n", pose.t_s,
                   csv::side_name(pose.side), gk_joint_name(static_cast<gk_joint>(j)),
                   p.p_body_m[0], p.p_body_m[1], p.p_body_m[2], p.q_body_from_joint[0],
                   p.q_body_from_joint[1], p.q_body_from_joint[2], p.q_body_from_joint[3]);
  }
}

}  // namespace gk::pose_csv
