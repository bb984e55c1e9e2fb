# SPDX-License-Identifier: Apache-2.0
# ctest symbols.exports: the dynamic symbol table of libglovekit.so is exactly the GK_API functions
# of the public headers.
#
#   cmake -DLIBRARY=<libglovekit.so> -DNM=<nm> -DREADELF=<readelf> -DINCLUDE_DIR=<sdk/include>
#         -DVERSION_SCRIPT=<glovekit.map> -DSONAME=<libglovekit.so.N> -P symbols.cmake
#
# Rules, each reported separately:
# 1. `nm -D --defined-only` lists only (a) functions (type T) named gk_* and bound to a version node
#    of the version script, and (b) the version nodes themselves: GNU ld adds one absolute symbol
#    (type A, value 0) per node of a --version-script, e.g. `GLOVEKIT_0`. Nothing else: no data
#    symbols, no weak or unique C++ runtime symbols, no internals.
# 2. Every function declared `GK_API ... gk_name(` in INCLUDE_DIR/glovekit/*.h is exported, and
#    every exported gk_* function is declared so (compared both ways).
# 3. The SONAME is SONAME (libglovekit.so.<major>).
cmake_minimum_required(VERSION 3.25)

foreach(var LIBRARY NM READELF INCLUDE_DIR VERSION_SCRIPT SONAME)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "symbols.cmake: ${var} not set")
  endif()
endforeach()

set(problems "")

# --- version nodes of the version script: `NAME {` or `NAME { ... } PARENT;` -------------------
file(READ ${VERSION_SCRIPT} map_text)
string(REGEX REPLACE "/\\*([^*]|\\*+[^*/])*\\*+/" "" map_text "${map_text}")
string(REGEX MATCHALL "[A-Za-z_][A-Za-z0-9_.]*[ \t\r\n]*{" node_matches "${map_text}")
set(version_nodes "")
foreach(m IN LISTS node_matches)
  string(REGEX REPLACE "[ \t\r\n]*{$" "" node "${m}")
  list(APPEND version_nodes ${node})
endforeach()
if(NOT version_nodes)
  message(FATAL_ERROR "symbols.exports: no version node found in ${VERSION_SCRIPT}")
endif()

# --- declared API: GK_API ... gk_name( in every public header ----------------------------------
file(GLOB headers ${INCLUDE_DIR}/glovekit/*.h ${INCLUDE_DIR}/glovekit/*.hpp)
set(declared "")
foreach(header IN LISTS headers)
  file(READ ${header} text)
  # Drop comments and preprocessor lines (where GK_API itself is defined) before matching.
  string(REGEX REPLACE "/\\*([^*]|\\*+[^*/])*\\*+/" " " text "${text}")
  string(REGEX REPLACE "//[^\n]*" " " text "${text}")
  string(REPLACE "\\\n" " " text "${text}")
  string(REGEX REPLACE "(^|\n)[ \t]*#[^\n]*" "\n" text "${text}")
  string(REGEX MATCHALL "GK_API[^;{}()]*[^A-Za-z0-9_]gk_[A-Za-z0-9_]+[ \t\r\n]*\\(" decls "${text}")
  foreach(decl IN LISTS decls)
    string(REGEX MATCH "gk_[A-Za-z0-9_]+[ \t\r\n]*\\($" name "${decl}")
    string(REGEX REPLACE "[ \t\r\n]*\\($" "" name "${name}")
    list(APPEND declared ${name})
  endforeach()
endforeach()
list(REMOVE_DUPLICATES declared)
list(SORT declared)
if(NOT declared)
  message(FATAL_ERROR "symbols.exports: no GK_API function found in ${INCLUDE_DIR}/glovekit")
endif()

# --- exported: nm -D --defined-only -------------------------------------------------------------
execute_process(COMMAND ${NM} -D --defined-only ${LIBRARY}
  RESULT_VARIABLE rc OUTPUT_VARIABLE nm_out ERROR_VARIABLE nm_err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "symbols.exports: ${NM} -D --defined-only ${LIBRARY} failed:\n${nm_err}")
endif()
string(REPLACE "\n" ";" nm_lines "${nm_out}")
set(exported "")
set(nodes_seen "")
foreach(line IN LISTS nm_lines)
  if(line STREQUAL "")
    continue()
  endif()
  if(NOT line MATCHES "^([0-9a-fA-F]+) +([A-Za-z?]) +([^ @]+)(@@?([^ ]+))?$")
    string(APPEND problems "  unparsed nm line: '${line}'\n")
    continue()
  endif()
  set(value ${CMAKE_MATCH_1})
  set(type ${CMAKE_MATCH_2})
  set(name ${CMAKE_MATCH_3})
  set(node "${CMAKE_MATCH_5}")
  if(type STREQUAL "A" AND name IN_LIST version_nodes AND value MATCHES "^0+$")
    list(APPEND nodes_seen ${name})
  elseif(type STREQUAL "T" AND name MATCHES "^gk_")
    if(NOT node IN_LIST version_nodes)
      string(APPEND problems
             "  ${name} is not bound to a version node of the version script (nm: '${line}')\n")
    endif()
    list(APPEND exported ${name})
  else()
    string(APPEND problems "  not allowed in the dynamic symbol table: '${line}'\n")
  endif()
endforeach()
list(SORT exported)

foreach(name IN LISTS declared)
  if(NOT name IN_LIST exported)
    string(APPEND problems "  declared GK_API in the headers but not exported: ${name}\n")
  endif()
endforeach()
foreach(name IN LISTS exported)
  if(NOT name IN_LIST declared)
    string(APPEND problems "  exported but not declared GK_API in the headers: ${name}\n")
  endif()
endforeach()

# --- SONAME -------------------------------------------------------------------------------------
execute_process(COMMAND ${READELF} -d ${LIBRARY} RESULT_VARIABLE rc OUTPUT_VARIABLE dyn)
if(NOT dyn MATCHES "\\(SONAME\\)[^\n]*\\[([^]\n]*)\\]")
  string(APPEND problems "  no SONAME in ${LIBRARY}\n")
elseif(NOT CMAKE_MATCH_1 STREQUAL SONAME)
  string(APPEND problems "  SONAME is '${CMAKE_MATCH_1}', expected '${SONAME}'\n")
endif()

list(LENGTH exported n_exported)
list(LENGTH declared n_declared)
if(NOT problems STREQUAL "")
  message(FATAL_ERROR "symbols.exports failed for ${LIBRARY}:\n${problems}"
                      "nm -D --defined-only output:\n${nm_out}")
endif()
list(JOIN exported " " exported_text)
message(STATUS "symbols.exports: ${n_exported} gk_* functions exported = ${n_declared} declared "
               "GK_API; version nodes ${nodes_seen}; SONAME ${SONAME}\n  ${exported_text}")
