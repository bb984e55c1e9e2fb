// SPDX-License-Identifier: Apache-2.0
#include "calibration/gyro_gain.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <cmath>
#include <stdexcept>

namespace gk::calibration {

Eigen::Matrix3d triad_world_from_imu(const Eigen::Vector3d &accel_m_s2,
                                     const Eigen::Vector3d &mag_uT) {
  // At rest the accelerometer reads +g up (specific force); the field's horizontal part points
  // north, so east = field x up and north = up x east (orthonormal by construction).
  const Eigen::Vector3d up = accel_m_s2.normalized();
  const Eigen::Vector3d east = mag_uT.cross(up).normalized();
  const Eigen::Vector3d north = up.cross(east);
  Eigen::Matrix3d r;
  r.row(0) = east.transpose();
  r.row(1) = north.transpose();
  r.row(2) = up.transpose();
  return r;
}

namespace {

GyroGainFitResult refuse(GyroGainFitResult r, std::string message) {
  r.ok = false;
  r.message = std::move(message);
  r.gyro = SensorCorrection{};
  return r;
}

}  // namespace

GyroGainFitResult fit_gyro_gain(const GyroGainInput &in, const SensorCorrection &accel,
                                const SensorCorrection &mag, const GyroGainFitParams &params) {
  GyroGainFitResult r;
  r.holds = in.holds.size();
  if (params.min_holds < 2 || params.max_iterations < 1 || !(params.max_gain_deviation > 0.0) ||
      !(params.max_residual_rms_rad > 0.0) || !(params.max_bias_rad_s > 0.0)) {
    return refuse(r, "gyro gain fit: parameters out of range");
  }
  if (!accel.valid() || !mag.valid()) {
    return refuse(r, "gyro gain fit: needs valid accel and mag corrections");
  }
  if (in.gyro_rad_s.size() != in.dt_s.size()) {
    return refuse(r, fmt::format("gyro gain fit: {} gyro samples but {} time steps",
                                 in.gyro_rad_s.size(), in.dt_s.size()));
  }
  if (in.rest_samples == 0) return refuse(r, "gyro gain fit: no rest samples for the bias");
  if (in.holds.size() < params.min_holds) {
    return refuse(r, fmt::format("gyro gain fit: {} still holds, at least {} needed: hold the "
                                 "unit still in more orientations",
                                 in.holds.size(), params.min_holds));
  }
  for (std::size_t k = 0; k < in.holds.size(); ++k) {
    const GyroHold &h = in.holds[k];
    const std::size_t prev_end = k == 0 ? 0 : in.holds[k - 1].end;
    if (h.begin >= h.end || h.end > in.gyro_rad_s.size() || h.begin < prev_end) {
      return refuse(r, fmt::format("gyro gain fit: hold {} [{}, {}) outside the log of {} "
                                   "samples or out of order",
                                   k, h.begin, h.end, in.gyro_rad_s.size()));
    }
  }
  for (std::size_t i = 0; i < in.gyro_rad_s.size(); ++i) {
    if (!in.gyro_rad_s[i].allFinite() || !std::isfinite(in.dt_s[i]) || !(in.dt_s[i] > 0.0f)) {
      return refuse(r, fmt::format("gyro gain fit: sample {} is not finite or its time step is "
                                   "not positive",
                                   i));
    }
  }
  r.gyro.bias = in.rest_gyro_sum_rad_s / static_cast<double>(in.rest_samples);
  if (!r.gyro.bias.allFinite() || r.gyro.bias.cwiseAbs().maxCoeff() > params.max_bias_rad_s) {
    return refuse(r, fmt::format("gyro gain fit: static bias ({:.3f}, {:.3f}, {:.3f}) deg/s is "
                                 "not finite or beyond {:.1f} deg/s",
                                 r.gyro.bias.x() / kRadPerDeg, r.gyro.bias.y() / kRadPerDeg,
                                 r.gyro.bias.z() / kRadPerDeg, params.max_bias_rad_s / kRadPerDeg));
  }
  const Eigen::Vector3d bias = r.gyro.bias;

  // Orientation at each hold from its calibrated mean gravity and field. The correction is
  // affine, so the sum of calibrated samples is C (sum - n b).
  std::vector<Eigen::Matrix3d> r_world_from_imu(in.holds.size());
  for (std::size_t k = 0; k < in.holds.size(); ++k) {
    const GyroHold &h = in.holds[k];
    const double n = static_cast<double>(h.samples());
    const Eigen::Vector3d a = accel.correction * (h.accel_sum - n * accel.bias);
    const Eigen::Vector3d m = mag.correction * (h.mag_sum - n * mag.bias);
    r_world_from_imu[k] = triad_world_from_imu(a, m);
    if (!r_world_from_imu[k].allFinite()) {
      return refuse(r, fmt::format("gyro gain fit: hold {} has no usable gravity and field "
                                   "directions (non-finite or parallel)",
                                   k));
    }
  }
  std::vector<std::size_t> pair_first;  // k: the pair (k, k + 1)
  for (std::size_t k = 0; k + 1 < in.holds.size(); ++k) {
    if (!in.holds[k + 1].follows_gap) pair_first.push_back(k);
  }
  r.pairs = pair_first.size();
  if (pair_first.size() + 1 < params.min_holds) {
    return refuse(r, fmt::format("gyro gain fit: {} pairs of consecutive holds without lost "
                                 "samples between them, at least {} needed",
                                 pair_first.size(), params.min_holds - 1));
  }

  // Rotation residual of each pair, integrating from the middle of one hold to the middle of the
  // next (the rest samples around them integrate to ~0 once the bias is removed).
  const auto residuals = [&](const Eigen::Matrix3d &c, Eigen::VectorXd &res) {
    res.resize(static_cast<Eigen::Index>(3 * pair_first.size()));
    for (std::size_t p = 0; p < pair_first.size(); ++p) {
      const std::size_t k = pair_first[p];
      Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
      const std::size_t from = (in.holds[k].begin + in.holds[k].end) / 2;
      const std::size_t to = (in.holds[k + 1].begin + in.holds[k + 1].end) / 2;
      for (std::size_t i = from; i < to; ++i) {
        const Eigen::Vector3d w =
            c * (in.gyro_rad_s[i].cast<double>() - bias) * static_cast<double>(in.dt_s[i + 1]);
        const double angle = w.norm();
        if (angle > 0.0) q = q * Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle));
      }
      const Eigen::Quaterniond q_meas(r_world_from_imu[k].transpose() * r_world_from_imu[k + 1]);
      const Eigen::AngleAxisd e(q_meas.conjugate() * q.normalized());
      res.segment<3>(static_cast<Eigen::Index>(3 * p)) = e.angle() * e.axis();
    }
  };
  const double pairs_d = static_cast<double>(pair_first.size());
  Eigen::Matrix3d c = Eigen::Matrix3d::Identity();
  Eigen::VectorXd r0, r1;
  residuals(c, r0);
  r.initial_residual_rms_rad = std::sqrt(r0.squaredNorm() / pairs_d);
  Eigen::MatrixXd jac;
  constexpr double kStep = 1e-6;  // forward difference on C's coefficients
  for (int iteration = 0; iteration < params.max_iterations; ++iteration) {
    if (iteration > 0) residuals(c, r0);
    jac.resize(r0.size(), 9);
    for (int p = 0; p < 9; ++p) {
      Eigen::Matrix3d cp = c;
      cp(p / 3, p % 3) += kStep;
      residuals(cp, r1);
      jac.col(p) = (r1 - r0) / kStep;
    }
    const Eigen::VectorXd step = jac.colPivHouseholderQr().solve(-r0);
    for (int p = 0; p < 9; ++p) c(p / 3, p % 3) += step(p);
    r.iterations = iteration + 1;
    if (!step.allFinite() || step.norm() < 1e-7) break;
  }
  residuals(c, r0);
  r.residual_rms_rad = std::sqrt(r0.squaredNorm() / pairs_d);
  const double deviation = (c - Eigen::Matrix3d::Identity()).norm();
  if (!c.allFinite() || !std::isfinite(r.residual_rms_rad) ||
      deviation > params.max_gain_deviation) {
    return refuse(r, fmt::format("gyro gain fit: implausible gain (|C - I| = {:.3f}, limit "
                                 "{:.2f}): the unit moved during holds or accel/mag are wrong",
                                 deviation, params.max_gain_deviation));
  }
  if (r.residual_rms_rad > params.max_residual_rms_rad) {
    return refuse(
        r, fmt::format("gyro gain fit: rotation residual {:.2f} deg per hold pair, "
                       "limit {:.2f} deg",
                       r.residual_rms_rad / kRadPerDeg, params.max_residual_rms_rad / kRadPerDeg));
  }
  r.ok = true;
  r.gyro.correction = c;
  r.gyro.bias = bias;
  return r;
}

