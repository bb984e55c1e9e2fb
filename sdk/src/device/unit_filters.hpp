// SPDX-License-Identifier: Apache-2.0
// The orientation filters of one glove's units (docs/fusion.md): per unit an online gyro bias
// (docs/calibration.md, "What counts as still") removed from the rate before its QEKF, the QEKFs
// of all units as one batch update per frame (fusion/qekf_batch.hpp: each unit staged, then the
// frame fused), the step each frame's device time gives, and the bridge over a gap of lost
// frames. Thread-free: the link's stream thread (or a feed's push) runs it; tests feed it SI
// samples directly.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <cstddef>
#include <cstdint>

#include "calibration/gyro_bias.hpp"
#include "calibration/sensor_model.hpp"
#include "device/engine_config.hpp"
#include "device/engine_types.hpp"
#include "fusion/qekf_batch.hpp"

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
  /// Unit @p unit's calibrated sample @p si through its gyro bias, for this frame's fuse():
  /// @p out gets the corrected rate now, the orientation and the flags the fusion sets
  /// (ORIENTATION_VALID, MAG_DISTURBED, AT_REST) at fuse(); its flags on entry say which sensors
  /// to trust. @p out must stay valid until fuse().
  void stage(std::size_t unit, const calibration::UnitSample &si, FrameUnit &out);
  /// The units staged since the last fuse() through their filters over @p dt_s, in one batch
  /// update (fusion/qekf_batch.hpp); the units not staged (missing from the frame) are left as
  /// they are.
  void fuse(float dt_s);
  /// Unit @p unit's filter state (fusion::Qekf<float>'s, for tests and diagnostics).
  fusion::QekfState<float> filter_state(std::size_t unit) const { return filters_.state(unit); }

 private:
  calibration::GyroBiasParams gyro_bias_params_;
  // The units' QEKFs as one batch, and this frame's staged samples, their FrameUnits (null: not
  // staged) and the batch's outputs.
  fusion::QekfBatch filters_;
  std::array<fusion::QekfBatchSample, GK_UNITS_PER_SIDE> samples_{};
  std::array<FrameUnit *, GK_UNITS_PER_SIDE> staged_{};
  std::array<fusion::QekfOutput<float>, GK_UNITS_PER_SIDE> outputs_{};
  // Per unit: the online gyro bias, and the estimator's adoption count last handed to the
  // filter; the rate the estimators were built for.
  std::array<calibration::GyroBiasEstimator, GK_UNITS_PER_SIDE> gyro_bias_;
  std::array<std::uint32_t, GK_UNITS_PER_SIDE> adoptions_{};
  std::uint32_t gyro_bias_rate_hz_ = 0;
  std::int64_t last_device_time_us_ = -1;
};

}  // namespace gk::device
