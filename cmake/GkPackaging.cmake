# SPDX-License-Identifier: Apache-2.0
# Installation of libglovekit, included at the end of the top-level CMakeLists.txt (after every
# target exists). Every rule names its install COMPONENT, one per Debian package that
# scripts/package-deb.sh makes from the `release` preset (docs/packaging.md). Relative to the
# prefix (LIBDIR is lib/<multiarch>, e.g. lib/x86_64-linux-gnu, when the prefix is /usr):
#
#   lib    -> libglovekit0     LIBDIR/libglovekit.so.MAJOR.MINOR.PATCH, LIBDIR/libglovekit.so.MAJOR
#   dev    -> libglovekit-dev  LIBDIR/libglovekit.so (the link), include/glovekit/*.h, *.hpp,
#                              LIBDIR/cmake/GloveKit/ (find_package(GloveKit CONFIG),
#                              SameMajorVersion as the SONAME promises), LIBDIR/pkgconfig/glovekit.pc
#   tools  -> glovekit-tools   bin/glovekit, bin/gk_viewer, bin/glovekitd, its systemd user unit,
#                              the udev rules (glove and DFU bootloader), share/man/man1/ (target
#                              gk_man: help2man from each program's --help)
#   doc    -> glovekit-doc     share/doc/glovekit/: docs/*.md, README.md and the Doxygen HTML
#
# Each package also gets share/doc/PACKAGE/copyright and changelog.Debian.gz (target
# gk_deb_changelog) and its lintian overrides, if any (cmake/debian/PACKAGE.lintian-overrides).
# tests/checks proves the install rules (install.consumers builds two consumers against an
# installed prefix); scripts/package-test.sh proves the packages (lintian, dpkg, consumers).

include(CMakePackageConfigHelpers)

set(GK_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/GloveKit"
    CACHE STRING "Where GloveKitConfig.cmake is installed, relative to the prefix")
set(GK_INSTALL_DOCDIR "${CMAKE_INSTALL_DATAROOTDIR}/doc/glovekit")

