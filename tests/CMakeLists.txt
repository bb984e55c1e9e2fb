# Tests in layers (STYLE.md practice 12): unit tests per stage, API tests against the shared
# library, and the project checks (header, symbols, docs, ABI, format, install consumers).
add_subdirectory(bench)
foreach(stage IN LISTS GK_STAGES)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${stage}/CMakeLists.txt)
    add_subdirectory(${stage})
  endif()
endforeach()
add_subdirectory(api)
add_subdirectory(cli)
add_subdirectory(eval)
# The project checks inspect the Linux build (nm -D, abidiff, the .deb, the host compilers); the
# mingw cross build (scripts/build-windows.sh) has none of them.
if(NOT WIN32)
  add_subdirectory(checks)
endif()
