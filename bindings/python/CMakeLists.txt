# SPDX-License-Identifier: Apache-2.0
# The Python binding (issue 10 items 4 and 5): the glovekit package over ctypes, tested with
# pytest under Debian's python3 against the real libglovekit and sim://, and checked against
# the C API's description (glovekit-abi.json) so that a header change it misses fails here.
# One ctest per test file (label `python`), so that ctest -j runs them side by side.
find_program(GK_DEBIAN_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT GK_DEBIAN_PYTHON3)
  message(STATUS "bindings/python: no /usr/bin/python3 (Debian's python3); skipped")
  return()
endif()
execute_process(COMMAND ${GK_DEBIAN_PYTHON3} -c "import numpy, pytest, matplotlib"
                RESULT_VARIABLE gk_py_modules OUTPUT_QUIET ERROR_QUIET)
if(NOT gk_py_modules EQUAL 0)
  message(STATUS "bindings/python: python3-numpy, python3-pytest or python3-matplotlib "
                 "missing (scripts/setup.sh installs them); skipped")
  return()
endif()

set(gk_py_env
    GLOVEKIT_LIBRARY=$<TARGET_FILE:glovekit>
    GK_ABI_JSON=${GK_ABI_JSON}
    GK_CC=${CMAKE_C_COMPILER}
    GK_CLANG=${GK_CLANG}
    GLOVEKIT_FIGURE_DIR=${CMAKE_CURRENT_BINARY_DIR}/figures
    MPLBACKEND=Agg
    PYTHONDONTWRITEBYTECODE=1)
# test_angles.py makes its recordings and angles CSVs with the glovekit CLI.
if(TARGET glovekit_cli)
  list(APPEND gk_py_env GLOVEKIT_CLI=$<TARGET_FILE:glovekit_cli>)
endif()
foreach(part abi device calibration recenter readme sim_filter firmware plots install
             angle_convention angles wheel)
  add_test(NAME python.${part}
           COMMAND ${GK_DEBIAN_PYTHON3} -m pytest -q -p no:cacheprovider
                   --basetemp=${CMAKE_CURRENT_BINARY_DIR}/pytest-${part}
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_${part}.py
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python.${part} PROPERTIES LABELS python ENVIRONMENT "${gk_py_env}"
                                                 TIMEOUT 300)
endforeach()
