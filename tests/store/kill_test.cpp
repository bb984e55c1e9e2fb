// SPDX-License-Identifier: Apache-2.0
// Kill tests (issue 6, "Bad input, nothing lost"): a process saving a calibration is killed at
// every step of the atomic save (fault hook) and at random instants (SIGKILL after seeded random
// delays); afterwards the file parses and is either the old or the new record, byte for byte, and
// the backup holds the version before it.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "store/atomic_file.hpp"
#include "store/calibration_store.hpp"
#include "store/test_records.hpp"

namespace gk::store {
namespace {

using skeleton::Side;
using test::kTestSerial;
using test::make_record;

constexpr int kCrashExitStatus = 42;  // gk_store_save_child's _exit() status at the crash point

using test::listing;
using test::read_bytes;

// fork + exec of gk_store_save_child; returns its pid. keep_fd stays open in the child.
pid_t spawn_child(const std::vector<std::string> &args, int crash_at, int close_fd = -1) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (close_fd >= 0) ::close(close_fd);
    if (crash_at > 0) {
      ::setenv("GK_STORE_CRASH_AT", std::to_string(crash_at).c_str(), 1);
    } else {
      ::unsetenv("GK_STORE_CRASH_AT");
    }
    std::vector<char *> argv;
    std::string program = GK_STORE_SAVE_CHILD;
    argv.push_back(program.data());
    std::vector<std::string> copy = args;
    for (std::string &a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(program.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

int wait_status(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return status;
}

// Which of the candidate records the file holds: its seed, or -1 for none of them / unreadable.
long long which(const std::filesystem::path &path, const std::vector<std::uint64_t> &seeds) {
  const std::string bytes = read_bytes(path);
  for (std::uint64_t s : seeds) {
    if (bytes == encode_calibration_json(make_record(s))) return static_cast<long long>(s);
  }
  return -1;
}

class StoreCrashPoints : public ::testing::TestWithParam<int> {};

TEST_P(StoreCrashPoints, OverAnExistingFileTheFileIsOldOrNewAndTheBackupIsPrevious) {
  const int step = GetParam();
  test::ScratchDir dir;
  const CalibrationStore store(dir.path());
  const auto path = store.path_for(kTestSerial, Side::Left);
  ASSERT_FALSE(store.save(make_record(1)).has_value());
  ASSERT_FALSE(store.save(make_record(2)).has_value());  // main = 2, bak = 1

  const int status = wait_status(spawn_child({dir.path().string(), "once", "3"}, step));
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), kCrashExitStatus) << "crash point " << step << " not reached";

  const bool replaced = step >= static_cast<int>(SaveStep::MainReplaced);
  const bool backed_up = step >= static_cast<int>(SaveStep::BackupInPlace);
  EXPECT_EQ(which(path, {2, 3}), replaced ? 3 : 2) << "step " << step;
  EXPECT_EQ(which(backup_path(path), {1, 2}), backed_up ? 2 : 1) << "step " << step;

  // The file loads (and loading leaves every file as it is).
  const auto before = listing(dir.path());
  const std::string bytes = read_bytes(path);
  const LoadResult l = store.load(kTestSerial, Side::Left);
  ASSERT_TRUE(l.ok()) << l.error->message;
  EXPECT_TRUE(bit_identical(*l.record, make_record(replaced ? 3 : 2)));
  EXPECT_EQ(listing(dir.path()), before);
  EXPECT_EQ(read_bytes(path), bytes);

  // The next save works and clears what the crash left behind.
  ASSERT_FALSE(store.save(make_record(4)).has_value());
  EXPECT_EQ(which(path, {4}), 4);
  EXPECT_EQ(which(backup_path(path), {2, 3}), replaced ? 3 : 2);
  EXPECT_EQ(listing(dir.path()), (std::set<std::string>{path.filename().string(),
                                                        backup_path(path).filename().string()}));
}

TEST_P(StoreCrashPoints, FirstSaveLeavesNoFileOrTheWholeNewOne) {
  const int step = GetParam();
  test::ScratchDir dir;
  const CalibrationStore store(dir.path() / "glovekit");
  const auto path = store.path_for(kTestSerial, Side::Left);

  const int status = wait_status(spawn_child({store.directory().string(), "once", "3"}, step));
  ASSERT_TRUE(WIFEXITED(status));
  // With no previous file there is nothing to back up: steps 7 and 8 do not happen.
  const bool skipped = step == static_cast<int>(SaveStep::BackupPrepared) ||
                       step == static_cast<int>(SaveStep::BackupInPlace);
  EXPECT_EQ(WEXITSTATUS(status), skipped ? 0 : kCrashExitStatus) << "step " << step;
  const bool replaced = skipped || step >= static_cast<int>(SaveStep::MainReplaced);
  if (replaced) {
    EXPECT_EQ(which(path, {3}), 3);
  } else {
    EXPECT_EQ(store.load(kTestSerial, Side::Left).error->code, StoreErrorCode::NotFound);
  }
  EXPECT_FALSE(std::filesystem::exists(backup_path(path)));
}

INSTANTIATE_TEST_SUITE_P(Store, StoreCrashPoints, ::testing::Range(1, kSaveStepCount + 1));

// Reads one 8-byte seed report from the child's pipe; false at end of file (the child is gone).
bool read_seed(int fd, std::uint64_t &seed) {
  std::size_t got = 0;
  char *p = reinterpret_cast<char *>(&seed);
  while (got < sizeof seed) {
    const ssize_t n = ::read(fd, p + got, sizeof seed - got);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    got += static_cast<std::size_t>(n);
  }
  return true;
}

TEST(StoreKill, SigkillAtRandomInstantsLeavesOldOrNewWhole) {
  // Each trial kills a child that saves records back to back, at a delay drawn from a fixed seed
  // so a failure repeats. The child reports each completed save through a pipe, so the test
  // knows the last completed record k: the file must be k or k+1 (the one in flight).
  //
  // The delay counts from the child's first completed save, not from its start: process start-up
  // (hundreds of milliseconds under AddressSanitizer on a loaded machine) would otherwise swallow
  // most kills before the first save, and the kills would prove nothing. It spans about four
  // saves, measured once on this machine's file system (fsync makes a save anything from 0.1 to
  // 50 ms). Time only picks the kill instants; nothing is asserted about it.
  constexpr int kMinTrials = 60;
  // Trials go on past kMinTrials until some kill has hit a save in progress (left its temporary
  // file), up to this many; on a file system where the window is tiny, that is what takes longer.
  constexpr int kMaxTrials = 300;
  constexpr std::uint64_t kOld = 1000;
  const long long save_us = [] {
    test::ScratchDir dir;
    int fds[2];
    if (::pipe(fds) != 0) return 10000LL;
    const pid_t pid =
        spawn_child({dir.path().string(), "loop", "1", std::to_string(fds[1])}, 0, fds[0]);
    ::close(fds[1]);
    std::uint64_t seed = 0;
    const bool first = read_seed(fds[0], seed);
    const auto start = std::chrono::steady_clock::now();
    bool ok = first;
    for (int i = 0; i < 4 && ok; ++i) ok = read_seed(fds[0], seed);
    const auto elapsed = std::chrono::steady_clock::now() - start;
    ::kill(pid, SIGKILL);
    wait_status(pid);
    ::close(fds[0]);
    if (!ok) return 10000LL;
    return std::max(
        1LL, static_cast<long long>(
                 std::chrono::duration_cast<std::chrono::microseconds>(elapsed).count() / 4));
  }();
  std::mt19937 rng(20261213);
  std::uniform_int_distribution<long long> delay_us(0, save_us * 4);
  int mid_save = 0;  // trials whose kill left a temporary file: it hit a save in progress
  int in_flight_won = 0;
  int trials = 0;
  std::uint64_t saves_total = 0;
  for (; trials < kMaxTrials && (trials < kMinTrials || mid_save == 0); ++trials) {
    SCOPED_TRACE("trial " + std::to_string(trials));
    test::ScratchDir dir;
    const CalibrationStore store(dir.path());
    const auto path = store.path_for(kTestSerial, Side::Left);
    ASSERT_FALSE(store.save(make_record(kOld)).has_value());

    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t pid = spawn_child(
        {dir.path().string(), "loop", std::to_string(kOld + 1), std::to_string(fds[1])}, 0, fds[0]);
    ::close(fds[1]);
    std::uint64_t last = kOld;
    std::uint64_t seed = 0;
    ASSERT_TRUE(read_seed(fds[0], seed)) << "the child ended before its first save";
    EXPECT_EQ(seed, kOld + 1);
    last = seed;
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us(rng)));
    ::kill(pid, SIGKILL);
    const int status = wait_status(pid);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
    while (read_seed(fds[0], seed)) {
      EXPECT_EQ(seed, last + 1);
      last = seed;
    }
    ::close(fds[0]);
    saves_total += last - kOld;

