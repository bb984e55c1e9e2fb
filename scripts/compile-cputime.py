#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""CPU seconds of a build's compiles, for comparing build set-ups on a shared machine.

    scripts/compile-cputime.py BUILD_DIR/compile_commands.json REGEX

Runs, one at a time, every entry of compile_commands.json whose output (-o) matches REGEX, writing
the object to a scratch file (the build tree is left alone), and prints each one's user + system
CPU seconds and the total. CPU time counts the machine's other work far less than wall time does
(docs/testing.md "Figures"). Run it without a compiler launcher in the entries (compile_commands.json
has none), so ccache plays no part.
"""
import json
import re
import resource
import subprocess
import sys
import tempfile
import time


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    with open(sys.argv[1], encoding="utf-8") as f:
        entries = json.load(f)
    pattern = re.compile(sys.argv[2])
    scratch = tempfile.NamedTemporaryFile(suffix=".o", delete=False).name
    total_cpu = total_wall = 0.0
    failed = 0
    for entry in entries:
        out = re.search(r" -o (\S+)", entry["command"])
        if not out or not pattern.search(out.group(1)):
            continue
        command = entry["command"].replace(out.group(0), " -o " + scratch)
        command = re.sub(r" -MD -MT \S+ -MF \S+", "", command)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.monotonic()
        run = subprocess.run(command, shell=True, cwd=entry["directory"], capture_output=True,
                             text=True, check=False)
        wall = time.monotonic() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        total_cpu += cpu
        total_wall += wall
        print(f"{cpu:7.1f} {'FAILED' if run.returncode else 'ok'} {out.group(1)}", flush=True)
        if run.returncode:
            failed += 1
            print(run.stderr, file=sys.stderr)
    print(f"TOTAL {total_cpu:.1f} s CPU, {total_wall:.1f} s wall: {sys.argv[2]}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
