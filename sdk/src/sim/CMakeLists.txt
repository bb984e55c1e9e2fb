# SPDX-License-Identifier: Apache-2.0
# The simulated glove (DESIGN.md "Testing without hardware"): scripted motion on the skeleton's
# body model, an MPU9250/AK8963 model per unit, and the glove's controller: the firmware's own
# device logic (the glove core, firmware/cmake/gk_fw_core.cmake) on a simulator port whose sensor
# bus carries this model's counts (sim_glove.cpp), offered as a transport::ByteStream. The
# transport interface is header-only; link its stage when it has sources.
include(${PROJECT_SOURCE_DIR}/firmware/cmake/gk_fw_core.cmake)
# The glove core as the SDK builds it: the firmware's sources unchanged, position independent
# for libglovekit, on the SDK's protocol, blob reader and QEKF. Its headers (firmware/app,
# firmware/port) are the sim stage's private business: no other stage includes them.
add_library(gk_glove_core STATIC
  ${GK_FW_CORE_C_SOURCES} ${GK_FW_CORE_CXX_SOURCES} ${GK_FW_SIM_PORT_SOURCES})
set_target_properties(gk_glove_core PROPERTIES
  POSITION_INDEPENDENT_CODE ON C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(gk_glove_core PRIVATE ${GK_FW_CORE_ROOT})
target_link_libraries(gk_glove_core PUBLIC gk_protocol gk_fusion gk_store Eigen3::Eigen m
  PRIVATE gk_warnings)

set(_gk_sim_depends util protocol calibration fusion skeleton store)
if(TARGET gk_transport)
  list(APPEND _gk_sim_depends transport)
endif()
gk_stage(sim
  SOURCES motion.cpp imu.cpp glove_sim.cpp sim_glove.cpp sim_stream.cpp factory_calibration.cpp
  DEPENDS ${_gk_sim_depends}
  LIBS Eigen3::Eigen Threads::Threads gk_glove_core)
target_include_directories(gk_sim PRIVATE ${GK_FW_CORE_ROOT})
