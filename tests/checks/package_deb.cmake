# SPDX-License-Identifier: Apache-2.0
# ctest package.deb: CPack makes the .deb from the install rules and it holds what it must.
#
#   cmake -DCPACK=<cpack> -DBUILD_DIR=<build> -DSOURCE_DIR=<repo> -DWORK_DIR=<scratch>
#         -DVERSION=<M.m.p> -DLIBDIR=<lib> -DHAVE_CLI=<ON|OFF> -P package_deb.cmake
#
# Checks, with dpkg-deb: the package name and version; Depends computed by dpkg-shlibdeps (libc6
# and libstdc++6 must be in it); the shlibs control file that lets other packages depend on
# libglovekit.so.MAJOR; and the file list: library with its SONAME and development links, every
# public header, the CMake package, the pkg-config file, the CLI (when built) and the docs.
cmake_minimum_required(VERSION 3.25)

foreach(var CPACK BUILD_DIR SOURCE_DIR WORK_DIR VERSION LIBDIR HAVE_CLI)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "package_deb.cmake: ${var} not set")
  endif()
endforeach()

function(run what)
  cmake_parse_arguments(A "" "OUTPUT" "COMMAND" ${ARGN})
  execute_process(COMMAND ${A_COMMAND} WORKING_DIRECTORY ${WORK_DIR}
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    list(JOIN A_COMMAND " " cmd)
    message(FATAL_ERROR "package.deb: ${what} failed (${rc}):\n  ${cmd}\n${out}\n${err}")
  endif()
  if(A_OUTPUT)
    set(${A_OUTPUT} "${out}" PARENT_SCOPE)
  endif()
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})
# -B keeps CPack's staging tree and the package out of the build tree, so this test and
# install.consumers can run at the same time.
run("cpack" COMMAND ${CPACK} -G DEB --config ${BUILD_DIR}/CPackConfig.cmake -B ${WORK_DIR})
file(GLOB debs ${WORK_DIR}/*.deb)
list(LENGTH debs n_debs)
if(NOT n_debs EQUAL 1)
  message(FATAL_ERROR "package.deb: expected one .deb in ${WORK_DIR}, found ${n_debs}: ${debs}")
endif()
list(GET debs 0 deb)

set(problems "")
run("dpkg-deb -f" COMMAND dpkg-deb -f ${deb} Package Version Depends Maintainer OUTPUT fields)
if(NOT fields MATCHES "Package: glovekit\n")
  string(APPEND problems "  Package is not glovekit\n")
endif()
if(NOT fields MATCHES "Version: ${VERSION}\n")
  string(APPEND problems "  Version is not ${VERSION}\n")
endif()
if(NOT fields MATCHES "Depends: [^\n]*libc6" OR NOT fields MATCHES "Depends: [^\n]*libstdc\\+\\+6")
  string(APPEND problems "  Depends lacks libc6 or libstdc++6: dpkg-shlibdeps did not run\n")
endif()
if(NOT fields MATCHES "Maintainer: [^\n]+<[^>\n]+@[^>\n]+>")
  string(APPEND problems "  no Maintainer with an e-mail address\n")
endif()

string(REGEX MATCH "^[0-9]+" major "${VERSION}")
run("dpkg-deb --info shlibs" COMMAND dpkg-deb --info ${deb} shlibs OUTPUT shlibs)
if(NOT shlibs MATCHES "libglovekit ${major} glovekit")
  string(APPEND problems "  shlibs control file missing or wrong: '${shlibs}'\n")
endif()

run("dpkg-deb -c" COMMAND dpkg-deb -c ${deb} OUTPUT listing)
set(lib usr/${LIBDIR})
set(expected
  "${lib}/libglovekit.so.${VERSION}"
  "${lib}/libglovekit.so.${major} -> libglovekit.so.${VERSION}"
  "${lib}/libglovekit.so -> libglovekit.so.${major}"
  "${lib}/cmake/GloveKit/GloveKitConfig.cmake"
  "${lib}/cmake/GloveKit/GloveKitConfigVersion.cmake"
  "${lib}/cmake/GloveKit/GloveKitTargets.cmake"
  "${lib}/pkgconfig/glovekit.pc"
  "usr/share/doc/glovekit/api-stability.md"
  "usr/share/doc/glovekit/copyright"
  "usr/share/doc/glovekit/LICENSE"
  "usr/lib/udev/rules.d/70-glovekit.rules")
file(GLOB headers RELATIVE ${SOURCE_DIR}/sdk/include
     ${SOURCE_DIR}/sdk/include/glovekit/*.h ${SOURCE_DIR}/sdk/include/glovekit/*.hpp)
foreach(h IN LISTS headers)
  list(APPEND expected "usr/include/${h}")
endforeach()
if(HAVE_CLI)
  list(APPEND expected "usr/bin/glovekit")
endif()
if(HAVE_SERVICE)
  list(APPEND expected "usr/bin/glovekitd" "usr/lib/systemd/user/glovekitd.service")
endif()
foreach(entry IN LISTS expected)
  string(REGEX REPLACE "([][+.*()^$?|\\\\])" "\\\\\\1" pattern "${entry}")
  if(NOT listing MATCHES " \\./${pattern}\n")
    string(APPEND problems "  missing from the package: ${entry}\n")
  endif()
endforeach()
# Nothing outside /usr, and no build-tree paths in the installed CMake or pkg-config files.
string(REGEX MATCHALL " \\./[^\n]*" paths "${listing}")
foreach(p IN LISTS paths)
  if(NOT p MATCHES "^ \\./(usr/[^\n]*)?$")
    string(APPEND problems "  outside /usr:${p}\n")
  endif()
endforeach()

file(MAKE_DIRECTORY ${WORK_DIR}/extracted)
run("dpkg-deb -x" COMMAND dpkg-deb -x ${deb} ${WORK_DIR}/extracted)
file(READ ${WORK_DIR}/extracted/${lib}/pkgconfig/glovekit.pc pc)
if(NOT pc MATCHES "prefix=/usr\n")
  string(APPEND problems "  glovekit.pc does not say prefix=/usr:\n${pc}\n")
endif()
file(GLOB cmake_files ${WORK_DIR}/extracted/${lib}/cmake/GloveKit/*.cmake)
foreach(f IN LISTS cmake_files ${WORK_DIR}/extracted/${lib}/pkgconfig/glovekit.pc)
  file(READ ${f} text)
  string(FIND "${text}" "${BUILD_DIR}" at_build)
  string(FIND "${text}" "${SOURCE_DIR}/" at_source)
  if(NOT at_build EQUAL -1 OR NOT at_source EQUAL -1)
    string(APPEND problems "  ${f} refers to the build or source tree\n")
  endif()
endforeach()

if(NOT problems STREQUAL "")
  message(FATAL_ERROR "package.deb: ${deb}\n${problems}\ncontrol:\n${fields}\nfiles:\n${listing}")
endif()
string(REGEX MATCH "Depends: [^\n]*" depends "${fields}")
list(LENGTH paths n_paths)
get_filename_component(deb_name ${deb} NAME)
message(STATUS "package.deb: ${deb_name}, ${n_paths} entries, ${depends}")
