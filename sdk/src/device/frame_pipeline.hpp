// SPDX-License-Identifier: Apache-2.0
// The frame pipeline of one glove: decoded sample packets (RAW_SAMPLES, COMPACT_SAMPLES) or a
// feed's SI samples -> counts to SI units with each unit's calibration -> the orientation filters
// (UnitFilters) -> the frame -> the side's pose (PoseTracker). Thread-free and lock-free: the
// link's stream thread (or a feed's push) runs it, and the link holds the lock under which other
// threads read its calibration; tests feed it packets directly (tests/device/frame_pipeline_test).
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <cstdint>
#include <span>
#include <string>

#include "calibration/sensor_model.hpp"
#include "device/engine_config.hpp"
#include "device/engine_types.hpp"
#include "device/pose_tracker.hpp"
#include "device/unit_filters.hpp"
#include "protocol/gk_protocol.h"
#include "util/clock.hpp"

namespace gk::device {

/// The largest device time taken, from the wire (a sample frame's t_us) or from
/// gk_device_push_samples: 2^60 ns, 36.5 years of a glove's uptime. Its nanoseconds and the
/// host's (gk_now_ns, also far below 2^62) then add and subtract in int64_t without overflow in
/// the clock mapping; a frame with a later time is refused (a broken or hostile sender).
inline constexpr std::int64_t kMaxDeviceTimeUs = (std::int64_t{1} << 60) / 1000;

/// Flags a feed's caller may set on a pushed unit: what its own acquisition knows.
inline constexpr std::uint32_t kFeedInputFlags =
    GK_UNIT_FLAG_ACCEL_SATURATED | GK_UNIT_FLAG_GYRO_SATURATED | GK_UNIT_FLAG_MAG_SATURATED |
    GK_UNIT_FLAG_MISSING | GK_UNIT_FLAG_STALE | GK_UNIT_FLAG_UNCALIBRATED;

/// Per segment (gk_segment): an AK8963's fuse-ROM sensitivity adjustment (ASA), 128 = none.
using MagAsa = std::array<std::array<std::uint8_t, 3>, GK_UNITS_PER_SIDE>;

class FramePipeline {
 public:
  /// @p poses: the sides' solver, fed each frame by pose(); outlives the pipeline. @p description:
  /// the link's name, for the log lines of refused frames. @p config: the filters' parameters.
  FramePipeline(PoseTracker &poses, const std::string &description, const EngineConfig &config);

  /// A hello (DEVICE_INFO @p info of side @p side, full-scale @p ranges, per-segment @p asa):
  /// the conversions are rebuilt (only here and in use_calibration, never per frame). The same
  /// glove saying hello again (@p same_glove) keeps its calibration; units without one run on
  /// the nominal calibration, rebuilt when the glove changed or @p asa_changed. Another glove or
  /// another rate restarts the gyro bias estimators.
  void configure(const gk_proto_device_info &info, gk_side side,
                 const calibration::SensorRanges &ranges, const MagAsa &asa, bool same_glove,
                 bool asa_changed);
  /// A feed:// link: one unit per segment, every unit "calibrated" (SI samples from the caller),
  /// the gyro biases learnt at the first hold at @p rate_hz.
  void configure_feed(gk_side side, std::uint32_t rate_hz);
  /// The glove restarted (a reboot, a reconnection): the clock mapping and the filters start
  /// afresh.
  void restart();
  /// Converts with @p next from now on (@p calibrated: the units that came from a calibration)
  /// and restarts the filters and gyro biases.
  void use_calibration(const std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &next,
                       const std::array<bool, GK_UNITS_PER_SIDE> &calibrated);
  /// Per segment: the calibration in use and whether it came from a calibration (else nominal).
  const std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &calibration() const {
    return calibration_;
  }
  const std::array<bool, GK_UNITS_PER_SIDE> &calibrated() const { return calibrated_; }

