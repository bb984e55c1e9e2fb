# SPDX-License-Identifier: Apache-2.0
# mingw build: Eigen 3.4 from the host's libeigen3-dev (header-only; its include directory holds
# nothing but Eigen's own headers, so it is used as it is).
if(NOT TARGET Eigen3::Eigen)
  add_library(Eigen3::Eigen INTERFACE IMPORTED)
  set_target_properties(Eigen3::Eigen PROPERTIES INTERFACE_INCLUDE_DIRECTORIES /usr/include/eigen3)
endif()
