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
    gk_test(gk_serial_firmware_tests SOURCES serial_firmware_test.cpp LIBS glovekit
            LABELS firmware)
    target_compile_definitions(gk_serial_firmware_tests PRIVATE
                               GK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endif()
endif()
