# SPDX-License-Identifier: Apache-2.0
# The service:// client: glovekitd's protocol spoken over a Unix or TCP socket, the public structs
# handed to capi/. It needs no engine internals (sdk/src/device): the service runs the engine.
if(WIN32)
  set(_gk_service_socket socket_win32.cpp)
else()
  set(_gk_service_socket socket_posix.cpp)
endif()
gk_stage(service
  SOURCES auto_uri.cpp client.cpp client_wire.cpp service_uri.cpp ${_gk_service_socket}
  DEPENDS util protocol
  LIBS $<$<PLATFORM_ID:Windows>:ws2_32>)
# Its own object in a unity build (cmake/GkStage.cmake gk_unity_build): gk_service_client_uri_tests
# links service_uri.cpp alone from this archive; in one object with client.cpp it would also pull
# in the client's call of gk_result_string, which only libglovekit defines.
set_source_files_properties(service_uri.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
