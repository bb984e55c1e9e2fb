# SPDX-License-Identifier: Apache-2.0
gk_test(gk_fusion_tests
  SOURCES qekf_test.cpp qekf_gap_test.cpp qekf_covariance_test.cpp madgwick_test.cpp imu_csv_test.cpp
  LIBS gk_fusion)
target_include_directories(gk_fusion_tests PRIVATE ${PROJECT_SOURCE_DIR}/samples)
# Separate program: it replaces the global operator new to count allocations.
gk_test(gk_fusion_alloc_tests SOURCES alloc_test.cpp LIBS gk_fusion gk_test_alloc_counter)
# The batch against the single filter (fusion/qekf_batch.hpp): BROAD (skipped without the data),
# the simulator with its sensor errors and a magnet, and the batch's polynomials.
gk_test(gk_fusion_batch_tests SOURCES qekf_batch_test.cpp LIBS gk_fusion gk_sim gk_calibration)
target_include_directories(gk_fusion_batch_tests PRIVATE ${PROJECT_SOURCE_DIR}/samples)
target_compile_definitions(gk_fusion_batch_tests PRIVATE GK_BROAD_DIR="${GK_BROAD_DIR}")
gk_bench_sources(bm_fusion.cpp bm_madgwick_reference.cpp LIBS gk_fusion)
