# SPDX-License-Identifier: Apache-2.0
# mingw build: googletest and googlemock compiled from the host's sources (Debian's googletest
# package, /usr/src/googletest) with the cross compiler, as part of this build. Its CMake project
# defines GTest::gtest, GTest::gtest_main, GTest::gmock and GTest::gmock_main like the installed
# package. Only the programs that link them build them (EXCLUDE_FROM_ALL).
if(NOT TARGET GTest::gtest)
  if(NOT EXISTS /usr/src/googletest/CMakeLists.txt)
    message(FATAL_ERROR "mingw build: /usr/src/googletest is missing (apt-get install googletest)")
  endif()
  set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
  set(BUILD_GMOCK ON CACHE BOOL "" FORCE)
  add_subdirectory(/usr/src/googletest ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
endif()
