// SPDX-License-Identifier: Apache-2.0
// Round trip of the calibration record through JSON: bit-exact doubles, every field, stable text.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

#include "store/calibration_json.hpp"
#include "store/test_records.hpp"

namespace gk::store {
namespace {

using test::make_record;

std::uint64_t bits(double v) {
  std::uint64_t b = 0;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

TEST(StoreJson, RoundTripIsBitExactForManyRecords) {
  for (std::uint64_t seed = 0; seed < 40; ++seed) {
    const CalibrationRecord r = make_record(seed);
    ASSERT_FALSE(validate(r).has_value()) << validate(r)->json_path << ": " << validate(r)->problem;
    const std::string text = encode_calibration_json(r);
    const DecodeResult d = decode_calibration_json(text, "mem.json");
    ASSERT_TRUE(d.ok()) << d.error->message;
    EXPECT_TRUE(bit_identical(r, *d.record)) << "seed " << seed;
    // Encoding the decoded record reproduces the text byte for byte.
    EXPECT_EQ(encode_calibration_json(*d.record), text);
  }
}

TEST(StoreJson, ExtremeDoublesRoundTripBitExactly) {
  CalibrationRecord r = make_record(7);
  UnitRecord &u = *r.units[static_cast<int>(skeleton::Segment::Hand)];
  u.calibration.accel.bias(0) = -0.0;
  u.calibration.accel.bias(1) = std::numeric_limits<double>::denorm_min();
  u.calibration.accel.bias(2) = -std::numeric_limits<double>::min();  // smallest normal
  u.calibration.accel.correction(0, 1) = 0.1;                         // not exact in binary
  u.calibration.accel.correction(1, 0) = std::nextafter(0.0, 1.0) * 12345.0;
  u.calibration.accel.correction(2, 2) = std::nextafter(1.0, 2.0);
  u.calibration.mag_field_norm_uT = std::nextafter(48.0, 0.0);
  u.quality.accel_residual_rms_fraction = std::numeric_limits<double>::max();
  u.quality.mag_residual_rms_fraction = 1.0 / 3.0;
  u.quality.gyro_bias_norm_rad_s = 0.0;
  ASSERT_FALSE(validate(r).has_value());

  const DecodeResult d = decode_calibration_json(encode_calibration_json(r), "mem.json");
  ASSERT_TRUE(d.ok()) << d.error->message;
  ASSERT_TRUE(bit_identical(r, *d.record));
  const UnitRecord &back = *d.record->units[static_cast<int>(skeleton::Segment::Hand)];
  EXPECT_EQ(bits(back.calibration.accel.bias(0)), bits(-0.0));  // the sign of zero survives
  EXPECT_EQ(bits(back.quality.accel_residual_rms_fraction),
            bits(std::numeric_limits<double>::max()));
}

TEST(StoreJson, BitIdenticalSeesOneUlp) {
  const CalibrationRecord a = make_record(3);
  CalibrationRecord b = a;
  EXPECT_TRUE(bit_identical(a, b));
  auto &m = b.units[static_cast<int>(skeleton::Segment::Forearm)]->calibration.mag.correction;
  m(1, 2) = std::nextafter(m(1, 2), 10.0);
  EXPECT_FALSE(bit_identical(a, b));
}

TEST(StoreJson, AbsentUnitsAndPoseStayAbsent) {
  CalibrationRecord r = make_record(11);  // odd seed: no pose
  ASSERT_FALSE(r.pose.has_value());
  r.units.fill(std::nullopt);
  r.units[static_cast<int>(skeleton::Segment::LittleDistal)] = make_record(12).units[0];
  const DecodeResult d = decode_calibration_json(encode_calibration_json(r), "mem.json");
  ASSERT_TRUE(d.ok()) << d.error->message;
  EXPECT_TRUE(bit_identical(r, *d.record));
  for (int i = 0; i < skeleton::kSegmentCount; ++i) {
    EXPECT_EQ(d.record->units[i].has_value(),
              i == static_cast<int>(skeleton::Segment::LittleDistal));
  }
  EXPECT_FALSE(d.record->pose.has_value());
}

TEST(StoreJson, PoseCalibrationRoundTripsWithUncalibratedUnitsAbsent) {
  const CalibrationRecord r = make_record(4);  // even seed: pose, unit 4 % 18 uncalibrated
  ASSERT_TRUE(r.pose.has_value());
  const std::string text = encode_calibration_json(r);
  const nlohmann::json j = nlohmann::json::parse(text);
  EXPECT_EQ(j["pose"]["units"].size(), static_cast<std::size_t>(skeleton::kSegmentCount - 1));
  EXPECT_FALSE(j["pose"]["units"].contains("thumb_proximal"));  // Segment 4
  const DecodeResult d = decode_calibration_json(text, "mem.json");
  ASSERT_TRUE(d.ok()) << d.error->message;
  EXPECT_TRUE(bit_identical(r, *d.record));
  EXPECT_FALSE(d.record->pose->calibration.unit_calibrated[4]);
  EXPECT_TRUE(d.record->pose->calibration.q_segment_from_imu[4].coeffs().isApprox(
      Eigen::Quaterniond::Identity().coeffs()));
}

TEST(StoreJson, TextIsHumanReadableWithUnitsInKeys) {
  const std::string text = encode_calibration_json(make_record(30));  // has hand, pose
  for (const char *key :
       {"\"schema\": \"glovekit-calibration\"", "\"version\": \"1.1\"", "\"serial\": ",
        "\"side\": \"left\"", "\"created_utc\": \"2026-12-13T11:05:", "\"bias_m_s2\": [",
        "\"bias_rad_s\": [", "\"bias_uT\": [", "\"field_norm_uT\": ", "\"gyro_full_scale_dps\": ",
        "\"accel_coverage_fraction\": ", "\"q_segment_from_imu_wxyz\": [", "\n    \"hand\": {\n"}) {
    EXPECT_NE(text.find(key), std::string::npos) << key;
  }
  // A correction matrix is three lines, one row each.
  const std::size_t c = text.find("\"correction\": [\n");
  ASSERT_NE(c, std::string::npos);
  const std::size_t end = text.find(']', text.find(']', text.find(']', c) + 1) + 1);
  std::size_t newlines = 0;
  for (std::size_t i = c; i < end; ++i) newlines += text[i] == '\n';
  EXPECT_EQ(newlines, 3u);
  EXPECT_EQ(text.back(), '\n');
}

TEST(StoreRecordValidate, NamesTheFieldOfEachProblem) {
  const auto problem_of = [](auto &&mutate) {
    CalibrationRecord r = make_record(6);
    mutate(r);
    const auto p = validate(r);
    return p ? p->json_path + ": " + p->problem : std::string("(valid)");
  };
  const int hand = static_cast<int>(skeleton::Segment::Hand);
  EXPECT_EQ(problem_of([](CalibrationRecord &r) { r.serial.clear(); }),
            "device.serial: empty serial number");
  EXPECT_NE(problem_of([](CalibrationRecord &r) {
              r.serial = std::string(25, 'A');
            }).find("device.serial: serial number longer than 24"),
            std::string::npos);
  EXPECT_NE(problem_of([](CalibrationRecord &r) { r.serial = "A\nB"; }).find("printable ASCII"),
            std::string::npos);
  EXPECT_NE(problem_of([](CalibrationRecord &r) {
              r.created_utc = "2026-02-30T00:00:00Z";
            }).find("created_utc:"),
            std::string::npos);
  EXPECT_NE(problem_of([](CalibrationRecord &r) {
              r.firmware_version = "1.2";
            }).find("device.firmware_version:"),
            std::string::npos);
  EXPECT_EQ(problem_of([&](CalibrationRecord &r) {
              r.units[hand]->calibration.accel.correction(2, 1) = std::nan("");
            }),
            "units.hand.accel.correction[2][1]: non-finite number");
  EXPECT_NE(problem_of([&](CalibrationRecord &r) {
              r.units[hand]->calibration.gyro.correction.setZero();
            }).find("units.hand.gyro.correction: matrix is not invertible"),
            std::string::npos);
  EXPECT_NE(problem_of([&](CalibrationRecord &r) {
              r.units[hand]->calibration.accel.correction(0, 0) *= -1.0;  // a reflection
            }).find("units.hand.accel.correction: matrix is not invertible with det > 0"),
            std::string::npos);
  EXPECT_NE(problem_of([&](CalibrationRecord &r) {
              r.units[hand]->calibration.mag.correction *= 20.0;
            }).find("units.hand.mag.correction: implausible matrix"),
            std::string::npos);
  EXPECT_NE(problem_of([&](CalibrationRecord &r) {
              r.units[hand]->calibration.gyro.bias(1) = 3.0;
            }).find("units.hand.gyro.bias_rad_s[1]: implausible bias"),
            std::string::npos);
  EXPECT_NE(problem_of([&](CalibrationRecord &r) {
              r.units[hand]->calibration.mag_field_norm_uT = -1.0;
            }).find("units.hand.mag.field_norm_uT:"),
            std::string::npos);
  EXPECT_NE(problem_of([&](CalibrationRecord &r) {
              r.units[hand]->quality.mag_coverage_fraction = 1.5;
            }).find("units.hand.quality.mag_coverage_fraction: 1.5 is outside [0, 1]"),
            std::string::npos);
  EXPECT_NE(problem_of([](CalibrationRecord &r) {
              r.pose->calibration.q_segment_from_imu[1].coeffs() *= 1.01;
            }).find("pose.units.forearm.q_segment_from_imu_wxyz: not a unit quaternion"),
            std::string::npos);
  EXPECT_EQ(problem_of([](CalibrationRecord &) {}), "(valid)");
}

TEST(StoreRecordHelpers, DatesAndVersions) {
  EXPECT_EQ(utc_iso8601(std::chrono::system_clock::time_point{}), "1970-01-01T00:00:00Z");
  EXPECT_EQ(utc_iso8601(std::chrono::system_clock::time_point{std::chrono::seconds{1797246300}}),
            "2026-12-14T11:05:00Z");
  EXPECT_TRUE(is_utc_iso8601(utc_iso8601(std::chrono::system_clock::now())));
  EXPECT_TRUE(is_utc_iso8601("2024-02-29T23:59:60Z"));
  EXPECT_FALSE(is_utc_iso8601("2023-02-29T00:00:00Z"));
  EXPECT_FALSE(is_utc_iso8601("2023-01-01 00:00:00Z"));
  EXPECT_FALSE(is_utc_iso8601("2023-01-01T00:00:00+01:00"));
  EXPECT_FALSE(is_utc_iso8601("2023-13-01T00:00:00Z"));
  EXPECT_TRUE(is_version_string(library_version_string()));
  EXPECT_TRUE(is_version_string("10.0.123"));
  EXPECT_FALSE(is_version_string("1.2"));
  EXPECT_FALSE(is_version_string("1.2.3.4"));
  EXPECT_FALSE(is_version_string("1.-2.3"));
  EXPECT_FALSE(is_version_string(""));
}

}  // namespace
}  // namespace gk::store
