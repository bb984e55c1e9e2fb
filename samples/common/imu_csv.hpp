// SPDX-License-Identifier: Apache-2.0
// Header-only reader of IMU recordings in the BROAD CSV layout (docs/formats.md "IMU CSV (BROAD
// layout)", data/broad/README.md).
//
// Columns are found by header name, in any order; unknown columns are ignored:
//   t_s                                   required, seconds, |t_s| <= 1e12
//   gyr_x_rad_s, gyr_y_rad_s, gyr_z_rad_s required, rad/s, |v| <= 1e3
//   acc_x_m_s2, acc_y_m_s2, acc_z_m_s2    required, m/s^2 (specific force), |v| <= 1e4
//   mag_x_uT, mag_y_uT, mag_z_uT          optional as a group, uT, |v| <= 1e5
//   ref_qw, ref_qx, ref_qy, ref_qz        optional as a group, reference q_enu_from_imu (w,x,y,z):
//                                         a unit quaternion, or `nan` in all four (no reference)
//   movement                              optional, 0/1
// Every value is a decimal number (csv_text.hpp parse_decimal: no NaN, infinity or hexadecimal),
// except the `nan` of a missing reference. Malformed input throws ImuCsvError whose message names
// the source, the line number and the column, never the text of the field.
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

#include "common/csv_text.hpp"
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

/// The step of row @p i from the previous row's time [s], the dt a filter is given with it. Row 0
/// has no predecessor and takes row 1's step, so that it counts as a sample of the recording's
/// rate (0.01 s in a one-row recording). One rule for `glovekit fuse`, gk_eval_broad and the
/// tests that replay BROAD.
inline double step_s(const std::vector<ImuRow> &rows, std::size_t i) {
  if (i > 0) return rows[i].t_s - rows[i - 1].t_s;
  return rows.size() > 1 ? rows[1].t_s - rows[0].t_s : 0.01;
}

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

/// Largest magnitudes accepted (the MPU9250 measures up to 34.9 rad/s, 157 m/s^2 and 4912 uT;
/// BROAD's largest values are 25 rad/s, 155 m/s^2 and 78 uT): beyond them a value is garbage.
inline constexpr double kMaxAbsTime_s = 1e12;
inline constexpr double kMaxAbsGyro_rad_s = 1e3;
inline constexpr double kMaxAbsAccel_m_s2 = 1e4;
inline constexpr double kMaxAbsMag_uT = 1e5;
/// Largest | |q| - 1 | of a reference quaternion (BROAD's: 9e-8).
inline constexpr double kRefNormTolerance = 1e-3;

namespace detail {

using csv::trim;

// @p v in the shortest form that reads back to the same double.
inline std::string fmt_number(double v) {
  char buffer[32];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, v);
  return ec == std::errc() ? std::string(buffer, end) : std::string("?");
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

inline constexpr std::array<std::string_view, kSlotCount> kSlotNames = {
    "t_s",        "gyr_x_rad_s", "gyr_y_rad_s", "gyr_z_rad_s", "acc_x_m_s2",
    "acc_y_m_s2", "acc_z_m_s2",  "mag_x_uT",    "mag_y_uT",    "mag_z_uT",
    "ref_qw",     "ref_qx",      "ref_qy",      "ref_qz",      "movement"};

inline int slot_of(std::string_view name) {
  for (int i = 0; i < kSlotCount; ++i) {
    if (kSlotNames[static_cast<std::size_t>(i)] == name) return i;
  }
  return kIgnored;
}

inline std::string slot_name(int slot) {
  return std::string(kSlotNames[static_cast<std::size_t>(slot)]);
}

// Largest magnitude of each slot's values (see the file comment): far beyond any MEMS IMU, so
// that only garbage is refused.
inline double slot_limit(int slot) {
  if (slot == kT) return kMaxAbsTime_s;
  if (slot < kAcc) return kMaxAbsGyro_rad_s;
  if (slot < kMag) return kMaxAbsAccel_m_s2;
  if (slot < kRef) return kMaxAbsMag_uT;
  return 1.0 + kRefNormTolerance;  // a component of a unit quaternion (movement: 0 or 1)
}

// "nan" in any case, with an optional sign: the marker of a missing reference.
inline bool is_nan_marker(std::string_view field) {
  field = trim(field);
  if (!field.empty() && (field.front() == '-' || field.front() == '+')) field.remove_prefix(1);
  if (field.size() != 3) return false;
  const auto lower = [](char ch) { return ch >= 'A' && ch <= 'Z' ? char(ch - 'A' + 'a') : ch; };
  return lower(field[0]) == 'n' && lower(field[1]) == 'a' && lower(field[2]) == 'n';
}

}  // namespace detail

