# SPDX-License-Identifier: Apache-2.0
# Samples and tools consume only the public C API (or the header-only C++ wrapper over it).
foreach(dir IN ITEMS c cpp cli service openxr)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
# The desktop viewer; its CMakeLists.txt skips it with a STATUS message when GLFW, libepoxy or
# Dear ImGui are missing.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/viewer/CMakeLists.txt)
  add_subdirectory(viewer)
endif()
# VMC over OSC (samples/vmc): the sender library gk_vmc that the CLI and the service link.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/vmc/CMakeLists.txt)
  add_subdirectory(vmc)
endif()
