#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""A header change the C# binding misses fails its check, end to end: copies sdk/include, edits
glovekit.h the way a new version might (a field appended to a struct, an enum value renumbered, a
function added), describes the edited header with bindings/abi/gk_abi.py exactly as the build
does, and runs the binding's ABI test on that description. The test must fail and name each of the
three changes; the same test on the real header passes (ctest csharp_abi).

Usage: header_change_test.py --include DIR --gk-abi PATH --cc CC --clang CLANG
                             --nunit-console PATH --tests-dll PATH --work DIR
"""

import argparse
import os
import shutil
import subprocess
import sys

EDITS = [
    # (text in glovekit.h, replacement, what the checker must say)
    ("  float accel_range_m_s2;    /**< Accelerometer full scale, m/s^2. */\n} gk_glove_info;",
     "  float accel_range_m_s2;    /**< Accelerometer full scale, m/s^2. */\n"
     "  uint32_t battery_percent;\n} gk_glove_info;",
     "struct gk_glove_info: sizeof 72 in C, Marshal.SizeOf(GloveInfo) = 68"),
    ("  GK_LINK_STATE_ENDED = 4,", "  GK_LINK_STATE_ENDED = 7,",
     "enum gk_link_state: GK_LINK_STATE_ENDED is 7 in C, LinkState.Ended = 4 in C#"),
    ("GK_API gk_result gk_device_record_stop(gk_device *device);",
     "GK_API gk_result gk_device_record_stop(gk_device *device);\n"
     "GK_API gk_result gk_device_record_pause(gk_device *device);",
     "function gk_device_record_pause: no DllImport"),
]


def main():
    ap = argparse.ArgumentParser()
    for a in ("--include", "--gk-abi", "--cc", "--clang", "--nunit-console", "--tests-dll", "--work"):
        ap.add_argument(a, required=True)
    args = ap.parse_args()

    include = os.path.join(args.work, "include")
    if os.path.exists(include):
        shutil.rmtree(include)
    shutil.copytree(args.include, include)
    header = os.path.join(include, "glovekit", "glovekit.h")
    with open(header) as fh:
        text = fh.read()
    for old, new, _ in EDITS:
        if text.count(old) != 1:
            print(f"header_change_test: the header no longer has exactly one {old!r}; update EDITS")
            return 1
        text = text.replace(old, new)
    with open(header, "w") as fh:
        fh.write(text)

    abi_json = os.path.join(args.work, "glovekit-abi-edited.json")
    subprocess.run([sys.executable, args.gk_abi, "--include", include, "--out", abi_json, "--cc", args.cc,
                    "--clang", args.clang], check=True)
    env = dict(os.environ, GK_ABI_JSON=abi_json)
    r = subprocess.run([args.nunit_console, "-nologo", "-noshadow",
                        "-run:GloveKit.Tests.Abi.AbiTests.TheBindingMatchesTheHeaderDescription",
                        "-xml:" + os.path.join(args.work, "header_change.xml"), args.tests_dll],
                       env=env, capture_output=True, text=True)
    out = r.stdout + r.stderr
    failed = []
    if r.returncode == 0:
        failed.append("the binding's ABI test passed on an edited header")
    for _, _, expected in EDITS:
        if expected not in out:
            failed.append("not reported: " + expected)
    if failed:
        print(out)
        print("header_change_test: FAILED\n  " + "\n  ".join(failed))
        return 1
    print(f"header_change_test: ok: the ABI test failed (exit {r.returncode}) and named all {len(EDITS)} edits")
    return 0


if __name__ == "__main__":
    sys.exit(main())
