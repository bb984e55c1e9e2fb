// SPDX-License-Identifier: Apache-2.0
// Raw IMU CSV reader (docs/formats.md "Raw IMU CSV").
#include "common/raw_imu_csv.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include "common/csv_text.hpp"
#include "common/side_name.hpp"
#include "util/files.hpp"

namespace gk::raw_imu_csv {
namespace {

constexpr std::size_t kColumns = 12;
constexpr std::array<std::string_view, kColumns> kColumnNames = {
    "t_s",        "side",       "unit",       "gyr_x_rad_s", "gyr_y_rad_s", "gyr_z_rad_s",
    "acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2", "mag_x_uT",    "mag_y_uT",    "mag_z_uT"};

using csv::trim;

// The column's name for messages: "column 4 (gyr_x_rad_s)".
std::string column_name(std::size_t c) {
  return fmt::format("column {} ({})", c + 1, kColumnNames[c]);
}

// Largest magnitude of column @p c's values (3..11).
double column_limit(std::size_t c) {
  return c < 6 ? kMaxAbsGyro_rad_s : c < 9 ? kMaxAbsAccel_m_s2 : kMaxAbsMag_uT;
}

int unit_from_name(std::string_view name) {
  for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    if (name == gk_segment_name(static_cast<gk_segment>(u))) return u;
  }
  return -1;
}

std::string unit_list() {
  std::string out;
  for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    out += fmt::format("{}{}", u == 0 ? "" : ", ", gk_segment_name(static_cast<gk_segment>(u)));
  }
  return out;
}

/// The frame being read: its rows so far.
struct Open {
  Frame frame;
  std::array<std::size_t, GK_UNITS_PER_SIDE> unit_line{};  // 0: not yet given
  std::size_t last_line = 0;
};

/// Per side: the last complete frame, to check that time increases.
struct Last {
  bool any = false;
  double t_s = 0.0;
  std::int64_t t_us_abs = 0;
  std::size_t line = 0;
};

}  // namespace

bool is_header(std::string_view first_line) {
  if (!first_line.empty() && first_line.back() == '\r') first_line.remove_suffix(1);
  // Field by field, each trimmed, as the rows are read (docs/formats.md "CSV text": spaces and
  // tabs around a field are ignored, in the header too).
  std::array<std::string_view, kColumns> names{};
  if (csv::split_fields(first_line, names) != kColumns) return false;
  return std::equal(names.begin(), names.end(), kColumnNames.begin());
}

void Frame::to_units(gk_unit_sample (&out)[GK_UNITS_PER_SIDE]) const {
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    gk_unit_sample &s = out[u];
    s = gk_unit_sample{};
    for (std::size_t a = 0; a < 3; ++a) {
      s.gyro_rad_s[a] = values[u][a];
      s.accel_m_s2[a] = values[u][3 + a];
      s.mag_uT[a] = values[u][6 + a];
    }
    s.q_world_from_imu[0] = 1.0f;
  }
}

RawImuCsvError::RawImuCsvError(const std::string &source, std::size_t line, const std::string &what)
    : std::runtime_error(source + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " +
                         what),
      line_(line) {}

