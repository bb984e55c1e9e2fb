// SPDX-License-Identifier: Apache-2.0
#include "calibration/side_calibration.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace gk::calibration {

namespace {

bool finite_sample(const UnitSample &s) {
  return s.accel_m_s2.allFinite() && s.gyro_rad_s.allFinite() && s.mag_uT.allFinite();
}

void append_reason(std::string &reasons, const std::string &reason) {
  if (!reasons.empty()) reasons += "; ";
  reasons += reason;
}

double clipped_ratio(double value, double target) {
  return target > 0.0 ? std::clamp(value / target, 0.0, 1.0) : 1.0;
}

}  // namespace

SideSensorCalibration::SideSensorCalibration(const SideCalibrationParams &params)
    : params_(params) {
  const auto in_unit = [](double v) { return v >= 0.0 && v <= 1.0; };
  if (!(params.sample_rate_hz > 0.0) || !std::isfinite(params.sample_rate_hz) ||
      !(params.max_duration_s > 0.0) || !std::isfinite(params.max_duration_s) ||
      params.sample_rate_hz * params.max_duration_s > 1e7 || !(params.rest_rate_dps > 0.0) ||
      !(params.rest_accel_std_m_s2 > 0.0) || !in_unit(params.accel_min_coverage) ||
      !in_unit(params.mag_min_coverage) || !(params.min_hold_s > 0.0) ||
      !in_unit(params.max_rejected_fraction) || !(params.max_dt_s > 0.0) ||
      params.min_accel_samples == 0 || params.min_mag_samples == 0) {
    throw std::invalid_argument(
        "SideCalibrationParams: rate, duration (rate x duration <= 1e7 samples), rest gates, "
        "hold length and time step must be positive; floors and fractions in [0, 1]");
  }
  session_params_.rest = uncalibrated_rest_params(params.sample_rate_hz);
  session_params_.rest.gyro_rate_threshold_rad_s = params.rest_rate_dps * kRadPerDeg;
  session_params_.rest.accel_std_threshold_m_s2 = params.rest_accel_std_m_s2;
  session_params_.accel_fit.min_coverage = params.accel_min_coverage;
  session_params_.accel_fit.min_samples = params.min_accel_samples;
  session_params_.mag_fit.min_coverage = params.mag_min_coverage;
  session_params_.mag_fit.min_samples = params.min_mag_samples;
  session_params_.align_mag = params.align_mag;
  GyroGainRecorderParams recorder;
  recorder.max_samples =
      static_cast<std::size_t>(std::ceil(params.max_duration_s * params.sample_rate_hz));
  recorder.min_hold_samples = std::max<std::size_t>(
      1, static_cast<std::size_t>(std::lround(params.min_hold_s * params.sample_rate_hz)));
  min_holds_ = params.gyro_gain.min_holds;
  units_.reserve(kUnitsPerSide);
  for (std::size_t u = 0; u < kUnitsPerSide; ++u) units_.emplace_back(session_params_, recorder);
}

void SideSensorCalibration::reset() {
  for (Unit &u : units_) {
    u.session.reset();
    u.recorder.reset();
    u.samples = 0;
    u.rejected = 0;
    u.rest_samples = 0;
  }
}

bool SideSensorCalibration::add(std::size_t unit, const UnitSample &s, double dt_s) {
  if (unit >= units_.size()) return false;
  Unit &u = units_[unit];
  // The first sample's step only seeds the log (nothing is integrated over it).
  if (u.samples == 0 && !(dt_s > 0.0 && dt_s <= params_.max_dt_s)) {
    dt_s = 1.0 / params_.sample_rate_hz;
  }
  if (!finite_sample(s) || !std::isfinite(dt_s) || !(dt_s > 0.0) || dt_s > params_.max_dt_s) {
    ++u.rejected;
    // The rotation over this sample is unknown: the gyro gain fit must not integrate across it.
    u.recorder.add(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 1.0,
                   false, false);
    return false;
  }
  ++u.samples;
  u.session.add(s);
  const bool at_rest = u.session.progress().at_rest;
  if (at_rest) ++u.rest_samples;
  u.recorder.add(s.gyro_rad_s, s.accel_m_s2, s.mag_uT, dt_s, at_rest,
                 (s.saturated & kGyroSaturated) == 0);
  return true;
}

