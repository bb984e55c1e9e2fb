// SPDX-License-Identifier: Apache-2.0
// CalibrationStore: save validates first, keeps the previous version as .bak, creates its
// directory with mode 0700, reports system errors with the path; reset moves the file away.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "store/atomic_file.hpp"
#include "store/calibration_store.hpp"
#include "store/test_records.hpp"
#include "support/scratch_files.hpp"

namespace gk::store {
namespace {

using skeleton::Side;
using test::kTestSerial;
using test::make_record;

std::set<std::string> listing(const std::filesystem::path &dir) {
  std::set<std::string> names;
  for (const auto &e : std::filesystem::directory_iterator(dir)) {
    names.insert(e.path().filename().string());
  }
  return names;
}

std::string read_bytes(const std::filesystem::path &p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(StoreCalibrationStore, SaveThenLoadIsBitExact) {
  test::ScratchDir dir;
  const CalibrationStore store(dir.path());
  const CalibrationRecord r = make_record(21);
  ASSERT_FALSE(store.save(r).has_value());
  const LoadResult l = store.load(kTestSerial, Side::Left);
  ASSERT_TRUE(l.ok()) << l.error->message;
  EXPECT_TRUE(bit_identical(r, *l.record));
  EXPECT_EQ(read_bytes(store.path_for(kTestSerial, Side::Left)), encode_calibration_json(r));
  // The two sides of one glove pair are two files.
  const CalibrationRecord right = make_record(22, kTestSerial, Side::Right);
  ASSERT_FALSE(store.save(right).has_value());
  EXPECT_TRUE(bit_identical(*store.load(kTestSerial, Side::Right).record, right));
  EXPECT_TRUE(bit_identical(*store.load(kTestSerial, Side::Left).record, r));
  EXPECT_EQ(listing(dir.path()), (std::set<std::string>{"calibration-GK-TEST_0001-left.json",
                                                        "calibration-GK-TEST_0001-right.json"}));
}

TEST(StoreCalibrationStore, BackupHoldsThePreviousVersion) {
  test::ScratchDir dir;
  const CalibrationStore store(dir.path());
  const auto path = store.path_for(kTestSerial, Side::Left);
  ASSERT_FALSE(store.save(make_record(1)).has_value());
  EXPECT_FALSE(std::filesystem::exists(backup_path(path)));
  EXPECT_EQ(store.load_backup(kTestSerial, Side::Left).error->code, StoreErrorCode::NotFound);
  ASSERT_FALSE(store.save(make_record(2)).has_value());
  ASSERT_FALSE(store.save(make_record(3)).has_value());
  EXPECT_TRUE(bit_identical(*store.load(kTestSerial, Side::Left).record, make_record(3)));
  const LoadResult b = store.load_backup(kTestSerial, Side::Left);
  ASSERT_TRUE(b.ok()) << b.error->message;
  EXPECT_TRUE(bit_identical(*b.record, make_record(2)));
  // No temporary file is left behind.
  EXPECT_EQ(listing(dir.path()), (std::set<std::string>{path.filename().string(),
                                                        backup_path(path).filename().string()}));
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);  // calibration is the user's own business
}

TEST(StoreCalibrationStore, InvalidRecordNeverReachesDisk) {
  test::ScratchDir dir;
  const CalibrationStore store(dir.path() / "not" / "yet");
  CalibrationRecord r = make_record(5);
  r.units[static_cast<int>(skeleton::Segment::MiddleDistal)]->calibration.accel.bias(1) =
      std::nan("");
  const auto e = store.save(r);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->code, StoreErrorCode::Invalid);
  EXPECT_NE(e->message.find("units.middle_distal.accel.bias_m_s2[1]: non-finite number"),
            std::string::npos)
      << e->message;
  EXPECT_NE(e->message.find(store.path_for(kTestSerial, Side::Left).string()), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "not"));  // not even the directory

  // Over an existing file: the file stays as it was.
  const CalibrationStore here(dir.path());
  ASSERT_FALSE(here.save(make_record(6)).has_value());
  const std::string before = read_bytes(here.path_for(kTestSerial, Side::Left));
  ASSERT_TRUE(here.save(r).has_value());
  EXPECT_EQ(read_bytes(here.path_for(kTestSerial, Side::Left)), before);
  EXPECT_FALSE(std::filesystem::exists(backup_path(here.path_for(kTestSerial, Side::Left))));
}

TEST(StoreCalibrationStore, CreatesMissingDirectoriesWithMode0700) {
  test::ScratchDir dir;
  const auto config = dir.path() / "home" / ".config" / "glovekit";
  const CalibrationStore store(config);
  ASSERT_FALSE(store.save(make_record(9)).has_value());
  const mode_t mask = ::umask(0);
  ::umask(mask);
  for (const auto &p : {dir.path() / "home", dir.path() / "home" / ".config", config}) {
    struct stat st {};
    ASSERT_EQ(::stat(p.c_str(), &st), 0) << p;
    EXPECT_TRUE(S_ISDIR(st.st_mode));
    EXPECT_EQ(st.st_mode & 0777, 0700u & ~mask) << p;
  }
  EXPECT_TRUE(store.load(kTestSerial, Side::Left).ok());
}

