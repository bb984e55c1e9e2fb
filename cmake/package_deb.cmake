# SPDX-License-Identifier: Apache-2.0
# What each Debian package carries besides the programs and the library (included by
# GkPackaging.cmake; scripts/package-deb.sh makes the packages, docs/packaging.md says how):
#
#   share/doc/PACKAGE/copyright            cmake/debian/copyright (Debian policy 12.5)
#   share/doc/PACKAGE/changelog.Debian.gz  cmake/debian/changelog, gzip -9n (target gk_deb_changelog)
#   share/lintian/overrides/PACKAGE        cmake/debian/PACKAGE.lintian-overrides, where one exists
#   share/man/man1/*.1.gz                  glovekit-tools: help2man from --help (target gk_man)
#
# The generated files are installed only once their targets have run (a plain `cmake --install`
# of a dev build has no man pages); scripts/package-test.sh fails a package that lacks them.

set(GK_DEB_REVISION 1 CACHE STRING "Debian revision of the packages (VERSION-REVISION)")
set(GK_DEB_VERSION "${PROJECT_VERSION}-${GK_DEB_REVISION}")
# Component -> package name. The runtime package is named after the SONAME (policy 8.1).
set(GK_DEB_PACKAGES "lib:libglovekit${PROJECT_VERSION_MAJOR}" "dev:libglovekit-dev"
                    "tools:glovekit-tools" "doc:glovekit-doc")
# The OpenXR layer, named as Debian names its layers (openxr-layer-corevalidation).
if(TARGET gk_openxr_layer)
  list(APPEND GK_DEB_PACKAGES "openxr:openxr-layer-glovekit")
endif()

set(_gk_deb_dir ${PROJECT_BINARY_DIR}/debian)
file(MAKE_DIRECTORY ${_gk_deb_dir}/man)

# --- changelog.Debian.gz ------------------------------------------------------------------------
# -n: no name or time stamp in the gzip header, so the file is the same in every build (and in
# every architecture's Multi-Arch: same package).
find_program(GK_GZIP NAMES gzip)
if(GK_GZIP)
  add_custom_command(OUTPUT ${_gk_deb_dir}/changelog.Debian.gz
    COMMAND ${GK_GZIP} -9nc ${PROJECT_SOURCE_DIR}/cmake/debian/changelog
            > ${_gk_deb_dir}/changelog.Debian.gz
    DEPENDS ${PROJECT_SOURCE_DIR}/cmake/debian/changelog
    COMMENT "gzip -9n cmake/debian/changelog"
    VERBATIM)
  add_custom_target(gk_deb_changelog DEPENDS ${_gk_deb_dir}/changelog.Debian.gz)
endif()

# --- man pages ----------------------------------------------------------------------------------
# help2man turns each program's --help into a man page at build time, so a page cannot say other
# than the program: glovekit(1), one glovekit-COMMAND(1) per subcommand that `glovekit --help`
# lists, gk_viewer(1) and glovekitd(1).
find_program(GK_HELP2MAN NAMES help2man)
if(GK_HELP2MAN AND GK_GZIP AND TARGET glovekit_cli)
  set(_gk_man_programs "glovekit=$<TARGET_FILE:glovekit_cli>")
  foreach(_gk_program IN ITEMS gk_viewer glovekitd)
    if(TARGET ${_gk_program})
      list(APPEND _gk_man_programs "${_gk_program}=$<TARGET_FILE:${_gk_program}>")
    endif()
  endforeach()
  list(JOIN _gk_man_programs "," _gk_man_programs)
  add_custom_target(gk_man
    COMMAND ${CMAKE_COMMAND} -DHELP2MAN=${GK_HELP2MAN} -DGZIP=${GK_GZIP}
            -DPROGRAMS=${_gk_man_programs} -DVERSION=${PROJECT_VERSION}
            -DOUT_DIR=${_gk_deb_dir}/man -DWORK_DIR=${_gk_deb_dir}/man-work
            -P ${PROJECT_SOURCE_DIR}/cmake/package_deb_man.cmake
    DEPENDS glovekit_cli ${PROJECT_SOURCE_DIR}/cmake/package_deb_man.cmake
    COMMENT "help2man: man pages of glovekit, its commands, gk_viewer and glovekitd"
    VERBATIM)
  foreach(_gk_program IN ITEMS gk_viewer glovekitd)
    if(TARGET ${_gk_program})
      add_dependencies(gk_man ${_gk_program})
    endif()
  endforeach()
endif()
install(DIRECTORY ${_gk_deb_dir}/man/ DESTINATION ${CMAKE_INSTALL_MANDIR}/man1 COMPONENT tools
        FILES_MATCHING PATTERN "*.1.gz")

# --- per package: copyright, changelog, lintian overrides ---------------------------------------
foreach(_gk_pair IN LISTS GK_DEB_PACKAGES)
  string(REPLACE ":" ";" _gk_pair "${_gk_pair}")
  list(GET _gk_pair 0 _gk_component)
  list(GET _gk_pair 1 _gk_package)
  install(FILES ${PROJECT_SOURCE_DIR}/cmake/debian/copyright
          DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/${_gk_package} COMPONENT ${_gk_component})
  install(FILES ${_gk_deb_dir}/changelog.Debian.gz
          DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/${_gk_package} COMPONENT ${_gk_component}
          OPTIONAL)
  set(_gk_overrides ${PROJECT_SOURCE_DIR}/cmake/debian/${_gk_package}.lintian-overrides)
  if(EXISTS ${_gk_overrides})
    install(FILES ${_gk_overrides} DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/lintian/overrides
            RENAME ${_gk_package} COMPONENT ${_gk_component})
  endif()
endforeach()
