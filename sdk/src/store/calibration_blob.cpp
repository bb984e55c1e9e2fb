#include "store/calibration_blob.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include "protocol/gk_calib_blob.h"
#include "protocol/gk_protocol.h"

namespace gk::store {

static_assert(kMaxSerialLength == GK_PROTO_SERIAL_MAX, "serial length follows the wire format");
static_assert(skeleton::kSegmentCount == GK_PROTO_MAX_UNITS, "one unit per segment");
// The C reader of the unit records (gk_calib_blob.h, compiled by the firmware too) reads what
// this file writes: one layout, one set of limits (tests/store/calib_blob_c_test.cpp checks
// every written blob against it).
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

// Header field offsets (docs/formats.md "Calibration blob (device copy)").
// (Decoding reads the header with the codec's gk_calib_blob_check_header().)
constexpr std::size_t kOffLength = 8;
constexpr std::size_t kOffCrc = 12;

// Longest "major.minor.patch" that is_version_string accepts: three 9-digit numbers.
constexpr std::size_t kMaxVersionLength = 29;
constexpr std::uint32_t kUnitMaskAll = (1u << kSegmentCount) - 1u;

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

// ---- bytes ----------------------------------------------------------------------------------

void put_u32_at(std::vector<std::uint8_t> &out, std::size_t at, std::uint32_t v) {
  for (int k = 0; k < 4; ++k)
    out[at + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(v >> (8 * k));
}

std::uint32_t get_u32_at(std::span<const std::uint8_t> in, std::size_t at) {
  return static_cast<std::uint32_t>(in[at]) | (static_cast<std::uint32_t>(in[at + 1]) << 8) |
         (static_cast<std::uint32_t>(in[at + 2]) << 16) |
         (static_cast<std::uint32_t>(in[at + 3]) << 24);
}

// CRC-32C over every byte of the blob but the CRC field itself.
std::uint32_t blob_crc(std::span<const std::uint8_t> blob) {
  const std::uint32_t head = gk_proto_crc32c(0, blob.data(), kOffCrc);
  return gk_proto_crc32c(head, blob.data() + kBlobHeaderBytes, blob.size() - kBlobHeaderBytes);
}

class Writer {
 public:
  explicit Writer(std::vector<std::uint8_t> &out) : out_(out) {}
  void u8(std::uint8_t v) { out_.push_back(v); }
  void u16(std::uint16_t v) {
    u8(static_cast<std::uint8_t>(v));
    u8(static_cast<std::uint8_t>(v >> 8));
  }
  void u32(std::uint32_t v) {
    for (int k = 0; k < 4; ++k) u8(static_cast<std::uint8_t>(v >> (8 * k)));
  }
  void i64(std::int64_t v) {
    const auto u = static_cast<std::uint64_t>(v);
    for (int k = 0; k < 8; ++k) u8(static_cast<std::uint8_t>(u >> (8 * k)));
  }
  void f32(double v) {
    // A finite double beyond float's range has no float value (the cast would be undefined
    // behaviour): it is stored as infinity, which the read-back check then refuses.
    constexpr double kMax = std::numeric_limits<float>::max();
    const float f = std::abs(v) <= kMax ? static_cast<float>(v)
                                        : (v > 0 ? std::numeric_limits<float>::infinity()
                                                 : -std::numeric_limits<float>::infinity());
    u32(std::bit_cast<std::uint32_t>(f));
  }
  void text(std::string_view s) {  // callers bound the length to 255
    u8(static_cast<std::uint8_t>(s.size()));
    out_.insert(out_.end(), s.begin(), s.end());
  }

 private:
  std::vector<std::uint8_t> &out_;
};

// Thrown inside decode_blob only; caught there and turned into a BlobError.
struct Refusal {
  BlobErrorCode code;
  std::string message;
};

[[noreturn]] void refuse(BlobErrorCode code, std::string message) {
  throw Refusal{code, "calibration blob: " + std::move(message)};
}

class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> body) : in_(body) {}
  std::size_t left() const { return in_.size() - pos_; }

  std::uint8_t u8(std::string_view field) {
    need(1, field);
    return in_[pos_++];
  }
  std::uint32_t u32(std::string_view field) {
    need(4, field);
    const std::uint32_t v = get_u32_at(in_, pos_);
    pos_ += 4;
    return v;
  }
  std::int64_t i64(std::string_view field) {
    need(8, field);
    std::uint64_t u = 0;
    for (std::size_t k = 0; k < 8; ++k) u |= static_cast<std::uint64_t>(in_[pos_ + k]) << (8 * k);
    pos_ += 8;
    return static_cast<std::int64_t>(u);
  }
  double f32(std::string_view field) {
    return static_cast<double>(std::bit_cast<float>(u32(field)));
  }
  std::string text(std::string_view field) {
    const std::size_t n = u8(field);
    need(n, field);
    std::string s(reinterpret_cast<const char *>(in_.data() + pos_), n);
    pos_ += n;
    return s;
  }
  bool flag(std::string_view field) {
    const std::uint8_t v = u8(field);
    if (v > 1) refuse(BlobErrorCode::Malformed, fmt::format("{}: {} is neither 0 nor 1", field, v));
    return v == 1;
  }

