# SPDX-License-Identifier: Apache-2.0
# ctest install.consumers: install the build to a temporary prefix, then configure, build and run
# two consumers against the installed files only.
#
#   cmake -DBUILD_DIR=<build> -DSOURCE_DIR=<repo> -DWORK_DIR=<scratch> -DVERSION=<M.m.p>
#         -DLIBDIR=<lib> -DGENERATOR=<Ninja> -DCXX=<c++> -DCC=<cc> -DMAKE=<make>
#         -DPKG_CONFIG=<pkg-config> -DHAVE_CLI=<ON|OFF> -P install_consumers.cmake
#
# 1. `cmake --install BUILD_DIR --prefix WORK_DIR/prefix`, and the expected files are there.
# 2. GloveKitConfigVersion.cmake answers SameMajorVersion: this version and older minors of the
#    same major are compatible, a higher minor or another major is not.
# 3. tests/consumer/cmake: find_package(GloveKit VERSION CONFIG REQUIRED) with CMAKE_PREFIX_PATH =
#    the prefix and package registries off; links GloveKit::glovekit; C++17, -Werror.
# 4. tests/consumer/pkgconfig: a C99 program built by make from `pkg-config --cflags --libs
#    glovekit`, PKG_CONFIG_PATH and PKG_CONFIG_LIBDIR = the prefix's pkgconfig directory only.
# Both run with LD_LIBRARY_PATH = the prefix's lib directory, must resolve libglovekit there
# (checked with ldd), print the version and exit 0 (each checks gk_version() == GK_VERSION).
cmake_minimum_required(VERSION 3.25)

foreach(var BUILD_DIR SOURCE_DIR WORK_DIR VERSION LIBDIR GENERATOR CXX CC MAKE PKG_CONFIG HAVE_CLI)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "install_consumers.cmake: ${var} not set")
  endif()
endforeach()

function(run what)
  cmake_parse_arguments(A "" "WORKING_DIRECTORY;OUTPUT" "COMMAND" ${ARGN})
  if(NOT A_WORKING_DIRECTORY)
    set(A_WORKING_DIRECTORY ${WORK_DIR})
  endif()
  execute_process(COMMAND ${A_COMMAND} WORKING_DIRECTORY ${A_WORKING_DIRECTORY}
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    list(JOIN A_COMMAND " " cmd)
    message(FATAL_ERROR "install.consumers: ${what} failed (${rc}):\n  ${cmd}\n${out}")
  endif()
  if(A_OUTPUT)
    set(${A_OUTPUT} "${out}" PARENT_SCOPE)
  endif()
endfunction()

set(prefix ${WORK_DIR}/prefix)
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})

