// SPDX-License-Identifier: Apache-2.0
// replay://PATH: one link of a .gkrec recording as a byte stream, in real time (at the recorded
// pace) or as fast as the reader takes it.
//
// As fast as it runs, the links of one recording take turns (ReplayTurns): a record is handed out
// only after every earlier record of the file, of any link, has been handed out and processed.
// The engine then sees the same interleaving of both gloves on every run, so a recording solved
// twice gives the same output bit for bit, whatever the thread scheduling (a pose calibration
// that finishes when the second glove's holds end, for example, always finishes at the same frame
// of the first glove).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "transport/byte_stream.hpp"
#include "transport/gkrec.hpp"

namespace gk::transport {

/// In real time, a pause between two records of a recording (of any of its links) longer than
/// this is replayed as this long, and a host time that goes back as no pause
/// (docs/recording.md, "Replay"): the recorded times are the file's, and a jump of 1e18 ns must
/// not hold the replay for 30 years. Longer than any stall a live link has without being lost
/// (the engine's data timeout is 2 s; a replay has none), shorter than a user waits.
inline constexpr std::int64_t kMaxReplayPauseNs = 1'000'000'000;

/// The largest recorded host time handed to the engine (arrival_host_ns): 2^62 ns, 146 years of
/// a monotonic clock, so that the clock mapping adds and subtracts without overflow.
inline constexpr std::int64_t kMaxReplayHostNs = std::int64_t{1} << 62;

/// The turn order of the links of one recording replayed as fast as it runs.
///
/// A link's reader thread reads, processes what it read, and reads again; so when link L comes
/// back to read, it has processed its previous record. A record is handed out when it is the next
/// one of the file and no link is still processing its own. Links that were closed lose their
/// turns (their records are skipped), so that the others never wait for a reader that is gone.
class ReplayTurns {
 public:
  /// @p link_of_record: the link of every record, in file order.
  explicit ReplayTurns(std::vector<std::uint8_t> link_of_record);

  /// Waits up to @p timeout until record @p index (a record of @p link) is due; then it is
  /// @p link's turn until it calls release(). False on timeout or when @p link is closed.
  bool acquire(std::uint8_t link, std::uint64_t index, std::chrono::nanoseconds timeout);
  /// @p link has processed what it was handed: the next record may go out. No-op if it holds no
  /// turn.
  void release(std::uint8_t link);
  /// @p link reads no more: its turns are skipped from now on.
  void close(std::uint8_t link);

 private:
  bool due_locked(std::uint8_t link, std::uint64_t index);

  const std::vector<std::uint8_t> link_of_record_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::uint64_t next_ = 0;  // the first record not handed out yet
  int holder_ = -1;         // the link whose turn it is, -1: nobody's
  std::vector<bool> closed_;
};

class ReplayStream final : public ByteStream {
 public:
  /// Opens link @p link of @p path; the whole file is checked first (GkrecReader::open).
  /// @p anchor_host_ns: host time at which the recording's first record is replayed; links of one
  /// recording share it so that their relative timing is kept. Ignored when !realtime.
  static std::unique_ptr<ReplayStream> open(const std::string &path, std::uint8_t link,
                                            bool realtime, std::int64_t anchor_host_ns,
                                            GkrecError &error);

  /// The links of @p path opened together: link i is element i. As fast as it runs (!realtime),
  /// they share one ReplayTurns. Empty on error.
  static std::vector<std::unique_ptr<ReplayStream>> open_all(const std::string &path, bool realtime,
                                                             std::int64_t anchor_host_ns,
                                                             GkrecError &error);

  IoResult read(std::span<std::uint8_t> buffer, std::chrono::nanoseconds timeout) override;
  /// Host commands have no device to reach in a recording: accepted and dropped.
  IoResult write(std::span<const std::uint8_t> bytes) override;
  /// A recording replays what a device sent; it answers no command.
  bool answers_commands() const override { return false; }
  /// A recording that reports a lost link has nothing to come back: no reopener.
  Reopener reopener() const override { return {}; }
  void close() override;
  /// As fast as it runs (!realtime): the recorded host time of the record the last read() came
  /// from, made non-decreasing and at most kMaxReplayHostNs (the file's times are not trusted).
  /// In real time: nullopt (the replay has its own timeline).
  std::optional<std::int64_t> arrival_host_ns() const override;
  std::string describe() const override;
  std::string error_message() const override;

  const GkrecHeader &header() const { return reader_.header(); }

  /// Host time of the first record in the file (the pacing origin).
  std::int64_t first_record_host_ns() const { return first_record_host_ns_; }

 private:
  ReplayStream() = default;
  bool load_next();  // fills pending_ from the next record of our link

  std::shared_ptr<ReplayTurns> turns_;  // set when links take turns (!realtime_)
  std::uint64_t record_index_ = 0;      // file index of the next record reader_ returns
  std::uint64_t pending_index_ = 0;     // file index of the record in pending_
  bool awaiting_turn_ = false;          // pending_ holds a record not granted yet
  bool holding_turn_ = false;           // pending_ came from a turn not released yet

  GkrecReader reader_;
  std::string path_;
  std::uint8_t link_ = 0;
  bool realtime_ = true;
  std::int64_t anchor_host_ns_ = 0;
  std::int64_t first_record_host_ns_ = 0;
  std::vector<std::uint8_t> pending_;
  std::size_t pending_pos_ = 0;
  // The replay timeline: the recorded host time of the last record read (of any link), and the
  // time since the first record with each pause capped (kMaxReplayPauseNs); a record is due at
  // anchor_host_ns_ + its place on it.
  std::int64_t timeline_host_ns_ = 0;
  std::int64_t timeline_ns_ = 0;
  std::int64_t pending_due_ns_ = 0;
  std::int64_t pending_host_ns_ = 0;  // arrival_host_ns() of pending_, checked
  bool have_arrival_ = false;
  bool hello_sent_ = false;
  bool ended_ = false;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  bool closed_ = false;
};

}  // namespace gk::transport
