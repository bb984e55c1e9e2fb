// SPDX-License-Identifier: Apache-2.0
// The device copy's binary form (store/calibration_blob.hpp, docs/formats.md "Calibration blob
// (device copy)"): round trip within float32 precision, the capacity, every refusal with its
// reason, and random mutations that never crash and never let an invalid record through.
#include "store/calibration_blob.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>

#include "protocol/gk_protocol.h"
#include "store/calibration_blob_golden.hpp"
#include "store/test_records.hpp"

namespace gk::store {
namespace {

using test::make_record;
using Bytes = std::vector<std::uint8_t>;

// float32 keeps 24 significant bits: |float(x) - x| <= 2^-24 |x| (round to nearest).
constexpr double kFloatRelative = 1.0 / (1 << 24);

void expect_close(double stored, double original, const std::string &what) {
  EXPECT_LE(std::abs(stored - original), kFloatRelative * std::abs(original) + 1e-300)
      << what << ": " << stored << " vs " << original;
}

void expect_close(const calibration::SensorCorrection &a, const calibration::SensorCorrection &b,
                  const std::string &what) {
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) expect_close(a.correction(r, k), b.correction(r, k), what);
    expect_close(a.bias(r), b.bias(r), what + ".bias");
  }
}

void expect_same_within_float(const CalibrationRecord &got, const CalibrationRecord &want) {
  EXPECT_EQ(got.serial, want.serial);
  EXPECT_EQ(got.side, want.side);
  EXPECT_EQ(got.created_utc, want.created_utc);
  EXPECT_EQ(got.library_version, want.library_version);
  EXPECT_EQ(got.firmware_version, want.firmware_version);
  EXPECT_EQ(got.hardware_id, want.hardware_id);
  for (std::size_t i = 0; i < got.units.size(); ++i) {
    ASSERT_EQ(got.units[i].has_value(), want.units[i].has_value()) << "unit " << i;
    if (!got.units[i]) continue;
    const UnitRecord &g = *got.units[i];
    const UnitRecord &w = *want.units[i];
    EXPECT_EQ(g.calibration.ranges.gyro, w.calibration.ranges.gyro);
    EXPECT_EQ(g.calibration.ranges.accel, w.calibration.ranges.accel);
    EXPECT_EQ(g.calibration.ranges.mag_asa, w.calibration.ranges.mag_asa);
    expect_close(g.calibration.accel, w.calibration.accel, "accel");
    expect_close(g.calibration.gyro, w.calibration.gyro, "gyro");
    expect_close(g.calibration.mag, w.calibration.mag, "mag");
    expect_close(g.calibration.mag_field_norm_uT, w.calibration.mag_field_norm_uT, "field");
    expect_close(g.quality.accel_residual_rms_fraction, w.quality.accel_residual_rms_fraction,
                 "accel residual");
    expect_close(g.quality.mag_residual_rms_fraction, w.quality.mag_residual_rms_fraction,
                 "mag residual");
    expect_close(g.quality.accel_coverage_fraction, w.quality.accel_coverage_fraction, "cov");
    expect_close(g.quality.mag_coverage_fraction, w.quality.mag_coverage_fraction, "cov");
    expect_close(g.quality.gyro_bias_norm_rad_s, w.quality.gyro_bias_norm_rad_s, "bias norm");
    EXPECT_EQ(g.quality.accepted, w.quality.accepted);
    EXPECT_EQ(g.quality.reason, w.quality.reason);
  }
  ASSERT_EQ(got.pose.has_value(), want.pose.has_value());
  if (!got.pose) return;
  EXPECT_EQ(got.pose->created_utc, want.pose->created_utc);
  const auto &g = got.pose->calibration;
  const auto &w = want.pose->calibration;
  // Components in [-1, 1]: the float32 rounding is at most 2^-25 (3e-8) each.
  EXPECT_LE((g.q_world_from_body.coeffs() - w.q_world_from_body.coeffs()).cwiseAbs().maxCoeff(),
            6e-8);
  for (std::size_t i = 0; i < g.unit_calibrated.size(); ++i) {
    EXPECT_EQ(g.unit_calibrated[i], w.unit_calibrated[i]) << i;
    if (!w.unit_calibrated[i]) {
      EXPECT_TRUE(g.q_segment_from_imu[i].coeffs() == Eigen::Quaterniond::Identity().coeffs());
      continue;
    }
    EXPECT_LE(
        (g.q_segment_from_imu[i].coeffs() - w.q_segment_from_imu[i].coeffs()).cwiseAbs().maxCoeff(),
        6e-8)
        << i;
  }
}

