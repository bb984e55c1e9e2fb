// SPDX-License-Identifier: Apache-2.0
// The C reader of the blob's unit records (protocol/gk_calib_blob.h, compiled by the firmware too)
// against the C++ writer (store/calibration_blob.hpp): every blob encode_blob() writes is
// accepted and its unit records read back bit for bit as the float32 of the record's values;
// damaged blobs are refused by both, with the C reader naming the same kind of problem.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <random>

#include "protocol/gk_calib_blob.h"
#include "protocol/gk_protocol.h"
#include "store/calibration_blob.hpp"
#include "store/calibration_blob_golden.hpp"
#include "store/test_records.hpp"

namespace gk::store {
namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes encode(const CalibrationRecord &r) {
  BlobError e;
  const auto b = encode_blob(r, e);
  EXPECT_TRUE(b.has_value()) << e.message;
  return b.value_or(Bytes{});
}

// Every unit record of @p blob as the C reader gives it equals the float32 of @p r's values.
void expect_read_back_exactly(const Bytes &blob, const CalibrationRecord &r) {
  gk_calib_blob_info info;
  gk_calib_blob_problem problem;
  ASSERT_EQ(gk_calib_blob_check(blob.data(), blob.size(), &info, &problem), GK_CALIB_BLOB_OK)
      << gk_calib_blob_status_text(problem.status) << " at byte " << problem.offset;
  EXPECT_EQ(info.serial, r.serial);
  EXPECT_EQ(info.side, static_cast<std::uint8_t>(r.side));
  EXPECT_EQ(info.hardware_id, r.hardware_id);
  EXPECT_EQ(info.length, blob.size());
  EXPECT_EQ(info.pose_present, r.pose ? 1 : 0);
  for (unsigned i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) {
    gk_calib_blob_unit u;
    const auto &want = r.units[i];
    ASSERT_EQ(gk_calib_blob_read_unit(blob.data(), &info, i, &u), want ? 1 : 0) << "unit " << i;
    EXPECT_EQ((info.unit_mask >> i) & 1u, want ? 1u : 0u);
    if (!want) continue;
    const calibration::UnitCalibration &c = want->calibration;
    EXPECT_EQ(u.gyro_range, static_cast<std::uint8_t>(c.ranges.gyro));
    EXPECT_EQ(u.accel_range, static_cast<std::uint8_t>(c.ranges.accel));
    for (int k = 0; k < 3; ++k) EXPECT_EQ(u.mag_asa[k], c.ranges.mag_asa[k]);
    const std::pair<const gk_calib_blob_correction *, const calibration::SensorCorrection *>
        pairs[] = {{&u.accel, &c.accel}, {&u.gyro, &c.gyro}, {&u.mag, &c.mag}};
    for (const auto &[got, sc] : pairs) {
      for (int row = 0; row < 3; ++row) {
        for (int col = 0; col < 3; ++col) {
          // Bit for bit: the same float the writer rounded to.
          EXPECT_EQ(std::bit_cast<std::uint32_t>(got->correction[3 * row + col]),
                    std::bit_cast<std::uint32_t>(static_cast<float>(sc->correction(row, col))))
              << "unit " << i << " [" << row << "][" << col << "]";
        }
        EXPECT_EQ(std::bit_cast<std::uint32_t>(got->bias[row]),
                  std::bit_cast<std::uint32_t>(static_cast<float>(sc->bias(row))));
      }
    }
    EXPECT_EQ(u.mag_field_norm_uT, static_cast<float>(c.mag_field_norm_uT));
    EXPECT_EQ(u.quality[0], static_cast<float>(want->quality.accel_residual_rms_fraction));
    EXPECT_EQ(u.quality[4], static_cast<float>(want->quality.gyro_bias_norm_rad_s));
    EXPECT_EQ(u.accepted, want->quality.accepted ? 1 : 0);
  }
}

TEST(CalibBlobC, ReadsEveryRecordTheCppWriterWritesExactly) {
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    SCOPED_TRACE(seed);
    const CalibrationRecord r = test::make_record(seed);
    expect_read_back_exactly(encode(r), r);
  }
  const CalibrationRecord golden = test::golden_blob_record();
  expect_read_back_exactly(encode(golden), golden);
}

