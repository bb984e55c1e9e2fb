// SPDX-License-Identifier: Apache-2.0
// Recordings carry their calibration (issue 19 item 4, docs/recording.md "Calibration records"):
// the poses of a live run of the simulator (default sensor errors, realtime=0) with a stored
// calibration, or with calibrations loaded and reset while it records, are bit-identical to those
// of its replay; an old version 1.0 recording still replays; a damaged calibration record gives a
// warning naming the link and the record, and the glove's nominal calibration; calibration_file=
// (solve --calibration) and pose_calibration=none (solve --recalibrate) do what they say.
#include <glovekit/glovekit.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <string>
#include <vector>

#include "common/pose_csv.hpp"
#include "protocol/gk_protocol.h"
#include "store/calibration_store.hpp"
#include "transport/gkrec.hpp"

namespace {

namespace fs = std::filesystem;

std::string last_error() { return gk_last_error_message(); }

std::vector<std::uint8_t> read_all(const fs::path &p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_all(const fs::path &p, const std::vector<std::uint8_t> &bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char *>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

std::string sim_serial(gk_side side, int seed) {
  char s[32];
  std::snprintf(s, sizeof s, "SIM-%c-%04d", side == GK_SIDE_LEFT ? 'L' : 'R', seed % 10000);
  return s;
}

/// A stored calibration of the simulator's glove @p side of @p seed: every unit with its own
/// small accel and gyro corrections (as a sensor run leaves them), and a pose calibration facing
/// @p heading_rad with slightly tilted mountings (as a pose run leaves them).
gk::store::CalibrationRecord make_calibration(gk_side side, int seed, double heading_rad) {
  gk::store::CalibrationRecord r;
  r.serial = sim_serial(side, seed);
  r.side = side == GK_SIDE_LEFT ? gk::skeleton::Side::Left : gk::skeleton::Side::Right;
  r.created_utc = "2026-12-20T10:00:00Z";
  r.library_version = gk::store::library_version_string();
  r.firmware_version = "0.1.0";
  r.hardware_id = 0x53494D01u;
  for (std::size_t u = 0; u < r.units.size(); ++u) {
    gk::store::UnitRecord unit;
    unit.calibration = gk::calibration::nominal_calibration(gk::calibration::SensorRanges{});
    const double k = static_cast<double>(u) * 1e-3;
    unit.calibration.gyro.bias = Eigen::Vector3d(0.01 + k, -0.02, 0.015 - k);
    unit.calibration.accel.bias = Eigen::Vector3d(0.05, -0.03 + k, 0.02);
    unit.calibration.accel.correction(0, 0) = 1.01 + k;
    unit.quality.accepted = true;
    r.units[u] = unit;
  }
  gk::skeleton::SideCalibration pose = gk::skeleton::SideCalibration::identity();
  pose.q_world_from_body =
      Eigen::Quaterniond(Eigen::AngleAxisd(heading_rad, Eigen::Vector3d::UnitZ()));
  for (std::size_t u = 0; u < pose.q_segment_from_imu.size(); ++u) {
    pose.q_segment_from_imu[u] = Eigen::Quaterniond(
        Eigen::AngleAxisd(0.02 * static_cast<double>(u % 5), Eigen::Vector3d::UnitX()));
  }
  r.pose = gk::store::PoseRecord{"2026-12-20T10:05:00Z", pose};
  return r;
}

void store_calibration(const fs::path &dir, int seed, double heading_rad) {
  const gk::store::CalibrationStore store(dir);
  for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    auto error = store.save(make_calibration(side, seed, heading_rad));
    ASSERT_FALSE(error.has_value()) << error->message;
  }
}

/// Every pose the pose callback received, per side, in order.
struct Poses {
  std::mutex mutex;
  std::vector<gk_hand_pose> side[2];
  std::int64_t first_frame_device_us[2] = {-1, -1};  // t_s of `glovekit solve` counts from it
};

void on_frame(gk_device *, const gk_frame *frame, void *payload) {
  auto &p = *static_cast<Poses *>(payload);
  std::lock_guard lock(p.mutex);
  std::int64_t &t0 = p.first_frame_device_us[frame->side == GK_SIDE_LEFT ? 0 : 1];
  if (t0 < 0) t0 = frame->device_time_us;
}

void on_pose(gk_device *, const gk_hand_pose *pose, void *payload) {
  auto &p = *static_cast<Poses *>(payload);
  std::lock_guard lock(p.mutex);
  p.side[pose->side == GK_SIDE_LEFT ? 0 : 1].push_back(*pose);
}

/// What happens while a live run records (its stream threads keep running meanwhile).
struct Step {
  std::uint64_t after_frame = 0;  ///< of the right glove
  enum { Load, Reset } what = Load;
  fs::path directory;
};

/// Runs @p uri until both gloves end, the poses collected; @p record: record it (from before
/// the start, the way `glovekit record` and `glovekit sim --record` do).
void run(const std::string &uri, Poses &poses, const fs::path &record = {},
         const std::vector<Step> &steps = {}) {
  gk_device *device = nullptr;
  ASSERT_EQ(gk_device_open(&device, uri.c_str()), GK_OK) << last_error();
  ASSERT_EQ(gk_device_set_pose_callback(device, on_pose, &poses), GK_OK);
  ASSERT_EQ(gk_device_set_frame_callback(device, on_frame, &poses), GK_OK);
  if (!record.empty()) {
    ASSERT_EQ(gk_device_record_start(device, record.c_str()), GK_OK) << last_error();
  }
  ASSERT_EQ(gk_device_start(device), GK_OK) << last_error();
  std::size_t next_step = 0;
  for (gk_side side : {GK_SIDE_RIGHT, GK_SIDE_LEFT}) {
    std::uint64_t index = 0;
    for (;;) {
      gk_frame f{};
      f.struct_size = sizeof f;
      const gk_result r = gk_device_wait_frame(device, side, index, 2'000'000'000, &f);
      if (r == GK_ERROR_DISCONNECTED) break;
      ASSERT_EQ(r, GK_OK) << last_error();
      index = f.index;
      while (side == GK_SIDE_RIGHT && next_step < steps.size() &&
             index >= steps[next_step].after_frame) {
        const Step &s = steps[next_step++];
        const std::string dir = s.directory.string();
        if (s.what == Step::Load) {
          EXPECT_EQ(gk_calibration_load(device, dir.c_str()), GK_OK) << last_error();
        } else {
          EXPECT_EQ(gk_calibration_reset(device, dir.c_str()), GK_OK) << last_error();
        }
      }
    }
  }
  ASSERT_EQ(gk_device_stop(device), GK_OK);
  if (!record.empty()) {
    ASSERT_EQ(gk_device_record_stop(device), GK_OK) << last_error();
  }
  ASSERT_EQ(gk_device_set_pose_callback(device, nullptr, nullptr), GK_OK);
  ASSERT_EQ(gk_device_set_frame_callback(device, nullptr, nullptr), GK_OK);
  ASSERT_EQ(gk_device_close(device), GK_OK);
}

/// The pose CSV rows of one side, as `glovekit solve` writes them (samples/common/pose_csv).
std::vector<std::string> csv_rows(const Poses &poses, int s) {
  std::vector<std::string> rows;
  for (const gk_hand_pose &pose : poses.side[s]) {
    const double t_s =
        static_cast<double>(pose.device_time_us - poses.first_frame_device_us[s]) * 1e-6;
    std::string text;
    gk::pose_csv::append_rows(text, gk::pose_csv::from_joint_poses(t_s, pose.side, pose.joints));
    std::size_t from = 0;
    while (from < text.size()) {
      const std::size_t end = text.find('\n', from);
      rows.push_back(text.substr(from, end - from));
      from = end + 1;
    }
  }
  return rows;
}

/// `glovekit solve` of @p rec, its rows of each side in file order.
void solve_rows(const fs::path &rec, const fs::path &out, std::vector<std::string> (&rows)[2]) {
  const std::string command = std::string(GK_CLI) + " -q solve '" + rec.string() + "' --out '" +
                              out.string() + "' > /dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  std::ifstream in(out);
  std::string line;
  std::getline(in, line);  // the header
  while (std::getline(in, line)) {
    const std::size_t comma = line.find(',');
    const bool left = line.compare(comma + 1, 5, "left,") == 0;
    rows[left ? 0 : 1].push_back(line);
  }
}

/// Bit for bit: every field of every pose (floats compared by their bits).
void expect_identical(const Poses &live, const Poses &replay, const char *what,
                      bool compare_t_ns = true) {
  for (int s = 0; s < 2; ++s) {
    const auto &a = live.side[s];
    const auto &b = replay.side[s];
    ASSERT_EQ(a.size(), b.size()) << what << ", side " << s;
    std::size_t differing = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      const bool same =
          a[i].index == b[i].index && (!compare_t_ns || a[i].t_ns == b[i].t_ns) &&
          a[i].device_time_us == b[i].device_time_us && a[i].flags == b[i].flags &&
          a[i].measured_units == b[i].measured_units && a[i].dof_valid == b[i].dof_valid &&
          a[i].dof_at_limit == b[i].dof_at_limit &&
          std::memcmp(a[i].joint_angles_rad, b[i].joint_angles_rad, sizeof a[i].joint_angles_rad) ==
              0 &&
          std::memcmp(a[i].joints, b[i].joints, sizeof a[i].joints) == 0;
      if (!same && differing++ == 0) {
        ADD_FAILURE() << what << ", side " << s << ": pose " << i << " (frame " << a[i].index
                      << ") differs first";
      }
    }
    EXPECT_EQ(differing, 0u) << what << ", side " << s << " of " << a.size() << " poses";
  }
}

class GkrecCalibration : public ::testing::Test {
 protected:
  void SetUp() override {
    const char *tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp != nullptr ? tmp : "/tmp") + "/gk_rec_cal_XXXXXX";
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
    config_ = dir_ / "config";
    fs::create_directories(config_);
    // Every open of this process reads this store, never the user's.
    ASSERT_EQ(::setenv("GLOVEKIT_CONFIG_DIR", config_.c_str(), 1), 0);
    ASSERT_EQ(gk_init(nullptr), GK_OK);
  }
  void TearDown() override {
    EXPECT_EQ(gk_shutdown(), GK_OK);
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  static std::string sim(int seed, const char *motion, int frames) {
    return "sim://?seed=" + std::to_string(seed) + "&motion=" + motion +
           "&realtime=0&frames=" + std::to_string(frames);
  }
  static std::string replay(const fs::path &path, const std::string &extra = "") {
    return "replay://" + path.string() + "?realtime=0" + extra;
  }
  fs::path dir_, config_;
};

// (a) Three recordings, each bit for bit: a stored calibration in force from the open (two seeds
// and motions), and one whose calibration is loaded, reset and loaded again while it records.
// Their replays' poses equal the live pose callback's in every field; `glovekit solve` writes the
// live run's poses (its CSV's 6-7 decimals of them, row for row).
TEST_F(GkrecCalibration, ReplayGivesTheLiveRunsPosesBitForBit) {
  struct Case {
    int seed;
    const char *motion;
    std::vector<Step> steps;
  };
  const fs::path other = dir_ / "other";
  const fs::path empty = dir_ / "empty";
  fs::create_directories(other);
  fs::create_directories(empty);
  std::vector<Case> cases = {{3, "default", {}}, {8, "finger_waves", {}}, {5, "default", {}}};
  cases[2].steps = {{150, Step::Load, other}, {300, Step::Reset, empty}, {450, Step::Load, other}};
  for (const Case &c : cases) {
    SCOPED_TRACE("seed " + std::to_string(c.seed) + ", motion " + c.motion);
    std::error_code ec;
    fs::remove_all(config_, ec);
    fs::create_directories(config_);
    if (c.steps.empty()) {
      store_calibration(config_, c.seed, 0.6);
    } else {
      store_calibration(other, c.seed, -1.1);  // loaded mid-run; nothing stored at the open
    }
    const fs::path rec = dir_ / ("live-" + std::to_string(c.seed) + ".gkrec");
    Poses live;
    run(sim(c.seed, c.motion, 600), live, rec, c.steps);
    // Poses from the first frame with a stored pose calibration; after the first load otherwise.
    EXPECT_GT(live.side[0].size(), c.steps.empty() ? 599u : 100u);
    EXPECT_GT(live.side[1].size(), c.steps.empty() ? 599u : 100u);
    // The store is emptied: what the replay uses is the recording's own calibration.
    fs::remove_all(config_, ec);
    fs::create_directories(config_);
    Poses replayed;
    run(replay(rec), replayed);
    expect_identical(live, replayed, "replay");
    Poses again;
    run(replay(rec), again);
    expect_identical(live, again, "second replay");
    // glovekit solve: its pose CSV (6-7 decimals) is the live run's poses written so.
    std::vector<std::string> solved[2];
    solve_rows(rec, dir_ / "solved.csv", solved);
    for (int s = 0; s < 2; ++s) {
      const std::vector<std::string> want = csv_rows(live, s);
      EXPECT_GT(want.size(), 100u * GK_JOINT_COUNT);
      ASSERT_EQ(solved[s].size(), want.size()) << "side " << s;
      std::size_t differing = 0;
      for (std::size_t i = 0; i < want.size(); ++i) differing += solved[s][i] != want[i];
      EXPECT_EQ(differing, 0u) << "side " << s << ": solve rows unlike the live run's";
    }
  }
}

/// @p in rewritten as a version 1.0 file (the format before calibration records): the same header
/// and wire records, no calibration record, written as version 1.0.
std::vector<std::uint8_t> as_version_1(const fs::path &in) {
  gk::transport::GkrecReader reader;
  gk::transport::GkrecError error;
  EXPECT_TRUE(reader.open(in.string(), error)) << error.message;
  const fs::path out = in.string() + ".v1";
  {
    gk::transport::GkrecWriter writer;
    std::string why;
    gk::transport::GkrecHeader header = reader.header();
    header.format_minor = 0;
    EXPECT_TRUE(writer.open(out.string(), header, why)) << why;
    gk::transport::GkrecReader::Record r;
    while (reader.next(r)) {
      if (r.kind == gk::transport::GkrecKind::Wire) writer.write(r.link, r.host_ns, r.data);
    }
    EXPECT_TRUE(writer.close()) << writer.error();
  }
  std::vector<std::uint8_t> bytes = read_all(out);
  EXPECT_EQ(bytes[8], 1);
  EXPECT_EQ(bytes[9], 0);  // the version 1.0 file: u16 1 at offset 8
  return bytes;
}

// (b) A version 1.0 recording (no calibration records) still replays, on the nominal calibration
// as before, and solves with a calibration file given for it (solve --calibration).
TEST_F(GkrecCalibration, OldVersionOneRecordingStillReplays) {
  store_calibration(config_, 3, 0.6);
  const fs::path rec = dir_ / "live.gkrec";
  Poses live;
  run(sim(3, "default", 400), live, rec);
  const fs::path old = dir_ / "old.gkrec";
  write_all(old, as_version_1(rec));
  const fs::path files = dir_ / "files";
  fs::rename(config_, files);
  fs::create_directories(config_);

  gk_device *device = nullptr;
  ASSERT_EQ(gk_device_open(&device, replay(old).c_str()), GK_OK) << last_error();
  gk_calibration_info info{};
  info.struct_size = sizeof info;
  ASSERT_EQ(gk_calibration_get_info(device, GK_SIDE_RIGHT, &info), GK_OK);
  EXPECT_EQ(info.calibrated_units, 0u);  // a 1.0 file says nothing of its calibration
  EXPECT_EQ(info.has_pose, 0u);
  ASSERT_EQ(gk_device_start(device), GK_OK);
  gk_frame f{};
  f.struct_size = sizeof f;
  std::uint64_t index = 0;
  while (gk_device_wait_frame(device, GK_SIDE_RIGHT, index, 2'000'000'000, &f) == GK_OK) {
    index = f.index;
  }
  EXPECT_EQ(index, 400u);  // every frame of the recording
  ASSERT_EQ(gk_device_close(device), GK_OK);

  // With the calibration the live run had, given as files: the live run's poses.
  Poses replayed;
  const std::string extra =
      "&calibration_file=" +
      (files / ("calibration-" + sim_serial(GK_SIDE_RIGHT, 3) + "-right.json")).string() +
      "&calibration_file2=" +
      (files / ("calibration-" + sim_serial(GK_SIDE_LEFT, 3) + "-left.json")).string();
  run(replay(old, extra), replayed);
  expect_identical(live, replayed, "version 1.0 file with --calibration");
}

/// The byte offset of calibration record @p n (0: the first) of the file in @p bytes.
std::size_t calibration_record_at(const std::vector<std::uint8_t> &bytes, int n) {
  std::size_t at =
      bytes[12] | bytes[13] << 8 | bytes[14] << 16 | static_cast<std::size_t>(bytes[15]) << 24;
  while (at + 16 <= bytes.size()) {
    const std::size_t len = bytes[at + 2] | bytes[at + 3] << 8;
    if (bytes[at + 1] == 1 && n-- == 0) return at;
    at += 16 + len;
  }
  return 0;
}

// (c) A damaged calibration record (its CRC broken, or a valid CRC over a calibration the store's
// reader refuses): the recording replays, the glove of that link on its nominal calibration, the
// other glove on its recorded one, and gk_calibration_get_info says which link, which record and
// what is wrong, without a byte of the file.
TEST_F(GkrecCalibration, DamagedCalibrationRecordWarnsAndUsesNominal) {
  store_calibration(config_, 3, 0.6);
  const fs::path rec = dir_ / "live.gkrec";
  Poses live;
  run(sim(3, "default", 200), live, rec);
  fs::remove_all(config_);
  fs::create_directories(config_);
  const std::vector<std::uint8_t> good = read_all(rec);
  const std::size_t at = calibration_record_at(good, 0);
  ASSERT_GT(at, 0u);
  const std::uint8_t link = good[at];

  struct Damage {
    const char *name;
    bool fix_crc;
    const char *expect;
  };
  for (const Damage &d : {Damage{"bit flip", false, "CRC-32C does not match"},
                          Damage{"bad JSON", true, "calibration JSON"}}) {
    SCOPED_TRACE(d.name);
    std::vector<std::uint8_t> bad = good;
    const std::size_t len = bad[at + 2] | bad[at + 3] << 8;
    bad[at + 16 + 24 + len / 2] ^= 0x5A;  // inside the JSON text
    if (d.fix_crc) {
      std::uint32_t crc = gk_proto_crc32c(0, bad.data() + at, 12);
      crc = gk_proto_crc32c(crc, bad.data() + at + 16, len);
      for (int i = 0; i < 4; ++i)
        bad[at + 12 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(crc >> (8 * i));
    }
    const fs::path damaged = dir_ / "damaged.gkrec";
    write_all(damaged, bad);
    gk_device *device = nullptr;
    ASSERT_EQ(gk_device_open(&device, replay(damaged).c_str()), GK_OK) << last_error();
    for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
      gk_calibration_info info{};
      info.struct_size = sizeof info;
      ASSERT_EQ(gk_calibration_get_info(device, side, &info), GK_OK);
      const std::string message = info.message;
      const bool hit = message.find("calibration record 0") != std::string::npos;
      if (hit) {
        EXPECT_NE(message.find("link " + std::to_string(link)), std::string::npos) << message;
        EXPECT_NE(message.find("byte offset " + std::to_string(at)), std::string::npos) << message;
        EXPECT_NE(message.find(d.expect), std::string::npos) << message;
        EXPECT_NE(message.find("nominal calibration"), std::string::npos) << message;
        EXPECT_EQ(info.calibrated_units, 0u);
        EXPECT_EQ(info.has_pose, 0u);
        EXPECT_EQ(message.find("glovekit-calibration"), std::string::npos) << "file bytes echoed";
      } else {
        EXPECT_EQ(info.calibrated_units, (1u << GK_UNITS_PER_SIDE) - 1u) << message;
        EXPECT_EQ(info.has_pose, 1u);
      }
    }
    // Exactly one glove was hit.
    int hits = 0;
    for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
      gk_calibration_info info{};
      info.struct_size = sizeof info;
      ASSERT_EQ(gk_calibration_get_info(device, side, &info), GK_OK);
      hits += std::string(info.message).find("calibration record 0") != std::string::npos;
    }
    EXPECT_EQ(hits, 1);
    ASSERT_EQ(gk_device_close(device), GK_OK);
  }
}

// (d) calibration_file= (solve --calibration FILE) replaces what the recording carries: the
// replay gives the poses of a live run with that calibration; pose_calibration=none (solve
// --recalibrate) drops the recorded pose calibration and keeps the sensor calibration.
TEST_F(GkrecCalibration, CalibrationFileOverridesAndRecalibrateDropsThePose) {
  store_calibration(config_, 3, 0.6);
  const fs::path rec = dir_ / "a.gkrec";
  Poses with_a;
  run(sim(3, "default", 300), with_a, rec);
  const fs::path b = dir_ / "b";
  store_calibration(b, 3, -1.1);
  auto files_of = [](const fs::path &dir) {
    return "&calibration_file=" +
           (dir / ("calibration-" + sim_serial(GK_SIDE_RIGHT, 3) + "-right.json")).string() +
           "&calibration_file2=" +
           (dir / ("calibration-" + sim_serial(GK_SIDE_LEFT, 3) + "-left.json")).string();
  };
  // The files of the calibration the live run had give its poses: the file is what is used.
  Poses replayed_a;
  run(replay(rec, files_of(config_)), replayed_a);
  expect_identical(with_a, replayed_a, "recording of A replayed with the files of A");
  // Another calibration B: other poses, the same whatever the recording carried (the same bytes
  // as a version 1.0 file, without calibration records, give the same poses). (A live run with
  // B is no reference: the solver's time steps come from the host's arrival times.)
  Poses replayed_b;
  run(replay(rec, files_of(b)), replayed_b);
  ASSERT_EQ(replayed_b.side[1].size(), with_a.side[1].size());
  EXPECT_NE(std::memcmp(replayed_b.side[1][10].joints, with_a.side[1][10].joints,
                        sizeof with_a.side[1][10].joints),
            0);
  const fs::path old = dir_ / "old.gkrec";
  write_all(old, as_version_1(rec));
  Poses old_b;
  run(replay(old, files_of(b)), old_b);
  expect_identical(replayed_b, old_b, "files of B: the recording's calibration is not used");

  // A file of a glove the recording does not have is refused, naming the file.
  const std::string foreign = (dir_ / "foreign.json").string();
  {
    const gk::store::CalibrationRecord r = make_calibration(GK_SIDE_RIGHT, 9, 0.0);
    std::ofstream(foreign) << gk::store::encode_calibration_json(r);
  }
  gk_device *device = nullptr;
  EXPECT_EQ(gk_device_open(&device, replay(rec, "&calibration_file=" + foreign).c_str()),
            GK_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_error().find(foreign), std::string::npos) << last_error();

  ASSERT_EQ(gk_device_open(&device, replay(rec, "&pose_calibration=none").c_str()), GK_OK)
      << last_error();
  for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    gk_calibration_info info{};
    info.struct_size = sizeof info;
    ASSERT_EQ(gk_calibration_get_info(device, side, &info), GK_OK);
    EXPECT_EQ(info.has_pose, 0u);
    EXPECT_EQ(info.calibrated_units, (1u << GK_UNITS_PER_SIDE) - 1u);
    EXPECT_EQ(info.source, GK_CALIBRATION_SOURCE_HOST_FILE);  // where the live run had it from
  }
  ASSERT_EQ(gk_device_close(device), GK_OK);
}

}  // namespace
