# SPDX-License-Identifier: Apache-2.0
# util/files.hpp's tests are POSIX (FIFOs, sockets, modes, umask); files_win32.cpp is compiled by
# the Windows cross build.
if(WIN32)
  gk_test(gk_util_tests SOURCES clock_test.cpp log_test.cpp LIBS gk_util)
else()
  gk_test(gk_util_tests SOURCES clock_test.cpp log_test.cpp files_test.cpp LIBS gk_util)
endif()
