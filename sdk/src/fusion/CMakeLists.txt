# SPDX-License-Identifier: Apache-2.0
# Per-unit orientation fusion (docs/fusion.md): the quaternion EKF of the paper (eqs. 10-22) with
# rest-detected bias estimation and heading-only magnetometer correction, plus the Madgwick baseline.
gk_stage(fusion
  SOURCES qekf.cpp qekf_batch.cpp madgwick.cpp
  DEPENDS util
  LIBS Eigen3::Eigen)
