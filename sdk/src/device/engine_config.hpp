// SPDX-License-Identifier: Apache-2.0
// The engine's one configuration: the parameters of every filter and of the solver the engine
// runs, handed to the Device when it opens and from it to each Link and to the PoseTracker, so
// that none of them builds its own defaults (the defaults are these members' own).
#pragma once

#include "calibration/gyro_bias.hpp"
#include "fusion/qekf.hpp"
#include "skeleton/solver.hpp"

namespace gk::device {

struct EngineConfig {
  /// Each unit's orientation filter (docs/fusion.md).
  fusion::QekfParams qekf{};
  /// Each unit's online gyro bias (docs/calibration.md, "What counts as still"). Its
  /// rest.sample_rate_hz is the glove's: the link sets it from the hello.
  calibration::GyroBiasParams gyro_bias{};
  /// Both sides' skeleton solvers (skeleton/solver.hpp).
  skeleton::SolverParams solver{};
};

}  // namespace gk::device
