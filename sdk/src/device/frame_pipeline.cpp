// SPDX-License-Identifier: Apache-2.0
// The frame pipeline (frame_pipeline.hpp): counts to SI units, the orientation filters, the frame.
#include "device/frame_pipeline.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string_view>

#include "device/link_detail.hpp"
#include "skeleton/model.hpp"
#include "util/log.hpp"

namespace gk::device {
using namespace detail;  // device/link_detail.hpp

namespace {

std::uint32_t unit_flags(std::uint8_t status, std::uint8_t saturated) {
  std::uint32_t f = 0;
  if (status & GK_PROTO_UNIT_ACCEL_SATURATED || saturated & calibration::kAccelSaturated) {
    f |= GK_UNIT_FLAG_ACCEL_SATURATED;
  }
  if (status & GK_PROTO_UNIT_GYRO_SATURATED || saturated & calibration::kGyroSaturated) {
    f |= GK_UNIT_FLAG_GYRO_SATURATED;
  }
  if (status & GK_PROTO_UNIT_MAG_OVERFLOW || saturated & calibration::kMagSaturated) {
    f |= GK_UNIT_FLAG_MAG_SATURATED;
  }
  if (status & (GK_PROTO_UNIT_MISSING | GK_PROTO_UNIT_MAG_MISSING)) f |= GK_UNIT_FLAG_MISSING;
  if (status & GK_PROTO_UNIT_MAG_NOT_READY) f |= GK_UNIT_FLAG_STALE;
  return f;
}

// A compact unit's status bits (docs/protocol.md) as frame flags. The glove fused the unit
// itself: saturation is reported as in raw mode; a magnetometer that overflowed or does not answer
// means the glove's filter ran without it (6D), so the heading comes from the gyro alone, as
// GK_UNIT_FLAG_MAG_DISTURBED says; MAG_NOT_READY says nothing about an orientation. No
// ORIENTATION_VALID for a missing unit or one whose filter has not converged.
std::uint32_t compact_unit_flags(std::uint8_t status) {
  std::uint32_t f = GK_UNIT_FLAG_NO_SENSOR_DATA;
  if (status & GK_PROTO_UNIT_ACCEL_SATURATED) f |= GK_UNIT_FLAG_ACCEL_SATURATED;
  if (status & GK_PROTO_UNIT_GYRO_SATURATED) f |= GK_UNIT_FLAG_GYRO_SATURATED;
  if (status & GK_PROTO_UNIT_MAG_OVERFLOW) f |= GK_UNIT_FLAG_MAG_SATURATED;
  if (status & (GK_PROTO_UNIT_MAG_OVERFLOW | GK_PROTO_UNIT_MAG_MISSING)) {
    f |= GK_UNIT_FLAG_MAG_DISTURBED;
  }
  if (status & GK_PROTO_UNIT_MISSING) f |= GK_UNIT_FLAG_MISSING;
  if ((status & (GK_PROTO_UNIT_MISSING | GK_PROTO_UNIT_ORIENTATION_INVALID)) == 0) {
    f |= GK_UNIT_FLAG_ORIENTATION_VALID;
  }
  return f;
}

// A compact quaternion whose norm is further than this from 1 is no rotation and the frame is
// refused. Q14 rounds each of the four components by at most 0.5 / 16384 = 3.1e-5, so an exact
// unit quaternion arrives with a norm within 2 x 3.1e-5 = 6.1e-5 of 1 (the on-device float
// filter normalises every step, adding ~1e-7). 0.01 is 160 times that bound, and still refuses
// what a broken sender makes: zeros, a quaternion in another scale (Q15 read as Q14 has norm 2),
// garbage words.
constexpr float kCompactNormTolerance = 0.01f;

}  // namespace

FramePipeline::FramePipeline(PoseTracker &poses, const std::string &description,
                             const EngineConfig &config)
    : poses_(poses), description_(description), filters_(config) {
  unit_of_segment_.fill(-1);
}

void FramePipeline::configure(const gk_proto_device_info &info, gk_side side,
                              const calibration::SensorRanges &ranges, const MagAsa &asa,
                              bool same_glove, bool asa_changed) {
  side_ = side;
  nominal_ = calibration::UnitConversion::from(calibration::nominal_calibration(ranges));
  unit_of_segment_.fill(-1);
  if (!same_glove) calibrated_.fill(false);
  if (!same_glove || asa_changed) {
    // Units without a calibration run on their nominal one, which the ASA is part of.
    for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
      calibration::SensorRanges unit_ranges = ranges;
      unit_ranges.mag_asa = asa[seg];
      if (!calibrated_[seg]) calibration_[seg] = calibration::nominal_calibration(unit_ranges);
    }
  }
  for (std::uint8_t u = 0; u < info.unit_count && u < GK_UNITS_PER_SIDE; ++u) {
    const std::uint8_t seg = info.units[u].segment;
    if (seg < GK_UNITS_PER_SIDE) unit_of_segment_[seg] = static_cast<std::int8_t>(u);
    conversion_[u] =
        seg < GK_UNITS_PER_SIDE ? calibration::UnitConversion::from(calibration_[seg]) : nominal_;
  }
  // Another glove, or another rate: its biases are learnt afresh (the same glove saying hello
  // again keeps what was learnt about its sensors).
  if (!same_glove || info.sample_rate_hz != filters_.gyro_bias_rate_hz()) {
    restart_gyro_bias(info.sample_rate_hz);
  }
}

