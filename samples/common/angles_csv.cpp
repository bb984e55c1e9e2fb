// SPDX-License-Identifier: Apache-2.0
#include "common/angles_csv.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "common/csv_text.hpp"
#include "common/side_name.hpp"

namespace gk::angles_csv {
namespace {

constexpr std::string_view kDegSuffix = "_deg";
constexpr std::string_view kValidSuffix = "_dof_valid";

/// @p a + w * (b - a) the short way round: angles near +-180 deg do not sweep through 0.
double lerp_angle_deg(double a, double b, double w) {
  const double d = std::remainder(b - a, 360.0);
  return a + w * d;
}

double median_step_s(const SideSeries &v) {
  std::vector<double> dt;
  for (std::size_t i = 1; i < v.size(); ++i) dt.push_back(v[i].t_s - v[i - 1].t_s);
  if (dt.empty()) return 0.0;
  std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
  return dt[dt.size() / 2];
}

/// The angles of one side at increasing times (see make_table()).
class Resampler {
 public:
  explicit Resampler(const SideSeries &in) : in_(in) {}
  SideAngles at(double t) {
    while (i_ + 2 < in_.size() && in_[i_ + 1].t_s <= t) ++i_;
    const SideAngles &a = in_[i_];
    const SideAngles &b = in_.size() > 1 ? in_[i_ + 1] : in_[i_];
    const double span = b.t_s - a.t_s;
    const double w = span > 0 ? std::clamp((t - a.t_s) / span, 0.0, 1.0) : 0.0;
    SideAngles out;
    out.t_s = t;
    for (std::size_t d = 0; d < out.angles_deg.size(); ++d) {
      out.angles_deg[d] = lerp_angle_deg(a.angles_deg[d], b.angles_deg[d], w);
    }
    // Within 1 % of a step of one frame (clock jitter), that frame's validity alone.
    out.dof_valid = w < 0.01 ? a.dof_valid : w > 0.99 ? b.dof_valid : a.dof_valid & b.dof_valid;
    return out;
  }

