# SPDX-License-Identifier: Apache-2.0
# mingw build: CLI11 from the host's libcli11-dev (header-only).
include(${CMAKE_CURRENT_LIST_DIR}/GkHostHeaders.cmake)
if(NOT TARGET CLI11::CLI11)
  gk_host_headers(_gk_cli11_include /usr/include/CLI)
  add_library(CLI11::CLI11 INTERFACE IMPORTED)
  set_target_properties(CLI11::CLI11 PROPERTIES INTERFACE_INCLUDE_DIRECTORIES ${_gk_cli11_include})
endif()
