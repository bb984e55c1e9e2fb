// SPDX-License-Identifier: Apache-2.0
#include "store/calibration_blob.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "protocol/gk_calib_blob.h"
#include "protocol/gk_protocol.h"

namespace gk::store {

static_assert(kMaxSerialLength == GK_PROTO_SERIAL_MAX, "serial length follows the wire format");
static_assert(skeleton::kSegmentCount == GK_PROTO_MAX_UNITS, "one unit per segment");
// The bytes are the codec's (protocol/gk_calib_blob.h, compiled by the firmware too): this file
// maps its C records to CalibrationRecord and words its refusals. One layout, one set of limits
// (tests/store/calib_blob_c_test.cpp checks every written blob against gk_calib_blob_check).
static_assert(kBlobMagic == GK_CALIB_BLOB_MAGIC &&
                  kBlobVersionMajor == GK_CALIB_BLOB_VERSION_MAJOR &&
                  kBlobVersionMinor == GK_CALIB_BLOB_VERSION_MINOR &&
                  kBlobHeaderBytes == GK_CALIB_BLOB_HEADER_BYTES,
              "the C reader's header is this header");
static_assert(skeleton::kSegmentCount == GK_CALIB_BLOB_MAX_UNITS &&
                  kMaxSerialLength == GK_CALIB_BLOB_SERIAL_MAX,
              "the C reader's unit count and serial length");
static_assert(PlausibilityLimits::kMinAccelGyroGain == GK_CALIB_BLOB_MIN_ACCEL_GYRO_GAIN &&
                  PlausibilityLimits::kMaxAccelGyroGain == GK_CALIB_BLOB_MAX_ACCEL_GYRO_GAIN &&
                  PlausibilityLimits::kMinMagGain == GK_CALIB_BLOB_MIN_MAG_GAIN &&
                  PlausibilityLimits::kMaxMagGain == GK_CALIB_BLOB_MAX_MAG_GAIN &&
                  PlausibilityLimits::kMaxAccelBias_m_s2 == GK_CALIB_BLOB_MAX_ACCEL_BIAS_M_S2 &&
                  PlausibilityLimits::kMaxGyroBias_rad_s == GK_CALIB_BLOB_MAX_GYRO_BIAS_RAD_S &&
                  PlausibilityLimits::kMaxMagBias_uT == GK_CALIB_BLOB_MAX_MAG_BIAS_UT &&
                  PlausibilityLimits::kMaxFieldNorm_uT == GK_CALIB_BLOB_MAX_FIELD_NORM_UT,
              "the C reader refuses what validate() refuses");

namespace {

using skeleton::kSegmentCount;
using skeleton::Segment;

// Longest "major.minor.patch" that is_version_string accepts: three 9-digit numbers.
constexpr std::size_t kMaxVersionLength = 29;

// Per present unit: ranges (gyro u8, accel u8, asa u8[3]), three corrections of 9 + 3 float32,
// the field norm, five quality float32, accepted u8 and the reason's length u8.
constexpr std::size_t kUnitFixedBytes = 5 + 3 * 12 * 4 + 4 + 5 * 4 + 1 + 1;
static_assert(kUnitFixedBytes == GK_CALIB_BLOB_UNIT_FIXED_BYTES, "the C reader's unit record");
// Pose: created i64, q_world_from_body f32[4], calibrated mask u32, per calibrated unit f32[4].
constexpr std::size_t kPoseFixedBytes = 8 + 16 + 4;
// Body before the units: side, serial (u8 length + text), created i64, two versions (u8 length
// + text), hardware id u32, unit mask u32.
constexpr std::size_t kPrefixMaxBytes =
    1 + 1 + kMaxSerialLength + 8 + 2 * (1 + kMaxVersionLength) + 4 + 4;
static_assert(kBlobHeaderBytes + kPrefixMaxBytes + kSegmentCount * kUnitFixedBytes + 1 +
                      kPoseFixedBytes + kSegmentCount * 16 ==
                  kMaxBlobBytesWithoutReasons,
              "kMaxBlobBytesWithoutReasons follows the layout");
static_assert(kMaxBlobBytesWithoutReasons < kDefaultBlobCapacityBytes,
              "a full record fits the firmware's store");

// ---- dates ----------------------------------------------------------------------------------
// Days since 1970-01-01 of a proleptic Gregorian date and back (the civil-from-days algorithm of
// H. Hinnant's "chrono-compatible low-level date algorithms"): no time_t, so every year
// 0000..9999 works on every platform.

std::int64_t days_from_civil(std::int64_t y, unsigned m, unsigned d) {
  y -= m <= 2 ? 1 : 0;
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const auto yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m > 2 ? m - 3 : m + 9) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<std::int64_t>(doe) - 719468;
}

struct Civil {
  std::int64_t year;
  unsigned month;
  unsigned day;
};

Civil civil_from_days(std::int64_t z) {
  z += 719468;
  const std::int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const auto doe = static_cast<unsigned>(z - era * 146097);
  const unsigned yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const unsigned doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const unsigned mp = (5 * doy + 2) / 153;
  const unsigned d = doy - (153 * mp + 2) / 5 + 1;
  const unsigned m = mp < 10 ? mp + 3 : mp - 9;
  return {static_cast<std::int64_t>(yoe) + era * 400 + (m <= 2 ? 1 : 0), m, d};
}

const std::int64_t kMinUnixSeconds = days_from_civil(0, 1, 1) * 86400;
const std::int64_t kMaxUnixSeconds = days_from_civil(9999, 12, 31) * 86400 + 86399;

unsigned digits(std::string_view s) {
  unsigned v = 0;
  for (char ch : s) v = v * 10 + static_cast<unsigned>(ch - '0');
  return v;
}

// ---- UTF-8 ----------------------------------------------------------------------------------

// Well-formed UTF-8 (RFC 3629: no overlong forms, no surrogates, nothing above U+10FFFF), as the
// JSON file needs: a reason read from the device is saved into it later.
bool is_utf8(std::string_view s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const auto b0 = static_cast<unsigned char>(s[i]);
    std::size_t n = 0;
    std::uint32_t cp = 0;
    if (b0 < 0x80) {
      ++i;
      continue;
    } else if ((b0 & 0xE0) == 0xC0) {
      n = 1;
      cp = b0 & 0x1Fu;
    } else if ((b0 & 0xF0) == 0xE0) {
      n = 2;
      cp = b0 & 0x0Fu;
    } else if ((b0 & 0xF8) == 0xF0) {
      n = 3;
      cp = b0 & 0x07u;
    } else {
      return false;
    }
    if (i + n >= s.size()) return false;  // the sequence runs past the end
    for (std::size_t k = 1; k <= n; ++k) {
      const auto b = static_cast<unsigned char>(s[i + k]);
      if ((b & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (b & 0x3Fu);
    }
    static constexpr std::uint32_t kMinOfLength[4] = {0, 0x80, 0x800, 0x10000};
    if (cp < kMinOfLength[n] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += n + 1;
  }
  return true;
}

// The longest prefix of @p s of at most @p max_bytes that ends on a character boundary, with
// "..." when something was cut (and there is room for it).
std::string shorten_utf8(const std::string &s, std::size_t max_bytes) {
  if (s.size() <= max_bytes) return s;
  const bool dots = max_bytes >= 4;
  std::size_t keep = dots ? max_bytes - 3 : max_bytes;
  while (keep > 0 && (static_cast<unsigned char>(s[keep]) & 0xC0) == 0x80) --keep;
  return s.substr(0, keep) + (dots ? "..." : "");
}

// ---- the C records and the store's types ------------------------------------------------------
// The bytes are the codec's (protocol/gk_calib_blob.h: gk_calib_blob_encode and the body reader);
// here only the mapping to CalibrationRecord and the wording of refusals.

// Thrown inside decode_blob only; caught there and turned into a BlobError.
struct Refusal {
  BlobErrorCode code;
  std::string message;
};

[[noreturn]] void refuse(BlobErrorCode code, std::string message) {
  throw Refusal{code, "calibration blob: " + std::move(message)};
}

std::string blob_unit_path(int index) {
  return fmt::format("units.{}", skeleton::segment_name(static_cast<Segment>(index)));
}

// The float32 the codec stores for @p v. A finite double beyond float's range has no float value
// (the cast would be undefined behaviour): it is stored as infinity, which the read-back check
// then refuses.
float to_f32(double v) {
  constexpr double kMax = std::numeric_limits<float>::max();
  return std::abs(v) <= kMax ? static_cast<float>(v)
                             : (v > 0 ? std::numeric_limits<float>::infinity()
                                      : -std::numeric_limits<float>::infinity());
}

gk_calib_blob_text c_text(std::string_view s) {  // callers bound the length (validate())
  return {s.data(), static_cast<std::uint32_t>(s.size())};
}

std::string from_c_text(const gk_calib_blob_text &t) { return std::string(t.chars, t.length); }

gk_calib_blob_correction to_c_correction(const calibration::SensorCorrection &c) {
  gk_calib_blob_correction out{};
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) {
      out.correction[3 * r + k] = to_f32(c.correction(r, k));  // row-major
    }
    out.bias[r] = to_f32(c.bias(r));
  }
  return out;
}

calibration::SensorCorrection from_c_correction(const gk_calib_blob_correction &c) {
  calibration::SensorCorrection out;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) out.correction(r, k) = static_cast<double>(c.correction[3 * r + k]);
    out.bias(r) = static_cast<double>(c.bias[r]);
  }
  return out;
}

