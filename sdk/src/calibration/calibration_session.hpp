// SPDX-License-Identifier: Apache-2.0
// An incremental calibration session for one unit, the engine of a guided calibration: samples
// come one at a time, the session keeps a bounded buffer of the useful ones and a live coverage
// figure per sensor ("rotate until both bars are full"), and finish() runs the fits of
// ellipsoid_fit.hpp and the static gyro bias (eq. 9).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "calibration/ellipsoid_fit.hpp"
#include "calibration/gyro_bias.hpp"
#include "calibration/sensor_model.hpp"

namespace gk::calibration {

/// Rest detection defaults for uncalibrated input: the gyro bias is unknown, so the rate
/// threshold is the MPU9250's zero-rate tolerance (5 deg/s); the standard deviation conditions
/// do the work.
RestDetectorParams uncalibrated_rest_params(double sample_rate_hz);

struct CalibrationSessionParams {
  /// Rest detection; rest.sample_rate_hz is the session's input rate.
  RestDetectorParams rest = uncalibrated_rest_params(200.0);
  std::size_t accel_capacity = 2000;  ///< rest accelerometer samples kept (pre-reserved)
  std::size_t mag_capacity = 2000;    ///< magnetometer samples kept (pre-reserved)
  int coverage_bins = 50;             ///< direction cells of the live coverage figure
  /// A cell takes at most this many times its fair share (capacity / bins) of samples, so that a
  /// long pause in one pose does not fill the buffer.
  double cell_quota_factor = 2.0;
  /// A magnetometer sample is kept only if it differs from the last kept one by this much, uT.
  /// Default 2 uT: about 4 % of the field, and well above the AK8963 noise (~0.3 uT per axis),
  /// so a unit held still adds few samples.
  double mag_min_step_uT = 2.0;
  EllipsoidFitOptions accel_fit = accel_fit_options();
  EllipsoidFitOptions mag_fit = mag_fit_options();
  /// Rest samples needed for the static gyro bias.
  std::size_t min_gyro_rest_samples = 50;
  /// Estimate the rotation of the mag frame onto the accel frame (align_mag_to_accel) from the
  /// paired rest samples and fold it into the mag correction.
  bool align_mag = true;
};

/// Live figures of a session.
struct SessionProgress {
  std::size_t accel_samples = 0;      ///< rest accel samples in the buffer
  std::size_t mag_samples = 0;        ///< mag samples in the buffer
  std::size_t gyro_rest_samples = 0;  ///< samples behind the static gyro bias
  double accel_coverage = 0.0;        ///< fraction of cells hit by rest accel directions
  double mag_coverage = 0.0;          ///< fraction of cells hit by mag directions
  bool at_rest = false;
};

struct CalibrationSessionResult {
  EllipsoidFitResult accel;
  EllipsoidFitResult mag;
  /// Mag-to-accel rotation from paired rest samples, applied to the mag correction when it and
  /// both fits succeeded. Not part of ok(): without it the mag keeps its symmetric gauge.
  MagAlignmentResult alignment;
  bool gyro_ok = false;
  std::string gyro_message;  ///< empty when gyro_ok
  Eigen::Vector3d gyro_bias_rad_s = Eigen::Vector3d::Zero();
  std::size_t gyro_rest_samples = 0;

  bool ok() const { return accel.ok() && mag.ok() && gyro_ok; }
};

namespace detail {

/// Bounded sample buffer with live direction-cell counts around a centre estimate. The centre is
/// zero (accelerometer: its bias is a few % of g) or the per-axis mid-range of the kept samples
/// (magnetometer: hard iron can exceed the field); the cells are rebuilt when the centre moves
/// by more than 5 % of the radius, so the figure stays right while hard iron is being learnt.
class CoverageBuffer {
 public:
  CoverageBuffer(std::size_t capacity, int bins, double quota_factor, bool track_centre);
  /// Keeps v if there is room and its cell is under quota. When the buffer is full, v replaces a
  /// sample of the most crowded cell if its own cell holds less than half as many, so a buffer
  /// filled early still ends up spread over the sphere. Returns whether v was kept.
  bool offer(const Eigen::Vector3d &v);
  double coverage() const;
  std::span<const Eigen::Vector3d> samples() const { return samples_; }
  const Eigen::Vector3d &last() const { return samples_.back(); }
  bool empty() const { return samples_.empty(); }
  void clear();

 private:
  void rebin();

  std::size_t capacity_;
  std::size_t quota_;
  bool track_centre_;
  DirectionBins bins_;
  std::vector<Eigen::Vector3d> samples_;
  std::vector<int> cell_of_;  // cell of each sample, for replacement
  std::vector<int> counts_;
  std::size_t cursor_ = 0;  // where the search for a replacement victim resumes
  int occupied_ = 0;
  Eigen::Vector3d min_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d centre_ = Eigen::Vector3d::Zero();  // centre the cells were computed for
};

}  // namespace detail

/// One unit's session. Feed nominal SI samples: convert_unit() with nominal_calibration(ranges).
/// add() does not allocate (buffers are reserved at construction); finish() does.
class CalibrationSession {
 public:
  explicit CalibrationSession(const CalibrationSessionParams &params = {});

  void add(const UnitSample &nominal);
  SessionProgress progress() const;
  /// Runs the fits. Writes into calibration the parts that succeeded (accel, mag with its field
  /// norm, gyro bias) and leaves the others untouched; the result says which and why.
  CalibrationSessionResult finish(UnitCalibration &calibration) const;
  void reset();

  std::span<const Eigen::Vector3d> accel_samples() const { return accel_.samples(); }
  std::span<const Eigen::Vector3d> mag_samples() const { return mag_.samples(); }
  const CalibrationSessionParams &params() const { return params_; }

 private:
  CalibrationSessionParams params_;
  RestDetector detector_;
  detail::CoverageBuffer accel_;
  detail::CoverageBuffer mag_;
  Eigen::Vector3d gyro_rest_sum_ = Eigen::Vector3d::Zero();
  std::size_t gyro_rest_count_ = 0;
  std::vector<Eigen::Vector3d> mag_window_;  // mag ring in step with the detector's window
  std::vector<Eigen::Vector3d> pair_accel_;  // rest pairs for the mag alignment (reserved)
  std::vector<Eigen::Vector3d> pair_mag_;
};

}  // namespace gk::calibration
