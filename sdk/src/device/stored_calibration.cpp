// SPDX-License-Identifier: Apache-2.0
#include "device/stored_calibration.hpp"

#include <fmt/format.h>

#include <utility>

namespace gk::device {
namespace {

int gyro_dps(calibration::GyroRange range) { return 250 << static_cast<int>(range); }
int accel_g(calibration::AccelRange range) { return 2 << static_cast<int>(range); }

}  // namespace

std::optional<StoredCopy> choose_newer(std::optional<StoredCopy> host,
                                       std::optional<StoredCopy> device) {
  if (!host) return device;
  if (!device) return host;
  // Both validated by their readers: created_utc is "YYYY-MM-DDThh:mm:ssZ", fixed width, so the
  // string order is the time order.
  if (device->record.created_utc > host->record.created_utc) return device;
  return host;
}

std::optional<std::string> mismatch_with_glove(const store::CalibrationRecord &record,
                                               const calibration::SensorRanges &glove_ranges) {
  for (std::size_t s = 0; s < record.units.size(); ++s) {
    if (!record.units[s]) continue;
    const calibration::SensorRanges &r = record.units[s]->calibration.ranges;
    if (r.gyro != glove_ranges.gyro || r.accel != glove_ranges.accel) {
      return fmt::format(
          "unit {} was calibrated at +-{} deg/s and +-{} g, but the glove now measures at +-{} "
          "deg/s and +-{} g: calibrate again",
          skeleton::segment_name(static_cast<skeleton::Segment>(s)), gyro_dps(r.gyro),
          accel_g(r.accel), gyro_dps(glove_ranges.gyro), accel_g(glove_ranges.accel));
    }
  }
  return std::nullopt;
}

std::string firmware_version_string(const gk_proto_device_info &info) {
  return fmt::format("{}.{}.{}", info.firmware_major, info.firmware_minor, info.firmware_patch);
}

}  // namespace gk::device