Bytes encode_ok(const CalibrationRecord &r, std::size_t capacity = kDefaultBlobCapacityBytes) {
  BlobError error;
  std::optional<Bytes> b = encode_blob(r, error, capacity);
  EXPECT_TRUE(b.has_value()) << error.message;
  return b.value_or(Bytes{});
}

BlobError decode_fails(const Bytes &b, const std::optional<DeviceIdentity> &expected = {}) {
  BlobError error;
  const std::optional<CalibrationRecord> r = decode_blob(b, error, expected);
  EXPECT_FALSE(r.has_value());
  EXPECT_FALSE(error.message.empty());
  return error;
}

std::uint32_t get32(const Bytes &b, std::size_t at) {
  return b[at] | (b[at + 1] << 8) | (b[at + 2] << 16) |
         (static_cast<std::uint32_t>(b[at + 3]) << 24);
}

void put32(Bytes &b, std::size_t at, std::uint32_t v) {
  for (int k = 0; k < 4; ++k)
    b[at + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(v >> (8 * k));
}

// The layout's own CRC (docs/formats.md): every byte but bytes 12..15, independently of the
// library's helper, so that a test edit of the body reaches the parser.
void fix_crc(Bytes &b) {
  put32(b, 8, static_cast<std::uint32_t>(b.size()));
  const std::uint32_t head = gk_proto_crc32c(0, b.data(), 12);
  put32(b, 12, gk_proto_crc32c(head, b.data() + 16, b.size() - 16));
}

// A record that fills every field to its longest: 18 units, a pose of all 18 units, a 24-char
// serial and 29-char versions, and a reason on every unit.
CalibrationRecord full_record(std::size_t reason_length) {
  CalibrationRecord r = make_record(4);  // even seed: with a pose
  r.serial = "GK-0123456789-ABCDEFGHIJ";
  r.library_version = "123456789.123456789.123456789";
  r.firmware_version = "987654321.987654321.987654321";
  const UnitRecord some = *r.units[skeleton::kSegmentCount - 1 - 4 % skeleton::kSegmentCount];
  for (std::size_t i = 0; i < r.units.size(); ++i) {
    if (!r.units[i]) r.units[i] = some;
    r.units[i]->quality.accepted = false;
    r.units[i]->quality.reason = std::string(reason_length, static_cast<char>('a' + i));
  }
  for (std::size_t i = 0; i < r.units.size(); ++i) {
    r.pose->calibration.unit_calibrated[i] = true;
    r.pose->calibration.q_segment_from_imu[i] = Eigen::Quaterniond(
        Eigen::AngleAxisd(0.1 * static_cast<double>(i), Eigen::Vector3d::UnitY()));
  }
  return r;
}

TEST(CalibrationBlob, RoundTripWithinFloatPrecision) {
  for (std::uint64_t seed = 0; seed < 12; ++seed) {
    const CalibrationRecord r =
        make_record(seed, "GK-BLOB-" + std::to_string(seed),
                    seed % 3 ? skeleton::Side::Left : skeleton::Side::Right);
    const Bytes b = encode_ok(r);
    ASSERT_LE(b.size(), kDefaultBlobCapacityBytes);
    BlobError error;
    const std::optional<CalibrationRecord> back =
        decode_blob(b, error, DeviceIdentity{r.serial, r.side});
    ASSERT_TRUE(back.has_value()) << error.message;
    SCOPED_TRACE(seed);
    expect_same_within_float(*back, r);
    // A decoded record encodes to the same bytes (the float32 values are fixed points), but for
    // the pose quaternions, which are normalised again in double before the rounding.
    if (!r.pose) {
      EXPECT_EQ(encode_ok(*back), b);
    }
  }
}

TEST(CalibrationBlob, HeaderFieldsAreLittleEndianAsDocumented) {
  const CalibrationRecord r = make_record(3);
  const Bytes b = encode_ok(r);
  EXPECT_EQ(get32(b, 0), kBlobMagic);
  EXPECT_EQ(b[0], 'G');
  EXPECT_EQ(b[1], 'K');
  EXPECT_EQ(b[2], 'C');
  EXPECT_EQ(b[3], 'L');
  EXPECT_EQ(b[4], kBlobVersionMajor);
  EXPECT_EQ(b[5], kBlobVersionMinor);
  EXPECT_EQ(b[6], 0);
  EXPECT_EQ(b[7], 0);
  EXPECT_EQ(get32(b, 8), b.size());
  Bytes copy = b;
  fix_crc(copy);
  EXPECT_EQ(copy, b) << "CRC-32C over bytes 0..11 and 16..end";
  // Body: side, serial length and text.
  EXPECT_EQ(b[16], static_cast<std::uint8_t>(r.side));
  ASSERT_EQ(b[17], r.serial.size());
  EXPECT_EQ(
      std::string(b.begin() + 18, b.begin() + 18 + static_cast<std::ptrdiff_t>(r.serial.size())),
      r.serial);
}

TEST(CalibrationBlob, FullRecordFitsTheFirmwareCapacity) {
  // No reasons: exactly the documented largest fixed size.
  CalibrationRecord bare = full_record(0);
  for (auto &u : bare.units) u->quality.accepted = true;
  const Bytes b0 = encode_ok(bare);
  EXPECT_EQ(b0.size(), kMaxBlobBytesWithoutReasons);

  // Every unit refused with a 200-byte reason: 3600 bytes of text cannot all fit; each is cut to
  // the same length, ending in "...", and the blob fills the capacity without passing it.
  const CalibrationRecord r = full_record(200);
  const Bytes b = encode_ok(r);
  ASSERT_LE(b.size(), kDefaultBlobCapacityBytes);
  EXPECT_GT(b.size(), kDefaultBlobCapacityBytes - skeleton::kSegmentCount);
  BlobError error;
  const std::optional<CalibrationRecord> back = decode_blob(b, error);
  ASSERT_TRUE(back.has_value()) << error.message;
  const std::size_t cut = back->units[0]->quality.reason.size();
  EXPECT_GE(cut, 20u);  // (4096 - 3585) / 18 = 28 bytes each
  for (std::size_t i = 0; i < back->units.size(); ++i) {
    const std::string &reason = back->units[i]->quality.reason;
    EXPECT_EQ(reason.size(), cut);
    EXPECT_EQ(reason.substr(reason.size() - 3), "...");
    EXPECT_EQ(reason.substr(0, reason.size() - 3),
              r.units[i]->quality.reason.substr(0, reason.size() - 3));
  }

  // A reason longer than its u8 length allows is cut even when there is room.
  CalibrationRecord one = make_record(1);
  for (auto &u : one.units) {
    if (u) u->quality.reason = "";
  }
  for (auto &u : one.units) {
    if (!u) continue;
    u->quality.reason = std::string(400, 'x');
    break;
  }
  const std::optional<CalibrationRecord> one_back = decode_blob(encode_ok(one), error);
  ASSERT_TRUE(one_back.has_value()) << error.message;
  for (auto &u : one_back->units) {
    if (u && !u->quality.reason.empty()) {
      EXPECT_EQ(u->quality.reason.size(), kMaxBlobReasonBytes);
    }
  }
}

TEST(CalibrationBlob, ReasonsAreCutAtCharacterBoundaries) {
  CalibrationRecord r = full_record(0);
  // 100 two-byte characters ("é") per unit: wherever the cap falls, no character is split.
  std::string text;
  for (int i = 0; i < 100; ++i) text += "\xC3\xA9";
  for (auto &u : r.units) u->quality.reason = text;
  const Bytes b = encode_ok(r);
  BlobError error;
  const std::optional<CalibrationRecord> back = decode_blob(b, error);
  ASSERT_TRUE(back.has_value()) << error.message;
  const std::string &reason = back->units[0]->quality.reason;
  ASSERT_GE(reason.size(), 5u);
  EXPECT_EQ(reason.substr(reason.size() - 3), "...");
  EXPECT_EQ((reason.size() - 3) % 2, 0u) << "an even number of bytes of two-byte characters";
}

TEST(CalibrationBlob, EncodeRefusesWhatCannotBeStored) {
  BlobError error;
  CalibrationRecord r = make_record(2);
  r.serial.clear();
  EXPECT_FALSE(encode_blob(r, error).has_value());
  EXPECT_EQ(error.code, BlobErrorCode::Invalid);
  EXPECT_NE(error.message.find("device.serial"), std::string::npos) << error.message;

  r = make_record(2);
  for (auto &u : r.units) {
    if (u) {
      u->quality.reason = "bad \xFF byte";
      break;
    }
  }
  EXPECT_FALSE(encode_blob(r, error).has_value());
  EXPECT_EQ(error.code, BlobErrorCode::Invalid);
  EXPECT_NE(error.message.find("not UTF-8"), std::string::npos) << error.message;

  // A device with a smaller store than the record's fixed part.
  EXPECT_FALSE(encode_blob(make_record(2), error, 1024).has_value());
  EXPECT_EQ(error.code, BlobErrorCode::TooLarge);
  EXPECT_NE(error.message.find("the device stores 1024"), std::string::npos) << error.message;
  EXPECT_EQ(to_store_error_code(error.code), StoreErrorCode::Invalid);

  // An accel bias on its plausibility limit (2 g = 19.6133 m/s^2) passes validate(), but float32
  // rounds it up to 19.6133003: what would not read back is refused, not written.
  r = make_record(2);
  ASSERT_GT(static_cast<double>(static_cast<float>(PlausibilityLimits::kMaxAccelBias_m_s2)),
            PlausibilityLimits::kMaxAccelBias_m_s2);
  for (auto &u : r.units) {
    if (u) {
      u->calibration.accel.bias(1) = PlausibilityLimits::kMaxAccelBias_m_s2;
      break;
    }
  }
  ASSERT_FALSE(validate(r).has_value());
  EXPECT_FALSE(encode_blob(r, error).has_value());
  EXPECT_EQ(error.code, BlobErrorCode::Invalid);
  EXPECT_NE(error.message.find("does not survive float32 rounding"), std::string::npos)
      << error.message;
  EXPECT_NE(error.message.find("implausible bias"), std::string::npos) << error.message;

  // A figure validate() bounds only below (a residual) but float32 cannot hold: refused too.
  r = make_record(2);
  for (auto &u : r.units) {
    if (u) {
      u->quality.accel_residual_rms_fraction = 1e300;
      break;
    }
  }
  ASSERT_FALSE(validate(r).has_value());
  EXPECT_FALSE(encode_blob(r, error).has_value());
  EXPECT_EQ(error.code, BlobErrorCode::Invalid);
  EXPECT_NE(error.message.find("accel_residual_rms_fraction"), std::string::npos) << error.message;
}

TEST(CalibrationBlob, RefusesTruncatedBlobs) {
  const Bytes b = encode_ok(make_record(6));
  for (std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{15}, std::size_t{16},
                        std::size_t{17}, b.size() / 2, b.size() - 1}) {
    const Bytes cut(b.begin(), b.begin() + static_cast<std::ptrdiff_t>(n));
    const BlobError e = decode_fails(cut);
    EXPECT_EQ(e.code, BlobErrorCode::Truncated) << n << ": " << e.message;
  }
  EXPECT_NE(decode_fails(Bytes(b.begin(), b.begin() + 10)).message.find("16-byte header"),
            std::string::npos);
  const BlobError e = decode_fails(Bytes(b.begin(), b.end() - 1));
  EXPECT_NE(e.message.find(fmt::format("says {} bytes", b.size())), std::string::npos) << e.message;
  EXPECT_EQ(to_store_error_code(e.code), StoreErrorCode::Corrupt);
}

