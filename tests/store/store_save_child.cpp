// SPDX-License-Identifier: Apache-2.0
// gk_store_save_child: the process that the kill tests kill (tests/store/kill_test.cpp).
//
//   gk_store_save_child DIR once SEED        save make_record(SEED) into DIR once, exit 0
//   gk_store_save_child DIR loop SEED FD     save make_record(SEED), SEED+1, ... until killed;
//                                            after each completed save write its seed (8 bytes,
//                                            native order) to file descriptor FD
//
// GK_STORE_CRASH_AT=N (1..kSaveStepCount) installs a fault hook that _exit()s with status 42
// right after step N of the atomic save (store/atomic_file.hpp), the way a crash would: no
// destructors, no flush. Only this test program reads the variable; the library never does.
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "store/atomic_file.hpp"
#include "store/calibration_store.hpp"
#include "store/test_records.hpp"

namespace {

int g_crash_at = 0;
constexpr int kCrashExitStatus = 42;

void crash_hook(gk::store::SaveStep step) {
  if (static_cast<int>(step) == g_crash_at) ::_exit(kCrashExitStatus);
}

bool write_all(int fd, const void *data, std::size_t size) {
  const char *p = static_cast<const char *>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

int main(int argc, char **argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s DIR once SEED | DIR loop SEED FD\n", argv[0]);
    return 2;
  }
  if (const char *crash = std::getenv("GK_STORE_CRASH_AT")) {
    g_crash_at = std::atoi(crash);
    gk::store::set_save_fault_hook(crash_hook);
  }
  const gk::store::CalibrationStore store{std::filesystem::path(argv[1])};
  const std::string mode = argv[2];
  std::uint64_t seed = std::strtoull(argv[3], nullptr, 10);
  if (mode == "once") {
    if (auto e = store.save(gk::store::test::make_record(seed))) {
      std::fprintf(stderr, "%s\n", e->message.c_str());
      return 1;
    }
    return 0;
  }
  if (mode == "loop" && argc >= 5) {
    const int fd = std::atoi(argv[4]);
    for (int i = 0; i < 1000000; ++i, ++seed) {
      if (auto e = store.save(gk::store::test::make_record(seed))) {
        std::fprintf(stderr, "%s\n", e->message.c_str());
        return 1;
      }
      if (!write_all(fd, &seed, sizeof seed)) return 1;
    }
    return 0;
  }
  std::fprintf(stderr, "unknown mode %s\n", mode.c_str());
  return 2;
}
