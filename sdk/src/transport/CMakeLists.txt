# serial://: one backend file per platform (serial_posix.cpp: termios on Linux and macOS).
if(NOT WIN32)
  set(GK_SERIAL_BACKEND serial_posix.cpp)
endif()
gk_stage(transport
  SOURCES gkrec.cpp replay_stream.cpp ${GK_SERIAL_BACKEND}
  DEPENDS util protocol)
