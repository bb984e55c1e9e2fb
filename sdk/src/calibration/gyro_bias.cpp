// SPDX-License-Identifier: Apache-2.0
#include "calibration/gyro_bias.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace gk::calibration {

RestDetectorCoefficients RestDetectorCoefficients::from(const RestDetectorParams &p) {
  if (!(p.sample_rate_hz > 0.0) || !(p.window_s > 0.0) || !(p.min_rest_s >= 0.0) ||
      !std::isfinite(p.sample_rate_hz * p.window_s) || !std::isfinite(p.min_rest_s) ||
      !(p.accel_norm_tolerance_m_s2 >= 0.0) || !(p.tilt_rate_threshold_rad_s >= 0.0) ||
      !(p.gravity_m_s2 > 0.0) || !std::isfinite(p.gravity_m_s2)) {
    throw std::invalid_argument(
        "RestDetectorParams: rate and window must be positive and finite, tolerances not "
        "negative");
  }
  RestDetectorCoefficients c;
  c.window_samples = std::max<std::size_t>(
      2, static_cast<std::size_t>(std::lround(p.window_s * p.sample_rate_hz)));
  c.min_rest_samples = static_cast<std::size_t>(std::lround(p.min_rest_s * p.sample_rate_hz));
  return c;
}

RestDetector::RestDetector(const RestDetectorParams &params)
    : params_(params), coeffs_(RestDetectorCoefficients::from(params)) {
  state_.gyro_window.assign(coeffs_.window_samples, Eigen::Vector3d::Zero());
  state_.accel_window.assign(coeffs_.window_samples, Eigen::Vector3d::Zero());
}

void RestDetector::reset() {
  std::fill(state_.gyro_window.begin(), state_.gyro_window.end(), Eigen::Vector3d::Zero());
  std::fill(state_.accel_window.begin(), state_.accel_window.end(), Eigen::Vector3d::Zero());
  state_.next = 0;
  state_.filled = 0;
  state_.gyro_sum.setZero();
  state_.gyro_sum_sq.setZero();
  state_.accel_sum.setZero();
  state_.accel_sum_sq.setZero();
  state_.accel_old_sum.setZero();
  state_.quiet_samples = 0;
  state_.at_rest = false;
  stats_ = {};
}

void RestDetector::recompute_sums() {
  // Running sums drift by rounding; rebuilding them once per window keeps them exact at O(1)
  // amortised cost.
  state_.gyro_sum.setZero();
  state_.gyro_sum_sq.setZero();
  state_.accel_sum.setZero();
  state_.accel_sum_sq.setZero();
  for (std::size_t i = 0; i < state_.filled; ++i) {
    state_.gyro_sum += state_.gyro_window[i];
    state_.gyro_sum_sq += state_.gyro_window[i].cwiseAbs2();
    state_.accel_sum += state_.accel_window[i];
    state_.accel_sum_sq += state_.accel_window[i].cwiseAbs2();
  }
  state_.accel_old_sum.setZero();
  const std::size_t n = coeffs_.window_samples;
  if (state_.filled == n) {
    for (std::size_t k = 0; k < n / 2; ++k)
      state_.accel_old_sum += state_.accel_window[(state_.next + k) % n];
  }
}

Eigen::Vector3d RestDetector::window_gyro_mean() const {
  if (state_.filled == 0) return Eigen::Vector3d::Zero();
  return state_.gyro_sum / static_cast<double>(state_.filled);
}

Eigen::Vector3d RestDetector::window_accel_mean() const {
  if (state_.filled == 0) return Eigen::Vector3d::Zero();
  return state_.accel_sum / static_cast<double>(state_.filled);
}

