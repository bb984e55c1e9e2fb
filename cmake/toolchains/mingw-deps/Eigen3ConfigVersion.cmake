# SPDX-License-Identifier: Apache-2.0
include(/usr/share/eigen3/cmake/Eigen3ConfigVersion.cmake)
