# SPDX-License-Identifier: Apache-2.0
# Project-wide checks, each a ctest test with label `checks`, so that the README's test command
# (`ctest --preset dev`) runs them all. Each check is a CMake script here that reads the tree when
# it runs, so headers, functions and files that later issues add are covered without editing this
# file. Every check prints what it compared on success and why it failed otherwise.
#
#   header.c99, header.cxx   public headers compiled alone, C99 / C++11 / C++20, gcc and clang
#   symbols.exports          nm -D of libglovekit.so == the GK_API functions of the headers
#   docs.doxygen             Doxygen, warnings are errors: no undocumented public symbol
#   install.consumers        install to a prefix; find_package and pkg-config consumers use it
#   abi.abidiff              abidiff against the baseline sdk/abi/libglovekit.abi
#   format.check             clang-format 14 over all C/C++ sources (scripts/check-format.sh)
#   files.no_raw_writers     no file writer outside sdk/src/util/files (label unit, see below)
#   commits.subjects         commit subjects of at most 72 characters (docs/conventions.md)
#   includes.stages          no include cycle among the public headers; each stage of sdk/src
#                            includes only its own and its dependencies' headers (includes.py)
#   licence.spdx             every source file names its licence, Apache-2.0, in an SPDX line
#                            (scripts/spdx-headers.py; README "Licence and data")

set(_gk_checks_work ${CMAKE_CURRENT_BINARY_DIR}/work)
# Doxygen makes its OUTPUT_DIRECTORY but not the parents: docs.doxygen run alone (ctest -R docs)
# in a fresh build directory found no work/ when no other check had made it yet.
file(MAKE_DIRECTORY ${_gk_checks_work})
set(_gk_include_dir ${PROJECT_SOURCE_DIR}/sdk/include)

function(gk_check name)
  add_test(NAME ${name} ${ARGN})
  set_tests_properties(${name} PROPERTIES LABELS checks)
endfunction()

# --- header.c99 / header.cxx --------------------------------------------------------------------
# Every C and C++ compiler of the machine, each once (gcc and clang by default).
set(_gk_c_compilers ${CMAKE_C_COMPILER})
set(_gk_cxx_compilers ${CMAKE_CXX_COMPILER})
find_program(GK_GCC NAMES gcc)
find_program(GK_GXX NAMES g++)
find_program(GK_CLANG NAMES clang)
find_program(GK_CLANGXX NAMES clang++)
foreach(pair IN ITEMS "C:GK_GCC" "C:GK_CLANG" "CXX:GK_GXX" "CXX:GK_CLANGXX")
  string(REPLACE ":" ";" pair ${pair})
  list(GET pair 0 lang)
  list(GET pair 1 var)
  if(NOT ${var})
    continue()
  endif()
  string(TOLOWER ${lang} lang_lower)
  set(known_real "")
  foreach(known IN LISTS _gk_${lang_lower}_compilers)
    file(REAL_PATH ${known} real)
    list(APPEND known_real ${real})
  endforeach()
  file(REAL_PATH ${${var}} real)
  if(NOT real IN_LIST known_real)
    list(APPEND _gk_${lang_lower}_compilers ${${var}})
  endif()
endforeach()

# add_test splits lists into arguments, so the compiler lists travel comma-separated.
list(JOIN _gk_c_compilers "," _gk_c_compilers)
list(JOIN _gk_cxx_compilers "," _gk_cxx_compilers)
gk_check(header.c99 COMMAND ${CMAKE_COMMAND}
  -DMODE=c99 -DINCLUDE_DIR=${_gk_include_dir} -DCOMPILERS=${_gk_c_compilers}
  -DUSAGE_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/header_usage.c -DWORK_DIR=${_gk_checks_work}/header.c99
  -P ${CMAKE_CURRENT_SOURCE_DIR}/header.cmake)
