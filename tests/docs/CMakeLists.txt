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
#   docs.device_*  the device side: a glove written only from docs/protocol.md on a pty, opened
#                 as docs/transports.md "serial://" says (counters of every fault the page names,
#                 the SI values of the frames, the open errors), and .gkfw images built only
#                 from docs/formats.md, refused or accepted as docs/firmware-update.md says
#                 (tests/docs/device_test.py, 1 to 6 s each)
#   docs.service_*  glovekitd judged by a client written only from docs/service-protocol.md and
#                 docs/service.md (tests/docs/svc_wire.py, service_doc_test.py; stdlib Python,
#                 loopback): the byte tables, the refusals, the token, the files, the flags and
#                 what the CLI prints for each error of gk_device_open() (1 to 7 s each; also
#                 label service)
#   docs.pose_*   the pose side read as an outsider (tests/docs/pose_docs_test.py, 1 to 5 s each):
#                 pose_frames (docs/frames.md, body-model.md, joint-angles.md: the simulator's true
#                 joints against forward kinematics written from the docs, the forward pose and
#                 N-pose frames, signs, the left hand's mirror), pose_geometry (every default
#                 length and radius and the checks of docs/body-model.md), pose_gestures
#                 (docs/gestures.md's pinch, grab, curl, splay, aim, hysteresis, events and
#                 parameter checks on poses built from the docs' joint frames), pose_engine
#                 (the solved poses of a calibrated sim:// in the frames of its truth),
#                 pose_lengths
#                 (measurements and a set hand geometry in the solved poses), pose_missing
#                 (a missing distal unit in the pose: DIP = 2/3 PIP, the bits), pose_pose_at
#                 (docs/pose.md: interpolation, prediction, refusals, the velocity chain)
#   docs.examples  the command examples of README.md and docs/cli.md run as written, line by line
#                 (tests/docs/examples_test.py, about 10 s; the Blender checks skip without it)
#   docs.python_readme  bindings/python/README.md's Python blocks and help(glovekit)'s example
#                 run as written, every name its API list gives exists, its ctest entries
#                 (tests/docs/python_readme_test.py, about 4 s)
#   docs.api_stability  docs/api-stability.md's rules against the headers' description
#                 (glovekit-abi.json), the header text and the library (tests/docs/
#                 api_stability_test.py, under a second)
#   docs.threading  docs/threading.md: what it allows done through the C API on sim:// and
#                 feed://, what it forbids from a callback refused (tests/docs/threading_test.py,
#                 about 2 s)
#   docs.dependencies  every package scripts/setup.sh installs has its row in
#                 docs/dependencies.md and no row names another; each row's version is the
#                 installed one's (tests/docs/dependencies_test.py, under a second)
#   docs.packaging  docs/packaging.md's packages against a `cmake --install --component` of each
#                 component into a temporary prefix: every file where the page puts it
#                 (tests/docs/packaging_test.py, about 1 s; what this build did not make is skipped)
#   docs.engine_plugins  the Unity package's, the Unreal plug-in's and the viewer's docs against
#                 their sources: the sample's fields and defaults, samples, versions, asmdefs,
#                 the Live Link settings, the default URIs (tests/docs/engine_plugins_test.py,
#                 static)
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
add_test(NAME docs.dependencies
         COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/dependencies_test.py
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.dependencies PROPERTIES LABELS docs)
add_test(NAME docs.packaging
         COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/packaging_test.py
                 ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.packaging PROPERTIES LABELS docs TIMEOUT 120)
add_test(NAME docs.engine_plugins
         COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/engine_plugins_test.py
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.engine_plugins PROPERTIES LABELS docs)

if(TARGET glovekit_cli)
  foreach(name IN ITEMS gkrec gkrec_written wire pose_csv angles_csv raw_imu_csv imu_csv
                        calibration_file calibration_blob conventions)
    add_test(NAME docs.format_${name}
             COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/formats_test.py
                     $<TARGET_FILE:glovekit_cli> ${PROJECT_SOURCE_DIR} ${name})
    set_tests_properties(docs.format_${name} PROPERTIES LABELS docs TIMEOUT 120)
  endforeach()
  foreach(name IN ITEMS stream values compact hello firmware)
    add_test(NAME docs.device_${name}
             COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/device_test.py
                     $<TARGET_FILE:glovekit_cli> ${PROJECT_SOURCE_DIR} ${name})
    set_tests_properties(docs.device_${name} PROPERTIES LABELS docs TIMEOUT 120
                         ENVIRONMENT "GLOVEKIT_LIBRARY=$<TARGET_FILE:glovekit>")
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
  if(TARGET glovekitd)
    foreach(name IN ITEMS unix poses ended requests tcp refusals daemon clients client_errors
                          fake_service hostile_replies one_side)
      add_test(NAME docs.service_${name}
               COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/service_doc_test.py
                       $<TARGET_FILE:glovekitd> $<TARGET_FILE:glovekit_cli> ${name})
      set_tests_properties(docs.service_${name} PROPERTIES LABELS "docs;service" TIMEOUT 120
                           ENVIRONMENT "GLOVEKIT_LIBRARY=$<TARGET_FILE:glovekit>")
    endforeach()
  endif()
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
  add_test(NAME docs.python_readme
           COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/python_readme_test.py
                   $<TARGET_FILE:glovekit_cli> $<TARGET_FILE:glovekit> ${PROJECT_SOURCE_DIR})
  set_tests_properties(docs.python_readme PROPERTIES LABELS docs TIMEOUT 120)
endif()
# bindings/ (the target gk_abi_json) comes after tests/: its output by its path.
if(GK_BUILD_BINDINGS AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME docs.api_stability
           COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/api_stability_test.py
                   ${PROJECT_BINARY_DIR}/bindings/glovekit-abi.json $<TARGET_FILE:glovekit>
                   ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
  set_tests_properties(docs.api_stability PROPERTIES LABELS docs)
  add_test(NAME docs.threading
           COMMAND ${GK_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/threading_test.py
                   $<TARGET_FILE:glovekit> ${PROJECT_SOURCE_DIR})
  set_tests_properties(docs.threading PROPERTIES LABELS docs TIMEOUT 120)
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