void SideSensorCalibration::add_frame(std::span<const UnitSample, kUnitsPerSide> nominal,
                                      double dt_s, std::uint32_t present_mask) {
  for (std::size_t u = 0; u < kUnitsPerSide; ++u) {
    if ((present_mask >> u) & 1u) add(u, nominal[u], dt_s);
  }
}

SideUnitProgress SideSensorCalibration::progress(std::size_t unit) const {
  SideUnitProgress p;
  if (unit >= units_.size()) return p;
  const Unit &u = units_[unit];
  const SessionProgress s = u.session.progress();
  p.samples = u.samples;
  p.rejected_samples = u.rejected;
  p.accel_samples = s.accel_samples;
  p.mag_samples = s.mag_samples;
  p.rest_samples = u.rest_samples;
  p.holds = u.recorder.holds();
  p.accel_coverage = s.accel_coverage;
  p.mag_coverage = s.mag_coverage;
  p.at_rest = s.at_rest;
  p.log_full = u.recorder.full();
  const double accel = std::min(clipped_ratio(s.accel_coverage, params_.accel_min_coverage),
                                clipped_ratio(static_cast<double>(s.accel_samples),
                                              static_cast<double>(params_.min_accel_samples)));
  const double mag = std::min(clipped_ratio(s.mag_coverage, params_.mag_min_coverage),
                              clipped_ratio(static_cast<double>(s.mag_samples),
                                            static_cast<double>(params_.min_mag_samples)));
  double sum = accel + mag;
  double parts = 2.0;
  bool done = accel >= 1.0 && mag >= 1.0;
  if (params_.fit_gyro_gain) {
    const double holds =
        clipped_ratio(static_cast<double>(p.holds), static_cast<double>(min_holds_));
    sum += holds;
    parts += 1.0;
    done = done && holds >= 1.0;
  }
  p.done = done;
  p.fraction = sum / parts;
  return p;
}

double SideSensorCalibration::fraction_done() const {
  double sum = 0.0;
  for (std::size_t u = 0; u < units_.size(); ++u) sum += progress(u).fraction;
  return sum / static_cast<double>(units_.size());
}

std::size_t SideSensorCalibration::units_done() const {
  std::size_t n = 0;
  for (std::size_t u = 0; u < units_.size(); ++u) n += progress(u).done ? 1 : 0;
  return n;
}

SideCalibrationResult SideSensorCalibration::finish(const SensorRanges &ranges) const {
  std::array<SensorRanges, kUnitsPerSide> all;
  all.fill(ranges);
  return finish(all);
}