 private:
  void need(std::size_t n, std::string_view field) const {
    if (left() < n) {
      refuse(BlobErrorCode::Malformed,
             fmt::format("{}: the body ends inside this field ({} bytes left, {} needed)", field,
                         left(), n));
    }
  }
  std::span<const std::uint8_t> in_;
  std::size_t pos_ = 0;
};

std::string unit_path(int index) {
  return fmt::format("units.{}", skeleton::segment_name(static_cast<Segment>(index)));
}

void put_correction(Writer &w, const calibration::SensorCorrection &c) {
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) w.f32(c.correction(r, k));  // row-major
  }
  for (int r = 0; r < 3; ++r) w.f32(c.bias(r));
}

calibration::SensorCorrection get_correction(Reader &rd, const std::string &path) {
  calibration::SensorCorrection c;
  const std::string field = path + ".correction";
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) c.correction(r, k) = rd.f32(field);
  }
  const std::string bias = path + ".bias";
  for (int r = 0; r < 3; ++r) c.bias(r) = rd.f32(bias);
  return c;
}

void put_quaternion(Writer &w, const Eigen::Quaterniond &q) {
  // Normalised in double first, so that only the float32 rounding (norm error < 1.2e-7) is
  // between the stored quaternion and a unit one: validate()'s 1e-6 holds after decoding.
  const Eigen::Quaterniond n = q.normalized();
  w.f32(n.w());
  w.f32(n.x());
  w.f32(n.y());
  w.f32(n.z());
}

Eigen::Quaterniond get_quaternion(Reader &rd, const std::string &field) {
  const double qw = rd.f32(field), qx = rd.f32(field), qy = rd.f32(field), qz = rd.f32(field);
  return Eigen::Quaterniond(qw, qx, qy, qz);
}

std::int64_t get_time(Reader &rd, std::string_view field, std::string &utc) {
  const std::int64_t t = rd.i64(field);
  const std::optional<std::string> text = utc_from_unix_seconds(t);
  if (!text) {
    refuse(BlobErrorCode::Malformed,
           fmt::format("{}: {} s since 1970 is outside the years 0000..9999", field, t));
  }
  utc = *text;
  return t;
}

