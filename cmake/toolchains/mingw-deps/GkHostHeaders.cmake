# SPDX-License-Identifier: Apache-2.0
# Shared by the mingw-deps configs: gk_host_headers(<var> <dir>...) links each host header
# directory (e.g. /usr/include/fmt) into one include directory of the build tree and returns that
# directory in <var>. The mingw compiler then sees these libraries' headers and nothing else of
# /usr/include, whose C and POSIX headers are glibc's, not mingw's.
include_guard(GLOBAL)
function(gk_host_headers out_var)
  set(root ${CMAKE_BINARY_DIR}/mingw-host-include)
  file(MAKE_DIRECTORY ${root})
  foreach(dir IN LISTS ARGN)
    if(NOT IS_DIRECTORY ${dir})
      message(FATAL_ERROR "mingw build: host headers ${dir} are missing (bash scripts/setup.sh)")
    endif()
    get_filename_component(name ${dir} NAME)
    if(NOT EXISTS ${root}/${name})
      file(CREATE_LINK ${dir} ${root}/${name} SYMBOLIC)
    endif()
  endforeach()
  set(${out_var} ${root} PARENT_SCOPE)
endfunction()