GyroGainRecorder::GyroGainRecorder(const GyroGainRecorderParams &params) : params_(params) {
  if (params.max_samples == 0 || params.max_holds == 0 || params.min_hold_samples == 0) {
    throw std::invalid_argument("GyroGainRecorderParams: capacities and hold length must be > 0");
  }
  gyro_.reserve(params.max_samples);
  dt_.reserve(params.max_samples);
  holds_.reserve(params.max_holds);
}

void GyroGainRecorder::reset() {
  gyro_.clear();
  dt_.clear();
  holds_.clear();
  run_ = {};
  in_run_ = false;
  run_recorded_ = false;
  gap_ = false;
  rest_gyro_sum_.setZero();
  rest_samples_ = 0;
}

void GyroGainRecorder::add(const Eigen::Vector3d &gyro_rad_s, const Eigen::Vector3d &accel_m_s2,
                           const Eigen::Vector3d &mag_uT, double dt_s, bool at_rest, bool usable) {
  usable = usable && gyro_rad_s.allFinite() && std::isfinite(dt_s) && dt_s > 0.0;
  if (!usable || full()) {
    // The rotation over this sample is lost: no pair may integrate across it.
    in_run_ = false;
    run_recorded_ = false;
    gap_ = true;
    return;
  }
  const std::size_t index = gyro_.size();
  gyro_.push_back(gyro_rad_s.cast<float>());  // within the reserved capacity: no allocation
  dt_.push_back(static_cast<float>(dt_s));
  const bool rest = at_rest && accel_m_s2.allFinite() && mag_uT.allFinite();
  if (!rest) {
    in_run_ = false;
    run_recorded_ = false;
    return;
  }
  rest_gyro_sum_ += gyro_rad_s;
  ++rest_samples_;
  if (!in_run_) {
    run_ = {};
    run_.begin = index;
    run_.follows_gap = gap_;
    in_run_ = true;
  }
  run_.end = index + 1;
  run_.accel_sum += accel_m_s2;
  run_.mag_sum += mag_uT;
  if (run_recorded_) {
    holds_.back() = run_;
  } else if (run_.samples() >= params_.min_hold_samples && holds_.size() < params_.max_holds) {
    holds_.push_back(run_);
    run_recorded_ = true;
    gap_ = false;
  }
}

GyroGainInput GyroGainRecorder::input() const {
  GyroGainInput in;
  in.gyro_rad_s = gyro_;
  in.dt_s = dt_;
  in.holds = holds_;
  in.rest_gyro_sum_rad_s = rest_gyro_sum_;
  in.rest_samples = rest_samples_;
  return in;
}

}  // namespace gk::calibration