    const auto names = listing(dir.path());
    for (const std::string &n : names) mid_save += n.find(".tmp-") != std::string::npos;

    const long long main_seed = which(path, {last, last + 1});
    ASSERT_NE(main_seed, -1) << "the file is neither record " << last << " nor " << last + 1;
    const LoadResult l = store.load(kTestSerial, Side::Left);
    ASSERT_TRUE(l.ok()) << l.error->message;
    EXPECT_TRUE(bit_identical(*l.record, make_record(static_cast<std::uint64_t>(main_seed))));
    in_flight_won += main_seed == static_cast<long long>(last + 1);

    // The backup is the version before the file's: when the file is k+1 it must be k; when it is
    // k, it is k-1 or (if the save in flight got past step 8) k.
    if (main_seed == static_cast<long long>(last + 1)) {
      EXPECT_EQ(which(backup_path(path), {last}), static_cast<long long>(last));
    } else {
      EXPECT_NE(which(backup_path(path), {last - 1, last}), -1);
    }

    ASSERT_FALSE(store.save(make_record(5)).has_value());
    EXPECT_EQ(listing(dir.path()), (std::set<std::string>{path.filename().string(),
                                                          backup_path(path).filename().string()}));
  }
  std::printf(
      "[ kill test ] %d trials, one save %lld us, delays 0..%lld us after the first save, %llu "
      "completed saves in all, %d kills left a temporary file (mid-save), %d found the in-flight "
      "record already in place\n",
      trials, save_us, save_us * 4, static_cast<unsigned long long>(saves_total), mid_save,
      in_flight_won);
  // The delays must have hit saves in progress, or the test proved nothing.
  EXPECT_GT(mid_save, 0);
}

}  // namespace
}  // namespace gk::store
