// SPDX-License-Identifier: Apache-2.0
// The engine's side of the stored calibrations (issue 6 items 2 and 3, docs/calibration.md "Where
// the calibration is kept"): which stored copy of a glove's calibration to use, whether it fits the
// glove as it is now, and the small conversions between the engine's and the store's names.
//
// The host file comes from store::CalibrationStore; the glove's own copy (its flash) from
// device_copy.hpp. Device::open and a load hand both to choose_newer(), the one place
// where the two meet.
#pragma once

#include <glovekit/glovekit.h>

#include <optional>
#include <string>

#include "calibration/sensor_model.hpp"
#include "device/engine_types.hpp"
#include "protocol/gk_protocol.h"
#include "skeleton/model.hpp"
#include "store/calibration_record.hpp"

namespace gk::device {

/// One stored calibration of a glove and where it was read from.
struct StoredCopy {
  store::CalibrationRecord record;
  /// CalibrationSource::host_file or CalibrationSource::device.
  CalibrationSource source = CalibrationSource::host_file;
};

/// The copy to use of the host file and the glove's own (either may be absent): the one made
/// later by created_utc (the fixed "YYYY-MM-DDThh:mm:ssZ" form orders like the time it stands
/// for). On equal times the host file wins: it is the same calibration, and the file carries
/// every quality figure.
std::optional<StoredCopy> choose_newer(std::optional<StoredCopy> host,
                                       std::optional<StoredCopy> device);

/// nullopt when @p record can be applied to a glove measuring with @p glove_ranges, else why not:
/// a unit calibrated at another gyro or accelerometer full scale (the firmware's range setting
/// changed since) would convert counts with the wrong scale.
std::optional<std::string> mismatch_with_glove(const store::CalibrationRecord &record,
                                               const calibration::SensorRanges &glove_ranges);

/// "major.minor.patch" of the glove's firmware from its DEVICE_INFO.
std::string firmware_version_string(const gk_proto_device_info &info);

inline skeleton::Side to_skeleton_side(gk_side side) {
  return side == GK_SIDE_LEFT ? skeleton::Side::Left : skeleton::Side::Right;
}

}  // namespace gk::device
