find_package(fmt REQUIRED)
# gk_fmt: fmt compiled once (fmt.cpp says why), linked statically into libglovekit and the tools.
# Only the include directory is taken from fmt's package target, not its FMT_HEADER_ONLY.
get_target_property(_gk_fmt_include fmt::fmt-header-only INTERFACE_INCLUDE_DIRECTORIES)
add_library(gk_fmt STATIC fmt.cpp)
target_include_directories(gk_fmt SYSTEM PUBLIC ${_gk_fmt_include})
set_target_properties(gk_fmt PROPERTIES
  POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

gk_stage(util
  SOURCES log.cpp clock.cpp
  LIBS gk_fmt Threads::Threads)
