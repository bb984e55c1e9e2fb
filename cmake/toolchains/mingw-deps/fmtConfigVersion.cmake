# SPDX-License-Identifier: Apache-2.0
include(/usr/lib/x86_64-linux-gnu/cmake/fmt/fmt-config-version.cmake)
