# SPDX-License-Identifier: Apache-2.0
# Installation and packaging of libglovekit, included at the end of the top-level CMakeLists.txt
# (after every target exists). What is installed, relative to the prefix:
#
#   lib/libglovekit.so.MAJOR.MINOR.PATCH, lib/libglovekit.so.MAJOR (SONAME), lib/libglovekit.so
#   include/glovekit/*.h, *.hpp                       every public header, found at install time
#   lib/cmake/GloveKit/GloveKitConfig.cmake           find_package(GloveKit CONFIG) -> GloveKit::glovekit
#   lib/cmake/GloveKit/GloveKitConfigVersion.cmake    SameMajorVersion, as the SONAME promises
#   lib/cmake/GloveKit/GloveKitTargets*.cmake         the exported targets, namespace GloveKit::
#   lib/pkgconfig/glovekit.pc                         pkg-config --cflags --libs glovekit
#   bin/glovekit                                      the CLI, when the glovekit_cli target exists
#   share/doc/glovekit/                               docs/*.md and the Doxygen HTML (docs target)
#
# tests/checks proves it: install.consumers builds two consumers against an installed prefix and
# package.deb looks inside the .deb that CPack makes from these same rules.

include(CMakePackageConfigHelpers)

set(GK_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/GloveKit"
    CACHE STRING "Where GloveKitConfig.cmake is installed, relative to the prefix")
set(GK_INSTALL_DOCDIR "${CMAKE_INSTALL_DATAROOTDIR}/doc/glovekit")

