// SPDX-License-Identifier: Apache-2.0
// Test helpers for files that must not block (issue 18 item 5): a scratch directory, a FIFO, and
// a guard that fails a test whose open of a FIFO blocks, instead of hanging the test program.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <sstream>
#include <string>
#include <thread>

namespace gk::test {

/// A fresh directory under the system's temporary directory, removed at scope exit.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string &name)
      : path_(std::filesystem::temp_directory_path() /
              ("gk_files_" + name + "_" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir &) = delete;
  ScratchDir &operator=(const ScratchDir &) = delete;
  const std::filesystem::path &path() const { return path_; }
  std::filesystem::path operator/(const std::string &name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

inline std::filesystem::path make_fifo(const std::filesystem::path &path) {
  std::filesystem::remove(path);
  if (::mkfifo(path.c_str(), 0600) != 0) throw std::runtime_error("mkfifo " + path.string());
  return path;
}

inline std::string read_all(const std::filesystem::path &path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Runs @p action on a thread; true if it returns within @p limit. Otherwise a writer opens
/// @p fifo (which releases an open() blocked on it), the thread is joined and false returned: the
/// test fails instead of hanging.
inline bool finishes_within(const std::filesystem::path &fifo, const std::function<void()> &action,
                            std::chrono::milliseconds limit = std::chrono::seconds(5)) {
  std::packaged_task<void()> task(action);
  std::future<void> done = task.get_future();
  std::thread worker(std::move(task));
  const bool in_time = done.wait_for(limit) == std::future_status::ready;
  if (!in_time) {
    // Unblocks a reader waiting in open(); a reader then waiting in read() sees end of file.
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd >= 0) ::close(fd);
  }
  worker.join();
  done.get();
  return in_time;
}

}  // namespace gk::test
