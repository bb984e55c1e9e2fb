// SPDX-License-Identifier: Apache-2.0
// Reader of the raw IMU CSV (docs/formats.md "Raw IMU CSV"): one row per unit per frame,
//   t_s,side,unit,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,
//   mag_x_uT,mag_y_uT,mag_z_uT
// calibrated samples in each unit's own axes, SI units; `unit` is the segment name of
// gk_segment_name(). What `glovekit sim --imu-csv` writes and `glovekit solve` / `export` read.
//
// A frame is the run of consecutive rows with the same (t_s, side); it has every one of the 18
// units exactly once, and per side the frames' times increase by at least a microsecond (the
// engine's clock, gk_device_push_samples). Both sides may be interleaved or one after the other.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace gk::raw_imu_csv {

/// The header line, without the newline.
inline constexpr std::string_view kHeader =
    "t_s,side,unit,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,mag_x_uT,"
    "mag_y_uT,mag_z_uT";

/// Whether @p first_line (trailing CR or spaces allowed) is the raw IMU CSV header.
bool is_header(std::string_view first_line);

/// One side's samples at one time.
struct Frame {
  double t_s = 0.0;             ///< as written in the file
  std::int64_t t_us = 0;        ///< t_s in microseconds from the file's earliest frame
  gk_side side = GK_SIDE_LEFT;  ///< which glove
  std::size_t line = 0;         ///< 1-based line of the frame's first row
  /// Per unit (indexed by gk_segment): gyro rad/s x y z, accel m/s^2 x y z, mag uT x y z.
  std::array<std::array<float, 9>, GK_UNITS_PER_SIDE> values{};

  /// The samples as the C API takes them (gk_device_push_samples), flags 0.
  void to_units(gk_unit_sample (&out)[GK_UNITS_PER_SIDE]) const;
};

/// A raw IMU CSV file read into frames.
struct ImuFile {
  std::string source;
  /// Both sides merged in time order (at equal times the left first); per side in file order.
  std::vector<Frame> frames;
  std::array<std::size_t, 2> side_frames{};  ///< frames per side, indexed by gk_side
};

/// Malformed input; the message is "SOURCE:LINE: what" (LINE omitted when 0).
class RawImuCsvError : public std::runtime_error {
 public:
  RawImuCsvError(const std::string &source, std::size_t line, const std::string &what);
  std::size_t line() const { return line_; }

 private:
  std::size_t line_;
};

/// Largest magnitudes accepted, far beyond any MEMS IMU (the MPU9250 measures up to 34.9 rad/s,
/// 157 m/s^2 and 4912 uT): beyond them a value is garbage. |t_s| fits the engine's microsecond
/// clock with room to spare.
inline constexpr double kMaxAbsTime_s = 1e12;
inline constexpr double kMaxAbsGyro_rad_s = 1e3;
inline constexpr double kMaxAbsAccel_m_s2 = 1e4;
inline constexpr double kMaxAbsMag_uT = 1e5;

/// Parses strictly: the exact header, 12 fields per row, decimal numbers (csv::parse_decimal: no
/// NaN, infinity or hexadecimal) within the limits above, a known side and unit, no unit twice in
/// a frame, no frame without all 18 units, time increasing per side, at least one frame; lines as
/// csv::Lines takes them. @p source names the input in messages, which never quote the text.
/// Throws RawImuCsvError.
ImuFile parse(std::string_view text, const std::string &source);

/// Reads and parses a file. Throws RawImuCsvError (also when it cannot be opened).
ImuFile read(const std::string &path);

/// The largest raw IMU CSV read (util/files.hpp refuses a larger one, without reading it): 1 GiB.
inline constexpr std::size_t kMaxFileBytes = std::size_t{1} << 30;

}  // namespace gk::raw_imu_csv