CalibrationRecord parse_body(std::span<const std::uint8_t> body, bool newer_minor,
                             const std::optional<DeviceIdentity> &expected) {
  Reader rd(body);
  CalibrationRecord r;
  const std::uint8_t side = rd.u8("device.side");
  if (side > 1) {
    refuse(BlobErrorCode::Malformed,
           fmt::format("device.side: {} is neither 0 (left) nor 1 (right)", side));
  }
  r.side = static_cast<skeleton::Side>(side);
  r.serial = rd.text("device.serial");
  if (r.serial.empty() || r.serial.size() > kMaxSerialLength) {
    refuse(BlobErrorCode::Malformed,
           fmt::format("device.serial: length {} is not 1..{}", r.serial.size(), kMaxSerialLength));
  }
  if (expected && (expected->serial != r.serial || expected->side != r.side)) {
    refuse(BlobErrorCode::OtherDevice,
           fmt::format("it belongs to the {} glove of serial number {}, not to the {} glove of "
                       "serial number {}",
                       skeleton::side_name(r.side), quoted_for_message(r.serial),
                       skeleton::side_name(expected->side), quoted_for_message(expected->serial)));
  }
  get_time(rd, "created_utc", r.created_utc);
  r.library_version = rd.text("library_version");
  r.firmware_version = rd.text("device.firmware_version");
  r.hardware_id = rd.u32("device.hardware_id");
  const std::uint32_t unit_mask = rd.u32("unit_mask");
  if ((unit_mask & ~kUnitMaskAll) != 0) {
    refuse(BlobErrorCode::Malformed,
           fmt::format("unit_mask: 0x{:08x} has bits above unit {}", unit_mask, kSegmentCount - 1));
  }
  for (int i = 0; i < kSegmentCount; ++i) {
    if ((unit_mask & (1u << i)) == 0) continue;
    const std::string path = unit_path(i);
    UnitRecord u;
    calibration::UnitCalibration &c = u.calibration;
    // Out-of-range codes are left for validate() to name (it knows the allowed values).
    c.ranges.gyro = static_cast<calibration::GyroRange>(rd.u8(path + ".ranges.gyro"));
    c.ranges.accel = static_cast<calibration::AccelRange>(rd.u8(path + ".ranges.accel"));
    for (std::uint8_t &asa : c.ranges.mag_asa) asa = rd.u8(path + ".ranges.mag_asa");
    c.accel = get_correction(rd, path + ".accel");
    c.gyro = get_correction(rd, path + ".gyro");
    c.mag = get_correction(rd, path + ".mag");
    c.mag_field_norm_uT = rd.f32(path + ".mag.field_norm_uT");
    UnitQuality &q = u.quality;
    const std::string qp = path + ".quality.";
    q.accel_residual_rms_fraction = rd.f32(qp + "accel_residual_rms_fraction");
    q.mag_residual_rms_fraction = rd.f32(qp + "mag_residual_rms_fraction");
    q.accel_coverage_fraction = rd.f32(qp + "accel_coverage_fraction");
    q.mag_coverage_fraction = rd.f32(qp + "mag_coverage_fraction");
    q.gyro_bias_norm_rad_s = rd.f32(qp + "gyro_bias_norm_rad_s");
    q.accepted = rd.flag(qp + "accepted");
    q.reason = rd.text(qp + "reason");
    if (!is_utf8(q.reason)) {
      refuse(BlobErrorCode::Malformed,
             fmt::format("{}reason: {} bytes that are not UTF-8 text", qp, q.reason.size()));
    }
    r.units[static_cast<std::size_t>(i)] = std::move(u);
  }
  if (rd.flag("pose_present")) {
    PoseRecord p;
    get_time(rd, "pose.created_utc", p.created_utc);
    skeleton::SideCalibration &sc = p.calibration;
    sc.q_world_from_body = get_quaternion(rd, "pose.q_world_from_body_wxyz");
    const std::uint32_t mask = rd.u32("pose.unit_mask");
    if ((mask & ~kUnitMaskAll) != 0) {
      refuse(
          BlobErrorCode::Malformed,
          fmt::format("pose.unit_mask: 0x{:08x} has bits above unit {}", mask, kSegmentCount - 1));
    }
    for (int i = 0; i < kSegmentCount; ++i) {
      const auto s = static_cast<std::size_t>(i);
      sc.unit_calibrated[s] = (mask & (1u << i)) != 0;
      sc.q_segment_from_imu[s] =
          sc.unit_calibrated[s]
              ? get_quaternion(rd, fmt::format("pose.units.{}.q_segment_from_imu_wxyz",
                                               skeleton::segment_name(static_cast<Segment>(i))))
              : Eigen::Quaterniond::Identity();  // not stored, as in the JSON file
    }
    r.pose = std::move(p);
  }
  if (rd.left() > 0 && !newer_minor) {
    refuse(BlobErrorCode::Malformed, fmt::format("{} bytes after the last field of format {}.{}",
                                                 rd.left(), kBlobVersionMajor, kBlobVersionMinor));
  }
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
                           unit_path(i))};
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

  std::vector<std::uint8_t> out;
  out.reserve(capacity_bytes);
  Writer w(out);
  w.u32(kBlobMagic);
  w.u8(kBlobVersionMajor);
  w.u8(kBlobVersionMinor);
  w.u16(record.factory ? GK_CALIB_BLOB_FLAG_FACTORY : 0u);  // flags
  w.u32(0);                                                 // length, filled below
  w.u32(0);                                                 // CRC, filled below
  w.u8(static_cast<std::uint8_t>(record.side));
  w.text(record.serial);
  w.i64(*unix_seconds_from_utc(record.created_utc));
  w.text(record.library_version);
  w.text(record.firmware_version);
  w.u32(record.hardware_id);
  std::uint32_t unit_mask = 0;
  for (int i = 0; i < kSegmentCount; ++i) {
    if (record.units[static_cast<std::size_t>(i)]) unit_mask |= 1u << i;
  }
  w.u32(unit_mask);
  for (const auto &u : record.units) {
    if (!u) continue;
    const calibration::UnitCalibration &c = u->calibration;
    w.u8(static_cast<std::uint8_t>(c.ranges.gyro));
    w.u8(static_cast<std::uint8_t>(c.ranges.accel));
    for (std::uint8_t asa : c.ranges.mag_asa) w.u8(asa);
    put_correction(w, c.accel);
    put_correction(w, c.gyro);
    put_correction(w, c.mag);
    w.f32(c.mag_field_norm_uT);
    const UnitQuality &q = u->quality;
    w.f32(q.accel_residual_rms_fraction);
    w.f32(q.mag_residual_rms_fraction);
    w.f32(q.accel_coverage_fraction);
    w.f32(q.mag_coverage_fraction);
    w.f32(q.gyro_bias_norm_rad_s);
    w.u8(q.accepted ? 1 : 0);
    w.text(shorten_utf8(q.reason, reason_cap));
  }
  w.u8(record.pose ? 1 : 0);
  if (record.pose) {
    const skeleton::SideCalibration &sc = record.pose->calibration;
    w.i64(*unix_seconds_from_utc(record.pose->created_utc));
    put_quaternion(w, sc.q_world_from_body);
    std::uint32_t mask = 0;
    for (int i = 0; i < kSegmentCount; ++i) {
      if (sc.unit_calibrated[static_cast<std::size_t>(i)]) mask |= 1u << i;
    }
    w.u32(mask);
    for (int i = 0; i < kSegmentCount; ++i) {
      const auto s = static_cast<std::size_t>(i);
      if (sc.unit_calibrated[s]) put_quaternion(w, sc.q_segment_from_imu[s]);
    }
  }
  put_u32_at(out, kOffLength, static_cast<std::uint32_t>(out.size()));
  put_u32_at(out, kOffCrc, blob_crc(out));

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
    CalibrationRecord record =
        parse_body(bytes.subspan(kBlobHeaderBytes), h.version_minor > kBlobVersionMinor, expected);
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
