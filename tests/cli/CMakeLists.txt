# SPDX-License-Identifier: Apache-2.0
# The glovekit CLI end to end: real processes, real files (tests/cli/cli_test.py).
if(TARGET glovekit_cli)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  foreach(name IN ITEMS fuse_broad fuse_bad_input stream_sim bad_arguments sim_outputs_and_replay
                    sigterm_ends_cleanly)
    add_test(NAME cli.${name}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.py
                     $<TARGET_FILE:glovekit_cli> ${name} ${PROJECT_SOURCE_DIR}/../shared/data/broad)
    set_tests_properties(cli.${name} PROPERTIES LABELS "cli")
  endforeach()
  # glovekit export (tests/cli/export_test.py): BVH round trip, pose CSV, angles CSV, bad input.
  foreach(name IN ITEMS bvh_round_trip csv_export bvh_irregular_and_missing export_bad_input
                        angles_export angles_bad_input)
    add_test(NAME cli.export_${name}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/export_test.py
                     $<TARGET_FILE:glovekit_cli> ${name})
    set_tests_properties(cli.export_${name} PROPERTIES LABELS "cli")
  endforeach()
  # One writer, one reader (tests/cli/files_test.py): planted names, FIFOs and devices refused
  # without blocking, export bounds.
  if(NOT WIN32)
    foreach(name IN ITEMS planted_names special_inputs export_bounds)
      add_test(NAME cli.files_${name}
               COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/files_test.py
                       $<TARGET_FILE:glovekit_cli> ${name})
      set_tests_properties(cli.files_${name} PROPERTIES LABELS "cli" TIMEOUT 120)
    endforeach()
  endif()
  foreach(name IN ITEMS solve_recording solve_recorded_calibration solve_bad_input solve_imu_csv
                        solve_imu_csv_bad_input solve_first_run solve_imu_csv_gyro_offsets
                        solve_angles)
    add_test(NAME cli.${name}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/solve_test.py
                     $<TARGET_FILE:glovekit_cli> ${name})
    set_tests_properties(cli.${name} PROPERTIES LABELS "cli")
  endforeach()
  # --limits and --limit (tests/cli/limits_test.py): refusals, clamp vs measure on a recording.
  foreach(name IN ITEMS limits_bad_values limits_anatomical_names limits_clamp_and_measure)
    add_test(NAME cli.${name}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/limits_test.py
                     $<TARGET_FILE:glovekit_cli> ${name})
    set_tests_properties(cli.${name} PROPERTIES LABELS "cli")
  endforeach()
  # glovekit rom (tests/cli/rom_test.py): the table, --csv, --json against the angles CSV; no poses.
  foreach(name IN ITEMS table_matches_angles no_poses)
    add_test(NAME cli.rom_${name}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/rom_test.py
                     $<TARGET_FILE:glovekit_cli> ${name})
    set_tests_properties(cli.rom_${name} PROPERTIES LABELS "cli")
  endforeach()
  # --body and the measurement options (tests/cli/body_test.py, docs/cli.md).
  foreach(name IN ITEMS body_calibrate_saves body_solve_uses_them body_bad_input)
    add_test(NAME cli.${name}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/body_test.py
                     $<TARGET_FILE:glovekit_cli> ${name})
    set_tests_properties(cli.${name} PROPERTIES LABELS "cli")
  endforeach()
  # glovekit calibrate (tests/cli/calibrate_test.py): the wizard on the simulated glove.
  foreach(name IN ITEMS wizard_completes bad_input interrupt_changes_nothing
                       default_motion_completes factory_calibrate)
    add_test(NAME cli.calibrate_${name}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/calibrate_test.py
                     $<TARGET_FILE:glovekit_cli> ${name})
    set_tests_properties(cli.calibrate_${name} PROPERTIES LABELS "cli")
  endforeach()
  # glovekit firmware (tests/cli/firmware_test.py): keys, images, .dfu, update refusals.
  if(NOT WIN32)
    foreach(name IN ITEMS keys_pack_verify_info bad_images update_refusals update_no_device dfu_file)
      add_test(NAME cli.firmware_${name}
               COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/firmware_test.py
                       $<TARGET_FILE:glovekit_cli> ${name})
      set_tests_properties(cli.firmware_${name} PROPERTIES LABELS "cli")
    endforeach()
  endif()
  # glovekit list (tests/cli/list_test.py): the table, --json, a pty glove that answers the hello.
  if(NOT WIN32)
    foreach(name IN ITEMS only_simulator serial_glove bad_arguments)
      add_test(NAME cli.list_${name}
               COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/list_test.py
                       $<TARGET_FILE:glovekit_cli> ${name})
      set_tests_properties(cli.list_${name} PROPERTIES LABELS "cli")
    endforeach()
  endif()
  # The CLI's CSV readers (samples/common) on hostile text, in process.
  gk_test(gk_csv_tests
    SOURCES csv_readers_test.cpp ${PROJECT_SOURCE_DIR}/samples/common/pose_csv.cpp
            ${PROJECT_SOURCE_DIR}/samples/common/raw_imu_csv.cpp
            ${PROJECT_SOURCE_DIR}/samples/common/angles_csv.cpp
    LIBS glovekit gk_fmt gk_files)
  target_include_directories(gk_csv_tests PRIVATE ${PROJECT_SOURCE_DIR}/samples)
  # glovekit stream --frames N on a glove that falls silent (tests/cli/stream_silent_test.py).
  if(NOT WIN32)
    add_test(NAME cli.stream_silent_glove
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/stream_silent_test.py
                     $<TARGET_FILE:glovekit_cli>)
    set_tests_properties(cli.stream_silent_glove PROPERTIES LABELS "cli")
  endif()
  # The BVH imported into Blender (scripts/check-bvh-blender.sh); skipped without blender.
  add_test(NAME checks.bvh_blender
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/export_test.py
                   $<TARGET_FILE:glovekit_cli> blender_import
                   ${PROJECT_SOURCE_DIR}/scripts/check-bvh-blender.sh)
  set_tests_properties(checks.bvh_blender PROPERTIES LABELS "checks" SKIP_RETURN_CODE 77)
  include(${CMAKE_CURRENT_SOURCE_DIR}/gltf_tests.cmake)
