// The simulated glove on the wire: the exact byte stream a glove controller sends (DEVICE_INFO
// hello, then RAW_SAMPLES or COMPACT_SAMPLES frames), produced with the protocol encoder, and the
// device side of the host commands (protocol decoder in, ACK/NACK and replies out). SimStream
// offers it as one more transport::ByteStream, so the device engine opens `sim://` like any link.
// Both gloves of a pair are two streams, as real hardware has two controllers.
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
/// Size of the simulated calibration blob storage, bytes.
inline constexpr std::size_t kCalibCapacityBytes = 4096;

/// The device-side protocol logic of one simulated glove: a GloveSim plus its state (streaming,
/// mode, stored calibration blob). Pure: no clock, no I/O, no threads. Not thread-safe.
class SimGlove {
 public:
  /// Throws std::invalid_argument on a bad configuration. Streams from the start when
  /// config.autostart is set.
  SimGlove(const SimConfig &config, skeleton::Side side);

  GloveSim &sim() { return sim_; }
  const GloveSim &sim() const { return sim_; }
  bool streaming() const { return streaming_; }
  gk_proto_mode mode() const { return mode_; }

  /// The DEVICE_INFO frame (token 0: the unsolicited hello sent when the link opens).
  /// Returns the bytes written into @p out (room: kMaxFrameBytes).
  std::size_t encode_device_info(std::uint16_t token, std::span<std::uint8_t> out) const;

  /// Computes the next sample frame into @p frame (ground truth and counts) and encodes it as the
  /// current mode says (RAW_SAMPLES, or COMPACT_SAMPLES carrying the true orientations: the
  /// simulator has no on-device filter error). Returns the bytes written. No allocation.
  std::size_t encode_next_frame(SideFrame &frame, std::span<std::uint8_t> out);

  /// Executes one decoded host packet that arrived at device time @p device_now_us and writes
  /// the reply frame (ACK, NACK, DEVICE_INFO, TIME_SYNC_REPLY or CALIB_DATA) into @p out.
  /// Returns the bytes written; 0 for packets that need no reply (device-to-host types).
  std::size_t handle(const gk_proto_packet &packet, std::uint64_t device_now_us,
                     std::span<std::uint8_t> out);

  /// The calibration blob in the glove's flash (its factory calibration made first if pending);
  /// empty when none is stored.
  std::span<const std::uint8_t> calibration_blob();

  /// Commands answered so far, and those refused with a NACK.
  std::uint64_t commands() const { return commands_; }
  std::uint64_t nacks() const { return nacks_; }

 private:
  std::size_t encode(const gk_proto_packet &packet, std::span<std::uint8_t> out) const;
  std::size_t ack(std::uint16_t token, std::uint8_t command, std::span<std::uint8_t> out);
  std::size_t nack(std::uint16_t token, std::uint8_t command, gk_proto_nack_reason reason,
                   std::span<std::uint8_t> out);
  std::uint8_t info_flags() const;

  GloveSim sim_;
  bool streaming_ = false;
  gk_proto_mode mode_ = GK_PROTO_MODE_RAW;
  std::array<std::uint8_t, kCalibCapacityBytes> calib_{};
  std::uint32_t calib_length_ = 0;  // committed blob length; 0: none stored
  // The blob being written, committed into calib_ only whole (as the firmware's staging buffer
  // and two flash slots do: an unfinished transfer leaves the stored blob as it was).
  std::array<std::uint8_t, kCalibCapacityBytes> staging_{};
  std::uint32_t staging_total_ = 0;
  std::uint32_t staging_filled_ = 0;
  std::uint64_t commands_ = 0;
  std::uint64_t nacks_ = 0;
  // The flash holds the factory calibration, not made yet: made (factory_calibration()) when it
  // is first read; a committed write replaces it unread.
  bool factory_pending_ = false;
  void make_factory_blob();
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
  /// Counters of the decoder that parses the host's commands.
  gk_proto_decoder_stats command_decoder_stats() const;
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
  std::unique_ptr<gk_proto_decoder> decoder_;
  std::vector<std::uint8_t> pending_;  // device bytes not yet read; capacity reserved once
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
