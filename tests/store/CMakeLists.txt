# The calibration store: record validation, JSON round trip and strict decoding, paths, atomic
# save. The kill tests run gk_store_save_child, a small program that saves records until it is
# killed (or _exit()s at a chosen step through the fault hook).
add_executable(gk_store_save_child store_save_child.cpp test_records.cpp)
target_link_libraries(gk_store_save_child PRIVATE gk_store gk_warnings)
target_include_directories(gk_store_save_child PRIVATE ${PROJECT_SOURCE_DIR}/tests)

gk_test(gk_store_tests
  SOURCES record_json_test.cpp bad_file_test.cpp store_test.cpp paths_test.cpp kill_test.cpp
          test_records.cpp
  LIBS gk_store)
target_compile_definitions(gk_store_tests
  PRIVATE GK_STORE_SAVE_CHILD="$<TARGET_FILE:gk_store_save_child>")
add_dependencies(gk_store_tests gk_store_save_child)