# --- API documentation --------------------------------------------------------------------------
# The `docs` target builds the HTML reference into <build>/docs/html. Warnings are shown but not
# fatal here, so documentation never blocks a build; the ctest docs.doxygen is the strict gate.
find_package(Doxygen 1.9 QUIET)
option(GK_BUILD_DOCS "Build the Doxygen HTML reference as part of the default build" ${DOXYGEN_FOUND})
if(DOXYGEN_FOUND)
  set(GK_DOXYGEN_OUTPUT_DIR "${PROJECT_BINARY_DIR}/docs")
  set(GK_DOXYGEN_WARN_AS_ERROR NO)
  if(DOXYGEN_DOT_FOUND)
    set(GK_DOXYGEN_HAVE_DOT YES)
  else()
    set(GK_DOXYGEN_HAVE_DOT NO)
  endif()
  configure_file(${PROJECT_SOURCE_DIR}/docs/Doxyfile.in ${PROJECT_BINARY_DIR}/docs/Doxyfile @ONLY)
  file(GLOB_RECURSE _gk_public_headers CONFIGURE_DEPENDS
       ${PROJECT_SOURCE_DIR}/sdk/include/*.h ${PROJECT_SOURCE_DIR}/sdk/include/*.hpp)
  add_custom_command(
    OUTPUT ${PROJECT_BINARY_DIR}/docs/html/index.html
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${PROJECT_BINARY_DIR}/docs/html
    COMMAND Doxygen::doxygen ${PROJECT_BINARY_DIR}/docs/Doxyfile
    DEPENDS ${_gk_public_headers} ${PROJECT_BINARY_DIR}/docs/Doxyfile
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    COMMENT "Doxygen: API reference in ${PROJECT_BINARY_DIR}/docs/html"
    VERBATIM)
  if(GK_BUILD_DOCS)
    add_custom_target(docs ALL DEPENDS ${PROJECT_BINARY_DIR}/docs/html/index.html)
    install(DIRECTORY ${PROJECT_BINARY_DIR}/docs/html DESTINATION ${GK_INSTALL_DOCDIR})
  else()
    add_custom_target(docs DEPENDS ${PROJECT_BINARY_DIR}/docs/html/index.html)
  endif()
endif()

# --- Library and headers ------------------------------------------------------------------------
install(TARGETS glovekit EXPORT GloveKitTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# (The include directory of GloveKit::glovekit comes from the target's INSTALL_INTERFACE.)
# A directory install is globbed when installing, so headers that later issues add are included
# without touching this file.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/sdk/include/glovekit
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
  FILES_MATCHING PATTERN "*.h" PATTERN "*.hpp")

# --- The glovekit CLI (samples/cli), once it exists ---------------------------------------------
if(TARGET glovekit_cli)
  install(TARGETS glovekit_cli EXPORT GloveKitTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# --- The GloveKit service (samples/service, docs/service.md) and its systemd user unit ----------
if(TARGET glovekitd)
  install(TARGETS glovekitd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(FILES ${PROJECT_SOURCE_DIR}/samples/service/glovekitd.service
          DESTINATION lib/systemd/user)
endif()

# --- CMake package ------------------------------------------------------------------------------
install(EXPORT GloveKitTargets
  NAMESPACE GloveKit::
  FILE GloveKitTargets.cmake
  DESTINATION ${GK_INSTALL_CMAKEDIR})
configure_package_config_file(
  ${PROJECT_SOURCE_DIR}/cmake/GloveKitConfig.cmake.in
  ${PROJECT_BINARY_DIR}/GloveKitConfig.cmake
  INSTALL_DESTINATION ${GK_INSTALL_CMAKEDIR})
# The SONAME carries only the major version, so any installed version with the same major and a
# version at least the requested one is compatible.
write_basic_package_version_file(
  ${PROJECT_BINARY_DIR}/GloveKitConfigVersion.cmake
  VERSION ${PROJECT_VERSION}
  COMPATIBILITY SameMajorVersion)
install(FILES
  ${PROJECT_BINARY_DIR}/GloveKitConfig.cmake
  ${PROJECT_BINARY_DIR}/GloveKitConfigVersion.cmake
  DESTINATION ${GK_INSTALL_CMAKEDIR})

# --- pkg-config ---------------------------------------------------------------------------------
# The prefix is only known when installing (`cmake --install --prefix`, CPack's /usr), so the .pc
# file is written then, from a template whose other fields are filled in now. It goes straight to
# its destination (under DESTDIR), never to the build tree, so concurrent installs to different
# prefixes cannot see each other's file.
foreach(_gk_dir IN ITEMS LIBDIR INCLUDEDIR)
  if(IS_ABSOLUTE "${CMAKE_INSTALL_${_gk_dir}}")
    set(GK_PC_${_gk_dir} "${CMAKE_INSTALL_${_gk_dir}}")
  else()
    set(GK_PC_${_gk_dir} "\${prefix}/${CMAKE_INSTALL_${_gk_dir}}")
  endif()
endforeach()
configure_file(${PROJECT_SOURCE_DIR}/cmake/glovekit.pc.in ${PROJECT_BINARY_DIR}/glovekit.pc.stage
               @ONLY)
install(CODE "
  file(READ \"${PROJECT_BINARY_DIR}/glovekit.pc.stage\" _gk_pc)
  string(REPLACE \"%GK_INSTALL_PREFIX%\" \"\${CMAKE_INSTALL_PREFIX}\" _gk_pc \"\${_gk_pc}\")
  set(_gk_pc_file \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}/pkgconfig/glovekit.pc\")
  if(IS_ABSOLUTE \"${CMAKE_INSTALL_LIBDIR}\")
    set(_gk_pc_file \"\$ENV{DESTDIR}${CMAKE_INSTALL_LIBDIR}/pkgconfig/glovekit.pc\")
  endif()
  message(STATUS \"Installing: \${_gk_pc_file}\")
  file(WRITE \"\${_gk_pc_file}\" \"\${_gk_pc}\")
  list(APPEND CMAKE_INSTALL_MANIFEST_FILES \"\${_gk_pc_file}\")
")

# --- udev rule: users may open the glove's /dev/hidraw node (docs/transports.md "hid://") ---------
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  install(FILES ${PROJECT_SOURCE_DIR}/sdk/udev/70-glovekit.rules DESTINATION lib/udev/rules.d)
endif()

# --- Documentation ------------------------------------------------------------------------------
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${GK_INSTALL_DOCDIR}
  FILES_MATCHING PATTERN "*.md" PATTERN "*.svg" PATTERN "*.png")
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${GK_INSTALL_DOCDIR} OPTIONAL)
# The licence: the full text, and Debian's machine-readable copyright file (Debian policy 12.5:
# every package carries /usr/share/doc/PACKAGE/copyright).
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE ${PROJECT_SOURCE_DIR}/cmake/debian/copyright
        DESTINATION ${GK_INSTALL_DOCDIR})

# --- CPack: one .deb with library, headers, CMake package, pkg-config file, CLI and docs --------
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME glovekit)
set(CPACK_PACKAGE_VENDOR "GloveKit")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_DESCRIPTION
    "GloveKit reads two motion-capture gloves (18 nine-axis IMUs per side), calibrates and fuses "
    "every unit and solves the arm-hand skeleton. This package holds the shared library "
    "libglovekit with its C headers, CMake package and pkg-config file, and the glovekit tool.")
string(JOIN "" CPACK_PACKAGE_DESCRIPTION ${CPACK_PACKAGE_DESCRIPTION})
set(CPACK_PACKAGE_CONTACT "GloveKit maintainers <maintainers@glovekit.org>")
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "${CPACK_PACKAGE_CONTACT}")
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "${PROJECT_HOMEPAGE_URL}")
set(CPACK_DEBIAN_PACKAGE_SECTION devel)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
# Depends: computed by dpkg-shlibdeps (package dpkg-dev, pulled in by build-essential) from the
# binaries' DT_NEEDED entries; the CLI's own need for libglovekit is satisfied inside the package.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
  set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS ".${CMAKE_INSTALL_LIBDIR}")
else()
  set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS ".${CPACK_PACKAGING_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}")
endif()
# A shlibs control file (libglovekit MAJOR glovekit (>= VERSION)) and the ldconfig trigger.
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS_POLICY ">=")
include(CPack)
