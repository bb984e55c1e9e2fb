# SPDX-License-Identifier: Apache-2.0
# A minimal C program over the public API.
add_executable(gk_sample_c stream_one_unit.c)
target_link_libraries(gk_sample_c PRIVATE glovekit gk_warnings)
set_target_properties(gk_sample_c PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
add_test(NAME sample.c COMMAND gk_sample_c 20)
set_tests_properties(sample.c PROPERTIES LABELS "unit;samples" PASS_REGULAR_EXPRESSION "frame [0-9]+ t=[0-9.]+ s  hand: accel")
# A unit test's program: built by gk_unit_tests (cmake/GkTesting.cmake).
set_property(GLOBAL APPEND PROPERTY GK_UNIT_TEST_TARGETS gk_sample_c)

# The manual's first program (docs/mainpage.md includes the file): pose calibration of the
# simulated glove, one pose, one fingertip.
add_executable(gk_sample_first_pose first_pose.c)
target_link_libraries(gk_sample_first_pose PRIVATE glovekit gk_warnings)
set_target_properties(gk_sample_first_pose PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
add_test(NAME sample.first_pose COMMAND gk_sample_first_pose "sim://?realtime=0&side=right")
set_tests_properties(sample.first_pose PROPERTIES LABELS "unit;samples;docs"
  PASS_REGULAR_EXPRESSION "frame [0-9]+: right index_tip at x [-+][0-9.]+ y [-+][0-9.]+ z [-+][0-9.]+ m")
set_property(GLOBAL APPEND PROPERTY GK_UNIT_TEST_TARGETS gk_sample_first_pose)
