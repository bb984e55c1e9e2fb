#!/usr/bin/env python3
"""glovekit solve and export of recordings, end to end: a simulated recording is solved by the
engine (pose calibration from the sequence at its start) and scored against the simulator's own
ground truth, computed here independently of the C++ code.

Usage: solve_test.py GLOVEKIT_BINARY TEST_NAME
"""
import bisect
import math
import os
import sys
import tempfile

from cli_common import check, runner

GLOVEKIT = sys.argv[1]
TEST = sys.argv[2]
TMP = tempfile.mkdtemp(prefix="gk_solve_")
TIPS = ("thumb_tip", "index_tip", "middle_tip", "ring_tip", "little_tip")


run = runner(GLOVEKIT, timeout=600)


def read_pose_csv(path):
    """{(t_s, side, joint): (x, y, z)}"""
    out = {}
    with open(path) as f:
        header = f.readline().strip()
        check(header == "t_s,side,joint,px_m,py_m,pz_m,qw,qx,qy,qz", f"{path}: header {header}")
        for line in f:
            c = line.strip().split(",")
            check(len(c) == 10, f"{path}: row {line!r}")
            q = [float(v) for v in c[6:10]]
            check(abs(math.sqrt(sum(v * v for v in q)) - 1.0) < 1e-3, f"{path}: unit quaternion")
            out[(float(c[0]), c[1], c[2])] = tuple(float(v) for v in c[3:6])
    return out


def test_solve_recording():
    rec = os.path.join(TMP, "r.gkrec")
    truth = os.path.join(TMP, "truth.csv")
    pose = os.path.join(TMP, "pose.csv")
    run("-q", "sim", "--duration", "25", "--seed", "4", "--no-errors", "--record", rec,
        "--truth", truth)
    p = run("solve", rec, "--out", pose)
    check("pose calibration: facing" in p.stdout, p.stdout)
    check(not os.path.exists(pose + ".partial"), "no partial file left")
    # Solving is deterministic: the gloves' records take turns in file order, whatever the
    # thread scheduling, so the same recording gives the same bytes.
    again = os.path.join(TMP, "pose_again.csv")
    run("solve", rec, "--out", again)
    with open(pose, "rb") as a, open(again, "rb") as b:
        check(a.read() == b.read(), "solving the same recording twice gives identical output")
    solved = read_pose_csv(pose)
    want = read_pose_csv(truth)
    # The solved t_s is the glove's clock, the truth's the simulator's true time: the simulated
    # clock drifts (tens of ppm), so each solved frame is paired with the nearest true one.
    times = {}
    for (t, side, joint) in want:
        times.setdefault(side, set()).add(t)
    times = {side: sorted(ts) for side, ts in times.items()}
    sq, n = 0.0, 0
    for (t, side, joint), p_solved in solved.items():
        if joint not in TIPS:
            continue
        ts = times[side]
        if t > ts[-1] + 0.003:
            continue  # the recording ran on a little after the truth's last frame
        i = bisect.bisect_left(ts, t)
        near = min((ts[j] for j in (i - 1, i) if 0 <= j < len(ts)), key=lambda v: abs(v - t))
        check(abs(near - t) < 0.003, f"solved pose at t={t} {side} has a truth frame within 3 ms")
        p_true = want[(near, side, joint)]
        sq += sum((a - b) ** 2 for a, b in zip(p_solved, p_true)) / 3.0
        n += 1
    check(n > 5 * 2 * 1200, f"enough solved fingertips: {n}")
    rmse_mm = math.sqrt(sq / n) * 1000.0
    print(f"fingertip RMSE of glovekit solve vs the simulator truth: {rmse_mm:.2f} mm ({n} tips)")
    check(rmse_mm < 8.0, f"fingertip RMSE {rmse_mm:.2f} mm")
    # The same recording straight to BVH: solved by the engine inside export.
    bvh = os.path.join(TMP, "r.bvh")
    run("export", rec, "--format", "bvh", "--out", bvh)
    text = open(bvh).read()
    check(text.startswith("HIERARCHY") and "MOTION" in text, "a BVH came out")


def test_solve_bad_input():
    out = os.path.join(TMP, "never.csv")
    p = run("solve", os.path.join(TMP, "missing.gkrec"), "--out", out, expect=1)
    check("no such file" in p.stderr, p.stderr)
    txt = os.path.join(TMP, "x.txt")
    open(txt, "w").write("hello\n")
    p = run("solve", txt, "--out", out, expect=2)
    check("INPUT must be a .gkrec recording" in p.stderr, p.stderr)
    # A recording without the calibration sequence: refused with the reason, nothing written.
    rec = os.path.join(TMP, "fist.gkrec")
    run("-q", "sim", "--duration", "6", "--motion", "fist", "--no-errors", "--record", rec)
    p = run("solve", rec, "--out", out, expect=1)
    check("no usable pose calibration sequence" in p.stderr, p.stderr)
    check("left side: " in p.stderr and "right side: " in p.stderr, p.stderr)  # why, per side
    check(not os.path.exists(out) and not os.path.exists(out + ".partial"), "nothing written")
    # A corrupt recording names the problem.
    bad = os.path.join(TMP, "bad.gkrec")
    data = open(rec, "rb").read()
    open(bad, "wb").write(data[: len(data) // 2] + b"\x55" * 100)
    p = run("solve", bad, "--out", out, expect=1)
    check("bad.gkrec" in p.stderr, p.stderr)
    check(not os.path.exists(out), "nothing written for a corrupt recording")


globals()["test_" + TEST]()
