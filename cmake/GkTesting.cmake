include(GoogleTest)

# gk_test(NAME SOURCES src... [LIBS lib...] [LABELS label...])
# A googletest executable registered with ctest; tests are discovered when ctest runs, so sanitizer
# builds do not execute them at build time.
function(gk_test name)
  cmake_parse_arguments(A "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE ${A_LIBS} GTest::gmock GTest::gtest_main gk_warnings)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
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
