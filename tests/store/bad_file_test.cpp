// SPDX-License-Identifier: Apache-2.0
// Bad calibration files (issue 6, "Bad input, nothing lost"): each gives the right error, naming
// the file, the JSON path and the problem, and leaves the file exactly as it was (bytes and
// modification time) with no other file appearing.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fcntl.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "store/calibration_store.hpp"
#include "store/test_records.hpp"

namespace gk::store {
namespace {

using Json = nlohmann::ordered_json;
using skeleton::Side;
using test::kTestSerial;
using test::make_record;

using test::listing;
using test::read_bytes;

class StoreBadFile : public ::testing::Test {
 protected:
  StoreBadFile() : store_(dir_.path() / "cfg") {}

  std::filesystem::path path() const { return store_.path_for(kTestSerial, Side::Left); }

  std::string good_text() const { return encode_calibration_json(make_record(30)); }

  Json good_json() const { return Json::parse(good_text()); }

  // Writes @p bytes as the device's file, with a fixed modification time in the past.
  void put(const std::string &bytes) {
    std::filesystem::create_directories(path().parent_path());
    std::ofstream(path(), std::ios::binary | std::ios::trunc) << bytes;
    const timespec times[2] = {{1600000000, 111111111}, {1600000000, 123456789}};
    ASSERT_EQ(::utimensat(AT_FDCWD, path().c_str(), times, 0), 0);
    bytes_ = bytes;
  }
  void put(const Json &j) { put(j.dump(2)); }

  // Loads and checks the error; returns its message. The file must be untouched.
  std::string expect_error(StoreErrorCode code, const std::vector<std::string> &needles) {
    const auto before = listing(path().parent_path());
    const LoadResult r = store_.load(kTestSerial, Side::Left);
    EXPECT_FALSE(r.ok());
    if (r.ok()) return {};
    EXPECT_EQ(store_error_code_name(r.error->code), store_error_code_name(code))
        << r.error->message;
    const std::string &m = r.error->message;
    EXPECT_EQ(m.rfind(path().string() + ": ", 0), 0u)
        << "message does not start with the file: " << m;
    for (const std::string &n : needles) EXPECT_NE(m.find(n), std::string::npos) << m;
    EXPECT_EQ(read_bytes(path()), bytes_);
    struct stat st {};
    EXPECT_EQ(::stat(path().c_str(), &st), 0);
    EXPECT_EQ(st.st_mtim.tv_sec, 1600000000);
    EXPECT_EQ(st.st_mtim.tv_nsec, 123456789);
    EXPECT_EQ(listing(path().parent_path()), before);
    return m;
  }

