// SPDX-License-Identifier: Apache-2.0
// Guided sensor calibration of one glove side (18 units): what the engine, the CLI wizard and the
// pipeline evaluation feed live and finish.
//
// Step 1, SideSensorCalibration: the user holds the arm and hand still in many orientations,
// turning between them (the `sensor_calibration` / `wizard` simulator motions). Per unit, a
// CalibrationSession keeps the rest accelerometer samples and the magnetometer samples with live
// coverage figures (ellipsoid fits, eqs. 5-8, and the mag-to-accel alignment), and a
// GyroGainRecorder keeps the gyro log and the still holds for the gyro gain and bias fit
// (gyro_gain.hpp). finish() runs the fits and says, per unit, accepted or why not.
//
// Step 2, GyroBiasCalibration: the user keeps still a few seconds; per unit the static gyro bias
// (eq. 9) from the samples its rest detector accepts.
//
// Units are indexed 0..17 in the skeleton's segment order (skeleton::Segment: upper arm, forearm,
// hand, thumb metacarpal .. little distal); this stage does not depend on the skeleton. Input:
// nominal SI samples, i.e. convert_unit() with UnitConversion::from(nominal_calibration(ranges)).
// Memory is reserved at construction; add() does not allocate. Not thread-safe: one thread feeds
// and finishes (the engine's stream thread), or the caller serialises.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "calibration/calibration_session.hpp"
#include "calibration/gyro_bias.hpp"
#include "calibration/gyro_gain.hpp"
#include "calibration/sensor_model.hpp"

