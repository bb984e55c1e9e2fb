# SPDX-License-Identifier: Apache-2.0
# mingw build: nlohmann-json from the host's nlohmann-json3-dev (header-only).
include(${CMAKE_CURRENT_LIST_DIR}/GkHostHeaders.cmake)
if(NOT TARGET nlohmann_json::nlohmann_json)
  gk_host_headers(_gk_json_include /usr/include/nlohmann)
  add_library(nlohmann_json::nlohmann_json INTERFACE IMPORTED)
  set_target_properties(nlohmann_json::nlohmann_json PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES ${_gk_json_include})
endif()
