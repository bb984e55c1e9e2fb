# SPDX-License-Identifier: Apache-2.0
# glovekitd, the GloveKit service (docs/service.md). A tool: the public C API only, plus the one
# service protocol codec (sdk/src/protocol/gk_service_proto.h), like the firmware uses the glove
# protocol's. Linux (epoll, signalfd, SO_PEERCRED).
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  find_package(CLI11 REQUIRED)
  find_package(Threads REQUIRED)
  add_executable(glovekitd main.cpp server.cpp requests.cpp wire.cpp out_queue.cpp sockets.cpp
                         log.cpp pose_motion.cpp)
  target_include_directories(glovekitd PRIVATE ${PROJECT_SOURCE_DIR}/samples)
  target_link_libraries(glovekitd PRIVATE glovekit gk_protocol CLI11::CLI11 gk_fmt gk_files Threads::Threads
                                          $<TARGET_NAME_IF_EXISTS:gk_vmc>
                                          gk_warnings)
endif()