gk_calib_blob_unit to_c_unit(const UnitRecord &u) {
  const calibration::UnitCalibration &c = u.calibration;
  const UnitQuality &q = u.quality;
  gk_calib_blob_unit out{};
  out.gyro_range = static_cast<std::uint8_t>(c.ranges.gyro);
  out.accel_range = static_cast<std::uint8_t>(c.ranges.accel);
  for (int k = 0; k < 3; ++k) out.mag_asa[k] = c.ranges.mag_asa[static_cast<std::size_t>(k)];
  out.accel = to_c_correction(c.accel);
  out.gyro = to_c_correction(c.gyro);
  out.mag = to_c_correction(c.mag);
  out.mag_field_norm_uT = to_f32(c.mag_field_norm_uT);
  out.quality[0] = to_f32(q.accel_residual_rms_fraction);
  out.quality[1] = to_f32(q.mag_residual_rms_fraction);
  out.quality[2] = to_f32(q.accel_coverage_fraction);
  out.quality[3] = to_f32(q.mag_coverage_fraction);
  out.quality[4] = to_f32(q.gyro_bias_norm_rad_s);
  out.accepted = q.accepted ? 1 : 0;
  return out;
}

// The names of gk_calib_blob_unit.quality[] in the record (calibration_record.hpp UnitQuality).
constexpr std::array<std::string_view, 5> kQualityNames = {
    "accel_residual_rms_fraction", "mag_residual_rms_fraction", "accel_coverage_fraction",
    "mag_coverage_fraction", "gyro_bias_norm_rad_s"};

