// SPDX-License-Identifier: Apache-2.0
// Calibration runs of every kind (the C API's calibration calls): pose runs go to the PoseTracker,
// sensor and gyro-bias runs to each glove's SensorCalibrator, one run at a time. A finished sensor
// run's result goes to each link (and, for a factory run, to the glove's flash); the keeper learns
// where the calibration now comes from.
#pragma once

#include <glovekit/glovekit.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "device/calibration_keeper.hpp"
#include "device/link.hpp"
#include "device/pose_tracker.hpp"

namespace gk::device {

class CalibrationRuns {
 public:
  /// @p links, @p poses and @p keeper: the device's, which outlive the runs.
  CalibrationRuns(const std::vector<std::unique_ptr<Link>> &links, PoseTracker &poses,
                  CalibrationKeeper &keeper)
      : links_(links), poses_(poses), keeper_(keeper) {}

  /// Starts a run of @p kind (not none). Throws util::Error: Errc::bad_state while a run is
  /// going or for a device that cannot run @p kind, Errc::invalid_argument for options that do
  /// not apply.
  void start(CalibrationKind kind, const CalibrationOptions &options);
  /// The running run's progress on @p side (kind none and the rest zero when none runs).
  CalibrationStatus status(gk_side side) const;
  /// One unit in detail; @p segment < GK_UNITS_PER_SIDE.
  UnitCalibrationDetail unit_detail(gk_side side, std::size_t segment) const;
  /// Solves the run into @p report; true when applied. Throws Errc::bad_state with no run, and
  /// Errc::io (after applying it) for a factory result a glove did not store.
  bool finish(CalibrationReport &report);
  void cancel();
  /// The last finished attempt's report, of any kind; false when none finished yet.
  bool report(CalibrationReport &out) const;

  /// Guards sensor runs (start/finish/cancel, the last report) and the keeper: a load, save or
  /// reset holds it with require_no_run_locked().
  std::mutex &mutex() const { return mutex_; }
  /// Throws util::Error (Errc::bad_state, naming @p what) while a run of any kind is going.
  void require_no_run_locked(const char *what) const;

 private:
  const Link *link(gk_side side) const;

  const std::vector<std::unique_ptr<Link>> &links_;
  PoseTracker &poses_;
  CalibrationKeeper &keeper_;
  mutable std::mutex mutex_;
  CalibrationKind sensor_run_ = CalibrationKind::none;
  bool factory_run_ = false;  // the sensor run is the production line's (options.factory)
  bool have_sensor_report_ = false;
  std::uint64_t sensor_report_seq_ = 0;
  CalibrationReport sensor_report_;
};

}  // namespace gk::device
