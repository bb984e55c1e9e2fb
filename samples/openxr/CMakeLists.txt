# SPDX-License-Identifier: Apache-2.0
# An OpenXR application that prints both hands through XR_EXT_hand_tracking: with the GloveKit
# layer (bindings/openxr) they are the gloves'. It links only Khronos' loader; its tests, with the
# core validation layer and a headless test runtime, are in tests/openxr.
find_package(OpenXR CONFIG QUIET)
if(NOT OpenXR_FOUND)
  message(STATUS "samples/openxr: libopenxr-dev missing (scripts/setup.sh installs it); skipped")
  return()
endif()
add_executable(gk_openxr_hello hello_hands.cpp)
target_link_libraries(gk_openxr_hello PRIVATE OpenXR::openxr_loader gk_warnings)
