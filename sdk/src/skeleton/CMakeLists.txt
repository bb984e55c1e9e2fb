# SPDX-License-Identifier: Apache-2.0
# The arm-hand body model (constant Model + per-solve Data, forward kinematics). The solver and the
# pose calibration join this stage later; the simulator (sim/) moves the same Model.
gk_stage(skeleton SOURCES model.cpp angles.cpp solver.cpp pose_calibration.cpp recentre.cpp
  DEPENDS util protocol LIBS Eigen3::Eigen)
