#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The C# README's example (bindings/csharp/README.md, the ```csharp block under "## Use"),
extracted, compiled as written with mcs (C# 7.2, warnings as errors) against GloveKit.dll and run
under Mono on the build's library: plain sim:// with its default sensor errors, in real time, an
empty calibration directory (a first run). Fails with the program's output when it does not build,
exits non-zero, or does not end within the time limit.

Usage: readme_snippet_test.py --readme PATH --mcs MCS --mono MONO --dll-dir DIR --lib-dir DIR
                              --work DIR [--timeout S]

The example's pose calibration needs the stillness detection of issue 19 item 1 to find its
holds on default sensor errors."""

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile


def example(readme):
    with open(readme, encoding="utf-8") as f:
        text = f.read()
    parts = text.split("\n## Use\n", 1)
    if len(parts) != 2:
        sys.exit(f"{readme}: no '## Use' section")
    m = re.search(r"```csharp\n(.*?)```", parts[1], re.S)
    if not m:
        sys.exit(f"{readme}: no ```csharp block in '## Use'")
    return m.group(1)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--readme", required=True)
    p.add_argument("--mcs", required=True)
    p.add_argument("--mono", required=True)
    p.add_argument("--dll-dir", required=True)
    p.add_argument("--lib-dir", required=True)
    p.add_argument("--work", required=True)
    p.add_argument("--timeout", type=float, default=150.0)
    a = p.parse_args()
    code = example(a.readme)
    if "errors=0" in code:
        sys.exit("the README example hides behind errors=0: it must run on the default errors")
    os.makedirs(a.work, exist_ok=True)
    source = os.path.join(a.work, "readme_example.cs")
    exe = os.path.join(a.work, "readme_example.exe")
    with open(source, "w", encoding="utf-8") as f:
        f.write(code)
    dll = os.path.join(a.dll_dir, "GloveKit.dll")
    shutil.copy(dll, a.work)  # next to the program, where Mono looks for it
    built = subprocess.run([a.mcs, "-nologo", "-langversion:7.2", "-warnaserror+",
                            "-r:" + dll, "-out:" + exe, source], capture_output=True, text=True)
    if built.returncode != 0:
        sys.exit(f"the README example does not compile as written:\n{built.stdout}{built.stderr}")
    config = tempfile.mkdtemp(prefix="gk-readme-config-")
    env = dict(os.environ, LD_LIBRARY_PATH=a.lib_dir, GLOVEKIT_CONFIG_DIR=config)
    try:
        ran = subprocess.run([a.mono, exe], capture_output=True, text=True, env=env,
                             timeout=a.timeout, cwd=a.work)
    except subprocess.TimeoutExpired as e:
        out = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
        sys.exit(f"the README example did not end within {a.timeout:.0f} s; its output:\n"
                 f"{out[-2000:]}")
    finally:
        shutil.rmtree(config, ignore_errors=True)
    if ran.returncode != 0:
        sys.exit(f"the README example exited {ran.returncode}:\n{ran.stdout[-2000:]}"
                 f"{ran.stderr[-2000:]}")
    tips = [line for line in ran.stdout.splitlines() if "index tip at" in line]
    if not tips:
        sys.exit(f"the README example printed no pose:\n{ran.stdout[-2000:]}")
    print(f"README example: built, ran, {len(tips)} poses printed; last: {tips[-1].strip()}")


if __name__ == "__main__":
    main()
