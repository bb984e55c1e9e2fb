# SPDX-License-Identifier: Apache-2.0
# libglovekit: the only exported code. Links every stage that exists into one shared library whose
# dynamic symbol table is exactly the gk_* functions (hidden visibility plus a version script).
get_property(_gk_built GLOBAL PROPERTY GK_BUILT_STAGES)
set(_gk_stage_libs)
foreach(stage IN LISTS _gk_built)
  list(APPEND _gk_stage_libs gk_${stage})
endforeach()

add_library(glovekit SHARED library.cpp device.cpp names.cpp pose.cpp pose_angles.cpp pose_at.cpp sim.cpp filter.cpp
  service_device.cpp service_poses.cpp gestures.cpp
  storage.cpp
  $<$<NOT:$<PLATFORM_ID:Windows>>:firmware.cpp>)
add_library(GloveKit::glovekit ALIAS glovekit)
gk_unity_build(glovekit NOT_WINDOWS)
# The engine's frame and pose as gk_frame / gk_hand_pose: the one place they are translated.
target_sources(glovekit PRIVATE convert.cpp)
target_compile_definitions(glovekit PRIVATE GK_BUILDING_LIBRARY)
target_include_directories(glovekit
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/sdk/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR}/sdk/src)
target_link_libraries(glovekit PRIVATE ${_gk_stage_libs} gk_warnings)
# Full debug info on the exported code in the builds that have any: abidw reads the public types
# from it (tests/checks/abi.cmake). The presets give the rest line tables only (-g1), which is
# enough for stack traces and profiles and saves a third of the build (Eigen's templates). Not in
# the sanitizer builds: they run no ABI check (label checks), and a stack trace needs line tables.
if(NOT MSVC AND NOT GK_SANITIZE)
  target_compile_options(glovekit PRIVATE $<$<CONFIG:RelWithDebInfo,Debug>:-g>)
endif()
set_target_properties(glovekit PROPERTIES
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/glovekit.map)
if(WIN32)
  # glovekit.dll (no "lib" prefix, as Windows libraries are named) beside libglovekit.dll.a; its
  # exports are the GK_API functions, which the header marks __declspec(dllexport) here.
  set_target_properties(glovekit PROPERTIES PREFIX "" IMPORT_PREFIX "lib")
else()
  # -z nodelete: dlclose() never unmaps the library. A discovery probe stuck in a driver's open()
  # may outlive gk_shutdown's bounded wait (device/discover.cpp); its code must stay mapped.
  target_link_options(glovekit PRIVATE
    "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/glovekit.map" "LINKER:-z,nodelete")
  # --no-undefined: every symbol resolved at link time. Not under clang's sanitizers: clang links
  # their runtime into the executable only, so the library's __asan_*/__ubsan_* references are
  # resolved when a sanitized program loads it (GCC links the shared runtime into the library).
  if(NOT (GK_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang"))
    target_link_options(glovekit PRIVATE "LINKER:--no-undefined")
  endif()
endif()
