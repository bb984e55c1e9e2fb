# SPDX-License-Identifier: Apache-2.0
# VMC over OSC (docs/vmc.md "How it is tested"): judged by liblo (python3-liblo, oscdump), not by
# our own parser. Needs gk_vmc (samples/vmc, liblo) and Debian's /usr/bin/python3 with liblo and
# numpy.
if(NOT TARGET gk_vmc)
  return()
endif()
# The documented signs as physical postures, and the target parser (no network, no Python).
gk_test(gk_vmc_tests SOURCES vmc_signs_test.cpp LIBS gk_vmc glovekit LABELS "unit;vmc")
add_executable(gk_vmc_feed vmc_feed.cpp)
target_link_libraries(gk_vmc_feed PRIVATE gk_vmc glovekit gk_files Threads::Threads gk_warnings)

find_program(GK_VMC_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(GK_VMC_PYTHON3)
  execute_process(COMMAND ${GK_VMC_PYTHON3} -c "import liblo, numpy" RESULT_VARIABLE gk_vmc_py
                  OUTPUT_QUIET ERROR_QUIET)
endif()
if(NOT GK_VMC_PYTHON3 OR NOT gk_vmc_py EQUAL 0)
  message(STATUS "tests/vmc: no liblo or numpy for /usr/bin/python3 (python3-liblo, "
                 "python3-numpy); the vmc tests are skipped")
  return()
endif()
# Both simulated gloves with their realistic sensor errors, read as fast as the feed paces them
# (100 poses per second per side), to two targets.
add_test(NAME vmc.every_bone_every_frame
         COMMAND ${GK_VMC_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/vmc_judge.py
                 $<TARGET_FILE:gk_vmc_feed> --uri "sim://?realtime=0&seed=3" --targets 2
                 --poses 300 --rate 100)
set_tests_properties(vmc.every_bone_every_frame PROPERTIES LABELS "vmc" TIMEOUT 120)
# The figures of docs/vmc.md: the simulated gloves in real time at the device rate (100 Hz), 1000
# poses per side to 2 targets; bundles and messages decoded per target, worst rotation error.
add_test(NAME eval.vmc_device_rate
         COMMAND ${GK_VMC_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/vmc_judge.py
                 $<TARGET_FILE:gk_vmc_feed> --uri "sim://?rate=100&seed=1" --targets 2
                 --poses 1000 --rate 0 --figures)
set_tests_properties(eval.vmc_device_rate PROPERTIES LABELS "eval" TIMEOUT 180)
# The datagrams themselves (bundle, time tag, size, order), the documented signs of the simulated
# wearer's forward and rest poses, and glovekitd --vmc's rate, from the raw UDP datagrams with an
# OSC 1.0 decoder of the test's own (stdlib): what liblo's unpacking hides from the judge above.
if(TARGET glovekit_cli AND TARGET glovekitd)
  foreach(name IN ITEMS datagrams service_rate service_calibrates)
    add_test(NAME vmc.doc_${name}
             COMMAND ${GK_VMC_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/vmc_doc_test.py
                     $<TARGET_FILE:glovekit_cli> $<TARGET_FILE:glovekitd> ${name})
    set_tests_properties(vmc.doc_${name} PROPERTIES LABELS "vmc;docs" TIMEOUT 120)
  endforeach()
endif()
find_program(GK_OSCDUMP oscdump)
if(TARGET glovekit_cli)
  set(gk_vmc_cli_tests bad_targets)
  if(GK_OSCDUMP)
    list(APPEND gk_vmc_cli_tests cli_oscdump)
  else()
    message(STATUS "tests/vmc: no oscdump (liblo-tools); vmc.cli_oscdump skipped")
  endif()
  foreach(name IN LISTS gk_vmc_cli_tests)
    add_test(NAME vmc.${name}
             COMMAND ${GK_VMC_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/vmc_cli_test.py
                     $<TARGET_FILE:glovekit_cli> ${name} ${GK_OSCDUMP})
    set_tests_properties(vmc.${name} PROPERTIES LABELS "vmc" TIMEOUT 120)
  endforeach()
endif()
