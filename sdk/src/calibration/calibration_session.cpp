// SPDX-License-Identifier: Apache-2.0
#include "calibration/calibration_session.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace gk::calibration {

RestDetectorParams uncalibrated_rest_params(double sample_rate_hz) {
  RestDetectorParams p;
  p.sample_rate_hz = sample_rate_hz;
  p.gyro_rate_threshold_rad_s = 5.0 * kRadPerDeg;
  return p;
}

namespace detail {

CoverageBuffer::CoverageBuffer(std::size_t capacity, int bins, double quota_factor,
                               bool track_centre)
    : capacity_(capacity), track_centre_(track_centre), bins_(bins) {
  if (capacity == 0 || !(quota_factor > 0.0)) {
    throw std::invalid_argument("CoverageBuffer: capacity and quota factor must be positive");
  }
  quota_ = std::max<std::size_t>(
      1, static_cast<std::size_t>(
             std::ceil(quota_factor * static_cast<double>(capacity) / static_cast<double>(bins))));
  samples_.reserve(capacity);
  cell_of_.reserve(capacity);
  counts_.assign(static_cast<std::size_t>(bins), 0);
}

void CoverageBuffer::clear() {
  samples_.clear();
  cell_of_.clear();
  cursor_ = 0;
  std::fill(counts_.begin(), counts_.end(), 0);
  occupied_ = 0;
  min_.setZero();
  max_.setZero();
  centre_.setZero();
}

double CoverageBuffer::coverage() const {
  return static_cast<double>(occupied_) / static_cast<double>(bins_.bin_count());
}

void CoverageBuffer::rebin() {
  std::fill(counts_.begin(), counts_.end(), 0);
  occupied_ = 0;
  for (std::size_t i = 0; i < samples_.size(); ++i) {
    const int b = std::max(0, bins_.bin_of(samples_[i] - centre_));
    cell_of_[i] = b;
    if (counts_[static_cast<std::size_t>(b)]++ == 0) ++occupied_;
  }
}

bool CoverageBuffer::offer(const Eigen::Vector3d &v) {
  if (!v.allFinite()) return false;
  const int b = bins_.bin_of(v - centre_);
  if (b < 0) return false;
  auto &count = counts_[static_cast<std::size_t>(b)];
  if (samples_.size() < capacity_) {
    if (static_cast<std::size_t>(count) >= quota_) return false;
    samples_.push_back(v);  // within the reserved capacity: no allocation
    cell_of_.push_back(b);
  } else {
    const auto crowded_it = std::max_element(counts_.begin(), counts_.end());
    const int crowded = static_cast<int>(crowded_it - counts_.begin());
    if (2 * count + 2 > *crowded_it) return false;
    std::size_t i = cursor_;
    while (cell_of_[i] != crowded) i = (i + 1) % samples_.size();
    cursor_ = (i + 1) % samples_.size();
    samples_[i] = v;
    cell_of_[i] = b;
    if (--*crowded_it == 0) --occupied_;
  }
  if (count++ == 0) ++occupied_;
  if (!track_centre_) return true;
  if (samples_.size() == 1) {
    min_ = max_ = v;
  } else {
    min_ = min_.cwiseMin(v);
    max_ = max_.cwiseMax(v);
  }
  const Eigen::Vector3d mid = 0.5 * (min_ + max_);
  const double radius = (max_ - min_).sum() / 6.0;  // mean half-range
  if (samples_.size() >= 8 && (mid - centre_).norm() > 0.05 * std::max(radius, 1e-9)) {
    centre_ = mid;
    rebin();
  }
  return true;
}

}  // namespace detail

CalibrationSession::CalibrationSession(const CalibrationSessionParams &params)
    : params_(params),
      detector_(params.rest),
      accel_(params.accel_capacity, params.coverage_bins, params.cell_quota_factor, false),
      mag_(params.mag_capacity, params.coverage_bins, params.cell_quota_factor, true) {
  mag_window_.assign(detector_.coefficients().window_samples, Eigen::Vector3d::Zero());
  pair_accel_.reserve(params.accel_capacity);
  pair_mag_.reserve(params.accel_capacity);
}