TEST(CalibrationBlob, RefusesBadMagicBadLengthAndBadCrc) {
  const Bytes good = encode_ok(make_record(8));
  Bytes b = good;
  b[3] = 'B';  // "GKCB": the firmware's slot magic, not a blob
  BlobError e = decode_fails(b);
  EXPECT_EQ(e.code, BlobErrorCode::BadMagic);
  EXPECT_NE(e.message.find("not a GloveKit calibration blob"), std::string::npos) << e.message;

  b = good;
  put32(b, 8, 12);
  EXPECT_EQ(decode_fails(b).code, BlobErrorCode::BadLength);
  b = good;
  b.push_back(0);  // one stored byte more than the header's length
  e = decode_fails(b);
  EXPECT_EQ(e.code, BlobErrorCode::BadLength);
  EXPECT_NE(e.message.find("were stored"), std::string::npos) << e.message;

  for (std::size_t at :
       {std::size_t{6}, std::size_t{13}, std::size_t{16}, good.size() / 2, good.size() - 1}) {
    b = good;
    b[at] ^= 0x10;
    e = decode_fails(b);
    EXPECT_EQ(e.code, BlobErrorCode::BadCrc) << at << ": " << e.message;
    EXPECT_NE(e.message.find("damaged"), std::string::npos);
  }
}

