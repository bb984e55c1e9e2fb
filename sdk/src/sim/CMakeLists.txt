# The simulated glove (DESIGN.md "Testing without hardware"): scripted motion on the skeleton's
# body model, an MPU9250/AK8963 model per unit, and the device's wire bytes through the protocol
# encoder, offered as a transport::ByteStream. The transport interface is header-only; link its
# stage when it has sources.
set(_gk_sim_depends util protocol calibration skeleton store)
if(TARGET gk_transport)
  list(APPEND _gk_sim_depends transport)
endif()
gk_stage(sim
  SOURCES motion.cpp imu.cpp glove_sim.cpp sim_stream.cpp factory_calibration.cpp
  DEPENDS ${_gk_sim_depends}
  LIBS Eigen3::Eigen Threads::Threads)
