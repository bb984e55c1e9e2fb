# The service:// client against a real glovekitd (label service): open, stream, two clients bit
# for bit, calibration + save + record through the service, absent service, token, restart.
if(TARGET glovekitd AND NOT WIN32)
  gk_test(gk_service_client_tests
    SOURCES service_client_test.cpp
    LIBS glovekit Threads::Threads
    LABELS "service")
  target_compile_definitions(gk_service_client_tests PRIVATE
    GK_TEST_GLOVEKITD="$<TARGET_FILE:glovekitd>")
  add_dependencies(gk_service_client_tests glovekitd)
endif()
