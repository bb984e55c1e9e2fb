# SPDX-License-Identifier: Apache-2.0
# gk_bench: the one Google Benchmark program. Each stage adds its files with gk_bench_sources().
# Figures are reported from `gk_bench --benchmark_format=json`.
if(GK_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(gk_bench bench_main.cpp)
  target_link_libraries(gk_bench PRIVATE benchmark::benchmark glovekit gk_warnings)
  target_include_directories(gk_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  # The program must at least start and list its benchmarks; figures are never asserted.
  add_test(NAME bench.lists COMMAND gk_bench --benchmark_list_tests=true)
  set_tests_properties(bench.lists PROPERTIES LABELS "bench")
endif()