TEST(CalibBlobC, ReadsTheGoldenVersion1Blob) {
  // ctest runs the store tests from the source tree (as GoldenBlobForTheFirmwareTest reads it).
  std::ifstream in("tests/store/data/calibration_blob_v1.bin", std::ios::binary);
  const Bytes blob((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_FALSE(blob.empty());
  expect_read_back_exactly(blob, test::golden_blob_record());
}

// The other direction: a blob of the C writer (the QEMU image's own calibration, the firmware's
// tests) decodes in the C++ reader, every value the float the C side wrote.
TEST(CalibBlobC, TheCWritersBlobDecodesInTheCppReader) {
  const CalibrationRecord r = test::make_record(3);
  std::vector<gk_calib_blob_unit> units(GK_CALIB_BLOB_MAX_UNITS);
  const gk_calib_blob_unit *ptrs[GK_CALIB_BLOB_MAX_UNITS] = {};
  for (std::size_t i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) {
    if (!r.units[i]) continue;
    const calibration::UnitCalibration &c = r.units[i]->calibration;
    gk_calib_blob_unit &u = units[i];
    u.gyro_range = static_cast<std::uint8_t>(c.ranges.gyro);
    u.accel_range = static_cast<std::uint8_t>(c.ranges.accel);
    for (int k = 0; k < 3; ++k) u.mag_asa[k] = c.ranges.mag_asa[static_cast<std::size_t>(k)];
    const std::pair<gk_calib_blob_correction *, const calibration::SensorCorrection *> pairs[] = {
        {&u.accel, &c.accel}, {&u.gyro, &c.gyro}, {&u.mag, &c.mag}};
    for (const auto &[out, sc] : pairs) {
      for (int row = 0; row < 3; ++row) {
        for (int col = 0; col < 3; ++col) {
          out->correction[3 * row + col] = static_cast<float>(sc->correction(row, col));
        }
        out->bias[row] = static_cast<float>(sc->bias(row));
      }
    }
    u.mag_field_norm_uT = static_cast<float>(c.mag_field_norm_uT);
    u.quality[0] = 0.002f;
    u.quality[1] = 0.01f;
    u.quality[2] = 0.9f;
    u.quality[3] = 0.8f;
    u.quality[4] = 0.004f;
    u.accepted = 1;
    ptrs[i] = &u;
  }
  const gk_calib_blob_identity id{1, "GK-QEMU-0001", 1797000000, "0.6.0", "0.1.0", 0x51454D01u};
  Bytes blob(kDefaultBlobCapacityBytes);
  const std::size_t n = gk_calib_blob_write(blob.data(), blob.size(), &id, ptrs);
  ASSERT_GT(n, 0u);
  blob.resize(n);
  BlobError e;
  const auto back = decode_blob(blob, e, DeviceIdentity{"GK-QEMU-0001", skeleton::Side::Right});
  ASSERT_TRUE(back.has_value()) << e.message;
  EXPECT_EQ(back->created_utc, "2026-12-11T14:40:00Z");
  EXPECT_EQ(back->library_version, "0.6.0");
  EXPECT_EQ(back->hardware_id, 0x51454D01u);
  EXPECT_FALSE(back->pose.has_value());
  for (std::size_t i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) {
    ASSERT_EQ(back->units[i].has_value(), ptrs[i] != nullptr) << i;
    if (!back->units[i]) continue;
    const calibration::UnitCalibration &c = back->units[i]->calibration;
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 3; ++col) {
        EXPECT_EQ(c.mag.correction(row, col),
                  static_cast<double>(units[i].mag.correction[3 * row + col]));
      }
      EXPECT_EQ(c.accel.bias(row), static_cast<double>(units[i].accel.bias[row]));
    }
    EXPECT_TRUE(back->units[i]->quality.accepted);
  }
  // Too small a buffer, or an invalid record: nothing written.
  EXPECT_EQ(gk_calib_blob_write(blob.data(), 100, &id, ptrs), 0u);
  units[2].gyro.correction[0] = std::numeric_limits<float>::quiet_NaN();
  ptrs[2] = &units[2];
  Bytes again(kDefaultBlobCapacityBytes);
  EXPECT_EQ(gk_calib_blob_write(again.data(), again.size(), &id, ptrs), 0u);
}

