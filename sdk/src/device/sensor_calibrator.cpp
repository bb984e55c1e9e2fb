// SPDX-License-Identifier: Apache-2.0
#include "device/sensor_calibrator.hpp"

#include <algorithm>
#include <string_view>

#include <fmt/format.h>

#include "skeleton/model.hpp"
#include "util/error.hpp"

namespace gk::device {
SensorCalibrator::SensorCalibrator() = default;
SensorCalibrator::~SensorCalibrator() = default;

void SensorCalibrator::start(CalibrationKind kind, double rate_hz) {
  std::unique_ptr<calibration::SideSensorCalibration> sensors;
  std::unique_ptr<calibration::GyroBiasCalibration> gyro;
  if (kind == CalibrationKind::sensors) {
    calibration::SideCalibrationParams p;
    p.sample_rate_hz = rate_hz;
    // The mag-to-accel rotation is left out, as in the evaluated pipeline (gk_eval_pipeline): on
    // the simulated glove it finds only noise (0.04-0.09 deg) that then shifts the gyro gain fit.
    p.align_mag = false;
    sensors = std::make_unique<calibration::SideSensorCalibration>(p);
  } else if (kind == CalibrationKind::gyro_bias) {
    calibration::GyroBiasCalibrationParams p;
    p.sample_rate_hz = rate_hz;
    gyro = std::make_unique<calibration::GyroBiasCalibration>(p);
  } else {
    util::raise(util::Errc::invalid_argument, "kind {} is not a sensor calibration",
                static_cast<int>(kind));
  }
  std::lock_guard lock(mutex_);
  if (running_.load()) util::raise(util::Errc::bad_state, "a calibration is already running");
  sensors_ = std::move(sensors);
  gyro_ = std::move(gyro);
  kind_ = kind;
  rate_hz_ = rate_hz;
  frames_ = 0;
  running_.store(true, std::memory_order_release);
}

void SensorCalibrator::cancel() {
  std::lock_guard lock(mutex_);
  running_.store(false, std::memory_order_release);
  sensors_.reset();
  gyro_.reset();
  kind_ = CalibrationKind::none;
}

void SensorCalibrator::restart() {
  std::lock_guard lock(mutex_);
  if (sensors_) sensors_->reset();
  if (gyro_) gyro_->reset();
  frames_ = 0;
}

void SensorCalibrator::add(
    const std::array<calibration::UnitSample, calibration::kUnitsPerSide> &nominal,
    std::uint32_t present_mask, double dt_s) {
  std::lock_guard lock(mutex_);
  ++frames_;
  if (sensors_) {
    // The first frame has no step to integrate: the gyro log starts with the second.
    if (dt_s > 0.0) sensors_->add_frame(nominal, dt_s, present_mask);
  } else if (gyro_) {
    gyro_->add_frame(nominal, present_mask);
  }
}

void SensorCalibrator::status(CalibrationStatus &out) const {
  std::lock_guard lock(mutex_);
  if (!running_.load()) return;
  out.kind = kind_;
  out.frames = frames_;
  out.step = 0;
  bool all = true;
  for (std::size_t u = 0; u < calibration::kUnitsPerSide; ++u) {
    UnitProgress &s = out.units[u];
    if (sensors_) {
      const calibration::SideUnitProgress p = sensors_->progress(u);
      s.fraction = p.fraction;
      s.done = p.done;
    } else {
      const calibration::GyroBiasUnitProgress p = gyro_->progress(u);
      s.fraction = p.fraction;
      s.done = p.done;
      if (p.at_rest)
        out.still_s = std::max(out.still_s, static_cast<double>(p.rest_samples) / rate_hz_);
    }
    all = all && s.done;
  }
  out.fraction = sensors_ ? sensors_->fraction_done() : gyro_->fraction_done();
  out.done = all;
  out.reason = wait_reason(out.side);
}

std::string SensorCalibrator::wait_reason(gk_side side) const {
  constexpr double kDeg = 57.29577951308232;
  const char *label = side == GK_SIDE_LEFT ? "left" : "right";
  if (frames_ == 0) return fmt::format("{}: no frames from this glove yet", label);
  // The unit furthest from done names the wait; the count says how many are in the same case.
  int worst = -1;
  double worst_fraction = 2.0;
  int waiting = 0;
  for (std::size_t u = 0; u < calibration::kUnitsPerSide; ++u) {
    const double f = sensors_ ? sensors_->progress(u).fraction : gyro_->progress(u).fraction;
    const bool done = sensors_ ? sensors_->progress(u).done : gyro_->progress(u).done;
    if (done) continue;
    ++waiting;
    if (f < worst_fraction) {
      worst_fraction = f;
      worst = static_cast<int>(u);
    }
  }
  if (worst < 0) return fmt::format("{}: every unit is done", label);
  const std::string_view unit = skeleton::segment_name(static_cast<skeleton::Segment>(worst));
  const std::string more = waiting > 1 ? fmt::format(" ({} units waiting)", waiting) : "";
  if (sensors_) {
    const calibration::SideUnitProgress p = sensors_->progress(static_cast<std::size_t>(worst));
    return fmt::format(
        "{} {}: {:.0f} % done, accelerometer directions {:.0f} %, magnetometer {:.0f} %{}; turn "
        "slowly through new orientations and pause about 1 s in each",
        label, unit, 100.0 * p.fraction, 100.0 * p.accel_coverage, 100.0 * p.mag_coverage, more);
  }
  const calibration::GyroBiasUnitProgress p = gyro_->progress(static_cast<std::size_t>(worst));
  if (p.at_rest) {
    return fmt::format("{} {}: still, {:.0f} % of the samples{}", label, unit, 100.0 * p.fraction,
                       more);
  }
  using Failure = calibration::RestStatistics::Failure;
  const calibration::RestStatistics &r = p.rest;
  std::string why;
  switch (r.failure) {
    case Failure::GyroSpread:
      why = fmt::format("moving: gyro spread {:.2f} deg/s", r.gyro_std_rad_s * kDeg);
      break;
    case Failure::AccelSpread:
      why = fmt::format("shaking: accelerometer spread {:.2f} m/s^2", r.accel_std_m_s2);
      break;
    case Failure::AccelNorm:
      why = fmt::format("accelerating: |accel| {:.2f} m/s^2, not g", r.accel_norm_m_s2);
      break;
    case Failure::Tilt:
      why = fmt::format("turning: gravity moves {:.1f} deg/s", r.tilt_rate_rad_s * kDeg);
      break;
    case Failure::Rate:
      why = fmt::format("turning: {:.1f} deg/s, more than any gyro offset",
                        r.gyro_mean_rad_s.norm() * kDeg);
      break;
    case Failure::Invalid:
      why = "its samples are not finite";
      break;
    case Failure::Filling:
    case Failure::None:
      why = "settling (a still window takes 0.5 s)";
      break;
  }
  return fmt::format("{} {}: {}{}; keep the hands still", label, unit, why, more);
}

bool SensorCalibrator::finish(
    const calibration::SensorRanges &ranges,
    std::array<calibration::UnitCalibration, calibration::kUnitsPerSide> &calibrations,
    std::array<bool, calibration::kUnitsPerSide> &accepted,
    std::array<UnitResult, GK_UNITS_PER_SIDE> &units, std::string &message) {
  std::lock_guard lock(mutex_);
  if (!running_.load()) util::raise(util::Errc::bad_state, "no sensor calibration is running");
  accepted.fill(false);
  if (sensors_) {
    const calibration::SideCalibrationResult r = sensors_->finish(ranges);
    for (std::size_t u = 0; u < calibration::kUnitsPerSide; ++u) {
      const calibration::SideUnitResult &unit = r.units[u];
      UnitResult &out = units[u];
      out.accepted = unit.quality.accepted;
      out.residual = unit.quality.accel_residual_rms;
      out.reason = unit.quality.reason;
      UnitOutcome &o = outcomes_[u];
      o.accepted = unit.quality.accepted;
      o.accel_residual = unit.quality.accel_residual_rms;
      o.mag_residual = unit.quality.mag_residual_rms;
      o.accel_coverage = unit.quality.accel_coverage;
      o.mag_coverage = unit.quality.mag_coverage;
      o.gyro_bias_rad_s = unit.quality.gyro_bias_rad_s;
      o.gyro_bias_std_rad_s = 0.0;
      o.reason = unit.quality.reason;
      if (unit.quality.accepted) {
        calibrations[u] = unit.calibration;
        accepted[u] = true;
      }
    }
    outcome_kind_ = CalibrationKind::sensors;
    message = r.message;
    return r.ok;
  }
  const calibration::GyroBiasCalibrationResult r = gyro_->finish();
  outcome_kind_ = CalibrationKind::gyro_bias;
  for (std::size_t u = 0; u < calibration::kUnitsPerSide; ++u) {
    const calibration::GyroBiasUnitResult &unit = r.units[u];
    UnitResult &out = units[u];
    out.accepted = unit.ok;
    out.residual = unit.standard_error_rad_s;
    out.reason = unit.reason;
    accepted[u] = unit.ok;
    UnitOutcome &o = outcomes_[u];
    o = UnitOutcome{};
    o.accepted = unit.ok;
    o.gyro_bias_rad_s = unit.bias_rad_s;
    o.gyro_bias_std_rad_s = unit.standard_error_rad_s;
    o.reason = unit.reason;
  }
  calibration::GyroBiasCalibration::apply(r, calibrations);
  message = r.message;
  return r.ok;
}

void SensorCalibrator::unit_detail(std::size_t u, UnitCalibrationDetail &out) const {
  std::lock_guard lock(mutex_);
  if (running_.load()) {
    out.kind = kind_;
    if (sensors_) {
      const calibration::SideUnitProgress p = sensors_->progress(u);
      out.fraction = p.fraction;
      out.done = p.done;
      out.samples = static_cast<std::uint32_t>(p.samples);
      out.rest_samples = static_cast<std::uint32_t>(p.rest_samples);
      out.accel_coverage = p.accel_coverage;
      out.mag_coverage = p.mag_coverage;
    } else if (gyro_) {
      const calibration::GyroBiasUnitProgress p = gyro_->progress(u);
      out.fraction = p.fraction;
      out.done = p.done;
      out.samples = static_cast<std::uint32_t>(p.samples);
      out.rest_samples = static_cast<std::uint32_t>(p.rest_samples);
    }
  }
  out.result_kind = outcome_kind_;
  if (outcome_kind_ == CalibrationKind::none) return;
  const UnitOutcome &o = outcomes_[u];
  out.accepted = o.accepted;
  out.accel_residual = o.accel_residual;
  out.mag_residual = o.mag_residual;
  out.result_accel_coverage = o.accel_coverage;
  out.result_mag_coverage = o.mag_coverage;
  out.gyro_bias_rad_s = o.gyro_bias_rad_s;
  out.gyro_bias_std_rad_s = o.gyro_bias_std_rad_s;
  out.reason = o.reason;
}

}  // namespace gk::device
