# SPDX-License-Identifier: Apache-2.0
# Calibration stage: sensor models and counts -> SI, ellipsoid fit, online gyro bias, session.
gk_test(gk_calibration_tests
  SOURCES sensor_model_test.cpp ellipsoid_fit_test.cpp gyro_bias_test.cpp session_test.cpp
  LIBS gk_calibration gk_test_alloc_counter)
# The guided calibration of a side (gyro gain fit, SideSensorCalibration, GyroBiasCalibration), on
# synthetic data and on the simulated glove's wizard motion.
gk_test(gk_side_calibration_tests
  SOURCES gyro_gain_test.cpp side_calibration_test.cpp
  LIBS gk_calibration gk_sim gk_test_alloc_counter)
# The issue's targets on 70 s of simulated wizard motion per side: an evaluation (label eval),
# run in the dev build; the sanitizer builds cover the same code through the tests above.
gk_test(gk_side_calibration_sim_tests
  SOURCES side_calibration_sim_test.cpp
  LIBS gk_calibration gk_sim
  LABELS eval)
gk_bench_sources(bm_calibration.cpp LIBS gk_calibration)
