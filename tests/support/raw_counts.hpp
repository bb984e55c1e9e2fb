// SPDX-License-Identifier: Apache-2.0
// The raw counts of one unit of a simulated wire frame (gk_proto_raw_unit) as the calibration
// stage takes them (calibration::RawUnitSample): what the tests and evals that run the
// calibration fits on the simulator's frames feed them.
#pragma once

#include <cstddef>

#include "calibration/sensor_model.hpp"
#include "protocol/gk_protocol.h"

namespace gk::test {

inline calibration::RawUnitSample to_raw(const gk_proto_raw_unit &u) {
  calibration::RawUnitSample r;
  for (std::size_t i = 0; i < 3; ++i) {
    r.accel[i] = u.accel_lsb[i];
    r.gyro[i] = u.gyro_lsb[i];
    r.mag[i] = u.mag_lsb[i];
  }
  return r;
}

}  // namespace gk::test