namespace gk::calibration {

/// Units per glove side (= skeleton::kSegmentCount).
inline constexpr std::size_t kUnitsPerSide = 18;
/// Bit u set: unit u is present in a frame (all 18 by default).
inline constexpr std::uint32_t kAllUnitsMask = (1u << kUnitsPerSide) - 1u;

struct SideCalibrationParams {
  double sample_rate_hz = 100.0;  ///< input rate, Hz (sizes the rest window and the log)
  /// Rest gate for uncalibrated input: |mean gyro| limit, deg/s, and the accelerometer spread
  /// limit, m/s^2. The bias is unknown, so the rate gate must pass the MPU9250's zero-rate
  /// offset of up to +-5 deg/s per axis (8.7 deg/s in norm); the spread gates do the work.
  double rest_rate_dps = 9.0;
  double rest_accel_std_m_s2 = 0.3;
  /// Coverage floors (fraction of 50 direction cells) for the done flag and the fits. The accel
  /// sees only the holds (about 20 directions: 0.25 asks for 13 distinct cells); the mag sees
  /// the moves too.
  double accel_min_coverage = 0.25;
  double mag_min_coverage = 0.3;
  std::size_t min_accel_samples = 30;  ///< rest accel samples for the fit and the done flag
  std::size_t min_mag_samples = 30;    ///< mag samples for the fit and the done flag
  /// Longest run whose gyro log is kept, s: bounds memory (16 bytes per sample and unit, reserved
  /// at construction: 120 s at 100 Hz is 3.5 MB per side). Past it the fits still take the
  /// session buffers, the gyro gain fit only what was logged.
  double max_duration_s = 120.0;
  /// Fit the gyro gain (scale and cross-axis) from the holds. false: gyro correction identity,
  /// bias from the static rest samples.
  bool fit_gyro_gain = true;
  /// Rotate the mag correction onto the accel frame (align_mag_to_accel from paired rest
  /// samples), as CalibrationSessionParams::align_mag.
  bool align_mag = true;
  double min_hold_s = 0.2;  ///< a rest run shorter than this is no hold for the gyro gain fit
  GyroGainFitParams gyro_gain{};
  /// A unit with more than this fraction of unusable samples (non-finite values, a time step not
  /// in (0, max_dt_s]) is refused: its wiring or firmware is suspect.
  double max_rejected_fraction = 0.01;
  double max_dt_s = 1.0;  ///< largest accepted time step between two samples of a unit, s
};

/// Live figures of one unit.
struct SideUnitProgress {
  std::size_t samples = 0;           ///< usable samples added
  std::size_t rejected_samples = 0;  ///< non-finite values or bad time steps
  std::size_t accel_samples = 0;     ///< rest accel samples kept for the fit
  std::size_t mag_samples = 0;       ///< mag samples kept for the fit
  std::size_t rest_samples = 0;      ///< samples at rest so far
  std::size_t holds = 0;             ///< still holds recorded for the gyro gain fit
  double accel_coverage = 0.0;       ///< 0..1, fraction of direction cells hit at rest
  double mag_coverage = 0.0;         ///< 0..1
  bool at_rest = false;
  bool log_full = false;  ///< max_duration_s reached: the gyro log takes no more samples
  /// Enough coverage and samples for both ellipsoid fits (and enough holds for the gyro gain fit
  /// when it is on).
  bool done = false;
  double fraction = 0.0;  ///< 0..1 towards done (mean of the clipped sub-figures)
};

/// Quality of one unit's calibration, for the result table and the calibration file.
struct UnitCalibrationQuality {
  bool seen = false;                ///< the unit sent at least one usable sample
  bool accepted = false;            ///< all fits succeeded and the sample quality is good
  std::string reason;               ///< empty when accepted; otherwise every reason, "; "-separated
  double accel_residual_rms = 0.0;  ///< ellipsoid residual RMS, fraction of g
  double mag_residual_rms = 0.0;    ///< ellipsoid residual RMS, fraction of the field norm
  double accel_coverage = 0.0;      ///< 0..1, after calibration
  double mag_coverage = 0.0;        ///< 0..1, after calibration
  std::size_t accel_samples = 0;
  std::size_t mag_samples = 0;
  std::size_t rejected_samples = 0;
  double mag_field_norm_uT = 0.0;  ///< field norm the mag correction maps onto, uT
  bool mag_aligned = false;        ///< the mag-to-accel rotation was found and applied
  double dip_angle_rad = 0.0;      ///< from the alignment, rad
  Eigen::Vector3d gyro_bias_rad_s = Eigen::Vector3d::Zero();  ///< the calibration's gyro bias
  bool gyro_gain_ok = false;
  double gyro_gain_residual_rms_rad = 0.0;  ///< rotation residual per hold pair, rad
  std::size_t gyro_holds = 0;               ///< holds behind the gyro gain fit
};

struct SideUnitResult {
  /// Ranges as given to finish(); accel, mag (with field norm) and gyro where their fits
  /// succeeded, nominal where not. Apply it only when quality.accepted.
  UnitCalibration calibration;
  UnitCalibrationQuality quality;
  CalibrationSessionResult session;  ///< the ellipsoid fits and alignment in detail
  GyroGainFitResult gyro_gain;       ///< the gyro fit in detail
};

struct SideCalibrationResult {
  std::array<SideUnitResult, kUnitsPerSide> units;
  std::size_t accepted_units = 0;
  bool ok = false;      ///< every unit accepted
  std::string message;  ///< empty when ok; otherwise names each refused unit and why
};

class SideSensorCalibration {
 public:
  /// Throws std::invalid_argument for parameters out of range (rate, duration, floors).
  explicit SideSensorCalibration(const SideCalibrationParams &params = {});

  /// One nominal sample of unit (0..17); dt_s is the time since this unit's previous sample (the
  /// first sample's value is not used for integration). Returns false, and counts the sample as
  /// rejected, when the unit index is out of range, a value is not finite or dt_s is not in
  /// (0, max_dt_s]. No allocation.
  bool add(std::size_t unit, const UnitSample &nominal, double dt_s);
  /// A whole frame: samples[u] for every unit whose bit is set in present_mask. No allocation.
  void add_frame(std::span<const UnitSample, kUnitsPerSide> nominal, double dt_s,
                 std::uint32_t present_mask = kAllUnitsMask);

  /// Live figures of one unit (out of range: all zero).
  SideUnitProgress progress(std::size_t unit) const;
  /// Side-level progress: mean of the units' fractions, 0..1.
  double fraction_done() const;
  std::size_t units_done() const;
  bool all_done() const { return units_done() == kUnitsPerSide; }

  /// Runs the fits of every unit. ranges[u] is unit u's SensorRanges (from the device info).
  /// Offline: allocates, some milliseconds per unit. Does not change the collected data.
  SideCalibrationResult finish(const std::array<SensorRanges, kUnitsPerSide> &ranges) const;
  /// Same, one SensorRanges for every unit.
  SideCalibrationResult finish(const SensorRanges &ranges) const;

