# SPDX-License-Identifier: Apache-2.0
# The manual (docs/Doxyfile.in, docs/mainpage.md, docs/guides.dox), ctest label `docs`:
#
#   docs.guides   every guide of docs/ in a chapter of guides.dox, every table row on one line,
#                 docs/doxygen_filter.py on small inputs (milliseconds)
#   docs.render   headless Chromium shows the main page and a guide of the `docs` target's HTML:
#                 screenshots not blank, the pages' text, titles and links there (about 20 s
#                 wall, 3 s CPU: Chromium's start); the PNGs stay in tests/docs/work
#   sample.first_pose (samples/c) the first program the main page shows, run
#   docs.format_*  the files the glovekit CLI writes, read by readers written only from the docs'
#                 text (tests/docs/doc_formats.py), and files written from the docs read back by
#                 the CLI; the documented frames, signs and zeros (tests/docs/formats_test.py,
#                 1 to 3 s each)
#   docs.cli_options  every option of every glovekit command's --help is in docs/cli.md and
#                 every option docs/cli.md gives is in --help (tests/docs/cli_options_test.py)
#   docs.angle_tables  docs/joint-angles.md's names, typical ranges and default limits of the 27
#                 slots in both conventions against the C API (tests/docs/angle_tables_test.py)
#   docs.pose_*   the pose side read as an outsider (tests/docs/pose_docs_test.py, 1 to 5 s each):
#                 pose_frames (docs/frames.md, body-model.md, joint-angles.md: the simulator's true
#                 joints against forward kinematics written from the docs, the forward pose and
#                 N-pose frames, signs, the left hand's mirror), pose_geometry (every default
#                 length and radius and the checks of docs/body-model.md), pose_gestures
#                 (docs/gestures.md's pinch, grab, curl, splay, aim, hysteresis, events and
#                 parameter checks on poses built from the docs' joint frames), pose_engine
#                 (the solved poses of a calibrated sim:// in the frames of its truth), pose_lengths
#                 (measurements and a set hand geometry in the solved poses), pose_missing
#                 (a missing distal unit in the pose: DIP = 2/3 PIP, the bits), pose_pose_at
#                 (docs/pose.md: interpolation, prediction, refusals, the velocity chain)
#   docs.examples  the command examples of README.md and docs/cli.md run as written, line by line
#                 (tests/docs/examples_test.py, about 10 s; the Blender checks skip without it)
#
# Debian's /usr/bin/python3 (numpy and Pillow, from scripts/setup.sh); Chromium is the package
# `chromium`. The docs.doxygen check (tests/checks) is the warnings gate of the same Doxyfile.
find_program(GK_DOCS_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT GK_DOCS_PYTHON3)
  return()
endif()
add_test(NAME docs.guides
         COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/guides_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.guides PROPERTIES LABELS docs)

if(TARGET glovekit_cli)
  foreach(name IN ITEMS gkrec gkrec_written wire pose_csv angles_csv raw_imu_csv imu_csv
                        calibration_file calibration_blob conventions)
    add_test(NAME docs.format_${name}
             COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/formats_test.py
                     $<TARGET_FILE:glovekit_cli> ${PROJECT_SOURCE_DIR} ${name})
    set_tests_properties(docs.format_${name} PROPERTIES LABELS docs TIMEOUT 120)
  endforeach()
  add_test(NAME docs.cli_options
           COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cli_options_test.py
                   $<TARGET_FILE:glovekit_cli> ${PROJECT_SOURCE_DIR})
  set_tests_properties(docs.cli_options PROPERTIES LABELS docs)
  add_test(NAME docs.angle_tables
           COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/angle_tables_test.py
                   ${PROJECT_SOURCE_DIR})
  set_tests_properties(docs.angle_tables PROPERTIES LABELS docs
                       ENVIRONMENT "GLOVEKIT_LIBRARY=$<TARGET_FILE:glovekit>")
  foreach(check IN ITEMS frames geometry gestures engine lengths missing pose_at)
    add_test(NAME docs.pose_${check}
             COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/pose_docs_test.py
                     ${PROJECT_SOURCE_DIR} ${check})
    set_tests_properties(docs.pose_${check} PROPERTIES LABELS docs TIMEOUT 120
                         ENVIRONMENT "GLOVEKIT_LIBRARY=$<TARGET_FILE:glovekit>")
  endforeach()
  add_test(NAME docs.examples
           COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/examples_test.py
                   $<TARGET_FILE:glovekit_cli> $<TARGET_FILE:glovekit> ${PROJECT_SOURCE_DIR})
  set_tests_properties(docs.examples PROPERTIES LABELS docs TIMEOUT 300)
endif()

find_package(Doxygen 1.9 QUIET)
find_program(GK_CHROMIUM NAMES chromium chromium-browser)
if(DOXYGEN_FOUND AND GK_CHROMIUM)
  add_test(NAME docs.render
           COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/render_test.py
                   --chromium ${GK_CHROMIUM} --html ${PROJECT_BINARY_DIR}/docs/html
                   --out ${CMAKE_CURRENT_BINARY_DIR}/work)
  set_tests_properties(docs.render PROPERTIES LABELS docs TIMEOUT 180)
elseif(DOXYGEN_FOUND)
  # Reported as skipped, not passed: the manual is then not looked at.
  add_test(NAME docs.render COMMAND ${CMAKE_COMMAND} -E echo
           "docs.render skipped: no chromium (bash scripts/setup.sh installs it)")
  set_tests_properties(docs.render PROPERTIES LABELS docs SKIP_REGULAR_EXPRESSION "skipped")
endif()