  /// Whether a sample frame's device time @p t_us is at most kMaxDeviceTimeUs; else the frame
  /// is refused whole (counted and logged) and must not be given to raw() or compact().
  bool device_time_usable(std::uint64_t t_us, std::uint32_t sequence);
  /// Whether COMPACT_SAMPLES @p compact can be used whole with hello @p info (its unit count,
  /// its unit quaternions, its device time); else it is refused (counted and logged).
  bool compact_usable(const gk_proto_compact_samples &compact, const gk_proto_device_info &info);
  /// Builds frame() number @p index from RAW_SAMPLES @p raw received at @p received_ns. With
  /// @p calibrating, nominal_samples() and present_units() get the datasheet-scaled samples for
  /// the sensor calibration run. Returns the fusion step [s].
  float raw(const gk_proto_raw_samples &raw, std::uint64_t index, std::int64_t received_ns,
            bool calibrating);
  /// Builds frame() number @p index from a usable (compact_usable) COMPACT_SAMPLES frame: the
  /// glove's own orientations, no filter runs.
  void compact(const gk_proto_compact_samples &compact, std::uint64_t index,
               std::int64_t received_ns);
  /// Builds frame() number @p index from a feed's checked SI samples @p units (by segment) at
  /// @p device_time_us, mapped by the caller to @p t_ns.
  void feed(std::int64_t device_time_us, std::span<const FrameUnit> units, std::uint32_t sequence,
            std::uint64_t index, std::int64_t t_ns, std::int64_t received_ns);
  /// The frame built last.
  const Frame &frame() const { return frame_; }
  /// frame() through the side's solver: its pose, or nullptr; @p change as PoseTracker::on_frame.
  const HandPose *pose(PoseCalibrationChange *change) { return poses_.on_frame(frame_, change); }

  /// The device time of the last filter step; -1 after a restart.
  std::int64_t last_device_time_us() const { return filters_.last_device_time_us(); }
  /// The rate the gyro bias estimators were built for.
  std::uint32_t gyro_bias_rate_hz() const { return filters_.gyro_bias_rate_hz(); }
  /// Frames refused whole so far (LinkStats::framing_errors).
  std::uint64_t refused_frames() const { return refused_frames_; }
  /// After raw() with calibrating: per segment, the datasheet-scaled samples, and the segments
  /// whose unit was present (bit per segment).
  const std::array<calibration::UnitSample, GK_UNITS_PER_SIDE> &nominal_samples() const {
    return nominal_si_;
  }
  std::uint32_t present_units() const { return present_; }
  const UnitFilters &filters() const { return filters_; }

 private:
  /// The frame header; the fusion step from the device time.
  float begin_frame(std::uint32_t sequence, std::uint32_t unit_count, std::int64_t device_time_us,
                    std::int64_t t_ns, std::int64_t received_ns, std::uint64_t index);
  /// (Re)builds the per-unit gyro bias estimators for @p rate_hz and restarts them: a unit with
  /// a calibration in use trusts its bias, one on nominal scales learns it at its first hold.
  void restart_gyro_bias(std::uint32_t rate_hz);

  PoseTracker &poses_;
  const std::string description_;
  gk_side side_ = GK_SIDE_RIGHT;
  bool feed_ = false;
  std::array<calibration::UnitConversion, GK_UNITS_PER_SIDE> conversion_{};  // by wire unit
  calibration::UnitConversion nominal_{};  // counts -> SI with the datasheet scales
  // Per segment: the calibration in use and whether it came from a calibration (else nominal).
  std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> calibration_{};
  std::array<bool, GK_UNITS_PER_SIDE> calibrated_{};
  std::array<std::int8_t, GK_UNITS_PER_SIDE> unit_of_segment_{};         // -1: not fitted
  std::array<calibration::UnitSample, GK_UNITS_PER_SIDE> nominal_si_{};  // calibration feed
  std::uint32_t present_ = 0;
  util::ClockMapper clock_;
  UnitFilters filters_;
  std::uint64_t refused_frames_ = 0;
  Frame frame_{};
};

}  // namespace gk::device
