# SPDX-License-Identifier: Apache-2.0
include(/usr/share/cmake/nlohmann_json/nlohmann_jsonConfigVersion.cmake)
