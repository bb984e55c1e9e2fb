// SPDX-License-Identifier: Apache-2.0
// Recording a device's links (recorder.hpp); moved from device.cpp as it was.
#include "device/recorder.hpp"

#include <vector>

#include "util/error.hpp"
#include "util/log.hpp"

namespace gk::device {

Recorder::~Recorder() {
  std::lock_guard lock(mutex_);
  recording_.store(false);
  if (writer_.is_open() && !writer_.close()) util::log_error("{}", writer_.error());
}

void Recorder::open(const std::string &path, const transport::GkrecHeader &header) {
  std::lock_guard lock(mutex_);
  if (writer_.is_open()) util::raise(util::Errc::bad_state, "already recording");
  std::string error;
  if (!writer_.open(path, header, error)) util::raise(util::Errc::io, "{}", error);
  links_ = {};
  recording_.store(true);
  util::log_info("recording to {}", path);
}

void Recorder::close() {
  std::lock_guard lock(mutex_);
  if (!writer_.is_open()) {
    util::raise(util::Errc::bad_state, "not recording");
  }
  recording_.store(false);
  if (!writer_.close()) util::raise(util::Errc::io, "{}", writer_.error());
}

void Recorder::write_entry_locked(std::size_t link, std::int64_t host_ns,
                                  const CalibrationEntry &entry) {
  std::string why;
  const std::vector<std::uint8_t> bytes =
      encode_recorded_calibration(entry.calibration, entry.glove, why);
  if (bytes.empty()) {
    util::log_warning("{}: the calibration at frame {} cannot be recorded: {}", entry.link_name,
                      entry.calibration.first_frame, why);
    return;
  }
  if (writer_.is_open() &&
      !writer_.write_record(static_cast<std::uint8_t>(link), transport::GkrecKind::Calibration,
                            host_ns, bytes)) {
    util::log_error("recording stopped: {}", writer_.error());
    recording_.store(false);
  }
}

void Recorder::write_calibration(std::size_t link, std::uint64_t frame, std::int64_t host_ns,
                                 CalibrationEntry entry) {
  if (!recording_.load(std::memory_order_relaxed)) return;
  std::lock_guard lock(mutex_);
  if (link >= links_.size() || !links_[link].begun) return;
  // Frames count from 1 at the link's first recorded frame (docs/recording.md).
  entry.calibration.first_frame = frame - links_[link].frames_before;
  write_entry_locked(link, host_ns, entry);
}

void Recorder::write_bytes(std::size_t link, std::int64_t host_ns,
                           std::span<const std::uint8_t> bytes,
                           const std::function<CalibrationEntry()> &in_force) {
  if (!recording_.load(std::memory_order_relaxed)) return;
  std::unique_lock lock(mutex_);
  if (link < links_.size() && !links_[link].begun && writer_.is_open()) {
    // The link's first bytes in this recording (its stream thread, before they are processed):
    // first the calibration in force, from the first frame they bring.
    lock.unlock();
    CalibrationEntry entry = in_force();
    entry.calibration.first_frame = 1;
    lock.lock();
    if (!writer_.is_open()) return;
    links_[link] = {true, entry.calibration.frames_before};
    write_entry_locked(link, host_ns, entry);
    if (!writer_.is_open() || !recording_.load()) return;
  }
  if (writer_.is_open() && !writer_.write(static_cast<std::uint8_t>(link), host_ns, bytes)) {
    util::log_error("recording stopped: {}", writer_.error());
    recording_.store(false);
  }
}

}  // namespace gk::device