 private:
  const SideSeries &in_;
  std::size_t i_ = 0;
};

}  // namespace

std::string_view convention_name(std::uint32_t convention) {
  return convention == kForward ? "forward" : convention == kAnatomical ? "anatomical" : "";
}

std::optional<std::uint32_t> convention_from_name(std::string_view name) {
  if (name == "forward") return kForward;
  if (name == "anatomical") return kAnatomical;
  return std::nullopt;
}

std::string dof_name(std::uint32_t convention, std::uint32_t dof) {
  return gk_dof_name_in(static_cast<gk_angle_convention>(convention), dof);
}

SideAngles from_pose(const gk_hand_pose &pose, double t_s) {
  SideAngles a;
  a.t_s = t_s;
  for (std::size_t d = 0; d < a.angles_deg.size(); ++d) {
    a.angles_deg[d] = static_cast<double>(pose.joint_angles_rad[d]) * (180.0 / std::numbers::pi);
  }
  a.dof_valid = pose.dof_valid;
  return a;
}

SideAngles from_joint_orientations(const pose_csv::SidePose &pose, std::uint32_t convention,
                                   const SideAngles *previous) {
  gk_joint_pose joints[GK_JOINT_COUNT] = {};
  for (std::size_t j = 0; j < pose.joints.size(); ++j) {
    const pose_csv::JointPose &in = pose.joints[j];
    for (std::size_t c = 0; c < 4; ++c) {
      joints[j].orientation[c] = static_cast<float>(in.q_body_from_joint[c]);
    }
    joints[j].valid = in.present ? 1 : 0;
  }
  float angles_rad[GK_DOF_COUNT] = {};
  std::uint32_t valid = 0;
  if (gk_joint_angles_from_joints(pose.side, static_cast<gk_angle_convention>(convention), joints,
                                  angles_rad, &valid) != GK_OK) {
    throw std::invalid_argument(gk_last_error_message());
  }
  SideAngles a;
  a.t_s = pose.t_s;
  a.dof_valid = valid;
  for (std::size_t d = 0; d < a.angles_deg.size(); ++d) {
    a.angles_deg[d] = static_cast<double>(angles_rad[d]) * (180.0 / std::numbers::pi);
    if ((valid >> d & 1u) == 0 && previous != nullptr) a.angles_deg[d] = previous->angles_deg[d];
  }
  return a;
}

std::string column_name(gk_side side, std::uint32_t convention, std::uint32_t dof) {
  return fmt::format("{}_{}{}", csv::side_name(side), dof_name(convention, dof), kDegSuffix);
}

std::string header(const std::vector<gk_side> &sides, std::uint32_t convention) {
  std::string out = "t_s";
  for (gk_side s : sides) {
    for (std::uint32_t d = 0; d < GK_DOF_COUNT; ++d) out += "," + column_name(s, convention, d);
  }
  for (gk_side s : sides) out += fmt::format(",{}{}", csv::side_name(s), kValidSuffix);
  return out;
}

void append_row(std::string &out, const Table &table, std::size_t k) {
  auto it = std::back_inserter(out);
  fmt::format_to(it, "{:.6f}", table.t_s[k]);
  for (const auto &side : table.rows) {
    for (double a : side[k].angles_deg) {
      // -0.0000 reads as a sign where there is none.
      const double v = std::fabs(a) < 5e-5 ? 0.0 : a;
      fmt::format_to(it, ",{:.4f}", v);
    }
  }
  for (const auto &side : table.rows) fmt::format_to(it, ",{}", side[k].dof_valid);
  out += '\n';
}

Table make_table(const std::array<SideSeries, 2> &series, const std::vector<gk_side> &sides,
                 std::uint32_t convention, double rate_hz, std::size_t max_rows, bool *resampled) {
  Table t;
  t.convention = convention;
  t.sides = sides;
  if (resampled != nullptr) *resampled = false;
  if (sides.empty()) return t;
  const SideSeries &first = series[static_cast<std::size_t>(sides.front())];
  const double step_s = median_step_s(first);
  const double tolerance_s = 0.01 * step_s + 2e-6;
  if (rate_hz <= 0 && sides.size() == 1) {
    if (first.size() > max_rows) {
      throw std::invalid_argument(
          fmt::format("{} frames, more than an export writes ({})", first.size(), max_rows));
    }
    for (const SideAngles &f : first) t.t_s.push_back(f.t_s);
    t.rows.push_back(first);
    return t;
  }
  if (rate_hz <= 0) {
    // Two sides: frame pairs at the same time (within 1 % of a step), over the span both have.
    // Every frame of that span must pair; else the sides' grids differ and are resampled.
    const SideSeries &second = series[static_cast<std::size_t>(sides.back())];
    const double t0 = std::max(first.front().t_s, second.front().t_s) - tolerance_s;
    const double t1 = std::min(first.back().t_s, second.back().t_s) + tolerance_s;
    std::size_t i = 0, j = 0;
    while (i < first.size() && first[i].t_s < t0) ++i;
    while (j < second.size() && second[j].t_s < t0) ++j;
    std::vector<SideAngles> a, b;
    bool paired = true;
    while (i < first.size() && j < second.size() && first[i].t_s <= t1 && second[j].t_s <= t1) {
      if (std::fabs(first[i].t_s - second[j].t_s) > tolerance_s) {
        paired = false;
        break;
      }
      a.push_back(first[i++]);
      b.push_back(second[j++]);
    }
    paired = paired && !a.empty() && (i == first.size() || first[i].t_s > t1) &&
             (j == second.size() || second[j].t_s > t1);
    if (paired) {
      if (a.size() > max_rows) {
        throw std::invalid_argument(
            fmt::format("{} frames, more than an export writes ({})", a.size(), max_rows));
      }
      for (const SideAngles &f : a) t.t_s.push_back(f.t_s);
      t.rows.push_back(std::move(a));
      t.rows.push_back(std::move(b));
      return t;
    }
  }
  if (resampled != nullptr) *resampled = true;
  const double rate = rate_hz > 0  ? rate_hz
                      : step_s > 0 ? std::max(1.0, std::round(1 / step_s))
                                   : 100;
  double t0 = -HUGE_VAL, t1 = HUGE_VAL;
  for (gk_side s : sides) {
    const SideSeries &v = series[static_cast<std::size_t>(s)];
    t0 = std::max(t0, v.front().t_s);
    t1 = std::min(t1, v.back().t_s);
  }
  if (t1 < t0) throw std::invalid_argument("the left and right angles do not overlap in time");
  const double count_d = std::floor((t1 - t0) * rate + 0.01) + 1;
  if (!(count_d <= static_cast<double>(max_rows))) {
    throw std::invalid_argument(
        fmt::format("resampling {:.3f} s at {:g} Hz makes {:.0f} rows, more than an export writes "
                    "({}); give a lower --rate or a shorter input",
                    t1 - t0, rate, count_d, max_rows));
  }
  const auto count = static_cast<std::size_t>(count_d);
  for (std::size_t k = 0; k < count; ++k) t.t_s.push_back(t0 + static_cast<double>(k) / rate);
  for (gk_side s : sides) {
    Resampler r(series[static_cast<std::size_t>(s)]);
    auto &rows = t.rows.emplace_back();
    rows.reserve(count);
    for (double time : t.t_s) rows.push_back(r.at(time));
  }
  return t;
}

AnglesCsvError::AnglesCsvError(const std::string &source, std::size_t line, const std::string &what)
    : std::runtime_error(fmt::format("{}:{}: {}", source, line, what)) {}

namespace {

/// The side and DOF of an angle column, in either convention.
struct AngleColumn {
  gk_side side;
  std::uint32_t convention;
  std::uint32_t dof;
};

std::optional<AngleColumn> parse_angle_column(std::string_view name) {
  for (gk_side s : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    for (std::uint32_t c : {kForward, kAnatomical}) {
      for (std::uint32_t d = 0; d < GK_DOF_COUNT; ++d) {
        if (name == column_name(s, c, d)) return AngleColumn{s, c, d};
      }
    }
  }
  return std::nullopt;
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    out.push_back(
        csv::trim(line.substr(start, comma == std::string_view::npos ? line.npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

}  // namespace

bool is_header(std::string_view line) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  const std::vector<std::string_view> f = split(line);
  return f.size() >= 2 && f[0] == "t_s" && parse_angle_column(f[1]).has_value();
}

Table parse(std::string_view text, const std::string &source) {
  csv::Lines<AnglesCsvError> lines(text, source);
  std::string_view line;
  if (!lines.next(line)) throw AnglesCsvError(source, 1, "empty file: no header");
  const std::vector<std::string_view> head = split(line);
  if (head.empty() || head[0] != "t_s") {
    throw AnglesCsvError(source, 1, "column 1 of the header must be t_s (an angles CSV)");
  }
  // The header must be exactly what header() writes for the sides and convention of its second
  // column: one or two sides, all 27 angles in order, then the validity columns.
  const std::optional<AngleColumn> second =
      head.size() > 1 ? parse_angle_column(head[1]) : std::nullopt;
  if (!second) {
    throw AnglesCsvError(source, 1, "column 2 of the header is no joint angle column");
  }
  Table t;
  t.convention = second->convention;
  t.sides.push_back(second->side);
  if (second->side == GK_SIDE_LEFT && head.size() > 1 + GK_DOF_COUNT &&
      head[1 + GK_DOF_COUNT] == column_name(GK_SIDE_RIGHT, t.convention, 0)) {
    t.sides.push_back(GK_SIDE_RIGHT);
  }
  const std::string want = header(t.sides, t.convention);
  if (split(want).size() != head.size() || std::string(line) != want) {
    // Say which column differs, not what it holds.
    const std::vector<std::string_view> w = split(want);
    std::size_t c = 0;
    while (c < w.size() && c < head.size() && w[c] == head[c]) ++c;
    throw AnglesCsvError(
        source, 1,
        fmt::format("header column {}: expected {} (docs/formats.md \"Angles "
                    "CSV\"; {} columns in all)",
                    c + 1, c < w.size() ? std::string(w[c]) : "the line's end", w.size()));
  }
  const std::size_t n_cols = head.size();
  t.rows.resize(t.sides.size());
  while (lines.next(line)) {
    if (csv::trim(line).empty()) continue;
    const std::vector<std::string_view> f = split(line);
    if (f.size() != n_cols) {
      throw AnglesCsvError(source, lines.number(),
                           fmt::format("expected {} fields, found {}", n_cols, f.size()));
    }
    std::vector<double> v(n_cols);
    for (std::size_t c = 0; c < n_cols; ++c) {
      const std::string why = csv::parse_decimal(f[c], v[c]);
      if (!why.empty()) {
        throw AnglesCsvError(source, lines.number(),
                             fmt::format("column {} ({}): {}", c + 1, head[c], why));
      }
    }
    if (!(std::fabs(v[0]) <= 1e12)) {
      throw AnglesCsvError(source, lines.number(), "column 1 (t_s): beyond 1e12 s");
    }
    if (!t.t_s.empty() && !(v[0] > t.t_s.back())) {
      throw AnglesCsvError(source, lines.number(), "column 1 (t_s): time does not increase");
    }
    t.t_s.push_back(v[0]);
    for (std::size_t s = 0; s < t.sides.size(); ++s) {
      SideAngles a;
      a.t_s = v[0];
      for (std::size_t d = 0; d < GK_DOF_COUNT; ++d) {
        const std::size_t c = 1 + s * GK_DOF_COUNT + d;
        if (!(std::fabs(v[c]) <= 3600.0)) {
          throw AnglesCsvError(source, lines.number(),
                               fmt::format("column {} ({}): beyond 3600 deg", c + 1, head[c]));
        }
        a.angles_deg[d] = v[c];
      }
      const std::size_t vc = 1 + t.sides.size() * GK_DOF_COUNT + s;
      if (!(v[vc] >= 0 && v[vc] < static_cast<double>(1u << GK_DOF_COUNT) &&
            v[vc] == std::floor(v[vc]))) {
        throw AnglesCsvError(source, lines.number(),
                             fmt::format("column {} ({}): not a bit mask of {} angles", vc + 1,
                                         head[vc], GK_DOF_COUNT));
      }
      a.dof_valid = static_cast<std::uint32_t>(v[vc]);
      t.rows[s].push_back(a);
    }
  }
  if (t.t_s.empty()) throw AnglesCsvError(source, lines.number() + 1, "no rows after the header");
  return t;
}

}  // namespace gk::angles_csv
