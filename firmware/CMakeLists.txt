# SPDX-License-Identifier: Apache-2.0
# GloveKit firmware: its own CMake project (DESIGN.md "Layout and data flow"). One build tree
# per target, chosen with GK_FW_TARGET:
#   board  STM32F405 image (cmake/arm-none-eabi.cmake)
#   qemu   qemu-system-arm -M netduinoplus2 image + semihosting on-target tests (same toolchain)
#   host   application logic and port fakes for the host, googletest unit tests
# firmware/build.sh wraps the three. The wire protocol is compiled from sdk/src/protocol/, the
# one definition shared with the SDK; nothing of it is copied here.
cmake_minimum_required(VERSION 3.25)
project(glovekit_firmware VERSION 0.1.0 LANGUAGES C)

set(GK_FW_TARGET "host" CACHE STRING "board, qemu or host")
set_property(CACHE GK_FW_TARGET PROPERTY STRINGS board qemu host)
get_filename_component(GK_SDK_SRC "${CMAKE_CURRENT_SOURCE_DIR}/../sdk/src" ABSOLUTE)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  # Size-optimised with debug info: what goes on the board and what the figures measure.
  set(CMAKE_BUILD_TYPE MinSizeRel)
endif()
set(CMAKE_C_FLAGS_MINSIZEREL "-Os -g")
set(CMAKE_CXX_FLAGS_MINSIZEREL "-Os -g")

# Warnings as errors, the repository's set (docs/conventions.md).
set(GK_FW_WARNINGS -Wall -Wextra -Wconversion -Wshadow -Wpedantic -Werror)

if(GK_FW_TARGET STREQUAL "host")
  # The host build exists for the tests: AddressSanitizer and UBSan on by default, on every
  # target below (the protocol code too).
  option(GK_FW_HOST_SANITIZE "ASan + UBSan in the host build" ON)
  if(GK_FW_HOST_SANITIZE)
    add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
    add_link_options(-fsanitize=address,undefined)
  endif()
endif()

add_library(gk_fw_protocol STATIC
  ${GK_SDK_SRC}/protocol/gk_protocol.c
  ${GK_SDK_SRC}/protocol/gk_crc32c.c
  ${GK_SDK_SRC}/protocol/gk_decoder.c
  ${GK_SDK_SRC}/protocol/gk_hid_report.c)
target_include_directories(gk_fw_protocol PUBLIC ${GK_SDK_SRC})
target_compile_options(gk_fw_protocol PRIVATE ${GK_FW_WARNINGS})

# The calibration blob's unit records, read by the one codec beside the protocol
# (sdk/src/protocol/gk_calib_blob.c, the format defined once): compact mode applies them.
add_library(gk_fw_calib_blob STATIC ${GK_SDK_SRC}/protocol/gk_calib_blob.c)
target_link_libraries(gk_fw_calib_blob PUBLIC gk_fw_protocol m)
target_compile_options(gk_fw_calib_blob PRIVATE ${GK_FW_WARNINGS})

# Compact mode's fusion core: the SDK's QEKF, compiled from sdk/src/fusion/qekf.cpp (the one
# definition, nothing copied), C++20 with Eigen in single precision behind the C wrapper
# app/compact.cpp. The only C++ in the firmware: no exceptions, no RTTI, no heap (Eigen's
# EIGEN_NO_MALLOC asserts on any allocation in the host tests; the images are checked for
# malloc/new by gk_fw_image below).
enable_language(CXX)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
include(cmake/gk_fw_core.cmake)
add_library(gk_fw_fusion STATIC ${GK_SDK_SRC}/fusion/qekf.cpp ${GK_FW_CORE_CXX_SOURCES})
set_target_properties(gk_fw_fusion PROPERTIES CXX_STANDARD 20 CXX_STANDARD_REQUIRED ON
  CXX_EXTENSIONS OFF)