endif()
# The terminal and the script's view (tests/cli/terminal_test.py): the live table on a pty of
# 80x24, 100x50 and 60x15, progress bars only on a terminal and never with -q, one exit code per
# kind of failure, fuse refusing a multi-unit CSV, list --json, -v lines once.
if(TARGET glovekit_cli AND NOT WIN32)
  foreach(name IN ITEMS table_fits_80x24 table_grows table_small_terminal pose_view_fits_80x24
                        progress_only_on_terminal exit_codes fuse_refuses_multi_unit list_json
                        verbose_once)
    add_test(NAME cli.terminal_${name}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/terminal_test.py
                     $<TARGET_FILE:glovekit_cli> ${name})
    set_tests_properties(cli.terminal_${name} PROPERTIES LABELS "cli" TIMEOUT 120)
  endforeach()
endif()
# stream --pose: the r key re-centres (tests/cli/recenter_test.py).
if(TARGET glovekit_cli)
  foreach(name IN ITEMS refused_without_pose after_the_pose_calibration)
    add_test(NAME cli.recenter_${name}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/recenter_test.py
                     $<TARGET_FILE:glovekit_cli> ${name})
    set_tests_properties(cli.recenter_${name} PROPERTIES LABELS "cli" TIMEOUT 90)
  endforeach()
endif()
# --convention forward|anatomical (tests/cli/convention_test.py).
if(TARGET glovekit_cli)
  foreach(name IN ITEMS bad_value stream_anatomical)
    add_test(NAME cli.convention_${name}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/convention_test.py
                     $<TARGET_FILE:glovekit_cli> ${name})
    set_tests_properties(cli.convention_${name} PROPERTIES LABELS "cli" TIMEOUT 90)
  endforeach()
endif()