UnitRecord from_c_unit(const gk_calib_blob_unit &cu, std::string reason) {
  UnitRecord u;
  calibration::UnitCalibration &c = u.calibration;
  // Out-of-range codes are left for validate() to name (it knows the allowed values).
  c.ranges.gyro = static_cast<calibration::GyroRange>(cu.gyro_range);
  c.ranges.accel = static_cast<calibration::AccelRange>(cu.accel_range);
  for (int k = 0; k < 3; ++k) c.ranges.mag_asa[static_cast<std::size_t>(k)] = cu.mag_asa[k];
  c.accel = from_c_correction(cu.accel);
  c.gyro = from_c_correction(cu.gyro);
  c.mag = from_c_correction(cu.mag);
  c.mag_field_norm_uT = static_cast<double>(cu.mag_field_norm_uT);
  UnitQuality &q = u.quality;
  q.accel_residual_rms_fraction = static_cast<double>(cu.quality[0]);
  q.mag_residual_rms_fraction = static_cast<double>(cu.quality[1]);
  q.accel_coverage_fraction = static_cast<double>(cu.quality[2]);
  q.mag_coverage_fraction = static_cast<double>(cu.quality[3]);
  q.gyro_bias_norm_rad_s = static_cast<double>(cu.quality[4]);
  q.accepted = cu.accepted == 1;
  q.reason = std::move(reason);
  return u;
}

