# SPDX-License-Identifier: Apache-2.0
# The OpenXR layer's tests (label openxr), added from bindings/openxr. Judges: Khronos' loader
# (libopenxr-loader1) and core validation layer (openxr-layer-corevalidation), stacked above the
# layer; the peer below it is a headless runtime that exists only here (test_runtime.cpp).
add_library(gk_openxr_test_runtime MODULE test_runtime.cpp)
set_target_properties(gk_openxr_test_runtime PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/openxr
  CXX_VISIBILITY_PRESET hidden)
target_include_directories(gk_openxr_test_runtime PRIVATE ${PROJECT_SOURCE_DIR}/bindings)
target_link_libraries(gk_openxr_test_runtime PRIVATE OpenXR::headers gk_warnings)
set(gk_xr_runtime_json ${CMAKE_BINARY_DIR}/openxr/gk_test_runtime.json)
file(GENERATE OUTPUT ${gk_xr_runtime_json} CONTENT "{
  \"file_format_version\": \"1.0.0\",
  \"runtime\": {
    \"name\": \"GloveKit headless test runtime\",
    \"library_path\": \"$<TARGET_FILE:gk_openxr_test_runtime>\"
  }
}
")

# Stores a pose calibration of sim:// for the tests (the layer then starts with calibrated gloves).
add_executable(gk_openxr_store_calibration store_calibration.cpp)
target_link_libraries(gk_openxr_store_calibration PRIVATE glovekit gk_warnings)

find_file(GK_XR_VALIDATION_JSON
  NAMES XrApiLayer_core_validation.${CMAKE_LIBRARY_ARCHITECTURE}.json XrApiLayer_core_validation.json
  PATHS /usr/share/openxr/1/api_layers/explicit.d NO_DEFAULT_PATH)
if(NOT GK_XR_VALIDATION_JSON)
  message(STATUS "tests/openxr: openxr-layer-corevalidation missing (scripts/setup.sh installs it); skipped")
  return()
endif()
get_filename_component(gk_xr_validation_dir ${GK_XR_VALIDATION_JSON} DIRECTORY)

find_package(Python3 COMPONENTS Interpreter REQUIRED)

# What every test's loader sees: the test runtime, our explicit manifest and Debian's layers.
# XDG_CONFIG_HOME/XDG_DATA_HOME point at the build tree so that no implicit layer of the user's
# home is loaded; the implicit-layer test puts ours there.
set(gk_xr_env
  "XR_RUNTIME_JSON=${gk_xr_runtime_json}"
  "XR_API_LAYER_PATH=${GK_XR_BUILD_EXPLICIT_DIR}:${gk_xr_validation_dir}"
  "XDG_CONFIG_HOME=${CMAKE_CURRENT_BINARY_DIR}/empty-xdg"
  "XDG_DATA_HOME=${CMAKE_CURRENT_BINARY_DIR}/empty-xdg"
  "XDG_CONFIG_DIRS=${CMAKE_CURRENT_BINARY_DIR}/empty-xdg"
  "XDG_DATA_DIRS=${CMAKE_CURRENT_BINARY_DIR}/empty-xdg"
  "GLOVEKIT_OPENXR_URI=sim://")

