# SPDX-License-Identifier: Apache-2.0
# Sensor models, counts -> SI conversion, ellipsoid-fit calibration, online gyro bias
# (docs/sensor-calibration.md). fmt comes with gk_util.
gk_stage(calibration
  SOURCES sensor_model.cpp ellipsoid_fit.cpp gyro_bias.cpp calibration_session.cpp gyro_gain.cpp
          side_calibration.cpp
  DEPENDS util protocol
  LIBS Eigen3::Eigen)