// Normalised in double first, so that only the float32 rounding (norm error < 1.2e-7) is between
// the stored quaternion and a unit one: validate()'s 1e-6 holds after decoding.
void to_c_quaternion(const Eigen::Quaterniond &q, float out_wxyz[4]) {
  const Eigen::Quaterniond n = q.normalized();
  out_wxyz[0] = to_f32(n.w());
  out_wxyz[1] = to_f32(n.x());
  out_wxyz[2] = to_f32(n.y());
  out_wxyz[3] = to_f32(n.z());
}

Eigen::Quaterniond from_c_quaternion(const float q_wxyz[4]) {
  return Eigen::Quaterniond(static_cast<double>(q_wxyz[0]), static_cast<double>(q_wxyz[1]),
                            static_cast<double>(q_wxyz[2]), static_cast<double>(q_wxyz[3]));
}

// The record path of the field the codec's reader refused (gk_calib_blob_reader.field).
std::string field_path(const gk_calib_blob_reader &rd) {
  const std::string unit = rd.unit >= 0 ? blob_unit_path(rd.unit) : std::string("units.?");
  switch (rd.field) {
    case GK_CALIB_BLOB_FIELD_SIDE:
      return "device.side";
    case GK_CALIB_BLOB_FIELD_SERIAL:
      return "device.serial";
    case GK_CALIB_BLOB_FIELD_CREATED:
      return "created_utc";
    case GK_CALIB_BLOB_FIELD_LIBRARY_VERSION:
      return "library_version";
    case GK_CALIB_BLOB_FIELD_FIRMWARE_VERSION:
      return "device.firmware_version";
    case GK_CALIB_BLOB_FIELD_HARDWARE_ID:
      return "device.hardware_id";
    case GK_CALIB_BLOB_FIELD_UNIT_MASK:
      return "unit_mask";
    case GK_CALIB_BLOB_FIELD_GYRO_RANGE:
      return unit + ".ranges.gyro";
    case GK_CALIB_BLOB_FIELD_ACCEL_RANGE:
      return unit + ".ranges.accel";
    case GK_CALIB_BLOB_FIELD_MAG_ASA:
      return unit + ".ranges.mag_asa";
    case GK_CALIB_BLOB_FIELD_CORRECTION:
      return fmt::format("{}.{}.correction", unit, gk_calib_blob_sensor_name(rd.sensor));
    case GK_CALIB_BLOB_FIELD_BIAS:
      return fmt::format("{}.{}.bias", unit, gk_calib_blob_sensor_name(rd.sensor));
    case GK_CALIB_BLOB_FIELD_FIELD_NORM:
      return unit + ".mag.field_norm_uT";
    case GK_CALIB_BLOB_FIELD_QUALITY:
      return fmt::format("{}.quality.{}", unit,
                         rd.value < kQualityNames.size() ? kQualityNames[rd.value] : "?");
    case GK_CALIB_BLOB_FIELD_ACCEPTED:
      return unit + ".quality.accepted";
    case GK_CALIB_BLOB_FIELD_REASON:
      return unit + ".quality.reason";
    case GK_CALIB_BLOB_FIELD_POSE_PRESENT:
      return "pose_present";
    case GK_CALIB_BLOB_FIELD_POSE_CREATED:
      return "pose.created_utc";
    case GK_CALIB_BLOB_FIELD_POSE_Q_WORLD_FROM_BODY:
      return "pose.q_world_from_body_wxyz";
    case GK_CALIB_BLOB_FIELD_POSE_UNIT_MASK:
      return "pose.unit_mask";
    case GK_CALIB_BLOB_FIELD_POSE_Q_SEGMENT_FROM_IMU:
      return fmt::format("pose.units.{}.q_segment_from_imu_wxyz",
                         skeleton::segment_name(static_cast<Segment>(rd.unit)));
    case GK_CALIB_BLOB_FIELD_TRAILING:
    case GK_CALIB_BLOB_FIELD_NONE:
    case GK_CALIB_BLOB_FIELD_MAX_ENUM:
      break;
  }
  return "body";
}

