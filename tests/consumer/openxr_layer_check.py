#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The installed OpenXR layer as Khronos' loader sees it (scripts/package-test.sh runs this after
dpkg -i of the packages into an empty root; the environment points the loader at that root):

1. xrEnumerateApiLayerProperties() of Debian's loader (libopenxr-loader1) lists
   XR_APILAYER_GLOVEKIT_hand_tracking: the explicit manifest is where the loader looks;
2. each manifest (implicit.d, explicit.d) parses, names the layer, and its library_path, resolved
   as the loader resolves a relative one (against the manifest's directory), is the packaged
   library; the implicit one is enabled by GLOVEKIT_OPENXR and disabled by GLOVEKIT_OPENXR_DISABLE;
3. the library loads (its libglovekit from the root) and exports the loader's entry point
   xrNegotiateLoaderApiLayerInterface.

Usage: openxr_layer_check.py --root DIR --multiarch TRIPLET
"""

import argparse
import ctypes
import json
import os
import sys

LAYER = "XR_APILAYER_GLOVEKIT_hand_tracking"
XR_TYPE_API_LAYER_PROPERTIES = 1  # openxr.h


class XrApiLayerProperties(ctypes.Structure):
    _fields_ = [("type", ctypes.c_int32), ("next", ctypes.c_void_p),
                ("layerName", ctypes.c_char * 256), ("specVersion", ctypes.c_uint64),
                ("layerVersion", ctypes.c_uint32), ("description", ctypes.c_char * 256)]


def fail(message):
    print(f"openxr_layer_check: {message}", file=sys.stderr)
    sys.exit(1)


def enumerated_layers():
    try:
        loader = ctypes.CDLL("libopenxr_loader.so.1")
    except OSError as e:
        fail(f"cannot load Debian's OpenXR loader (libopenxr-loader1): {e}")
    enumerate_layers = loader.xrEnumerateApiLayerProperties
    enumerate_layers.argtypes = [ctypes.c_uint32, ctypes.POINTER(ctypes.c_uint32),
                                 ctypes.POINTER(XrApiLayerProperties)]
    enumerate_layers.restype = ctypes.c_int32
    count = ctypes.c_uint32(0)
    result = enumerate_layers(0, ctypes.byref(count), None)
    if result != 0:
        fail(f"xrEnumerateApiLayerProperties (count) returned {result}")
    layers = (XrApiLayerProperties * max(count.value, 1))()
    for layer in layers:
        layer.type = XR_TYPE_API_LAYER_PROPERTIES
    result = enumerate_layers(count.value, ctypes.byref(count), layers)
    if result != 0:
        fail(f"xrEnumerateApiLayerProperties returned {result}")
    return [layers[i].layerName.decode() for i in range(count.value)]


def check_manifest(root, multiarch, kind):
    path = os.path.join(root, "usr/share/openxr/1/api_layers", f"{kind}.d",
                        f"XrApiLayer_glovekit.{multiarch}.json")
    try:
        with open(path, encoding="utf-8") as fh:
            manifest = json.load(fh)
    except (OSError, ValueError) as e:
        fail(f"{path}: {e}")
    layer = manifest.get("api_layer", {})
    if layer.get("name") != LAYER:
        fail(f"{path}: names {layer.get('name')!r}, not {LAYER}")
    library = layer.get("library_path", "")
    resolved = os.path.normpath(os.path.join(os.path.dirname(path), library))
    expected = os.path.join(root, "usr/lib", multiarch, "openxr/1/api_layers/libXrApiLayer_glovekit.so")
    if os.path.isabs(library) or resolved != os.path.normpath(expected):
        fail(f"{path}: library_path {library!r} resolves to {resolved}, not the packaged {expected}")
    if kind == "implicit" and (layer.get("enable_environment") != "GLOVEKIT_OPENXR" or
                               layer.get("disable_environment") != "GLOVEKIT_OPENXR_DISABLE"):
        fail(f"{path}: the implicit layer must be enabled by GLOVEKIT_OPENXR, disabled by "
             "GLOVEKIT_OPENXR_DISABLE")
    return resolved


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", required=True)
    ap.add_argument("--multiarch", required=True)
    args = ap.parse_args()
    names = enumerated_layers()
    if LAYER not in names:
        fail(f"the loader lists {names}, not {LAYER} (XDG_DATA_DIRS={os.environ.get('XDG_DATA_DIRS')})")
    libraries = {check_manifest(args.root, args.multiarch, kind) for kind in ("implicit", "explicit")}
    for library in sorted(libraries):
        try:
            handle = ctypes.CDLL(library)
        except OSError as e:
            fail(f"{library} does not load: {e}")
        if not hasattr(handle, "xrNegotiateLoaderApiLayerInterface"):
            fail(f"{library} does not export xrNegotiateLoaderApiLayerInterface")
    print(f"openxr_layer_check: the loader lists {LAYER}; both manifests resolve to "
          f"{', '.join(sorted(libraries))}, which loads and negotiates")


if __name__ == "__main__":
    main()
