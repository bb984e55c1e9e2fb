# SPDX-License-Identifier: Apache-2.0
# A consumer of the *installed* GloveKit CMake package, as a user's project would be. Built by the
# ctest install.consumers (tests/checks/install_consumers.cmake) with CMAKE_PREFIX_PATH set to a
# temporary install prefix and nothing else; never part of the GloveKit build itself.
cmake_minimum_required(VERSION 3.25)
project(GloveKitCMakeConsumer LANGUAGES CXX)

set(GK_EXPECTED_VERSION "" CACHE STRING "Version that the installed package must report")
set(GK_EXPECTED_PREFIX "" CACHE PATH "Prefix the package must be found in")

find_package(GloveKit ${GK_EXPECTED_VERSION} CONFIG REQUIRED)

# Found in the prefix, not in a build tree or the system.
cmake_path(IS_PREFIX GK_EXPECTED_PREFIX "${GloveKit_DIR}" NORMALIZE _gk_in_prefix)
if(NOT _gk_in_prefix)
  message(FATAL_ERROR "GloveKit found in ${GloveKit_DIR}, not under ${GK_EXPECTED_PREFIX}")
endif()
if(NOT GloveKit_VERSION VERSION_EQUAL GK_EXPECTED_VERSION)
  message(FATAL_ERROR "GloveKit_VERSION is ${GloveKit_VERSION}, expected ${GK_EXPECTED_VERSION}")
endif()
if(NOT TARGET GloveKit::glovekit)
  message(FATAL_ERROR "the GloveKit package defines no GloveKit::glovekit target")
endif()
message(STATUS "GloveKit ${GloveKit_VERSION} from ${GloveKit_DIR}")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
add_executable(gk_cmake_consumer main.cpp)
target_compile_options(gk_cmake_consumer PRIVATE -Wall -Wextra -Wpedantic -Werror)
target_compile_definitions(gk_cmake_consumer PRIVATE
  GK_EXPECTED_VERSION_STRING="${GK_EXPECTED_VERSION}")
target_link_libraries(gk_cmake_consumer PRIVATE GloveKit::glovekit)
