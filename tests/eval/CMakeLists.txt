# SPDX-License-Identifier: Apache-2.0
# Accuracy of the fusion filters on real recordings with optical ground truth (data/broad/).
# gk_eval_broad is built by default; the eval.broad test runs only where the data exists.
add_executable(gk_eval_broad eval_broad.cpp)
target_link_libraries(gk_eval_broad PRIVATE gk_fusion gk_files gk_warnings)
target_include_directories(gk_eval_broad PRIVATE ${PROJECT_SOURCE_DIR}/samples)
target_compile_definitions(gk_eval_broad PRIVATE GK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# GK_BROAD_DIR: tests/CMakeLists.txt.
if(EXISTS "${GK_BROAD_DIR}")
  add_test(NAME eval.broad COMMAND gk_eval_broad "${GK_BROAD_DIR}" --check)
  set_tests_properties(eval.broad PROPERTIES LABELS "eval" TIMEOUT 120)
  # Issue 25's leave-one-out on two short undisturbed trials (the full 15-trial run takes about
  # 2 min and is an evaluation, docs/fusion.md "Cross-validation"): the procedure runs and the
  # held-out mean is within 1.8 deg; one trial is refused with its reason.
  add_test(NAME eval.broad_cross_validate_short
           COMMAND gk_eval_broad "${GK_BROAD_DIR}" --cross-validate --check --only 05_ --only 12_)
  set_tests_properties(eval.broad_cross_validate_short PROPERTIES LABELS "eval" TIMEOUT 120)
  add_test(NAME eval.broad_cross_validate_one_trial
           COMMAND gk_eval_broad "${GK_BROAD_DIR}" --cross-validate --only 05_)
  set_tests_properties(eval.broad_cross_validate_one_trial PROPERTIES LABELS "eval" TIMEOUT 60
                       PASS_REGULAR_EXPRESSION "--cross-validate needs at least two trials")
  # --trace into a directory that does not exist: a clear error, no file, exit 1.
  add_test(NAME eval.broad_trace_refuses_a_missing_directory
           COMMAND gk_eval_broad "${GK_BROAD_DIR}" --only 05_ --trace 05_
                   "${CMAKE_CURRENT_BINARY_DIR}/no-such-dir/trace.csv")
  set_tests_properties(eval.broad_trace_refuses_a_missing_directory PROPERTIES LABELS "eval"
                       TIMEOUT 60 PASS_REGULAR_EXPRESSION "--trace: .*does not exist")
endif()

# The whole pipeline on the simulator (sensor calibration, QEKF, pose calibration, solver) scored
# against its ground truth. eval.pipeline: default sensor errors, calibrated from the
# sensor_calibration motion's holds; checks issue 5's targets without the magnet (fingertip <= 5 mm,
# joint angles <= 1 deg). eval.pipeline_magnet: the same with a magnet near the hand as well
# (fingertip <= 10 mm).
add_executable(gk_eval_pipeline pipeline_eval.cpp)
target_link_libraries(gk_eval_pipeline PRIVATE gk_sim gk_calibration gk_fusion gk_skeleton gk_warnings)
target_include_directories(gk_eval_pipeline PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # support/raw_counts.hpp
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
target_include_directories(gk_eval_recentre PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # support/raw_counts.hpp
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

# Issue 20: the independent check (tests/eval/independent/README.md): an arm-hand generator
# written from the docs only (not the simulator), its raw IMU CSV solved by `glovekit solve` and
# scored per joint. The short version: 8 s of motion, seed 1, cases (a) inside the ranges and (c)
# the shoulder 2 deg past its rotation limit with a magnet at the right forearm for 0.5 s. Loose
# bounds that still catch the elbow jumping between its limits (52 deg on 0.8.0): case (a)
# orientation RMSE <= 2 deg, case (c) elbow and wrist error at most 6 deg beyond their parent's
# plus the limit excess. Debian's python3 with numpy, as bindings/python uses.
find_program(GK_INDEP_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(TARGET glovekit_cli AND GK_INDEP_PYTHON3)
  execute_process(COMMAND ${GK_INDEP_PYTHON3} -c "import numpy" RESULT_VARIABLE gk_indep_numpy
                  OUTPUT_QUIET ERROR_QUIET)
  if(gk_indep_numpy EQUAL 0)
    add_test(NAME eval.independent_short
             COMMAND ${GK_INDEP_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/independent/run.py
                     --glovekit $<TARGET_FILE:glovekit_cli> --seconds 8 --seed 1 --cases ac
                     --offsets fit --check --max-rmse-a 2 --check-scope arm
                     --max-jump-excess-deg 6)
    set_tests_properties(eval.independent_short PROPERTIES LABELS "eval" TIMEOUT 120)
    # The generator's own checks: calibration poses as docs/frames.md says, samples consistent
    # with its truth.
    add_test(NAME eval.independent_selftest
             COMMAND ${GK_INDEP_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/independent/selftest.py)
    set_tests_properties(eval.independent_selftest PROPERTIES LABELS "eval" TIMEOUT 60)
  else()
    message(STATUS "tests/eval: no numpy for /usr/bin/python3 (python3-numpy); "
                   "eval.independent_short skipped")
  endif()
endif()

# The engine's fused orientation of every unit of a raw IMU CSV, for the independent check's
# fusion-versus-solve split (independent/run.py --fused-units --engine-units; public C API only).
add_executable(gk_eval_engine_units independent/engine_units.cpp)
target_link_libraries(gk_eval_engine_units PRIVATE glovekit gk_warnings)

# Issue 23: the pose at a requested time (gk_device_get_pose_at's PoseHistory) against the
# simulator's truth at that time: interpolation between frames and prediction at 0/10/20/50 ms
# from the measured gyroscopes (default sensor errors). eval.pose_at checks interpolation
# <= 0.5 deg / 1 mm RMS and prediction at 20 ms <= 3 deg / 5 mm RMS on 20 s of the default motion.
add_executable(gk_eval_pose_at pose_at_eval.cpp)
target_link_libraries(gk_eval_pose_at PRIVATE gk_device gk_sim gk_calibration gk_warnings)
target_include_directories(gk_eval_pose_at PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # support/raw_counts.hpp
add_test(NAME eval.pose_at COMMAND gk_eval_pose_at --check --duration 20)
set_tests_properties(eval.pose_at PROPERTIES LABELS "eval" TIMEOUT 120)
# The same prediction through the whole engine and the public C API, in real time (no ctest: it
# runs the seconds it is given plus the calibration; the figures go in docs/pose.md).
add_executable(gk_eval_pose_at_engine pose_at_engine_eval.cpp)
target_link_libraries(gk_eval_pose_at_engine PRIVATE glovekit Threads::Threads gk_warnings)
