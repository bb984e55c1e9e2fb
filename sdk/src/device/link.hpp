// SPDX-License-Identifier: Apache-2.0
// The link: one glove's byte stream and its stream thread (hello, reconnection, host commands),
// decoding, the hand-off of calibrations to its FramePipeline (counts to SI units, clock mapping,
// the orientation filters, the pose), the latest-frame buffer and statistics. Its owner hears of
// it through LinkEvents.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "calibration/gyro_bias.hpp"
#include "calibration/sensor_model.hpp"
#include "device/engine_config.hpp"
#include "device/engine_types.hpp"
#include "device/frame_pipeline.hpp"
#include "device/link_commands.hpp"
#include "device/pose_tracker.hpp"
#include "device/recorded_calibration.hpp"
#include "device/sensor_calibrator.hpp"
#include "device/unit_filters.hpp"
#include "fusion/qekf.hpp"
#include "protocol/gk_protocol.h"
#include "store/calibration_store.hpp"
#include "transport/byte_stream.hpp"
#include "transport/gkrec.hpp"
#include "util/clock.hpp"
#include "util/result.hpp"

namespace gk::device {

/// Host commands are answered within this time or the command fails.
inline constexpr std::int64_t kHelloTimeoutNs = 2'000'000'000;

/// After a lost link, the first reopen attempt comes this long after the loss; each failed
/// attempt doubles the wait, up to kReopenMaxDelayNs (docs/transports.md, "Disconnect and
/// reconnect").
inline constexpr std::int64_t kReopenFirstDelayNs = 20'000'000;
inline constexpr std::int64_t kReopenMaxDelayNs = 500'000'000;

/// The data timeout (docs/transports.md, "Data timeout"): a streaming link whose reads bring no
/// frame for data_timeout_ns(rate) is lost (DISCONNECTED, then the usual reopen). The floor is
/// ten times the longest Bluetooth stall the clock evaluation models (200 ms, gk_eval_clock
/// bt-spp) and as long as a host command may take to be answered (kHelloTimeoutNs); the periods
/// keep a slow glove from being cut off for missing a few frames (50 periods: 5 s at 10 Hz).
inline constexpr std::int64_t kDataTimeoutFloorNs = 2'000'000'000;
inline constexpr std::int64_t kDataTimeoutPeriods = 50;
/// max(kDataTimeoutPeriods frame periods at @p rate_hz, kDataTimeoutFloorNs); the floor alone
/// for a rate of 0 (a hello that does not say).
constexpr std::int64_t data_timeout_ns(std::uint32_t rate_hz) {
  if (rate_hz == 0) return kDataTimeoutFloorNs;
  const std::int64_t periods_ns = kDataTimeoutPeriods * 1'000'000'000 / rate_hz;
  return periods_ns > kDataTimeoutFloorNs ? periods_ns : kDataTimeoutFloorNs;
}

/// Opens the same transport again (same port, same glove) after the link went away. Throws
/// util::Error while the port is not back. Device::open takes each stream's own
/// (transport::ByteStream::reopener()); empty for transports that cannot come back (sim://,
/// replay://, a test's stream).
using StreamOpener = transport::Reopener;

class Link;

/// What a link tells its owner (the Device), on the thread that runs the link (its stream thread,
/// or a feed's push()): the wire bytes it read, calibration changes at a frame, each published
/// frame and pose, and link-state changes. An interface, so that the link knows nothing of the
/// device that composes it.
class LinkEvents {
 public:
  virtual ~LinkEvents() = default;
  /// A chunk of wire bytes read by link @p link, before it is processed (recording).
  virtual void link_bytes(std::size_t link, std::int64_t host_ns,
                          std::span<const std::uint8_t> bytes) = 0;
  /// @p link's calibration changed at its frame @p frame (@p changed: RecordedCalibration::kSensor
  /// and/or kPose; @p pose: the pose calibration the frame is solved with, nullptr: the side's
  /// current one).
  virtual void link_calibration_changed(const Link &link, std::uint64_t frame, std::int64_t host_ns,
                                        std::uint8_t changed,
                                        const std::optional<skeleton::SideCalibration> *pose) = 0;
  /// A frame was published (after the latest-frame buffer and its waiters).
  virtual void link_frame(const Frame &frame) = 0;
  /// The frame's pose, when the solver made one.
  virtual void link_pose(const HandPose &pose) = 0;
  /// The link state changed (never under the link's locks).
  virtual void link_state_changed(gk_side side, gk_link_state state,
                                  const std::string &message) = 0;
};

/// One glove: its byte stream, decoder and buffers. Owned by Device.
///
/// Link state (gk_link_state): CONNECTED after the hello, STREAMING from start() to stop(),
/// ENDED when a finite stream is exhausted. Every later hello is checked against the first one
/// (the glove this link opened: same serial number and side): the same glove saying hello again
/// (a reboot) streams on; another glove's hello, whenever it comes, makes the link WRONG_GLOVE
/// (nothing after it is decoded, its frames never reach this link) and, with a StreamOpener, the
/// link is reopened as after a loss. When the stream reports a lost link (Disconnected
/// or Error), or a device-paced stream brings no frame for data_timeout_ns() of reading,
/// the link goes DISCONNECTED at once (callback on the stream thread, which was woken by
/// the hang-up itself: poll() sees POLLHUP, no timeout is involved), closes the dead stream and,
/// when it has a StreamOpener, keeps trying to reopen it on the same stream thread (no thread
/// is started for it): RECONNECTING when it opens, the hello is read and checked against the
/// glove opened first (WRONG_GLOVE for another serial or side), START, then STREAMING again.
/// Frame indices count on; the device clock mapping and the orientation filters restart (the
/// device's clock restarted, and the hand moved meanwhile).
///
/// Threads and locks (docs/threading.md, "Inside a link"). Three threads meet in a link: its
/// stream thread (or, for feed://, the thread calling push()), which alone decodes, runs the
/// pipeline and changes the link's state; the API threads, which read that state, hand over
/// calibrations and send commands; and the thread that calls start() and stop(). Each piece of
/// state two of them really share has one lock, and none of these is held while another lock is
/// taken (so they have no order), except feed_->mutex, held around a whole push():
///   - mutex_, the published state: the latest frame, the frame count, the end flag, the
///     statistics, the glove's hello (info_, its unit ASAs, ranges_), the calibrations handed
///     over (pending_*) and the pipeline's calibration as API threads read it, and stop_'s wake-up
///     (stop_cv_). Held for copies and the pipeline's switch to a new calibration only, never
///     across I/O, a callback or another lock. Waiters sleep on published_ (frames, the end)
///     or stop_cv_ (the reopen back-off).
///   - write_mutex_, the writer: one write to the stream at a time (the stream thread's START,
///     cues and restarts; API threads' commands), and the stream's replacement on a reopen.
///     Another thread than the stream thread reads stream_ only under it, and a failed write's
///     stream_->error_message() in the same hold as the write (send_packet, command): after the
///     unlock the stream may be swapped, or its last error overwritten by the next write. The
///     stream thread reads stream_ and a failed read's error without it: it alone replaces it.
///   - replies_.mutex, the command slot (ReplyMailbox): which command is in flight and its
///     reply; one Link::command at a time, the next waits for the slot.
///   - feed_->mutex, feed:// links only: a push() against start() and stop(). Not mutex_,
///     because a push runs the frame callbacks, which may call latest().
/// Everything else is owned by one thread (the stream thread while it runs; the caller of
/// start()/stop() and handshake() while it does not: decoder_, packet_, down_, silent_ns_, the
/// replay's recorded changes, the cue sent, the foreign hello) or is an atomic (link_state_,
/// reconnects_, have_pending_, compact_, stop_, next_token_, blob_stored_, sensor_cue_,
/// cue_refused_). side_ and description_ are fixed once the first hello is read (a later hello of
/// another side is refused, never taken).
class Link {
 public:
  /// @p events: told of bytes, frames, poses and state changes; @p poses: the sides' solver, fed
  /// each frame. Both outlive the link. @p config: its filters' parameters.
  Link(LinkEvents &events, PoseTracker &poses, std::size_t index,
       std::unique_ptr<transport::ByteStream> stream, StreamOpener reopen = {},
       const EngineConfig &config = {});
  /// A feed:// link (device/feed.cpp): no transport, no hello; SI samples come through push().
  Link(LinkEvents &events, PoseTracker &poses, std::size_t index, gk_side side,
       std::uint32_t rate_hz, const EngineConfig &config = {});
  ~Link();

