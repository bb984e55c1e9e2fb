// SPDX-License-Identifier: Apache-2.0
// Calibration storage through the C API (issue 6 items 2 and 4): a calibration saved, the device
// closed and opened again comes back from the file; a bad file (corrupt, truncated, foreign schema,
// another glove's) leaves the device uncalibrated and the file as it was, with a message naming
// both; reset retires the file to .bak; an aborted run changes nothing stored; a recording does not
// pick up this computer's file unless asked. Each test works in its own GLOVEKIT_CONFIG_DIR.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>
#include <pthread.h>
#include <stdlib.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "store/calibration_json.hpp"
#include "store/calibration_record.hpp"
#include "support/config_dir_fixture.hpp"
#include "support/synthetic_recording.hpp"

namespace {

namespace fs = std::filesystem;

/// The simulator's glove of seed 1, right side (glove_sim.cpp: "SIM-<R|L>-<seed>").
constexpr const char *kSimSerial = "SIM-R-0001";
constexpr std::uint32_t kAllUnits = (1u << GK_UNITS_PER_SIDE) - 1u;

std::string read_bytes(const fs::path &p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_bytes(const fs::path &p, const std::string &bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
}

std::set<std::string> listing(const fs::path &dir) {
  std::set<std::string> names;
  for (const auto &e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

std::string last_error() { return gk_last_error_message(); }

/// A valid record for a glove measuring at the simulator's ranges (+-2000 deg/s, +-16 g): every
/// unit near-nominal with a small gyro bias, and (if asked) the identity pose calibration.
gk::store::CalibrationRecord make_record(const std::string &serial, bool with_pose) {
  gk::store::CalibrationRecord r;
  r.serial = serial;
  r.side = gk::skeleton::Side::Right;
  r.created_utc = "2026-12-01T10:00:00Z";
  r.library_version = gk::store::library_version_string();
  r.firmware_version = "0.1.0";
  r.hardware_id = 0x53494D01u;
  for (auto &unit : r.units) {
    gk::store::UnitRecord u;
    u.calibration = gk::calibration::nominal_calibration(gk::calibration::SensorRanges{});
    u.calibration.gyro.bias = Eigen::Vector3d(0.001, -0.002, 0.0015);
    u.quality.accepted = true;
    unit = u;
  }
  if (with_pose) {
    r.pose =
        gk::store::PoseRecord{"2026-12-01T10:05:00Z", gk::skeleton::SideCalibration::identity()};
  }
  return r;
}

class StorageApi : public gk::test::ConfigDirApiTest {
 protected:
  StorageApi() : ConfigDirApiTest("storage") {}
  fs::path file() const {
    return dir_ / (std::string("calibration-") + kSimSerial + "-right.json");
  }
  gk_calibration_info info(gk_side side = GK_SIDE_RIGHT) const {
    gk_calibration_info i{};
    i.struct_size = sizeof i;
    EXPECT_EQ(gk_calibration_get_info(device_, side, &i), GK_OK) << last_error();
    return i;
  }
  /// A frame produced after everything handed over so far has been taken (two frames on: the
  /// next one may have begun before the handoff).
  gk_frame fresh_frame() const {
    gk_frame f{};
    f.struct_size = sizeof f;
    EXPECT_EQ(gk_device_wait_frame(device_, GK_SIDE_RIGHT, 0, 10'000'000'000, &f), GK_OK);
    const std::uint64_t after = f.index + 1;
    EXPECT_EQ(gk_device_wait_frame(device_, GK_SIDE_RIGHT, after, 10'000'000'000, &f), GK_OK);
    return f;
  }
  /// Units of @p f flagged GK_UNIT_FLAG_UNCALIBRATED, as a mask.
  static std::uint32_t uncalibrated(const gk_frame &f) {
    std::uint32_t mask = 0;
    for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      if (f.units[u].flags & GK_UNIT_FLAG_UNCALIBRATED) mask |= 1u << u;
    }
    return mask;
  }
  /// Runs a pose calibration that finishes by itself (the default motion opens with the holds;
  /// the engine learns each gyro bias at the first hold, so nominal scales will do).
  void pose_calibrate() {
    ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH),
              GK_OK);
    ASSERT_EQ(gk_device_start(device_), GK_OK);
    gk_calibration_report report{};
    report.struct_size = sizeof report;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while ((gk_calibration_get_report(device_, &report) != GK_OK || report.ok != 1) &&
           std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (report.ok != 1) gk_calibration_cancel(device_);  // the holds were not found
    ASSERT_EQ(report.kind, GK_CALIBRATION_POSE);
    ASSERT_EQ(report.ok, 1u) << report.message;
  }
  void expect_uncalibrated(const char *why) {
    SCOPED_TRACE(why);
    const gk_calibration_info i = info();
    EXPECT_EQ(i.source, GK_CALIBRATION_SOURCE_FACTORY);
    EXPECT_EQ(i.calibrated_units, 0u);
    EXPECT_EQ(i.has_pose, 0u);
    EXPECT_EQ(i.pose_source, GK_CALIBRATION_SOURCE_FACTORY);
    gk_hand_pose p{};
    p.struct_size = sizeof p;
    EXPECT_EQ(gk_device_get_latest_pose(device_, GK_SIDE_RIGHT, &p), GK_ERROR_BAD_STATE);
  }
};

TEST_F(StorageApi, AFreshGloveIsFactoryAndSaysWhereItsFileWouldBe) {
  open("sim://?realtime=0&side=right&factory=0");
  const gk_calibration_info i = info();
  EXPECT_EQ(i.side, GK_SIDE_RIGHT);
  EXPECT_EQ(i.source, GK_CALIBRATION_SOURCE_FACTORY);
  EXPECT_EQ(i.unsaved, 0u);
  EXPECT_STREQ(i.created_utc, "");
  EXPECT_STREQ(i.message, "");  // a missing file is no error
  EXPECT_EQ(fs::path(i.path), file());
  EXPECT_FALSE(fs::exists(file()));
  EXPECT_EQ(gk_calibration_save(device_, nullptr), GK_ERROR_BAD_STATE);  // nothing to save
  EXPECT_NE(last_error().find("no glove has a calibration"), std::string::npos) << last_error();
  EXPECT_TRUE(listing(dir_).empty());
  EXPECT_EQ(gk_calibration_load(device_, nullptr), GK_ERROR_NOT_FOUND);
  EXPECT_NE(last_error().find(file().string()), std::string::npos) << last_error();
}

TEST_F(StorageApi, ArgumentsAreChecked) {
  open("sim://?realtime=0&side=right&factory=0");
  gk_calibration_info i{};
  EXPECT_EQ(gk_calibration_get_info(nullptr, GK_SIDE_RIGHT, &i), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_get_info(device_, GK_SIDE_RIGHT, nullptr), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_get_info(device_, GK_SIDE_RIGHT, &i), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("struct_size"), std::string::npos);
  i.struct_size = sizeof i;
  EXPECT_EQ(gk_calibration_get_info(device_, static_cast<gk_side>(5), &i),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_get_info(device_, GK_SIDE_LEFT, &i), GK_ERROR_NOT_FOUND);
  EXPECT_EQ(gk_calibration_save(nullptr, nullptr), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_load(nullptr, nullptr), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_reset(nullptr, nullptr), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_save(device_, ""), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_load(device_, ""), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(gk_calibration_reset(device_, ""), GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("directory is empty"), std::string::npos) << last_error();
}

// The whole chain on the simulated glove: a sensor calibration run, saved; opened again (another
// motion, the same glove) it comes from the file, and a pose calibration of that session is added
// and saved; opened once more, both come from the file and poses flow without any new run.
TEST_F(StorageApi, SavedCalibrationComesBackWhenTheGloveIsOpenedAgain) {
  open("sim://?realtime=0&side=right&factory=0&motion=wizard");
  ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_SENSORS, 0), GK_OK);
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  gk_frame f{};
  f.struct_size = sizeof f;
  ASSERT_EQ(gk_device_wait_frame(device_, GK_SIDE_RIGHT, 0, 10'000'000'000, &f), GK_OK);
  EXPECT_EQ(uncalibrated(f), kAllUnits);
  const std::int64_t t0_us = f.device_time_us;
  while (f.device_time_us - t0_us < 56'600'000) {  // the wizard's sweep ends at 56.5 s
    ASSERT_EQ(gk_device_wait_frame(device_, GK_SIDE_RIGHT, f.index, 10'000'000'000, &f), GK_OK);
  }
  EXPECT_EQ(gk_calibration_save(device_, nullptr), GK_ERROR_BAD_STATE);  // during the run
  EXPECT_NE(last_error().find("calibration run is going"), std::string::npos) << last_error();
  EXPECT_FALSE(fs::exists(file()));
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  ASSERT_EQ(gk_calibration_finish(device_, &report), GK_OK) << last_error();

  gk_calibration_info i = info();
  EXPECT_EQ(i.source, GK_CALIBRATION_SOURCE_SESSION);
  EXPECT_EQ(i.calibrated_units, kAllUnits);
  EXPECT_EQ(i.unsaved, 1u);
  EXPECT_EQ(i.has_pose, 0u);
  EXPECT_TRUE(gk::store::is_utc_iso8601(i.created_utc)) << i.created_utc;
  const std::string sensors_made = i.created_utc;
  EXPECT_EQ(uncalibrated(fresh_frame()), 0u);
  ASSERT_EQ(gk_calibration_save(device_, nullptr), GK_OK) << last_error();
  i = info();
  EXPECT_EQ(i.source, GK_CALIBRATION_SOURCE_HOST_FILE);
  EXPECT_EQ(i.unsaved, 0u);
  EXPECT_STREQ(i.created_utc, sensors_made.c_str());
  ASSERT_TRUE(fs::exists(file()));
  {
    const gk::store::DecodeResult saved = gk::store::decode_calibration_json(
        read_bytes(file()), file().string(),
        gk::store::DeviceIdentity{kSimSerial, gk::skeleton::Side::Right});
    ASSERT_TRUE(saved.ok()) << saved.error->message;
    EXPECT_EQ(saved.record->created_utc, sensors_made);
    EXPECT_EQ(saved.record->firmware_version, "0.1.0");
    EXPECT_EQ(saved.record->hardware_id, 0x53494D01u);
    EXPECT_EQ(saved.record->library_version, gk::store::library_version_string());
    EXPECT_FALSE(saved.record->pose.has_value());
    for (const auto &unit : saved.record->units) {
      ASSERT_TRUE(unit.has_value());
      EXPECT_TRUE(unit->quality.accepted);
      EXPECT_GT(unit->quality.accel_residual_rms_fraction, 0.0);  // from the run's report
      EXPECT_LT(unit->quality.accel_residual_rms_fraction, 0.01);
      EXPECT_GT(unit->quality.gyro_bias_norm_rad_s, 0.0);
    }
  }

  // The same glove (seed 1), opened with the default motion: its sensors come from the file.
  open("sim://?realtime=0&side=right&factory=0");
  i = info();
  EXPECT_EQ(i.source, GK_CALIBRATION_SOURCE_HOST_FILE);
  EXPECT_EQ(i.calibrated_units, kAllUnits);
  EXPECT_EQ(i.unsaved, 0u);
  EXPECT_STREQ(i.message, "");
  EXPECT_STREQ(i.created_utc, sensors_made.c_str());
  pose_calibrate();
  i = info();
  EXPECT_EQ(i.source, GK_CALIBRATION_SOURCE_HOST_FILE);
  EXPECT_EQ(i.pose_source, GK_CALIBRATION_SOURCE_SESSION);
  EXPECT_EQ(i.has_pose, 1u);
  EXPECT_EQ(i.unsaved, 1u);
  EXPECT_GE(std::string(i.created_utc), sensors_made);
  const std::string pose_made = i.created_utc;
  ASSERT_EQ(gk_calibration_save(device_, nullptr), GK_OK) << last_error();
  EXPECT_EQ(info().pose_source, GK_CALIBRATION_SOURCE_HOST_FILE);
  EXPECT_TRUE(fs::exists(file().string() + ".bak"));  // the sensors-only version

  open("sim://?realtime=0&side=right&factory=0");
  i = info();
  EXPECT_EQ(i.source, GK_CALIBRATION_SOURCE_HOST_FILE);
  EXPECT_EQ(i.pose_source, GK_CALIBRATION_SOURCE_HOST_FILE);
  EXPECT_EQ(i.calibrated_units, kAllUnits);
  EXPECT_EQ(i.has_pose, 1u);
  EXPECT_EQ(i.unsaved, 0u);
  EXPECT_STREQ(i.created_utc, pose_made.c_str());
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  EXPECT_EQ(uncalibrated(fresh_frame()), 0u);
  gk_hand_pose p{};
  p.struct_size = sizeof p;
  EXPECT_EQ(gk_device_wait_pose(device_, GK_SIDE_RIGHT, 0, 10'000'000'000, &p), GK_OK)
      << last_error();  // no new pose calibration needed
}

TEST_F(StorageApi, BadFilesLeaveTheGloveUncalibratedAndTheFileAsItWas) {
  const std::string good = gk::store::encode_calibration_json(make_record(kSimSerial, true));
  std::string foreign = good;
  foreign.replace(foreign.find("glovekit-calibration"), 20, "acme-glove-settings!");
  std::string other = good;
  other.replace(other.find(kSimSerial), 10, "SIM-R-0002");
  std::string wrong_type = good;  // the number in quotes: a string where a number belongs
  const std::size_t number_at = wrong_type.find("\"hardware_id\": ") + 15;
  wrong_type.insert(wrong_type.find(',', number_at), "\"");
  wrong_type.insert(number_at, "\"");
  struct Case {
    const char *name;
    std::string bytes;
    gk_result load;
    const char *says;  // part of the message that names the problem
  };
  const Case cases[] = {
      {"corrupt", wrong_type, GK_ERROR_CORRUPT_DATA, "hardware_id"},
      {"garbage",
       "\x7f"
       "ELF not a calibration at all",
       GK_ERROR_CORRUPT_DATA, "JSON"},
      {"truncated", good.substr(0, good.size() / 2), GK_ERROR_CORRUPT_DATA, "truncated"},
      {"foreign schema", foreign, GK_ERROR_VERSION_MISMATCH, "schema"},
      {"other glove", other, GK_ERROR_CORRUPT_DATA, "device.serial"},
  };
  for (const Case &c : cases) {
    SCOPED_TRACE(c.name);
    write_bytes(file(), c.bytes);
    open("sim://?realtime=0&side=right&factory=0");  // opens all the same
    expect_uncalibrated("after open");
    gk_calibration_info i = info();
    const std::string message = i.message;
    EXPECT_NE(message.find(file().string()), std::string::npos) << message;
    EXPECT_NE(message.find(c.says), std::string::npos) << message;
    EXPECT_EQ(gk_calibration_load(device_, nullptr), c.load);
    EXPECT_NE(last_error().find(file().string()), std::string::npos) << last_error();
    EXPECT_NE(last_error().find(c.says), std::string::npos) << last_error();
    expect_uncalibrated("after load");
    ASSERT_EQ(gk_device_start(device_), GK_OK);
    EXPECT_EQ(uncalibrated(fresh_frame()), kAllUnits);
    EXPECT_EQ(read_bytes(file()), c.bytes);  // left exactly as it was
    EXPECT_EQ(listing(dir_), std::set<std::string>{file().filename().string()});
  }
  // The good file, for contrast, is used.
  write_bytes(file(), good);
  open("sim://?realtime=0&side=right&factory=0");
  const gk_calibration_info i = info();
  EXPECT_EQ(i.source, GK_CALIBRATION_SOURCE_HOST_FILE);
  EXPECT_EQ(i.calibrated_units, kAllUnits);
  EXPECT_EQ(i.has_pose, 1u);
  EXPECT_STREQ(i.created_utc, "2026-12-01T10:05:00Z");  // the newer part: the pose
  EXPECT_STREQ(i.message, "");
}

// Issue 18 item 1: a calibration file of deeply nested arrays ({"schema": [[[...]]]}, 140 KB,
// under the 1 MiB limit) crashed gk_device_open with a stack overflow; on a thread with a 256 KiB
// stack a 10 KB file was enough. It is a bad file like any other: not used, the glove opens and
// streams uncalibrated, the message names the file and the problem, the file stays as it was.
TEST_F(StorageApi, ADeeplyNestedFileIsNotUsedAndTheGloveOpensAndStreams) {
  const auto nested = [](std::size_t levels) {
    return std::string(levels, '[') + "0" + std::string(levels, ']');
  };
  std::string in_units = gk::store::encode_calibration_json(make_record(kSimSerial, true));
  in_units.insert(in_units.find("\"units\": ") + 9, "{\"hand\": " + nested(70'000) + "}, \"x\": ");
  const std::string cases[] = {"{\"schema\": " + nested(70'000) + "}", in_units};
  for (const std::string &bytes : cases) {
    ASSERT_GT(bytes.size(), 140'000u);
    write_bytes(file(), bytes);
    open("sim://?realtime=0&side=right&factory=0");  // opens all the same
    expect_uncalibrated("after open");
    const std::string message = info().message;
    EXPECT_NE(message.find(file().string()), std::string::npos) << message;
    EXPECT_NE(message.find("nested deeper than 32 levels"), std::string::npos) << message;
    ASSERT_EQ(gk_device_start(device_), GK_OK);
    EXPECT_EQ(uncalibrated(fresh_frame()), kAllUnits);
    EXPECT_EQ(gk_calibration_load(device_, nullptr), GK_ERROR_CORRUPT_DATA);
    EXPECT_NE(last_error().find("nested deeper than 32 levels"), std::string::npos) << last_error();
    EXPECT_EQ(read_bytes(file()), bytes);
    close();
  }

  // The 10 KB file, opened and loaded from a thread with a 256 KiB stack.
  const std::string small = "{\"schema\": " + nested(5'000) + "}";
  write_bytes(file(), small);
  struct Opened {
    gk_result open = GK_OK, load = GK_OK;
    std::string message;
  } opened;
  pthread_attr_t attr;
  ASSERT_EQ(pthread_attr_init(&attr), 0);
  ASSERT_EQ(pthread_attr_setstacksize(&attr, 256 * 1024), 0);
  pthread_t thread;
  const auto body = [](void *arg) -> void * {
    auto &o = *static_cast<Opened *>(arg);
    gk_device *device = nullptr;
    o.open = gk_device_open(&device, "sim://?realtime=0&side=right&factory=0");
    if (o.open != GK_OK) return nullptr;
    gk_calibration_info i{};
    i.struct_size = sizeof i;
    gk_calibration_get_info(device, GK_SIDE_RIGHT, &i);
    o.message = i.message;
    o.load = gk_calibration_load(device, nullptr);
    gk_device_close(device);
    return nullptr;
  };
  ASSERT_EQ(pthread_create(&thread, &attr, body, &opened), 0);
  ASSERT_EQ(pthread_join(thread, nullptr), 0);
  pthread_attr_destroy(&attr);
  EXPECT_EQ(opened.open, GK_OK);
  EXPECT_EQ(opened.load, GK_ERROR_CORRUPT_DATA);
  EXPECT_NE(opened.message.find("nested deeper than 32 levels"), std::string::npos)
      << opened.message;
}

TEST_F(StorageApi, LoadOverASessionCalibrationTakesTheFileAndAMissingFileKeepsIt) {
  open("sim://?realtime=0&side=right&factory=0");
  pose_calibrate();
  const fs::path empty = dir_ / "empty";
  fs::create_directory(empty);
  EXPECT_EQ(gk_calibration_load(device_, empty.c_str()), GK_ERROR_NOT_FOUND);
  EXPECT_NE(last_error().find("keeps what it had"), std::string::npos) << last_error();
  gk_calibration_info i = info();
  EXPECT_EQ(i.has_pose, 1u);
  EXPECT_EQ(i.pose_source, GK_CALIBRATION_SOURCE_SESSION);
  EXPECT_EQ(i.unsaved, 1u);
  // A file without a pose calibration replaces the session's whole calibration.
  write_bytes(file(), gk::store::encode_calibration_json(make_record(kSimSerial, false)));
  ASSERT_EQ(gk_calibration_load(device_, nullptr), GK_OK) << last_error();
  i = info();
  EXPECT_EQ(i.source, GK_CALIBRATION_SOURCE_HOST_FILE);
  EXPECT_EQ(i.calibrated_units, kAllUnits);
  EXPECT_EQ(i.has_pose, 0u);
  EXPECT_EQ(i.unsaved, 0u);
  gk_hand_pose p{};
  p.struct_size = sizeof p;
  EXPECT_EQ(gk_device_get_latest_pose(device_, GK_SIDE_RIGHT, &p), GK_ERROR_BAD_STATE);
  EXPECT_EQ(uncalibrated(fresh_frame()), 0u);
}

TEST_F(StorageApi, ResetGoesToFactoryAndKeepsTheFileAsBackup) {
  const std::string good = gk::store::encode_calibration_json(make_record(kSimSerial, true));
  write_bytes(file(), good);
  open("sim://?realtime=0&side=right&factory=0");
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  EXPECT_EQ(uncalibrated(fresh_frame()), 0u);
  gk_hand_pose p{};
  p.struct_size = sizeof p;
  ASSERT_EQ(gk_device_wait_pose(device_, GK_SIDE_RIGHT, 0, 10'000'000'000, &p), GK_OK);
  ASSERT_EQ(gk_calibration_reset(device_, nullptr), GK_OK) << last_error();
  expect_uncalibrated("after reset");
  EXPECT_EQ(gk_device_wait_pose(device_, GK_SIDE_RIGHT, 0, 1'000'000, &p), GK_ERROR_BAD_STATE);
  EXPECT_EQ(uncalibrated(fresh_frame()), kAllUnits);
  EXPECT_EQ(info().unsaved, 0u);
  EXPECT_FALSE(fs::exists(file()));
  EXPECT_EQ(read_bytes(file().string() + ".bak"), good);     // nothing destroyed
  EXPECT_EQ(gk_calibration_reset(device_, nullptr), GK_OK);  // again: nothing to retire
  open("sim://?realtime=0&side=right&factory=0");
  expect_uncalibrated("after reopening");
}

// The glove keeps its own copy (issue 6 item 3): a save writes it, a load without the host file
// (another PC) takes it and says so, a reset retires it too.
TEST_F(StorageApi, TheGlovesOwnCopyTravelsWithItAndResetRetiresIt) {
  open("sim://?realtime=0&side=right&factory=0");
  pose_calibrate();
  ASSERT_EQ(gk_calibration_save(device_, nullptr), GK_OK) << last_error();
  gk_calibration_info i = info();
  EXPECT_EQ(i.device_copy, 1u) << i.message;
  EXPECT_STREQ(i.message, "");
  // "The next PC": no host file at all.
  const fs::path other_pc = dir_ / "other-pc";
  fs::create_directory(other_pc);
  ASSERT_EQ(gk_calibration_load(device_, other_pc.c_str()), GK_OK) << last_error();
  i = info();
  EXPECT_EQ(i.has_pose, 1u);
  EXPECT_EQ(i.pose_source, GK_CALIBRATION_SOURCE_DEVICE);
  EXPECT_EQ(i.device_copy, 1u);
  EXPECT_TRUE(listing(other_pc).empty());  // a load writes nothing
  // A bad host file next to a good glove copy: the glove's copy is used, the file's problem told.
  write_bytes(other_pc / file().filename(), "{ not json");
  ASSERT_EQ(gk_calibration_load(device_, other_pc.c_str()), GK_OK) << last_error();
  i = info();
  EXPECT_EQ(i.pose_source, GK_CALIBRATION_SOURCE_DEVICE);
  EXPECT_NE(std::string(i.message).find(file().filename().string()), std::string::npos)
      << i.message;
  EXPECT_EQ(read_bytes(other_pc / file().filename()), "{ not json");  // left as it was
  ASSERT_EQ(gk_calibration_reset(device_, nullptr), GK_OK) << last_error();
  EXPECT_EQ(info().device_copy, 0u);
  fs::remove(other_pc / file().filename());
  EXPECT_EQ(gk_calibration_load(device_, other_pc.c_str()), GK_ERROR_NOT_FOUND);
  expect_uncalibrated("after reset, with neither copy");
}

TEST_F(StorageApi, StorageIsRefusedDuringARunAndAnAbortedRunChangesNothingStored) {
  const std::string good = gk::store::encode_calibration_json(make_record(kSimSerial, true));
  write_bytes(file(), good);
  open("sim://?realtime=0&side=right&factory=0");
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  const auto check_unchanged = [&](const char *after) {
    SCOPED_TRACE(after);
    const gk_calibration_info i = info();
    EXPECT_EQ(i.source, GK_CALIBRATION_SOURCE_HOST_FILE);
    EXPECT_EQ(i.pose_source, GK_CALIBRATION_SOURCE_HOST_FILE);
    EXPECT_EQ(i.calibrated_units, kAllUnits);
    EXPECT_EQ(i.unsaved, 0u);
    EXPECT_EQ(read_bytes(file()), good);
    EXPECT_EQ(listing(dir_), std::set<std::string>{file().filename().string()});
  };
  for (gk_calibration_kind kind :
       {GK_CALIBRATION_SENSORS, GK_CALIBRATION_GYRO_BIAS, GK_CALIBRATION_POSE}) {
    SCOPED_TRACE(kind);
    ASSERT_EQ(gk_calibration_start(device_, kind, 0), GK_OK);
    EXPECT_EQ(gk_calibration_save(device_, nullptr), GK_ERROR_BAD_STATE);
    EXPECT_EQ(gk_calibration_load(device_, nullptr), GK_ERROR_BAD_STATE);
    EXPECT_EQ(gk_calibration_reset(device_, nullptr), GK_ERROR_BAD_STATE);
    EXPECT_NE(last_error().find("calibration run is going"), std::string::npos) << last_error();
    fresh_frame();  // the run sees frames
    ASSERT_EQ(gk_calibration_cancel(device_), GK_OK);
    check_unchanged("cancelled");
  }
  // A refused finish (a few frames of the default motion are not enough) changes nothing either.
  ASSERT_EQ(gk_calibration_start(device_, GK_CALIBRATION_SENSORS, 0), GK_OK);
  fresh_frame();
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  EXPECT_EQ(gk_calibration_finish(device_, &report), GK_ERROR_CALIBRATION_FAILED);
  EXPECT_EQ(gk_calibration_save(device_, nullptr), GK_ERROR_BAD_STATE);  // the run goes on
  ASSERT_EQ(gk_calibration_cancel(device_), GK_OK);
  check_unchanged("refused");
  EXPECT_EQ(uncalibrated(fresh_frame()), 0u);
}

TEST_F(StorageApi, ARecordingUsesThisComputersFileOnlyWhenAsked) {
  const fs::path recording = dir_ / "glove.gkrec";
  ASSERT_TRUE(gk::test::write_recording(recording.string(), 40));
  // The synthetic recording's glove is "TEST-R", right side, at +-2000 deg/s and +-16 g.
  const fs::path test_file = dir_ / "calibration-TEST-R-right.json";
  write_bytes(test_file, gk::store::encode_calibration_json(make_record("TEST-R", false)));
  open("replay://" + recording.string() + "?realtime=0");
  gk_calibration_info i = info();
  EXPECT_EQ(i.source, GK_CALIBRATION_SOURCE_FACTORY);
  EXPECT_EQ(fs::path(i.path), test_file);
  EXPECT_STREQ(i.message, "");
  open("replay://" + recording.string() + "?realtime=0&calibration=none");
  EXPECT_EQ(info().source, GK_CALIBRATION_SOURCE_FACTORY);
  open("replay://" + recording.string() + "?realtime=0&calibration=store");
  i = info();
  EXPECT_EQ(i.source, GK_CALIBRATION_SOURCE_HOST_FILE);
  EXPECT_EQ(i.calibrated_units, kAllUnits);
  close();
  gk_device *d = nullptr;
  EXPECT_EQ(gk_device_open(&d, ("replay://" + recording.string() + "?calibration=yes").c_str()),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find("calibration=yes"), std::string::npos) << last_error();
}

// A glove that announces itself again mid-stream (a reboot, its boot hello arriving late) is the
// same glove: it keeps the calibration loaded when it was opened.
TEST_F(StorageApi, TheSameGloveAnnouncingItselfAgainKeepsItsCalibration) {
  const fs::path recording = dir_ / "hello_twice.gkrec";
  {
    gk::transport::GkrecHeader header;
    header.start_host_ns = 5'000'000'000;
    const auto hello = gk::test::encode_info(gk::test::make_info(GK_PROTO_SIDE_RIGHT));
    header.links.push_back({"test://glove", hello});
    gk::transport::GkrecWriter writer;
    std::string error;
    ASSERT_TRUE(writer.open(recording.string(), header, error)) << error;
    for (std::uint32_t i = 0; i < 40; ++i) {
      const std::int64_t t_ns = header.start_host_ns + i * 10'000'000LL;
      if (i == 20) {
        ASSERT_TRUE(writer.write(0, t_ns, hello));
      }
      ASSERT_TRUE(writer.write(0, t_ns, gk::test::encode_raw(gk::test::make_raw(i))));
    }
    ASSERT_TRUE(writer.close());
  }
  write_bytes(dir_ / "calibration-TEST-R-right.json",
              gk::store::encode_calibration_json(make_record("TEST-R", false)));
  open("replay://" + recording.string() + "?realtime=0&calibration=store");
  ASSERT_EQ(gk_device_start(device_), GK_OK);
  gk_frame f{};
  f.struct_size = sizeof f;
  std::uint32_t seen_uncalibrated = 0;
  std::uint64_t frames = 0;
  while (gk_device_wait_frame(device_, GK_SIDE_RIGHT, f.index, 10'000'000'000, &f) == GK_OK) {
    seen_uncalibrated |= uncalibrated(f);
    ++frames;
  }
  EXPECT_EQ(f.index, 40u);  // every frame, also the 20 after the second hello
  EXPECT_GT(frames, 0u);
  EXPECT_EQ(seen_uncalibrated, 0u);
  EXPECT_EQ(info().calibrated_units, kAllUnits);
}

TEST_F(StorageApi, ASaveThatCannotWriteSaysWhichFileAndWhy) {
  open("sim://?realtime=0&side=right&factory=0");
  pose_calibrate();
  const fs::path blocker = dir_ / "not-a-directory";
  write_bytes(blocker, "x");
  EXPECT_EQ(gk_calibration_save(device_, blocker.c_str()), GK_ERROR_IO);
  EXPECT_NE(last_error().find(blocker.string()), std::string::npos) << last_error();
  EXPECT_EQ(info().unsaved, 1u);  // still only in this session
  EXPECT_EQ(info().pose_source, GK_CALIBRATION_SOURCE_SESSION);
  const fs::path other = dir_ / "elsewhere";
  ASSERT_EQ(gk_calibration_save(device_, other.c_str()), GK_OK) << last_error();
  EXPECT_TRUE(fs::exists(other / file().filename()));
  EXPECT_FALSE(fs::exists(file()));  // the default directory was not touched
}

// docs/body-model.md "Saved with the calibration": the lengths go into the file with the pose and
// come back with it; a damaged block of them costs a warning and the defaults, not the pose.
TEST_F(StorageApi, TheHandsLengthsAreSavedWithThePoseAndComeBack) {
  open("sim://?realtime=0&side=right&factory=0");
  gk_body_measurements m = GK_BODY_MEASUREMENTS_INIT;
  m.hand_length_m = 0.192f;
  m.forearm_length_m = 0.251f;
  ASSERT_EQ(gk_device_set_body_measurements(device_, &m), GK_OK) << last_error();
  gk_hand_geometry g{};
  g.struct_size = sizeof g;
  ASSERT_EQ(gk_device_get_hand_geometry(device_, GK_SIDE_RIGHT, &g), GK_OK);
  g.finger_phalanx_length_m[1][0] = 0.0512f;  // a long middle proximal phalanx
  g.thumb_cmc_m[1] = -0.0131f;
  ASSERT_EQ(gk_device_set_hand_geometry(device_, GK_SIDE_RIGHT, &g), GK_OK) << last_error();
  pose_calibrate();
  ASSERT_EQ(gk_calibration_save(device_, nullptr), GK_OK) << last_error();
  close();

  const auto reopened = [&] {
    open("sim://?realtime=0&side=right&factory=0");
    gk_hand_geometry got{};
    got.struct_size = sizeof got;
    EXPECT_EQ(gk_device_get_hand_geometry(device_, GK_SIDE_RIGHT, &got), GK_OK);
    return got;
  };
  gk_hand_geometry got = reopened();
  EXPECT_EQ(info().has_pose, 1u);
  EXPECT_EQ(std::memcmp(&got, &g, sizeof g), 0) << "the geometry came back exactly";
  gk_body_measurements mb{};
  mb.struct_size = sizeof mb;
  ASSERT_EQ(gk_device_get_body_measurements(device_, &mb), GK_OK);
  EXPECT_EQ(mb.hand_length_m, 0.192f);
  EXPECT_EQ(mb.forearm_length_m, 0.251f);
  close();

  // Damage the geometry block: the pose and the measurements load, the hand gets their defaults.
  std::ifstream in(file());
  std::stringstream text;
  text << in.rdbuf();
  in.close();
  gk::store::DecodeResult d = gk::store::decode_calibration_json(text.str(), "f");
  ASSERT_TRUE(d.ok()) << d.error->message;
  ASSERT_TRUE(d.record->pose && d.record->pose->geometry);
  std::string damaged = text.str();
  const std::size_t at = damaged.find("\"proximal_m\": ");
  ASSERT_NE(at, std::string::npos);
  damaged.insert(at + 14, "\"bent\", \"x\": ");
  {
    std::ofstream out(file(), std::ios::trunc);
    out << damaged;
  }
  got = reopened();
  const gk_calibration_info i = info();
  EXPECT_EQ(i.has_pose, 1u);
  EXPECT_EQ(i.pose_source, GK_CALIBRATION_SOURCE_HOST_FILE);
  EXPECT_NE(std::string(i.message).find("pose.hand_geometry.fingers.index"), std::string::npos)
      << i.message;
  gk_hand_geometry defaults{};
  defaults.struct_size = sizeof defaults;
  ASSERT_EQ(gk_hand_geometry_from_measurements(&m, &defaults), GK_OK);
  for (int f = 0; f < GK_FINGER_COUNT; ++f) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(got.finger_phalanx_length_m[f][k], defaults.finger_phalanx_length_m[f][k], 1e-7);
    }
  }
  ASSERT_EQ(gk_device_get_body_measurements(device_, &mb), GK_OK);
  EXPECT_EQ(mb.forearm_length_m, 0.251f);
}

// Each glove's file restores its own hand: a left hand someone set and a right hand with the
// defaults both come back, whichever file loads first.
TEST_F(StorageApi, EachGlovesFileRestoresItsOwnHand) {
  open("sim://?realtime=0&side=both&factory=0");
  gk_body_measurements m = GK_BODY_MEASUREMENTS_INIT;
  m.hand_width_m = 0.09f;
  ASSERT_EQ(gk_device_set_body_measurements(device_, &m), GK_OK) << last_error();
  gk_hand_geometry left{};
  left.struct_size = sizeof left;
  ASSERT_EQ(gk_device_get_hand_geometry(device_, GK_SIDE_LEFT, &left), GK_OK);
  left.finger_phalanx_length_m[3][2] = 0.012f;  // a short little distal phalanx
  ASSERT_EQ(gk_device_set_hand_geometry(device_, GK_SIDE_LEFT, &left), GK_OK) << last_error();
  gk_hand_geometry right_defaults{};
  right_defaults.struct_size = sizeof right_defaults;
  ASSERT_EQ(gk_hand_geometry_from_measurements(&m, &right_defaults), GK_OK);
  pose_calibrate();
  ASSERT_EQ(gk_calibration_save(device_, nullptr), GK_OK) << last_error();
  close();
  open("sim://?realtime=0&side=both&factory=0");
  EXPECT_EQ(info(GK_SIDE_LEFT).has_pose, 1u);
  EXPECT_EQ(info(GK_SIDE_RIGHT).has_pose, 1u);
  gk_hand_geometry got{};
  got.struct_size = sizeof got;
  ASSERT_EQ(gk_device_get_hand_geometry(device_, GK_SIDE_LEFT, &got), GK_OK);
  EXPECT_EQ(std::memcmp(&got, &left, sizeof got), 0) << "the left hand as it was set";
  ASSERT_EQ(gk_device_get_hand_geometry(device_, GK_SIDE_RIGHT, &got), GK_OK);
  EXPECT_EQ(std::memcmp(&got, &right_defaults, sizeof got), 0)
      << "the right hand: the defaults of the saved measurements";
}

}  // namespace
