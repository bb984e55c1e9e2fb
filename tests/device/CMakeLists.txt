# SPDX-License-Identifier: Apache-2.0
gk_test(gk_device_tests SOURCES uri_test.cpp stored_calibration_test.cpp engine_config_test.cpp
         unit_filters_test.cpp LIBS gk_device)
# capi/convert.cpp: the engine's frame and pose as gk_frame / gk_hand_pose, field by field.
gk_test(gk_convert_tests SOURCES convert_test.cpp ${PROJECT_SOURCE_DIR}/sdk/src/capi/convert.cpp
        LIBS gk_device)
# The thread-free frame pipeline fed the simulated glove's packets, against the Link.
gk_test(gk_frame_pipeline_tests SOURCES frame_pipeline_test.cpp LIBS gk_device gk_sim)
# The glove's calibration copy over real links: the simulator, a recording, a silent glove.
gk_test(gk_device_copy_tests
  SOURCES device_copy_test.cpp factory_calibration_test.cpp calibration_keeper_test.cpp
          calibration_runs_test.cpp recorder_test.cpp ../store/test_records.cpp
  LIBS gk_device)
# Discovery (gk_enumerate_devices) on real pseudo-terminals: a simulated glove, a silent port, an
# echoing one, another protocol version, a missing path and a plain file (POSIX ptys).
if(NOT WIN32)
  gk_test(gk_discover_tests SOURCES discover_test.cpp LIBS glovekit gk_sim Threads::Threads)
  # Probe threads whose open() hangs (a FIFO with no writer): abandoned quietly, one per port,
  # waited for with a bound (device/discover.cpp).
  gk_test(gk_discover_probe_tests
    SOURCES discover_probe_test.cpp
    LIBS gk_device gk_sim Threads::Threads
    LABELS "unit;tsan")
endif()
# Disconnect and reconnect through real pseudo-terminals and the C API: the glove switched off,
# its port removed and brought back with the same glove or another (POSIX ptys).
if(NOT WIN32)
  gk_test(gk_reconnect_tests SOURCES reconnect_test.cpp LIBS glovekit gk_sim Threads::Threads
          LABELS "unit;tsan")
endif()
# Compact mode (COMPACT_SAMPLES) through the engine: bad frames refused and counted, a glove that
# refuses the mode; and the simulator's unit topology against the firmware's own table.
# capi/names.cpp: see gk_device_copy_tests.
gk_test(gk_compact_tests
  SOURCES compact_engine_test.cpp compact_topology_test.cpp
          ${PROJECT_SOURCE_DIR}/sdk/src/capi/names.cpp
  LIBS gk_device gk_sim gk_test_firmware_host Threads::Threads)
# Compact mode through the C API: sim://?mode=compact poses against the simulator's truth, the
# calibrations it cannot do, URI errors, a recording of it; and serial:// over a real pty (POSIX).
if(NOT WIN32)
  gk_test(gk_compact_api_tests SOURCES compact_api_test.cpp compact_pty_test.cpp
          LIBS glovekit gk_sim Threads::Threads)
endif()
# PoseHistory (gk_device_get_pose_at): interpolation, prediction, velocities and refusals on the
# model's forward kinematics with known motion.
gk_test(gk_pose_history_tests SOURCES pose_history_test.cpp LIBS gk_device)
gk_bench_sources(bm_pose_history.cpp LIBS gk_device gk_sim)