void CalibrationSession::reset() {
  detector_.reset();
  accel_.clear();
  mag_.clear();
  gyro_rest_sum_.setZero();
  gyro_rest_count_ = 0;
  pair_accel_.clear();
  pair_mag_.clear();
}

void CalibrationSession::add(const UnitSample &s) {
  const bool mag_usable = s.mag_uT.allFinite() && (s.saturated & kMagSaturated) == 0;
  if (mag_usable && (mag_.empty() || (s.mag_uT - mag_.last()).norm() >= params_.mag_min_step_uT)) {
    mag_.offer(s.mag_uT);
  }
  if ((s.saturated & (kAccelSaturated | kGyroSaturated)) != 0) {
    detector_.reset();  // a saturated sample is motion, and its values are wrong
    return;
  }
  // The detector writes this sample at its ring position `next`; keep the mag in the same slot.
  mag_window_[detector_.state().next] =
      mag_usable ? s.mag_uT : Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  if (!detector_.update(s.gyro_rad_s, s.accel_m_s2)) return;
  // Take the oldest sample of the detector's window: quiet windows lie on both sides of it, so the
  // first samples of a new motion never enter the accelerometer fit.
  const auto &st = detector_.state();
  const Eigen::Vector3d &accel_old = st.accel_window[st.next];
  const Eigen::Vector3d &gyro_old = st.gyro_window[st.next];
  const Eigen::Vector3d &mag_old = mag_window_[st.next];
  if (accel_.offer(accel_old) && mag_old.allFinite() &&
      pair_accel_.size() < pair_accel_.capacity()) {
    pair_accel_.push_back(accel_old);
    pair_mag_.push_back(mag_old);
  }
  gyro_rest_sum_ += gyro_old;
  ++gyro_rest_count_;
}

SessionProgress CalibrationSession::progress() const {
  SessionProgress p;
  p.accel_samples = accel_.samples().size();
  p.mag_samples = mag_.samples().size();
  p.gyro_rest_samples = gyro_rest_count_;
  p.accel_coverage = accel_.coverage();
  p.mag_coverage = mag_.coverage();
  p.at_rest = detector_.at_rest();
  return p;
}

CalibrationSessionResult CalibrationSession::finish(UnitCalibration &calibration) const {
  CalibrationSessionResult r;
  r.accel = fit_ellipsoid(accel_.samples(), params_.accel_fit);
  r.mag = fit_ellipsoid(mag_.samples(), params_.mag_fit);
  r.gyro_rest_samples = gyro_rest_count_;
  if (gyro_rest_count_ >= params_.min_gyro_rest_samples) {
    r.gyro_ok = true;
    r.gyro_bias_rad_s = gyro_rest_sum_ / static_cast<double>(gyro_rest_count_);
  } else {
    r.gyro_message = fmt::format("{} rest samples, at least {} needed: hold the unit still",
                                 gyro_rest_count_, params_.min_gyro_rest_samples);
  }
  if (r.accel.ok()) calibration.accel = r.accel.correction;
  if (r.mag.ok()) {
    calibration.mag = r.mag.correction;
    calibration.mag_field_norm_uT = r.mag.field_norm;
  }
  if (params_.align_mag && r.accel.ok() && r.mag.ok()) {
    std::vector<Eigen::Vector3d> a(pair_accel_.size()), m(pair_mag_.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      a[i] = r.accel.correction.correction * (pair_accel_[i] - r.accel.correction.bias);
      m[i] = r.mag.correction.correction * (pair_mag_[i] - r.mag.correction.bias);
    }
    r.alignment = align_mag_to_accel(a, m);
    if (r.alignment.ok()) {
      calibration.mag.correction = r.alignment.R_accel_from_mag * calibration.mag.correction;
    }
  } else {
    r.alignment.error = FitError::BadOptions;
    r.alignment.message = params_.align_mag ? "needs both the accel and the mag fit" : "disabled";
  }
  // The session's gyro input is nominal: the bias is b_g of eq. 1 in nominal units; the gyro
  // correction matrix (identity unless set elsewhere) is left as it is.
  if (r.gyro_ok) calibration.gyro.bias = r.gyro_bias_rad_s;
  return r;
}

}  // namespace gk::calibration
