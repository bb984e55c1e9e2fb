# SPDX-License-Identifier: Apache-2.0
# One folder per pipeline stage, added in data-flow order (cmake/GkStage.cmake enforces the order).
foreach(stage IN LISTS GK_STAGES)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/${stage}/CMakeLists.txt)
    add_subdirectory(src/${stage})
  endif()
endforeach()