TEST(StoreCalibrationStore, DirectoryThatIsAFileIsAnIoErrorNamingIt) {
  test::ScratchDir dir;
  std::ofstream(dir.path() / "blocker") << "x";
  const CalibrationStore store(dir.path() / "blocker" / "glovekit");
  const auto e = store.save(make_record(1));
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->code, StoreErrorCode::Io);
  EXPECT_NE(e->message.find((dir.path() / "blocker").string()), std::string::npos) << e->message;
  EXPECT_NE(e->message.find("not a directory"), std::string::npos) << e->message;
}

TEST(StoreCalibrationStore, SomethingElseInTheWayIsAnIoErrorAndLeavesNoTemporary) {
  test::ScratchDir dir;
  const CalibrationStore store(dir.path());
  const auto path = store.path_for(kTestSerial, Side::Left);
  std::filesystem::create_directories(path / "occupied");  // a non-empty directory in the way
  const auto e = store.save(make_record(1));
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->code, StoreErrorCode::Io);
  EXPECT_NE(e->message.find(path.string()), std::string::npos) << e->message;
  EXPECT_NE(e->message.find("is not a regular file"), std::string::npos) << e->message;
  EXPECT_EQ(listing(dir.path()), (std::set<std::string>{path.filename().string()}));
}

TEST(StoreCalibrationStore, ResetMovesTheFileToTheBackup) {
  test::ScratchDir dir;
  const CalibrationStore store(dir.path());
  ASSERT_FALSE(store.save(make_record(1)).has_value());
  ASSERT_FALSE(store.save(make_record(2)).has_value());
  ASSERT_FALSE(store.reset(kTestSerial, Side::Left).has_value());
  EXPECT_EQ(store.load(kTestSerial, Side::Left).error->code, StoreErrorCode::NotFound);
  const LoadResult b = store.load_backup(kTestSerial, Side::Left);
  ASSERT_TRUE(b.ok());
  EXPECT_TRUE(bit_identical(*b.record, make_record(2)));  // nothing destroyed
  const auto again = store.reset(kTestSerial, Side::Left);
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->code, StoreErrorCode::NotFound);
  // Reset in a directory that does not exist: NotFound, and no directory appears.
  const CalibrationStore nowhere(dir.path() / "absent");
  EXPECT_EQ(nowhere.reset(kTestSerial, Side::Left)->code, StoreErrorCode::NotFound);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "absent"));
}

TEST(StoreCalibrationStore, StaleTemporariesOfAKilledSaverAreRemovedByTheNextSave) {
  test::ScratchDir dir;
  const CalibrationStore store(dir.path());
  const auto path = store.path_for(kTestSerial, Side::Left);
  ASSERT_FALSE(store.save(make_record(1)).has_value());
  std::ofstream(dir.path() / (path.filename().string() + ".tmp-99999")) << "{\"half";
  std::ofstream(dir.path() / (path.filename().string() + ".bak.tmp-99999")) << "old";
  std::ofstream(dir.path() / "unrelated.json") << "{}";
  ASSERT_FALSE(store.save(make_record(2)).has_value());
  EXPECT_EQ(listing(dir.path()),
            (std::set<std::string>{path.filename().string(), backup_path(path).filename().string(),
                                   "unrelated.json"}));
}

}  // namespace
}  // namespace gk::store

namespace gk::store {
namespace {

TEST(StoreCalibrationStore, SystemCallFailureCarriesErrnoTextAndPath) {
  test::ScratchDir dir;
  // A directory name beyond NAME_MAX fails for root too (ENAMETOOLONG).
  const auto too_long = dir.path() / std::string(300, 'd');
  const CalibrationStore store(too_long / "glovekit");
  const auto e = store.save(test::make_record(1));
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->code, StoreErrorCode::Io);
  EXPECT_NE(
      e->message.find(too_long.string() + ": cannot create the directory: File name too long"),
      std::string::npos)
      << e->message;
}

// Issue 18 item 5: a FIFO as calibration file blocked every open of that glove (read_file()
// opened it before its S_ISREG check). Now refused at once, as Io, naming the file and its kind.
TEST(StoreCalibrationStore, FifoAsCalibrationFileIsRefusedWithoutBlocking) {
  test::ScratchDir dir;
  const CalibrationStore store(dir.path());
  ASSERT_FALSE(ensure_directory(dir.path()));
  const std::filesystem::path fifo = gk::test::make_fifo(store.path_for(kTestSerial, Side::Left));
  LoadResult r;
  ASSERT_TRUE(gk::test::finishes_within(fifo, [&] { r = store.load(kTestSerial, Side::Left); }))
      << "load blocked on the FIFO";
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error->code, StoreErrorCode::Io);
  EXPECT_NE(r.error->message.find(fifo.string() + ": is a FIFO"), std::string::npos)
      << r.error->message;
}

// A save never writes through a name planted next to the file: "<name>.tmp-<pid>" was
// predictable; the temporary name is now random and created with O_EXCL | O_NOFOLLOW.
TEST(StoreCalibrationStore, SaveIgnoresPlantedTemporaryNames) {
  test::ScratchDir dir;
  const CalibrationStore store(dir.path());
  ASSERT_FALSE(ensure_directory(dir.path()));
  const std::filesystem::path path = store.path_for(kTestSerial, Side::Left);
  const std::filesystem::path victim = dir.path() / "victim";
  std::ofstream(victim) << "precious";
  std::filesystem::create_symlink(victim, path.string() + ".tmp");
  const CalibrationRecord rec = make_record(5, kTestSerial, Side::Left);
  ASSERT_FALSE(store.save(rec));
  EXPECT_EQ(read_bytes(victim), "precious");
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
}

}  // namespace
}  // namespace gk::store