TEST(CalibrationBlob, RefusesANewerMajorVersionAndReadsANewerMinor) {
  const Bytes good = encode_ok(make_record(10));
  Bytes b = good;
  b[4] = kBlobVersionMajor + 1;
  fix_crc(b);
  BlobError e = decode_fails(b);
  EXPECT_EQ(e.code, BlobErrorCode::NewerVersion);
  EXPECT_NE(e.message.find("newer GloveKit"), std::string::npos) << e.message;
  EXPECT_EQ(to_store_error_code(e.code), StoreErrorCode::VersionMismatch);
  b[4] = 0;
  fix_crc(b);
  EXPECT_EQ(decode_fails(b).code, BlobErrorCode::Malformed);

  // A newer minor appends fields: they are skipped. Our own minor with extra bytes is damage.
  b = good;
  b.insert(b.end(), {1, 2, 3, 4, 5});
  fix_crc(b);
  e = decode_fails(b);
  EXPECT_EQ(e.code, BlobErrorCode::Malformed);
  EXPECT_NE(e.message.find("5 bytes after the last field"), std::string::npos) << e.message;
  b[5] = kBlobVersionMinor + 1;
  fix_crc(b);
  BlobError error;
  const std::optional<CalibrationRecord> r = decode_blob(b, error);
  ASSERT_TRUE(r.has_value()) << error.message;
  expect_same_within_float(*r, *decode_blob(good, error));
}

