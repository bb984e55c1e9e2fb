# SPDX-License-Identifier: Apache-2.0
find_package(fmt REQUIRED)
# gk_fmt: fmt compiled once (fmt.cpp says why), linked statically into libglovekit and the tools.
# Only the include directory is taken from fmt's package target, not its FMT_HEADER_ONLY.
get_target_property(_gk_fmt_include fmt::fmt-header-only INTERFACE_INCLUDE_DIRECTORIES)
add_library(gk_fmt STATIC fmt.cpp)
target_include_directories(gk_fmt SYSTEM PUBLIC ${_gk_fmt_include})
set_target_properties(gk_fmt PROPERTIES
  POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

# gk_files: the one way to write a file and to read outside data (files.hpp says how), linked
# statically into libglovekit's stages (through gk_util) and into the CLI and the viewer, as
# gk_fmt is. tests/checks/no_raw_writers.cmake fails on any writer outside it.
if(WIN32)
  set(_gk_files_platform files_win32.cpp)
else()
  set(_gk_files_platform files_posix.cpp)
endif()
# service_token.cpp: the service's per-user token file (docs/service-protocol.md "Token"), read by
# the SDK's service:// client and by glovekitd, which uses only the public API and gk_files.
add_library(gk_files STATIC files.cpp service_token.cpp ${_gk_files_platform})
target_include_directories(gk_files PUBLIC ${PROJECT_SOURCE_DIR}/sdk/src)
target_link_libraries(gk_files PUBLIC gk_fmt PRIVATE gk_warnings)
set_target_properties(gk_files PROPERTIES
  POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

gk_stage(util
  SOURCES log.cpp clock.cpp
  LIBS gk_fmt gk_files Threads::Threads)
