// SPDX-License-Identifier: Apache-2.0
// `glovekit stream --pose`: the `r` key re-centres (gk_device_recenter, docs/cli.md). The call
// takes the next second of frames, so it runs on a thread of its own and the view keeps drawing;
// status_line() says what happened, for the view's last line.
#pragma once

#include <glovekit/glovekit.h>

#include <atomic>
#include <mutex>
#include <string>
#include <thread>

namespace gk::cli {

class RecenterKey {
 public:
  /// Reads keys from stdin; a terminal is switched to unbuffered input without echo until the
  /// destructor restores it.
  explicit RecenterKey(gk_device *device);
  ~RecenterKey();
  RecenterKey(const RecenterKey &) = delete;
  RecenterKey &operator=(const RecenterKey &) = delete;

  /// Takes the keys typed so far (never waits); `r` or `R` starts a re-centre unless one runs.
  void poll();
  /// One line: the key's help, or the running or last re-centre's outcome.
  std::string status_line() const;
  /// True once a re-centre has finished (either way) since the last call.
  bool take_finished();

 private:
  void start();

  gk_device *device_;
  bool restore_terminal_ = false;
  bool stdin_open_ = true;
  std::thread worker_;
  std::atomic<bool> running_{false};
  std::atomic<bool> finished_{false};
  mutable std::mutex mutex_;
  std::string last_;  // the last outcome, under mutex_
  // The terminal's settings before (a termios, opaque here to keep <termios.h> out).
  alignas(8) unsigned char saved_[128] = {};
};

}  // namespace gk::cli