void FramePipeline::configure_feed(gk_side side, std::uint32_t rate_hz) {
  side_ = side;
  feed_ = true;
  for (std::size_t s = 0; s < GK_UNITS_PER_SIDE; ++s) {
    unit_of_segment_[s] = static_cast<std::int8_t>(s);  // one filter per segment
  }
  calibrated_.fill(true);
  restart_gyro_bias(rate_hz);
}

void FramePipeline::restart() {
  clock_.restart();
  filters_.restart();
}

float FramePipeline::begin_frame(std::uint32_t sequence, std::uint32_t unit_count,
                                 std::int64_t device_time_us, std::int64_t t_ns,
                                 std::int64_t received_ns, std::uint64_t index) {
  Frame &f = frame_;
  f.side = side_;
  f.index = index;
  f.sequence = sequence;
  f.unit_count = unit_count;
  f.device_time_us = device_time_us;
  f.received_ns = received_ns;
  f.t_ns = t_ns;
  return filters_.step(device_time_us);
}

bool FramePipeline::device_time_usable(std::uint64_t t_us, std::uint32_t sequence) {
  if (t_us <= static_cast<std::uint64_t>(kMaxDeviceTimeUs)) return true;
  ++refused_frames_;
  if (log_this_refusal(refused_frames_)) {
    util::log_warning(
        "{}: frame {} refused: its device time {} us is past the largest one taken, {} us "
        "(2^60 ns, 36.5 years) ({} refused so far)",
        description_, sequence, t_us, kMaxDeviceTimeUs, refused_frames_);
  }
  return false;
}

float FramePipeline::raw(const gk_proto_raw_samples &raw, std::uint64_t index,
                         std::int64_t received_ns, bool calibrating) {
  const auto t_us = static_cast<std::int64_t>(raw.t_us);
  const float dt_s = begin_frame(raw.seq, raw.unit_count, t_us,
                                 clock_.update(t_us * 1000, received_ns), received_ns, index);
  Frame &f = frame_;
  present_ = 0;
  calibration::RawUnitSample counts;
  calibration::UnitSample si;
  for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
    FrameUnit &out = f.units[seg];
    const int u = unit_of_segment_[seg];
    if (u < 0 || u >= raw.unit_count) {
      out = FrameUnit{};
      out.flags = GK_UNIT_FLAG_MISSING;
      continue;
    }
    const gk_proto_raw_unit &in = raw.units[u];
    std::copy(in.accel_lsb, in.accel_lsb + 3, counts.accel.begin());
    std::copy(in.gyro_lsb, in.gyro_lsb + 3, counts.gyro.begin());
    std::copy(in.mag_lsb, in.mag_lsb + 3, counts.mag.begin());
    calibration::convert_unit(counts, conversion_[static_cast<std::size_t>(u)], si);
    if (calibrating) {
      // The fits want the datasheet-scaled samples, whatever calibration is in use.
      calibration::convert_unit(counts, nominal_, nominal_si_[seg]);
      if ((in.status & (GK_PROTO_UNIT_MISSING | GK_PROTO_UNIT_MAG_MISSING)) == 0) {
        present_ |= 1u << seg;
      }
    }
    out.accel_m_s2 = si.accel_m_s2;
    out.mag_uT = si.mag_uT;  // the rate: stage() sets it with the gyro bias removed
    out.flags = unit_flags(in.status, si.saturated) |
                (calibrated_[seg] ? 0u : std::uint32_t{GK_UNIT_FLAG_UNCALIBRATED});
    filters_.stage(static_cast<std::size_t>(u), si, out);
  }
  filters_.fuse(dt_s);  // all units of the frame in one batch update
  return dt_s;
}

bool FramePipeline::compact_usable(const gk_proto_compact_samples &compact,
                                   const gk_proto_device_info &info) {
  // The whole frame is checked before any of it is used: a refused frame changes nothing (no
  // frame index, clock update or pose) and the next good one is used as usual. The decoder has
  // already counted its sequence number, so it shows as refused, not as lost.
  if (!device_time_usable(compact.t_us, compact.seq)) return false;
  std::string refusal;
  if (compact.unit_count != info.unit_count) {
    refusal = fmt::format("it carries {} units where the hello announced {}", compact.unit_count,
                          info.unit_count);
  }
  for (std::size_t u = 0; refusal.empty() && u < compact.unit_count; ++u) {
    const gk_proto_compact_unit &in = compact.units[u];
    if (in.status & (GK_PROTO_UNIT_MISSING | GK_PROTO_UNIT_ORIENTATION_INVALID)) continue;
    float norm2 = 0.0f;
    for (const std::int16_t c : in.q_nav_from_imu_q14) {
      const auto v = static_cast<float>(gk_proto_q14_to_double(c));
      norm2 += v * v;
    }
    const float norm = std::sqrt(norm2);
    if (std::abs(norm - 1.0f) > kCompactNormTolerance) {
      const std::uint8_t seg = u < info.unit_count ? info.units[u].segment : 0xFF;
      refusal = fmt::format("unit {} ({}) has a quaternion of norm {:.4f}, not a rotation", u,
                            seg < GK_UNITS_PER_SIDE
                                ? skeleton::segment_name(static_cast<skeleton::Segment>(seg))
                                : std::string_view("no segment"),
                            norm);
    }
  }
  if (refusal.empty()) return true;
  ++refused_frames_;
  if (log_this_refusal(refused_frames_)) {
    util::log_warning("{}: compact frame {} refused: {} ({} refused so far)", description_,
                      compact.seq, refusal, refused_frames_);
  }
  return false;
}

