// SPDX-License-Identifier: Apache-2.0
#include "store/calibration_record.hpp"

#include <glovekit/glovekit.h>

#include <fmt/format.h>
#include <Eigen/SVD>
#include <cmath>
#include <cstring>
#include <ctime>

#include "protocol/gk_protocol.h"

namespace gk::store {

static_assert(kMaxSerialLength == GK_PROTO_SERIAL_MAX, "serial length follows the wire format");

namespace {

using calibration::SensorCorrection;
using skeleton::kSegmentCount;
using skeleton::Segment;
using Limits = PlausibilityLimits;

std::string unit_path(int index) {
  return fmt::format("units.{}", skeleton::segment_name(static_cast<Segment>(index)));
}

std::optional<RecordProblem> problem(std::string path, std::string what) {
  return RecordProblem{std::move(path), std::move(what)};
}

// A correction is plausible when it is finite, keeps the handedness of the axes (det > 0: a
// reflection is an axis swap, not a calibration) and scales no direction beyond the limits.
std::optional<RecordProblem> check_correction(const SensorCorrection &c, const std::string &path,
                                              std::string_view bias_key, double max_bias,
                                              double min_gain, double max_gain) {
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(c.correction(r, k))) {
        return problem(fmt::format("{}.correction[{}][{}]", path, r, k), "non-finite number");
      }
    }
  }
  for (int r = 0; r < 3; ++r) {
    if (!std::isfinite(c.bias(r))) {
      return problem(fmt::format("{}.{}[{}]", path, bias_key, r), "non-finite number");
    }
    if (std::abs(c.bias(r)) > max_bias) {
      return problem(fmt::format("{}.{}[{}]", path, bias_key, r),
                     fmt::format("implausible bias {} (limit +-{})", c.bias(r), max_bias));
    }
  }
  const double det = c.correction.determinant();
  if (!c.valid() || !(det > 0.0)) {
    return problem(path + ".correction",
                   fmt::format("matrix is not invertible with det > 0 (det = {})", det));
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(c.correction);
  const Eigen::Vector3d s = svd.singularValues();  // descending
  if (s(0) > max_gain || s(2) < min_gain) {
    return problem(path + ".correction",
                   fmt::format("implausible matrix: singular values {}, {}, {} outside [{}, {}]",
                               s(0), s(1), s(2), min_gain, max_gain));
  }
  return std::nullopt;
}

std::optional<RecordProblem> check_fraction(double v, const std::string &path, bool unit_interval) {
  if (!std::isfinite(v)) return problem(path, "non-finite number");
  if (v < 0.0 || (unit_interval && v > 1.0)) {
    return problem(path, fmt::format("{} is outside {}", v, unit_interval ? "[0, 1]" : "[0, inf)"));
  }
  return std::nullopt;
}