/// Parses CSV text. @p source names the input in error messages.
inline ImuRecording parse_imu_csv(std::string_view text, const std::string &source = "<csv>") {
  using namespace detail;
  ImuRecording rec;
  rec.source = source;
  csv::Lines<ImuCsvError> lines(text, source);
  const auto fail = [&](const std::string &what) {
    return ImuCsvError(source, lines.number(), what);
  };

  // Header: map each column index to a slot.
  std::string_view line;
  do {
    if (!lines.next(line)) throw ImuCsvError(source, 0, "empty input, no header line");
  } while (trim(line).empty());
  std::vector<int> column_slot;
  std::array<std::size_t, kSlotCount> seen_at{};  // 1-based column of each slot, 0: absent
  {
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = line.find(',', start);
      const std::string_view name =
          trim(line.substr(start, comma == std::string_view::npos ? line.npos : comma - start));
      const int slot = slot_of(name);
      column_slot.push_back(slot);
      if (slot != kIgnored) {
        std::size_t &at = seen_at[static_cast<std::size_t>(slot)];
        if (at != 0) {
          throw fail("column '" + slot_name(slot) + "' appears twice (columns " +
                     std::to_string(at) + " and " + std::to_string(column_slot.size()) + ")");
        }
        at = column_slot.size();
      }
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
  }
  auto require_group = [&](int first, int count, bool optional, bool &present) {
    int n = 0;
    for (int i = first; i < first + count; ++i) n += seen_at[static_cast<std::size_t>(i)] != 0;
    if (n == count) {
      present = true;
      return;
    }
    for (int i = first; i < first + count; ++i) {
      if (seen_at[static_cast<std::size_t>(i)] == 0 && (!optional || n > 0)) {
        throw fail("header lacks column '" + slot_name(i) + "'");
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
  while (lines.next(line)) {
    if (trim(line).empty()) continue;
    values.fill(nan);
    std::size_t start = 0;
    std::size_t column = 0;
    int ref_nan = 0;
    while (true) {
      const std::size_t comma = line.find(',', start);
      const std::string_view field =
          line.substr(start, comma == std::string_view::npos ? line.npos : comma - start);
      if (column >= column_slot.size()) {
        throw fail("more fields than the " + std::to_string(column_slot.size()) +
                   " header columns");
      }
      const int slot = column_slot[column];
      if (slot != kIgnored) {
        const std::string where =
            "column " + std::to_string(column + 1) + " (" + slot_name(slot) + "): ";
        double v = 0.0;
        if (slot >= kRef && slot < kRef + 4 && is_nan_marker(field)) {
          ++ref_nan;  // a missing reference
        } else if (const std::string why = csv::parse_decimal(field, v); !why.empty()) {
          throw fail(where + why);
        } else if (slot != kMovement && std::fabs(v) > slot_limit(slot)) {
          throw fail(where + fmt_number(v) + " is outside [-" + fmt_number(slot_limit(slot)) +
                     ", " + fmt_number(slot_limit(slot)) + "]");
        } else {
          values[static_cast<std::size_t>(slot)] = v;
        }
      }
      ++column;
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (column != column_slot.size()) {
      throw fail(std::to_string(column) + " fields, the header has " +
                 std::to_string(column_slot.size()));
    }
    ImuRow row;
    row.t_s = values[kT];
    for (std::size_t i = 0; i < 3; ++i) {
      row.gyro_rad_s[i] = values[kGyr + i];
      row.accel_m_s2[i] = values[kAcc + i];
      row.mag_uT[i] = values[kMag + i];
    }
    for (std::size_t i = 0; i < 4; ++i) row.ref_q_enu_from_imu_wxyz[i] = values[kRef + i];
    if (rec.has_ref) {
      if (ref_nan != 0 && ref_nan != 4) {
        throw fail("ref_qw..ref_qz: nan in " + std::to_string(ref_nan) +
                   " of the four (a missing reference has all four nan)");
      }
      const auto &q = row.ref_q_enu_from_imu_wxyz;
      const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      if (ref_nan == 0 && std::fabs(norm - 1.0) > kRefNormTolerance) {
        throw fail("ref_qw..ref_qz: not a unit quaternion (norm " + fmt_number(norm) + ")");
      }
    }
    if (rec.has_movement) {
      const double m = values[kMovement];
      if (m != 0.0 && m != 1.0) {
        throw fail("column " + std::to_string(seen_at[kMovement]) +
                   " (movement): movement must be 0 or 1");
      }
      row.movement = static_cast<int>(m);
    }
    rec.rows.push_back(row);
  }
  if (rec.rows.empty()) throw ImuCsvError(source, 0, "no sample rows after the header");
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