SideCalibrationResult SideSensorCalibration::finish(
    const std::array<SensorRanges, kUnitsPerSide> &ranges) const {
  SideCalibrationResult out;
  for (std::size_t i = 0; i < kUnitsPerSide; ++i) {
    const Unit &u = units_[i];
    SideUnitResult &r = out.units[i];
    UnitCalibrationQuality &q = r.quality;
    r.calibration = nominal_calibration(ranges[i]);
    q.seen = u.samples > 0;
    q.rejected_samples = u.rejected;
    if (!q.seen) {
      q.reason = u.rejected > 0
                     ? fmt::format("sent only unusable samples ({}, non-finite or bad time step)",
                                   u.rejected)
                     : std::string("never sent data");
      r.session = u.session.finish(r.calibration);  // refuses: records why in the fit results
      r.calibration = nominal_calibration(ranges[i]);
      continue;
    }
    // finish() writes the parts that succeeded: accel, mag (aligned to the accel), static bias.
    r.session = u.session.finish(r.calibration);
    const CalibrationSessionResult &s = r.session;
    q.accel_residual_rms = s.accel.residual_rms;
    q.mag_residual_rms = s.mag.residual_rms;
    q.accel_coverage = s.accel.coverage;
    q.mag_coverage = s.mag.coverage;
    q.accel_samples = s.accel.samples;
    q.mag_samples = s.mag.samples;
    q.mag_field_norm_uT = s.mag.ok() ? s.mag.field_norm : 0.0;
    q.mag_aligned = s.alignment.ok();
    q.dip_angle_rad = s.alignment.ok() ? s.alignment.dip_angle_rad : 0.0;
    std::string reasons;
    const double total = static_cast<double>(u.samples + u.rejected);
    if (static_cast<double>(u.rejected) > params_.max_rejected_fraction * total) {
      append_reason(reasons, fmt::format("{} of {} samples unusable (non-finite or bad time "
                                         "step), more than {:.1f} %",
                                         u.rejected, u.samples + u.rejected,
                                         100.0 * params_.max_rejected_fraction));
    }
    if (!s.accel.ok()) append_reason(reasons, "accel: " + s.accel.message);
    if (!s.mag.ok()) append_reason(reasons, "mag: " + s.mag.message);
    if (params_.fit_gyro_gain) {
      if (s.accel.ok() && s.mag.ok()) {
        r.gyro_gain = fit_gyro_gain(u.recorder.input(), r.calibration.accel, r.calibration.mag,
                                    params_.gyro_gain);
      } else {
        r.gyro_gain.message = "gyro gain fit: needs the accel and mag fits";
        r.gyro_gain.holds = u.recorder.holds();
      }
      if (r.gyro_gain.ok) {
        r.calibration.gyro = r.gyro_gain.gyro;
      } else {
        // Keep the static bias of the session (if any) with an identity gain.
        r.calibration.gyro.correction = Eigen::Matrix3d::Identity();
        if (s.accel.ok() && s.mag.ok()) append_reason(reasons, r.gyro_gain.message);
      }
    } else if (!s.gyro_ok) {
      append_reason(reasons, "gyro: " + s.gyro_message);
    }
    q.gyro_gain_ok = r.gyro_gain.ok;
    q.gyro_gain_residual_rms_rad = r.gyro_gain.residual_rms_rad;
    q.gyro_holds = r.gyro_gain.holds;
    q.gyro_bias_rad_s = r.calibration.gyro.bias;
    q.accepted = reasons.empty();
    q.reason = std::move(reasons);
  }
  for (std::size_t i = 0; i < kUnitsPerSide; ++i) {
    const UnitCalibrationQuality &q = out.units[i].quality;
    if (q.accepted) {
      ++out.accepted_units;
    } else {
      append_reason(out.message, fmt::format("unit {}: {}", i, q.reason));
    }
  }
  out.ok = out.accepted_units == kUnitsPerSide;
  if (!out.ok) {
    out.message = fmt::format("{} of {} units refused: {}", kUnitsPerSide - out.accepted_units,
                              kUnitsPerSide, out.message);
  }
  return out;
}

GyroBiasCalibration::GyroBiasCalibration(const GyroBiasCalibrationParams &params)
    : params_(params) {
  if (!(params.sample_rate_hz > 0.0) || !std::isfinite(params.sample_rate_hz) ||
      !(params.rest_rate_dps > 0.0) || !(params.rest_gyro_std_dps > 0.0) ||
      !(params.rest_accel_std_m_s2 > 0.0) || !(params.required_rest_s > 0.0) ||
      !std::isfinite(params.required_rest_s) || !(params.max_bias_dps > 0.0)) {
    throw std::invalid_argument(
        "GyroBiasCalibrationParams: rate, gates, rest time and bias limit must be positive");
  }
  RestDetectorParams rest = uncalibrated_rest_params(params.sample_rate_hz);
  rest.gyro_rate_threshold_rad_s = params.rest_rate_dps * kRadPerDeg;
  rest.gyro_std_threshold_rad_s = params.rest_gyro_std_dps * kRadPerDeg;
  rest.accel_std_threshold_m_s2 = params.rest_accel_std_m_s2;
  required_samples_ = std::max<std::size_t>(
      1, static_cast<std::size_t>(std::lround(params.required_rest_s * params.sample_rate_hz)));
  units_.reserve(kUnitsPerSide);
  for (std::size_t u = 0; u < kUnitsPerSide; ++u) units_.emplace_back(rest);
}

void GyroBiasCalibration::reset() {
  for (Unit &u : units_) {
    u.detector.reset();
    u.sum.setZero();
    u.sum_sq.setZero();
    u.rest_samples = 0;
    u.samples = 0;
  }
}

