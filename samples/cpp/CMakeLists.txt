# SPDX-License-Identifier: Apache-2.0
# The C++ sample: pose calibration, then fingertip positions, from the simulated gloves.
add_executable(gk_sample_fingertips fingertips.cpp)
target_link_libraries(gk_sample_fingertips PRIVATE glovekit gk_warnings)
add_test(NAME sample.cpp COMMAND gk_sample_fingertips --count 5 "sim://?realtime=0&side=right")
set_tests_properties(sample.cpp PROPERTIES LABELS "unit;samples"
  PASS_REGULAR_EXPRESSION "right index_tip +[-+][0-9]")
# A unit test's program: built by gk_unit_tests (cmake/GkTesting.cmake).
set_property(GLOBAL APPEND PROPERTY GK_UNIT_TEST_TARGETS gk_sample_fingertips)
