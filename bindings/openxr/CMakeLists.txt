# SPDX-License-Identifier: Apache-2.0
# The OpenXR API layer XR_APILAYER_GLOVEKIT_hand_tracking (docs/openxr.md): a shared library the
# OpenXR loader loads, and its JSON manifests. It uses only GloveKit's public C API.
find_package(OpenXR CONFIG QUIET)
if(NOT OpenXR_FOUND)
  message(STATUS "bindings/openxr: libopenxr-dev missing (scripts/setup.sh installs it); skipped")
  return()
endif()

set(GK_XR_LAYER_NAME XR_APILAYER_GLOVEKIT_hand_tracking)
add_library(gk_openxr_layer MODULE layer.cpp glove_source.cpp)
set_target_properties(gk_openxr_layer PROPERTIES
  OUTPUT_NAME XrApiLayer_glovekit
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/openxr
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(gk_openxr_layer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gk_openxr_layer PRIVATE glovekit OpenXR::headers gk_warnings)

# The manifest, one template for the three copies: the implicit layer (loaded when the user sets
# GLOVEKIT_OPENXR=1, never when GLOVEKIT_OPENXR_DISABLE is set) and the explicit one (named in
# XR_ENABLE_API_LAYERS, which also sets its place in the chain).
function(gk_xr_manifest out library_path implicit)
  if(implicit)
    set(env_lines ",\n    \"enable_environment\": \"GLOVEKIT_OPENXR\",\n    \"disable_environment\": \"GLOVEKIT_OPENXR_DISABLE\"")
  else()
    set(env_lines "")
  endif()
  file(GENERATE OUTPUT ${out} CONTENT "{
  \"file_format_version\": \"1.0.0\",
  \"api_layer\": {
    \"name\": \"${GK_XR_LAYER_NAME}\",
    \"library_path\": \"${library_path}\",
    \"api_version\": \"1.0\",
    \"implementation_version\": \"${PROJECT_VERSION_MAJOR}${PROJECT_VERSION_MINOR}${PROJECT_VERSION_PATCH}\",
    \"description\": \"GloveKit gloves as XR_EXT_hand_tracking (docs/openxr.md)\",
    \"instance_extensions\": [
      { \"name\": \"XR_EXT_hand_tracking\", \"extension_version\": \"4\" },
      { \"name\": \"XR_EXT_hand_joints_motion_range\", \"extension_version\": \"1\" },
      { \"name\": \"XR_FB_hand_tracking_aim\", \"extension_version\": \"1\" }
    ]${env_lines}
  }
}
")
endfunction()

# In the build tree (tests/openxr points the loader here): build/<preset>/openxr/explicit.d and
# an XDG data directory holding the implicit one.
set(GK_XR_BUILD_EXPLICIT_DIR ${CMAKE_BINARY_DIR}/openxr/explicit.d CACHE INTERNAL "")
set(GK_XR_BUILD_XDG_DIR ${CMAKE_BINARY_DIR}/openxr/xdg CACHE INTERNAL "")
gk_xr_manifest(${GK_XR_BUILD_EXPLICIT_DIR}/XrApiLayer_glovekit.json
               "$<TARGET_FILE:gk_openxr_layer>" FALSE)
gk_xr_manifest(${GK_XR_BUILD_XDG_DIR}/openxr/1/api_layers/implicit.d/XrApiLayer_glovekit.json
               "$<TARGET_FILE:gk_openxr_layer>" TRUE)

# Installed next to Debian's own layers (openxr-layer-corevalidation's layout): the library in
# LIBDIR/openxr/1/api_layers, the manifests in DATADIR/openxr/1/api_layers/{implicit,explicit}.d,
# named with the multiarch triplet as Debian names its Multi-Arch: same layers' manifests. Their
# library_path is relative to the manifest (the loader resolves it so), which keeps an installed
# tree valid wherever its root is: scripts/package-test.sh loads the layer from a dpkg root.
set(gk_xr_libdir ${CMAKE_INSTALL_LIBDIR}/openxr/1/api_layers)
set(gk_xr_manifest_name XrApiLayer_glovekit.json)
if(CMAKE_LIBRARY_ARCHITECTURE)
  set(gk_xr_manifest_name XrApiLayer_glovekit.${CMAKE_LIBRARY_ARCHITECTURE}.json)
endif()
foreach(kind IN ITEMS implicit explicit)
  file(RELATIVE_PATH gk_xr_relative_lib ${CMAKE_INSTALL_FULL_DATADIR}/openxr/1/api_layers/${kind}.d
       ${CMAKE_INSTALL_FULL_LIBDIR}/openxr/1/api_layers/libXrApiLayer_glovekit.so)
  if(kind STREQUAL "implicit")
    set(gk_xr_implicit TRUE)
  else()
    set(gk_xr_implicit FALSE)
  endif()
  gk_xr_manifest(${CMAKE_CURRENT_BINARY_DIR}/install/${kind}.d/${gk_xr_manifest_name}
                 ${gk_xr_relative_lib} ${gk_xr_implicit})
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/install/${kind}.d/${gk_xr_manifest_name}
          DESTINATION ${CMAKE_INSTALL_DATADIR}/openxr/1/api_layers/${kind}.d COMPONENT openxr)
endforeach()
install(TARGETS gk_openxr_layer LIBRARY DESTINATION ${gk_xr_libdir} COMPONENT openxr)

if(GK_BUILD_TESTS)
  # The layer's tests live in tests/openxr; they need the targets above.
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/openxr ${CMAKE_BINARY_DIR}/tests/openxr)
endif()