bool GyroBiasCalibration::add(std::size_t unit, const UnitSample &s) {
  if (unit >= units_.size()) return false;
  Unit &u = units_[unit];
  if (!finite_sample(s)) {
    u.detector.reset();  // a corrupt sample is never rest, and restarts the window
    return false;
  }
  ++u.samples;
  if ((s.saturated & (kAccelSaturated | kGyroSaturated)) != 0) {
    u.detector.reset();
    return true;
  }
  if (!u.detector.update(s.gyro_rad_s, s.accel_m_s2)) return true;
  // eq. (9): the mean rate at rest is the bias. Take the oldest sample of the window: quiet
  // windows lie on both sides of it, so the first samples of a new motion never enter.
  const auto &st = u.detector.state();
  const Eigen::Vector3d &g = st.gyro_window[st.next];
  u.sum += g;
  u.sum_sq += g.cwiseAbs2();
  ++u.rest_samples;
  return true;
}

void GyroBiasCalibration::add_frame(std::span<const UnitSample, kUnitsPerSide> nominal,
                                    std::uint32_t present_mask) {
  for (std::size_t u = 0; u < kUnitsPerSide; ++u) {
    if ((present_mask >> u) & 1u) add(u, nominal[u]);
  }
}

GyroBiasUnitProgress GyroBiasCalibration::progress(std::size_t unit) const {
  GyroBiasUnitProgress p;
  if (unit >= units_.size()) return p;
  const Unit &u = units_[unit];
  p.samples = u.samples;
  p.rest_samples = u.rest_samples;
  p.at_rest = u.detector.at_rest();
  p.rest = u.detector.statistics();
  p.done = u.rest_samples >= required_samples_;
  p.fraction =
      clipped_ratio(static_cast<double>(u.rest_samples), static_cast<double>(required_samples_));
  return p;
}

double GyroBiasCalibration::fraction_done() const {
  double sum = 0.0;
  for (std::size_t u = 0; u < units_.size(); ++u) sum += progress(u).fraction;
  return sum / static_cast<double>(units_.size());
}

bool GyroBiasCalibration::all_done() const {
  for (const Unit &u : units_) {
    if (u.rest_samples < required_samples_) return false;
  }
  return true;
}

GyroBiasCalibrationResult GyroBiasCalibration::finish() const {
  GyroBiasCalibrationResult out;
  for (std::size_t i = 0; i < kUnitsPerSide; ++i) {
    const Unit &u = units_[i];
    GyroBiasUnitResult &r = out.units[i];
    r.seen = u.samples > 0;
    r.rest_samples = u.rest_samples;
    if (!r.seen) {
      r.reason = "never sent data";
      continue;
    }
    if (u.rest_samples < required_samples_) {
      r.reason = fmt::format("{} rest samples, {} needed: keep the glove still", u.rest_samples,
                             required_samples_);
      continue;
    }
    const double n = static_cast<double>(u.rest_samples);
    const Eigen::Vector3d mean = u.sum / n;
    const Eigen::Vector3d var = (u.sum_sq / n - mean.cwiseAbs2()).cwiseMax(0.0);
    r.standard_error_rad_s = std::sqrt(var.sum() / n);
    if (mean.cwiseAbs().maxCoeff() > params_.max_bias_dps * kRadPerDeg) {
      r.reason = fmt::format("mean rate {:.2f} deg/s beyond {:.1f} deg/s: the unit was turning",
                             mean.cwiseAbs().maxCoeff() / kRadPerDeg, params_.max_bias_dps);
      continue;
    }
    r.bias_rad_s = mean;
    r.ok = true;
  }
  for (std::size_t i = 0; i < kUnitsPerSide; ++i) {
    const GyroBiasUnitResult &r = out.units[i];
    if (r.ok) {
      ++out.ok_units;
    } else {
      append_reason(out.message, fmt::format("unit {}: {}", i, r.reason));
    }
  }
  out.ok = out.ok_units == kUnitsPerSide;
  if (!out.ok) {
    out.message = fmt::format("{} of {} units without a gyro bias: {}",
                              kUnitsPerSide - out.ok_units, kUnitsPerSide, out.message);
  }
  return out;
}

void GyroBiasCalibration::apply(const GyroBiasCalibrationResult &result,
                                std::array<UnitCalibration, kUnitsPerSide> &calibrations) {
  for (std::size_t i = 0; i < kUnitsPerSide; ++i) {
    if (result.units[i].ok) calibrations[i].gyro.bias = result.units[i].bias_rad_s;
  }
}

}  // namespace gk::calibration
