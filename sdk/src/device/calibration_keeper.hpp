// SPDX-License-Identifier: Apache-2.0
// The stored calibrations of a device's gloves (docs/calibration.md "Where the calibration is
// kept"): where each side's calibration in use came from, loading it at open and on request (the
// host file or the glove's own copy, whichever is newer), saving it to both, resetting to factory,
// and the calibration info (CalibrationInfo) the C API reports.
//
// Not thread-safe by itself: the Device calls it under its calibration mutex (the same one as
// its sensor runs, which must not overlap a load, save or reset). The sources of each side are
// also published in atomics for the stream threads' calibration records (stamp()).
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "device/link.hpp"
#include "device/pose_tracker.hpp"
#include "device/recorded_calibration.hpp"
#include "store/calibration_store.hpp"

namespace gk::device {

class CalibrationKeeper {
 public:
  /// Where one side's active calibration came from.
  struct StoredSide {
    CalibrationSource source = CalibrationSource::factory;  // sensor calibration
    std::string created_utc;                                // of it; "" factory
    CalibrationSource pose_source = CalibrationSource::factory;
    std::string pose_created_utc;
    bool unsaved = false;
    bool device_copy = false;  // the glove holds a copy in its flash (device_copy.hpp)
    std::string message;       // why a stored copy was refused, one line per problem
    std::filesystem::path path;
    // Quality figures of the calibrated units: from the file, or the last run's report.
    std::array<store::UnitQuality, GK_UNITS_PER_SIDE> quality{};
  };

  /// @p links and @p poses: the device's, which outlive the keeper.
  CalibrationKeeper(const std::vector<std::unique_ptr<Link>> &links, PoseTracker &poses)
      : links_(links), poses_(poses) {}

  /// At open: each glove's stored calibration from @p opened (the default store), when
  /// @p load; a missing file means factory, an unusable one is logged and said by info().
  void open(const store::CalibrationStore::OpenResult &opened, bool load);

  /// The side's record of where its calibration came from (a run or a replay changes it).
  StoredSide &side(gk_side side) { return stored_[static_cast<std::size_t>(side)]; }

  /// Which calibration @p link uses and where it came from. Fills all but @p out's side.
  void info(const Link &link, CalibrationInfo &out) const;
  /// Save, load, reset. @p directory: nullopt for the default
  /// (store::CalibrationStore::from_environment). Throw util::Error with the store's code and
  /// a message naming the file.
  void save(const std::optional<std::string> &directory);
  void load(const std::optional<std::string> &directory);
  void reset(const std::optional<std::string> &directory);

  /// A factory run's result for @p link's flash: its accepted units, marked factory, no pose.
  store::CalibrationRecord factory_record(const Link &link) const;
  /// Installs a stored pose calibration's body measurements and hand geometry, when it has them;
  /// a problem is logged and appended to @p refused, the lengths in use then stay.
  void restore_body(gk_side side, const std::optional<skeleton::BodyMeasurements> &measurements,
                    const std::optional<skeleton::HandGeometry> &geometry, const std::string &where,
                    std::string &refused);
  /// Copies the sides' sources where stream threads read them (stamp()); after every change.
  void publish_sources() const;
  /// Any thread: fills @p rc's sources (sensor, pose) for a calibration record of @p side.
  void stamp(RecordedCalibration &rc, gk_side side) const;

 private:
  /// Takes in pose calibration runs applied since the last call: SESSION, unsaved.
  void sync_pose_runs() const;
  /// Loads and applies @p link's stored calibration from @p store. Returns the error (nullopt:
  /// applied); NotFound leaves the glove as it is with no message.
  std::optional<store::StoreError> load_side(const store::CalibrationStore &store, Link &link);
  store::CalibrationRecord record_of(const Link &link) const;
  void reset_side(Link &link);

  const std::vector<std::unique_ptr<Link>> &links_;
  PoseTracker &poses_;
  mutable std::array<StoredSide, 2> stored_{};
  mutable std::uint64_t seen_pose_runs_ = 0;
  // stored_'s sources for the stream threads' calibration records (the calibration mutex is held
  // by API threads that wait for the stream thread), and the pose runs they account for.
  mutable std::array<std::atomic<std::uint8_t>, 2> sensor_source_{};
  mutable std::array<std::atomic<std::uint8_t>, 2> pose_source_{};
  mutable std::atomic<std::uint64_t> published_pose_runs_{0};
};

}  // namespace gk::device