std::optional<RecordProblem> check_unit(const UnitRecord &u, int index) {
  const std::string path = unit_path(index);
  const calibration::UnitCalibration &c = u.calibration;
  if (static_cast<std::uint8_t>(c.ranges.gyro) > 3) {
    return problem(path + ".ranges.gyro_full_scale_dps", "not one of 250, 500, 1000, 2000");
  }
  if (static_cast<std::uint8_t>(c.ranges.accel) > 3) {
    return problem(path + ".ranges.accel_full_scale_g", "not one of 2, 4, 8, 16");
  }
  if (auto p = check_correction(c.accel, path + ".accel", "bias_m_s2", Limits::kMaxAccelBias_m_s2,
                                Limits::kMinAccelGyroGain, Limits::kMaxAccelGyroGain)) {
    return p;
  }
  if (auto p = check_correction(c.gyro, path + ".gyro", "bias_rad_s", Limits::kMaxGyroBias_rad_s,
                                Limits::kMinAccelGyroGain, Limits::kMaxAccelGyroGain)) {
    return p;
  }
  if (auto p = check_correction(c.mag, path + ".mag", "bias_uT", Limits::kMaxMagBias_uT,
                                Limits::kMinMagGain, Limits::kMaxMagGain)) {
    return p;
  }
  if (!std::isfinite(c.mag_field_norm_uT)) {
    return problem(path + ".mag.field_norm_uT", "non-finite number");
  }
  if (c.mag_field_norm_uT < 0.0 || c.mag_field_norm_uT > Limits::kMaxFieldNorm_uT) {
    return problem(path + ".mag.field_norm_uT",
                   fmt::format("implausible field norm {} uT (expected 0 for unknown, or up to {})",
                               c.mag_field_norm_uT, Limits::kMaxFieldNorm_uT));
  }
  // The library's own check, so that a record accepted here is one UnitConversion::from() takes.
  if (const std::string why = calibration::check_calibration(c); !why.empty()) {
    return problem(path, why);
  }
  const UnitQuality &q = u.quality;
  const std::string qp = path + ".quality.";
  if (auto p = check_fraction(q.accel_residual_rms_fraction, qp + "accel_residual_rms_fraction",
                              false)) {
    return p;
  }
  if (auto p =
          check_fraction(q.mag_residual_rms_fraction, qp + "mag_residual_rms_fraction", false)) {
    return p;
  }
  if (auto p = check_fraction(q.accel_coverage_fraction, qp + "accel_coverage_fraction", true)) {
    return p;
  }
  if (auto p = check_fraction(q.mag_coverage_fraction, qp + "mag_coverage_fraction", true)) {
    return p;
  }
  if (auto p = check_fraction(q.gyro_bias_norm_rad_s, qp + "gyro_bias_norm_rad_s", false)) {
    return p;
  }
  return std::nullopt;
}

std::optional<RecordProblem> check_quaternion(const Eigen::Quaterniond &q,
                                              const std::string &path) {
  const Eigen::Vector4d c = q.coeffs();
  if (!c.allFinite()) return problem(path, "non-finite number");
  const double norm = c.norm();
  if (std::abs(norm - 1.0) > Limits::kQuaternionNormTolerance) {
    return problem(path, fmt::format("not a unit quaternion (norm {})", norm));
  }
  return std::nullopt;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

template <typename Derived>
bool same_bits(const Eigen::MatrixBase<Derived> &a, const Eigen::MatrixBase<Derived> &b) {
  for (Eigen::Index r = 0; r < a.rows(); ++r) {
    for (Eigen::Index k = 0; k < a.cols(); ++k) {
      if (!same_bits(a(r, k), b(r, k))) return false;
    }
  }
  return true;
}

bool same_bits(const SensorCorrection &a, const SensorCorrection &b) {
  return same_bits(a.correction, b.correction) && same_bits(a.bias, b.bias);
}

bool same_bits(const Eigen::Quaterniond &a, const Eigen::Quaterniond &b) {
  return same_bits(a.coeffs(), b.coeffs());
}

bool same_bits(const UnitRecord &a, const UnitRecord &b) {
  const auto &ca = a.calibration;
  const auto &cb = b.calibration;
  const auto &qa = a.quality;
  const auto &qb = b.quality;
  return ca.ranges.gyro == cb.ranges.gyro && ca.ranges.accel == cb.ranges.accel &&
         ca.ranges.mag_asa == cb.ranges.mag_asa && same_bits(ca.accel, cb.accel) &&
         same_bits(ca.gyro, cb.gyro) && same_bits(ca.mag, cb.mag) &&
         same_bits(ca.mag_field_norm_uT, cb.mag_field_norm_uT) &&
         same_bits(qa.accel_residual_rms_fraction, qb.accel_residual_rms_fraction) &&
         same_bits(qa.mag_residual_rms_fraction, qb.mag_residual_rms_fraction) &&
         same_bits(qa.accel_coverage_fraction, qb.accel_coverage_fraction) &&
         same_bits(qa.mag_coverage_fraction, qb.mag_coverage_fraction) &&
         same_bits(qa.gyro_bias_norm_rad_s, qb.gyro_bias_norm_rad_s) &&
         qa.accepted == qb.accepted && qa.reason == qb.reason;
}

}  // namespace

