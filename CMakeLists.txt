# SPDX-License-Identifier: Apache-2.0
cmake_minimum_required(VERSION 3.25)

# The version has one home, the public header; CMake reads it from there, and reads it again
# when the header changes (a version bump then renames the library and its package files).
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS sdk/include/glovekit/glovekit.h)
file(STRINGS sdk/include/glovekit/glovekit.h _gk_version_lines REGEX "^#define GK_VERSION_(MAJOR|MINOR|PATCH) ")
foreach(_line IN LISTS _gk_version_lines)
  string(REGEX MATCH "GK_VERSION_(MAJOR|MINOR|PATCH) +([0-9]+)" _ "${_line}")
  set(_gk_${CMAKE_MATCH_1} ${CMAKE_MATCH_2})
endforeach()

project(GloveKit
  VERSION ${_gk_MAJOR}.${_gk_MINOR}.${_gk_PATCH}
  DESCRIPTION "Motion-capture glove SDK: IMU calibration, EKF fusion, arm-hand skeleton"
  HOMEPAGE_URL "https://glovekit.org"
  LANGUAGES C CXX)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(GK_WERROR "Treat warnings as errors" ON)
option(GK_BUILD_TESTS "Build the tests" ON)
option(GK_BUILD_BENCH "Build the gk_bench benchmark program" ON)
option(GK_BUILD_SAMPLES "Build the samples and the glovekit CLI" ON)
option(GK_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(GK_BUILD_BINDINGS "Build and test the language bindings (bindings/)" ON)
option(GK_BUILD_OPENXR_LAYER "Build the OpenXR API layer (bindings/openxr; needs libopenxr-dev)" ON)
# Unity build of the targets that call gk_unity_build() (cmake/GkStage.cmake): each one's sources
# compiled in batches (CMake's UNITY_BUILD), so the headers every file includes (CLI11, fmt,
# nlohmann/json, Eigen) are parsed once a batch instead of once a file. scripts/test.sh turns it on
# (GK_UNITY_BUILD=1 in the environment) for every build CI makes; a developer's build keeps one
# object per file, so an edit recompiles one file.
if(DEFINED ENV{GK_UNITY_BUILD} AND "$ENV{GK_UNITY_BUILD}")
  set(_gk_unity_default ON)
else()
  set(_gk_unity_default OFF)
endif()
option(GK_UNITY_BUILD "Compile the big targets' sources in batches (CMake unity build)"
       ${_gk_unity_default})
set(GK_SANITIZE "" CACHE STRING "Sanitizers for every target: address,undefined | thread | empty")

if(GK_SANITIZE)
  # -O1: the sanitizers' usual level. Unoptimised Eigen is some 30 times slower, which made the
  # numerical tests the bulk of CI time; -O1 keeps every check and the stack traces readable.
  # (The allocation-counting tests share one out-of-line allocator, tests/support/alloc_counter.cpp,
  # so that GCC 12 does not inline it and report a false -Wmismatched-new-delete.)
  add_compile_options(-fsanitize=${GK_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all
                      -O1)
  add_link_options(-fsanitize=${GK_SANITIZE})
  # A C program (samples/c) loads the C++ library: clang links the C++ half of UBSan's runtime
  # (vptr and function-type checks) into C++ programs only, unless told.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND GK_SANITIZE MATCHES "undefined")
    # That runtime needs libstdc++, which a C program's link does not name by itself.
    add_link_options(-fsanitize-link-c++-runtime $<$<LINK_LANGUAGE:C>:-lstdc++>)
  endif()
endif()

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(GkStage)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)

add_subdirectory(sdk)

# Before the samples: they register their own smoke tests (sample.c, sample.cpp).
if(GK_BUILD_TESTS)
  enable_testing()
endif()

if(GK_BUILD_SAMPLES)
  add_subdirectory(samples)
endif()

if(GK_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GkTesting)
  add_subdirectory(tests)
  gk_finish_unit_tests()
endif()

if(GK_BUILD_BINDINGS AND NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(bindings)
endif()
# The OpenXR layer is a product of its own (the package openxr-layer-glovekit), so the release
# preset builds it although it builds no language binding.
if(GK_BUILD_OPENXR_LAYER AND NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(bindings/openxr)
endif()

if(NOT PROJECT_IS_TOP_LEVEL)
  return()
endif()
include(GkPackaging)
