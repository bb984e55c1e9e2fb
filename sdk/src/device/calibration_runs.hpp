// SPDX-License-Identifier: Apache-2.0
// Calibration runs of every kind (gk_calibration_*): pose runs go to the PoseTracker, sensor and
// gyro-bias runs to each glove's SensorCalibrator, one run at a time. A finished sensor run's
// result goes to each link (and, for a factory run, to the glove's flash); the keeper learns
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

  /// gk_calibration_start. Throws util::Error: Errc::bad_state while a run is going or for a
  /// device that cannot run @p kind, Errc::invalid_argument for flags that do not apply.
  void start(gk_calibration_kind kind, std::uint32_t flags);
  void status(gk_side side, gk_calibration_status &out) const;
  /// One unit in detail (gk_calibration_get_unit_detail); @p segment < GK_UNITS_PER_SIDE.
  void unit_detail(gk_side side, std::size_t segment, gk_calibration_unit_detail &out) const;
  bool finish(gk_calibration_report &report);
  void cancel();
  bool report(gk_calibration_report &out) const;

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
  gk_calibration_kind sensor_run_ = GK_CALIBRATION_NONE;
  bool factory_run_ = false;  // the sensor run has GK_CALIBRATION_FLAG_FACTORY
  bool have_sensor_report_ = false;
  std::uint64_t sensor_report_seq_ = 0;
  gk_calibration_report sensor_report_{};
};

}  // namespace gk::device
