// SPDX-License-Identifier: Apache-2.0
// Body measurements and hand geometry saved with the pose calibration (schema 1.1,
// docs/formats.md "Calibration file", docs/body-model.md): bit-exact round trip, old files
// without them, and damaged blocks that cost a warning and the block, never the file.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "store/calibration_json.hpp"
#include "store/calibration_store.hpp"
#include "test_records.hpp"
#include "util/json_shape.hpp"

namespace gk::store {
namespace {

using Json = nlohmann::ordered_json;

CalibrationRecord body_record(std::uint64_t seed) {
  return test::with_body(test::make_record(2 * seed), seed);  // even seeds have a pose
}

/// The nesting depth of @p text's objects and arrays (outside strings).
std::size_t depth_of(const std::string &text) {
  return util::scan_json_shape(text, static_cast<std::size_t>(-1), static_cast<std::size_t>(-1))
      .depth;
}

TEST(StoreBody, MeasurementsAndGeometryRoundTripBitExactly) {
  for (std::uint64_t seed = 0; seed < 4; ++seed) {
    const CalibrationRecord r = body_record(seed);
    ASSERT_FALSE(validate(r).has_value()) << validate(r)->json_path << ": " << validate(r)->problem;
    const std::string text = encode_calibration_json(r);
    EXPECT_NE(text.find("\"version\": \"1.1\""), std::string::npos);
    EXPECT_NE(text.find("\"hand_geometry\""), std::string::npos);
    EXPECT_NE(text.find("\"body_measurements\""), std::string::npos);
    EXPECT_LE(depth_of(text), kCalibrationJsonLegalDepth);
    const DecodeResult d = decode_calibration_json(text, "body.json");
    ASSERT_TRUE(d.ok()) << d.error->message;
    EXPECT_TRUE(d.warnings.empty());
    EXPECT_TRUE(bit_identical(*d.record, r)) << "seed " << seed;
    ASSERT_TRUE(d.record->pose->geometry.has_value());
    EXPECT_TRUE(skeleton::bit_identical(*d.record->pose->geometry, *r.pose->geometry));
    // A changed length is a different record.
    CalibrationRecord other = r;
    other.pose->geometry->finger[2].distal_m += 1e-9;
    EXPECT_FALSE(bit_identical(other, r));
  }
}

TEST(StoreBody, TheStoreSavesAndLoadsThem) {
  test::ScratchDir dir;
  const CalibrationStore store(dir.path());
  const CalibrationRecord r = body_record(7);
  ASSERT_FALSE(store.save(r).has_value());
  const LoadResult loaded = store.load(r.serial, r.side);
  ASSERT_TRUE(loaded.ok()) << loaded.error->message;
  EXPECT_TRUE(loaded.warnings.empty());
  EXPECT_TRUE(bit_identical(*loaded.record, r));
  // An invalid geometry is never written.
  CalibrationRecord bad = r;
  bad.pose->geometry->thumb.metacarpal_m = 0.0;
  const auto refused = store.save(bad);
  ASSERT_TRUE(refused.has_value());
  EXPECT_EQ(refused->code, StoreErrorCode::Invalid);
  EXPECT_NE(refused->message.find("pose.hand_geometry"), std::string::npos) << refused->message;
  EXPECT_NE(refused->message.find("thumb.metacarpal_m"), std::string::npos) << refused->message;
}

TEST(StoreBody, AnOldFileWithoutThemStillLoads) {
  // What GloveKit 0.8 wrote: schema 1.0, a pose without lengths.
  const CalibrationRecord old = test::make_record(4);
  ASSERT_TRUE(old.pose.has_value());
  std::string text = encode_calibration_json(old);
  const std::string version = "\"version\": \"1.1\"";
  const std::size_t at = text.find(version);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, version.size(), "\"version\": \"1.0\"");
  const DecodeResult d = decode_calibration_json(text, "old.json");
  ASSERT_TRUE(d.ok()) << d.error->message;
  EXPECT_TRUE(d.warnings.empty());
  EXPECT_FALSE(d.record->pose->measurements.has_value());
  EXPECT_FALSE(d.record->pose->geometry.has_value());
  EXPECT_TRUE(bit_identical(*d.record, old));
  // A reader of 1.0 (GloveKit 0.8) takes a 1.1 file: it ignores fields of a newer minor version.
  // The same rule seen from here: a 1.9 file with a field we do not know loads.
  Json newer = Json::parse(encode_calibration_json(body_record(1)));
  newer["version"] = "1.9";
  newer["pose"]["hand_geometry"]["fingers"]["index"]["nail_m"] = 0.01;
  newer["pose"]["future_block"] = {{"a", 1}};
  const DecodeResult tolerant = decode_calibration_json(newer.dump(2), "newer.json");
  ASSERT_TRUE(tolerant.ok()) << tolerant.error->message;
  EXPECT_TRUE(tolerant.warnings.empty());
  EXPECT_TRUE(tolerant.record->pose->geometry.has_value());
}

struct Damage {
  const char *what;
  const char *path;  // expected in the warning
  void (*edit)(Json &pose);
  bool geometry;  // which block is lost
};

TEST(StoreBody, ADamagedBlockGivesAWarningAndTheRestLoads) {
  const Damage cases[] = {
      {"a string for a length", "pose.hand_geometry.fingers.index.proximal_m",
       [](Json &p) { p["hand_geometry"]["fingers"]["index"]["proximal_m"] = "long"; }, true},
      {"null (NaN written by another tool)", "pose.hand_geometry.thumb.distal_m",
       [](Json &p) { p["hand_geometry"]["thumb"]["distal_m"] = nullptr; }, true},
      {"a zero length", "fingers.middle.distal_m",
       [](Json &p) { p["hand_geometry"]["fingers"]["middle"]["distal_m"] = 0.0; }, true},
      {"a knuckle behind the wrist", "fingers.ring.mcp_m[2]",
       [](Json &p) { p["hand_geometry"]["fingers"]["ring"]["mcp_m"][2] = 0.01; }, true},
      {"a point of two coordinates", "pose.hand_geometry.thumb.cmc_m",
       [](Json &p) {
         p["hand_geometry"]["thumb"]["cmc_m"] = Json::array({0.0, 0.0});
       },
       true},
      {"a missing finger", "pose.hand_geometry.fingers.little",
       [](Json &p) { p["hand_geometry"]["fingers"].erase("little"); }, true},
      {"a missing joint radius", "pose.hand_geometry.joint_radius_m.palm",
       [](Json &p) { p["hand_geometry"]["joint_radius_m"].erase("palm"); }, true},
      {"an unknown joint", "pose.hand_geometry.joint_radius_m.<key 27>",
       [](Json &p) { p["hand_geometry"]["joint_radius_m"]["elbow_tip_x"] = 0.01; }, true},
      {"an unknown field", "pose.hand_geometry.<key 4>",
       [](Json &p) { p["hand_geometry"]["nails"] = true; }, true},
      {"not an object", "pose.hand_geometry", [](Json &p) { p["hand_geometry"] = 42; }, true},
      {"centimetres for metres", "hand_length_m",
       [](Json &p) { p["body_measurements"]["hand_length_m"] = 18.5; }, false},
      {"a missing measurement", "pose.body_measurements.shoulder_width_m",
       [](Json &p) { p["body_measurements"].erase("shoulder_width_m"); }, false},
  };
  const CalibrationRecord r = body_record(3);
  for (const Damage &c : cases) {
    SCOPED_TRACE(c.what);
    Json j = Json::parse(encode_calibration_json(r));
    c.edit(j["pose"]);
    const DecodeResult d = decode_calibration_json(j.dump(2), "damaged.json");
    ASSERT_TRUE(d.ok()) << d.error->message;
    ASSERT_EQ(d.warnings.size(), 1u);
    const std::string &w = d.warnings[0];
    EXPECT_EQ(w.rfind("damaged.json: ", 0), 0u) << w;
    EXPECT_NE(w.find(c.path), std::string::npos) << w;
    EXPECT_NE(w.find("not used"), std::string::npos) << w;
    // Only the damaged block is lost: the pose calibration and the other block load.
    CalibrationRecord expected = r;
    if (c.geometry) {
      expected.pose->geometry.reset();
    } else {
      expected.pose->measurements.reset();
    }
    EXPECT_TRUE(bit_identical(*d.record, expected));
  }
  // Damage outside the blocks still refuses the file, as before; so does a duplicated key
  // anywhere (the JSON itself is then ambiguous).
  Json j = Json::parse(encode_calibration_json(r));
  j["pose"]["q_world_from_body_wxyz"][0] = "one";
  EXPECT_FALSE(decode_calibration_json(j.dump(2), "damaged.json").ok());
  std::string text = encode_calibration_json(r);
  const std::size_t at = text.find("\"proximal_m\"");
  ASSERT_NE(at, std::string::npos);
  text.insert(at, "\"proximal_m\": 0.04, ");
  const DecodeResult dup = decode_calibration_json(text, "damaged.json");
  ASSERT_FALSE(dup.ok());
  EXPECT_NE(dup.error->message.find("duplicated key"), std::string::npos) << dup.error->message;
}

}  // namespace
}  // namespace gk::store