bool RestDetector::update(const Eigen::Vector3d &gyro_rad_s, const Eigen::Vector3d &accel_m_s2,
                          const Eigen::Vector3d &gyro_bias_rad_s, double rate_threshold_rad_s) {
  if (!gyro_rad_s.allFinite() || !accel_m_s2.allFinite()) {
    // A corrupt sample is never rest, and must not poison the sums.
    state_.quiet_samples = 0;
    state_.at_rest = false;
    stats_.failure = RestStatistics::Failure::Invalid;
    return false;
  }
  const std::size_t n = coeffs_.window_samples;
  const std::size_t half = n / 2;
  if (state_.filled == n) {
    state_.gyro_sum -= state_.gyro_window[state_.next];
    state_.gyro_sum_sq -= state_.gyro_window[state_.next].cwiseAbs2();
    state_.accel_sum -= state_.accel_window[state_.next];
    state_.accel_sum_sq -= state_.accel_window[state_.next].cwiseAbs2();
    // The oldest sample leaves the older half; the oldest of the newer half joins it.
    state_.accel_old_sum -= state_.accel_window[state_.next];
    state_.accel_old_sum += state_.accel_window[(state_.next + half) % n];
  } else {
    ++state_.filled;
  }
  state_.gyro_window[state_.next] = gyro_rad_s;
  state_.accel_window[state_.next] = accel_m_s2;
  state_.gyro_sum += gyro_rad_s;
  state_.gyro_sum_sq += gyro_rad_s.cwiseAbs2();
  state_.accel_sum += accel_m_s2;
  state_.accel_sum_sq += accel_m_s2.cwiseAbs2();
  state_.next = (state_.next + 1) % n;
  if (state_.next == 0) recompute_sums();

  const double inv = 1.0 / static_cast<double>(state_.filled);
  const Eigen::Vector3d gyro_mean = state_.gyro_sum * inv;
  const Eigen::Vector3d accel_mean = state_.accel_sum * inv;
  const double gyro_var = std::max(0.0, (state_.gyro_sum_sq * inv - gyro_mean.cwiseAbs2()).sum());
  const double accel_var =
      std::max(0.0, (state_.accel_sum_sq * inv - accel_mean.cwiseAbs2()).sum());
  stats_.gyro_mean_rad_s = gyro_mean;
  stats_.gyro_std_rad_s = std::sqrt(gyro_var);
  stats_.accel_std_m_s2 = std::sqrt(accel_var);
  stats_.accel_norm_m_s2 = accel_mean.norm();
  stats_.tilt_rate_rad_s = 0.0;
  if (state_.filled == n) {
    // (5): gravity's direction in the older half against the newer half, whose centres lie
    // n / 2 samples apart. A gyro bias cannot turn it; a slow real turn does.
    const Eigen::Vector3d old_mean = state_.accel_old_sum / static_cast<double>(half);
    const Eigen::Vector3d new_mean =
        (state_.accel_sum - state_.accel_old_sum) / static_cast<double>(n - half);
    const double angle_rad = std::atan2(old_mean.cross(new_mean).norm(), old_mean.dot(new_mean));
    stats_.tilt_rate_rad_s = angle_rad * params_.sample_rate_hz / (0.5 * static_cast<double>(n));
  }

  using Failure = RestStatistics::Failure;
  Failure failure = Failure::None;
  if (state_.filled < n) {
    failure = Failure::Filling;
  } else if (!(stats_.gyro_std_rad_s < params_.gyro_std_threshold_rad_s)) {
    failure = Failure::GyroSpread;
  } else if (!(stats_.accel_std_m_s2 < params_.accel_std_threshold_m_s2)) {
    failure = Failure::AccelSpread;
  } else if (params_.accel_norm_tolerance_m_s2 > 0.0 &&
             !(std::abs(stats_.accel_norm_m_s2 - params_.gravity_m_s2) <
               params_.accel_norm_tolerance_m_s2)) {
    failure = Failure::AccelNorm;
  } else if (params_.tilt_rate_threshold_rad_s > 0.0 &&
             !(stats_.tilt_rate_rad_s < params_.tilt_rate_threshold_rad_s)) {
    failure = Failure::Tilt;
  } else if (!((gyro_mean - gyro_bias_rad_s).norm() < rate_threshold_rad_s)) {
    failure = Failure::Rate;
  }
  stats_.failure = failure;
  const bool quiet = failure == Failure::None;
  state_.quiet_samples = quiet ? state_.quiet_samples + 1 : 0;
  state_.at_rest = quiet && state_.quiet_samples > coeffs_.min_rest_samples;
  return state_.at_rest;
}

GyroBiasEstimator::GyroBiasEstimator(const GyroBiasParams &params)
    : params_(params), detector_(params.rest) {
  if (!(params.tau_s > 0.0) || !std::isfinite(params.tau_s) || !(params.max_bias_rad_s > 0.0) ||
      !(params.jump_threshold_rad_s > 0.0) || !(params.jump_confirm_s > 0.0) ||
      !std::isfinite(params.jump_confirm_s) || !params.initial_bias_rad_s.allFinite()) {
    throw std::invalid_argument(
        "GyroBiasParams: tau, thresholds and confirm time must be positive, bias finite");
  }
  max_weight_ = std::max(1.0, params.tau_s * params.rest.sample_rate_hz);
  confirm_samples_ = std::max(1.0, params.jump_confirm_s * params.rest.sample_rate_hz);
  reset();
}

void GyroBiasEstimator::restart(const Eigen::Vector3d &initial_bias_rad_s, bool known) {
  params_.initial_bias_rad_s = initial_bias_rad_s;
  params_.initial_bias_known = known;
  reset();
}

void GyroBiasEstimator::reset() {
  detector_.reset();
  state_ = {};
  state_.bias_rad_s = params_.initial_bias_rad_s;
  state_.known = params_.initial_bias_known;
  // A trusted initial value counts as one window of samples, so the first rest refines it.
  state_.weight =
      params_.initial_bias_known ? static_cast<double>(detector_.coefficients().window_samples) : 0;
}