# --- API documentation --------------------------------------------------------------------------
# The `docs` target builds the manual into <build>/docs/html: the API reference, the guides of
# docs/ and the samples as examples (docs/Doxyfile.in). A Doxygen warning fails it, as it fails the
# ctest docs.doxygen: an undocumented symbol, a broken link between guides or a missing picture is
# a build error, not a page that quietly reads wrong. tests/docs renders the HTML in Chromium.
find_package(Doxygen 1.9 QUIET)
option(GK_BUILD_DOCS "Build the Doxygen HTML reference as part of the default build" ${DOXYGEN_FOUND})
if(DOXYGEN_FOUND)
  set(GK_DOXYGEN_OUTPUT_DIR "${PROJECT_BINARY_DIR}/docs")
  set(GK_DOXYGEN_WARN_AS_ERROR FAIL_ON_WARNINGS)
  # The interpreter of docs/doxygen_filter.py (docs/Doxyfile.in): Debian's, not a shim on PATH.
  find_program(GK_DOXYGEN_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(NOT GK_DOXYGEN_PYTHON3)
    set(GK_DOXYGEN_PYTHON3 python3)
  endif()
  if(DOXYGEN_DOT_FOUND)
    set(GK_DOXYGEN_HAVE_DOT YES)
  else()
    set(GK_DOXYGEN_HAVE_DOT NO)
  endif()
  configure_file(${PROJECT_SOURCE_DIR}/docs/Doxyfile.in ${PROJECT_BINARY_DIR}/docs/Doxyfile @ONLY)
  # Everything Doxygen reads: headers, guides and their pictures, the chapters, the filter, and
  # the samples it shows.
  file(GLOB_RECURSE _gk_doc_inputs CONFIGURE_DEPENDS
       ${PROJECT_SOURCE_DIR}/sdk/include/*.h ${PROJECT_SOURCE_DIR}/sdk/include/*.hpp
       ${PROJECT_SOURCE_DIR}/docs/*.md ${PROJECT_SOURCE_DIR}/docs/*.dox
       ${PROJECT_SOURCE_DIR}/docs/*.py ${PROJECT_SOURCE_DIR}/docs/*.css
       ${PROJECT_SOURCE_DIR}/docs/*.xml ${PROJECT_SOURCE_DIR}/docs/images/*.png
       ${PROJECT_SOURCE_DIR}/samples/*.c ${PROJECT_SOURCE_DIR}/samples/*.cpp)
  add_custom_command(
    OUTPUT ${PROJECT_BINARY_DIR}/docs/html/index.html
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${PROJECT_BINARY_DIR}/docs/html
    COMMAND Doxygen::doxygen ${PROJECT_BINARY_DIR}/docs/Doxyfile
    DEPENDS ${_gk_doc_inputs} ${PROJECT_BINARY_DIR}/docs/Doxyfile
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    COMMENT "Doxygen: the manual in ${PROJECT_BINARY_DIR}/docs/html"
    VERBATIM)
  if(GK_BUILD_DOCS)
    add_custom_target(docs ALL DEPENDS ${PROJECT_BINARY_DIR}/docs/html/index.html)
    install(DIRECTORY ${PROJECT_BINARY_DIR}/docs/html DESTINATION ${GK_INSTALL_DOCDIR}
            COMPONENT doc)
  else()
    add_custom_target(docs DEPENDS ${PROJECT_BINARY_DIR}/docs/html/index.html)
  endif()
endif()

# --- Library and headers ------------------------------------------------------------------------
install(TARGETS glovekit EXPORT GloveKitTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT lib NAMELINK_COMPONENT dev
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT lib)
# (The include directory of GloveKit::glovekit comes from the target's INSTALL_INTERFACE.)
# A directory install is globbed when installing, so headers that later issues add are included
# without touching this file.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/sdk/include/glovekit
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT dev
  FILES_MATCHING PATTERN "*.h" PATTERN "*.hpp")

# --- The programs: the glovekit CLI, the viewer, the service and its systemd user unit ----------
# Not in the CMake package's export: GloveKit::glovekit would then need glovekit-tools installed
# (CMake checks that every imported file exists), and a program is no library to link.
foreach(_gk_program IN ITEMS glovekit_cli gk_viewer glovekitd)
  if(TARGET ${_gk_program})
    install(TARGETS ${_gk_program} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)
  endif()
endforeach()
if(TARGET glovekitd)
  install(FILES ${PROJECT_SOURCE_DIR}/samples/service/glovekitd.service
          DESTINATION lib/systemd/user COMPONENT tools)
endif()

# --- CMake package ------------------------------------------------------------------------------
install(EXPORT GloveKitTargets
  NAMESPACE GloveKit::
  FILE GloveKitTargets.cmake
  DESTINATION ${GK_INSTALL_CMAKEDIR} COMPONENT dev)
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
  DESTINATION ${GK_INSTALL_CMAKEDIR} COMPONENT dev)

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
" COMPONENT dev)

# --- udev rule: users may open the glove's /dev/hidraw node (docs/transports.md "hid://") ---------
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  install(FILES ${PROJECT_SOURCE_DIR}/sdk/udev/70-glovekit.rules DESTINATION lib/udev/rules.d
          COMPONENT tools)
endif()

# --- Documentation ------------------------------------------------------------------------------
# The guides as Markdown beside the HTML; mainpage.md is the HTML's front page only (Doxygen
# commands that read as noise in Markdown).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${GK_INSTALL_DOCDIR} COMPONENT doc
  FILES_MATCHING PATTERN "*.md" PATTERN "*.svg" PATTERN "*.png" PATTERN "mainpage.md" EXCLUDE)
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${GK_INSTALL_DOCDIR} COMPONENT doc)

include(package_deb)