// Refuses (Malformed) when the codec's reader did: its field, value and byte counts worded for
// the user (the bytes themselves are never quoted).
void check_read(gk_calib_blob_status status, const gk_calib_blob_reader &rd) {
  if (status == GK_CALIB_BLOB_OK) return;
  const std::string field = field_path(rd);
  if (rd.needed > 0) {
    refuse(BlobErrorCode::Malformed,
           fmt::format("{}: the body ends inside this field ({} bytes left, {} needed)", field,
                       rd.left, rd.needed));
  }
  switch (rd.field) {
    case GK_CALIB_BLOB_FIELD_SIDE:
      refuse(BlobErrorCode::Malformed,
             fmt::format("device.side: {} is neither 0 (left) nor 1 (right)", rd.value));
    case GK_CALIB_BLOB_FIELD_SERIAL:
      refuse(BlobErrorCode::Malformed,
             fmt::format("device.serial: length {} is not 1..{}", rd.value, kMaxSerialLength));
    case GK_CALIB_BLOB_FIELD_UNIT_MASK:
    case GK_CALIB_BLOB_FIELD_POSE_UNIT_MASK:
      refuse(BlobErrorCode::Malformed, fmt::format("{}: 0x{:08x} has bits above unit {}", field,
                                                   rd.value, kSegmentCount - 1));
    case GK_CALIB_BLOB_FIELD_ACCEPTED:
    case GK_CALIB_BLOB_FIELD_POSE_PRESENT:
      refuse(BlobErrorCode::Malformed, fmt::format("{}: {} is neither 0 nor 1", field, rd.value));
    case GK_CALIB_BLOB_FIELD_TRAILING:
      refuse(BlobErrorCode::Malformed, fmt::format("{} bytes after the last field of format {}.{}",
                                                   rd.value, kBlobVersionMajor, kBlobVersionMinor));
    default:
      refuse(BlobErrorCode::Malformed,
             fmt::format("{}: {}", field, gk_calib_blob_status_text(status)));
  }
}

std::string utc_text(std::string_view field, std::int64_t t) {
  const std::optional<std::string> text = utc_from_unix_seconds(t);
  if (!text) {
    refuse(BlobErrorCode::Malformed,
           fmt::format("{}: {} s since 1970 is outside the years 0000..9999", field, t));
  }
  return *text;
}

// The body of a blob whose header @p h the codec accepted, read with the codec's reader.
CalibrationRecord parse_body(std::span<const std::uint8_t> blob, const gk_calib_blob_header &h,
                             const std::optional<DeviceIdentity> &expected) {
  gk_calib_blob_reader rd;
  gk_calib_blob_reader_init(&rd, blob.data(), &h);
  CalibrationRecord r;
  std::uint8_t side = 0;
  gk_calib_blob_text serial{};
  check_read(gk_calib_blob_read_device(&rd, &side, &serial, nullptr), rd);
  r.side = static_cast<skeleton::Side>(side);
  r.serial = from_c_text(serial);
  if (expected && (expected->serial != r.serial || expected->side != r.side)) {
    refuse(BlobErrorCode::OtherDevice,
           fmt::format("it belongs to the {} glove of serial number {}, not to the {} glove of "
                       "serial number {}",
                       skeleton::side_name(r.side), quoted_for_message(r.serial),
                       skeleton::side_name(expected->side), quoted_for_message(expected->serial)));
  }
  gk_calib_blob_origin origin{};
  check_read(gk_calib_blob_read_origin(&rd, &origin, nullptr), rd);
  r.created_utc = utc_text("created_utc", origin.created_unix_s);
  r.library_version = from_c_text(origin.library_version);
  r.firmware_version = from_c_text(origin.firmware_version);
  r.hardware_id = origin.hardware_id;
  for (int i = 0; i < kSegmentCount; ++i) {
    if ((origin.unit_mask & (1u << i)) == 0) continue;
    gk_calib_blob_unit cu{};
    gk_calib_blob_text reason{};
    check_read(gk_calib_blob_read_unit_record(&rd, static_cast<unsigned>(i), &cu, &reason, nullptr),
               rd);
    if (!is_utf8(std::string_view(reason.chars, reason.length))) {
      refuse(BlobErrorCode::Malformed,
             fmt::format("{}.quality.reason: {} bytes that are not UTF-8 text", blob_unit_path(i),
                         reason.length));
    }
    r.units[static_cast<std::size_t>(i)] = from_c_unit(cu, from_c_text(reason));
  }
  std::uint8_t pose_present = 0;
  gk_calib_blob_pose pose{};
  check_read(gk_calib_blob_read_pose_head(&rd, &pose_present, &pose, nullptr), rd);
  if (pose_present) {
    PoseRecord p;
    p.created_utc = utc_text("pose.created_utc", pose.created_unix_s);
    skeleton::SideCalibration &sc = p.calibration;
    sc.q_world_from_body = from_c_quaternion(pose.q_world_from_body_wxyz);
    for (int i = 0; i < kSegmentCount; ++i) {
      const auto s = static_cast<std::size_t>(i);
      sc.unit_calibrated[s] = (pose.unit_mask & (1u << i)) != 0;
      if (sc.unit_calibrated[s]) {
        check_read(gk_calib_blob_read_pose_unit(&rd, static_cast<unsigned>(i),
                                                pose.q_segment_from_imu_wxyz[s], nullptr),
                   rd);
        sc.q_segment_from_imu[s] = from_c_quaternion(pose.q_segment_from_imu_wxyz[s]);
      } else {
        sc.q_segment_from_imu[s] = Eigen::Quaterniond::Identity();  // not stored, as in the JSON
      }
    }
    r.pose = std::move(p);
  }
  check_read(gk_calib_blob_read_end(&rd, nullptr), rd);
  return r;
}
}  // namespace