target_include_directories(gk_fw_fusion PRIVATE ${GK_SDK_SRC} ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(gk_fw_fusion PRIVATE EIGEN_NO_MALLOC EIGEN_NO_IO
  $<$<NOT:$<STREQUAL:${GK_FW_TARGET},host>>:EIGEN_NO_DEBUG>)
# -O2 on the device: 2.4x fewer instructions per QEKF update than -Os, and smaller (README).
target_compile_options(gk_fw_fusion PRIVATE ${GK_FW_WARNINGS} -fno-exceptions -fno-rtti
  -fno-threadsafe-statics $<$<NOT:$<STREQUAL:${GK_FW_TARGET},host>>:-O2>)
target_link_libraries(gk_fw_fusion PUBLIC gk_fw_protocol gk_fw_calib_blob PRIVATE Eigen3::Eigen)
target_link_libraries(gk_fw_fusion PUBLIC m)

# The glove core (cmake/gk_fw_core.cmake): the device logic behind the port interface, the same
# sources the SDK's sim:// glove runs. No register access, builds for every target.
add_library(gk_fw_core STATIC ${GK_FW_CORE_C_SOURCES})
target_include_directories(gk_fw_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gk_fw_core PUBLIC gk_fw_protocol gk_fw_fusion)
target_compile_options(gk_fw_core PRIVATE ${GK_FW_WARNINGS})

# The USB device stack and HID link of the boards: also no register access (usb_hal.h).
add_library(gk_fw_app STATIC app/hid_link.c app/usb_device.c app/usb_link_mux.c)
target_link_libraries(gk_fw_app PUBLIC gk_fw_core)
target_compile_options(gk_fw_app PRIVATE ${GK_FW_WARNINGS})

# Register models of the units and RAM flash: the host tests' fakes and the QEMU image's
# synthetic source.
add_library(gk_fw_sim STATIC ${GK_FW_SIM_PORT_SOURCES}
  ${GK_SDK_SRC}/protocol/gk_skeleton_table.c)
target_link_libraries(gk_fw_sim PUBLIC gk_fw_app)
target_compile_options(gk_fw_sim PRIVATE ${GK_FW_WARNINGS})
target_link_libraries(gk_fw_sim PUBLIC m)

function(gk_fw_image name linker_script)
  add_executable(${name} ${ARGN})
  set_target_properties(${name} PROPERTIES SUFFIX ".elf")
  target_compile_options(${name} PRIVATE ${GK_FW_WARNINGS})
  target_link_options(${name} PRIVATE
    -T${linker_script} -L${CMAKE_CURRENT_SOURCE_DIR}/port/stm32f4
    -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/${name}.map -Wl,--print-memory-usage)
  set_target_properties(${name} PROPERTIES LINK_DEPENDS
    "${linker_script};${CMAKE_CURRENT_SOURCE_DIR}/port/stm32f4/sections.ld")
  add_custom_command(TARGET ${name} POST_BUILD
    COMMAND ${CMAKE_OBJCOPY} -O binary $<TARGET_FILE:${name}> ${CMAKE_CURRENT_BINARY_DIR}/${name}.bin
    COMMAND ${CMAKE_SIZE} $<TARGET_FILE:${name}>
    COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DELF=$<TARGET_FILE:${name}>
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_no_heap.cmake
    BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/${name}.bin)
endfunction()

set(GK_FW_STM32_COMMON port/stm32f4/startup.c port/stm32f4/system.c)

if(GK_FW_TARGET STREQUAL "board")
  gk_fw_image(glovekit-fw ${CMAKE_CURRENT_SOURCE_DIR}/port/stm32f4/stm32f405.ld
    ${GK_FW_STM32_COMMON} port/stm32f4/board_main.c port/stm32f4/board_spi.c
    port/stm32f4/board_flash.c port/stm32f4/otg_fs.c)
  target_link_libraries(glovekit-fw PRIVATE gk_fw_app)
elseif(GK_FW_TARGET STREQUAL "qemu")
  set(ld ${CMAKE_CURRENT_SOURCE_DIR}/port/qemu/netduinoplus2.ld)
  gk_fw_image(glovekit-fw ${ld} ${GK_FW_STM32_COMMON} port/qemu/qemu_main.c)
  target_link_libraries(glovekit-fw PRIVATE gk_fw_sim)
  # On-target tests: the same application code on the emulated Cortex-M4F, result through
  # semihosting as QEMU's exit status.
  gk_fw_image(glovekit-fw-tests ${ld} ${GK_FW_STM32_COMMON} port/qemu/semihost.c
    tests/target/target_tests.c)
  target_link_libraries(glovekit-fw-tests PRIVATE gk_fw_sim)
  # Instruction counts of the per-frame work (run with -icount shift=0; README.md).
  gk_fw_image(glovekit-fw-bench ${ld} ${GK_FW_STM32_COMMON} port/qemu/semihost.c
    tests/target/bench.c)
  target_link_libraries(glovekit-fw-bench PRIVATE gk_fw_sim)
elseif(GK_FW_TARGET STREQUAL "host")
  enable_language(CXX)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  enable_testing()
  find_package(GTest REQUIRED)
  add_executable(gk_fw_host_tests
    tests/fw_test_support.cpp tests/mpu9250_test.cpp tests/units_test.cpp
    tests/calib_store_test.cpp tests/device_test.cpp tests/calib_blob_test.cpp
    tests/compact_mode_test.cpp tests/calib_compact_test.cpp
    tests/hid_link_test.cpp tests/usb_host_model.cpp tests/usb_enum_test.cpp
    tests/usb_stream_test.cpp)
  # Eigen: the calibration tests build their truth and the exact corrections with it.
  target_link_libraries(gk_fw_host_tests PRIVATE gk_fw_sim GTest::gtest_main Eigen3::Eigen)
  # The SDK encoder's golden calibration blob (tests/store/data), read by calib_blob_test.cpp.
  target_compile_definitions(gk_fw_host_tests PRIVATE
    GK_FW_SDK_GOLDEN_BLOB="${CMAKE_CURRENT_SOURCE_DIR}/../tests/store/data/calibration_blob_v1.bin")
  target_compile_options(gk_fw_host_tests PRIVATE ${GK_FW_WARNINGS})
  include(GoogleTest)
  gtest_discover_tests(gk_fw_host_tests TEST_PREFIX "fw." DISCOVERY_MODE PRE_TEST)
  # The end-to-end pty test's host side: decodes what the QEMU image sends.
  add_executable(gk_fw_pty_check tests/e2e/pty_check.c)
  target_link_libraries(gk_fw_pty_check PRIVATE gk_fw_sim)
  target_compile_options(gk_fw_pty_check PRIVATE ${GK_FW_WARNINGS})
else()
  message(FATAL_ERROR "GK_FW_TARGET must be board, qemu or host, not '${GK_FW_TARGET}'")
endif()
