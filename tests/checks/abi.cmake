# SPDX-License-Identifier: Apache-2.0
# ctest abi.abidiff: the ABI of the built libglovekit.so equals the baseline committed in
# sdk/abi/libglovekit.abi, and the baseline was made for the version in the header.
#
#   cmake -DABIDIFF=<abidiff> -DLIBRARY=<libglovekit.so> -DBASELINE=<sdk/abi/libglovekit.abi>
#         -DBASELINE_VERSION_FILE=<sdk/abi/libglovekit.abi.version>
#         -DVERSION=<MAJOR.MINOR.PATCH> -P abi.cmake
#
# abidiff's exit status is a bit mask (1 error, 2 usage error, 4 ABI change, 8 incompatible ABI
# change); any non-zero value fails, so appending a function (4) fails as much as changing a
# struct (4|8) does, until the baseline is regenerated on purpose with
# scripts/update-abi-baseline.sh together with the version bump (docs/api-stability.md).
# The baseline holds only the exported gk_* functions and the types defined in the public headers
# (abidw --headers-dir --drop-private-types --exported-interfaces-only) and no locations or build
# paths. abidiff compares the functions with exported symbols and the types reachable from them,
# so the engine's internals, the build path and the optimisation level do not enter the
# comparison. The library side is deliberately NOT filtered with --headers-dir2: the baseline has
# no locations, and abidiff then suppresses every change of a header-defined type (checked: a
# member inserted into gk_init_options passed with --headers-dir2 and fails without it).
cmake_minimum_required(VERSION 3.25)

foreach(var ABIDIFF LIBRARY BASELINE BASELINE_VERSION_FILE VERSION)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "abi.cmake: ${var} not set")
  endif()
endforeach()

set(fix_hint
    "If the change is intended: bump GK_VERSION_MINOR (appended functions or members) or "
    "GK_VERSION_MAJOR (a break) in sdk/include/glovekit/glovekit.h, rebuild, run "
    "scripts/update-abi-baseline.sh <build-dir>, and commit header and baseline together "
    "(docs/api-stability.md).")
string(JOIN "" fix_hint ${fix_hint})

if(NOT EXISTS ${BASELINE} OR NOT EXISTS ${BASELINE_VERSION_FILE})
  message(FATAL_ERROR "abi.abidiff: no baseline ${BASELINE} (+ .version). ${fix_hint}")
endif()

file(STRINGS ${BASELINE_VERSION_FILE} baseline_version LIMIT_COUNT 1)
string(STRIP "${baseline_version}" baseline_version)

execute_process(
  COMMAND ${ABIDIFF} ${BASELINE} ${LIBRARY}
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)

if(NOT rc EQUAL 0)
  set(meaning "")
  if(NOT rc MATCHES "^[0-9]+$")
    set(meaning "abidiff did not run (${rc})")
  else()
    foreach(bit_name IN ITEMS "1:ERROR" "2:USAGE_ERROR" "4:ABI_CHANGE" "8:ABI_INCOMPATIBLE_CHANGE")
      string(REPLACE ":" ";" bit_name ${bit_name})
      list(GET bit_name 0 bit)
      list(GET bit_name 1 name)
      math(EXPR set_bit "${rc} & ${bit}")
      if(set_bit)
        list(APPEND meaning ABIDIFF_${name})
      endif()
    endforeach()
  endif()
  message(FATAL_ERROR "abi.abidiff: libglovekit's ABI differs from the baseline "
                      "${BASELINE} (abidiff exit ${rc}: ${meaning}).\n${out}\n${fix_hint}")
endif()

if(NOT baseline_version STREQUAL VERSION)
  message(FATAL_ERROR "abi.abidiff: the ABI is unchanged, but the baseline was made for version "
                      "${baseline_version} and the header says ${VERSION}. Run "
                      "scripts/update-abi-baseline.sh <build-dir> to record the new version "
                      "(docs/api-stability.md).")
endif()
message(STATUS "abi.abidiff: ${LIBRARY} matches ${BASELINE} (version ${VERSION})")