TEST(CalibrationBlob, RefusesAnotherDevice) {
  const CalibrationRecord r = make_record(12, "GK-LEFT-7", skeleton::Side::Left);
  const Bytes b = encode_ok(r);
  BlobError e = decode_fails(b, DeviceIdentity{"GK-LEFT-8", skeleton::Side::Left});
  EXPECT_EQ(e.code, BlobErrorCode::OtherDevice);
  EXPECT_NE(e.message.find("\"GK-LEFT-7\""), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("\"GK-LEFT-8\""), std::string::npos) << e.message;
  e = decode_fails(b, DeviceIdentity{"GK-LEFT-7", skeleton::Side::Right});
  EXPECT_EQ(e.code, BlobErrorCode::OtherDevice);
  EXPECT_NE(e.message.find("left glove"), std::string::npos) << e.message;
  EXPECT_EQ(to_store_error_code(e.code), StoreErrorCode::OtherDevice);
  BlobError ok;
  EXPECT_TRUE(decode_blob(b, ok, DeviceIdentity{"GK-LEFT-7", skeleton::Side::Left}).has_value());
}

TEST(CalibrationBlob, RefusesMalformedBodiesAndInvalidRecords) {
  const CalibrationRecord r = make_record(14);
  const Bytes good = encode_ok(r);
  Bytes b = good;
  b[16] = 2;  // side
  fix_crc(b);
  BlobError e = decode_fails(b);
  EXPECT_EQ(e.code, BlobErrorCode::Malformed);
  EXPECT_NE(e.message.find("device.side"), std::string::npos) << e.message;

  b = good;
  b[17] = 0;  // serial length 0 (the bytes that follow are read as the next fields)
  fix_crc(b);
  EXPECT_EQ(decode_fails(b).code, BlobErrorCode::Malformed);

  // Offsets after the serial: created (8), library version, firmware version, hardware id (4),
  // unit mask (4).
  const std::size_t created_at = 18 + r.serial.size();
  b = good;
  for (int k = 0; k < 8; ++k) b[created_at + static_cast<std::size_t>(k)] = 0x7F;  // year > 9999
  fix_crc(b);
  e = decode_fails(b);
  EXPECT_EQ(e.code, BlobErrorCode::Malformed);
  EXPECT_NE(e.message.find("created_utc"), std::string::npos) << e.message;

  const std::size_t mask_at =
      created_at + 8 + 1 + r.library_version.size() + 1 + r.firmware_version.size() + 4;
  b = good;
  b[mask_at + 2] |= 0x80;  // bit 23
  fix_crc(b);
  e = decode_fails(b);
  EXPECT_EQ(e.code, BlobErrorCode::Malformed);
  EXPECT_NE(e.message.find("unit_mask"), std::string::npos) << e.message;

  // A blob cut inside its last field, length and CRC made to match: the body ends inside it.
  b = good;
  b.pop_back();
  fix_crc(b);
  e = decode_fails(b);
  EXPECT_EQ(e.code, BlobErrorCode::Malformed);
  EXPECT_NE(e.message.find("ends inside this field"), std::string::npos) << e.message;

  // The first stored unit: its gyro range code, then accel correction[0][0] at +5.
  const std::size_t unit_at = mask_at + 4;
  int first = 0;
  while (!r.units[static_cast<std::size_t>(first)]) ++first;
  const std::string name(skeleton::segment_name(static_cast<skeleton::Segment>(first)));
  b = good;
  b[unit_at] = 9;
  fix_crc(b);
  e = decode_fails(b);
  EXPECT_EQ(e.code, BlobErrorCode::Invalid);
  EXPECT_NE(e.message.find("units." + name + ".ranges.gyro_full_scale_dps"), std::string::npos)
      << e.message;

  b = good;
  put32(b, unit_at + 5, std::bit_cast<std::uint32_t>(5.0f));  // gain 5 > 2
  fix_crc(b);
  e = decode_fails(b);
  EXPECT_EQ(e.code, BlobErrorCode::Invalid);
  EXPECT_NE(e.message.find("units." + name + ".accel.correction"), std::string::npos) << e.message;
  EXPECT_EQ(to_store_error_code(e.code), StoreErrorCode::Corrupt);

  b = good;
  put32(b, unit_at + 5, 0x7FC00000u);  // NaN
  fix_crc(b);
  EXPECT_EQ(decode_fails(b).code, BlobErrorCode::Invalid);

  // The accepted flag (after ranges, 36 floats, field norm and 5 quality floats).
  b = good;
  b[unit_at + 5 + 36 * 4 + 4 + 5 * 4] = 2;
  fix_crc(b);
  e = decode_fails(b);
  EXPECT_EQ(e.code, BlobErrorCode::Malformed);
  EXPECT_NE(e.message.find("accepted"), std::string::npos) << e.message;
}

