# SPDX-License-Identifier: Apache-2.0
# Per-unit calibration storage (issue 6, docs/formats.md "Calibration file"): the record of one
# glove, its JSON form, the configuration directory and the crash-safe file replacement. Above
# the math stages whose results it stores; below the engine that loads it when a device opens.
find_package(nlohmann_json 3.11 REQUIRED)
# The crash-safe replacement: one file per platform (POSIX link/rename/fsync, Win32 MoveFileExW).
if(WIN32)
  set(_gk_atomic_file atomic_file_win32.cpp)
else()
  set(_gk_atomic_file atomic_file.cpp)
endif()
gk_stage(store
  SOURCES store_error.cpp calibration_record.cpp calibration_json.cpp
          calibration_json_write.cpp paths.cpp ${_gk_atomic_file}
          calibration_store.cpp calibration_blob.cpp
  DEPENDS util protocol calibration skeleton
  LIBS Eigen3::Eigen nlohmann_json::nlohmann_json)