gk_check(header.cxx COMMAND ${CMAKE_COMMAND}
  -DMODE=cxx -DINCLUDE_DIR=${_gk_include_dir} -DCOMPILERS=${_gk_cxx_compilers}
  -DUSAGE_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/header_usage.c -DWORK_DIR=${_gk_checks_work}/header.cxx
  -P ${CMAKE_CURRENT_SOURCE_DIR}/header.cmake)

# --- symbols.exports ----------------------------------------------------------------------------
gk_check(symbols.exports COMMAND ${CMAKE_COMMAND}
  -DLIBRARY=$<TARGET_FILE:glovekit> -DNM=${CMAKE_NM} -DREADELF=${CMAKE_READELF}
  -DINCLUDE_DIR=${_gk_include_dir} -DVERSION_SCRIPT=${PROJECT_SOURCE_DIR}/sdk/src/capi/glovekit.map
  -DSONAME=$<TARGET_SONAME_FILE_NAME:glovekit>
  -P ${CMAKE_CURRENT_SOURCE_DIR}/symbols.cmake)

# --- docs.doxygen -------------------------------------------------------------------------------
find_package(Doxygen 1.9 REQUIRED)
set(GK_DOXYGEN_OUTPUT_DIR ${_gk_checks_work}/doxygen)
set(GK_DOXYGEN_WARN_AS_ERROR FAIL_ON_WARNINGS)
set(GK_DOXYGEN_HAVE_DOT NO)  # graphs add time and no warnings; the docs target draws them
# The interpreter of docs/doxygen_filter.py (docs/Doxyfile.in): Debian's, not a shim on PATH.
find_program(GK_DOXYGEN_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT GK_DOXYGEN_PYTHON3)
  set(GK_DOXYGEN_PYTHON3 python3)
endif()
configure_file(${PROJECT_SOURCE_DIR}/docs/Doxyfile.in ${CMAKE_CURRENT_BINARY_DIR}/Doxyfile.strict
               @ONLY)
