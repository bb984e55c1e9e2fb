# SPDX-License-Identifier: Apache-2.0
# The glovekit command-line tool. It uses only the public C API, like any user program.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
add_executable(glovekit_cli
  main.cpp cli.cpp cmd_list.cpp cmd_stream.cpp cmd_record.cpp cmd_sim.cpp cmd_fuse.cpp
  cmd_solve.cpp pose_cli.cpp cmd_export.cpp cmd_rom.cpp cmd_calibrate.cpp body_cli.cpp
  cmd_factory_calibrate.cpp
  $<$<NOT:$<PLATFORM_ID:Windows>>:cmd_firmware.cpp>
  ../common/pose_csv.cpp ../common/bvh.cpp ../common/gltf.cpp ../common/rig.cpp
  ../common/angles_csv.cpp
  ../common/raw_imu_csv.cpp)
set_target_properties(glovekit_cli PROPERTIES OUTPUT_NAME glovekit)
gk_unity_build(glovekit_cli)
# CLI11, nlohmann-json and fmt, parsed once per build instead of once per file: <CLI/CLI.hpp>
# alone cost each of the CLI's 20 files 5.4 s of CPU under ASan (7 s with the other two), about
# a third of the CLI's build in every preset CI builds.
target_precompile_headers(glovekit_cli PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp> <fmt/format.h>)
target_include_directories(glovekit_cli PRIVATE ${PROJECT_SOURCE_DIR}/samples)
target_link_libraries(glovekit_cli PRIVATE glovekit CLI11::CLI11 nlohmann_json::nlohmann_json
                                           gk_fmt gk_files gk_warnings)
# `stream --pose`: the re-centre key.
target_sources(glovekit_cli PRIVATE recenter_key.cpp)
# `stream --vmc HOST:PORT`: VMC over OSC (samples/vmc; absent without liblo, and --vmc says so).
# TARGET_NAME_IF_EXISTS: samples/vmc is configured after this directory.
target_link_libraries(glovekit_cli PRIVATE $<TARGET_NAME_IF_EXISTS:gk_vmc>)