std::string_view blob_error_code_name(BlobErrorCode code) {
  switch (code) {
    case BlobErrorCode::Truncated:
      return "Truncated";
    case BlobErrorCode::BadMagic:
      return "BadMagic";
    case BlobErrorCode::BadLength:
      return "BadLength";
    case BlobErrorCode::BadCrc:
      return "BadCrc";
    case BlobErrorCode::NewerVersion:
      return "NewerVersion";
    case BlobErrorCode::Malformed:
      return "Malformed";
    case BlobErrorCode::OtherDevice:
      return "OtherDevice";
    case BlobErrorCode::Invalid:
      return "Invalid";
    case BlobErrorCode::TooLarge:
      return "TooLarge";
  }
  return "Unknown";
}

StoreErrorCode to_store_error_code(BlobErrorCode code) {
  switch (code) {
    case BlobErrorCode::NewerVersion:
      return StoreErrorCode::VersionMismatch;
    case BlobErrorCode::OtherDevice:
      return StoreErrorCode::OtherDevice;
    case BlobErrorCode::TooLarge:
      return StoreErrorCode::Invalid;
    default:
      return StoreErrorCode::Corrupt;
  }
}

std::optional<std::int64_t> unix_seconds_from_utc(std::string_view text) {
  if (!is_utc_iso8601(text)) return std::nullopt;
  const std::int64_t days = days_from_civil(digits(text.substr(0, 4)), digits(text.substr(5, 2)),
                                            digits(text.substr(8, 2)));
  return days * 86400 + digits(text.substr(11, 2)) * 3600 + digits(text.substr(14, 2)) * 60 +
         digits(text.substr(17, 2));
}

std::optional<std::string> utc_from_unix_seconds(std::int64_t t) {
  if (t < kMinUnixSeconds || t > kMaxUnixSeconds) return std::nullopt;
  // Floor division: times before 1970 are negative.
  const std::int64_t days = t >= 0 ? t / 86400 : -((-t + 86399) / 86400);
  const std::int64_t sod = t - days * 86400;
  const Civil c = civil_from_days(days);
  return fmt::format("{:04d}-{:02d}-{:02d}T{:02d}:{:02d}:{:02d}Z", c.year, c.month, c.day,
                     sod / 3600, sod / 60 % 60, sod % 60);
}

