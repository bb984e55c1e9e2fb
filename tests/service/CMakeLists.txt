# The service:// client against a real glovekitd (label service): open, stream, two clients bit
# for bit, calibration + save + record through the service, absent service, token, restart.
if(TARGET glovekitd AND TARGET glovekit_cli AND NOT WIN32)
  gk_test(gk_service_client_tests
    SOURCES service_client_test.cpp
    LIBS glovekit Threads::Threads
    LABELS "service")
  target_compile_definitions(gk_service_client_tests PRIVATE
    GK_TEST_GLOVEKITD="$<TARGET_FILE:glovekitd>" GK_TEST_GLOVEKIT_CLI="$<TARGET_FILE:glovekit_cli>")
  add_dependencies(gk_service_client_tests glovekitd glovekit_cli)
endif()

gk_test(gk_service_client_uri_tests
  SOURCES service_client_uri_test.cpp
  LIBS gk_service
  LABELS "unit;service")
