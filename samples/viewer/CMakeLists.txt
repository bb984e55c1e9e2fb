# SPDX-License-Identifier: Apache-2.0
# The desktop viewer: GLFW, OpenGL 3.3 core loaded by libepoxy, Dear ImGui (Debian's libimgui-dev,
# whose libimgui.a already holds the GLFW and OpenGL 3 backends), libpng for screenshots. Like
# every sample it uses only the public C API. Skipped, with a message, when a library is missing.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(GK_VIEWER_DEPS QUIET IMPORTED_TARGET glfw3 epoxy imgui libpng)
endif()
find_package(CLI11 QUIET)
find_package(nlohmann_json QUIET)
if(NOT GK_VIEWER_DEPS_FOUND OR NOT CLI11_FOUND OR NOT nlohmann_json_FOUND)
  message(STATUS "gk_viewer not built: it needs pkg-config modules glfw3, epoxy, imgui and libpng "
                 "(apt install libglfw3-dev libepoxy-dev libimgui-dev libpng-dev), CLI11 and "
                 "nlohmann-json")
  return()
endif()

add_executable(gk_viewer main.cpp session.cpp scene.cpp renderer.cpp ui.cpp capture.cpp)
target_include_directories(gk_viewer PRIVATE ${PROJECT_SOURCE_DIR}/samples)
# Third-party headers as system headers: our warning flags apply to our code only.
pkg_get_variable(GK_IMGUI_INCLUDEDIR imgui includedir)
target_include_directories(gk_viewer SYSTEM PRIVATE ${GK_VIEWER_DEPS_INCLUDE_DIRS}
                                                    ${GK_IMGUI_INCLUDEDIR}/backends)
target_link_libraries(gk_viewer PRIVATE glovekit PkgConfig::GK_VIEWER_DEPS CLI11::CLI11
                                        nlohmann_json::nlohmann_json gk_files gk_warnings)

if(NOT GK_BUILD_TESTS)
  return()
endif()

# The screenshot checker: reads the PNG and the sidecar, projects the pose itself.
add_executable(gk_viewer_check tests/check_screenshot.cpp)
target_include_directories(gk_viewer_check SYSTEM PRIVATE ${GK_VIEWER_DEPS_INCLUDE_DIRS})
target_link_libraries(gk_viewer_check PRIVATE PkgConfig::GK_VIEWER_DEPS
                                              nlohmann_json::nlohmann_json gk_warnings)

find_program(GK_XVFB_RUN xvfb-run)
if(NOT GK_XVFB_RUN)
  message(STATUS "viewer.screenshot test not added: xvfb-run is missing (apt install xvfb xauth)")
else()
  # Faster than real time and a finite stream (frames=...): the pose in the picture is the last
  # one of a fixed script, wherever the machine's load puts the frames.
  # Default sensor errors (as every sample's); the pose calibration's holds on them need the
  # stillness detection of issue 19 item 1.
  set(GK_VIEWER_TEST_URI "sim://?seed=1&realtime=0&frames=5300")
  add_test(NAME viewer.screenshot
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/screenshot_test.sh
                   $<TARGET_FILE:gk_viewer> $<TARGET_FILE:gk_viewer_check>
                   ${CMAKE_CURRENT_BINARY_DIR}/screenshot "${GK_VIEWER_TEST_URI}" --record)
  # RESOURCE_LOCK: one Xvfb at a time (`xvfb-run -a` picks a free display, racily).
  set_tests_properties(viewer.screenshot PROPERTIES LABELS viewer TIMEOUT 60
                       FIXTURES_SETUP gk_viewer_recording RESOURCE_LOCK gk_viewer_xvfb)
  # The recording made by viewer.screenshot, opened as replay://: its gloves calibrate again from
  # the recorded holds and the picture shows the recorded pose.
  add_test(NAME viewer.replay
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/screenshot_test.sh
                   $<TARGET_FILE:gk_viewer> $<TARGET_FILE:gk_viewer_check>
                   ${CMAKE_CURRENT_BINARY_DIR}/replay
                   "replay://${CMAKE_CURRENT_BINARY_DIR}/screenshot/take.gkrec?realtime=0"
                   --same-pose ${CMAKE_CURRENT_BINARY_DIR}/screenshot/viewer.json)
  set_tests_properties(viewer.replay PROPERTIES LABELS viewer TIMEOUT 60
                       FIXTURES_REQUIRED gk_viewer_recording RESOURCE_LOCK gk_viewer_xvfb)
  # The wizard's Finish: the pose run does not finish by itself, the viewer calls
  # gk_calibration_finish() as its Finish button does; without it there would be no pose. Poses
  # are solved from the frames after the finish, so the stream goes on (no frames=N) and the
  # picture is of a pose of the moment. motion=calibration: the N-pose and forward-pose holds,
  # then the rest pose, held for as long as the stream goes on, so the pose of the moment is the
  # same whatever the load. With the default motion it was whatever moment of the seeded script
  # the faster-than-real-time stream had reached at the capture (180-320 s of script, depending
  # on the load), and in the arm swings a hand is outside the 3D view: 35-38 of the 54 joints in
  # view, "fewer than 40" (5 of 120 runs under load).
  add_test(NAME viewer.manual_finish
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/screenshot_test.sh
                   $<TARGET_FILE:gk_viewer> $<TARGET_FILE:gk_viewer_check>
                   ${CMAKE_CURRENT_BINARY_DIR}/manual_finish
                   "sim://?seed=1&realtime=0&motion=calibration"
                   --viewer-arg --manual-finish --live)
  set_tests_properties(viewer.manual_finish PROPERTIES LABELS viewer TIMEOUT 60
                       RESOURCE_LOCK gk_viewer_xvfb)
  # The Re-centre button (--recenter 3 presses it 3 s after every glove has a pose):
  # motion=calibration moves to the relaxed rest pose in the 2 s after the forward-pose hold and
  # holds it, arms hanging, so the re-centre's second is still; real time, so that the script
  # runs at its pace. Its outcome is printed: "re-centred: forward turned ... deg".
  add_test(NAME viewer.recenter
           COMMAND ${GK_XVFB_RUN} -a -s "-screen 0 1600x900x24"
                   $<TARGET_FILE:gk_viewer> "sim://?seed=1&motion=calibration"
                   --recenter 3 --screenshot ${CMAKE_CURRENT_BINARY_DIR}/recenter.png --frames 100)
  set_tests_properties(viewer.recenter PROPERTIES LABELS viewer TIMEOUT 90
                       PASS_REGULAR_EXPRESSION "gk_viewer: re-centred: forward turned"
                       RESOURCE_LOCK gk_viewer_xvfb)
  # The camera that follows a hand (--follow, as the bar's buttons and the F key set it): it
  # turns about that palm, drawn in the middle of the view; each glove's panel is on the side of
  # the window where its shoulder is drawn (samples/viewer/tests/follow_test.py).
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  foreach(side IN ITEMS left right)
    add_test(NAME viewer.follow_${side}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/tests/follow_test.py
                     ${GK_XVFB_RUN} $<TARGET_FILE:gk_viewer>
                     ${CMAKE_CURRENT_BINARY_DIR}/follow_${side} ${side})
    set_tests_properties(viewer.follow_${side} PROPERTIES LABELS viewer TIMEOUT 90
                         RESOURCE_LOCK gk_viewer_xvfb)
  endforeach()
