#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""glovekit --limits and --limit (docs/cli.md, docs/joint-angles.md "Limits and modes"): bad values
are refused before anything is written and name the DOF; on a simulated recording (default sensor
errors) a narrow clamped limit moves only the joints below it, and measure mode never clamps.

Usage: limits_test.py GLOVEKIT_BINARY TEST_NAME
"""
import os
import sys
import tempfile

from cli_common import check, runner

GLOVEKIT = sys.argv[1]
TEST = sys.argv[2]
TMP = tempfile.mkdtemp(prefix="gk_limits_")
os.environ.setdefault("GLOVEKIT_CONFIG_DIR", os.path.join(TMP, "config"))

run = runner(GLOVEKIT, timeout=300)
INDEX_BELOW_PIP = ("index_intermediate", "index_distal", "index_tip")


def read_rows(path):
    """{(t_s, side, joint): the rest of the row as text}"""
    out = {}
    with open(path) as f:
        check(f.readline().startswith("t_s,side,joint,"), f"{path}: header")
        for line in f:
            c = line.strip().split(",")
            out[(c[0], c[1], c[2])] = tuple(float(v) for v in c[3:])
    return out


def test_limits_bad_values():
    rec = os.path.join(TMP, "r.gkrec")
    run("-q", "sim", "--duration", "12", "--seed", "5", "--record", rec)
    out = os.path.join(TMP, "bad.csv")
    for args, named in [
        (["--limit", "index_pip_flexion=30:10"], "index_pip_flexion"),  # min > max
        (["--limit", "index_pip_flexion=10:10"], "index_pip_flexion"),  # empty
        (["--limit", "index_pip_flexion=nan:10"], "index_pip_flexion"),  # NaN
        (["--limit", "index_pip_flexion=-5:200"], "index_pip_flexion"),  # out of range
        (["--limit", "index_pip=0:10"], "index_pip"),  # unknown DOF
        (["--limit", "index_pip_flexion:0:10"], "NAME=LO:HI"),  # malformed
        (["--limits", "loose"], "clamp"),
    ]:
        for cmd in (["solve", rec, "--out", out], ["export", rec, "--format", "csv", "--out", out],
                    ["stream", "sim://?realtime=0", "--frames", "5", "--no-table"]):
            p = run(*cmd, *args, expect=2)
            check(named in p.stderr, f"{' '.join(cmd + args)}: names {named}: {p.stderr}")
            check(not os.path.exists(out), f"{' '.join(cmd + args)}: nothing written")


def test_limits_anatomical_names():
    """A name of the anatomical convention sets the limit in its own angles; the anatomical
    shoulder is refused with a pointer to the forward convention."""
    p = run("stream", "sim://?realtime=0", "--frames", "5", "--no-table",
            "--limit", "forearm_pronation=-80:90")
    p = run("stream", "sim://?realtime=0", "--frames", "5", "--no-table",
            "--limit", "shoulder_flexion=-60:180", expect=2)
    check("forward convention" in p.stderr, p.stderr)
    p = run("stream", "sim://?realtime=0", "--frames", "5", "--no-table",
            "--limit", "forearm_pronation=90:-80", expect=2)
    check("forearm_pronation" in p.stderr, p.stderr)


def test_limits_clamp_and_measure():
    rec = os.path.join(TMP, "r.gkrec")
    run("-q", "sim", "--duration", "20", "--seed", "5", "--record", rec)
    free = os.path.join(TMP, "free.csv")
    clamp = os.path.join(TMP, "clamp.csv")
    measure = os.path.join(TMP, "measure.csv")
    run("solve", rec, "--out", free)
    narrow = "index_pip_flexion=-5:20"
    run("solve", rec, "--out", clamp, "--limit", narrow)
    run("solve", rec, "--out", measure, "--limits", "measure", "--limit", narrow)
    a, c, m = read_rows(free), read_rows(clamp), read_rows(measure)
    check(a.keys() == c.keys() == m.keys(), "the same frames and joints")
    check(a == m, "measure mode: the poses of the default limits (nothing clamped)")
    moved = {k[2] for k in a if a[k] != c[k]}
    check(moved and moved <= set(INDEX_BELOW_PIP),
          f"a clamped index PIP moves only the segments below it, moved: {sorted(moved)}")
    print(f"clamping index_pip_flexion to {narrow} moved {sorted(moved)} only")


globals()["test_" + TEST]()