  /// Asks for and waits for the DEVICE_INFO packet (the hello). Throws util::Error.
  void handshake();
  void start();
  void stop();

  gk_side side() const { return side_; }
  /// A copy: the stream thread replaces it when the glove says hello again.
  gk_proto_device_info info() const;
  /// The link state; any thread.
  gk_link_state link_state() const { return link_state_.load(std::memory_order_acquire); }
  /// Reconnections so far (the same glove back and streaming); any thread.
  std::uint64_t reconnects() const { return reconnects_.load(std::memory_order_relaxed); }
  /// The glove's identity from its hello (a copy: the stream thread replaces it). Any thread.
  GloveInfo glove_info() const;
  /// The latest frame into @p out; Errc::timeout while none has been published. Any thread.
  util::Result latest(Frame &out) const;
  /// Waits up to @p timeout_ns (0: not at all) for a frame with an index above @p after_index,
  /// copied into @p out. Errc::timeout when none came in time, Errc::disconnected when the link
  /// is down, ended or stopped (link_state() says which). Any thread.
  util::Result wait(std::uint64_t after_index, std::int64_t timeout_ns, Frame &out) const;
  /// A copy of the statistics (updated with each chunk of bytes and each read timeout). Any
  /// thread.
  LinkStats stats() const;
  std::string describe() const;
  /// The wire frame of the link's DEVICE_INFO, for recording headers.
  std::vector<std::uint8_t> hello_frame() const;