ImuFile parse(std::string_view text, const std::string &source) {
  ImuFile file;
  file.source = source;
  csv::Lines<RawImuCsvError> lines(text, source);
  const auto fail = [&](std::size_t line, const std::string &what) -> RawImuCsvError {
    return RawImuCsvError(source, line, what);
  };

  // The header: the exact columns; a pose CSV is named as such (the usual mix-up).
  std::string_view line;
  bool have_header = false;
  while (lines.next(line)) {
    if (trim(line).empty()) continue;
    have_header = true;
    break;
  }
  if (!have_header) throw fail(0, "empty file: no raw IMU CSV header");
  if (!is_header(line)) {
    const std::string_view first = trim(line);
    if (first.substr(0, 15) == "t_s,side,joint,") {
      throw fail(lines.number(),
                 "this is a pose CSV (t_s,side,joint,...), not a raw IMU CSV: solve reads "
                 "sensor samples (docs/formats.md \"Raw IMU CSV\")");
    }
    std::array<std::string_view, kColumns> names{};
    const std::size_t n = csv::split_fields(first, names);
    std::size_t c = 0;
    while (c < kColumns && c < n && names[c] == kColumnNames[c]) ++c;
    throw fail(lines.number(),
               c < kColumns
                   ? fmt::format("the header is not the raw IMU CSV header '{}': column {} is "
                                 "not {}",
                                 kHeader, c + 1, kColumnNames[c])
                   : fmt::format("the header is not the raw IMU CSV header '{}': it has {} "
                                 "columns, not {}",
                                 kHeader, n, kColumns));
  }

  std::vector<Frame> frames;
  std::array<Last, 2> last{};
  std::optional<Open> open;
  // Closes the open frame: every unit present, later than the side's previous frame.
  const auto close = [&] {
    if (!open) return;
    Open &o = *open;
    std::string missing;
    for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      if (o.unit_line[u] != 0) continue;
      missing += fmt::format("{}{}", missing.empty() ? "" : ", ",
                             gk_segment_name(static_cast<gk_segment>(u)));
    }
    if (!missing.empty()) {
      throw fail(o.frame.line, fmt::format("the {} frame at t_s={} (lines {}-{}) lacks units: {}",
                                           csv::side_name(o.frame.side), o.frame.t_s, o.frame.line,
                                           o.last_line, missing));
    }
    Last &l = last[static_cast<std::size_t>(o.frame.side)];
    l.any = true;
    l.t_s = o.frame.t_s;
    l.t_us_abs = o.frame.t_us;
    l.line = o.frame.line;
    ++file.side_frames[static_cast<std::size_t>(o.frame.side)];
    frames.push_back(o.frame);
    open.reset();
  };

  std::array<std::string_view, kColumns> fields{};
  while (lines.next(line)) {
    const std::size_t line_no = lines.number();
    line = trim(line);
    if (line.empty()) continue;
    const std::size_t n = csv::split_fields(line, fields);
    if (n != kColumns) {
      throw fail(line_no, fmt::format("{} columns, expected {} ({})", n, kColumns, kHeader));
    }
    double t_s = 0.0;
    if (const std::string why = csv::parse_decimal(fields[0], t_s); !why.empty()) {
      throw fail(line_no, fmt::format("{}: {}", column_name(0), why));
    }
    if (std::fabs(t_s) > kMaxAbsTime_s) {
      throw fail(line_no, fmt::format("{}: {} is outside [-{}, {}] s", column_name(0), t_s,
                                      kMaxAbsTime_s, kMaxAbsTime_s));
    }
    const std::optional<gk_side> named_side = csv::side_from_name(fields[1]);
    if (!named_side) {
      throw fail(line_no, fmt::format("{}: neither left nor right", column_name(1)));
    }
    const gk_side side = *named_side;
    const int unit = unit_from_name(fields[2]);
    if (unit < 0) {
      throw fail(line_no,
                 fmt::format("{}: not a unit name (one of {})", column_name(2), unit_list()));
    }
    std::array<float, 9> values{};
    for (std::size_t c = 3; c < kColumns; ++c) {
      double v = 0.0;
      if (const std::string why = csv::parse_decimal(fields[c], v); !why.empty()) {
        throw fail(line_no, fmt::format("{}: {}", column_name(c), why));
      }
      if (std::fabs(v) > column_limit(c)) {
        throw fail(line_no, fmt::format("{}: {} is outside [-{}, {}]", column_name(c), v,
                                        column_limit(c), column_limit(c)));
      }
      values[c - 3] = static_cast<float>(v);
    }

    if (open && !(open->frame.side == side && open->frame.t_s == t_s)) close();
    if (!open) {
      // A new frame: later than the side's previous one by at least the engine's 1 us.
      const Last &l = last[static_cast<std::size_t>(side)];
      const auto t_us_abs = static_cast<std::int64_t>(std::llround(t_s * 1e6));
      if (l.any && !(t_s > l.t_s)) {
        throw fail(line_no,
                   fmt::format("the {} frame at t_s={} is not after the previous {} frame at "
                               "t_s={} (line {}): time must increase per side, and a frame's "
                               "rows must be consecutive",
                               csv::side_name(side), t_s, csv::side_name(side), l.t_s, l.line));
      }
      if (l.any && t_us_abs <= l.t_us_abs) {
        throw fail(line_no,
                   fmt::format("the {} frame at t_s={} is less than 1 us after the "
                               "previous {} frame at t_s={} (line {})",
                               csv::side_name(side), t_s, csv::side_name(side), l.t_s, l.line));
      }
      open.emplace();
      open->frame.t_s = t_s;
      open->frame.t_us = t_us_abs;
      open->frame.side = side;
      open->frame.line = line_no;
    }
    Open &o = *open;
    const auto u = static_cast<std::size_t>(unit);
    if (o.unit_line[u] != 0) {
      throw fail(line_no, fmt::format("unit {} appears twice in the {} frame at t_s={} (first "
                                      "at line {})",
                                      gk_segment_name(static_cast<gk_segment>(unit)),
                                      csv::side_name(side), o.frame.t_s, o.unit_line[u]));
    }
    o.unit_line[u] = line_no;
    o.last_line = line_no;
    o.frame.values[u] = values;
  }
  close();
  if (frames.empty()) throw fail(0, "no sample rows after the header");

  // One clock for both sides, from the earliest frame; then both sides merged in time order
  // (stable: each side keeps its increasing file order, the left first at equal times).
  std::int64_t t0_us = frames.front().t_us;
  for (const Frame &f : frames) t0_us = std::min(t0_us, f.t_us);
  for (Frame &f : frames) f.t_us -= t0_us;
  std::stable_sort(frames.begin(), frames.end(), [](const Frame &a, const Frame &b) {
    return a.t_us != b.t_us ? a.t_us < b.t_us : a.side < b.side;
  });
  file.frames = std::move(frames);
  return file;
}

ImuFile read(const std::string &path) {
  // The one reader (util/files.hpp): regular files only, never blocking, at most kMaxFileBytes.
  files::ReadResult r = files::read_file(path, kMaxFileBytes, "raw IMU CSV");
  if (r.error) {
    throw RawImuCsvError(path, 0,
                         r.error->kind == files::FileErrorKind::NotFound
                             ? std::string("cannot open file (no such file)")
                             : r.error->reason);
  }
  return parse(*r.contents, path);
}

}  // namespace gk::raw_imu_csv
