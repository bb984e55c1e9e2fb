// SPDX-License-Identifier: Apache-2.0
// The factory calibration of a simulated glove: what the production line's sensor calibration
// (`glovekit factory-calibrate`, docs/sensor-calibration.md "Factory calibration") leaves in a
// glove's flash, made by the same solver (calibration::SideSensorCalibration, paper eqs. 5-8) on
// the simulated glove's own sweep (the SensorCalibration holds, which the wearer does when cued),
// and encoded as the calibration blob (store/calibration_blob.hpp) marked as a factory one.
//
// A SimGlove makes it lazily, the first time its flash is read, so that a glove whose flash is
// never read costs nothing; the result is deterministic for the glove's configuration (seed,
// side, sensor model, rate) and kept for the process, so a second glove of the same seed opens at
// no cost.
#pragma once

#include "sim/glove_sim.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace gk::sim {

/// When the simulated factory calibrated its gloves: before any calibration a user makes, so
/// that the wizard's result (made now) is the newer copy.
inline constexpr const char *kFactoryCalibrationUtc = "2026-01-01T00:00:00Z";

struct FactoryCalibration {
  /// The blob for the glove's flash; empty when no unit was accepted (then @p problem says why).
  std::vector<std::uint8_t> blob;
  std::size_t accepted_units = 0;
  /// The units the solver refused and why, one per line; empty when all were accepted.
  std::string problem;
};

/// Runs the production line's sensor calibration on the glove @p config describes (its seed and
/// sensor model; the motion, room, body and callbacks are the line's own) for @p side and encodes
/// the accepted units into a blob of at most @p capacity_bytes. Allocates; about 0.2 s of CPU per
/// glove the first time, nothing for the same configuration again (a process-wide cache).
/// Thread-safe.
const FactoryCalibration &factory_calibration(const SimConfig &config, skeleton::Side side,
                                              std::size_t capacity_bytes);

}  // namespace gk::sim
