# SPDX-License-Identifier: Apache-2.0
# Tests in layers (STYLE.md practice 12): unit tests per stage, API tests against the shared
# library, and the project checks (header, symbols, docs, ABI, format, install consumers).
# The counting allocator of the programs that prove a path does not allocate (support/alloc_counter.hpp).
add_library(gk_test_alloc_counter OBJECT support/alloc_counter.cpp)
target_include_directories(gk_test_alloc_counter PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gk_test_alloc_counter PRIVATE gk_warnings)
# The BROAD recordings (real IMU data with optical ground truth): tests/eval's gk_eval_broad and
# tests/fusion's batch-versus-single test read them where they exist.
set(GK_BROAD_DIR "${PROJECT_SOURCE_DIR}/../shared/data/broad" CACHE PATH
    "Directory of the BROAD CSV recordings for the eval.broad test")
add_subdirectory(bench)
foreach(stage IN LISTS GK_STAGES)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${stage}/CMakeLists.txt)
    add_subdirectory(${stage})
  endif()
endforeach()
# After the stages: the fuzz targets compile their decoders' sources and link the stages.
add_subdirectory(fuzz)
add_subdirectory(api)
add_subdirectory(cli)
add_subdirectory(eval)
# VMC over OSC (tests/vmc): needs samples/vmc's gk_vmc.
add_subdirectory(vmc)
# The manual: its guides and, in headless Chromium, its HTML (label docs).
add_subdirectory(docs)
# The project checks inspect the Linux build (nm -D, abidiff, the .deb, the host compilers); the
# mingw cross build (scripts/build-windows.sh) has none of them.
if(NOT WIN32)
  add_subdirectory(checks)
endif()
