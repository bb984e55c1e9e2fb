// SPDX-License-Identifier: Apache-2.0
// The orientation filters of one glove's units (docs/fusion.md): per unit an online gyro bias
// (docs/calibration.md, "What counts as still") removed from the rate before its QEKF, the step
// each frame's device time gives, and the bridge over a gap of lost frames. Thread-free: the
// link's stream thread (or a feed's push) runs it; tests feed it SI samples directly.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <cstddef>
#include <cstdint>

#include "calibration/gyro_bias.hpp"
#include "calibration/sensor_model.hpp"
#include "device/engine_config.hpp"
#include "device/engine_types.hpp"
#include "fusion/qekf.hpp"

namespace gk::device {

class UnitFilters {
 public:
  /// The filters with @p config's QEKF and gyro-bias parameters (by wire unit).
  explicit UnitFilters(const EngineConfig &config = {});

  /// The step to the frame at @p device_time_us [s]: 0 for the first frame after a restart;
  /// frames further apart than a few sample periods widen the filters' attitude variance
  /// (Qekf::bridge_gap), a long gap restarts them. A repeated or backward time gives a step the
  /// filters skip (bad dt).
  float step(std::int64_t device_time_us);
  /// The device time of the last step; -1 after a restart.
  std::int64_t last_device_time_us() const { return last_device_time_us_; }
  /// The glove restarted (a reboot, a reconnection): the filters start afresh, the time too.
  void restart();
  /// Only the filters start afresh (a new calibration: their state was learnt on the old one).
  void reset_filters();
  /// (Re)builds the gyro bias estimators for @p rate_hz (0: 100 Hz; allocates: only when the
  /// rate changes, never per frame) and restarts them: a unit with @p known set trusts its bias
  /// (its calibrated samples have it removed), another learns it at its first hold.
  void restart_gyro_bias(std::uint32_t rate_hz, const std::array<bool, GK_UNITS_PER_SIDE> &known);
  /// The rate the estimators were built for (0 before the first restart_gyro_bias).
  std::uint32_t gyro_bias_rate_hz() const { return gyro_bias_rate_hz_; }
  /// Unit @p unit's calibrated sample @p si through its gyro bias and filter over @p dt_s:
  /// @p out gets the corrected rate, the orientation and the flags the fusion sets
  /// (ORIENTATION_VALID, MAG_DISTURBED, AT_REST); its flags on entry say which sensors to trust.
  void fuse(std::size_t unit, const calibration::UnitSample &si, FrameUnit &out, float dt_s);

  const fusion::Qekf<float> &filter(std::size_t unit) const { return filters_[unit]; }

 private:
  calibration::GyroBiasParams gyro_bias_params_;
  std::array<fusion::Qekf<float>, GK_UNITS_PER_SIDE> filters_;
  // Per unit: the online gyro bias, and the estimator's adoption count last handed to the
  // filter; the rate the estimators were built for.
  std::array<calibration::GyroBiasEstimator, GK_UNITS_PER_SIDE> gyro_bias_;
  std::array<std::uint32_t, GK_UNITS_PER_SIDE> adoptions_{};
  std::uint32_t gyro_bias_rate_hz_ = 0;
  std::int64_t last_device_time_us_ = -1;
};

}  // namespace gk::device