bool GyroBiasEstimator::update(const Eigen::Vector3d &gyro_rad_s,
                               const Eigen::Vector3d &accel_m_s2) {
  // Rest from what a bias cannot fake (RestDetectorParams (2)-(5)); the mean rate only has to be
  // a plausible bias, about zero whatever the estimate: a wrong estimate (a slow turn taken for
  // the bias) must not keep the detector from the rests that correct it (the jump logic below).
  const bool rest =
      detector_.update(gyro_rad_s, accel_m_s2, Eigen::Vector3d::Zero(), params_.max_bias_rad_s);
  if (!rest) {
    state_.was_at_rest = false;
    state_.candidate_samples = 0.0;  // a candidate must hold over one unbroken rest
    return false;
  }
  const bool onset = !state_.was_at_rest;
  state_.was_at_rest = true;
  if (onset) ++state_.rest_periods;
  // eq. (9): the mean rate over a quiet window is a bias measurement.
  const Eigen::Vector3d window_mean = detector_.window_gyro_mean();
  const double window_n = static_cast<double>(detector_.coefficients().window_samples);
  if (!state_.known) {
    // No estimate to protect: the first rest's window is the estimate.
    state_.bias_rad_s = window_mean;
    state_.weight = std::min(window_n, max_weight_);
    state_.known = true;
    ++state_.adoptions;
    state_.rest_samples += detector_.coefficients().window_samples;
    return true;
  }
  if ((window_mean - state_.bias_rad_s).norm() <= params_.jump_threshold_rad_s) {
    state_.candidate_samples = 0.0;
    if (onset) {
      // The whole window behind the onset is quiet: blend it in.
      state_.weight = std::min(state_.weight + window_n, max_weight_);
      state_.bias_rad_s += (window_mean - state_.bias_rad_s) * (window_n / state_.weight);
      state_.rest_samples += detector_.coefficients().window_samples;
    } else {
      // Growing-memory mean, then fading memory with time constant tau_s.
      state_.weight = std::min(state_.weight + 1.0, max_weight_);
      state_.bias_rad_s += (gyro_rad_s - state_.bias_rad_s) / state_.weight;
      ++state_.rest_samples;
    }
    return true;
  }
  // The window deviates: a changed bias or a slow turn. Collect the samples as a candidate and
  // keep the old estimate until the candidate is confirmed (jump_confirm_s).
  const Eigen::Vector3d accel_mean = detector_.window_accel_mean();
  if (state_.candidate_samples == 0.0) {
    state_.candidate_sum_rad_s = window_mean * window_n;
    state_.candidate_samples = window_n;
    state_.candidate_accel_m_s2 = accel_mean;
  } else {
    state_.candidate_sum_rad_s += gyro_rad_s;
    state_.candidate_samples += 1.0;
  }
  if (state_.candidate_samples >= confirm_samples_) {
    const Eigen::Vector3d candidate = state_.candidate_sum_rad_s / state_.candidate_samples;
    // Rotation over the stretch if the old bias were right, rad (small angle).
    const double stretch_s = state_.candidate_samples / params_.rest.sample_rate_hz;
    const Eigen::Vector3d theta_old = (candidate - state_.bias_rad_s) * stretch_s;
    const Eigen::Vector3d u0 = state_.candidate_accel_m_s2.normalized();
    // How far gravity would have turned in the IMU frame, with a floor: the horizontal part of
    // the deviation must itself be worth a jump, not the noise of a vertical one.
    const double predicted_rad = theta_old.cross(u0).norm();
    const double observed_rad =
        std::atan2(u0.cross(accel_mean).norm(), std::max(u0.dot(accel_mean), 0.0));
    if ((window_mean - candidate).norm() <= params_.jump_threshold_rad_s &&
        predicted_rad > 0.5 * params_.jump_threshold_rad_s * stretch_s &&
        observed_rad < 0.5 * predicted_rad) {
      // Constant, and gravity did not turn with it: the bias has changed; restart from it.
      state_.bias_rad_s = candidate;
      state_.weight = std::min(state_.candidate_samples, max_weight_);
      state_.rest_samples += static_cast<std::uint64_t>(state_.candidate_samples);
      state_.candidate_samples = 0.0;
      ++state_.adoptions;
      return true;
    }
    // A slow turn (or one about the vertical, which gravity cannot tell): start over from the
    // latest window.
    state_.candidate_sum_rad_s = window_mean * window_n;
    state_.candidate_samples = window_n;
    state_.candidate_accel_m_s2 = accel_mean;
  }
  return true;
}

void select_rest_samples(std::span<const Eigen::Vector3d> gyro_rad_s,
                         std::span<const Eigen::Vector3d> accel_m_s2,
                         const RestDetectorParams &params, std::vector<std::size_t> &rest_indices) {
  if (gyro_rad_s.size() != accel_m_s2.size()) {
    throw std::invalid_argument("select_rest_samples: gyro and accel lengths differ");
  }
  rest_indices.clear();
  RestDetector detector(params);
  const std::size_t n = gyro_rad_s.size();
  std::vector<char> flag(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    flag[i] = detector.update(gyro_rad_s[i], accel_m_s2[i]) ? 1 : 0;
  }
  const std::size_t ahead = detector.coefficients().window_samples;
  for (std::size_t i = 0; i + ahead < n; ++i) {
    if (flag[i] && flag[i + ahead]) rest_indices.push_back(i);
  }
}

}  // namespace gk::calibration
