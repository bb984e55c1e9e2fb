// SPDX-License-Identifier: Apache-2.0
// One glove's guided sensor calibration in the engine: the whole-side fits of
// calibration/side_calibration.hpp (accelerometer and magnetometer ellipsoids, gyro gain and bias
// from the holds: "rotate the hand and arm through all orientations") or the keep-still gyro bias,
// fed on the stream thread with nominal SI samples, finished on an API thread.
//
// Threads: add() runs on the link's stream thread; start/status/finish/cancel on API threads; one
// mutex guards the run (add() holds it for the few microseconds of an 18-unit frame, and only
// while a run is going).
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <atomic>
#include <memory>
#include <mutex>
#include <string>

#include "calibration/side_calibration.hpp"
#include "device/engine_types.hpp"

namespace gk::device {

class SensorCalibrator {
 public:
  SensorCalibrator();
  ~SensorCalibrator();

  /// Starts a run of @p kind (sensors or gyro_bias) for a stream at @p rate_hz. Allocates the
  /// run's buffers.
  void start(CalibrationKind kind, double rate_hz);
  void cancel();
  bool running() const { return running_.load(std::memory_order_acquire); }

  /// Stream thread: one frame of nominal samples, indexed by segment; bit s of @p present_mask set
  /// when unit s is in the frame. No allocation.
  void add(const std::array<calibration::UnitSample, calibration::kUnitsPerSide> &nominal,
           std::uint32_t present_mask, double dt_s);

  /// Fills @p out (whose side the caller set) while a run is going; leaves it as it is else.
  void status(CalibrationStatus &out) const;

  /// Solves the run. Writes each unit's result into @p units (accepted, figures, reason) and, for
  /// every accepted unit, its new calibration into @p calibrations (whose other parts are kept).
  /// Returns true when every unit that sent data was accepted; @p message names the others.
  bool finish(const calibration::SensorRanges &ranges,
              std::array<calibration::UnitCalibration, calibration::kUnitsPerSide> &calibrations,
              std::array<bool, calibration::kUnitsPerSide> &accepted,
              std::array<UnitResult, GK_UNITS_PER_SIDE> &units, std::string &message);
  /// Forgets what the run collected and starts it over (after a refused finish).
  void restart();

  /// Unit @p u (a segment) in detail: the running run's live figures and the last finished
  /// attempt's results. Leaves side and segment as they are.
  void unit_detail(std::size_t u, UnitCalibrationDetail &out) const;

 private:
  /// Why @p side's run waits (CalibrationStatus::reason): the unit furthest from done and
  /// what it lacks. Under mutex_.
  std::string wait_reason(gk_side side) const;
  /// What the last finish() found for one unit, for unit_detail().
  struct UnitOutcome {
    bool accepted = false;
    double accel_residual = 0.0, mag_residual = 0.0;
    double accel_coverage = 0.0, mag_coverage = 0.0;
    Eigen::Vector3d gyro_bias_rad_s = Eigen::Vector3d::Zero();
    double gyro_bias_std_rad_s = 0.0;
    std::string reason;
  };

  mutable std::mutex mutex_;
  std::atomic<bool> running_{false};
  CalibrationKind kind_ = CalibrationKind::none;
  std::uint64_t frames_ = 0;
  double rate_hz_ = 100.0;
  std::unique_ptr<calibration::SideSensorCalibration> sensors_;
  std::unique_ptr<calibration::GyroBiasCalibration> gyro_;
  CalibrationKind outcome_kind_ = CalibrationKind::none;  // of outcomes_; none: no finish yet
  std::array<UnitOutcome, calibration::kUnitsPerSide> outcomes_{};
};

}  // namespace gk::device
