// SPDX-License-Identifier: Apache-2.0
// Status bits reported with every fusion output, shared by the QEKF and the Madgwick baseline.
#pragma once

#include <cstdint>

namespace gk::fusion {

/// Bits of Output::status. A sample that sets an *Invalid or *Saturated bit is (partly) ignored;
/// the filter stays finite and resumes using the sensor when good samples return.
enum StatusBit : std::uint32_t {
  kStatusInitialized = 1u << 0,         ///< orientation initialised (tilt from the accelerometer)
  kStatusHeadingInitialized = 1u << 1,  ///< heading initialised from the magnetometer (9D only)
  kStatusDtInvalid = 1u << 2,           ///< dt_s not finite, <= 0 or > max_dt_s: sample skipped
  kStatusGyroInvalid = 1u << 3,         ///< gyroscope sample not finite: prediction skipped
  kStatusAccelInvalid = 1u << 4,        ///< accelerometer not finite or ~zero: not used
  kStatusMagInvalid = 1u << 5,          ///< magnetometer not finite or ~zero: not used
  kStatusGyroSaturated = 1u << 6,       ///< an axis at the gyro range: prediction trusted less
  kStatusAccelSaturated = 1u << 7,      ///< an axis at the accelerometer range: not used
  kStatusMagSaturated = 1u << 8,        ///< an axis at the magnetometer range: not used
  kStatusAccelRejected = 1u << 9,       ///< accelerometer norm too far from g: not used
  kStatusMagDisturbed = 1u << 10,       ///< field norm or dip off the learned reference: rejected
  kStatusAtRest = 1u << 11,             ///< rest detected: gyro bias being measured
  kStatusRecovered = 1u << 12,          ///< state became non-finite and was re-initialised
  kStatusMagOffsetUpdated = 1u << 13,   ///< a new magnetometer offset (hard iron) was adopted
};

constexpr std::uint32_t kStatusInputProblem =
    kStatusDtInvalid | kStatusGyroInvalid | kStatusAccelInvalid | kStatusMagInvalid |
    kStatusGyroSaturated | kStatusAccelSaturated | kStatusMagSaturated;

}  // namespace gk::fusion
