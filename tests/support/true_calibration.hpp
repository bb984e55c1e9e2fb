// SPDX-License-Identifier: Apache-2.0
// The pose calibration a glove would have from the simulator: its true mountings and body frame,
// every unit calibrated. For the solver tests that take calibration errors out of the picture.
#pragma once

#include <cstddef>

#include "sim/glove_sim.hpp"
#include "skeleton/solver.hpp"

namespace gk::test {

inline skeleton::SideCalibration true_calibration(const sim::GloveSim &sim) {
  skeleton::SideCalibration c;
  c.q_world_from_body = sim.q_world_from_body();
  for (int s = 0; s < skeleton::kSegmentCount; ++s) {
    c.q_segment_from_imu[static_cast<std::size_t>(s)] =
        sim.mounting(static_cast<skeleton::Segment>(s)).q_segment_from_imu;
    c.unit_calibrated[static_cast<std::size_t>(s)] = true;
  }
  return c;
}

}  // namespace gk::test
