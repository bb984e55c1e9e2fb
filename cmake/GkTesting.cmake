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
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "${A_LABELS}"
                       ENVIRONMENT "GLOVEKIT_CONFIG_DIR=${CMAKE_BINARY_DIR}/test-config"
                       WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endfunction()

# gk_bench_sources(src... [LIBS lib...]): adds benchmark files to the one gk_bench program.
function(gk_bench_sources)
  cmake_parse_arguments(A "" "" "LIBS" ${ARGN})
  if(TARGET gk_bench)
    target_sources(gk_bench PRIVATE ${A_UNPARSED_ARGUMENTS})
    target_link_libraries(gk_bench PRIVATE ${A_LIBS})
  endif()
endfunction()
