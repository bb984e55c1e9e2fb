# SPDX-License-Identifier: Apache-2.0
# The language bindings and engine plugins (issue 10). Every one of them is checked against one
# description of the C API, generated from the public headers at build time (abi/gk_abi.py):
# a header change that a binding misses fails that binding's tests.
# The OpenXR API layer needs neither Python nor clang (bindings/openxr, docs/openxr.md).

find_package(Python3 COMPONENTS Interpreter)
find_program(GK_CLANG NAMES clang-14 clang)
if(NOT Python3_Interpreter_FOUND OR NOT GK_CLANG)
  message(STATUS "bindings: python3 or clang missing (scripts/setup.sh installs them); skipped")
  return()
endif()

set(GK_ABI_JSON ${CMAKE_CURRENT_BINARY_DIR}/glovekit-abi.json CACHE INTERNAL
    "The C API's description that the bindings are checked against")
file(GLOB gk_public_headers CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/sdk/include/glovekit/*.h)
add_custom_command(
  OUTPUT ${GK_ABI_JSON}
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/abi/gk_abi.py
          --include ${PROJECT_SOURCE_DIR}/sdk/include --out ${GK_ABI_JSON}
          --cc ${CMAKE_C_COMPILER} --clang ${GK_CLANG}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/abi/gk_abi.py ${gk_public_headers}
  COMMENT "Describing the C API for the bindings (glovekit-abi.json)"
  VERBATIM)
add_custom_target(gk_abi_json ALL DEPENDS ${GK_ABI_JSON})

# One subdirectory per binding; each registers its tests with its own ctest label.
add_subdirectory(csharp)
add_subdirectory(python)
add_subdirectory(unreal)
