# SPDX-License-Identifier: Apache-2.0
# The pipeline stages of DESIGN.md "Layout and data flow", in data-flow order. A stage may link only
# to the stages listed before it; gk_stage() refuses anything else at configure time, so the folder
# tree stays the data flow.
set(GK_STAGES util protocol transport calibration fusion skeleton gestures store sim device service update
  capi)

# Compile flags shared by every target of the project.
add_library(gk_warnings INTERFACE)
target_compile_options(gk_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:C,CXX>:-Wall -Wextra -Wshadow -Wconversion -Wno-sign-conversion>
  $<$<COMPILE_LANGUAGE:C>:-Wpedantic -Wstrict-prototypes>
  $<$<COMPILE_LANGUAGE:CXX>:-Wpedantic -Wnon-virtual-dtor>)
if(GK_WERROR)
  target_compile_options(gk_warnings INTERFACE -Werror)
endif()
# GCC 12 reports a false -Wrestrict inside libstdc++'s own basic_string code when it is inlined
# at -O2/-O3 (GCC bug 105329; still in 12.3, not in 13): every
# `":" + std::to_string(n)` in a Release build fails under -Werror. Off for GCC 12 only, C++ only;
# GCC 13+ and clang keep the warning.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_GREATER_EQUAL 12
   AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(gk_warnings INTERFACE $<$<COMPILE_LANGUAGE:CXX>:-Wno-restrict>)
endif()

# gk_stage(NAME SOURCES src... [DEPENDS stage...] [LIBS external...])
# Builds the static, position-independent library gk_NAME. Headers are included by stage path
# relative to sdk/src (`#include "fusion/qekf.hpp"`).
function(gk_stage name)
  cmake_parse_arguments(A "" "" "SOURCES;DEPENDS;LIBS" ${ARGN})
  list(FIND GK_STAGES ${name} self_index)
  if(self_index EQUAL -1)
    message(FATAL_ERROR "gk_stage: '${name}' is not a stage of GK_STAGES")
  endif()
  set(dep_targets)
  foreach(dep IN LISTS A_DEPENDS)
    list(FIND GK_STAGES ${dep} dep_index)
    if(dep_index EQUAL -1 OR NOT dep_index LESS self_index)
      message(FATAL_ERROR "gk_stage: stage '${name}' may not depend on '${dep}': "
                          "a stage links only to the stages before it (${GK_STAGES})")
    endif()
    list(APPEND dep_targets gk_${dep})
  endforeach()
  add_library(gk_${name} STATIC ${A_SOURCES})
  set_target_properties(gk_${name} PROPERTIES
    POSITION_INDEPENDENT_CODE ON
    C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_include_directories(gk_${name} PUBLIC
    ${PROJECT_SOURCE_DIR}/sdk/src ${PROJECT_SOURCE_DIR}/sdk/include)
  target_link_libraries(gk_${name} PUBLIC ${dep_targets} ${A_LIBS} PRIVATE gk_warnings)
  if(WIN32)
    # The stages are linked into glovekit.dll: their calls of gk_* functions (gk_segment_name,
    # ...) are calls inside the DLL, not through its import table (__declspec(dllimport)).
    target_compile_definitions(gk_${name} PRIVATE GK_BUILDING_LIBRARY)
  endif()
  # Not in the fuzz build: its targets compile a stage's decoder sources in (for the coverage
  # instrumentation) and link the stage too; a batch object pulled from the archive for another
  # symbol would define the decoder's functions a second time.
  if(NOT GK_FUZZ)
    gk_unity_build(gk_${name} NOT_WINDOWS)
  endif()
  set_property(GLOBAL APPEND PROPERTY GK_BUILT_STAGES ${name})
  # Its DEPENDS, for the include check (tests/checks/includes.py: a stage includes only these).
  set_property(GLOBAL PROPERTY GK_STAGE_DEPENDS_${name} ${A_DEPENDS})
endfunction()

# gk_unity_build(TARGET [NOT_WINDOWS]): compile TARGET as a unity build when GK_UNITY_BUILD is on
# (CMakeLists.txt says why), in batches of 8 files: on 2 cores the CLI's 24 files become 3 compiles,
# and an edit still recompiles only its batch. Names with internal linkage must then be unique
# across the target's files (a batch is one translation unit).
#
# NOT_WINDOWS: not in the mingw-w64 build (scripts/build-windows.sh). The stages', the C API's and
# the tests' batches have not been built there yet; <windows.h>, included by the *_win32.cpp files,
# defines macros (ERROR, DELETE, IN, ...) that would reach the files after it in a batch.
function(gk_unity_build target)
  cmake_parse_arguments(A "NOT_WINDOWS" "" "" ${ARGN})
  if(A_NOT_WINDOWS AND WIN32)
    return()
  endif()
  if(GK_UNITY_BUILD)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
  endif()
endfunction()