// Re-seals @p blob's CRC after an edit of its body, so that the value checks are reached.
void reseal(Bytes &blob) {
  const std::uint32_t head = gk_proto_crc32c(0, blob.data(), 12);
  const std::uint32_t crc = gk_proto_crc32c(head, blob.data() + 16, blob.size() - 16);
  for (int k = 0; k < 4; ++k)
    blob[12 + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(crc >> (8 * k));
}

void put_f32(Bytes &blob, std::size_t at, float v) {
  const auto u = std::bit_cast<std::uint32_t>(v);
  for (int k = 0; k < 4; ++k)
    blob[at + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(u >> (8 * k));
}

float get_f32(const Bytes &blob, std::size_t at) {
  std::uint32_t u = 0;
  for (std::size_t k = 0; k < 4; ++k) u |= static_cast<std::uint32_t>(blob[at + k]) << (8 * k);
  return std::bit_cast<float>(u);
}

struct Refusal {
  gk_calib_blob_status status;
  gk_calib_blob_problem problem;
};

Refusal refuse_c(const Bytes &blob) {
  gk_calib_blob_info info;
  Refusal r{};
  r.status = gk_calib_blob_check(blob.data(), blob.size(), &info, &r.problem);
  return r;
}

bool cpp_accepts(const Bytes &blob) {
  BlobError e;
  return decode_blob(blob, e).has_value();
}

TEST(CalibBlobC, RefusesWhatTheCppReaderRefuses) {
  const CalibrationRecord rec = test::golden_blob_record();
  const Bytes good = encode(rec);
  gk_calib_blob_info info;
  ASSERT_EQ(gk_calib_blob_check(good.data(), good.size(), &info, nullptr), GK_CALIB_BLOB_OK);
  const std::size_t unit0 = info.unit_offset[0];
  const std::size_t accel = unit0 + 5, gyro = unit0 + 53, mag = unit0 + 101;

  struct Case {
    const char *what;
    std::function<void(Bytes &)> damage;
    gk_calib_blob_status want;
    gk_calib_blob_sensor sensor;
  };
  const Case cases[] = {
      {"a flipped body byte", [](Bytes &b) { b[40] ^= 0x10; }, GK_CALIB_BLOB_BAD_CRC,
       GK_CALIB_BLOB_SENSOR_NONE},
      {"major version 2",
       [](Bytes &b) {
         b[4] = 2;
         reseal(b);
       },
       GK_CALIB_BLOB_BAD_VERSION, GK_CALIB_BLOB_SENSOR_NONE},
      {"bad magic", [](Bytes &b) { b[0] = 'X'; }, GK_CALIB_BLOB_BAD_MAGIC,
       GK_CALIB_BLOB_SENSOR_NONE},
      // Found by the differential fuzz target (tests/fuzz/calib_blob): the C reader took any
      // byte, so a serial with a NUL inside matched a shorter one in check_device's strcmp.
      {"a NUL in the serial",
       [](Bytes &b) {
         b[16 + 2 + 1] = 0x00;  // side, length, then the serial's second character
         reseal(b);
       },
       GK_CALIB_BLOB_MALFORMED, GK_CALIB_BLOB_SENSOR_NONE},
      {"DEL in the serial",
       [](Bytes &b) {
         b[16 + 2] = 0x7F;
         reseal(b);
       },
       GK_CALIB_BLOB_MALFORMED, GK_CALIB_BLOB_SENSOR_NONE},
      {"one byte short", [](Bytes &b) { b.pop_back(); }, GK_CALIB_BLOB_TRUNCATED,
       GK_CALIB_BLOB_SENSOR_NONE},
      {"unit 18 in the mask",
       [&](Bytes &b) {
         b[unit0 - 2] |= 0x04;  // unit_mask byte 2, bit 18
         reseal(b);
       },
       GK_CALIB_BLOB_BAD_UNIT_MASK, GK_CALIB_BLOB_SENSOR_NONE},
      {"NaN in the accel correction",
       [&](Bytes &b) {
         put_f32(b, accel + 4, std::numeric_limits<float>::quiet_NaN());
         reseal(b);
       },
       GK_CALIB_BLOB_NOT_FINITE, GK_CALIB_BLOB_SENSOR_ACCEL},
      {"inf in the mag bias",
       [&](Bytes &b) {
         put_f32(b, mag + 40, std::numeric_limits<float>::infinity());
         reseal(b);
       },
       GK_CALIB_BLOB_NOT_FINITE, GK_CALIB_BLOB_SENSOR_MAG},
      {"a mirrored gyro correction (det < 0)",
       [&](Bytes &b) {
         for (std::size_t k = 0; k < 3; ++k) {
           put_f32(b, gyro + 24 + 4 * k, -get_f32(b, gyro + 24 + 4 * k));  // row 2 negated
         }
         reseal(b);
       },
       GK_CALIB_BLOB_NOT_POSITIVE_DEFINITE, GK_CALIB_BLOB_SENSOR_GYRO},
      {"a singular mag correction",
       [&](Bytes &b) {
         for (int k = 0; k < 3; ++k) put_f32(b, mag + 24 + 4 * static_cast<std::size_t>(k), 0.0f);
         reseal(b);
       },
       GK_CALIB_BLOB_NOT_POSITIVE_DEFINITE, GK_CALIB_BLOB_SENSOR_MAG},
      {"an accel gain of 3",
       [&](Bytes &b) {
         put_f32(b, accel, 3.0f);
         reseal(b);
       },
       GK_CALIB_BLOB_IMPLAUSIBLE_GAIN, GK_CALIB_BLOB_SENSOR_ACCEL},
      {"a gyro bias of 2 rad/s",
       [&](Bytes &b) {
         put_f32(b, gyro + 36, 2.0f);
         reseal(b);
       },
       GK_CALIB_BLOB_IMPLAUSIBLE_BIAS, GK_CALIB_BLOB_SENSOR_GYRO},
      {"range code 4",
       [&](Bytes &b) {
         b[unit0] = 4;
         reseal(b);
       },
       GK_CALIB_BLOB_BAD_RANGE_CODE, GK_CALIB_BLOB_SENSOR_GYRO},
      {"a byte after the last field",
       [](Bytes &b) {
         b.push_back(0);
         const auto n = static_cast<std::uint32_t>(b.size());
         for (int k = 0; k < 4; ++k)
           b[8 + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(n >> (8 * k));
         reseal(b);
       },
       GK_CALIB_BLOB_MALFORMED, GK_CALIB_BLOB_SENSOR_NONE},
  };
  for (const Case &c : cases) {
    SCOPED_TRACE(c.what);
    Bytes b = good;
    c.damage(b);
    EXPECT_FALSE(cpp_accepts(b));
    const Refusal r = refuse_c(b);
    EXPECT_EQ(r.status, c.want) << gk_calib_blob_status_text(r.status);
    EXPECT_EQ(r.problem.status, c.want);
    EXPECT_EQ(r.problem.sensor, c.sensor);
    EXPECT_EQ(r.problem.unit, c.sensor != GK_CALIB_BLOB_SENSOR_NONE ? 0 : -1);
    EXPECT_NE(std::string(gk_calib_blob_status_text(r.status)), "unknown problem");
  }
}

// Random single-byte damage after resealing the CRC: every blob the C++ reader accepts, the C
// reader accepts with the same units (its checks are a subset: it skips the texts, times and
// quality figures the device does not use), and it refuses many of the others (ASan in the
// sanitizer CI step: never a read out of bounds).
TEST(CalibBlobC, AcceptsEverythingTheCppReaderAccepts) {
  const Bytes good = encode(test::make_record(7));
  std::mt19937 rng(12345);
  int both = 0;
  int c_refused = 0;
  for (int n = 0; n < 3000; ++n) {
    Bytes b = good;
    const std::size_t at = 16 + rng() % (b.size() - 16);
    b[at] = static_cast<std::uint8_t>(rng());
    reseal(b);
    gk_calib_blob_info info;
    const gk_calib_blob_status st = gk_calib_blob_check(b.data(), b.size(), &info, nullptr);
    if (st != GK_CALIB_BLOB_OK) ++c_refused;
    BlobError e;
    const auto rec = decode_blob(b, e);
    if (!rec) continue;
    ASSERT_EQ(st, GK_CALIB_BLOB_OK) << "byte " << at << ": " << gk_calib_blob_status_text(st);
    ++both;
    for (unsigned i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) {
      EXPECT_EQ((info.unit_mask >> i) & 1u, rec->units[i] ? 1u : 0u);
    }
  }
  EXPECT_GT(both, 0);
  EXPECT_GT(c_refused, 0);
}

// The header check that both the firmware's reader and the C++ decoder run: each refusal in its
// order, with the fields read so far, and a valid header's fields.
// The body has one parser, the codec's reader (gk_calib_blob_read_*), which both decode_blob()
// and gk_calib_blob_check() walk it with: a body cut anywhere (length and CRC-32C made to match)
// is refused by both, the SDK naming the field it ends in with the byte counts, the C reader's
// problem at the blob's end, and the reader's record of the field the same as the SDK names.
TEST(CalibBlobC, EveryCutOfTheBodyNamesTheFieldItEndsIn) {
  CalibrationRecord rec = test::golden_blob_record();
  const Bytes good = encode(rec);
  ASSERT_TRUE(rec.pose.has_value());
  for (std::size_t n = GK_CALIB_BLOB_HEADER_BYTES; n < good.size(); ++n) {
    SCOPED_TRACE(n);
    Bytes b(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(n));
    for (int k = 0; k < 4; ++k)
      b[8 + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(n >> (8 * k));
    reseal(b);
    BlobError e;
    EXPECT_FALSE(decode_blob(b, e).has_value());
    EXPECT_EQ(e.code, BlobErrorCode::Malformed) << e.message;
    EXPECT_NE(e.message.find("the body ends inside this field ("), std::string::npos) << e.message;

    gk_calib_blob_info info;
    gk_calib_blob_problem problem;
    EXPECT_EQ(gk_calib_blob_check(b.data(), b.size(), &info, &problem), GK_CALIB_BLOB_MALFORMED);
    EXPECT_EQ(problem.offset, n);

    // The reader's own record of the field.
    gk_calib_blob_header h;
    ASSERT_EQ(gk_calib_blob_check_header(b.data(), b.size(), &h, nullptr), GK_CALIB_BLOB_OK);
    gk_calib_blob_reader rd;
    gk_calib_blob_reader_init(&rd, b.data(), &h);
    std::uint8_t side = 0, present = 0;
    gk_calib_blob_text serial{};
    gk_calib_blob_origin origin{};
    gk_calib_blob_pose pose{};
    gk_calib_blob_status st = gk_calib_blob_read_device(&rd, &side, &serial, nullptr);
    if (st == GK_CALIB_BLOB_OK) st = gk_calib_blob_read_origin(&rd, &origin, nullptr);
    for (unsigned i = 0; st == GK_CALIB_BLOB_OK && i < GK_CALIB_BLOB_MAX_UNITS; ++i) {
      gk_calib_blob_unit u;
      gk_calib_blob_text reason;
      if ((origin.unit_mask >> i) & 1u)
        st = gk_calib_blob_read_unit_record(&rd, i, &u, &reason, nullptr);
    }
    if (st == GK_CALIB_BLOB_OK) st = gk_calib_blob_read_pose_head(&rd, &present, &pose, nullptr);
    for (unsigned i = 0; st == GK_CALIB_BLOB_OK && i < GK_CALIB_BLOB_MAX_UNITS; ++i) {
      if ((pose.unit_mask >> i) & 1u)
        st = gk_calib_blob_read_pose_unit(&rd, i, pose.q_segment_from_imu_wxyz[i], nullptr);
    }
    ASSERT_EQ(st, GK_CALIB_BLOB_MALFORMED);
    EXPECT_NE(rd.field, GK_CALIB_BLOB_FIELD_NONE);
    EXPECT_GT(rd.needed, rd.left);
    EXPECT_NE(e.message.find(fmt::format("({} bytes left, {} needed)", rd.left, rd.needed)),
              std::string::npos)
        << e.message;
  }
}

// gk_calib_blob_encode() writes everything a record holds (reasons, pose, the factory flag); what
// it writes for the SDK is what gk_calib_blob_check() accepts and the reader gives back.
TEST(CalibBlobC, TheEncoderWritesReasonsAndThePose) {
  CalibrationRecord rec = test::golden_blob_record();
  rec.factory = true;
  const Bytes b = encode(rec);
  gk_calib_blob_info info;
  ASSERT_EQ(gk_calib_blob_check(b.data(), b.size(), &info, nullptr), GK_CALIB_BLOB_OK);
  EXPECT_EQ(b[6] | (b[7] << 8), static_cast<int>(GK_CALIB_BLOB_FLAG_FACTORY));
  EXPECT_EQ(info.pose_present, 1);
  gk_calib_blob_header h;
  ASSERT_EQ(gk_calib_blob_check_header(b.data(), b.size(), &h, nullptr), GK_CALIB_BLOB_OK);
  gk_calib_blob_reader rd;
  gk_calib_blob_reader_init(&rd, b.data(), &h);
  std::uint8_t side = 0;
  gk_calib_blob_text serial{};
  gk_calib_blob_origin origin{};
  ASSERT_EQ(gk_calib_blob_read_device(&rd, &side, &serial, nullptr), GK_CALIB_BLOB_OK);
  EXPECT_EQ(std::string(serial.chars, serial.length), rec.serial);
  ASSERT_EQ(gk_calib_blob_read_origin(&rd, &origin, nullptr), GK_CALIB_BLOB_OK);
  EXPECT_EQ(std::string(origin.library_version.chars, origin.library_version.length),
            rec.library_version);
  EXPECT_EQ(*utc_from_unix_seconds(origin.created_unix_s), rec.created_utc);
  int with_reason = 0;
  for (unsigned i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) {
    if (((origin.unit_mask >> i) & 1u) == 0) continue;
    gk_calib_blob_unit u;
    gk_calib_blob_text reason;
    ASSERT_EQ(gk_calib_blob_read_unit_record(&rd, i, &u, &reason, nullptr), GK_CALIB_BLOB_OK);
    EXPECT_EQ(std::string(reason.chars, reason.length), rec.units[i]->quality.reason);
    with_reason += reason.length > 0 ? 1 : 0;
  }
  EXPECT_GT(with_reason, 0) << "the golden record has a reason text";
}

TEST(CalibBlobC, HeaderCheckNamesEachRefusalAndItsFields) {
  const Bytes good = encode(test::make_record(3));
  gk_calib_blob_header h;
  gk_calib_blob_problem p;
  ASSERT_EQ(gk_calib_blob_check_header(good.data(), good.size(), &h, &p), GK_CALIB_BLOB_OK);
  EXPECT_EQ(h.magic, GK_CALIB_BLOB_MAGIC);
  EXPECT_EQ(h.version_major, GK_CALIB_BLOB_VERSION_MAJOR);
  EXPECT_EQ(h.version_minor, GK_CALIB_BLOB_VERSION_MINOR);
  EXPECT_EQ(h.length, good.size());
  EXPECT_EQ(h.crc, h.stored_crc);
  EXPECT_EQ(p.status, GK_CALIB_BLOB_OK);

  EXPECT_EQ(gk_calib_blob_check_header(good.data(), 15, &h, &p), GK_CALIB_BLOB_TRUNCATED);
  EXPECT_EQ(h.length, 0u) << "nothing is read from a blob shorter than its header";
  EXPECT_EQ(gk_calib_blob_check_header(nullptr, 0, &h, nullptr), GK_CALIB_BLOB_TRUNCATED);

  Bytes b = good;
  b[0] ^= 0x01u;
  EXPECT_EQ(gk_calib_blob_check_header(b.data(), b.size(), &h, &p), GK_CALIB_BLOB_BAD_MAGIC);
  EXPECT_EQ(h.magic, GK_CALIB_BLOB_MAGIC ^ 0x01u);

  b = good;
  b[4] = 2;
  EXPECT_EQ(gk_calib_blob_check_header(b.data(), b.size(), &h, &p), GK_CALIB_BLOB_BAD_VERSION);
  EXPECT_EQ(h.version_major, 2u);
  EXPECT_EQ(p.offset, 4u);

  b = good;
  b[8] = 8, b[9] = b[10] = b[11] = 0;
  EXPECT_EQ(gk_calib_blob_check_header(b.data(), b.size(), &h, &p), GK_CALIB_BLOB_BAD_LENGTH);
  EXPECT_EQ(h.length, 8u);

  b = good;
  b.pop_back();
  EXPECT_EQ(gk_calib_blob_check_header(b.data(), b.size(), &h, &p), GK_CALIB_BLOB_TRUNCATED);
  EXPECT_EQ(p.offset, 8u) << "the length field says more than there is";
  b = good;
  b.push_back(0);
  EXPECT_EQ(gk_calib_blob_check_header(b.data(), b.size(), &h, &p), GK_CALIB_BLOB_BAD_LENGTH);

  b = good;
  b.back() ^= 0x80u;
  EXPECT_EQ(gk_calib_blob_check_header(b.data(), b.size(), &h, &p), GK_CALIB_BLOB_BAD_CRC);
  EXPECT_NE(h.crc, h.stored_crc);
  EXPECT_EQ(p.offset, 12u);
}

}  // namespace
}  // namespace gk::store
