// SPDX-License-Identifier: Apache-2.0
// The orientation filters of one glove's units (unit_filters.hpp); moved from the link as they
// were.
#include "device/unit_filters.hpp"

#include <algorithm>

#include "fusion/status.hpp"

namespace gk::device {
namespace {

// Frames further apart than this widen the orientation filters' attitude covariance by the
// rotation the gap may hide (step): 5 sample periods at the slowest rate, 50 Hz. The
// rate: a brisk hand turn; the cap: beyond it the orientation is simply unknown.
constexpr float kMaxBridgedGapS = 0.1f;
constexpr float kGapRate_rad_s = 3.0f;
constexpr float kGapMaxSigmaRad = 1.0f;
constexpr float kGapRestartS = 0.25f;

}  // namespace

UnitFilters::UnitFilters(const EngineConfig &config)
    : gyro_bias_params_(config.gyro_bias), filters_(GK_UNITS_PER_SIDE, config.qekf) {}

float UnitFilters::step(std::int64_t device_time_us) {
  // The device clock gives each filter its step; a repeated or backward timestamp is skipped by
  // the filter (bad dt) and counted as a gap by the decoder.
  const float dt_s = last_device_time_us_ < 0
                         ? 0.0f
                         : static_cast<float>(device_time_us - last_device_time_us_) * 1e-6f;
  last_device_time_us_ = device_time_us;
  if (dt_s > kMaxBridgedGapS) {
    // Frames were lost (a noisy link, a pause): the filters bridge the gap with one gyro step
    // (eq. 13 over dt), which says little about the rotation that happened in it. Their
    // covariance must say so, or they trust the extrapolated orientation, refuse the
    // magnetometer as "disturbed" (its dip test runs on the wrong tilt, its heading gate on the
    // small P) and take many seconds to find the orientation again. The attitude variance grows
    // by the rotation a hand may make in the gap; what was learnt about the sensor (gyro bias,
    // hard-iron offset, field reference) stays, which a restart would throw away.
    const float sigma_rad = std::min(kGapMaxSigmaRad, dt_s * kGapRate_rad_s);
    for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      if (!filters_.initialized(u)) continue;
      if (dt_s > kGapRestartS) {
        filters_.reset(u);
      } else {
        filters_.bridge_gap(u, sigma_rad);
      }
    }
  }
  return dt_s;
}

void UnitFilters::restart() {
  last_device_time_us_ = -1;
  reset_filters();
}

void UnitFilters::reset_filters() {
  filters_.reset();
  staged_.fill(nullptr);
}

void UnitFilters::restart_gyro_bias(std::uint32_t rate_hz,
                                    const std::array<bool, GK_UNITS_PER_SIDE> &known) {
  if (rate_hz == 0) rate_hz = 100;  // a hello without a rate: the estimators still run
  if (rate_hz != gyro_bias_rate_hz_) {
    calibration::GyroBiasParams params = gyro_bias_params_;
    params.rest.sample_rate_hz = static_cast<double>(rate_hz);
    for (auto &estimator : gyro_bias_) estimator = calibration::GyroBiasEstimator(params);
    gyro_bias_rate_hz_ = rate_hz;
  }
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    gyro_bias_[u].restart(Eigen::Vector3d::Zero(), known[u]);
    adoptions_[u] = 0;
  }
}

void UnitFilters::stage(std::size_t unit, const calibration::UnitSample &si, FrameUnit &out) {
  // The online gyro bias (calibration/gyro_bias.hpp, paper eq. 9 at every hold) is removed here,
  // before the filter, rather than handed to the filter's own bias state: that state is clipped
  // at 2 deg/s (QekfParams::gyro_bias_clip_rad_s, a bigger one there means a fault) and its rest
  // test compares the rate to it, so an uncalibrated MPU9250's offset of up to 5 deg/s per axis
  // would never be learnt there. The filter keeps estimating the small residual (drift between
  // holds), and every consumer of FrameUnit::gyro_rad_s (the pose calibration's stillness,
  // recordings of frames, applications) gets the corrected rate (docs/fusion.md, "Gyro bias").
  calibration::GyroBiasEstimator &bias = gyro_bias_[unit];
  bool at_rest = false;
  if ((out.flags &
       (GK_UNIT_FLAG_MISSING | GK_UNIT_FLAG_GYRO_SATURATED | GK_UNIT_FLAG_ACCEL_SATURATED)) == 0) {
    const bool was_known = bias.state().known;
    at_rest = bias.update(si.gyro_rad_s, si.accel_m_s2);
    if (bias.state().adoptions != adoptions_[unit]) {
      adoptions_[unit] = bias.state().adoptions;
      if (!was_known) {
        // The first estimate, taken at rest: the filter integrated the unknown bias (up to
        // 8.7 deg/s) since it started and is off by degrees. It restarts from the next sample,
        // at rest, where the accelerometer measures gravity alone: right at once, where the
        // accelerometer's correction would take seconds (and break the pose calibration's hold).
        filters_.reset(unit);
      } else {
        // A confirmed new bias (GyroBiasParams::jump_confirm_s): the filter's residual estimate
        // was learnt against the old one; it starts over from zero with its initial uncertainty.
        filters_.restart_gyro_bias(unit);
      }
    }
  }
  out.gyro_rad_s = bias.corrected(si.gyro_rad_s);
  if (at_rest) out.flags |= GK_UNIT_FLAG_AT_REST;
  fusion::QekfBatchSample &sample = samples_[unit];
  sample.gyro_rad_s = out.gyro_rad_s.cast<float>();
  sample.accel_m_s2 = si.accel_m_s2.cast<float>();
  sample.mag_uT = si.mag_uT.cast<float>();
  // A magnetometer value repeated from an earlier frame (AK8963 at 100 Hz) is not new
  // information: a 6D step then.
  sample.has_mag =
      (out.flags & (GK_UNIT_FLAG_STALE | GK_UNIT_FLAG_MAG_SATURATED | GK_UNIT_FLAG_MISSING)) == 0;
  staged_[unit] = &out;
}

void UnitFilters::fuse(float dt_s) {
  if (dt_s <= 0.0f) {
    // First frame: nothing to integrate yet; the filters initialise from the next sample on.
    for (FrameUnit *&out : staged_) {
      if (out != nullptr) out->q_world_from_imu.setIdentity();
      out = nullptr;
    }
    return;
  }
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) samples_[u].skip = staged_[u] == nullptr;
  filters_.update(samples_.data(), dt_s, outputs_.data());
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    FrameUnit *out = staged_[u];
    if (out == nullptr) continue;
    staged_[u] = nullptr;
    const fusion::QekfOutput<float> &result = outputs_[u];
    // The float filter's orientation, exact in double: the solver reads it as the filter made it.
    out->q_world_from_imu = result.q_enu_from_imu.cast<double>();
    if (result.valid) out->flags |= GK_UNIT_FLAG_ORIENTATION_VALID;
    if (result.status & fusion::kStatusMagDisturbed) out->flags |= GK_UNIT_FLAG_MAG_DISTURBED;
    if (result.status & fusion::kStatusAtRest) out->flags |= GK_UNIT_FLAG_AT_REST;
  }
}

}  // namespace gk::device