  test::ScratchDir dir_;
  CalibrationStore store_;
  std::string bytes_;
};

TEST_F(StoreBadFile, CorruptJsonGivesTheByteOffset) {
  std::string text = good_text();
  const std::size_t at = text.find("\"units\"");
  text.insert(at, "@");
  put(text);
  expect_error(StoreErrorCode::Corrupt, {"corrupt JSON at byte " + std::to_string(at), "line "});
}

TEST_F(StoreBadFile, TruncatedFile) {
  const std::string text = good_text();
  for (std::size_t length : {text.size() / 2, std::size_t{1}, text.size() - 3}) {
    put(text.substr(0, length));
    expect_error(StoreErrorCode::Corrupt, {"truncated"});
  }
}

TEST_F(StoreBadFile, EmptyFile) {
  put(std::string());
  expect_error(StoreErrorCode::Corrupt, {"truncated: the file is empty"});
}

TEST_F(StoreBadFile, WrongTypeNamesTheJsonPath) {
  Json j = good_json();
  j["units"]["index_distal"]["accel"]["correction"][2][1] = "0.5";
  put(j);
  expect_error(StoreErrorCode::Corrupt,
               {"units.index_distal.accel.correction[2][1]: expected a number, found string"});
}

TEST_F(StoreBadFile, WrongShapeAndIntegerFields) {
  Json j = good_json();
  j["units"]["hand"]["mag"]["bias_uT"] = Json::array({1.0, 2.0});
  put(j);
  expect_error(StoreErrorCode::Corrupt, {"units.hand.mag.bias_uT: expected 3 elements, found 2"});
  j = good_json();
  j["units"]["hand"]["ranges"]["gyro_full_scale_dps"] = 300;
  put(j);
  expect_error(StoreErrorCode::Corrupt,
               {"units.hand.ranges.gyro_full_scale_dps: 300 is not one of 250"});
  j = good_json();
  j["device"]["hardware_id"] = 1.5;
  put(j);
  expect_error(StoreErrorCode::Corrupt, {"device.hardware_id: expected an integer"});
  j = good_json();
  j["units"]["hand"]["ranges"]["mag_asa"][0] = 256;
  put(j);
  expect_error(StoreErrorCode::Corrupt, {"units.hand.ranges.mag_asa[0]: 256 is outside [0, 255]"});
}

TEST_F(StoreBadFile, MissingField) {
  Json j = good_json();
  j["units"]["hand"]["mag"].erase("field_norm_uT");
  put(j);
  expect_error(StoreErrorCode::Corrupt, {"units.hand.mag.field_norm_uT: missing field"});
  j = good_json();
  j.erase("device");
  put(j);
  expect_error(StoreErrorCode::Corrupt, {"device: missing field"});
}

TEST_F(StoreBadFile, UnknownFieldOfTheSameVersion) {
  Json j = good_json();
  j["units"]["hand"]["accel"]["bias_m_s"] = Json::array({0.0, 0.0, 0.0});  // a typo
  put(j);
  // The key is not a name of the format: the path gives its position, not its text.
  expect_error(StoreErrorCode::Corrupt, {"units.hand.accel.<key 3>: unknown field (the fields "
                                         "here are correction, bias_m_s2)"});
  j = good_json();
  j["units"]["hand"]["accel"]["bias_uT"] = Json::array({0.0, 0.0, 0.0});  // another sensor's
  put(j);
  expect_error(StoreErrorCode::Corrupt, {"units.hand.accel.bias_uT: unknown field"});
}

TEST_F(StoreBadFile, NonFiniteNumbers) {
  std::string text = good_text();
  const std::string key = "\"field_norm_uT\": ";
  const std::size_t at = text.find(key) + key.size();
  const std::size_t end = text.find_first_of(",\n", at);
  text.replace(at, end - at, "1e999");
  put(text);
  expect_error(StoreErrorCode::Corrupt, {".mag.field_norm_uT: non-finite number"});

  Json j = good_json();
  j["units"]["forearm"]["gyro"]["bias_rad_s"][0] = nullptr;  // what dump() makes of a NaN
  put(j);
  expect_error(StoreErrorCode::Corrupt,
               {"units.forearm.gyro.bias_rad_s[0]: expected a number, found null"});
}

TEST_F(StoreBadFile, ForeignSchema) {
  Json j = good_json();
  j["schema"] = "vendor-x-imu-offsets";
  put(j);
  const std::string m = expect_error(
      StoreErrorCode::VersionMismatch,
      {"schema: foreign schema: another string (expected the string \"glovekit-calibration\")"});
  EXPECT_EQ(m.find("vendor"), std::string::npos) << m;  // the file's value is not quoted
  j["schema"] = Json::object({{"name", "x"}});
  put(j);
  expect_error(StoreErrorCode::VersionMismatch, {"schema: foreign schema: found object"});
  put(std::string(R"({"name": "something else", "values": [1, 2, 3]})"));
  expect_error(StoreErrorCode::VersionMismatch, {"not a GloveKit calibration file"});
  put(std::string("[1, 2, 3]"));
  expect_error(StoreErrorCode::Corrupt, {"expected a JSON object, found array"});
}

TEST_F(StoreBadFile, NewerMajorVersion) {
  Json j = good_json();
  j["version"] = "2.0";
  j["units"] = "a layout this library does not know";
  put(j);
  expect_error(StoreErrorCode::VersionMismatch,
               {"version: schema version 2.0 is not readable", "newer GloveKit"});
  j["version"] = "one";
  put(j);
  expect_error(StoreErrorCode::Corrupt, {"version: not of the form major.minor"});
  // Parts of 10 digits would overflow a 32-bit long (Windows' std::stol threw out_of_range).
  j["version"] = "9999999999.0";
  put(j);
  expect_error(StoreErrorCode::Corrupt, {"version: not of the form major.minor"});
  j["version"] = "999999999.0";
  put(j);
  expect_error(StoreErrorCode::VersionMismatch, {"version: schema version 999999999.0 is not"});
}

TEST_F(StoreBadFile, NewerMinorVersionWithAppendedFieldsLoads) {
  Json j = good_json();
  j["version"] = "1.7";
  j["units"]["hand"]["temperature_C"] = 31.5;
  j["appended_in_1_7"] = Json::object();
  put(j);
  const LoadResult r = store_.load(kTestSerial, Side::Left);
  ASSERT_TRUE(r.ok()) << r.error->message;
  EXPECT_TRUE(bit_identical(*r.record, make_record(30)));
  EXPECT_EQ(read_bytes(path()), bytes_);
}

TEST_F(StoreBadFile, OtherDevice) {
  Json j = good_json();
  j["device"]["serial"] = "GK-OTHER-0002";
  put(j);
  std::string m = expect_error(
      StoreErrorCode::OtherDevice,
      {"device.serial: the file is another glove's: its serial number is not \"GK-TEST/0001\""});
  EXPECT_EQ(m.find("OTHER"), std::string::npos) << m;  // the file's serial is not quoted
  j = good_json();
  j["device"]["side"] = "right";
  put(j);
  expect_error(StoreErrorCode::OtherDevice,
               {"device.side: the file belongs to the right glove, not to the left glove"});
  // Serials that sanitise to the same file name are told apart by the file's own field.
  put(good_text());
  const LoadResult r = store_.load("GK-TEST_0001", Side::Left);
  ASSERT_EQ(store_.path_for("GK-TEST_0001", Side::Left), path());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error->code, StoreErrorCode::OtherDevice);
}

TEST_F(StoreBadFile, UnknownUnitName) {
  Json j = good_json();
  j["units"]["pinky_toe"] = j["units"]["hand"];
  put(j);
  // The key is the last of "units": its position is the path, its text is not quoted.
  const std::string last = "units.<key " + std::to_string(j["units"].size()) + ">";
  std::string m = expect_error(StoreErrorCode::Corrupt, {last + ": unknown unit name"});
  EXPECT_EQ(m.find("pinky"), std::string::npos) << m;
  // A hostile key cannot put control characters or fake lines into the message.
  j = good_json();
  j["units"]["hand\n[error] forged"] = j["units"]["hand"];
  put(j);
  m = expect_error(StoreErrorCode::Corrupt, {last + ": unknown unit name"});
  EXPECT_EQ(m.find('\n'), std::string::npos);
  EXPECT_EQ(m.find("forged"), std::string::npos);
}

TEST_F(StoreBadFile, SingularAndImplausibleMatrices) {
  Json j = good_json();
  j["units"]["hand"]["accel"]["correction"] = Json::array(
      {Json::array({1.0, 0.0, 0.0}), Json::array({2.0, 0.0, 0.0}), Json::array({0.0, 0.0, 1.0})});
  put(j);
  expect_error(StoreErrorCode::Corrupt, {"units.hand.accel.correction: matrix is not invertible"});
  j = good_json();
  j["units"]["hand"]["gyro"]["correction"] = Json::array(
      {Json::array({5.0, 0.0, 0.0}), Json::array({0.0, 1.0, 0.0}), Json::array({0.0, 0.0, 1.0})});
  put(j);
  expect_error(StoreErrorCode::Corrupt, {"units.hand.gyro.correction: implausible matrix"});
  j = good_json();
  j["units"]["hand"]["accel"]["bias_m_s2"][2] = 1000.0;
  put(j);
  expect_error(StoreErrorCode::Corrupt, {"units.hand.accel.bias_m_s2[2]: implausible bias"});
}

TEST_F(StoreBadFile, DuplicatedKey) {
  std::string text = good_text();
  const std::string key = "\"serial\": ";
  text.insert(text.find(key), "\"serial\": \"GK-SHADOW\",\n    ");
  put(text);
  expect_error(StoreErrorCode::Corrupt, {"device.serial: duplicated key"});
}

TEST_F(StoreBadFile, BadPoseQuaternion) {
  Json j = good_json();
  j["pose"]["units"]["hand"]["q_segment_from_imu_wxyz"] = Json::array({0.5, 0.5, 0.5, 0.6});
  put(j);
  expect_error(StoreErrorCode::Corrupt,
               {"pose.units.hand.q_segment_from_imu_wxyz: not a unit quaternion"});
}

TEST_F(StoreBadFile, FileTooLarge) {
  put(good_text() + std::string(kMaxCalibrationFileBytes, ' '));
  expect_error(StoreErrorCode::Corrupt, {"larger than any calibration file"});
}

TEST_F(StoreBadFile, NotARegularFile) {
  std::filesystem::create_directories(path());
  const LoadResult r = store_.load(kTestSerial, Side::Left);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error->code, StoreErrorCode::Io);
  EXPECT_NE(r.error->message.find(path().string()), std::string::npos);
}

TEST_F(StoreBadFile, MissingFileIsNotFoundAndCreatesNothing) {
  const LoadResult r = store_.load(kTestSerial, Side::Left);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error->code, StoreErrorCode::NotFound);
  EXPECT_NE(r.error->message.find(path().string()), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(store_.directory()));  // a load creates no directory
}

TEST(StoreErrorCodes, MapOntoCResults) {
  EXPECT_EQ(to_errc(StoreErrorCode::NotFound), util::Errc::not_found);
  EXPECT_EQ(to_errc(StoreErrorCode::Corrupt), util::Errc::corrupt_data);
  EXPECT_EQ(to_errc(StoreErrorCode::VersionMismatch), util::Errc::version_mismatch);
  EXPECT_EQ(to_errc(StoreErrorCode::OtherDevice), util::Errc::corrupt_data);
  EXPECT_EQ(to_errc(StoreErrorCode::Invalid), util::Errc::invalid_argument);
  EXPECT_EQ(to_errc(StoreErrorCode::Io), util::Errc::io);
}

}  // namespace
}  // namespace gk::store
