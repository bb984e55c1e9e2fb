# SPDX-License-Identifier: Apache-2.0
# The glove core (issue 21, TinyUSB's shape): the firmware's device logic apart from the
# controller and the board. Commands and replies, sampling and its schedule, the units'
# bring-up and burst reads, compact mode's filters, the calibration store. It reaches the
# hardware only through the port interface of app/gk_fw_hal.h (SPI strings, flash, link) and
# the device time its caller passes. One list of sources, compiled by:
#   - the firmware images and the host firmware tests (firmware/CMakeLists.txt: gk_fw_core);
#   - the SDK's sim:// glove (sdk/src/sim/CMakeLists.txt: gk_glove_core), which runs it on the
#     simulator's port (sdk/src/sim/sim_glove.cpp) with the SDK's sensor model behind the
#     register models below.
# The wire protocol (sdk/src/protocol), the calibration blob reader (sdk/src/protocol/
# gk_calib_blob.c), the skeleton table (sdk/src/protocol/gk_skeleton_table.c) and the QEKF (sdk/src/fusion/qekf.cpp) it uses are the SDK's own sources;
# each build links them once.
get_filename_component(GK_FW_CORE_ROOT "${CMAKE_CURRENT_LIST_DIR}/.." ABSOLUTE)
set(GK_FW_CORE_C_SOURCES
  ${GK_FW_CORE_ROOT}/app/device.c
  ${GK_FW_CORE_ROOT}/app/units.c
  ${GK_FW_CORE_ROOT}/app/mpu9250.c
  ${GK_FW_CORE_ROOT}/app/calib_store.c)
# Compact mode's C wrapper of the QEKF (C++20, Eigen, no heap on the device).
set(GK_FW_CORE_CXX_SOURCES ${GK_FW_CORE_ROOT}/app/compact.cpp)
# The simulator port's parts: MPU9250/AK8963 register models on six SPI strings and RAM flash
# (the host tests' fakes, the QEMU image's synthetic source, sim://'s sensor bus).
set(GK_FW_SIM_PORT_SOURCES
  ${GK_FW_CORE_ROOT}/port/sim/mpu9250_model.c
  ${GK_FW_CORE_ROOT}/port/sim/arm_motion.c
  ${GK_FW_CORE_ROOT}/port/host/ram_flash.c)