  /// The glove's guided sensor calibration (fed on the stream thread while it runs).
  SensorCalibrator &calibrator() { return calibrator_; }
  const SensorCalibrator &calibrator() const { return calibrator_; }
  /// Solves the running sensor calibration into @p next (the calibrations to apply when every
  /// glove's run is good); see SensorCalibrator::finish.
  bool finish_calibration(std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &next,
                          std::array<bool, GK_UNITS_PER_SIDE> &accepted,
                          std::array<UnitResult, GK_UNITS_PER_SIDE> &units, std::string &message);
  /// Hands new per-unit calibrations to the stream thread, which switches at its next frame.
  /// @p mark_calibrated: units with accepted set lose GK_UNIT_FLAG_UNCALIBRATED.
  void apply_calibration(const std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &next,
                         const std::array<bool, GK_UNITS_PER_SIDE> &accepted, bool mark_calibrated);
  /// Hands over @p next through the same handoff, with exactly the units of @p calibrated marked
  /// calibrated (a stored calibration, or the nominal scales for a reset to factory).
  void replace_calibration(const std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &next,
                           const std::array<bool, GK_UNITS_PER_SIDE> &calibrated);
  /// The calibrations in use, or about to be (a handoff not yet taken), and which units came from
  /// a calibration.
  void active_calibration(std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &out,
                          std::array<bool, GK_UNITS_PER_SIDE> &calibrated) const;
  /// The calibrations the stream thread converts with now (not a handoff not yet taken). The
  /// stream thread's view; other threads get it under mutex_.
  void calibration_in_use(std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &out,
                          std::array<bool, GK_UNITS_PER_SIDE> &calibrated) const;
  /// A replay's calibration changes after its first frame, in frame order: each is used from its
  /// first_frame on, as the live run did (device/replay_calibration.cpp). Before start().
  void set_recorded_calibrations(std::vector<RecordedCalibration> changes);
  /// Frames published so far.
  std::uint64_t frames_published() const;
  /// The link's place in the device (its link index in a recording).
  std::size_t index() const { return index_; }
  /// The glove's full-scale ranges (DEVICE_INFO), a copy (a rebooted glove's hello may change
  /// them). Any thread.
  calibration::SensorRanges ranges() const;
  /// The nominal (uncalibrated) calibration of the unit on @p segment: ranges() with that unit's
  /// AK8963 fuse-ROM ASA from a protocol 1.2 DEVICE_INFO (128, no adjustment, from an older
  /// firmware or for an AK8963 that did not answer at bring-up). Thread-safe.
  calibration::UnitCalibration nominal_calibration(std::size_t segment) const;

