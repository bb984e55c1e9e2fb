# SPDX-License-Identifier: Apache-2.0
include(/usr/share/cmake/CLI11/CLI11ConfigVersion.cmake)
