# SPDX-License-Identifier: Apache-2.0
gk_test(gk_skeleton_tests SOURCES model_test.cpp skeleton_table_test.cpp fast_trig_test.cpp LIBS gk_skeleton)
gk_test(gk_skeleton_solver_tests SOURCES solver_test.cpp LIBS gk_sim gk_skeleton)
# Separate program: it replaces the global operator new to count allocations.
gk_test(gk_skeleton_alloc_tests SOURCES solver_alloc_test.cpp LIBS gk_skeleton gk_test_alloc_counter)
gk_bench_sources(bm_skeleton.cpp bm_solver.cpp LIBS gk_skeleton gk_sim gk_fusion gk_calibration)
gk_test(gk_skeleton_recentre_tests SOURCES recentre_test.cpp LIBS gk_sim gk_skeleton)
gk_test(gk_skeleton_limits_tests SOURCES limits_test.cpp LIBS gk_skeleton)
gk_test(gk_skeleton_angles_tests SOURCES angles_test.cpp LIBS gk_sim gk_skeleton gk_fusion gk_calibration gk_store)
# The model posed at given angles, as JSON: docs/images/make_joint_angle_figures.py draws the
# pictures of docs/joint-angles.md from it.
add_executable(gk_pose_points pose_points.cpp)
target_link_libraries(gk_pose_points PRIVATE gk_skeleton gk_warnings)
gk_test(gk_skeleton_geometry_tests SOURCES geometry_test.cpp LIBS gk_skeleton)
# The solver's results on a fixed hard input, written by one build and compared by another
# (docs/joint-angles.md "Cost of a solve").
add_executable(gk_solve_compare solve_compare.cpp)
target_link_libraries(gk_solve_compare PRIVATE gk_skeleton gk_sim gk_files gk_warnings)
# Its input from outside: a directory and a file that is not one of its records are refused with
# the reason (exit 1), never read as solves.
add_test(NAME skeleton.solve_compare_refuses_a_directory
  COMMAND gk_solve_compare --compare ${CMAKE_CURRENT_BINARY_DIR})
add_test(NAME skeleton.solve_compare_refuses_a_foreign_file
  COMMAND gk_solve_compare --compare ${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt)
set_tests_properties(skeleton.solve_compare_refuses_a_directory PROPERTIES LABELS skeleton
  PASS_REGULAR_EXPRESSION "is a directory, not a regular file")
set_tests_properties(skeleton.solve_compare_refuses_a_foreign_file PROPERTIES LABELS skeleton
  PASS_REGULAR_EXPRESSION "not a solve record of this program's input")