  /// Feeds received bytes through the decoder and the pipeline. The stream thread's body; public
  /// so that benchmarks and tests can drive the pipeline without a thread.
  void process(std::span<const std::uint8_t> bytes, std::int64_t received_ns);

  /// Whether a device answers this link's commands: false for replay:// (a recording) and
  /// feed:// links, which are then never asked (device_copy.hpp). Thread-safe.
  bool answers_commands() const;
  /// Sends @p command (its token is assigned here) and waits up to @p timeout_ns for the reply
  /// with that token: the caller reads the stream itself before start() (as handshake() does),
  /// the stream thread hands the reply over while streaming. One command at a time; other
  /// threads' commands wait. Not concurrently with start() or stop() (the Device serialises
  /// them). @p why says what went wrong unless Replied.
  CommandOutcome command(gk_proto_packet &command, std::int64_t timeout_ns, gk_proto_packet &reply,
                         std::string &why);
  /// Whether the glove holds a calibration blob: what this session last wrote (or cleared), else
  /// DEVICE_INFO's GK_PROTO_INFO_CALIB_STORED.
  bool calibration_blob_stored() const;
  void note_calibration_blob_written(bool stored);

  bool is_feed() const { return feed_ != nullptr; }
  /// The sensor or gyro-bias run's cue for the glove (a gk_proto_calib_cue: SENSOR_SWEEP,
  /// KEEP_STILL, NONE), set by the Device at the run's start, finish and cancel; any thread. The
  /// stream thread sends it (update_calibration_cue).
  void set_sensor_cue(gk_proto_calib_cue cue) {
    sensor_cue_.store(static_cast<std::uint8_t>(cue), std::memory_order_release);
  }
  /// Asks the glove for @p mode (CMD_SET_MODE) and waits for its ACK; after handshake(), before
  /// start(). A reopened link asks again after its hello. Throws util::Error:
  /// Errc::version_mismatch when the glove refuses the mode as unsupported (a firmware without
  /// the fusion core), Errc::protocol for another refusal, Errc::timeout without an answer,
  /// Errc::io when the command cannot be sent.
  void set_mode(gk_proto_mode mode);
  /// Whether the link carries compact frames (orientations fused on the glove, no raw samples):
  /// asked for with set_mode(), or announced by the hello (a recording of a compact stream). Any
  /// thread.
  bool compact() const { return compact_.load(std::memory_order_acquire); }
  /// feed:// links: one frame of calibrated SI samples (units indexed by gk_segment) through the
  /// pipeline on the calling thread: fusion, poses, callbacks. Throws util::Error, changing
  /// nothing: Errc::bad_state when not started, Errc::invalid_argument for a non-finite
  /// value, unknown flag bits or a device time that does not increase.
  void push(std::int64_t device_time_us, std::span<const FrameUnit> units);

