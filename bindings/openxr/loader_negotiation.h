// SPDX-License-Identifier: Apache-2.0
// The OpenXR loader's negotiation interface with API layers and runtimes, as the loader of
// OpenXR 1.0 defines it (Khronos' OpenXR-SDK, src/common/loader_interfaces.h, and the "OpenXR
// Loader - Design and Operation" document, sections "API Layer Interface Negotiation" and
// "Runtime Interface Negotiation"). Debian's libopenxr-dev 1.0.20 installs only the application
// headers, so the layer (bindings/openxr) and the test runtime (tests/openxr) declare these
// structs once, here. Their layout is a stable ABI between the loader and what it loads
// (interface version 1); field names follow the loader's spelling.
#pragma once

#include <openxr/openxr.h>

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/// The loader's interface version this code speaks (the only one that exists up to 1.0.34).
#define GK_XR_LOADER_INTERFACE_VERSION 1u
#define GK_XR_LOADER_INFO_STRUCT_VERSION 1u
#define GK_XR_API_LAYER_INFO_STRUCT_VERSION 1u
#define GK_XR_API_LAYER_CREATE_INFO_STRUCT_VERSION 1u
#define GK_XR_API_LAYER_NEXT_INFO_STRUCT_VERSION 1u
#define GK_XR_RUNTIME_INFO_STRUCT_VERSION 1u
#define GK_XR_API_LAYER_MAX_SETTINGS_PATH_SIZE 512

typedef enum XrLoaderInterfaceStructs {
  XR_LOADER_INTERFACE_STRUCT_UNINTIALIZED = 0,
  XR_LOADER_INTERFACE_STRUCT_LOADER_INFO = 1,
  XR_LOADER_INTERFACE_STRUCT_API_LAYER_REQUEST = 2,
  XR_LOADER_INTERFACE_STRUCT_RUNTIME_REQUEST = 3,
  XR_LOADER_INTERFACE_STRUCT_API_LAYER_CREATE_INFO = 4,
  XR_LOADER_INTERFACE_STRUCT_API_LAYER_NEXT_INFO = 5,
  XR_LOADER_INTERFACE_STRUCTS_MAX_ENUM = 0x7FFFFFFF
} XrLoaderInterfaceStructs;

typedef struct XrApiLayerCreateInfo XrApiLayerCreateInfo;

typedef XrResult(XRAPI_PTR *PFN_xrCreateApiLayerInstance)(const XrInstanceCreateInfo *info,
                                                          const XrApiLayerCreateInfo *apiLayerInfo,
                                                          XrInstance *instance);

/// What the loader offers: the interface and API versions it accepts.
typedef struct XrNegotiateLoaderInfo {
  XrLoaderInterfaceStructs structType;
  uint32_t structVersion;
  size_t structSize;
  uint32_t minInterfaceVersion;
  uint32_t maxInterfaceVersion;
  XrVersion minApiVersion;
  XrVersion maxApiVersion;
} XrNegotiateLoaderInfo;

/// What a layer answers: its versions and its two entry points.
typedef struct XrNegotiateApiLayerRequest {
  XrLoaderInterfaceStructs structType;
  uint32_t structVersion;
  size_t structSize;
  uint32_t layerInterfaceVersion;
  XrVersion layerApiVersion;
  PFN_xrGetInstanceProcAddr getInstanceProcAddr;
  PFN_xrCreateApiLayerInstance createApiLayerInstance;
} XrNegotiateApiLayerRequest;

/// What a runtime answers.
typedef struct XrNegotiateRuntimeRequest {
  XrLoaderInterfaceStructs structType;
  uint32_t structVersion;
  size_t structSize;
  uint32_t runtimeInterfaceVersion;
  XrVersion runtimeApiVersion;
  PFN_xrGetInstanceProcAddr getInstanceProcAddr;
} XrNegotiateRuntimeRequest;

/// One element of the chain below a layer: the next layer, or the runtime at the end.
typedef struct XrApiLayerNextInfo {
  XrLoaderInterfaceStructs structType;
  uint32_t structVersion;
  size_t structSize;
  char layerName[XR_MAX_API_LAYER_NAME_SIZE];
  PFN_xrGetInstanceProcAddr nextGetInstanceProcAddr;
  PFN_xrCreateApiLayerInstance nextCreateApiLayerInstance;
  struct XrApiLayerNextInfo *next;
} XrApiLayerNextInfo;

/// Passed to each layer's xrCreateApiLayerInstance; a layer hands it on with `nextInfo` advanced.
struct XrApiLayerCreateInfo {
  XrLoaderInterfaceStructs structType;
  uint32_t structVersion;
  size_t structSize;
  void *loaderInstance;
  char settings_file_location[GK_XR_API_LAYER_MAX_SETTINGS_PATH_SIZE];
  XrApiLayerNextInfo *nextInfo;
};

#ifdef __cplusplus
}
#endif
