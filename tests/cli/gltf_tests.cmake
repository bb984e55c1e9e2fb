# SPDX-License-Identifier: Apache-2.0
# glTF export (tests/cli/gltf_test.py, docs/formats.md "glTF"): included by tests/cli/CMakeLists.txt
# inside its `if(TARGET glovekit_cli)`. The 60 s Blender eval is a run, not a ctest:
#   tests/cli/gltf_test.py build/dev/samples/cli/glovekit blender_eval scripts/check-gltf-blender.sh
foreach(name IN ITEMS round_trip recording irregular_missing_nonrigid bad_input)
  add_test(NAME cli.gltf_${name}
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/gltf_test.py
                   $<TARGET_FILE:glovekit_cli> ${name})
  set_tests_properties(cli.gltf_${name} PROPERTIES LABELS "cli")
endforeach()
# The .glb imported by Blender's own glTF importer (scripts/check-gltf-blender.sh); skipped
# without blender.
add_test(NAME checks.gltf_blender
         COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/gltf_test.py
                 $<TARGET_FILE:glovekit_cli> blender
                 ${PROJECT_SOURCE_DIR}/scripts/check-gltf-blender.sh)
set_tests_properties(checks.gltf_blender PROPERTIES LABELS "checks" SKIP_RETURN_CODE 77 TIMEOUT 300)