 private:
  void run();
  /// The stream reported @p status (Disconnected, Error or Closed): counts, wakes waiters,
  /// closes the stream, reports DISCONNECTED.
  void lose_link(transport::IoStatus status, std::int64_t now_ns);
  /// Takes the link down for @p why: wakes waiters, closes a reopenable stream, reports
  /// @p state (DISCONNECTED or WRONG_GLOVE); @p disconnect counts it in LinkStats::disconnects.
  void go_down(gk_link_state state, const std::string &why, bool disconnect, std::int64_t now_ns);
  /// Why @p hello (a hello after the first) is not the glove this link opened; empty when it is.
  std::string foreign_hello(const gk_proto_device_info &hello) const;
  /// Why a hello is refused whatever glove came first: the protocol major version of its
  /// DEVICE_INFO, and a live glove's empty serial number. Empty when it is usable.
  std::string unusable_hello(const gk_proto_device_info &hello) const;
  /// Whether a Link::command waits for its reply (the data timeout then waits too: a glove
  /// writing its flash may send no frame for seconds).
  bool command_waiting();
  /// Reopens the stream until the same glove is back and streaming (true) or stop() is called
  /// (false). Stream thread.
  bool reconnect();
  enum class Hello { Same, Other, Failed, Stopped };
  /// Asks the reopened stream for its hello and checks it is the glove opened first. On Same,
  /// @p rest holds the bytes read after the hello (in @p buffer).
  Hello read_hello(std::span<std::uint8_t> buffer, std::span<const std::uint8_t> &rest,
                   std::string &why);
  /// Waits up to @p ns for stop(); true if it was called.
  bool wait_for_stop(std::int64_t ns);
  /// Stores @p state and, if it changed, tells the device's link callback.
  void set_link_state(gk_link_state state, const std::string &message);
  /// The two halves of set_link_state(): stores @p state (true if it changed), then tells the
  /// log and the link callback (never under mutex_: the callback may call read-only functions).
  bool store_link_state(gk_link_state state);
  void announce_link_state(gk_link_state state, const std::string &message);
  void handle(const gk_proto_packet &packet, std::int64_t received_ns);
  void on_info(const gk_proto_device_info &info);
  /// The same glove's unasked hello while streaming (it rebooted, the link stayed up): the
  /// clock mapping and filters restart, and it is asked for its mode and START again.
  void restart_rebooted();
  // The clock mapping and the filters start afresh, then (SET_MODE and) START: a glove that
  // restarted (a reboot mid-stream, a reconnection). util::Error if a command cannot be sent.
  void restart_stream();
  void on_raw(const gk_proto_raw_samples &raw, std::int64_t received_ns);
  /// A COMPACT_SAMPLES frame: checked whole (unit count, unit quaternions), then the glove's own
  /// orientations become the frame (no filter runs) and go to the solver as raw frames' do.
  void on_compact(const gk_proto_compact_samples &compact, std::int64_t received_ns);
  /// Sends @p command (its token assigned here) without waiting for a reply. Throws util::Error.
  void send_packet(gk_proto_packet &command);
  void send_command(gk_proto_packet_type type);
  std::uint16_t take_token();  // nonzero, never the same twice in a row; any thread
  /// Before the pipeline builds the next frame: the calibrations handed over (apply_calibration,
  /// a replay's recorded changes) take effect there. Returns the frame's index.
  std::uint64_t take_handoff(std::int64_t received_ns);
  /// Publishes the pipeline's frame: latest frame and waiters, then poses and callbacks.
  void publish_frame();
  /// Stream thread, after each frame: tells the glove (CMD_CALIB_CUE, docs/protocol.md) which
  /// calibration step the user is at when it changed: the sensor run's cue, or the pose run's
  /// stage of this side (N-pose, forward pose, none once the side is done). Never waits for the
  /// reply (the stream thread reads it); a glove that NACKs the command (a firmware before
  /// protocol 1.3) is not asked again.
  void update_calibration_cue();
  /// The pipeline converts with @p next from now on and restarts its filters (under mutex_).
  void use_calibration_locked(
      const std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &next,
      const std::array<bool, GK_UNITS_PER_SIDE> &calibrated);
  /// A replay: the recording's pose calibration change due at this frame (due_pose_).
  void apply_recorded_pose();
  void start_feed();
  void stop_feed();
  void update_stats_locked(std::int64_t now_ns);

