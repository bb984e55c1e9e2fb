// Raw IMU CSV reader (docs/formats.md "Raw IMU CSV").
#include "common/raw_imu_csv.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include "common/imu_csv.hpp"
#include "common/side_name.hpp"
#include "util/files.hpp"

namespace gk::raw_imu_csv {
namespace {

constexpr std::size_t kColumns = 12;
constexpr std::array<std::string_view, kColumns> kColumnNames = {
    "t_s",        "side",       "unit",       "gyr_x_rad_s", "gyr_y_rad_s", "gyr_z_rad_s",
    "acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2", "mag_x_uT",    "mag_y_uT",    "mag_z_uT"};
// Times beyond this many seconds do not fit the engine's microsecond clock with room to spare.
constexpr double kMaxAbsTime_s = 1e12;

using imu_csv::detail::trim;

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
  std::string t_text;                                      // t_s as written, for messages
  std::array<std::size_t, GK_UNITS_PER_SIDE> unit_line{};  // 0: not yet given
  std::size_t last_line = 0;
};

/// Per side: the last complete frame, to check that time increases.
struct Last {
  bool any = false;
  double t_s = 0.0;
  std::int64_t t_us_abs = 0;
  std::string t_text;
  std::size_t line = 0;
};

}  // namespace

bool is_header(std::string_view first_line) { return trim(first_line) == kHeader; }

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

ImuFile parse(std::istream &in, const std::string &source) {
  ImuFile file;
  file.source = source;
  std::string text;
  std::size_t line_no = 0;
  const auto fail = [&](std::size_t line, const std::string &what) -> RawImuCsvError {
    return RawImuCsvError(source, line, what);
  };

  // The header: the exact columns; a pose CSV is named as such (the usual mix-up).
  bool have_header = false;
  while (std::getline(in, text)) {
    ++line_no;
    if (trim(text).empty()) continue;
    have_header = true;
    break;
  }
  if (!have_header) throw fail(0, "empty file: no raw IMU CSV header");
  if (!is_header(text)) {
    const std::string_view first = trim(text);
    if (first.substr(0, 15) == "t_s,side,joint,") {
      throw fail(line_no,
                 "this is a pose CSV (t_s,side,joint,...), not a raw IMU CSV: solve reads "
                 "sensor samples (docs/formats.md \"Raw IMU CSV\")");
    }
    throw fail(line_no, fmt::format("the header is not the raw IMU CSV header '{}'", kHeader));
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
                                           csv::side_name(o.frame.side), o.t_text, o.frame.line,
                                           o.last_line, missing));
    }
    Last &l = last[static_cast<std::size_t>(o.frame.side)];
    l.any = true;
    l.t_s = o.frame.t_s;
    l.t_us_abs = o.frame.t_us;
    l.t_text = o.t_text;
    l.line = o.frame.line;
    ++file.side_frames[static_cast<std::size_t>(o.frame.side)];
    frames.push_back(o.frame);
    open.reset();
  };

  std::array<std::string_view, kColumns> fields{};
  while (std::getline(in, text)) {
    ++line_no;
    const std::string_view line = trim(text);
    if (line.empty()) continue;
    const std::size_t n = imu_csv::detail::split_fields(line, fields);
    if (n != kColumns) {
      throw fail(line_no, fmt::format("{} columns, expected {} ({})", n, kColumns, kHeader));
    }
    double t_s = 0.0;
    if (!imu_csv::detail::parse_number(fields[0], t_s)) {
      throw fail(line_no, fmt::format("column 1 (t_s): '{}' is not a number", fields[0]));
    }
    if (!std::isfinite(t_s) || std::fabs(t_s) > kMaxAbsTime_s) {
      throw fail(line_no, fmt::format("column 1 (t_s): '{}' is not a finite time in seconds "
                                      "(|t_s| <= 1e12)",
                                      fields[0]));
    }
    const std::optional<gk_side> named_side = csv::side_from_name(fields[1]);
    if (!named_side) {
      throw fail(line_no, fmt::format("column 2 (side): '{}' is not left or right", fields[1]));
    }
    const gk_side side = *named_side;
    const int unit = unit_from_name(fields[2]);
    if (unit < 0) {
      throw fail(line_no, fmt::format("column 3 (unit): unknown unit '{}' (one of {})", fields[2],
                                      unit_list()));
    }
    std::array<float, 9> values{};
    for (std::size_t c = 3; c < kColumns; ++c) {
      double v = 0.0;
      if (!imu_csv::detail::parse_number(fields[c], v)) {
        throw fail(line_no, fmt::format("column {} ({}): '{}' is not a number", c + 1,
                                        kColumnNames[c], fields[c]));
      }
      if (!std::isfinite(v) || std::fabs(v) > 3.4e38) {
        throw fail(line_no, fmt::format("column {} ({}): '{}' is not a finite number", c + 1,
                                        kColumnNames[c], fields[c]));
      }
      values[c - 3] = static_cast<float>(v);
    }

    if (open && !(open->frame.side == side && open->frame.t_s == t_s)) close();
    if (!open) {
      // A new frame: later than the side's previous one by at least the engine's 1 us.
      const Last &l = last[static_cast<std::size_t>(side)];
      const auto t_us_abs = static_cast<std::int64_t>(std::llround(t_s * 1e6));
      if (l.any && !(t_s > l.t_s)) {
        throw fail(
            line_no,
            fmt::format("the {} frame at t_s={} is not after the previous {} frame at "
                        "t_s={} (line {}): time must increase per side, and a frame's "
                        "rows must be consecutive",
                        csv::side_name(side), fields[0], csv::side_name(side), l.t_text, l.line));
      }
      if (l.any && t_us_abs <= l.t_us_abs) {
        throw fail(
            line_no,
            fmt::format("the {} frame at t_s={} is less than 1 us after the previous {} "
                        "frame at t_s={} (line {})",
                        csv::side_name(side), fields[0], csv::side_name(side), l.t_text, l.line));
      }
      open.emplace();
      open->frame.t_s = t_s;
      open->frame.t_us = t_us_abs;
      open->frame.side = side;
      open->frame.line = line_no;
      open->t_text = std::string(fields[0]);
    }
    Open &o = *open;
    const auto u = static_cast<std::size_t>(unit);
    if (o.unit_line[u] != 0) {
      throw fail(line_no, fmt::format("unit {} appears twice in the {} frame at t_s={} (first "
                                      "at line {})",
                                      fields[2], csv::side_name(side), o.t_text, o.unit_line[u]));
    }
    o.unit_line[u] = line_no;
    o.last_line = line_no;
    o.frame.values[u] = values;
  }
  if (in.bad()) throw fail(0, "read error");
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
  std::istringstream in(std::move(*r.contents));
  return parse(in, path);
}

}  // namespace gk::raw_imu_csv