TEST(CalibrationBlob, RefusesAReasonThatIsNotUtf8) {
  CalibrationRecord r = make_record(16);
  for (auto &u : r.units) {
    if (u) u->quality.reason = "abcd";
  }
  Bytes b = encode_ok(r);
  for (std::size_t i = 0; i + 4 <= b.size(); ++i) {
    if (b[i] == 'a' && b[i + 1] == 'b' && b[i + 2] == 'c' && b[i + 3] == 'd') {
      b[i + 1] = 0xC0;  // overlong lead byte
      break;
    }
  }
  fix_crc(b);
  const BlobError e = decode_fails(b);
  EXPECT_EQ(e.code, BlobErrorCode::Malformed);
  EXPECT_NE(e.message.find("not UTF-8"), std::string::npos) << e.message;
  // The glove's flash is outside data: the message says how long the text is, not what it says.
  EXPECT_EQ(e.message.find("\\xc0"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("4 bytes"), std::string::npos) << e.message;
}

TEST(CalibrationBlob, RandomMutationsNeverCrashAndNeverPassInvalidRecords) {
  std::mt19937_64 rng(20261213);
  std::vector<Bytes> seeds;
  for (std::uint64_t s = 0; s < 6; ++s) seeds.push_back(encode_ok(make_record(s)));
  seeds.push_back(encode_ok(full_record(200)));
  std::size_t accepted = 0;
  std::size_t reached_body = 0;
  for (int iteration = 0; iteration < 2500; ++iteration) {
    Bytes b = seeds[rng() % seeds.size()];
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int k = 0; k < edits; ++k) {
      switch (rng() % 5) {
        case 0:  // flip a bit
          b[rng() % b.size()] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
          break;
        case 1:  // set a byte
          b[rng() % b.size()] = static_cast<std::uint8_t>(rng());
          break;
        case 2:  // cut the end
          b.resize(std::max<std::size_t>(1, b.size() - 1 - rng() % 64));
          break;
        case 3:  // insert bytes
          b.insert(b.begin() + static_cast<std::ptrdiff_t>(rng() % b.size()), rng() % 8,
                   static_cast<std::uint8_t>(rng()));
          break;
        default:  // a length prefix or flag byte set to an extreme
          b[16 + rng() % (b.size() > 16 ? b.size() - 16 : 1) % b.size()] =
              (rng() % 2) ? 0xFF : 0x00;
          break;
      }
    }
    // Most iterations repair length and CRC, so the mutation reaches the body parser.
    if (b.size() >= 16 && rng() % 4 != 0) {
      fix_crc(b);
      ++reached_body;
    }
    BlobError error;
    const std::optional<CalibrationRecord> r = decode_blob(b, error);
    if (r) {
      ++accepted;
      EXPECT_FALSE(validate(*r).has_value());
      BlobError again;
      EXPECT_TRUE(encode_blob(*r, again).has_value()) << again.message;
    } else {
      EXPECT_FALSE(error.message.empty());
    }
  }
  EXPECT_GT(reached_body, 1500u);
  // Some mutations land in values that stay plausible (a bias digit, a coverage figure).
  EXPECT_GT(accepted, 0u);
}

