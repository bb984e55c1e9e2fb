# SPDX-License-Identifier: Apache-2.0
# The arm-hand body model (constant Model + per-solve Data, forward kinematics). The solver and the
# pose calibration join this stage later; the simulator (sim/) moves the same Model.
gk_stage(skeleton SOURCES model.cpp angles.cpp solver.cpp pose_calibration.cpp recentre.cpp
  DEPENDS util protocol LIBS Eigen3::Eigen)
# Their own translation units in a unity build (cmake/GkStage.cmake gk_unity_build): their
# constants and helpers have the names of model.cpp's, solver.cpp's and pose_calibration.cpp's.
set_source_files_properties(angles.cpp recentre.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