gk_check(docs.doxygen COMMAND Doxygen::doxygen ${CMAKE_CURRENT_BINARY_DIR}/Doxyfile.strict
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
# Doxygen prints warnings and still exits 0 under some failures; a warning line fails too.
set_tests_properties(docs.doxygen PROPERTIES FAIL_REGULAR_EXPRESSION "warning:|error:")

# --- install.consumers --------------------------------------------------------------------------
find_program(GK_MAKE NAMES make gmake REQUIRED)
find_program(GK_PKG_CONFIG NAMES pkg-config pkgconf REQUIRED)
if(TARGET glovekit_cli)
  set(_gk_have_cli ON)
else()
  set(_gk_have_cli OFF)
endif()
gk_check(install.consumers COMMAND ${CMAKE_COMMAND}
  -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
  -DWORK_DIR=${_gk_checks_work}/install -DVERSION=${PROJECT_VERSION}
  -DLIBDIR=${CMAKE_INSTALL_LIBDIR} -DGENERATOR=${CMAKE_GENERATOR}
  -DCXX=${CMAKE_CXX_COMPILER} -DCC=${CMAKE_C_COMPILER} -DMAKE=${GK_MAKE}
  -DPKG_CONFIG=${GK_PKG_CONFIG} -DHAVE_CLI=${_gk_have_cli}
  -P ${CMAKE_CURRENT_SOURCE_DIR}/install_consumers.cmake)

# (The Debian packages are checked from the release preset by scripts/package-test.sh: lintian,
# dpkg -i, consumers of the installed packages; docs/packaging.md.)

# --- abi.abidiff --------------------------------------------------------------------------------
# The baseline is written from a -g build; a build without debug info has no types to compare,
# so there the check is reported as skipped rather than passing vacuously.
find_program(GK_ABIDIFF NAMES abidiff REQUIRED)  # package abigail-tools
string(TOUPPER "${CMAKE_BUILD_TYPE}" _gk_build_type)
set(_gk_flags "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_gk_build_type}}")
if(_gk_flags MATCHES "(^| )-g[0-9]*( |$)")
  gk_check(abi.abidiff COMMAND ${CMAKE_COMMAND}
    -DABIDIFF=${GK_ABIDIFF} -DLIBRARY=$<TARGET_FILE:glovekit>
    -DBASELINE=${PROJECT_SOURCE_DIR}/sdk/abi/libglovekit.abi
    -DBASELINE_VERSION_FILE=${PROJECT_SOURCE_DIR}/sdk/abi/libglovekit.abi.version
    -DVERSION=${PROJECT_VERSION}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/abi.cmake)
else()
  gk_check(abi.abidiff COMMAND ${CMAKE_COMMAND} -E echo
    "abi.abidiff skipped: build type '${CMAKE_BUILD_TYPE}' has no -g; use the dev preset")
  set_tests_properties(abi.abidiff PROPERTIES SKIP_REGULAR_EXPRESSION "abi.abidiff skipped")
endif()

# --- format.check and the `format` target -------------------------------------------------------
gk_check(format.check COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check-format.sh
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
add_custom_target(format
  COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check-format.sh --fix
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  COMMENT "clang-format 14 -i over every C/C++ source (scripts/check-format.sh --fix)"
  VERBATIM)

# --- files.no_raw_writers -----------------------------------------------------------------------
# One way to write a file (STYLE.md 17): no fopen(..., "w"), ofstream, open(O_CREAT), CreateFile
# in sdk/ and samples/ outside sdk/src/util/files (no_raw_writers.py names file:line of any).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME files.no_raw_writers
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/no_raw_writers.py
                   ${PROJECT_SOURCE_DIR}/sdk ${PROJECT_SOURCE_DIR}/samples)
  set_tests_properties(files.no_raw_writers PROPERTIES LABELS unit)
endif()

# --- includes.stages ----------------------------------------------------------------------------
# The public headers include each other without a cycle, and each stage includes only the headers
# of the stages it depends on (includes.py names file:line of any other). The dependencies are the
# configured ones: gk_stage() records each stage's DEPENDS.
if(Python3_Interpreter_FOUND)
  get_property(_gk_built GLOBAL PROPERTY GK_BUILT_STAGES)
  set(_gk_stage_graph "")
  foreach(stage IN LISTS GK_STAGES)
    get_property(deps GLOBAL PROPERTY GK_STAGE_DEPENDS_${stage})
    list(JOIN deps "," deps)
    string(APPEND _gk_stage_graph "${stage}:${deps}\;")
  endforeach()
  gk_check(includes.stages
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/includes.py
                   --source-dir ${PROJECT_SOURCE_DIR} --stages "${_gk_stage_graph}")
  # ... and it fails where it should: on a small tree with a header cycle and a forbidden include.
  gk_check(includes.self_test
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/includes_test.py
                   ${CMAKE_CURRENT_SOURCE_DIR}/includes.py)
endif()

# --- commits.subjects ---------------------------------------------------------------------------
# docs/conventions.md "Commits": subjects of at most 72 characters, from the commit that wrote the
# rule down on (scripts/check-commits.sh; it passes with a note in a tarball or a shallow clone).
find_program(GK_GIT NAMES git)
if(GK_GIT AND EXISTS ${PROJECT_SOURCE_DIR}/.git)
  gk_check(commits.subjects COMMAND sh ${PROJECT_SOURCE_DIR}/scripts/check-commits.sh
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endif()

# --- licence.spdx -------------------------------------------------------------------------------
# Every C, C++, C#, Python, shell and CMake file starts with `SPDX-License-Identifier: Apache-2.0`;
# a new file without it fails here, naming it (scripts/spdx-headers.py --fix adds the line).
if(Python3_Interpreter_FOUND)
  gk_check(licence.spdx COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/spdx-headers.py)
endif()
