# SPDX-License-Identifier: Apache-2.0
gk_test(gk_transport_tests SOURCES gkrec_test.cpp LIBS gk_transport)

# serial:// through real pseudo-terminals (POSIX): the stream itself, and the C API on a pty whose
# master is driven by the simulated glove.
if(NOT WIN32)
  gk_test(gk_serial_tests SOURCES serial_stream_test.cpp LIBS gk_transport gk_sim Threads::Threads)
  gk_test(gk_serial_api_tests SOURCES serial_api_test.cpp LIBS glovekit gk_sim Threads::Threads)
  gk_bench_sources(bm_serial.cpp LIBS gk_sim)
  # The firmware image in QEMU on a pty, through the C API (firmware/build.sh qemu first).
  find_program(GK_QEMU_SYSTEM_ARM qemu-system-arm)
  if(GK_QEMU_SYSTEM_ARM)
    # The image's scripted motion is compiled in (firmware/port/sim/arm_motion.c, the one
    # definition) for the truth; gk_skeleton's forward kinematics for the fingertips.
    gk_test(gk_serial_firmware_tests
            SOURCES serial_firmware_test.cpp ${PROJECT_SOURCE_DIR}/firmware/port/sim/arm_motion.c
            LIBS glovekit gk_skeleton LABELS firmware)
    target_include_directories(gk_serial_firmware_tests PRIVATE ${PROJECT_SOURCE_DIR}/firmware)
    target_compile_definitions(gk_serial_firmware_tests PRIVATE
                               GK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endif()
endif()

# serial:// on Windows (serial_win32.cpp), run under wine by scripts/test-windows.sh on a COM
# port mapped to a pty (tests/transport/win32_pty_peer.py).
if(WIN32)
  gk_test(gk_serial_win32_tests SOURCES serial_win32_test.cpp LIBS gk_transport Threads::Threads
          LABELS "unit;windows")
endif()

# hid://: the report layout, HidStream over an in-process report pipe, and at the pipe's other
# end the firmware's own application and HID link (firmware/app, the sources of the STM32 image)
# compiled for the host with its modelled units and RAM flash; then hidapi with no device.
set(_gk_fw ${PROJECT_SOURCE_DIR}/firmware)
# The glove core (gk_glove_core, firmware/cmake/gk_fw_core.cmake: device logic, units, compact
# mode on gk_fusion's QEKF, the calibration store, the register models and RAM flash) is the
# library sim:// runs; the HID link is the board's part on top of it.
add_library(gk_test_firmware_host STATIC ${_gk_fw}/app/hid_link.c)
target_include_directories(gk_test_firmware_host PUBLIC ${_gk_fw})
target_link_libraries(gk_test_firmware_host PUBLIC gk_glove_core PRIVATE gk_warnings)
gk_test(gk_hid_tests SOURCES hid_stream_test.cpp hid_firmware_test.cpp
        LIBS gk_transport gk_test_firmware_host Threads::Threads)
gk_test(gk_hid_api_tests SOURCES hid_api_test.cpp LIBS glovekit gk_transport)

# The fault-injecting stream: on its own, and around the simulated glove's wire stream through the
# real engine (gk::device::Device::from_streams).
gk_test(gk_fault_tests
  SOURCES fault_stream_test.cpp fault_engine_test.cpp
  LIBS gk_device gk_sim Threads::Threads
  LABELS "unit;tsan")
# The same firmware through the engine (Device::from_streams).
gk_test(gk_hid_engine_tests
  SOURCES hid_engine_test.cpp
  LIBS gk_device gk_test_firmware_host Threads::Threads
  LABELS "unit;tsan")

# Recordings carry their calibration (docs/recording.md "Calibration records"): live poses against
# replayed ones, bit for bit; old files; damaged calibration records; calibration_file= and
# pose_calibration=none. Linked with gk_store to write calibration files with the store's encoder.
# `glovekit solve` of the same recordings too (the CLI, built with the samples).
if(TARGET glovekit_cli)
  gk_test(gk_gkrec_calibration_tests
          SOURCES gkrec_calibration_test.cpp ${PROJECT_SOURCE_DIR}/samples/common/pose_csv.cpp
          LIBS glovekit gk_store gk_transport gk_fmt gk_files Threads::Threads)
  target_include_directories(gk_gkrec_calibration_tests PRIVATE ${PROJECT_SOURCE_DIR}/samples)
  target_compile_definitions(gk_gkrec_calibration_tests PRIVATE
                             GK_CLI="$<TARGET_FILE:glovekit_cli>")
  add_dependencies(gk_gkrec_calibration_tests glovekit_cli)
endif()
