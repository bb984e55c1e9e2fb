// SPDX-License-Identifier: Apache-2.0
// The simulated glove on the wire: the exact byte stream a glove controller sends (DEVICE_INFO
// hello, then RAW_SAMPLES or COMPACT_SAMPLES frames) and its answers to the host's commands, made
// by the firmware's own device logic running on the simulator's port (SimGlove, sim_glove.cpp).
// SimStream offers it as one more transport::ByteStream, so the device engine opens `sim://` like
// any link. Both gloves of a pair are two streams, as real hardware has two controllers.
#pragma once

#include "protocol/gk_protocol.h"
#include "sim/glove_sim.hpp"
#include "transport/byte_stream.hpp"

#include <array>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace gk::sim {

/// Bytes of the largest frame any SimGlove call writes; pass at least this much room.
inline constexpr std::size_t kMaxFrameBytes = GK_PROTO_MAX_FRAME_BYTES;
/// Size of the simulated calibration blob storage, bytes (the firmware's GK_FW_CALIB_CAPACITY,
/// static_assert in sim_glove.cpp).
inline constexpr std::size_t kCalibCapacityBytes = 4096;

/// One simulated glove's controller: the firmware's own device logic (firmware/app/device.c:
/// commands, units, sampling, compact mode, the calibration store), linked from the firmware
/// sources, running on a simulator port (sim_glove.cpp): its SPI strings are the firmware's
/// MPU9250/AK8963 register models (firmware/port/sim/mpu9250_model.h) loaded with GloveSim's
/// counts before each sweep, its flash is RAM holding the factory calibration, its link writes
/// into the caller's buffer and its clock is the simulator's device clock. So the simulator's
/// protocol behaviour is the firmware's; GloveSim keeps the physics and the ground truth.
/// No clock, no I/O, no threads of its own. Not thread-safe.
class SimGlove {
 public:
  /// Throws std::invalid_argument on a bad configuration. Streams from the start when
  /// config.autostart is set.
  SimGlove(const SimConfig &config, skeleton::Side side);
  ~SimGlove();
  SimGlove(const SimGlove &) = delete;
  SimGlove &operator=(const SimGlove &) = delete;

  GloveSim &sim() { return sim_; }
  const GloveSim &sim() const { return sim_; }
  bool streaming() const;
  gk_proto_mode mode() const;
  /// The sample frame rate the firmware runs at (CMD_SET_RATE).
  std::uint16_t rate_hz() const;

  /// The device clock of the sweep that completes the next sample frame while streaming (the
  /// firmware's schedule), else of the next frame the sensor model would make: "now" for a
  /// glove run as fast as read (SimStream with realtime=0).
  std::uint64_t next_frame_device_us() const;

  /// The DEVICE_INFO frame (token 0: the unsolicited hello sent when the link opens), as the
  /// firmware builds it. Returns the bytes written into @p out (room: kMaxFrameBytes).
  std::size_t encode_device_info(std::uint16_t token, std::span<std::uint8_t> out) const;

  /// Runs the firmware's sweeps until it sends its next sample frame (RAW_SAMPLES, or
  /// COMPACT_SAMPLES with the firmware's on-device filter output), each sweep on GloveSim's
  /// counts at the firmware's schedule. @p frame receives the ground truth of the frame's last
  /// sweep and, in frame.raw, the counts and the seq/t_us/flags of the frame sent. Returns the
  /// bytes written. Throws std::logic_error when not streaming or when @p out is too small.
  std::size_t encode_next_frame(SideFrame &frame, std::span<std::uint8_t> out);

  /// Host bytes (any framing: partial frames are kept for the next call) that arrived at
  /// device time @p device_now_us; the firmware's replies (ACK, NACK, DEVICE_INFO,
  /// TIME_SYNC_REPLY, CALIB_DATA) are written into @p out. Returns the bytes written; replies
  /// that do not fit are dropped as the firmware drops them (the host retries).
  std::size_t receive(std::span<const std::uint8_t> bytes, std::uint64_t device_now_us,
                      std::span<std::uint8_t> out);

  /// The calibration blob in the glove's flash (the factory calibration unless replaced);
  /// empty when none is stored.
  std::span<const std::uint8_t> calibration_blob();

  /// Commands the firmware answered so far, and those refused with a NACK.
  std::uint64_t commands() const;
  std::uint64_t nacks() const;
  /// Received frames the firmware dropped (COBS, CRC, oversize).
  std::uint64_t rx_bad_frames() const;

 private:
  struct Port;
  void sync_sensor_rate();

  GloveSim sim_;
  std::unique_ptr<Port> port_;
};

