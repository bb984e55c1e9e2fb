# SPDX-License-Identifier: Apache-2.0
"""What every glovekit CLI test script shares: running the tool and failing with a message."""
import subprocess
import sys


def check(cond, what):
    """Fails the test with `what` unless `cond`."""
    if not cond:
        sys.exit("FAILED: " + what)


def runner(glovekit, timeout=300):
    """run(*args, expect=0): runs glovekit with args, fails the test on another exit code, returns
    the CompletedProcess (text stdout and stderr)."""

    def run(*args, expect=0):
        p = subprocess.run([glovekit, *args], capture_output=True, text=True, timeout=timeout)
        if p.returncode != expect:
            sys.exit(f"glovekit {' '.join(args)}: exit {p.returncode}, expected {expect}\n"
                     f"stdout: {p.stdout}\nstderr: {p.stderr}")
        return p

    return run


def gapped_pose_csv(pose_csv, out):
    """Writes to OUT a copy of POSE_CSV (100 Hz, as sim --truth writes it) without the frames at
    0.30..0.34 s (a gap) and one row (left index_tip at 0.50 s): the input of the exporters'
    irregular-and-missing tests. Returns OUT."""
    lines = open(pose_csv).read().splitlines()
    kept = [lines[0]]
    for line in lines[1:]:
        f = line.split(",")
        t = round(float(f[0]) * 100)
        if 30 <= t <= 34:
            continue
        if t == 50 and f[1] == "left" and f[2] == "index_tip":
            continue
        kept.append(line)
    with open(out, "w") as fh:
        fh.write("\n".join(kept) + "\n")
    return out
