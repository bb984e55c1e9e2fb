# SPDX-License-Identifier: Apache-2.0
# VMC over OSC (docs/vmc.md): the sender library that `glovekit stream --vmc` and `glovekitd
# --vmc` link. liblo is a Debian package (docs/dependencies.md); where it is missing (the mingw
# cross build) gk_vmc is not built and the tools say so when --vmc is given.
find_package(PkgConfig)
if(PkgConfig_FOUND)
  pkg_check_modules(LIBLO IMPORTED_TARGET liblo)
endif()
if(NOT LIBLO_FOUND)
  message(STATUS "samples/vmc: no liblo (liblo-dev); VMC output is not built")
  return()
endif()
add_library(gk_vmc STATIC vmc_sender.cpp)
target_include_directories(gk_vmc PUBLIC ${PROJECT_SOURCE_DIR}/samples)
target_link_libraries(gk_vmc PUBLIC glovekit PRIVATE PkgConfig::LIBLO gk_warnings)
target_compile_definitions(gk_vmc INTERFACE GK_HAVE_VMC=1)