TEST(CalibrationBlob, UnixSecondsOfUtcTimes) {
  EXPECT_EQ(unix_seconds_from_utc("1970-01-01T00:00:00Z"), 0);
  EXPECT_EQ(unix_seconds_from_utc("2000-03-01T00:00:00Z"), 951868800);
  EXPECT_EQ(unix_seconds_from_utc("2026-12-13T11:05:10Z"), 1797159910);
  EXPECT_EQ(unix_seconds_from_utc("1969-12-31T23:59:59Z"), -1);
  EXPECT_EQ(unix_seconds_from_utc("2016-12-31T23:59:60Z"),
            unix_seconds_from_utc("2017-01-01T00:00:00Z"));
  EXPECT_FALSE(unix_seconds_from_utc("2026-02-30T00:00:00Z").has_value());
  EXPECT_FALSE(unix_seconds_from_utc("yesterday").has_value());
  for (const char *t : {"0000-01-01T00:00:00Z", "0000-02-29T12:00:00Z", "1969-12-31T23:59:59Z",
                        "2000-02-29T23:59:59Z", "2100-03-01T00:00:00Z", "9999-12-31T23:59:59Z"}) {
    const std::optional<std::int64_t> s = unix_seconds_from_utc(t);
    ASSERT_TRUE(s.has_value()) << t;
    EXPECT_EQ(utc_from_unix_seconds(*s), std::string(t));
  }
  EXPECT_FALSE(utc_from_unix_seconds(*unix_seconds_from_utc("0000-01-01T00:00:00Z") - 1));
  EXPECT_FALSE(utc_from_unix_seconds(*unix_seconds_from_utc("9999-12-31T23:59:59Z") + 1));
  EXPECT_EQ(utc_from_unix_seconds(0), "1970-01-01T00:00:00Z");
  // Every day boundary of four centuries maps back and forth.
  std::mt19937_64 rng(7);
  for (int i = 0; i < 2000; ++i) {
    const std::int64_t t = static_cast<std::int64_t>(rng() % 12'622'780'800ull) - 6'311'390'400;
    const std::optional<std::string> text = utc_from_unix_seconds(t);
    ASSERT_TRUE(text.has_value()) << t;
    EXPECT_TRUE(is_utc_iso8601(*text)) << *text;
    EXPECT_EQ(unix_seconds_from_utc(*text), t);
  }
}

// The golden blob that the firmware's host test commits to its fake flash and reads back
// (firmware/tests/calib_blob_test.cpp): this encoder still writes it byte for byte, and it
// still decodes (a stored v1.0 blob must stay readable). GK_UPDATE_GOLDEN=1 rewrites it after a
// deliberate format change.
TEST(CalibrationBlob, GoldenBlobForTheFirmwareTest) {
  const CalibrationRecord r = test::golden_blob_record();
  const Bytes b = encode_ok(r);
  const char *path = "tests/store/data/calibration_blob_v1.bin";
  if (const char *update = std::getenv("GK_UPDATE_GOLDEN"); update && std::string(update) == "1") {
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char *>(b.data()), static_cast<std::streamsize>(b.size()));
  }
  const std::string file = test::read_bytes(path);
  ASSERT_FALSE(file.empty()) << path << " (run with GK_UPDATE_GOLDEN=1 once)";
  EXPECT_EQ(Bytes(file.begin(), file.end()), b);
  BlobError error;
  const std::optional<CalibrationRecord> back =
      decode_blob(Bytes(file.begin(), file.end()), error, DeviceIdentity{r.serial, r.side});
  ASSERT_TRUE(back.has_value()) << error.message;
  expect_same_within_float(*back, r);
}

}  // namespace
}  // namespace gk::store
