// SPDX-License-Identifier: Apache-2.0
// The angle between two orientations, radians: the rotation that takes @p a to @p b, the
// shorter way round (q and -q are one rotation), 2 atan2(|v|, |w|) of a^-1 b.
#pragma once

#include <Eigen/Geometry>
#include <cmath>

namespace gk::test {

inline double angle_between(const Eigen::Quaterniond &a, const Eigen::Quaterniond &b) {
  const Eigen::Quaterniond d = a.conjugate() * b;
  return 2.0 * std::atan2(d.vec().norm(), std::fabs(d.w()));
}

}  // namespace gk::test
