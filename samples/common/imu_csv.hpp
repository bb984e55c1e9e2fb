// Header-only reader of IMU recordings in the BROAD CSV layout (docs/fusion.md,
// data/broad/README.md).
//
// Columns are found by header name, in any order; unknown columns are ignored:
//   t_s                                   required, seconds
//   gyr_x_rad_s, gyr_y_rad_s, gyr_z_rad_s required, rad/s
//   acc_x_m_s2, acc_y_m_s2, acc_z_m_s2    required, m/s^2 (specific force)
//   mag_x_uT, mag_y_uT, mag_z_uT          optional as a group, uT
//   ref_qw, ref_qx, ref_qy, ref_qz        optional as a group, reference q_enu_from_imu (w,x,y,z)
//   movement                              optional, 0/1
// Every value is a decimal number; `nan`, `-nan`, `inf` are accepted (a missing reference is
// `nan`). Malformed input throws ImuCsvError whose message names the source and the line number.
//
// Plain C++20, no project dependencies, so that the `glovekit fuse` CLI and the evaluation tools
// share it.
#pragma once

#include <array>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "util/files.hpp"

namespace gk::imu_csv {

/// The largest IMU CSV read (util/files.hpp refuses a larger one): 1 GiB, hours of samples.
inline constexpr std::size_t kMaxFileBytes = std::size_t{1} << 30;

/// One row. Absent optional groups are NaN (movement: -1 when the column is absent).
struct ImuRow {
  double t_s = 0.0;
  std::array<double, 3> gyro_rad_s{};
  std::array<double, 3> accel_m_s2{};
  std::array<double, 3> mag_uT{};
  std::array<double, 4> ref_q_enu_from_imu_wxyz{};
  int movement = -1;
};

struct ImuRecording {
  std::string source;  ///< file name or caller-supplied label, for messages
  bool has_mag = false;
  bool has_ref = false;
  bool has_movement = false;
  std::vector<ImuRow> rows;
};

/// Thrown for unreadable files and malformed content; line() is 1-based (0: not line-specific).
class ImuCsvError : public std::runtime_error {
 public:
  ImuCsvError(const std::string &source, std::size_t line, const std::string &what)
      : std::runtime_error(source + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " +
                           what),
        line_(line) {}
  std::size_t line() const { return line_; }

