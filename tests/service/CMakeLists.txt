# SPDX-License-Identifier: Apache-2.0
# The service (label service), added by the `service` stage's place in GK_STAGES.
# Server side (samples/service, glovekitd): real service processes, real sockets, clients written
# on the service protocol codec (service_harness.*, also used by the service bench).
if(TARGET glovekitd)
  add_library(gk_service_harness STATIC service_harness.cpp)
  target_include_directories(gk_service_harness PUBLIC ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(gk_service_harness PUBLIC glovekit gk_protocol PRIVATE gk_warnings)
  gk_test(gk_service_server_tests SOURCES server_test.cpp
          LIBS gk_service_harness gk_files LABELS service)
  target_compile_definitions(gk_service_server_tests
                             PRIVATE GK_GLOVEKITD_PATH="$<TARGET_FILE:glovekitd>")
  add_dependencies(gk_service_server_tests glovekitd)
  # Figures against issue 22's targets (docs/service.md "Figures"); prints, asserts nothing, so
  # not a ctest: gk_service_bench [--seconds S].
  add_executable(gk_service_bench service_bench.cpp)
  target_link_libraries(gk_service_bench PRIVATE gk_service_harness Threads::Threads gk_warnings)
  target_compile_definitions(gk_service_bench PRIVATE GK_GLOVEKITD_PATH="$<TARGET_FILE:glovekitd>")
  add_dependencies(gk_service_bench glovekitd)
endif()

# The service:// client against a real glovekitd (label service): open, stream, two clients bit
# for bit, calibration + save + record through the service, absent service, token, restart, and
# the keepalive (a hung service, a silent live one).
if(TARGET glovekitd AND TARGET glovekit_cli AND NOT WIN32)
  gk_test(gk_service_client_tests
    SOURCES service_client_test.cpp service_keepalive_test.cpp service_pose_at_test.cpp
    LIBS glovekit gk_protocol Threads::Threads
    LABELS "service")
  target_compile_definitions(gk_service_client_tests PRIVATE
    GK_TEST_GLOVEKITD="$<TARGET_FILE:glovekitd>" GK_TEST_GLOVEKIT_CLI="$<TARGET_FILE:glovekit_cli>")
  add_dependencies(gk_service_client_tests glovekitd glovekit_cli)
endif()

# The shared ring of the protocol's minor 1 (gk_service_proto_ring.h): writer, reader, wrap, a
# lapped reader, the futex wake, the memfd checks, and hostile memory.
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  gk_test(gk_service_ring_tests
    SOURCES service_ring_test.cpp
    LIBS gk_protocol Threads::Threads
    LABELS "unit;service")
endif()

gk_test(gk_service_client_uri_tests
  SOURCES service_client_uri_test.cpp
  LIBS gk_service
  LABELS "unit;service")

# glovekitd's per-client queue (samples/service/out_queue.*: what one sendmsg() gets), its
# peer check (sockets.cpp, SO_PEERCRED; as root also with a client running as nobody) and the
# POSE motion read back from an in-process engine's pose history (pose_motion.*), alone.
if(TARGET glovekitd)
  gk_test(gk_glovekitd_unit_tests
    SOURCES out_queue_test.cpp peer_test.cpp pose_motion_test.cpp
            ${PROJECT_SOURCE_DIR}/samples/service/out_queue.cpp
            ${PROJECT_SOURCE_DIR}/samples/service/sockets.cpp
            ${PROJECT_SOURCE_DIR}/samples/service/pose_motion.cpp
    LIBS glovekit gk_protocol gk_fmt
    LABELS "unit;service")
  target_include_directories(gk_glovekitd_unit_tests PRIVATE ${PROJECT_SOURCE_DIR}/samples)
  # The same read() timed per pose inside the pose callback (docs/service.md "Figures"). Only
  # these two files see samples/ (its service/client.hpp would shadow the SDK's in the others).
  if(TARGET gk_bench)
    set(gk_motion_bench_sources ${CMAKE_CURRENT_SOURCE_DIR}/bm_pose_motion.cpp
                                ${PROJECT_SOURCE_DIR}/samples/service/pose_motion.cpp)
    gk_bench_sources(${gk_motion_bench_sources} LIBS gk_protocol)
    set_source_files_properties(${gk_motion_bench_sources} TARGET_DIRECTORY gk_bench
      PROPERTIES INCLUDE_DIRECTORIES "${PROJECT_SOURCE_DIR}/samples;${PROJECT_SOURCE_DIR}/tests")
  endif()
endif()