void FramePipeline::compact(const gk_proto_compact_samples &compact, std::uint64_t index,
                            std::int64_t received_ns) {
  const auto t_us = static_cast<std::int64_t>(compact.t_us);
  begin_frame(compact.seq, compact.unit_count, t_us, clock_.update(t_us * 1000, received_ns),
              received_ns, index);
  Frame &f = frame_;
  for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
    FrameUnit &out = f.units[seg];
    out = FrameUnit{};  // no samples: the glove sent only the orientation
    const int u = unit_of_segment_[seg];
    if (u < 0 || u >= compact.unit_count) {
      out.flags = GK_UNIT_FLAG_MISSING | GK_UNIT_FLAG_NO_SENSOR_DATA;
      continue;
    }
    const gk_proto_compact_unit &in = compact.units[static_cast<std::size_t>(u)];
    out.flags = compact_unit_flags(in.status);
    if ((out.flags & GK_UNIT_FLAG_ORIENTATION_VALID) == 0) continue;
    // The glove's q_nav_from_imu: nav is East-North-Up, the engine's world frame (DESIGN.md),
    // so it is q_world_from_imu as the host's own filter gives it; renormalised after Q14.
    const std::int16_t *q = in.q_nav_from_imu_q14;
    out.q_world_from_imu =
        Eigen::Quaterniond(gk_proto_q14_to_double(q[0]), gk_proto_q14_to_double(q[1]),
                           gk_proto_q14_to_double(q[2]), gk_proto_q14_to_double(q[3]))
            .normalized();
  }
}

void FramePipeline::feed(std::int64_t device_time_us, std::span<const FrameUnit> units,
                         std::uint32_t sequence, std::uint64_t index, std::int64_t t_ns,
                         std::int64_t received_ns) {
  const float dt_s = begin_frame(sequence, static_cast<std::uint32_t>(units.size()), device_time_us,
                                 t_ns, received_ns, index);
  Frame &f = frame_;
  calibration::UnitSample si;
  for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
    FrameUnit &out = f.units[seg];
    if (seg >= units.size() || (units[seg].flags & GK_UNIT_FLAG_MISSING) != 0) {
      out = FrameUnit{};
      out.flags = GK_UNIT_FLAG_MISSING;
      continue;
    }
    const FrameUnit &in = units[seg];
    si.accel_m_s2 = in.accel_m_s2;
    si.gyro_rad_s = in.gyro_rad_s;
    si.mag_uT = in.mag_uT;
    out.accel_m_s2 = in.accel_m_s2;
    out.mag_uT = in.mag_uT;
    out.flags = in.flags & kFeedInputFlags;
    filters_.stage(seg, si, out);
  }
  filters_.fuse(dt_s);
}

void FramePipeline::use_calibration(
    const std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &next,
    const std::array<bool, GK_UNITS_PER_SIDE> &calibrated) {
  calibration_ = next;
  calibrated_ = calibrated;
  // The filters restart from the new samples: their state (and the online hard-iron offset)
  // was learnt on the old scales and would take seconds to unlearn, drifting meanwhile.
  filters_.reset_filters();
  for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
    const int u = unit_of_segment_[seg];
    if (u >= 0)
      conversion_[static_cast<std::size_t>(u)] =
          calibration::UnitConversion::from(calibration_[seg]);
  }
  // The samples now have the new calibration's bias removed: the estimators start from it.
  restart_gyro_bias(filters_.gyro_bias_rate_hz());
}

void FramePipeline::restart_gyro_bias(std::uint32_t rate_hz) {
  std::array<bool, GK_UNITS_PER_SIDE> known{};
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    // By wire unit, as the filters; its segment says whether a calibration is in use. A feed's
    // samples come "calibrated" from the caller, but nothing says their gyro has no offset (a
    // raw IMU CSV from another tool): a feed learns every bias at its first hold.
    for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
      if (unit_of_segment_[seg] == static_cast<int>(u)) known[u] = calibrated_[seg] && !feed_;
    }
  }
  filters_.restart_gyro_bias(rate_hz, known);
}

}  // namespace gk::device
