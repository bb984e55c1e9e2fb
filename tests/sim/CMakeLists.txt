# SPDX-License-Identifier: Apache-2.0
gk_test(gk_sim_tests SOURCES motion_test.cpp imu_test.cpp LIBS gk_sim)
gk_test(gk_sim_stream_tests SOURCES stream_test.cpp LIBS gk_sim Threads::Threads gk_test_alloc_counter LABELS "unit;tsan"
        LONG SimStream.PerFramePathDoesNotAllocate)
gk_bench_sources(bm_sim.cpp LIBS gk_sim)
# sim:// answers as the firmware on the host fakes does: the same command sequence, byte-identical
# replies (the glove core's headers from firmware/).
gk_test(gk_sim_firmware_parity_tests SOURCES firmware_parity_test.cpp LIBS gk_sim)
target_include_directories(gk_sim_firmware_parity_tests PRIVATE ${PROJECT_SOURCE_DIR}/firmware)
