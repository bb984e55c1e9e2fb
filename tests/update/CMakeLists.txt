# SPDX-License-Identifier: Apache-2.0
# Firmware update (docs/firmware-update.md): the .gkfw container, .dfu files, and the DfuSe client
# against a simulated STM32F405 bootloader (dfuse_sim.*), faults and recovery included; the glove
# side through the simulator (sim://, which refuses to reboot) and libusb with no device present.
if(TARGET gk_update)
  gk_test(gk_update_tests
    SOURCES gkfw_test.cpp dfuse_test.cpp update_flow_test.cpp dfuse_sim.cpp
    LIBS gk_update)
  # The .dfu file judged by Debian's dfu-util tools (skipped where they are not installed).
  find_program(GK_DFU_SUFFIX dfu-suffix)
  find_program(GK_DFU_UTIL dfu-util)
  find_program(GK_DFUSE_PACK dfuse-pack)
  if(GK_DFUSE_PACK)
    target_compile_definitions(gk_update_tests PRIVATE GK_DFUSE_PACK="${GK_DFUSE_PACK}")
  endif()
  if(GK_DFU_SUFFIX AND GK_DFU_UTIL)
    target_compile_definitions(gk_update_tests PRIVATE GK_DFU_SUFFIX="${GK_DFU_SUFFIX}"
                                                       GK_DFU_UTIL="${GK_DFU_UTIL}")
  endif()
endif()
