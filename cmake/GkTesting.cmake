# SPDX-License-Identifier: Apache-2.0
include(GoogleTest)

# gk_test_pch: googletest's header, precompiled once for every gk_test() program of the build
# (REUSE_FROM). Parsing <gtest/gtest.h> cost each of the 80-odd test files about as much as the
# rest of its includes together, in every build that compiles the tests (dev, ASan, TSan,
# Windows). GCC refuses a precompiled header made with other code-generation flags; CMake adds
# -Winvalid-pch, which -Werror makes an error, so a mismatch fails the build instead of going
# unnoticed.
add_library(gk_test_pch OBJECT ${PROJECT_SOURCE_DIR}/tests/test_pch.cpp)
target_link_libraries(gk_test_pch PRIVATE GTest::gtest gk_warnings)
target_precompile_headers(gk_test_pch PRIVATE $<$<COMPILE_LANGUAGE:CXX>:<gtest/gtest.h$<ANGLE-R>>)

# gk_test(NAME SOURCES src... [LIBS lib...] [LABELS label...] [LONG Suite.Test...])
# A googletest executable registered with ctest; tests are discovered when ctest runs, so sanitizer
# builds do not execute them at build time. LONG names the program's tests that take tens of
# seconds under the sanitizers: ctest -j starts them first (COST), so that on a clean build tree
# (no Testing/Temporary/CTestCostData.txt yet) none of them is the last to start and the run
# does not end on one core.
function(gk_test name)
  cmake_parse_arguments(A "" "" "SOURCES;LIBS;LABELS;LONG" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE ${A_LIBS} GTest::gmock GTest::gtest_main gk_warnings)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_precompile_headers(${name} REUSE_FROM gk_test_pch)
  # The precompiled header is C++; the C files some tests compile (the firmware's and the
  # calibration blob's C99 code) are built without it.
  foreach(src IN LISTS A_SOURCES)
    if(src MATCHES "\\.c$")
      set_source_files_properties(${src} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
    endif()
  endforeach()
  if(NOT A_LABELS)
    set(A_LABELS unit)
  endif()
  # Devices opened by tests load their stored calibration from GLOVEKIT_CONFIG_DIR: an empty
  # directory of the build tree, never the user's own (~/.config/glovekit).
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST TEST_LIST ${name}_TESTS
                       PROPERTIES ENVIRONMENT "GLOVEKIT_CONFIG_DIR=${CMAKE_BINARY_DIR}/test-config"
                       WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  # The labels are set by a script of our own that ctest runs after the discovered tests are
  # defined: gtest_discover_tests() flattens a list-valued property ("unit;api" became the label
  # "unit" and swallowed the properties after it, ENVIRONMENT included).
  set(labels_script ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
  file(WRITE ${labels_script}
       "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${A_LABELS}\")\nendif()\n")
  foreach(long IN LISTS A_LONG)
    file(APPEND ${labels_script}
         "list(FIND ${name}_TESTS \"${long}\" _gk_long)\nif(_gk_long EQUAL -1)\n  message(WARNING \"LONG test ${long} is not a test of ${name}\")\nelse()\n  set_tests_properties(${long} PROPERTIES COST 1000)\nendif()\n")
  endforeach()
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${labels_script})
  if("unit" IN_LIST A_LABELS)
    gk_unit_test_target(${name})
  endif()
endfunction()

# gk_unit_test_target(TARGET): TARGET is needed by a test labelled `unit`; the target gk_unit_tests
# (gk_finish_unit_tests()) builds them all, so that a sanitizer build compiles only what it runs.
function(gk_unit_test_target target)
  set_property(GLOBAL APPEND PROPERTY GK_UNIT_TEST_TARGETS ${target})
endfunction()

# gk_finish_unit_tests(): defines gk_unit_tests once every test is known.
function(gk_finish_unit_tests)
  get_property(targets GLOBAL PROPERTY GK_UNIT_TEST_TARGETS)
  add_custom_target(gk_unit_tests)
  add_dependencies(gk_unit_tests ${targets})
endfunction()

# gk_bench_sources(src... [LIBS lib...]): adds benchmark files to the one gk_bench program.
function(gk_bench_sources)
  cmake_parse_arguments(A "" "" "LIBS" ${ARGN})
  if(TARGET gk_bench)
    target_sources(gk_bench PRIVATE ${A_UNPARSED_ARGUMENTS})
    target_link_libraries(gk_bench PRIVATE ${A_LIBS})
  endif()
endfunction()
