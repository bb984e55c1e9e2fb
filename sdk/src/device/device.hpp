// SPDX-License-Identifier: Apache-2.0
// The engine: one Link per glove, composed with the pose tracker, the calibration runs, the stored
// calibrations and the recorder. Opened by URI.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "device/calibration_keeper.hpp"
#include "device/calibration_runs.hpp"
#include "device/link.hpp"
#include "device/pose_tracker.hpp"
#include "device/recorded_calibration.hpp"
#include "device/recorder.hpp"
#include "store/calibration_store.hpp"
#include "transport/byte_stream.hpp"
#include "transport/gkrec.hpp"

namespace gk::device {

/// Told of every published frame / solved pose, on the stream thread that made it (the C API
/// turns them into its public structs for the application's callbacks, capi/convert.cpp).
using FrameListener = std::function<void(const Frame &)>;
using PoseListener = std::function<void(const HandPose &)>;

class Device : private LinkEvents {
 public:
  /// Opens @p uri and completes each glove's hello. Throws util::Error with the C code.
  /// @p config: the parameters of its filters and solvers.
  static std::unique_ptr<Device> open(const std::string &uri, const EngineConfig &config = {});
  /// The engine on given streams, one per glove (tests: a fault-injecting stream around the
  /// simulator's, tests/transport/fault_engine_test.cpp): the hellos as open() reads them, the
  /// stored calibration when @p load_calibration. @p reopen: per stream, how it is opened again
  /// after a lost link (empty or shorter: never). @p mode: GK_PROTO_MODE_COMPACT asks every
  /// glove for compact frames after its hello (Link::set_mode; `mode=compact` on the URI); raw
  /// sets a glove that says it is in another mode back to raw. Throws util::Error as open() does.
  static std::unique_ptr<Device> from_streams(
      std::vector<std::unique_ptr<transport::ByteStream>> streams, std::vector<StreamOpener> reopen,
      bool load_calibration, gk_proto_mode mode = GK_PROTO_MODE_RAW,
      const EngineConfig &config = {});
  ~Device();

  void start();
  void stop();
  bool started() const { return started_; }
  /// Whether this is a feed:// device (every link a feed).
  bool is_feed() const { return !links_.empty() && links_.front()->is_feed(); }
  /// gk_device_push_samples (device/feed.cpp). Throws util::Error.
  void push_samples(gk_side side, std::int64_t device_time_us, std::span<const FrameUnit> units);

  /// The link of @p side, or nullptr.
  Link *link(gk_side side);
  const Link *link(gk_side side) const;

  /// Replaces the frame listener (empty: none); returns once a running call has returned.
  void set_frame_listener(FrameListener listener);
  void set_link_callback(gk_link_callback callback, void *payload);

  // Calibration runs of every kind (CalibrationRuns): pose runs go to the PoseTracker, sensor
  // and gyro-bias runs to each glove's SensorCalibrator. One run at a time.
  void calibration_start(CalibrationKind kind, const CalibrationOptions &options);
  CalibrationStatus calibration_status(gk_side side) const;
  /// One unit in detail; @p segment < GK_UNITS_PER_SIDE.
  UnitCalibrationDetail calibration_unit_detail(gk_side side, std::size_t segment) const;
  bool calibration_finish(CalibrationReport &report);
  void calibration_cancel();
  bool calibration_report(CalibrationReport &out) const;

  // Stored calibrations (CalibrationKeeper; docs/calibration.md "Where the calibration is
  // kept"). @p directory: nullopt for the default (store::CalibrationStore::
  // from_environment). Save, load and reset throw util::Error: Errc::bad_state while a run is
  // going, else the store's code with a message naming the file.
  CalibrationInfo calibration_info(gk_side side) const;
  void calibration_save(const std::optional<std::string> &directory);
  void calibration_load(const std::optional<std::string> &directory);
  void calibration_reset(const std::optional<std::string> &directory);

  /// Replaces the pose listener (empty: none); returns once a running call has returned.
  void set_pose_listener(PoseListener listener);
  /// Skeleton solving, body measurements and pose calibration of both sides.
  PoseTracker &poses() { return poses_; }
  const PoseTracker &poses() const { return poses_; }
  void record_start(const std::string &path);
  void record_stop();

  /// The handle the C API gives out, passed back to callbacks.
  void set_handle(gk_device *handle) { handle_ = handle; }

  /// Whether the calling thread is running one of this device's callbacks (frame, pose, link).
  bool in_callback() const noexcept;
  /// Throws util::Error (Errc::bad_state) naming @p what when the calling thread is running one
  /// of this device's callbacks: what waits for that callback to return (stop, close, replacing
  /// a callback, a push or a re-centre that needs the next frames) refuses there, where it would
  /// wait for itself (docs/threading.md).
  void refuse_in_callback(const char *what) const;

 private:
  explicit Device(const EngineConfig &config) : config_(config), poses_(config.solver) {}
  static std::unique_ptr<Device> open_feed(const std::string &uri, const EngineConfig &config);
  // LinkEvents: frames, poses and link states go to the listeners and the link callback.
  void link_frame(const Frame &frame) override;
  void link_pose(const HandPose &pose) override;
  void link_state_changed(gk_side side, gk_link_state state, const std::string &message) override;
  /// A link's chunk of wire bytes, before it is processed (its stream thread); the link's first
  /// one in a recording comes after a calibration record of what is in force.
  void link_bytes(std::size_t link, std::int64_t host_ns,
                  std::span<const std::uint8_t> bytes) override;
  /// The one place that writes a calibration record (stream thread).
  void link_calibration_changed(const Link &link, std::uint64_t frame, std::int64_t host_ns,
                                std::uint8_t changed,
                                const std::optional<skeleton::SideCalibration> *pose) override;
  /// What a calibration record of @p link says (@p changed, @p pose: as link_calibration_changed).
  CalibrationEntry calibration_entry(const Link &link, std::uint8_t changed,
                                     const std::optional<skeleton::SideCalibration> *pose);
  RecordedGlove recorded_glove(const Link &link) const;
  /// A replay:// device: the recording's calibration records (or calibration_file=, none, store,
  /// pose_calibration=none), in force at open and queued on each link. Throws util::Error for a
  /// calibration file that cannot be used.
  void use_replay_calibration(const std::string &uri);

  const EngineConfig config_;
  std::vector<std::unique_ptr<Link>> links_;
  std::mutex control_mutex_;  // start/stop/record serialisation
  bool started_ = false;

  std::mutex callback_mutex_;
  FrameListener frame_listener_;
  PoseListener pose_listener_;
  gk_link_callback link_callback_ = nullptr;
  void *link_callback_payload_ = nullptr;
  gk_device *handle_ = nullptr;

  PoseTracker poses_;

  // The stored calibrations and where each side's came from; under runs_.mutex().
  CalibrationKeeper keeper_{links_, poses_};
  CalibrationRuns runs_{links_, poses_, keeper_};

  Recorder recorder_;
};

/// Whether @p uri is a feed:// URI (its scheme; the rest is checked when it is opened).
bool is_feed_uri(const std::string &uri);
/// Whether @p uri is a replay:// URI.
bool is_replay_uri(const std::string &uri);

/// The device list: USB-HID gloves, serial gloves that answer the hello, the simulator last.
std::vector<FoundDevice> enumerate();

}  // namespace gk::device
