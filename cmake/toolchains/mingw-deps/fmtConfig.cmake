# SPDX-License-Identifier: Apache-2.0
# mingw build: fmt from the host's libfmt-dev; sdk/src/util/CMakeLists.txt compiles it once (gk_fmt)
# from this target's include directory (no mingw libfmt exists).
include(${CMAKE_CURRENT_LIST_DIR}/GkHostHeaders.cmake)
if(NOT TARGET fmt::fmt-header-only)
  gk_host_headers(_gk_fmt_include /usr/include/fmt)
  add_library(fmt::fmt-header-only INTERFACE IMPORTED)
  set_target_properties(fmt::fmt-header-only PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES ${_gk_fmt_include} INTERFACE_COMPILE_DEFINITIONS FMT_HEADER_ONLY=1)
endif()
