# SPDX-License-Identifier: Apache-2.0
# The calibration store: record validation, JSON round trip and strict decoding, paths, atomic
# save. The kill tests run gk_store_save_child, a small program that saves records until it is
# killed (or _exit()s at a chosen step through the fault hook).
add_executable(gk_store_save_child store_save_child.cpp test_records.cpp)
target_link_libraries(gk_store_save_child PRIVATE gk_store gk_warnings)
target_include_directories(gk_store_save_child PRIVATE ${PROJECT_SOURCE_DIR}/tests)

gk_test(gk_store_tests
  SOURCES record_json_test.cpp bad_file_test.cpp store_test.cpp paths_test.cpp kill_test.cpp
          fuzz_smoke_test.cpp fuzz_calibration_json.cpp test_records.cpp calibration_blob_test.cpp
          calib_blob_c_test.cpp hostile_json_test.cpp body_json_test.cpp
  LIBS gk_store)
target_compile_definitions(gk_store_tests
  PRIVATE GK_STORE_SAVE_CHILD="$<TARGET_FILE:gk_store_save_child>"
          GK_STORE_FUZZ_CORPUS="${CMAKE_CURRENT_SOURCE_DIR}/fuzz_corpus")
add_dependencies(gk_store_tests gk_store_save_child)

# libFuzzer target over the same entry; the decoder's sources are compiled into the target so
# that they carry the coverage instrumentation. Its short ctest run (label fuzz) is defined with
# the others in tests/fuzz/CMakeLists.txt.
if(GK_FUZZ)
  find_package(nlohmann_json 3.11 REQUIRED)
  set(_gk_store_src ${PROJECT_SOURCE_DIR}/sdk/src/store)
  add_executable(gk_store_fuzz fuzz_calibration_json.cpp ${_gk_store_src}/calibration_json.cpp
    ${_gk_store_src}/calibration_json_write.cpp
    ${_gk_store_src}/calibration_record.cpp ${_gk_store_src}/store_error.cpp)
  target_compile_definitions(gk_store_fuzz PRIVATE GK_FUZZ_MAIN)
  target_compile_options(gk_store_fuzz PRIVATE -fsanitize=fuzzer)
  target_link_options(gk_store_fuzz PRIVATE -fsanitize=fuzzer)
  target_link_libraries(gk_store_fuzz PRIVATE gk_calibration gk_skeleton gk_protocol
                        nlohmann_json::nlohmann_json gk_warnings)
  target_include_directories(gk_store_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/tests)
endif()

gk_bench_sources(bm_store.cpp test_records.cpp LIBS gk_store)
