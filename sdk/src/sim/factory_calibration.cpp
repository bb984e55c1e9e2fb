// SPDX-License-Identifier: Apache-2.0
#include "sim/factory_calibration.hpp"

#include "calibration/side_calibration.hpp"
#include "store/calibration_blob.hpp"
#include "store/calibration_record.hpp"

#include <fmt/format.h>

#include <array>
#include <map>
#include <memory>
#include <mutex>
#include <tuple>

namespace gk::sim {

namespace {

calibration::SensorRanges ranges_of(const gk_proto_device_info &info) {
  // The glove's full scales as its DEVICE_INFO states them (the engine's Link::on_info).
  calibration::SensorRanges r;
  r.gyro = info.gyro_range_dps <= 250    ? calibration::GyroRange::Dps250
           : info.gyro_range_dps <= 500  ? calibration::GyroRange::Dps500
           : info.gyro_range_dps <= 1000 ? calibration::GyroRange::Dps1000
                                         : calibration::GyroRange::Dps2000;
  r.accel = info.accel_range_g <= 2   ? calibration::AccelRange::G2
            : info.accel_range_g <= 4 ? calibration::AccelRange::G4
            : info.accel_range_g <= 8 ? calibration::AccelRange::G8
                                      : calibration::AccelRange::G16;
  return r;
}

FactoryCalibration run_line(const SimConfig &glove_config, skeleton::Side side,
                            std::size_t capacity_bytes) {
  // The line: the glove's own units (same seed and sensor model), the wearer doing the sweep of
  // holds, no magnet near the hand, the glove's rate.
  SimConfig line = glove_config;
  line.motion = MotionKind::SensorCalibration;
  line.motion_duration_s = 1.0;  // one pass of the holds
  // The line's own room, body and joint limits: only the glove (its units) comes along.
  line.environment = Environment{};
  line.body = skeleton::BodyMeasurements{};
  line.limits = skeleton::JointLimits::defaults();
  line.on_frame = nullptr;
  line.max_frames = 0;
  GloveSim glove(line, side);
  const gk_proto_device_info info = glove.device_info(0, GK_PROTO_MODE_RAW, 0);
  const calibration::SensorRanges ranges = ranges_of(info);
  const calibration::UnitConversion nominal =
      calibration::UnitConversion::from(calibration::nominal_calibration(ranges));

  calibration::SideCalibrationParams params;
  params.sample_rate_hz = glove.rate_hz();
  params.align_mag = false;  // as the engine's sensor run (device/sensor_calibrator.cpp)
  calibration::SideSensorCalibration solver(params);

  // The script plus a second of rest at its end, as a person finishing the sweep.
  const double duration_s = glove.motion().script_duration_s() + 1.0;
  const auto frames = static_cast<std::uint64_t>(duration_s * glove.rate_hz());
  auto frame = std::make_unique<SideFrame>();
  std::array<calibration::UnitSample, calibration::kUnitsPerSide> si{};
  calibration::RawUnitSample counts;
  const double dt_s = 1.0 / glove.rate_hz();
  for (std::uint64_t k = 0; k < frames; ++k) {
    glove.next_frame(*frame);
    std::uint32_t present = 0;
    for (std::size_t u = 0; u < calibration::kUnitsPerSide && u < frame->raw.unit_count; ++u) {
      const gk_proto_raw_unit &in = frame->raw.units[u];
      if ((in.status & (GK_PROTO_UNIT_MISSING | GK_PROTO_UNIT_MAG_MISSING)) != 0) continue;
      std::copy(in.accel_lsb, in.accel_lsb + 3, counts.accel.begin());
      std::copy(in.gyro_lsb, in.gyro_lsb + 3, counts.gyro.begin());
      std::copy(in.mag_lsb, in.mag_lsb + 3, counts.mag.begin());
      calibration::convert_unit(counts, nominal, si[u]);
      present |= 1u << u;
    }
    solver.add_frame(si, dt_s, present);
  }
  const calibration::SideCalibrationResult result = solver.finish(ranges);

  store::CalibrationRecord record;
  record.serial = info.serial;
  record.side = side;
  record.created_utc = kFactoryCalibrationUtc;
  record.library_version = store::library_version_string();
  record.firmware_version =
      fmt::format("{}.{}.{}", info.firmware_major, info.firmware_minor, info.firmware_patch);
  record.hardware_id = info.hardware_id;
  record.factory = true;
  FactoryCalibration out;
  for (std::size_t u = 0; u < calibration::kUnitsPerSide; ++u) {
    const calibration::SideUnitResult &r = result.units[u];
    if (!r.quality.accepted) continue;
    store::UnitRecord unit;
    unit.calibration = r.calibration;
    unit.quality.accel_residual_rms_fraction = r.quality.accel_residual_rms;
    unit.quality.mag_residual_rms_fraction = r.quality.mag_residual_rms;
    unit.quality.accel_coverage_fraction = std::clamp(r.quality.accel_coverage, 0.0, 1.0);
    unit.quality.mag_coverage_fraction = std::clamp(r.quality.mag_coverage, 0.0, 1.0);
    unit.quality.gyro_bias_norm_rad_s = r.calibration.gyro.bias.norm();
    unit.quality.accepted = true;
    record.units[u] = std::move(unit);
    ++out.accepted_units;
  }
  out.problem = result.message;
  if (out.accepted_units == 0) return out;
  store::BlobError error;
  if (auto blob = store::encode_blob(record, error, capacity_bytes)) {
    out.blob = std::move(*blob);
  } else {
    out.problem = error.message;
  }
  return out;
}

}  // namespace

const FactoryCalibration &factory_calibration(const SimConfig &config, skeleton::Side side,
                                              std::size_t capacity_bytes) {
  // What decides the result: the units' errors and noise (seed, side, which errors are on, their
  // sizes; the noise densities are the defaults everywhere but in code), the rate and the units
  // present. Entries are never removed, so references stay valid.
  // The error sizes too: `sim://?gyro_offset=D` changes them, and a glove with a larger offset
  // was calibrated on the line with that offset.
  const ErrorSizes &z = config.imu.error_sizes;
  const std::array<double, 11> sizes = {
      z.accel_scale,       z.accel_misalignment, z.accel_bias_m_s2,     z.gyro_scale,
      z.gyro_misalignment, z.gyro_bias_dps,      z.mag_soft_iron_scale, z.mag_soft_iron_cross,
      z.mag_hard_iron_uT,  z.mount_tilt_deg,     z.mount_offset_m};
  using Key = std::tuple<std::uint64_t, int, bool, bool, bool, std::uint16_t, std::uint32_t,
                         std::size_t, std::array<double, 11>>;
  static std::mutex mutex;
  static std::map<Key, std::unique_ptr<FactoryCalibration>> cache;
  const Key key{config.seed,
                static_cast<int>(side),
                config.imu.sensor_errors,
                config.imu.noise_enabled,
                config.imu.mounting_errors,
                config.rate_hz,
                config.missing_units_mask,
                capacity_bytes,
                sizes};
  std::lock_guard lock(mutex);
  auto &entry = cache[key];
  if (!entry) entry = std::make_unique<FactoryCalibration>(run_line(config, side, capacity_bytes));
  return *entry;
}

}  // namespace gk::sim