std::optional<std::vector<std::uint8_t>> encode_blob(const CalibrationRecord &record,
                                                     BlobError &error, std::size_t capacity_bytes) {
  if (const std::optional<RecordProblem> p = validate(record)) {
    error = {
        BlobErrorCode::Invalid,
        fmt::format("calibration blob: the record is not valid: {}: {}", p->json_path, p->problem)};
    return std::nullopt;
  }
  // validate() has checked the serial, versions and dates; the reasons are free text.
  for (int i = 0; i < kSegmentCount; ++i) {
    const auto &u = record.units[static_cast<std::size_t>(i)];
    if (u && !is_utf8(u->quality.reason)) {
      error = {BlobErrorCode::Invalid,
               fmt::format("calibration blob: the record is not valid: {}.quality.reason: not "
                           "UTF-8 text",
                           blob_unit_path(i))};
      return std::nullopt;
    }
  }

  // Size without reasons, then the longest reason length that fits (the same cap for all: no
  // unit's explanation is dropped to keep another's whole).
  std::size_t fixed = kBlobHeaderBytes + 1 + 1 + record.serial.size() + 8 + 1 +
                      record.library_version.size() + 1 + record.firmware_version.size() + 4 + 4 +
                      1;
  std::size_t reasons = 0;
  for (const auto &u : record.units) {
    if (!u) continue;
    fixed += kUnitFixedBytes;
    reasons += std::min(u->quality.reason.size(), kMaxBlobReasonBytes);
  }
  if (record.pose) {
    fixed += kPoseFixedBytes;
    for (bool calibrated : record.pose->calibration.unit_calibrated) fixed += calibrated ? 16 : 0;
  }
  if (fixed > capacity_bytes) {
    error = {BlobErrorCode::TooLarge,
             fmt::format("calibration blob: the record needs {} bytes, the device stores {}", fixed,
                         capacity_bytes)};
    return std::nullopt;
  }
  std::size_t reason_cap = kMaxBlobReasonBytes;
  if (fixed + reasons > capacity_bytes) {
    const std::size_t budget = capacity_bytes - fixed;
    const auto total_at = [&](std::size_t cap) {
      std::size_t sum = 0;
      for (const auto &u : record.units) {
        if (u) sum += std::min(u->quality.reason.size(), cap);
      }
      return sum;
    };
    std::size_t lo = 0, hi = kMaxBlobReasonBytes;  // total_at(lo) <= budget < total_at(hi)
    while (hi - lo > 1) {
      const std::size_t mid = (lo + hi) / 2;
      (total_at(mid) <= budget ? lo : hi) = mid;
    }
    reason_cap = lo;
  }

  // The C records of the codec (gk_calib_blob_encode writes the bytes).
  std::array<gk_calib_blob_unit, kSegmentCount> units{};
  std::array<std::string, kSegmentCount> reason_texts;
  gk_calib_blob_contents contents{};
  contents.flags = record.factory ? GK_CALIB_BLOB_FLAG_FACTORY : 0u;
  contents.side = static_cast<std::uint8_t>(record.side);
  contents.serial = c_text(record.serial);
  contents.created_unix_s = *unix_seconds_from_utc(record.created_utc);
  contents.library_version = c_text(record.library_version);
  contents.firmware_version = c_text(record.firmware_version);
  contents.hardware_id = record.hardware_id;
  for (int i = 0; i < kSegmentCount; ++i) {
    const auto s = static_cast<std::size_t>(i);
    if (!record.units[s]) continue;
    units[s] = to_c_unit(*record.units[s]);
    reason_texts[s] = shorten_utf8(record.units[s]->quality.reason, reason_cap);
    contents.units[s] = &units[s];
    contents.reasons[s] = c_text(reason_texts[s]);
  }
  gk_calib_blob_pose pose{};
  if (record.pose) {
    const skeleton::SideCalibration &sc = record.pose->calibration;
    pose.created_unix_s = *unix_seconds_from_utc(record.pose->created_utc);
    to_c_quaternion(sc.q_world_from_body, pose.q_world_from_body_wxyz);
    for (int i = 0; i < kSegmentCount; ++i) {
      const auto s = static_cast<std::size_t>(i);
      if (!sc.unit_calibrated[s]) continue;
      pose.unit_mask |= 1u << i;
      to_c_quaternion(sc.q_segment_from_imu[s], pose.q_segment_from_imu_wxyz[s]);
    }
    contents.pose = &pose;
  }
  std::vector<std::uint8_t> out(capacity_bytes);
  const std::size_t n = gk_calib_blob_encode(out.data(), out.size(), &contents);
  if (n == 0) {  // the sizes above say it fits; a text validate() let through may not
    error = {BlobErrorCode::TooLarge,
             fmt::format("calibration blob: the record does not fit the blob format in {} bytes",
                         capacity_bytes)};
    return std::nullopt;
  }
  out.resize(n);

  // A value at a plausibility limit may cross it in the float32 rounding: what cannot be read
  // back is not written.
  BlobError check;
  if (!decode_blob(out, check, DeviceIdentity{record.serial, record.side})) {
    error = {BlobErrorCode::Invalid,
             fmt::format("calibration blob: the record does not survive float32 rounding: {}",
                         check.message)};
    return std::nullopt;
  }
  return out;
}

