// SPDX-License-Identifier: Apache-2.0
// Threads of this test process, for the tests that prove no thread outlives a device, a
// discovery or a link (Linux: the entries of /proc/self/task).
#pragma once

#include <dirent.h>

namespace gk::test {

/// Threads of this process now, or -1 if /proc/self/task cannot be read. A leaked stream or probe
/// thread shows as a count above the one taken before.
inline int thread_count() {
  int n = 0;
  DIR *dir = ::opendir("/proc/self/task");
  if (dir == nullptr) return -1;
  while (const dirent *e = ::readdir(dir)) {
    if (e->d_name[0] != '.') ++n;
  }
  ::closedir(dir);
  return n;
}

}  // namespace gk::test