std::string quoted_for_message(std::string_view s) {
  std::string out = "\"";
  for (char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (u < 0x20 || u > 0x7E) {
      out += fmt::format("\\x{:02x}", u);
    } else {
      out += ch;
    }
  }
  out += '"';
  return out;
}

namespace {

bool all_digits(std::string_view s) {
  if (s.empty()) return false;
  for (char ch : s) {
    if (ch < '0' || ch > '9') return false;
  }
  return true;
}

int to_int(std::string_view s) {
  int v = 0;
  for (char ch : s) v = v * 10 + (ch - '0');
  return v;
}

}  // namespace

std::optional<RecordProblem> validate(const CalibrationRecord &record) {
  if (record.serial.empty()) return problem("device.serial", "empty serial number");
  if (record.serial.size() > kMaxSerialLength) {
    return problem("device.serial",
                   fmt::format("serial number longer than {} characters", kMaxSerialLength));
  }
  for (char ch : record.serial) {
    if (ch < 0x20 || ch > 0x7E) {
      return problem("device.serial", "serial number has a character outside printable ASCII");
    }
  }
  if (record.side != skeleton::Side::Left && record.side != skeleton::Side::Right) {
    return problem("device.side", "side is neither left nor right");
  }
  if (!is_version_string(record.firmware_version)) {
    return problem("device.firmware_version", "not of the form major.minor.patch");
  }
  if (!is_utc_iso8601(record.created_utc)) {
    return problem("created_utc", "not of the form YYYY-MM-DDThh:mm:ssZ");
  }
  if (!is_version_string(record.library_version)) {
    return problem("library_version", "not of the form major.minor.patch");
  }
  for (int i = 0; i < kSegmentCount; ++i) {
    if (record.units[i]) {
      if (auto p = check_unit(*record.units[i], i)) return p;
    }
  }
  if (record.pose) {
    if (!is_utc_iso8601(record.pose->created_utc)) {
      return problem("pose.created_utc", "not of the form YYYY-MM-DDThh:mm:ssZ");
    }
    const skeleton::SideCalibration &sc = record.pose->calibration;
    if (auto p = check_quaternion(sc.q_world_from_body, "pose.q_world_from_body_wxyz")) return p;
    for (int i = 0; i < kSegmentCount; ++i) {
      if (!sc.unit_calibrated[i]) continue;
      const std::string path = fmt::format("pose.units.{}.q_segment_from_imu_wxyz",
                                           skeleton::segment_name(static_cast<Segment>(i)));
      if (auto p = check_quaternion(sc.q_segment_from_imu[i], path)) return p;
    }
    if (record.pose->measurements) {
      if (auto why = skeleton::validate(*record.pose->measurements)) {
        return problem("pose.body_measurements", *why);
      }
    }
    if (record.pose->geometry) {
      if (auto why = skeleton::validate(*record.pose->geometry)) {
        return problem("pose.hand_geometry", *why);
      }
    }
  }
  return std::nullopt;
}