std::optional<CalibrationRecord> decode_blob(std::span<const std::uint8_t> bytes, BlobError &error,
                                             const std::optional<DeviceIdentity> &expected) {
  try {
    // The header, its length and CRC-32C: the codec's check (protocol/gk_calib_blob.h, the one
    // the firmware runs), worded here for the user.
    gk_calib_blob_header h{};
    switch (gk_calib_blob_check_header(bytes.data(), bytes.size(), &h, nullptr)) {
      case GK_CALIB_BLOB_OK:
        break;
      case GK_CALIB_BLOB_TRUNCATED:
        if (bytes.size() < kBlobHeaderBytes) {
          refuse(BlobErrorCode::Truncated, fmt::format("{} bytes, shorter than the {}-byte header",
                                                       bytes.size(), kBlobHeaderBytes));
        }
        refuse(BlobErrorCode::Truncated,
               fmt::format("the header says {} bytes, only {} are there", h.length, bytes.size()));
      case GK_CALIB_BLOB_BAD_MAGIC:
        refuse(BlobErrorCode::BadMagic,
               fmt::format("magic 0x{:08x} is not \"GKCL\" (0x{:08x}): not a GloveKit calibration "
                           "blob",
                           h.magic, kBlobMagic));
      case GK_CALIB_BLOB_BAD_VERSION:
        if (h.version_major > kBlobVersionMajor) {
          refuse(BlobErrorCode::NewerVersion,
                 fmt::format("format version {}.{} is from a newer GloveKit (this one, {}, reads "
                             "{}.x)",
                             h.version_major, h.version_minor, library_version_string(),
                             kBlobVersionMajor));
        }
        refuse(BlobErrorCode::Malformed,
               fmt::format("format version {}.{} was never written (the first is 1.0)",
                           h.version_major, h.version_minor));
      case GK_CALIB_BLOB_BAD_LENGTH:
        if (h.length < kBlobHeaderBytes) {
          refuse(BlobErrorCode::BadLength,
                 fmt::format("the header's length {} is shorter than the header", h.length));
        }
        refuse(BlobErrorCode::BadLength,
               fmt::format("the header says {} bytes, but {} were stored", h.length, bytes.size()));
      case GK_CALIB_BLOB_BAD_CRC:
        refuse(BlobErrorCode::BadCrc,
               fmt::format("CRC-32C 0x{:08x} does not match the content's 0x{:08x} (the bytes were "
                           "damaged)",
                           h.stored_crc, h.crc));
      default:  // the header check returns no other status
        refuse(BlobErrorCode::Malformed, "the header check failed");
    }
    CalibrationRecord record = parse_body(bytes, h, expected);
    // Flag bits this library does not know are ignored (a newer writer's).
    record.factory = (h.flags & GK_CALIB_BLOB_FLAG_FACTORY) != 0;
    if (const std::optional<RecordProblem> p = validate(record)) {
      refuse(BlobErrorCode::Invalid, fmt::format("{}: {}", p->json_path, p->problem));
    }
    return record;
  } catch (Refusal &r) {
    error = {r.code, std::move(r.message)};
    return std::nullopt;
  }
}

}  // namespace gk::store