endif()

# Bad input: a clear message and a non-zero exit, before any window opens (no display needed).
set(GK_VIEWER_FAIL bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/expect_failure.sh)
set(GK_VIEWER_OUT ${CMAKE_CURRENT_BINARY_DIR}/bad.png)
foreach(case IN ITEMS
        "unknown_uri|1|cannot open device 'nope://glove'|nope://glove --screenshot ${GK_VIEWER_OUT} --frames 2"
        "bad_sim_parameter|1|cannot open device 'sim://[?]motion=dance'.*motion|sim://?motion=dance --screenshot ${GK_VIEWER_OUT} --frames 2"
        "missing_recording|1|cannot open device 'replay:///nonexistent/x.gkrec'|replay:///nonexistent/x.gkrec --frames 2"
        "screenshot_dir_missing|1|cannot write the screenshot '/nonexistent-dir/x.png': the directory '/nonexistent-dir' does not exist|--screenshot /nonexistent-dir/x.png --frames 2"
        "screenshot_is_directory|1|cannot write the screenshot '/tmp': '/tmp' is a directory|--screenshot /tmp --frames 2"
        "screenshot_under_a_file|1|cannot write the screenshot '/etc/hostname/x.png': '/etc/hostname' is not a directory|--screenshot /etc/hostname/x.png --frames 2"
        "frames_not_a_number|2|--frames: 'abc' is not a positive whole number|--screenshot ${GK_VIEWER_OUT} --frames abc"
        "frames_zero|2|--frames: '0' is not a positive whole number|--screenshot ${GK_VIEWER_OUT} --frames 0"
        "frames_negative|2|--frames: '-3' is not a positive whole number|--screenshot ${GK_VIEWER_OUT} --frames -3"
        "frames_fraction|2|--frames: '1.5' is not a positive whole number|--screenshot ${GK_VIEWER_OUT} --frames 1.5"
        "frames_missing_value|2|--frames|--screenshot ${GK_VIEWER_OUT} --frames"
        "screenshot_without_frames|2|--screenshot needs --frames|--screenshot ${GK_VIEWER_OUT}"
        "record_dir_missing|1|cannot record to '/nonexistent-dir/x.gkrec': the directory|--record /nonexistent-dir/x.gkrec --frames 2"
        "unknown_option|2|--colour|--colour red"
        "follow_unknown_side|2|--follow: must be none, left or right, got 'middle'|--follow middle --frames 2")
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 name)
  list(GET parts 1 code)
  list(GET parts 2 pattern)
  list(GET parts 3 args)
  separate_arguments(args UNIX_COMMAND "${args}")
  add_test(NAME viewer.bad_input.${name}
           COMMAND ${GK_VIEWER_FAIL} ${code} "${pattern}" $<TARGET_FILE:gk_viewer> ${args})
  set_tests_properties(viewer.bad_input.${name} PROPERTIES LABELS viewer TIMEOUT 20)
endforeach()
