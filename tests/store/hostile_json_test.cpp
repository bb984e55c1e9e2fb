// SPDX-License-Identifier: Apache-2.0
// Hostile calibration files (issue 18 items 1 and 8): nesting that crashed every open of the
// glove, objects of many keys, numbers out of range, and messages that quoted the file (of any
// file, through a symlink). The limits are docs/formats.md's ("Calibration file").
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "store/calibration_json.hpp"
#include "store/calibration_store.hpp"
#include "store/test_records.hpp"
#include "support/run_on_stack.hpp"

namespace gk::store {
namespace {

using Json = nlohmann::ordered_json;

/// @p levels arrays (or objects with the key "a") inside each other.
std::string nested(std::size_t levels, bool objects = false) {
  std::string out;
  out.reserve(levels * 6);
  for (std::size_t i = 0; i < levels; ++i) out += objects ? "{\"a\":" : "[";
  out += "0";
  for (std::size_t i = 0; i < levels; ++i) out += objects ? '}' : ']';
  return out;
}

/// A valid file's text with the value at @p pointer (a JSON pointer) replaced by @p raw text.
std::string with_raw_value(const std::string &pointer, const std::string &raw,
                           const std::string &version = "1.0") {
  Json j = Json::parse(encode_calibration_json(test::make_record(30)));
  j["version"] = version;
  j[Json::json_pointer(pointer)] = "@@RAW@@";
  std::string text = j.dump(2);
  text.replace(text.find("\"@@RAW@@\""), 9, raw);
  return text;
}

using gk::test::run_on_stack;

bool contains(const std::string &text, const std::string &part) {
  return text.find(part) != std::string::npos;
}

// The issue's file: {"schema": [[[[...]]]]}, 140 KB. It was refused as a foreign schema whose
// message came from nlohmann's recursive dump(): a stack overflow (exit 139) in gk_device_open.
TEST(StoreHostileJson, TheIssuesNestedSchemaIsRefusedWithItsPosition) {
  const std::string text = "{\"schema\": " + nested(70'000) + "}";
  ASSERT_GT(text.size(), 140'000u);
  ASSERT_LT(text.size(), kMaxCalibrationFileBytes);
  const DecodeResult d = decode_calibration_json(text, "deep.json");
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.error->code, StoreErrorCode::Corrupt);
  // '{' is level 1, the '[' at byte 11 level 2, ... the one at byte 42 would be level 33.
  EXPECT_EQ(d.error->message,
            "deep.json: at byte 42 (line 1, column 43): nested deeper than 32 levels of objects "
            "and arrays (a calibration file has at most 6)");
}

TEST(StoreHostileJson, A10KBNestedFileIsRefusedOnA256KiBStack) {
  const std::string text = "{\"schema\": " + nested(5'000) + "}";
  ASSERT_LE(text.size(), 10'100u);
  DecodeResult d;
  run_on_stack(256 * 1024, [&] { d = decode_calibration_json(text, "deep.json"); });
  ASSERT_FALSE(d.ok());
  EXPECT_TRUE(contains(d.error->message, "nested deeper than 32 levels")) << d.error->message;
}

// Deep nesting in any field, and as the whole document, is refused the same way; all of it on a
// small stack (nothing recursive runs on the untrusted depth: parse, dump, destruction, walks).
TEST(StoreHostileJson, DeepNestingAnywhereIsRefused) {
  struct Case {
    const char *where;
    std::string text;
  };
  const std::string deep = nested(20'000);
  const std::string deep_objects = nested(20'000, true);
  const std::vector<Case> cases = {
      {"document", deep},
      {"document of objects", deep_objects},
      {"schema of objects", "{\"schema\": " + deep_objects + "}"},
      {"version", with_raw_value("/version", deep)},
      {"device", with_raw_value("/device", deep_objects)},
      {"device.serial", with_raw_value("/device/serial", deep)},
      {"created_utc", with_raw_value("/created_utc", deep)},
      {"units", with_raw_value("/units", deep)},
      {"units.hand", with_raw_value("/units/hand", deep_objects)},
      {"correction row", with_raw_value("/units/hand/accel/correction/1", deep)},
      {"correction element", with_raw_value("/units/hand/accel/correction/1/2", deep)},
      {"quality.reason", with_raw_value("/units/hand/quality/reason", deep)},
      {"pose.units.hand", with_raw_value("/pose/units/hand", deep)},
      {"a newer minor version's field", with_raw_value("/appended_in_1_7", deep, "1.7")},
      {"after a syntax error", "{\"schema\": @" + deep + "}"},
      {"unbalanced", "]]]]" + deep},
  };
  run_on_stack(256 * 1024, [&] {
    for (const Case &c : cases) {
      const DecodeResult d = decode_calibration_json(c.text, "deep.json");
      EXPECT_FALSE(d.ok()) << c.where;
      if (d.ok()) continue;
      EXPECT_EQ(d.error->code, StoreErrorCode::Corrupt) << c.where;
      EXPECT_TRUE(contains(d.error->message, "nested deeper than 32 levels"))
          << c.where << ": " << d.error->message;
    }
  });
}

// The limit is 32 levels, not less: a newer minor version may append nested fields.
TEST(StoreHostileJson, ThirtyTwoLevelsAreReadAndThirtyThreeAreNot) {
  // The root object is level 1: its field holds 31 arrays.
  const std::string at_limit = with_raw_value("/appended_in_1_7", nested(31), "1.7");
  const DecodeResult ok = decode_calibration_json(at_limit, "limit.json");
  ASSERT_TRUE(ok.ok()) << ok.error->message;
  EXPECT_TRUE(bit_identical(*ok.record, test::make_record(30)));
  const DecodeResult deeper =
      decode_calibration_json(with_raw_value("/appended_in_1_7", nested(32), "1.7"), "x.json");
  ASSERT_FALSE(deeper.ok());
  EXPECT_TRUE(contains(deeper.error->message, "nested deeper than 32 levels"));
}

// Brackets, braces and colons inside strings (escaped quotes included) are text, not structure.
TEST(StoreHostileJson, BracketsInStringsDoNotCount) {
  CalibrationRecord r = test::make_record(30);
  for (auto &u : r.units) {
    if (u) u->quality.reason = "\"[[[[{{{{:::" + std::string(100, '[') + "\\\"\\";
  }
  const DecodeResult d = decode_calibration_json(encode_calibration_json(r), "strings.json");
  ASSERT_TRUE(d.ok()) << d.error->message;
  EXPECT_TRUE(bit_identical(*d.record, r));
}

// An object of many keys: nlohmann's ordered_json inserts each by a linear search, so before the
// limit a 1 MiB object of 130000 keys took quadratic time; now it is refused at its 257th key.
TEST(StoreHostileJson, ObjectsOfMoreThan256KeysAreRefused) {
  const auto object_of = [](std::size_t keys) {
    std::string out = "{";
    for (std::size_t i = 0; i < keys; ++i) {
      out += (i == 0 ? "\"k" : ",\"k") + std::to_string(i) + "\":0";
    }
    return out + "}";
  };
  const DecodeResult ok =
      decode_calibration_json(with_raw_value("/appended_in_1_7", object_of(256), "1.7"), "x.json");
  ASSERT_TRUE(ok.ok()) << ok.error->message;
  const DecodeResult refused =
      decode_calibration_json(with_raw_value("/appended_in_1_7", object_of(257), "1.7"), "x.json");
  ASSERT_FALSE(refused.ok());
  EXPECT_TRUE(contains(refused.error->message,
                       "an object with more than 256 keys (a calibration "
                       "file's objects have at most 26)"))
      << refused.error->message;

  std::string big = object_of(85'000);
  ASSERT_LT(big.size(), kMaxCalibrationFileBytes);
  const auto start = std::chrono::steady_clock::now();
  const DecodeResult d = decode_calibration_json(big, "keys.json");
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_FALSE(d.ok());
  EXPECT_TRUE(contains(d.error->message, "at byte ")) << d.error->message;
  EXPECT_TRUE(contains(d.error->message, "more than 256 keys")) << d.error->message;
  std::printf("[ keys ] a %zu-byte object of 85000 keys refused in %.4f s\n", big.size(), seconds);
}

// Issue 18 item 8: a number below the smallest double reads as 0 (its sign kept), one beyond the
// largest is refused with its path (JSON has no infinity).
TEST(StoreHostileJson, NumbersBelowTheSmallestDoubleReadAsZero) {
  const DecodeResult tiny = decode_calibration_json(
      with_raw_value("/units/hand/quality/accel_residual_rms_fraction", "1e-400"), "x.json");
  ASSERT_TRUE(tiny.ok()) << tiny.error->message;
  const auto hand = static_cast<std::size_t>(skeleton::Segment::Hand);
  EXPECT_EQ(tiny.record->units[hand]->quality.accel_residual_rms_fraction, 0.0);
  const DecodeResult negative =
      decode_calibration_json(with_raw_value("/units/hand/gyro/bias_rad_s/0", "-1e-400"), "x.json");
  ASSERT_TRUE(negative.ok()) << negative.error->message;
  EXPECT_EQ(negative.record->units[hand]->calibration.gyro.bias(0), 0.0);
  EXPECT_TRUE(std::signbit(negative.record->units[hand]->calibration.gyro.bias(0)));
  const DecodeResult huge = decode_calibration_json(
      with_raw_value("/units/hand/gyro/bias_rad_s/0", "31415926535e400"), "x.json");
  ASSERT_FALSE(huge.ok());
  EXPECT_TRUE(contains(huge.error->message,
                       "units.hand.gyro.bias_rad_s[0]: non-finite number (beyond the range of a "
                       "double, about 1.8e308)"))
      << huge.error->message;
  EXPECT_FALSE(contains(huge.error->message, "31415926535")) << huge.error->message;
}

// Issue 18 item 8: no message carries bytes of the file. Each text has a marker where it fails.
TEST(StoreHostileJson, MessagesNeverQuoteTheFile) {
  const std::string s = "SeCrEt";
  const std::string q = "\"" + s + "\"";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"shadow", "root:$6$" + s + "$xyz:19000:0:99999:7:::\n"},
      {"control character in a string", "{\"a\": \"" + s + "\x01\"}"},
      {"truncated string", "{\"a\": \"" + s},
      {"garbage after a value", "{\"a\": 1" + s + "}"},
      {"bad escape", "{\"a\": \"" + s + "\\q\"}"},
      {"duplicated key", "{" + q + ": 1, " + q + ": 2}"},
      {"duplicated nested key", "{" + q + ": {" + q + ": 1, " + q + ": 2}}"},
      {"number overflow under a key", "{" + q + ": [1, 31415926535e999]}"},
      {"foreign schema", "{\"schema\": " + q + "}"},
      {"foreign schema array", "{\"schema\": [" + q + "]}"},
      {"too many keys", "{" + q + ": 0, \"x\": " +
                            [] {
                              std::string o = "{";
                              for (int i = 0; i < 300; ++i)
                                o += (i ? ",\"SeCrEt" : "\"SeCrEt") + std::to_string(i) + "\":1";
                              return o + "}";
                            }() +
                            "}"},
      {"version", with_raw_value("/version", q)},
      {"device.side", with_raw_value("/device/side", q)},
      {"device.serial type", with_raw_value("/device/serial", "[" + q + "]")},
      {"firmware_version", with_raw_value("/device/firmware_version", q)},
      {"created_utc", with_raw_value("/created_utc", q)},
      {"library_version", with_raw_value("/library_version", q)},
      {"pose.created_utc", with_raw_value("/pose/created_utc", q)},
      {"unit name", with_raw_value("/units/" + s, "{}")},
      {"pose unit name", with_raw_value("/pose/units/" + s, "{}")},
      {"unknown field", with_raw_value("/units/hand/mag/" + s, "0")},
      {"unknown field at the root", with_raw_value("/" + s, "0")},
      {"integer", with_raw_value("/device/hardware_id", q)},
      {"number", with_raw_value("/units/hand/mag/field_norm_uT", q)},
  };
  for (const auto &[what, text] : cases) {
    const DecodeResult d = decode_calibration_json(text, "file.json");
    ASSERT_FALSE(d.ok()) << what;
    EXPECT_FALSE(contains(d.error->message, s)) << what << ": " << d.error->message;
    EXPECT_FALSE(contains(d.error->message, "31415926535")) << what << ": " << d.error->message;
    EXPECT_FALSE(contains(d.error->message, "last read")) << what << ": " << d.error->message;
  }
  // nlohmann's own "expected" part, after the quote of the text last read, is kept.
  const DecodeResult garbage = decode_calibration_json("{\"a\": 1" + s + "}", "file.json");
  EXPECT_EQ(garbage.error->message,
            "file.json: corrupt JSON at byte 7 (line 1, column 8): syntax error while parsing "
            "object - invalid literal; expected '}'");
  // The file of another glove: the file's serial is not quoted, the expected one is.
  const std::string other = with_raw_value("/device/serial", q);
  const DecodeResult d =
      decode_calibration_json(other, "file.json", DeviceIdentity{"GK-1", skeleton::Side::Left});
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.error->code, StoreErrorCode::OtherDevice);
  EXPECT_FALSE(contains(d.error->message, s)) << d.error->message;
  EXPECT_TRUE(contains(d.error->message, "\"GK-1\"")) << d.error->message;
}

// Through the store, a calibration file that is a symlink to a private file (here a stand-in
// for /etc/shadow) gives an error that says nothing of that file's content.
TEST(StoreHostileJson, ASymlinkToAPrivateFileLeaksNothing) {
  test::ScratchDir dir;
  const std::filesystem::path secret = dir.path() / "shadow";
  const CalibrationStore store(dir.path() / "cfg");
  std::filesystem::create_directories(store.directory());
  const std::filesystem::path file = store.path_for("GK-1", skeleton::Side::Left);
  std::filesystem::create_symlink(secret, file);
  for (const std::string &content :
       {std::string("root:$6$SeCrEtSaLt$hash\n"),
        std::string("{\"SeCrEtKey\": 1, \"SeCrEtKey\": 2}"),
        std::string("{\"schema\": \"SeCrEtSchema\"}"), std::string("[\"SeCrEt\x02\"]")}) {
    std::ofstream(secret, std::ios::trunc | std::ios::binary) << content;
    const LoadResult r = store.load("GK-1", skeleton::Side::Left);
    ASSERT_FALSE(r.ok());
    EXPECT_FALSE(contains(r.error->message, "SeCrEt")) << r.error->message;
  }
}

}  // namespace
}  // namespace gk::store
