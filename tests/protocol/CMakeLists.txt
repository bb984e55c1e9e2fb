# SPDX-License-Identifier: Apache-2.0
# Tests of the wire protocol stage (docs/protocol.md). C++ test code calling the C API.
gk_test(gk_protocol_tests
  SOURCES codec_test.cpp decoder_test.cpp golden_test.cpp fuzz_smoke_test.cpp fuzz_decoder.c
          device_info_ext_test.cpp sensor_units_test.cpp
  LIBS gk_protocol)

# The library references no allocator, no I/O, no libc beyond mem* (the firmware has none).
add_test(NAME protocol.no_heap
  COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DLIB=$<TARGET_FILE:gk_protocol>
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_no_heap.cmake)
set_tests_properties(protocol.no_heap PROPERTIES LABELS unit)

# Regenerates the committed seed corpus (see make_corpus.cpp); not run by ctest.
add_executable(gk_protocol_make_corpus make_corpus.cpp)
target_link_libraries(gk_protocol_make_corpus PRIVATE gk_protocol gk_warnings)
target_include_directories(gk_protocol_make_corpus PRIVATE ${PROJECT_SOURCE_DIR}/tests)

gk_bench_sources(bm_protocol.cpp bm_service_proto.cpp LIBS gk_protocol)

# libFuzzer target over the same entry function; its short ctest run (label fuzz) and the
# aggregate target gk_fuzz_targets are defined with the others in tests/fuzz/CMakeLists.txt.
if(GK_FUZZ)
  # The protocol sources are compiled into the target itself so that they carry libFuzzer's
  # coverage instrumentation (gk_protocol, shared with the other tests, does not).
  set(_gk_proto_src ${PROJECT_SOURCE_DIR}/sdk/src/protocol)
  add_executable(gk_protocol_fuzz fuzz_decoder.c
    ${_gk_proto_src}/gk_protocol.c ${_gk_proto_src}/gk_crc32c.c ${_gk_proto_src}/gk_decoder.c)
  target_compile_definitions(gk_protocol_fuzz PRIVATE GK_FUZZ_MAIN)
  target_compile_options(gk_protocol_fuzz PRIVATE -fsanitize=fuzzer)
  target_link_options(gk_protocol_fuzz PRIVATE -fsanitize=fuzzer)
  target_link_libraries(gk_protocol_fuzz PRIVATE gk_warnings)
  target_include_directories(gk_protocol_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/tests
                             ${PROJECT_SOURCE_DIR}/sdk/src)
endif()

# The service protocol (docs/service-protocol.md): the codec and the token file. gk_store only
# for the test that the token lives in the calibration store's configuration directory.
gk_test(gk_service_proto_tests
  SOURCES service_proto_test.cpp service_token_test.cpp
  LIBS gk_protocol gk_files gk_store)
