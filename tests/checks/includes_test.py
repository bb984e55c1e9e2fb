#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""includes.py fails on what it is for: a tree with an include cycle between public headers and a
stage that includes a later stage's header is refused with both named; the same tree without them
passes. Usage: includes_test.py INCLUDES_PY"""
import os
import subprocess
import sys
import tempfile

STAGES = "util:;fusion:util;device:util,fusion;capi:"


def write(root, rel, text):
    path = os.path.join(root, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as fh:
        fh.write(text)


def run(script, root):
    p = subprocess.run([sys.executable, script, "--source-dir", root, "--stages", STAGES],
                       capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


def main():
    script = sys.argv[1]
    failures = []
    with tempfile.TemporaryDirectory() as root:
        write(root, "sdk/include/glovekit/glovekit.h", "#include <glovekit/common.h>\n")
        write(root, "sdk/include/glovekit/common.h", "#include <stdint.h>\n")
        write(root, "sdk/src/util/log.hpp", "#include <glovekit/glovekit.h>\n")
        write(root, "sdk/src/fusion/qekf.hpp", '#include "util/log.hpp"\n')
        write(root, "sdk/src/device/device.hpp", '#include "fusion/qekf.hpp"\n')
        write(root, "sdk/src/capi/pose.cpp", '#include "device/device.hpp"\n')
        code, out = run(script, root)
        if code != 0:
            failures.append(f"a clean tree failed:\n{out}")
        write(root, "sdk/include/glovekit/common.h", "#include <glovekit/glovekit.h>\n")
        write(root, "sdk/src/fusion/qekf.hpp", '#include "util/log.hpp"\n#include "device/x.hpp"\n')
        code, out = run(script, root)
        for expected in ("cycle: common.h -> glovekit.h -> common.h",
                         "sdk/src/fusion/qekf.hpp:2: #include \"device/x.hpp\": stage 'fusion'"):
            if code == 0 or expected not in out:
                failures.append(f"expected a failure with {expected!r}, got {code}:\n{out}")
    if failures:
        print("\n".join(failures))
        return 1
    print("includes_test: ok (a clean tree passes; a header cycle and a forbidden include fail)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
