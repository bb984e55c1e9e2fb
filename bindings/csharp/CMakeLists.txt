# SPDX-License-Identifier: Apache-2.0
# The C# binding (Mono's mcs, C# 7.2, so that the same sources compile in Unity) and the Unity
# package built on it (bindings/unity). Tests run under Mono with Debian's NUnit 2.6 against the
# real libglovekit of this build and its sim:// gloves; ctest labels `csharp` and `unity`.
find_program(GK_MCS mcs)
find_program(GK_NUNIT_CONSOLE nunit-console)
file(GLOB gk_nunit_framework /usr/lib/cli/nunit.framework-2.6*/nunit.framework.dll)
if(NOT GK_MCS OR NOT GK_NUNIT_CONSOLE OR NOT gk_nunit_framework)
  message(STATUS "csharp: mcs, nunit-console or nunit.framework.dll missing (Debian: mono-mcs "
                 "nunit-console libnunit-cil-dev); the C# and Unity bindings are not built or tested")
  return()
endif()
list(GET gk_nunit_framework 0 gk_nunit_framework)

# The test scripts need only the standard library; Debian's python3 first (session rule), else
# the one bindings/CMakeLists.txt found.
find_program(GK_CS_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT GK_CS_PYTHON)
  set(GK_CS_PYTHON ${Python3_EXECUTABLE})
endif()

