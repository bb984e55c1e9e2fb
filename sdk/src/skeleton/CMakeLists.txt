# SPDX-License-Identifier: Apache-2.0
# The arm-hand body model (constant Model + per-solve Data, forward kinematics). The solver and the
# pose calibration join this stage later; the simulator (sim/) moves the same Model.
gk_stage(skeleton SOURCES model.cpp angles.cpp solver.cpp pose_calibration.cpp recentre.cpp
  DEPENDS util protocol LIBS Eigen3::Eigen)
# Their own translation units in a unity build (cmake/GkStage.cmake gk_unity_build): their
# constants and helpers have the names of model.cpp's, solver.cpp's and pose_calibration.cpp's.
set_source_files_properties(angles.cpp recentre.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
# The solver at -O3 in the optimised builds (unrolled, inlined per-DOF loops: 5.5 % fewer
# instructions a solve, the same IEEE results; docs/joint-angles.md "Cost of a solve"), in its own
# unit for its own options. Debug builds keep their -O0.
set_source_files_properties(solver.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON
  COMPILE_OPTIONS "$<$<CONFIG:RelWithDebInfo,Release>:-O3>")