bool bit_identical(const CalibrationRecord &a, const CalibrationRecord &b) {
  if (a.serial != b.serial || a.side != b.side || a.created_utc != b.created_utc ||
      a.library_version != b.library_version || a.firmware_version != b.firmware_version ||
      a.hardware_id != b.hardware_id || a.factory != b.factory) {
    return false;
  }
  for (int i = 0; i < kSegmentCount; ++i) {
    if (a.units[i].has_value() != b.units[i].has_value()) return false;
    if (a.units[i] && !same_bits(*a.units[i], *b.units[i])) return false;
  }
  if (a.pose.has_value() != b.pose.has_value()) return false;
  if (a.pose) {
    const auto &pa = *a.pose;
    const auto &pb = *b.pose;
    if (pa.created_utc != pb.created_utc ||
        !same_bits(pa.calibration.q_world_from_body, pb.calibration.q_world_from_body)) {
      return false;
    }
    if (pa.measurements.has_value() != pb.measurements.has_value() ||
        pa.geometry.has_value() != pb.geometry.has_value()) {
      return false;
    }
    if (pa.measurements) {
      const skeleton::BodyMeasurements &ma = *pa.measurements;
      const skeleton::BodyMeasurements &mb = *pb.measurements;
      if (!same_bits(ma.hand_length_m, mb.hand_length_m) ||
          !same_bits(ma.hand_width_m, mb.hand_width_m) ||
          !same_bits(ma.forearm_length_m, mb.forearm_length_m) ||
          !same_bits(ma.upper_arm_length_m, mb.upper_arm_length_m) ||
          !same_bits(ma.shoulder_width_m, mb.shoulder_width_m)) {
        return false;
      }
    }
    if (pa.geometry && !skeleton::bit_identical(*pa.geometry, *pb.geometry)) return false;
    for (int i = 0; i < kSegmentCount; ++i) {
      if (pa.calibration.unit_calibrated[i] != pb.calibration.unit_calibrated[i]) return false;
      if (pa.calibration.unit_calibrated[i] &&
          !same_bits(pa.calibration.q_segment_from_imu[i], pb.calibration.q_segment_from_imu[i])) {
        return false;
      }
    }
  }
  return true;
}

std::string utc_iso8601(std::chrono::system_clock::time_point time) {
  const std::time_t t = std::chrono::system_clock::to_time_t(time);
  std::tm tm{};
#if defined(_WIN32)
  gmtime_s(&tm, &t);  // the Windows C library's thread-safe gmtime, arguments swapped
#else
  gmtime_r(&t, &tm);
#endif
  return fmt::format("{:04d}-{:02d}-{:02d}T{:02d}:{:02d}:{:02d}Z", tm.tm_year + 1900, tm.tm_mon + 1,
                     tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec);
}

bool is_utc_iso8601(std::string_view s) {
  // YYYY-MM-DDThh:mm:ssZ
  if (s.size() != 20 || s[4] != '-' || s[7] != '-' || s[10] != 'T' || s[13] != ':' ||
      s[16] != ':' || s[19] != 'Z') {
    return false;
  }
  const std::string_view year = s.substr(0, 4), month = s.substr(5, 2), day = s.substr(8, 2),
                         hour = s.substr(11, 2), minute = s.substr(14, 2), second = s.substr(17, 2);
  for (std::string_view part : {year, month, day, hour, minute, second}) {
    if (!all_digits(part)) return false;
  }
  const int y = to_int(year), mo = to_int(month), d = to_int(day);
  if (mo < 1 || mo > 12 || d < 1) return false;
  static constexpr int kDays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  const bool leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
  const int days_in_month = kDays[mo - 1] + (mo == 2 && leap ? 1 : 0);
  if (d > days_in_month) return false;
  // Second 60: a leap second is a valid UTC time of day.
  return to_int(hour) <= 23 && to_int(minute) <= 59 && to_int(second) <= 60;
}

std::string library_version_string() {
  return fmt::format("{}.{}.{}", GK_VERSION_MAJOR, GK_VERSION_MINOR, GK_VERSION_PATCH);
}

bool is_version_string(std::string_view s) {
  int parts = 0;
  while (true) {
    const std::size_t dot = s.find('.');
    const std::string_view part = s.substr(0, dot);
    if (!all_digits(part) || part.size() > 9) return false;
    ++parts;
    if (dot == std::string_view::npos) break;
    s.remove_prefix(dot + 1);
  }
  return parts == 3;
}

}  // namespace gk::store