# --- 1. install -----------------------------------------------------------------------------
run("cmake --install" COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
string(REGEX MATCH "^[0-9]+" major "${VERSION}")
set(expected
  ${LIBDIR}/libglovekit.so ${LIBDIR}/libglovekit.so.${major} ${LIBDIR}/libglovekit.so.${VERSION}
  include/glovekit/glovekit.h
  ${LIBDIR}/cmake/GloveKit/GloveKitConfig.cmake
  ${LIBDIR}/cmake/GloveKit/GloveKitConfigVersion.cmake
  ${LIBDIR}/cmake/GloveKit/GloveKitTargets.cmake
  ${LIBDIR}/pkgconfig/glovekit.pc)
if(HAVE_CLI)
  list(APPEND expected bin/glovekit)
endif()
file(GLOB public_headers RELATIVE ${SOURCE_DIR}/sdk/include
     ${SOURCE_DIR}/sdk/include/glovekit/*.h ${SOURCE_DIR}/sdk/include/glovekit/*.hpp)
list(TRANSFORM public_headers PREPEND include/)
list(APPEND expected ${public_headers})
list(REMOVE_DUPLICATES expected)
foreach(f IN LISTS expected)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "install.consumers: ${f} was not installed into ${prefix}")
  endif()
endforeach()

# --- 2. version compatibility of the CMake package -----------------------------------------
string(REGEX MATCH "^([0-9]+)\\.([0-9]+)\\.([0-9]+)$" _ "${VERSION}")
set(v_major ${CMAKE_MATCH_1})
set(v_minor ${CMAKE_MATCH_2})
math(EXPR next_major "${v_major} + 1")
math(EXPR next_minor "${v_minor} + 1")
set(cases "${VERSION}:TRUE" "${v_major}.0:TRUE" "${v_major}.${next_minor}:FALSE"
          "${next_major}.0:FALSE")
if(v_major GREATER 0)
  math(EXPR prev_major "${v_major} - 1")
  list(APPEND cases "${prev_major}.${v_minor}:FALSE")
endif()
foreach(c IN LISTS cases)
  string(REPLACE ":" ";" c "${c}")
  list(GET c 0 PACKAGE_FIND_VERSION)
  list(GET c 1 want)
  string(REPLACE "." ";" parts "${PACKAGE_FIND_VERSION}")
  list(GET parts 0 PACKAGE_FIND_VERSION_MAJOR)
  list(GET parts 1 PACKAGE_FIND_VERSION_MINOR)
  set(PACKAGE_FIND_VERSION_RANGE FALSE)
  set(CMAKE_SIZEOF_VOID_P 8)
  unset(PACKAGE_VERSION_COMPATIBLE)
  include(${prefix}/${LIBDIR}/cmake/GloveKit/GloveKitConfigVersion.cmake)
  if(NOT "${PACKAGE_VERSION_COMPATIBLE}" STREQUAL "${want}")
    message(FATAL_ERROR "install.consumers: GloveKitConfigVersion.cmake ${PACKAGE_VERSION} says "
                        "compatible=${PACKAGE_VERSION_COMPATIBLE} for a request of "
                        "${PACKAGE_FIND_VERSION}, expected ${want} (SameMajorVersion)")
  endif()
endforeach()

# --- consumers run against the prefix only ---------------------------------------------------
set(run_env LD_LIBRARY_PATH=${prefix}/${LIBDIR})
function(check_consumer name exe)
  run("ldd ${name}" COMMAND ${CMAKE_COMMAND} -E env ${run_env} ldd ${exe} OUTPUT ldd_out)
  if(NOT ldd_out MATCHES "libglovekit\\.so\\.${major} => ([^ \n]+)")
    message(FATAL_ERROR "install.consumers: ${name} does not load libglovekit:\n${ldd_out}")
  endif()
  file(REAL_PATH "${CMAKE_MATCH_1}" loaded)
  file(REAL_PATH "${prefix}/${LIBDIR}/libglovekit.so.${VERSION}" installed)
  if(NOT loaded STREQUAL installed)
    message(FATAL_ERROR "install.consumers: ${name} loads ${loaded}, not the installed ${installed}")
  endif()
  run("running ${name}" COMMAND ${CMAKE_COMMAND} -E env ${run_env} ${exe} OUTPUT out)
  string(STRIP "${out}" out)
  if(NOT out MATCHES "^GloveKit ${VERSION} ")
    message(FATAL_ERROR "install.consumers: ${name} printed '${out}', expected 'GloveKit ${VERSION} ...'")
  endif()
  message(STATUS "${name}: ${out}; libglovekit from ${loaded}")
endfunction()

# --- 3. find_package consumer ----------------------------------------------------------------
set(cm_build ${WORK_DIR}/cmake-consumer)
run("configuring the find_package consumer" COMMAND ${CMAKE_COMMAND}
  -S ${SOURCE_DIR}/tests/consumer/cmake -B ${cm_build} -G ${GENERATOR}
  -DCMAKE_CXX_COMPILER=${CXX}
  -DCMAKE_PREFIX_PATH=${prefix}
  -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
  -DCMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY=OFF
  -DCMAKE_FIND_PACKAGE_PREFER_CONFIG=ON
  -DGK_EXPECTED_VERSION=${VERSION}
  -DGK_EXPECTED_PREFIX=${prefix})
run("building the find_package consumer" COMMAND ${CMAKE_COMMAND} --build ${cm_build})
check_consumer("find_package consumer" ${cm_build}/gk_cmake_consumer)

# --- 4. pkg-config consumer ------------------------------------------------------------------
set(pc_env PKG_CONFIG_PATH=${prefix}/${LIBDIR}/pkgconfig PKG_CONFIG_LIBDIR=${prefix}/${LIBDIR}/pkgconfig)
run("pkg-config" COMMAND ${CMAKE_COMMAND} -E env ${pc_env} ${PKG_CONFIG} --cflags --libs glovekit
    OUTPUT pc_flags)
string(STRIP "${pc_flags}" pc_flags)
if(NOT pc_flags MATCHES "-I${prefix}/include" OR NOT pc_flags MATCHES "-L${prefix}/${LIBDIR}")
  message(FATAL_ERROR "install.consumers: pkg-config gives '${pc_flags}', not the prefix ${prefix}")
endif()
run("pkg-config --modversion" COMMAND ${CMAKE_COMMAND} -E env ${pc_env} ${PKG_CONFIG}
    --modversion glovekit OUTPUT pc_version)
string(STRIP "${pc_version}" pc_version)
if(NOT pc_version STREQUAL VERSION)
  message(FATAL_ERROR "install.consumers: glovekit.pc says version ${pc_version}, expected ${VERSION}")
endif()
set(pc_build ${WORK_DIR}/pkgconfig-consumer)
file(MAKE_DIRECTORY ${pc_build})
run("building the pkg-config consumer" COMMAND ${CMAKE_COMMAND} -E env ${pc_env}
  ${MAKE} --no-print-directory -C ${SOURCE_DIR}/tests/consumer/pkgconfig
  OUT=${pc_build} CC=${CC} PKG_CONFIG=${PKG_CONFIG} EXPECTED_VERSION=${VERSION})
check_consumer("pkg-config consumer (${pc_flags})" ${pc_build}/gk_pkgconfig_consumer)

if(HAVE_CLI)
  run("installed glovekit --help" COMMAND ${CMAKE_COMMAND} -E env ${run_env}
      ${prefix}/bin/glovekit --help OUTPUT cli_out)
  message(STATUS "installed bin/glovekit runs (--help)")
endif()
message(STATUS "install.consumers: both consumers built and ran against ${prefix} only")
