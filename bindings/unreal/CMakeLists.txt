# SPDX-License-Identifier: Apache-2.0
# The Unreal Engine 5 plugin (GloveKit/). Unreal cannot be installed here, so what is built and
# tested is the plugin's engine-free part, which is where its logic lives: the frame conversion
# (GloveKitFrame.h), the skeleton from the C API and the pose conversion (GloveKitSkeleton.h),
# and the device stream the Live Link source runs (GloveKitStream.h). The engine files are checked
# against the C API's description (abi_test.cpp), and Build.cs is parsed by Mono's C# compiler.
# ctest label: unreal.
set(GK_UNREAL_PLUGIN_DIR ${CMAKE_CURRENT_SOURCE_DIR}/GloveKit)

# gk_unreal_stage: a copy of the plugin with the SDK in Source/ThirdParty/GloveKit, laid out as
# GloveKit.Build.cs looks for it, ready to drop into a project's Plugins/ folder (Linux x86-64;
# the Windows files are copied by hand, README.md).
if(NOT CMAKE_SYSTEM_NAME STREQUAL "Linux")
  return()
endif()
set(gk_stage_dir ${CMAKE_CURRENT_BINARY_DIR}/GloveKit)
set(gk_stage_third_party ${gk_stage_dir}/Source/ThirdParty/GloveKit)
set(gk_stage_lib ${gk_stage_third_party}/lib/Linux/x86_64-unknown-linux-gnu)
add_custom_target(gk_unreal_stage
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${gk_stage_dir}
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${GK_UNREAL_PLUGIN_DIR} ${gk_stage_dir}
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${PROJECT_SOURCE_DIR}/sdk/include
          ${gk_stage_third_party}/include
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gk_stage_lib}
  COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:glovekit>
          ${gk_stage_lib}/$<TARGET_SONAME_FILE_NAME:glovekit>
  COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:glovekit>
          ${gk_stage_lib}/$<TARGET_LINKER_FILE_NAME:glovekit>
  DEPENDS glovekit
  COMMENT "Staging the Unreal plugin with libglovekit into ${gk_stage_dir}"
  VERBATIM)

if(NOT GK_BUILD_TESTS)
  return()
endif()

set(GK_UNREAL_PUBLIC_DIR ${GK_UNREAL_PLUGIN_DIR}/Source/GloveKit/Public)
find_package(nlohmann_json 3.11 REQUIRED)

# Each engine-free header compiles on its own, twice (pragma once), warning-free, as C++17
# (Unreal 5.0-5.2 builds modules with it) and C++20 (5.3 and later), without exceptions (Unreal
# modules are built with -fno-exceptions by default); with this build's compiler here and with
# clang (Unreal's compiler on Linux) in the tests unreal.headers_clang_cxx*.
set(gk_unreal_headers GloveKitFrame.h GloveKitSkeleton.h GloveKitStream.h)
foreach(std 17 20)
  set(check_sources)
  foreach(header ${gk_unreal_headers})
    get_filename_component(stem ${header} NAME_WE)
    set(tu ${CMAKE_CURRENT_BINARY_DIR}/header_check/${stem}_cxx${std}.cpp)
    file(GENERATE OUTPUT ${tu} CONTENT "#include \"${header}\"\n#include \"${header}\"\n")
    list(APPEND check_sources ${tu})
  endforeach()
  add_library(gk_unreal_headers_cxx${std} OBJECT ${check_sources})
  target_include_directories(gk_unreal_headers_cxx${std} PRIVATE ${GK_UNREAL_PUBLIC_DIR}
                             ${PROJECT_SOURCE_DIR}/sdk/include)
  set_target_properties(gk_unreal_headers_cxx${std} PROPERTIES CXX_STANDARD ${std}
                        CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF)
  target_compile_options(gk_unreal_headers_cxx${std} PRIVATE -fno-exceptions)
  target_link_libraries(gk_unreal_headers_cxx${std} PRIVATE gk_warnings)
  if(GK_CLANG)
    # One translation unit of all three (each alone is the object library's job): seconds.
    set(all_tu ${CMAKE_CURRENT_BINARY_DIR}/header_check/all_cxx${std}.cpp)
    file(GENERATE OUTPUT ${all_tu} CONTENT "#include \"GloveKitStream.h\"\n")
    add_test(NAME unreal.headers_clang_cxx${std}
             COMMAND ${GK_CLANG} -x c++ -std=c++${std} -fno-exceptions -fsyntax-only -Wall -Wextra
                     -Wshadow -Wconversion -Wpedantic -Werror -I${GK_UNREAL_PUBLIC_DIR}
                     -I${PROJECT_SOURCE_DIR}/sdk/include ${all_tu})
    set_tests_properties(unreal.headers_clang_cxx${std} PROPERTIES LABELS "unreal")
  endif()
endforeach()

# The conversion alone: linked with neither Unreal nor libglovekit.
gk_test(gk_unreal_frame_tests
  SOURCES tests/frame_test.cpp
  LABELS "unreal")
target_include_directories(gk_unreal_frame_tests PRIVATE ${GK_UNREAL_PUBLIC_DIR})
add_dependencies(gk_unreal_frame_tests gk_unreal_headers_cxx17 gk_unreal_headers_cxx20)

# The skeleton, the live stream on sim:// and the checks against the C API's description, with
# the real libglovekit.so of this build.
gk_test(gk_unreal_tests
  SOURCES tests/skeleton_test.cpp tests/live_test.cpp tests/abi_test.cpp tests/stage_test.cpp
  LIBS glovekit nlohmann_json::nlohmann_json Threads::Threads ${CMAKE_DL_LIBS}
  LABELS "unreal")
target_include_directories(gk_unreal_tests PRIVATE ${GK_UNREAL_PUBLIC_DIR}
                           ${CMAKE_CURRENT_SOURCE_DIR}/tests)
target_compile_definitions(gk_unreal_tests PRIVATE
  GK_ABI_JSON_PATH="${GK_ABI_JSON}"
  GK_UNREAL_PLUGIN_DIR="${GK_UNREAL_PLUGIN_DIR}"
  GK_PUBLIC_HEADER="${PROJECT_SOURCE_DIR}/sdk/include/glovekit/glovekit.h"
  GK_UNREAL_STAGE_DIR="${CMAKE_CURRENT_BINARY_DIR}/GloveKit")
add_dependencies(gk_unreal_tests gk_abi_json gk_unreal_stage)

# Build.cs is C#: Mono's compiler parses it (the UnrealBuildTool types it uses exist only in
# the engine, so it cannot be compiled here).
find_program(GK_MCS mcs)
if(GK_MCS)
  add_test(NAME unreal.build_cs_parses
           COMMAND ${GK_MCS} --parse ${GK_UNREAL_PLUGIN_DIR}/Source/GloveKit/GloveKit.Build.cs)
  set_tests_properties(unreal.build_cs_parses PROPERTIES LABELS "unreal")
endif()

# Its own program: it replaces the global operator new to count allocations.
gk_test(gk_unreal_alloc_tests
  SOURCES tests/alloc_test.cpp
  LIBS glovekit gk_test_alloc_counter
  LABELS "unreal")
target_include_directories(gk_unreal_alloc_tests PRIVATE ${GK_UNREAL_PUBLIC_DIR})