  /// Drops everything collected (an aborted calibration keeps nothing).
  void reset();
  const SideCalibrationParams &params() const { return params_; }

 private:
  struct Unit {
    Unit(const CalibrationSessionParams &session_params,
         const GyroGainRecorderParams &recorder_params)
        : session(session_params), recorder(recorder_params) {}
    CalibrationSession session;
    GyroGainRecorder recorder;
    std::size_t samples = 0;
    std::size_t rejected = 0;
    std::size_t rest_samples = 0;
  };

  SideCalibrationParams params_;
  CalibrationSessionParams session_params_;
  std::size_t min_holds_ = 0;
  std::vector<Unit> units_;
};

/// Tuning of the gyro-bias step.
struct GyroBiasCalibrationParams {
  double sample_rate_hz = 100.0;  ///< input rate, Hz
  /// Rest detection on nominal samples. The rate gate is wide (9 deg/s: the MPU9250 zero-rate
  /// offset tolerance of +-5 deg/s per axis, in norm) since the bias is what is measured; the
  /// standard-deviation gates do the work.
  double rest_rate_dps = 9.0;
  double rest_gyro_std_dps = 1.0;
  double rest_accel_std_m_s2 = 0.3;
  /// Rest samples needed per unit for done, s of data. Rest is declared 0.5 s after the unit
  /// stops (window 0.25 s + 0.25 s), so 2 s still give 1.5 s of rest samples.
  double required_rest_s = 1.5;
  double max_bias_dps = 10.0;  ///< a larger mean is refused (the unit turned slowly), deg/s
};

struct GyroBiasUnitProgress {
  std::size_t samples = 0;       ///< usable samples added
  std::size_t rest_samples = 0;  ///< samples behind the bias so far
  bool at_rest = false;
  bool done = false;      ///< rest_samples >= required
  double fraction = 0.0;  ///< 0..1 towards done
  RestStatistics rest{};  ///< the rest detector's last window (why the unit is not at rest)
};

struct GyroBiasUnitResult {
  bool seen = false;
  bool ok = false;
  std::string reason;                                    ///< empty when ok
  Eigen::Vector3d bias_rad_s = Eigen::Vector3d::Zero();  ///< nominal gyro mean at rest, rad/s
  /// Standard error of the mean from the sample spread, rad/s (norm over the axes).
  double standard_error_rad_s = 0.0;
  std::size_t rest_samples = 0;
};

struct GyroBiasCalibrationResult {
  std::array<GyroBiasUnitResult, kUnitsPerSide> units;
  std::size_t ok_units = 0;
  bool ok = false;
  std::string message;  ///< names each unit without a bias and why
};

/// The "keep still" step: per unit the static gyro bias b_g of eq. 1/9 on nominal samples. The
/// bias is in nominal units, so it is the bias of calibrated = C (v - b) whatever C the gyro
/// gain fit found; apply() writes it into the unit calibrations.
class GyroBiasCalibration {
 public:
  /// Throws std::invalid_argument for parameters out of range.
  explicit GyroBiasCalibration(const GyroBiasCalibrationParams &params = {});

  /// One nominal sample of unit (0..17). Returns false for a bad unit index or non-finite values
  /// (never rest). No allocation.
  bool add(std::size_t unit, const UnitSample &nominal);
  void add_frame(std::span<const UnitSample, kUnitsPerSide> nominal,
                 std::uint32_t present_mask = kAllUnitsMask);

  GyroBiasUnitProgress progress(std::size_t unit) const;
  double fraction_done() const;  ///< mean of the units' fractions
  bool all_done() const;

  GyroBiasCalibrationResult finish() const;
  /// Writes the bias of every ok unit of result into calibrations[u].gyro.bias.
  static void apply(const GyroBiasCalibrationResult &result,
                    std::array<UnitCalibration, kUnitsPerSide> &calibrations);
  void reset();
  const GyroBiasCalibrationParams &params() const { return params_; }

 private:
  struct Unit {
    explicit Unit(const RestDetectorParams &rest) : detector(rest) {}
    RestDetector detector;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Vector3d sum_sq = Eigen::Vector3d::Zero();
    std::size_t rest_samples = 0;
    std::size_t samples = 0;
  };
  GyroBiasCalibrationParams params_;
  std::size_t required_samples_ = 1;
  std::vector<Unit> units_;
};

}  // namespace gk::calibration
