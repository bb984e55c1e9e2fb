# Accuracy of the fusion filters on real recordings with optical ground truth (data/broad/).
# gk_eval_broad is built by default; the eval.broad test runs only where the data exists.
add_executable(gk_eval_broad eval_broad.cpp)
target_link_libraries(gk_eval_broad PRIVATE gk_fusion gk_warnings)
target_include_directories(gk_eval_broad PRIVATE ${PROJECT_SOURCE_DIR}/samples)
target_compile_definitions(gk_eval_broad PRIVATE GK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

set(GK_BROAD_DIR "${PROJECT_SOURCE_DIR}/../shared/data/broad" CACHE PATH
    "Directory of the BROAD CSV recordings for the eval.broad test")
if(EXISTS "${GK_BROAD_DIR}")
  add_test(NAME eval.broad COMMAND gk_eval_broad "${GK_BROAD_DIR}" --check)
  set_tests_properties(eval.broad PROPERTIES LABELS "eval" TIMEOUT 120)
endif()

# The whole pipeline on the simulator (sensor calibration, QEKF, pose calibration, solver) scored
# against its ground truth. eval.pipeline: default sensor errors, calibrated from the
# sensor_calibration motion's holds; checks issue 5's targets without the magnet (fingertip <= 5 mm,
# joint angles <= 1 deg). eval.pipeline_magnet: the same with a magnet near the hand as well
# (fingertip <= 10 mm).
add_executable(gk_eval_pipeline pipeline_eval.cpp)
target_link_libraries(gk_eval_pipeline PRIVATE gk_sim gk_calibration gk_fusion gk_skeleton gk_warnings)
# Noise-only sensors (no scale/bias/iron errors, so no sensor calibration needed) and no magnet:
# guards the fusion + pose calibration + solver chain on its own.
add_test(NAME eval.pipeline_noise_only COMMAND gk_eval_pipeline --no-errors --no-magnet --check)
set_tests_properties(eval.pipeline_noise_only PROPERTIES LABELS "eval" TIMEOUT 300)
add_test(NAME eval.pipeline COMMAND gk_eval_pipeline --no-magnet --check)
set_tests_properties(eval.pipeline PROPERTIES LABELS "eval" TIMEOUT 300)
add_test(NAME eval.pipeline_magnet COMMAND gk_eval_pipeline --check)
set_tests_properties(eval.pipeline_magnet PROPERTIES LABELS "eval" TIMEOUT 300)

# util::ClockMapper on simulated links (USB, Bluetooth; 0..200 ppm drift) and through a real pty
# with the simulated glove: mapping error, drift error, convergence (docs/transports.md "Clock
# mapping"). POSIX: the pty part needs pseudo-terminals.
if(NOT WIN32)
  add_executable(gk_eval_clock clock_eval.cpp)
  target_link_libraries(gk_eval_clock PRIVATE glovekit gk_sim gk_util Threads::Threads gk_warnings)
  target_include_directories(gk_eval_clock PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  add_test(NAME eval.clock COMMAND gk_eval_clock --check)
  set_tests_properties(eval.clock PROPERTIES LABELS "eval" TIMEOUT 120)
endif()

# The heading error a re-centre leaves (skeleton/recentre.hpp): default sensor errors, the sensors
# calibrated from the sensor_calibration motion, a pose calibration facing 35 deg, the user facing
# 80 deg, 5 seeds; eval.recentre checks <= 2 deg per seed.
add_executable(gk_eval_recentre recentre_eval.cpp)
target_link_libraries(gk_eval_recentre PRIVATE gk_sim gk_calibration gk_fusion gk_skeleton gk_warnings)
add_test(NAME eval.recentre COMMAND gk_eval_recentre --check)
set_tests_properties(eval.recentre PROPERTIES LABELS "eval" TIMEOUT 300)

# Issue 19: a factory-fresh glove (default sensor errors, nothing stored, nominal calibration and
# the online gyro bias) solved by the engine, at the default gyro offsets and at +-5 deg/s, for 5
# seeds: fingertip and joint RMSE against the simulator's truth after the calibration poses.
# eval.first_run checks that every run calibrates (the figures are printed).
add_executable(gk_eval_first_run first_run_eval.cpp)
target_link_libraries(gk_eval_first_run PRIVATE glovekit gk_warnings)
add_test(NAME eval.first_run COMMAND gk_eval_first_run --check --duration 30 --first-run-only)
set_tests_properties(eval.first_run PROPERTIES LABELS "eval" TIMEOUT 300)
