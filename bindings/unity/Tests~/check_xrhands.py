#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The XR Hands provider as the package ships it (ctest unity_xrhands; no Unity here).

Packs com.glovekit.unity with pack.py, then on the packed tree:
  - Runtime/XRHands/GloveKit.XRHands.asmdef is its own assembly, referencing GloveKit.Runtime and
    Unity.XR.Hands, compiled only where com.unity.xr.hands (1.3+) is installed (versionDefines
    defines GLOVEKIT_XR_HANDS, defineConstraints requires it);
  - without XR Hands its sources compile to nothing (no reference to XR Hands, no error);
  - with it they compile with mcs (C# 7.2, warnings as errors) against Tests~/UnityEngineStub.cs
    and Tests~/XRHandsApiStub.cs, the Runtime assembly built from the packed sources the way
    GloveKit.Runtime.asmdef takes them (everything under Runtime/ but XRHands/);
  - Tests~/XRHandsProviderTest.cs runs under nunit-console against the packed libglovekit.so.

Usage: check_xrhands.py --out DIR --linux-lib PATH --mcs PATH --nunit-console PATH --nunit-framework DLL
"""

import argparse
import glob
import json
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import check_package as cp  # noqa: E402  (packing and compiling as the package check does)


def fail(message):
    print("check_xrhands: FAILED: " + message)
    sys.exit(1)


def mcs(args, out, sources, refs=(), defines=()):
    r = cp.mcs(args.mcs, out, sources, refs, defines)
    if r.returncode != 0:
        fail("mcs " + os.path.basename(out) + ":\n" + r.stdout + r.stderr)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--linux-lib", required=True)
    ap.add_argument("--mcs", required=True)
    ap.add_argument("--nunit-console", required=True)
    ap.add_argument("--nunit-framework", required=True)
    args = ap.parse_args()
    out = os.path.abspath(args.out)
    if os.path.exists(out):
        shutil.rmtree(out)
    os.makedirs(out)

    pkg = cp.pack(out, args.linux_lib, tarball=False, quiet=True)
    runtime = os.path.join(pkg, "Runtime")
    xrhands = os.path.join(runtime, "XRHands")

    with open(os.path.join(xrhands, "GloveKit.XRHands.asmdef")) as fh:
        asmdef = json.load(fh)
    if asmdef.get("name") != "GloveKit.XRHands":
        fail("asmdef name " + str(asmdef.get("name")))
    if sorted(asmdef.get("references", [])) != ["GloveKit.Runtime", "Unity.XR.Hands"]:
        fail("asmdef references " + str(asmdef.get("references")))
    defines = [v for v in asmdef.get("versionDefines", []) if v.get("name") == "com.unity.xr.hands"]
    if len(defines) != 1 or defines[0].get("define") != "GLOVEKIT_XR_HANDS":
        fail("no versionDefine GLOVEKIT_XR_HANDS on com.unity.xr.hands: " + str(asmdef.get("versionDefines")))
    if asmdef.get("defineConstraints") != ["GLOVEKIT_XR_HANDS"]:
        fail("defineConstraints must be [GLOVEKIT_XR_HANDS]: " + str(asmdef.get("defineConstraints")))
    if asmdef.get("noEngineReferences") is not False:
        fail("the XR Hands assembly needs UnityEngine (noEngineReferences false)")
    for path in glob.glob(os.path.join(xrhands, "*")):
        if not path.endswith(".meta") and not os.path.exists(path + ".meta"):
            fail("no meta for " + os.path.relpath(path, pkg))

    xr_src = sorted(glob.glob(os.path.join(xrhands, "*.cs")))
    if len(xr_src) < 2:
        fail("no provider sources in " + xrhands)
    runtime_src = sorted(p for p in glob.glob(os.path.join(runtime, "**", "*.cs"), recursive=True)
                         if not p.startswith(xrhands + os.sep))

    # Without XR Hands: the define is absent, the sources are empty and need no reference.
    mcs(args, os.path.join(out, "without-xrhands.dll"), xr_src)

    engine = mcs(args, os.path.join(out, "UnityEngine.dll"), [os.path.join(HERE, "UnityEngineStub.cs")])
    hands = mcs(args, os.path.join(out, "Unity.XR.Hands.dll"), [os.path.join(HERE, "XRHandsApiStub.cs")], [engine])
    gk_runtime = mcs(args, os.path.join(out, "GloveKit.Runtime.dll"), runtime_src)
    provider = mcs(args, os.path.join(out, "GloveKit.XRHands.dll"), xr_src, [gk_runtime, engine, hands],
                   ["GLOVEKIT_XR_HANDS"])
    shutil.copy2(args.nunit_framework, os.path.join(out, "nunit.framework.dll"))
    tests = mcs(args, os.path.join(out, "GloveKit.XRHands.Tests.dll"), [os.path.join(HERE, "XRHandsProviderTest.cs")],
                [gk_runtime, engine, hands, provider, os.path.join(out, "nunit.framework.dll")], ["GLOVEKIT_XR_HANDS"])

    # The packed (stripped) library, and an empty configuration folder: no stored calibration.
    env = dict(os.environ)
    env["LD_LIBRARY_PATH"] = os.path.join(runtime, "Plugins", "Linux", "x86_64")
    config = os.path.join(out, "config")
    os.makedirs(config)
    env["GLOVEKIT_CONFIG_DIR"] = config
    r = subprocess.run([args.nunit_console, "-nologo", "-noshadow", "-xml:" + os.path.join(out, "unity_xrhands.xml"),
                        tests], env=env, cwd=out)
    if r.returncode != 0:
        fail(f"nunit-console exited {r.returncode}")
    print(f"check_xrhands: ok: {len(xr_src)} provider sources compiled with and without XR Hands, tests passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