  LinkEvents &events_;
  PoseTracker &poses_;
  const EngineConfig config_;  // the filters' parameters
  std::size_t index_;
  // Replaced by the stream thread when it reopens the link, under write_mutex_; other threads
  // write to it only under write_mutex_, and read it only when no stream thread runs (a command
  // before start()).
  std::unique_ptr<transport::ByteStream> stream_;
  const StreamOpener reopen_;
  const std::string description_;  // stream_->describe(), the same after a reopen
  const bool answers_commands_;
  // The stream's bytes come at the glove's pace (ByteStream::device_paced): the data timeout
  // applies.
  const bool device_paced_;
  std::atomic<gk_link_state> link_state_{GK_LINK_STATE_CONNECTED};
  std::atomic<std::uint64_t> reconnects_{0};
  // The link is lost and the stream closed: written by the stream thread, and by start/stop
  // only while no stream thread runs.
  bool down_ = false;
  // The stream thread's (the caller's before start()): the decoder and its packet.
  gk_proto_decoder decoder_{};
  gk_proto_packet packet_{};
  // The hello: written by the stream thread under mutex_ (it reads them without: the only
  // writer), read by other threads under mutex_.
  gk_proto_device_info info_{};
  calibration::SensorRanges ranges_{};
  // Per segment: the unit's fuse-ROM ASA (DEVICE_INFO 1.2), 128 where unknown.
  MagAsa mag_asa_ = unknown_asa();
  static MagAsa unknown_asa() {
    MagAsa a{};
    for (auto &unit : a) unit = {128, 128, 128};
    return a;
  }
  bool have_info_ = false;        // stream thread; set before start() by handshake()
  gk_side side_ = GK_SIDE_RIGHT;  // fixed by the first hello, read by any thread
  // The frame path, the stream thread's. Its calibration is changed by the stream thread only,
  // under mutex_ (API threads read it under that lock); API threads hand new ones over through
  // pending_* (under mutex_), flagged by have_pending_ so that a frame takes no lock for it.
  FramePipeline pipeline_;
  std::atomic<bool> have_pending_{false};
  std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> pending_calibration_{};
  std::array<bool, GK_UNITS_PER_SIDE> pending_calibrated_{};
  SensorCalibrator calibrator_;
  // A replay's calibration changes (stream thread only after start()), the next one to apply,
  // and the pose calibration due at the frame being built (set by begin_frame).
  std::vector<RecordedCalibration> recorded_;
  std::size_t next_recorded_ = 0;
  std::optional<std::optional<skeleton::SideCalibration>> due_pose_;
  // The mode set_mode() asked for, asked again after a reopen (the glove booted in raw mode).
  gk_proto_mode requested_mode_ = GK_PROTO_MODE_RAW;
  std::atomic<bool> compact_{false};
  // Another glove's hello arrived (foreign_hello()): process() decodes nothing more, and the
  // thread that runs it takes the link down as WRONG_GLOVE with foreign_why_.
  bool foreign_hello_seen_ = false;
  std::string foreign_why_;
  // The data timeout: the time the stream thread spent in read() since the last frame (time in
  // callbacks and processing is not silence of the glove), and the bound, from the hello's rate.
  std::int64_t silent_ns_ = 0;
  // restart_rebooted() sent START and no frame came since (it is not sent again until one does).
  bool restarted_since_frame_ = false;
  std::int64_t data_timeout_ns_ = kDataTimeoutFloorNs;
  std::atomic<std::uint16_t> next_token_{1};
  std::mutex write_mutex_;  // the writer: one write to stream_ at a time, and its replacement
  ReplyMailbox replies_;    // the command slot; filled by handle() with the awaited reply
  std::atomic<std::int8_t> blob_stored_{-1};  // -1: as DEVICE_INFO says; 0/1: written here
  std::atomic<std::uint8_t> sensor_cue_{GK_PROTO_CUE_NONE};  // set_sensor_cue()
  std::uint8_t sent_cue_ = GK_PROTO_CUE_NONE;                // stream thread: the glove's cue now
  std::atomic<bool> cue_refused_{false};  // the glove NACKed CMD_CALIB_CUE: not asked again

  // The published state (see the class comment): the latest frame, counts, end and statistics,
  // the hello above, the calibration handoff and stop_cv_. Waiters sleep on published_.
  mutable std::mutex mutex_;
  mutable std::condition_variable published_;
  Frame latest_{};
  std::uint64_t frames_ = 0;
  bool ended_ = false;
  LinkStats stats_{};
  std::int64_t rate_window_start_ns_ = 0;
  std::uint64_t rate_window_frames_ = 0;
  // Until the first full one-second window: when the first frame came and how many frames had
  // come then (the rate is measured from it), and the frames at the last rate update.
  bool rate_window_full_ = false;
  std::int64_t rate_first_ns_ = 0;
  std::uint64_t rate_first_frames_ = 0;
  std::uint64_t rate_last_frames_ = 0;
  std::array<std::uint32_t, GK_UNITS_PER_SIDE> flags_window_{};

  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::condition_variable stop_cv_;  // on mutex_: stop() wakes the reconnect back-off at once

  // feed:// links only (nullptr otherwise). The mutex serialises push() with start/stop.
  struct Feed {
    std::mutex mutex;
    bool started = false;
    std::int64_t t0_device_us = -1;  // first pushed frame: its device time and host time
    std::int64_t t0_host_ns = 0;
  };
  std::unique_ptr<Feed> feed_;
};

}  // namespace gk::device