/// One simulated glove as a byte stream. read() returns the device's bytes: the hello on open,
/// then (once streaming) sample frames paced to the device clock, or as fast as they are read
/// when config.realtime is false; replies to commands given to write() come first.
/// read() is for one thread; write() and close() may be called from any thread.
/// The gloves of one simulated device, produced as fast as they are read, advance together: a
/// glove makes its frame k only once every other glove still streaming has made k frames. The
/// engine then receives both gloves interleaved frame by frame on every run, so a recording of a
/// finite session (frames=N) holds the same frames in nearly the same order each time, instead of
/// one glove running minutes ahead of the other at the whim of the thread scheduler.
class SimLockstep {
 public:
  explicit SimLockstep(std::size_t gloves);
  /// Waits until glove @p g may make its frame number @p k (0-based), or until @p deadline.
  bool wait_turn(std::size_t g, std::uint64_t k, std::chrono::steady_clock::time_point deadline);
  /// Glove @p g has made @p count frames.
  void made(std::size_t g, std::uint64_t count);
  /// Whether glove @p g holds the others back (false once stopped, ended or closed).
  void set_taking_part(std::size_t g, bool taking_part);

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<std::uint64_t> made_;
  std::vector<bool> taking_part_;
};

class SimStream final : public transport::ByteStream {
 public:
  SimStream(const SimConfig &config, skeleton::Side side);
  /// As above, glove @p index of @p lockstep (when produced as fast as read with other gloves).
  SimStream(const SimConfig &config, skeleton::Side side, std::shared_ptr<SimLockstep> lockstep,
            std::size_t index);

  transport::IoResult read(std::span<std::uint8_t> buffer,
                           std::chrono::nanoseconds timeout) override;
  transport::IoResult write(std::span<const std::uint8_t> bytes) override;
  void close() override;
  std::string describe() const override;
  /// The simulator never loses its link; there is nothing to reopen.
  transport::Reopener reopener() const override { return {}; }
  /// In real time the glove's pace; with realtime=0 the reader's (the engine's data timeout
  /// does not apply).
  bool device_paced() const override { return realtime_; }

  skeleton::Side side() const { return side_; }
  /// Sample frames produced so far.
  std::uint64_t frames_sent() const;
  /// Received frames the firmware dropped (COBS, CRC, oversize).
  std::uint64_t rx_bad_frames() const;
  /// What the simulated wearer does now (the glove's last calibration cue).
  WearerTask wearer_task() const;

 private:
  using Clock = std::chrono::steady_clock;
  std::uint64_t device_now_us(Clock::time_point now) const;  // mutex held
  Clock::time_point host_time_of(std::uint64_t device_us) const;
  void append(std::span<const std::uint8_t> bytes);  // mutex held

  const skeleton::Side side_;
  const bool realtime_;
  const std::uint64_t max_frames_;               // 0: endless
  const std::shared_ptr<SimLockstep> lockstep_;  // null: the glove runs on its own
  const std::size_t lockstep_index_;
  const std::string description_;
  const std::function<void(const SideFrame &)> on_frame_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  SimGlove glove_;
  std::unique_ptr<SideFrame> frame_;
  std::vector<std::uint8_t> pending_;  // device bytes not yet read; capacity reserved once
  std::vector<std::uint8_t> replies_;  // the firmware's replies to one write()
  std::size_t pending_pos_ = 0;
  std::uint64_t frames_sent_ = 0;
  std::uint64_t replies_dropped_ = 0;
  bool closed_ = false;
  bool started_once_ = false;  // a glove not started yet still holds the others back
  Clock::time_point open_time_;
  std::uint64_t open_device_us_ = 0;
};

/// One stream per glove the configuration selects: [left, right], [left] or [right].
/// Throws std::invalid_argument on a bad configuration.
std::vector<std::unique_ptr<SimStream>> make_sim_streams(const SimConfig &config);

/// Parses `sim://[?key=value&...]` into a configuration. Keys: seed (integer), motion (a motion
/// name), rate (50..1000 Hz), side (left|right|both), realtime (0|1), autostart (0|1),
/// mode (raw|compact: the frames sent before any CMD_SET_MODE),
/// errors (0|1: sensor and mounting errors), noise (0|1), magnet (0|1), duration (s of script),
/// factory (0|1: the flash holds the factory calibration, or is empty), wearer (0|1: the
/// wearer follows the calibration cues, or keeps to its motion),
/// heading (deg), missing (comma-separated segment names of units that do not answer), frames
/// (sample frames per glove before the stream ends; 0: endless).
/// Throws std::invalid_argument naming the bad part.
SimConfig parse_sim_uri(std::string_view uri);

}  // namespace gk::sim
