# SPDX-License-Identifier: Apache-2.0
# serial://: one backend file per platform (serial_posix.cpp: termios on Linux and macOS;
# serial_win32.cpp: COM ports) beside what they share (serial_common.cpp).
if(WIN32)
  set(GK_SERIAL_BACKEND serial_common.cpp serial_win32.cpp)
else()
  set(GK_SERIAL_BACKEND serial_common.cpp serial_posix.cpp)
endif()
# hid://: the report stream (hid_stream.cpp, portable) and its hidapi backend (hid_hidapi.cpp):
# hidapi's hidraw library on Linux, required there; elsewhere used when pkg-config finds it
# (hidapi is not packaged for mingw-w64: that build has no hid://, and says so when asked).
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  pkg_check_modules(HIDAPI REQUIRED IMPORTED_TARGET hidapi-hidraw)
else()
  pkg_check_modules(HIDAPI IMPORTED_TARGET hidapi)
endif()
if(HIDAPI_FOUND)
  set(GK_HID_BACKEND hid_hidapi.cpp)
  set(GK_HID_LIBS PkgConfig::HIDAPI)
endif()
gk_stage(transport
  SOURCES gkrec.cpp replay_stream.cpp fault_stream.cpp ${GK_SERIAL_BACKEND} hid_stream.cpp ${GK_HID_BACKEND}
  DEPENDS util protocol
  LIBS ${GK_HID_LIBS})
if(HIDAPI_FOUND)
  target_compile_definitions(gk_transport PRIVATE GK_HAVE_HIDAPI)
endif()