 private:
  std::size_t line_;
};

namespace detail {

inline std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

// Splits a line at commas into trimmed fields; returns the field count (fields beyond N are
// counted, not stored), so that a caller can say "expected N fields, found M".
template <std::size_t N>
std::size_t split_fields(std::string_view line, std::array<std::string_view, N> &fields) {
  std::size_t n = 0;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    const std::string_view f =
        trim(line.substr(start, comma == std::string_view::npos ? line.npos : comma - start));
    if (n < N) fields[n] = f;
    ++n;
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return n;
}

// Column slots in ImuRow order.
enum Slot : int {
  kT = 0,
  kGyr = 1,   // 1..3
  kAcc = 4,   // 4..6
  kMag = 7,   // 7..9
  kRef = 10,  // 10..13
  kMovement = 14,
  kSlotCount = 15,
  kIgnored = -1
};

inline int slot_of(std::string_view name) {
  static constexpr std::array<std::string_view, kSlotCount> names = {
      "t_s",        "gyr_x_rad_s", "gyr_y_rad_s", "gyr_z_rad_s", "acc_x_m_s2",
      "acc_y_m_s2", "acc_z_m_s2",  "mag_x_uT",    "mag_y_uT",    "mag_z_uT",
      "ref_qw",     "ref_qx",      "ref_qy",      "ref_qz",      "movement"};
  for (int i = 0; i < kSlotCount; ++i) {
    if (names[static_cast<std::size_t>(i)] == name) return i;
  }
  return kIgnored;
}

inline const char *slot_name(int slot) {
  static constexpr std::array<const char *, kSlotCount> names = {
      "t_s",        "gyr_x_rad_s", "gyr_y_rad_s", "gyr_z_rad_s", "acc_x_m_s2",
      "acc_y_m_s2", "acc_z_m_s2",  "mag_x_uT",    "mag_y_uT",    "mag_z_uT",
      "ref_qw",     "ref_qx",      "ref_qy",      "ref_qz",      "movement"};
  return names[static_cast<std::size_t>(slot)];
}

// Parses one number. std::from_chars accepts "nan", "inf" and exponents but not a leading '+'.
inline bool parse_number(std::string_view field, double &out) {
  field = trim(field);
  if (!field.empty() && field.front() == '+') field.remove_prefix(1);
  if (field.empty()) return false;
  const char *first = field.data();
  const char *last = field.data() + field.size();
  const auto [ptr, ec] = std::from_chars(first, last, out);
  if (ec == std::errc::result_out_of_range) {
    out = (field.front() == '-') ? -HUGE_VAL : HUGE_VAL;
    return true;
  }
  return ec == std::errc() && ptr == last;
}

}  // namespace detail

/// Parses CSV text. @p source names the input in error messages.
inline ImuRecording parse_imu_csv(std::string_view text, const std::string &source = "<csv>") {
  using namespace detail;
  ImuRecording rec;
  rec.source = source;

  std::size_t pos = 0;
  std::size_t line_no = 0;
  auto next_line = [&](std::string_view &line) {
    if (pos >= text.size()) return false;
    const std::size_t end = text.find('\n', pos);
    const std::size_t stop = (end == std::string_view::npos) ? text.size() : end;
    line = text.substr(pos, stop - pos);
    pos = (end == std::string_view::npos) ? text.size() : end + 1;
    ++line_no;
    return true;
  };

  // Header: map each column index to a slot.
  std::string_view line;
  do {
    if (!next_line(line)) throw ImuCsvError(source, 0, "empty input, no header line");
  } while (trim(line).empty());
  std::vector<int> column_slot;
  std::array<int, kSlotCount> seen{};
  {
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = line.find(',', start);
      const std::string_view name =
          trim(line.substr(start, comma == std::string_view::npos ? line.npos : comma - start));
      const int slot = slot_of(name);
      if (slot != kIgnored) {
        if (seen[static_cast<std::size_t>(slot)]++) {
          throw ImuCsvError(source, line_no, "column '" + std::string(name) + "' appears twice");
        }
      }
      column_slot.push_back(slot);
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
  }
  auto require_group = [&](int first, int count, bool optional, bool &present) {
    int n = 0;
    for (int i = first; i < first + count; ++i) n += seen[static_cast<std::size_t>(i)];
    if (n == count) {
      present = true;
      return;
    }
    for (int i = first; i < first + count; ++i) {
      if (!seen[static_cast<std::size_t>(i)] && (!optional || n > 0)) {
        throw ImuCsvError(source, line_no,
                          std::string("header lacks column '") + slot_name(i) + "'");
      }
    }
    present = false;
  };
  bool present = false;
  require_group(kT, 1, false, present);
  require_group(kGyr, 3, false, present);
  require_group(kAcc, 3, false, present);
  require_group(kMag, 3, true, rec.has_mag);
  require_group(kRef, 4, true, rec.has_ref);
  require_group(kMovement, 1, true, rec.has_movement);

  // Rows of ~100 bytes: reserving from the size avoids regrowth on big files.
  rec.rows.reserve(text.size() / 96 + 1);
  const double nan = std::nan("");
  std::array<double, kSlotCount> values{};
  while (next_line(line)) {
    if (trim(line).empty()) continue;
    values.fill(nan);
    std::size_t start = 0;
    std::size_t column = 0;
    while (true) {
      const std::size_t comma = line.find(',', start);
      const std::string_view field =
          line.substr(start, comma == std::string_view::npos ? line.npos : comma - start);
      if (column >= column_slot.size()) {
        throw ImuCsvError(
            source, line_no,
            "more fields than the " + std::to_string(column_slot.size()) + " header columns");
      }
      const int slot = column_slot[column];
      if (slot != kIgnored) {
        double v = 0.0;
        if (!parse_number(field, v)) {
          throw ImuCsvError(source, line_no,
                            std::string("column '") + slot_name(slot) + "': '" +
                                std::string(trim(field)) + "' is not a number");
        }
        values[static_cast<std::size_t>(slot)] = v;
      }
      ++column;
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (column != column_slot.size()) {
      throw ImuCsvError(
          source, line_no,
          std::to_string(column) + " fields, the header has " + std::to_string(column_slot.size()));
    }
    ImuRow row;
    row.t_s = values[kT];
    if (!std::isfinite(row.t_s)) {
      throw ImuCsvError(source, line_no, "t_s must be a finite number");
    }
    for (std::size_t i = 0; i < 3; ++i) {
      row.gyro_rad_s[i] = values[kGyr + i];
      row.accel_m_s2[i] = values[kAcc + i];
      row.mag_uT[i] = values[kMag + i];
    }
    for (std::size_t i = 0; i < 4; ++i) row.ref_q_enu_from_imu_wxyz[i] = values[kRef + i];
    if (rec.has_movement) {
      const double m = values[kMovement];
      if (m != 0.0 && m != 1.0) {
        throw ImuCsvError(source, line_no, "movement must be 0 or 1");
      }
      row.movement = static_cast<int>(m);
    }
    rec.rows.push_back(row);
  }
  return rec;
}

/// Reads and parses a file; throws ImuCsvError if it cannot be opened or is malformed.
inline ImuRecording read_imu_csv(const std::string &path) {
  // The one reader (util/files.hpp): regular files only, never blocking, at most kMaxFileBytes.
  files::ReadResult r = files::read_file(path, kMaxFileBytes, "IMU CSV");
  if (r.error) {
    throw ImuCsvError(path, 0,
                      r.error->kind == files::FileErrorKind::NotFound
                          ? std::string("cannot open file (no such file)")
                          : r.error->reason);
  }
  return parse_imu_csv(*r.contents, path);
}

}  // namespace gk::imu_csv