set(gk_cs_out ${CMAKE_CURRENT_BINARY_DIR})
set(gk_unity_dir ${PROJECT_SOURCE_DIR}/bindings/unity)
set(gk_mcs_flags -nologo -langversion:7.2 -target:library -warnaserror+ -debug)
file(GLOB gk_cs_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cs)
file(GLOB gk_cs_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/*.cs)
file(GLOB gk_unity_sources CONFIGURE_DEPENDS ${gk_unity_dir}/Runtime/Conversion/*.cs)
file(GLOB gk_unity_test_sources CONFIGURE_DEPENDS "${gk_unity_dir}/Tests~/*Tests.cs")

# GloveKit.dll: the binding as a .NET assembly for Mono/.NET programs.
add_custom_command(
  OUTPUT ${gk_cs_out}/GloveKit.dll
  COMMAND ${GK_MCS} ${gk_mcs_flags} -out:${gk_cs_out}/GloveKit.dll ${gk_cs_sources}
  DEPENDS ${gk_cs_sources}
  COMMENT "mcs: GloveKit.dll"
  VERBATIM)
# GloveKit.Tests.dll, with nunit.framework.dll beside it for nunit-console.
add_custom_command(
  OUTPUT ${gk_cs_out}/GloveKit.Tests.dll
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${gk_nunit_framework} ${gk_cs_out}/nunit.framework.dll
  COMMAND ${GK_MCS} ${gk_mcs_flags} -out:${gk_cs_out}/GloveKit.Tests.dll -r:${gk_cs_out}/GloveKit.dll
          -r:${gk_nunit_framework} ${gk_cs_test_sources}
  DEPENDS ${gk_cs_out}/GloveKit.dll ${gk_cs_test_sources}
  COMMENT "mcs: GloveKit.Tests.dll"
  VERBATIM)
# The Unity runtime as Unity compiles it (the binding plus the frame conversion, one assembly,
# GloveKit.Runtime.asmdef) and its tests.
add_custom_command(
  OUTPUT ${gk_cs_out}/unity/GloveKit.Runtime.dll ${gk_cs_out}/unity/GloveKit.Unity.Tests.dll
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gk_cs_out}/unity
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${gk_nunit_framework} ${gk_cs_out}/unity/nunit.framework.dll
  COMMAND ${GK_MCS} ${gk_mcs_flags} -out:${gk_cs_out}/unity/GloveKit.Runtime.dll ${gk_cs_sources}
          ${gk_unity_sources}
  COMMAND ${GK_MCS} ${gk_mcs_flags} -out:${gk_cs_out}/unity/GloveKit.Unity.Tests.dll
          -r:${gk_cs_out}/unity/GloveKit.Runtime.dll -r:${gk_nunit_framework} ${gk_unity_test_sources}
  DEPENDS ${gk_cs_sources} ${gk_unity_sources} ${gk_unity_test_sources}
  COMMENT "mcs: GloveKit.Runtime.dll (Unity) and its tests"
  VERBATIM)
add_custom_target(gk_csharp ALL
  DEPENDS ${gk_cs_out}/GloveKit.Tests.dll ${gk_cs_out}/unity/GloveKit.Unity.Tests.dll)
add_dependencies(gk_csharp glovekit gk_abi_json)

# bench/PoseBench.exe: garbage and time per call of the per-frame pose functions (issue 23). Not
# built by default and not a test (it prints figures):
#   cmake --build build/dev --target gk_csharp_bench
#   LD_LIBRARY_PATH=build/dev/sdk/src/capi mono build/dev/bindings/csharp/PoseBench.exe 20000
add_custom_command(
  OUTPUT ${gk_cs_out}/PoseBench.exe
  COMMAND ${GK_MCS} -nologo -langversion:7.2 -warnaserror+ -debug -define:GK_FILL_API
          -out:${gk_cs_out}/PoseBench.exe -r:${gk_cs_out}/GloveKit.dll
          ${CMAKE_CURRENT_SOURCE_DIR}/bench/PoseBench.cs
  DEPENDS ${gk_cs_out}/GloveKit.dll ${CMAKE_CURRENT_SOURCE_DIR}/bench/PoseBench.cs
  COMMENT "mcs: PoseBench.exe"
  VERBATIM)
add_custom_target(gk_csharp_bench DEPENDS ${gk_cs_out}/PoseBench.exe)
add_dependencies(gk_csharp_bench glovekit)

# nunit-console: -run picks a namespace; -noshadow runs the assemblies where they are, next to the
# library path ctest gives; the result XML goes to the build tree, not the source tree.
set(gk_cs_env
    "LD_LIBRARY_PATH=$<TARGET_FILE_DIR:glovekit>"
    "GK_ABI_JSON=${GK_ABI_JSON}"
    "GLOVEKIT_CONFIG_DIR=${CMAKE_BINARY_DIR}/test-config")
foreach(suite Abi Api)
  string(TOLOWER ${suite} lower)
  add_test(NAME csharp_${lower}
           COMMAND ${GK_NUNIT_CONSOLE} -nologo -noshadow -run:GloveKit.Tests.${suite}
                   -xml:${gk_cs_out}/csharp_${lower}.xml ${gk_cs_out}/GloveKit.Tests.dll)
  set_tests_properties(csharp_${lower} PROPERTIES LABELS csharp ENVIRONMENT "${gk_cs_env}" TIMEOUT 300)
endforeach()

# The same test on an edited copy of the header, described by gk_abi.py as the build does: it must
# fail and name each edit (tests/header_change_test.py).
add_test(NAME csharp_header_change
         COMMAND ${GK_CS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/tests/header_change_test.py
                 --include ${PROJECT_SOURCE_DIR}/sdk/include --gk-abi ${PROJECT_SOURCE_DIR}/bindings/abi/gk_abi.py
                 --cc ${CMAKE_C_COMPILER} --clang ${GK_CLANG} --nunit-console ${GK_NUNIT_CONSOLE}
                 --tests-dll ${gk_cs_out}/GloveKit.Tests.dll --work ${gk_cs_out}/header_change)
set_tests_properties(csharp_header_change PROPERTIES LABELS csharp TIMEOUT 120)

# The README's example, extracted and run as written on plain sim:// (tests/readme_snippet_test.py).
find_program(GK_MONO mono)
if(GK_MONO)
  add_test(NAME csharp_readme
           COMMAND ${GK_CS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/tests/readme_snippet_test.py
                   --readme ${CMAKE_CURRENT_SOURCE_DIR}/README.md --mcs ${GK_MCS} --mono ${GK_MONO}
                   --dll-dir ${gk_cs_out} --lib-dir $<TARGET_FILE_DIR:glovekit>
                   --work ${gk_cs_out}/readme)
  set_tests_properties(csharp_readme PROPERTIES LABELS csharp TIMEOUT 200)
endif()

add_test(NAME unity_conversion
         COMMAND ${GK_NUNIT_CONSOLE} -nologo -noshadow -xml:${gk_cs_out}/unity/unity_conversion.xml
                 ${gk_cs_out}/unity/GloveKit.Unity.Tests.dll)
set_tests_properties(unity_conversion PROPERTIES LABELS unity TIMEOUT 120)

# The package as Unity gets it: pack.py into the build tree, then every check of check_package.py
# (the Windows DLL of the mingw build is packed when build/win has one; the package CI ships, with
# the DLL required, is made by scripts/test-windows.sh after the mingw build).
set(GK_UNITY_WINDOWS_DLL ${PROJECT_SOURCE_DIR}/build/win/sdk/src/capi/glovekit.dll CACHE FILEPATH
    "glovekit.dll of the mingw build, packed into the Unity package when it exists")
add_test(NAME unity_package
         COMMAND ${GK_CS_PYTHON} ${gk_unity_dir}/Tests~/check_package.py
                 --out ${gk_cs_out}/unity/package --linux-lib $<TARGET_FILE:glovekit>
                 --abi-json ${GK_ABI_JSON} --mcs ${GK_MCS} --windows-dll ${GK_UNITY_WINDOWS_DLL}
                 --sdk-version ${PROJECT_VERSION} --homepage ${PROJECT_HOMEPAGE_URL})
set_tests_properties(unity_package PROPERTIES LABELS unity TIMEOUT 120)

# The XR Hands subsystem provider (bindings/unity/Runtime/XRHands): packed, compiled with and
# without XR Hands against the XR Hands API surface (Tests~/XRHandsApiStub.cs), and driven on
# sim:// through the packed libglovekit (Tests~/check_xrhands.py, Tests~/XRHandsProviderTest.cs).
add_test(NAME unity_xrhands
         COMMAND ${GK_CS_PYTHON} ${gk_unity_dir}/Tests~/check_xrhands.py
                 --out ${gk_cs_out}/unity/xrhands --linux-lib $<TARGET_FILE:glovekit> --mcs ${GK_MCS}
                 --nunit-console ${GK_NUNIT_CONSOLE} --nunit-framework ${gk_nunit_framework})
set_tests_properties(unity_xrhands PROPERTIES LABELS unity TIMEOUT 300)
# Each of check_package.py's layout rules on a package broken in that one way (seconds: no mcs).
add_test(NAME unity_package_rules
         COMMAND ${GK_CS_PYTHON} ${gk_unity_dir}/Tests~/check_package_rules_test.py
                 --out ${gk_cs_out}/unity/rules --linux-lib $<TARGET_FILE:glovekit>
                 --abi-json ${GK_ABI_JSON} --sdk-version ${PROJECT_VERSION}
                 --homepage ${PROJECT_HOMEPAGE_URL})
set_tests_properties(unity_package_rules PROPERTIES LABELS unity TIMEOUT 60)
