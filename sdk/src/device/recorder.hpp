// SPDX-License-Identifier: Apache-2.0
// Recording a device's links to a .gkrec file (docs/recording.md): each link's wire bytes as read,
// and before its first bytes and at every change a calibration record of what is in force, with
// frames counted from the link's first recorded frame. Written from the links' stream threads
// while API threads start and stop it.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <span>
#include <string>

#include "device/recorded_calibration.hpp"
#include "transport/gkrec.hpp"

namespace gk::device {

/// One calibration record to write: what is in force, the glove it belongs to, and the link's
/// name for messages.
struct CalibrationEntry {
  RecordedCalibration calibration;
  RecordedGlove glove;
  std::string link_name;
};

class Recorder {
 public:
  Recorder() = default;
  /// Closes an open recording (an error is logged).
  ~Recorder();
  Recorder(const Recorder &) = delete;
  Recorder &operator=(const Recorder &) = delete;

  /// Starts writing @p path with @p header. Throws util::Error: Errc::bad_state when already
  /// recording, Errc::io when the file cannot be written.
  void open(const std::string &path, const transport::GkrecHeader &header);
  /// Ends the recording. Throws util::Error: Errc::bad_state when not recording, Errc::io
  /// when the file could not be completed.
  void close();
  /// Whether a recording is going (a write error stops it); any thread, no lock.
  bool active() const { return recording_.load(std::memory_order_relaxed); }

  /// Link @p link's chunk of wire bytes, before it is processed. The link's first chunk of the
  /// recording comes after the calibration record @p in_force makes (called without the
  /// recorder's lock: it may take the link's and the solver's; its frames_before says how many
  /// frames the link had published before).
  void write_bytes(std::size_t link, std::int64_t host_ns, std::span<const std::uint8_t> bytes,
                   const std::function<CalibrationEntry()> &in_force);
  /// Link @p link's calibration changed at its frame @p frame (the link's own count): written
  /// with first_frame counted from its first recorded frame. Nothing before the link's first
  /// bytes (their record says what is in force).
  void write_calibration(std::size_t link, std::uint64_t frame, std::int64_t host_ns,
                         CalibrationEntry entry);

 private:
  /// Under mutex_: encodes and writes @p entry for link @p link.
  void write_entry_locked(std::size_t link, std::int64_t host_ns, const CalibrationEntry &entry);

  std::mutex mutex_;
  // Per link of the recording: whether its first bytes were recorded, and its frames before.
  struct RecordingLink {
    bool begun = false;
    std::uint64_t frames_before = 0;
  };
  std::array<RecordingLink, transport::kGkrecMaxLinks> links_{};
  transport::GkrecWriter writer_;
  std::atomic<bool> recording_{false};
};

}  // namespace gk::device