# The sample's tests: only where the samples are built (the fuzz preset builds none).
if(TARGET gk_openxr_hello)
  # The sample through the validation layer, which sits above ours (the first layer named is the
  # one nearest the application): every call the sample makes, hand tracking included, is judged.
  # run_session.py fails on any validation message and on a hand without poses.
  add_test(NAME openxr.sample_validated
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run_session.py
            --sample $<TARGET_FILE:gk_openxr_hello> --seconds 3
            --calibrate $<TARGET_FILE:gk_openxr_store_calibration>)
  set_tests_properties(openxr.sample_validated PROPERTIES LABELS openxr TIMEOUT 120
    ENVIRONMENT "${gk_xr_env};XR_ENABLE_API_LAYERS=XR_APILAYER_LUNARG_core_validation:XR_APILAYER_GLOVEKIT_hand_tracking")

  # The same session with the gloves in glovekitd (issue 22's default when it runs): the layer's
  # xrLocateHandJointsEXT answers at the display time from a service:// client's pose history.
  if(TARGET glovekitd)
    add_test(NAME openxr.sample_through_service
      COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run_session.py
              --sample $<TARGET_FILE:gk_openxr_hello> --seconds 2
              --calibrate $<TARGET_FILE:gk_openxr_store_calibration>
              --glovekitd $<TARGET_FILE:glovekitd>)
    set_tests_properties(openxr.sample_through_service PROPERTIES LABELS openxr TIMEOUT 120
      ENVIRONMENT "${gk_xr_env};XR_ENABLE_API_LAYERS=XR_APILAYER_LUNARG_core_validation:XR_APILAYER_GLOVEKIT_hand_tracking")
  endif()

  # The way a user turns it on: the implicit manifest and GLOVEKIT_OPENXR=1 (validation enabled
  # too, as issue 23 checks it).
  add_test(NAME openxr.sample_implicit
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run_session.py
            --sample $<TARGET_FILE:gk_openxr_hello> --seconds 2
            --calibrate $<TARGET_FILE:gk_openxr_store_calibration>)
  set_tests_properties(openxr.sample_implicit PROPERTIES LABELS openxr TIMEOUT 120
    ENVIRONMENT "${gk_xr_env};XDG_DATA_HOME=${GK_XR_BUILD_XDG_DIR};GLOVEKIT_OPENXR=1;XR_ENABLE_API_LAYERS=XR_APILAYER_LUNARG_core_validation")

  # docs/openxr.md's variables as an outsider reads them: the implicit manifest loads only when
  # GLOVEKIT_OPENXR is set, and GLOVEKIT_OPENXR_DISABLE keeps it out even then.
  foreach(case IN ITEMS unset disabled)
    set(gk_xr_case_env "${gk_xr_env};XDG_DATA_HOME=${GK_XR_BUILD_XDG_DIR}")
    if(case STREQUAL "disabled")
      set(gk_xr_case_env "${gk_xr_case_env};GLOVEKIT_OPENXR=1;GLOVEKIT_OPENXR_DISABLE=1")
    endif()
    add_test(NAME openxr.sample_implicit_${case} COMMAND gk_openxr_hello --seconds 1)
    set_tests_properties(openxr.sample_implicit_${case} PROPERTIES LABELS "openxr;docs" TIMEOUT 60
      ENVIRONMENT "${gk_xr_case_env}"
      PASS_REGULAR_EXPRESSION "no XR_EXT_hand_tracking here: enable the GloveKit layer")
  endforeach()

  # "With no glove the application keeps running: every call succeeds, and the hands are
  # inactive. The layer writes one line to stderr saying why (the message of gk_device_open)."
  add_test(NAME openxr.sample_without_a_glove COMMAND gk_openxr_hello --seconds 1)
  set_tests_properties(openxr.sample_without_a_glove PROPERTIES LABELS "openxr;docs" TIMEOUT 60
    ENVIRONMENT "${gk_xr_env};XR_ENABLE_API_LAYERS=XR_APILAYER_GLOVEKIT_hand_tracking;GLOVEKIT_OPENXR_URI=serial:///nonexistent/glove"
    PASS_REGULAR_EXPRESSION "right inactive.*no glove, hands inactive: gk_device_open\\(\"serial:///nonexistent/glove\"\\): [^\n]*does not exist|no glove, hands inactive: gk_device_open\\(\"serial:///nonexistent/glove\"\\): [^\n]*does not exist.*right inactive")

  # Without the layer the runtime has no hand tracking: the sample says so and exits 1.
  add_test(NAME openxr.sample_without_layer COMMAND gk_openxr_hello --seconds 1)
  set_tests_properties(openxr.sample_without_layer PROPERTIES LABELS openxr TIMEOUT 60
    ENVIRONMENT "${gk_xr_env}" WILL_FAIL FALSE
    PASS_REGULAR_EXPRESSION "no XR_EXT_hand_tracking here: enable the GloveKit layer")
endif()

# Where the tests' loader finds everything, compiled into the test program and the benchmark.
set(gk_xr_paths
  GK_XR_RUNTIME_JSON="${gk_xr_runtime_json}"
  GK_XR_EXPLICIT_DIR="${GK_XR_BUILD_EXPLICIT_DIR}"
  GK_XR_VALIDATION_DIR="${gk_xr_validation_dir}"
  GK_XR_EMPTY_DIR="${CMAKE_CURRENT_BINARY_DIR}/empty-xdg"
  GK_XR_CONFIG_DIR="${CMAKE_CURRENT_BINARY_DIR}/xr-config"
  GK_XR_STORE_CALIBRATION="$<TARGET_FILE:gk_openxr_store_calibration>")

# The layer as applications see it, through the loader (the counting allocator proves that
# xrLocateHandJointsEXT does not allocate).
gk_test(gk_openxr_tests
  SOURCES layer_test.cpp
  LIBS OpenXR::openxr_loader gk_test_alloc_counter
  LABELS "openxr")
target_include_directories(gk_openxr_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(gk_openxr_tests PRIVATE ${gk_xr_paths})
add_dependencies(gk_openxr_tests gk_openxr_layer gk_openxr_test_runtime gk_openxr_store_calibration)

# docs/openxr.md read as an outsider: the layer's joints against the C API's pose of a second
# sim:// device, placed by the documented anchor (label docs too; about 7 s).
gk_test(gk_openxr_docs_tests
  SOURCES docs_test.cpp
  LIBS OpenXR::openxr_loader glovekit
  LABELS "openxr;docs")
target_include_directories(gk_openxr_docs_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(gk_openxr_docs_tests PRIVATE ${gk_xr_paths})
add_dependencies(gk_openxr_docs_tests gk_openxr_layer gk_openxr_test_runtime
                 gk_openxr_store_calibration)

# xrLocateHandJointsEXT through the loader and the layer (the issue's target: <= 20 us per call
# per hand), in gk_bench.
if(TARGET gk_bench)
  gk_bench_sources(${CMAKE_CURRENT_SOURCE_DIR}/bm_openxr.cpp LIBS OpenXR::openxr_loader)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/bm_openxr.cpp TARGET_DIRECTORY gk_bench
    PROPERTIES COMPILE_DEFINITIONS "${gk_xr_paths}")
  add_dependencies(gk_bench gk_openxr_layer gk_openxr_test_runtime gk_openxr_store_calibration)
endif()
