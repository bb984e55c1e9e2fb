#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""End-to-end tests of `glovekit export`: BVH and pose CSV output, bad input.

Usage: export_test.py GLOVEKIT_BINARY TEST_NAME [CHECK_BVH_BLENDER_SCRIPT]

The BVH is read back by the small parser below, written from the BVH grammar and independent of
the C++ writer: joint positions come from forward kinematics over the OFFSETs and the channel
rotations (3x3 matrices, composed in the order the CHANNELS line lists them) and are compared
with the pose CSV the BVH was made from.
"""
import glob
import math
import os
import shutil
import subprocess
import sys
import tempfile

from angles_common import DOF_COUNT, AnglesCsv
from cli_common import check, gapped_pose_csv, runner

GLOVEKIT = sys.argv[1]
TEST = sys.argv[2]
BLENDER_CHECK = sys.argv[3] if len(sys.argv) > 3 else ""
TMP = tempfile.mkdtemp(prefix="gk_export_")
HEADER = "t_s,side,joint,px_m,py_m,pz_m,qw,qx,qy,qz"
SKIP = 77  # ctest SKIP_RETURN_CODE


run = runner(GLOVEKIT)


def read_pose_csv(path):
    """{(t_s string, side): {joint: (x, y, z)}} and the frame keys in file order."""
    frames, order = {}, []
    with open(path) as f:
        check(f.readline().strip() == HEADER, "pose CSV header")
        for line in f:
            t, side, joint, *v = line.strip().split(",")
            key = (t, side)
            if key not in frames:
                frames[key] = {}
                order.append(key)
            frames[key][joint] = tuple(float(x) for x in v[:3])
    return frames, order


# --- independent BVH reader ----------------------------------------------------------------------

class Joint:
    def __init__(self, name, parent):
        self.name, self.parent = name, parent
        self.offset = (0.0, 0.0, 0.0)
        self.channels = []
        self.end_site = None


def parse_bvh(path):
    tokens = open(path).read().split()
    pos = 0

    def take(expected=None):
        nonlocal pos
        tok = tokens[pos]
        pos += 1
        if expected is not None and tok != expected:
            sys.exit(f"FAILED: BVH token {pos}: '{tok}', expected '{expected}'")
        return tok

    joints = []

    def parse_joint(parent):
        j = Joint(take(), parent)
        joints.append(j)
        take("{")
        while True:
            tok = take()
            if tok == "OFFSET":
                j.offset = tuple(float(take()) for _ in range(3))
            elif tok == "CHANNELS":
                j.channels = [take() for _ in range(int(take()))]
            elif tok == "JOINT":
                parse_joint(j)
            elif tok == "End":
                take("Site")
                take("{")
                take("OFFSET")
                j.end_site = tuple(float(take()) for _ in range(3))
                take("}")
            elif tok == "}":
                return
            else:
                sys.exit(f"FAILED: unexpected BVH token '{tok}'")

    take("HIERARCHY")
    take("ROOT")
    parse_joint(None)
    check(tokens[pos] == "MOTION", "one ROOT, then MOTION")
    take("MOTION")
    take("Frames:")
    count = int(take())
    take("Frame")
    take("Time:")
    frame_time = float(take())
    width = sum(len(j.channels) for j in joints)
    values = [float(x) for x in tokens[pos:]]
    check(len(values) == count * width, f"{len(values)} motion values, {count} x {width} expected")
    motion = [values[i * width:(i + 1) * width] for i in range(count)]
    return joints, frame_time, motion


def axis_matrix(axis, deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    if axis == "X":
        return [[1, 0, 0], [0, c, -s], [0, s, c]]
    if axis == "Y":
        return [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def matvec(a, v):
    return tuple(sum(a[i][k] * v[k] for k in range(3)) for i in range(3))


def forward_kinematics(joints, row):
    """{name: world position} for one MOTION row: p = p_parent + R_parent (offset + translation),
    R = R_parent * R_ch1 * R_ch2 * R_ch3 in CHANNELS order."""
    out, rot, i = {}, {}, 0
    for j in joints:  # depth first: parents come before children
        t = [0.0, 0.0, 0.0]
        r = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        for ch in j.channels:
            v = row[i]
            i += 1
            if ch.endswith("position"):
                t["XYZ".index(ch[0])] += v
            else:
                r = matmul(r, axis_matrix(ch[0], v))
        local = tuple(o + d for o, d in zip(j.offset, t))
        if j.parent is None:
            out[j.name], rot[j.name] = local, r
        else:
            step = matvec(rot[j.parent.name], local)
            out[j.name] = tuple(a + b for a, b in zip(out[j.parent.name], step))
            rot[j.name] = matmul(rot[j.parent.name], r)
    return out


def bvh_vs_csv(bvh, csv, scale=1.0):
    """Largest distance (metres) between BVH forward kinematics and the CSV positions, over every
    frame and every joint of the CSV; BVH frame k is the k-th frame of each side in the CSV (the
    sides' clocks may differ by microseconds)."""
    joints, frame_time, motion = parse_bvh(bvh)
    frames, order = read_pose_csv(csv)
    per_side = {}
    for key in order:
        per_side.setdefault(key[1], []).append(key)
    check(all(len(v) == len(motion) for v in per_side.values()),
          f"{len(motion)} BVH frames, CSV frames per side: "
          f"{ {s: len(v) for s, v in per_side.items()} }")
    worst, where = 0.0, ""
    for k, row in enumerate(motion):
        fk = forward_kinematics(joints, row)
        for side, keys in per_side.items():
            t = keys[k][0]
            for joint, p in frames[(t, side)].items():
                q = fk[f"{side}_{joint}"]
                e = math.dist([c / scale for c in q], p)
                if e > worst:
                    worst, where = e, f"{side}_{joint} at t_s={t}"
    return worst, where, joints, frame_time, motion


def sim_truth(name, *args):
    path = os.path.join(TMP, name)
    run("-q", "sim", "--truth", path, *args)
    return path


# --- tests -----------------------------------------------------------------------------------------

def test_bvh_round_trip():
    for motion in ("default", "fist", "wrist_circles"):
        truth = sim_truth(f"{motion}.csv", "--duration", "2", "--motion", motion, "--seed", "4")
        bvh = os.path.join(TMP, f"{motion}.bvh")
        p = run("export", truth, "--format", "bvh", "--out", bvh)
        check("BVH, 200 frames at 100 Hz" in p.stdout, p.stdout)
        worst, where, joints, frame_time, motion_rows = bvh_vs_csv(bvh, truth)
        print(f"{motion}: BVH forward kinematics vs pose CSV: max {worst * 1e3:.4f} mm ({where})")
        check(worst < 1e-4, f"{motion}: BVH positions within 0.1 mm: {worst * 1e3:.4f} mm")
        check(len(joints) == 1 + 2 * 28, f"{len(joints)} BVH joints")
        check(joints[0].name == "body" and len(joints[0].channels) == 6, "6-channel body root")
        check(all(j.channels == ["Zrotation", "Yrotation", "Xrotation"] for j in joints[1:]),
              "3 rotation channels per joint")
        check(abs(frame_time - 0.01) < 1e-9, f"frame time {frame_time}")
        check(len(motion_rows) == 200, "200 frames")
        # Unwrapped Euler angles: no jumps between 100 Hz frames.
        jump = max(abs(a - b) for r0, r1 in zip(motion_rows, motion_rows[1:])
                   for a, b in zip(r0, r1))
        check(jump < 45, f"{motion}: largest channel step {jump:.1f} deg between frames")
    # Centimetres: the same skeleton, 100 times larger.
    truth = os.path.join(TMP, "default.csv")
    bvh_cm = os.path.join(TMP, "default_cm.bvh")
    run("export", truth, "--format", "bvh", "--out", bvh_cm, "--units", "cm", "--side", "right")
    worst, where, joints, _, _ = bvh_vs_csv(bvh_cm, filter_side(truth, "right"), scale=100.0)
    check(worst < 1e-4, f"cm BVH within 0.1 mm: {worst * 1e3:.4f} mm ({where})")
    check(len(joints) == 29 and joints[1].name == "right_shoulder", "right arm only")


def filter_side(csv, side):
    out = os.path.join(TMP, f"{os.path.basename(csv)}.{side}.csv")
    with open(csv) as f, open(out, "w") as o:
        o.write(f.readline())
        for line in f:
            if line.split(",")[1] == side:
                o.write(line)
    return out


def test_csv_export():
    truth = sim_truth("t.csv", "--duration", "1", "--seed", "2")
    out = os.path.join(TMP, "right.csv")
    p = run("export", truth, "--format", "csv", "--side", "right", "--out", out)
    check("100 frames per side at 100 Hz" in p.stdout, p.stdout)
    check(open(out).read() == open(filter_side(truth, "right")).read(),
          "--side right re-writes the right rows unchanged")
    both = os.path.join(TMP, "both.csv")
    run("export", truth, "--format", "csv", "--out", both)
    check(open(both).read() == open(truth).read(), "both sides: the input unchanged")
    # 50 Hz from 100 Hz: every other frame, unchanged up to the 6/7 printed decimals.
    half = os.path.join(TMP, "half.csv")
    p = run("export", truth, "--format", "csv", "--rate", "50", "--out", half)
    check("50 frames per side at 50 Hz (resampled)" in p.stdout, p.stdout)
    src = [l.split(",") for l in open(truth).read().splitlines()[1:]]
    res = [l.split(",") for l in open(half).read().splitlines()[1:]]
    check(len(res) == 50 * 2 * 28, f"{len(res)} rows at 50 Hz")
    keep = [r for r in src if round(float(r[0]) * 100) % 2 == 0]
    for a, b in zip(keep, res):
        check(a[1:3] == b[1:3], "same side and joint order")
        # The simulated gloves' clocks drift off the grid by up to tens of microseconds per
        # second: times within 50 us, values within 2e-5 (m, quaternion units).
        check(all(abs(float(x) - float(y)) < 2e-5 for x, y in zip(a[3:], b[3:])) and
              abs(float(a[0]) - float(b[0])) < 5e-5, f"resampled row {b} vs {a}")


def test_bvh_irregular_and_missing():
    truth = sim_truth("g.csv", "--duration", "1", "--seed", "5", "--motion", "finger_waves")
    # The frames at 0.30..0.34 s dropped (a gap), and one row (left index_tip at 0.50 s).
    gap = gapped_pose_csv(truth, os.path.join(TMP, "gap.csv"))
    bvh = os.path.join(TMP, "gap.bvh")
    p = run("export", gap, "--format", "bvh", "--out", bvh)
    check("irregular" in p.stderr and "resampled to 100 Hz" in p.stderr, p.stderr)
    check("index_tip (1 frames)" in p.stderr, "missing joint reported: " + p.stderr)
    check("BVH, 100 frames at 100 Hz (resampled)" in p.stdout, p.stdout)
    # The same grid as pose CSV: the BVH reproduces it, and it reproduces the input frames.
    grid = os.path.join(TMP, "grid.csv")
    run("export", gap, "--format", "csv", "--rate", "100", "--out", grid)
    worst, where, _, _, _ = bvh_vs_csv(bvh, grid)
    print(f"irregular input: BVH vs resampled CSV max {worst * 1e3:.4f} mm ({where})")
    check(worst < 1e-4, f"resampled BVH within 0.1 mm of the resampled CSV: {worst * 1e3:.4f} mm")
    src, _ = read_pose_csv(gap)
    res, order = read_pose_csv(grid)
    src_at = {(round(float(t) * 100), side): v for (t, side), v in src.items()}
    on_input = 0
    for t, side in order:
        k = round(float(t) * 100)
        if 30 <= k <= 34:
            continue  # inside the gap: interpolated
        on_input += 1
        for joint, p in res[(t, side)].items():
            e = math.dist(p, src_at[(k, side)][joint])
            check(e < 1e-5, f"resampled {side} {joint} at {t}: {e * 1e3:.4f} mm from the input")
        check(len(res[(t, side)]) == len(src_at[(k, side)]), "missing joints stay missing")
    check(on_input == 2 * 95, f"{on_input} resampled frames on input frames")


def expect_refused(args, code, needle, out):
    p = run("export", *args, expect=code)
    check(needle in p.stderr, f"message '{needle}' in: {p.stderr}")
    check(not os.path.exists(out) and not glob.glob(glob.escape(out) + ".tmp*"),
          f"no output file after: {p.stderr}")
    return p


def test_export_bad_input():
    truth = sim_truth("ok.csv", "--duration", "0.1")
    good = open(truth).read().splitlines()
    out = os.path.join(TMP, "never.bvh")

    def variant(name, lines):
        path = os.path.join(TMP, name)
        open(path, "w").write("\n".join(lines) + ("\n" if lines else ""))
        return path

    # A missing input exits 1 in every command (docs/cli.md "Exit codes").
    expect_refused([os.path.join(TMP, "absent.csv"), "--format", "bvh", "--out", out], 1,
                   "absent.csv: no such file", out)
    corrupt = good[:]
    f = corrupt[5].split(",")
    f[4] = "1.2x"
    corrupt[5] = ",".join(f)
    expect_refused([variant("corrupt.csv", corrupt), "--format", "bvh", "--out", out], 2,
                   "corrupt.csv:6: column 5 (py_m): not a decimal number", out)
    short = good[:]
    short[3] = ",".join(short[3].split(",")[:9])
    expect_refused([variant("short.csv", short), "--format", "csv", "--out", out], 2,
                   "short.csv:4: 9 fields, a pose CSV row has 10", out)
    unknown = good[:]
    unknown[8] = unknown[8].replace(",index_proximal,", ",index_knuckle,")
    check(unknown[8] != good[8], "test edit applies")
    expect_refused([variant("joint.csv", unknown), "--format", "bvh", "--out", out], 2,
                   "joint.csv:9: column 3 (joint): not a joint name", out)
    nonunit = good[:]
    f = nonunit[2].split(",")
    f[6:10] = ["0.5", "0.5", "0.5", "0.1"]
    nonunit[2] = ",".join(f)
    expect_refused([variant("norm.csv", nonunit), "--format", "bvh", "--out", out], 2,
                   "norm.csv:3: columns 7-10 (qw..qz): not a unit quaternion (norm 0.87178", out)
    nan = good[:]
    f = nan[2].split(",")
    f[6] = "nan"
    nan[2] = ",".join(f)
    expect_refused([variant("nan.csv", nan), "--format", "bvh", "--out", out], 2,
                   "nan.csv:3: column 7 (qw): NaN or infinity, expected a finite number", out)
    expect_refused([variant("empty.csv", []), "--format", "bvh", "--out", out], 2,
                   "empty.csv: empty input, no header line", out)
    expect_refused([variant("header.csv", [HEADER]), "--format", "bvh", "--out", out], 2,
                   "header.csv: no pose rows after the header", out)
    bad_header = [HEADER.replace("pz_m", "pz")] + good[1:]
    expect_refused([variant("hdr.csv", bad_header), "--format", "bvh", "--out", out], 2,
                   "hdr.csv:1: not a pose CSV header: column 6 must be 'pz_m'", out)
    twice = good[:2] + good[1:]
    expect_refused([variant("twice.csv", twice), "--format", "bvh", "--out", out], 2,
                   "twice.csv:3: column 3 (joint): palm appears twice", out)
    back = [good[0]] + good[57:85] + good[1:29]  # the second left frame before the first
    expect_refused([variant("back.csv", back), "--format", "bvh", "--out", out], 2,
                   "goes back in time on the left side", out)
    expect_refused([truth, "--format", "fbx", "--out", out], 2, "fbx", out)
    expect_refused([truth, "--format", "csv", "--units", "cm", "--out", out], 2,
                   "--units applies to --format bvh only", out)
    imu = os.path.join(TMP, "imu.csv")
    run("-q", "sim", "--duration", "0.1", "--imu-csv", imu)
    # A raw IMU CSV is solved by the engine as solve does: too short for the calibration here.
    expect_refused([imu, "--format", "bvh", "--out", out], 1,
                   "export: " + imu + ": no usable pose calibration sequence at the start of the "
                   "input", out)
    other = variant("other.csv", ["time,x,y"])
    expect_refused([other, "--format", "bvh", "--out", out], 2,
                   "export: INPUT must be a pose CSV (from glovekit sim --truth or glovekit "
                   "solve), a raw IMU CSV (from glovekit sim --imu-csv) or a .gkrec recording; " +
                   other + ": its first line is neither CSV header", out)
    rec = os.path.join(TMP, "r.gkrec")
    run("-q", "sim", "--duration", "0.1", "--record", rec)
    # Too short to hold the calibration sequence: solved by the engine, refused with the reason.
    expect_refused([rec, "--format", "csv", "--out", out], 1,
                   "no usable pose calibration sequence at the start of the recording", out)
    right = sim_truth("right.csv", "--duration", "0.1", "--side", "right")
    expect_refused([right, "--format", "bvh", "--side", "left", "--out", out], 2,
                   "--side left: " + right + " has no left poses", out)
    # A joint with no row in any frame cannot get a BVH offset (CSV export keeps the rest).
    no_tip = [l for l in good if ",left,thumb_tip," not in l]
    path = variant("notip.csv", no_tip)
    expect_refused([path, "--format", "bvh", "--out", out], 2,
                   "the left side has no frame with both thumb_tip and its parent thumb_distal",
                   out)
    csv_out = os.path.join(TMP, "notip_out.csv")
    run("export", path, "--format", "csv", "--out", csv_out)
    check(open(csv_out).read() == open(path).read(), "CSV export keeps frames that lack a joint")
    # An output that cannot be created: exit 1, nothing left behind.
    missing_dir = os.path.join(TMP, "no_such_dir", "x.bvh")
    expect_refused([truth, "--format", "bvh", "--out", missing_dir], 1, "cannot create",
                   missing_dir)
    # An existing output file is only replaced by a complete export.
    keep = os.path.join(TMP, "keep.bvh")
    open(keep, "w").write("old")
    run("export", variant("corrupt2.csv", corrupt), "--format", "bvh", "--out", keep, expect=2)
    check(open(keep).read() == "old", "failed export leaves the old file")


def test_blender_import():
    if shutil.which("blender") is None:
        print("blender not installed; skipped")
        sys.exit(SKIP)
    truth = sim_truth("blender.csv", "--duration", "2", "--seed", "7", "--motion", "fist")
    bvh = os.path.join(TMP, "blender.bvh")
    run("export", truth, "--format", "bvh", "--out", bvh)
    p = subprocess.run([BLENDER_CHECK, bvh, truth], capture_output=True, text=True, timeout=600)
    print(p.stdout)
    check(p.returncode == 0, f"check-bvh-blender.sh exit {p.returncode}\n{p.stderr}")
    # The check is not vacuous: the same BVH against another motion's poses is a mismatch.
    other = sim_truth("other.csv", "--duration", "2", "--seed", "7", "--motion", "pinch")
    p = subprocess.run([BLENDER_CHECK, bvh, other], capture_output=True, text=True, timeout=600)
    check(p.returncode == 1 and "MISMATCH: bone heads differ" in p.stdout,
          f"mismatch detected: exit {p.returncode}\n{p.stdout}")


def pose_frame_times(pose_csv):
    """{side: sorted frame times} of a pose CSV."""
    times = {}
    with open(pose_csv) as f:
        f.readline()
        for line in f:
            t, side = line.split(",", 2)[:2]
            times.setdefault(side, set()).add(float(t))
    return {s: sorted(v) for s, v in times.items()}


def paired(a, b, tol=2e-4):
    """The times of a that b has as well (within tol)."""
    out, j = [], 0
    for t in a:
        while j < len(b) and b[j] < t - tol:
            j += 1
        if j < len(b) and abs(b[j] - t) <= tol:
            out.append(t)
    return out


def test_angles_export():
    """--format angles on a sim --record recording (default sensor errors): the documented header,
    one row per frame both gloves solved, one finite number per side and DOF, in degrees; the same
    numbers as solve --angles-out; one side alone; the anatomical convention's names."""
    rec = os.path.join(TMP, "angles.gkrec")
    run("-q", "sim", "--duration", "12", "--seed", "5", "--record", rec)
    pose = os.path.join(TMP, "angles_pose.csv")
    run("-q", "solve", rec, "--out", pose)
    times = pose_frame_times(pose)
    both = paired(times["left"], times["right"])
    out = os.path.join(TMP, "angles.csv")
    p = run("export", rec, "--format", "angles", "--out", out)
    a = AnglesCsv(out)
    print(p.stdout.strip())
    check(a.sides == ["left", "right"], f"both sides: {a.sides}")
    check(len(a.rows) == len(both) and len(both) > 300,
          f"one row per frame both sides solved: {len(a.rows)} rows, {len(both)} frames")
    check(all(abs(x - y) < 2e-6 for x, y in zip(a.t, both)), "the rows' t_s are the frames'")
    check(f"{len(a.rows)} rows" in p.stdout, p.stdout)
    for name in ("shoulder_elevation", "elbow_flexion", "index_pip_flexion",
                 "little_mcp_abduction"):
        check(name in a.dof_names, f"forward DOF {name} in {a.dof_names}")
    check(len(a.dof_names) == DOF_COUNT, "27 DOFs per side")
    # Degrees, not radians: the arm hangs in the N-pose part of the motion (elevation -83 deg in
    # the forward convention, issue 20) and the fingers curl tens of degrees.
    elev = a.column("right", "shoulder_elevation")
    check(min(elev) < -60, f"shoulder elevation reaches the hanging arm: {min(elev):.1f} deg")
    pip = a.column("right", "index_pip_flexion")
    check(max(pip) > 10 and max(pip) < 180, f"index PIP flexion in degrees: {max(pip):.1f}")
    check(sum(bin(m).count("1") for row in a.valid for m in row) > 0.9 * len(a.rows) * 2 * 27,
          "most angles valid on every frame")
    # Step: the glove's 100 Hz.
    steps = [b - x for x, b in zip(a.t, a.t[1:])]
    check(all(abs(d - 0.01) < 1e-4 for d in steps), "one row per 10 ms frame")
    # The same file from solve --angles-out.
    again = os.path.join(TMP, "angles_solve.csv")
    run("-q", "solve", rec, "--out", os.path.join(TMP, "p2.csv"), "--angles-out", again)
    check(open(again).read() == open(out).read(), "export and solve write the same angles")
    # One side: every frame of it.
    right = os.path.join(TMP, "angles_right.csv")
    run("export", rec, "--format", "angles", "--out", right, "--side", "right")
    r = AnglesCsv(right)
    check(r.sides == ["right"] and len(r.rows) == len(times["right"]),
          f"--side right: {len(r.rows)} rows for {len(times['right'])} frames")
    by_t = dict(zip(r.t, r.values))
    k = a.sides.index("right") * DOF_COUNT
    same = [by_t[t] == v[k:k + DOF_COUNT] for t, v in zip(a.t, a.values) if t in by_t]
    check(len(same) == len(a.rows) and all(same), "the right angles alone are the same numbers")
    # --rate: resampled to 50 Hz over the same span.
    half = os.path.join(TMP, "angles_50.csv")
    run("export", rec, "--format", "angles", "--out", half, "--rate", "50")
    h = AnglesCsv(half)
    check(abs(len(h.rows) - len(a.rows) / 2) <= 1, f"--rate 50: {len(h.rows)} rows")
    # From the pose CSV that solve wrote: each segment's orientation relative to its parent
    # projected onto the joint's axes (gk_joint_angles_from_joints) gives the solver's own angles
    # back, to the pose CSV's 7 decimals and the angles CSV's 4.
    from_pose = os.path.join(TMP, "angles_from_pose.csv")
    run("export", pose, "--format", "angles", "--out", from_pose)
    b = AnglesCsv(from_pose)
    check(b.header == a.header and b.t == a.t, "the same columns and rows from the pose CSV")
    worst = max(abs(x - y) for ra, rb in zip(a.values, b.values) for x, y in zip(ra, rb))
    print(f"pose CSV -> angles vs the solver's angles: largest difference {worst:.5f} deg")
    check(worst <= 5e-4, f"the solver's angles from its poses: {worst} deg")
    check(b.valid == [[2 ** DOF_COUNT - 1] * 2] * len(b.rows), "every joint has rows: all valid")
    # A pose CSV that lacks joints in some frames. Without index_distal the distal phalanx's
    # orientation comes from index_tip (the same segment): nothing changes. Without both, the
    # angle resting on it is not valid there and holds its last value; every other angle is
    # unchanged.
    lines = open(pose).read().splitlines()
    times = sorted({line.split(",")[0] for line in lines[1:]}, key=float)
    gone = set(times[100:110])

    def without(joints, name):
        path = os.path.join(TMP, name)
        open(path, "w").write("\n".join([lines[0]] + [line for line in lines[1:] if not (
            line.split(",")[0] in gone and line.split(",")[1] == "right" and
            line.split(",")[2] in joints)]) + "\n")
        out = os.path.join(TMP, name + ".angles.csv")
        p = run("export", path, "--format", "angles", "--out", out)
        return p, AnglesCsv(out)

    p, h = without(["index_distal"], "no_dip_joint.csv")
    check("frames lack joints: index_distal (10 frames)" in p.stderr, p.stderr)
    check(h.values == b.values and h.valid == b.valid, "index_tip carries the distal phalanx")
    p, h = without(["index_distal", "index_tip"], "no_distal_phalanx.csv")
    dip = b.dof_names.index("index_dip_flexion")
    k = DOF_COUNT + dip  # the right side's index DIP column
    rows = [i for i, t in enumerate(h.t) if f"{t:.6f}" in gone]
    check(len(rows) == 10, f"the 10 frames: {rows}")
    for i in rows:
        check(not h.is_valid(i, "right", dip) and h.is_valid(i, "left", dip),
              f"row {i}: the right index DIP is not valid, the left one is")
        check(h.values[i][k] == b.values[rows[0] - 1][k], f"row {i}: held from the frame before")
        check(all(x == y for j, (x, y) in enumerate(zip(h.values[i], b.values[i])) if j != k),
              f"row {i}: the other angles unchanged")
    from_pose_anat = os.path.join(TMP, "angles_from_pose_anat.csv")
    run("export", pose, "--format", "angles", "--out", from_pose_anat, "--convention",
        "anatomical")
    check_anatomical(rec, a, AnglesCsv(from_pose_anat))


def test_angles_bad_input():
    """Refused with a message, nothing written: an unknown convention, --convention or --units
    with another format, a recording without poses."""
    rec = os.path.join(TMP, "bad_angles.gkrec")
    run("-q", "sim", "--duration", "10", "--seed", "1", "--record", rec)
    out = os.path.join(TMP, "never_angles.csv")
    expect_refused([rec, "--format", "angles", "--out", out, "--convention", "isb"], 2,
                   "--convention: must be forward or anatomical", out)
    expect_refused([rec, "--format", "csv", "--out", out, "--convention", "anatomical"], 2,
                   "--convention applies to --format angles only", out)
    expect_refused([rec, "--format", "angles", "--out", out, "--units", "cm"], 2,
                   "--units applies to --format bvh only", out)
    expect_refused([rec, "--format", "angles", "--out", out, "--rate", "nan"], 2,
                   "--rate must be a number of Hz", out)
    fist = os.path.join(TMP, "fist_angles.gkrec")
    run("-q", "sim", "--duration", "4", "--motion", "fist", "--record", fist)
    expect_refused([fist, "--format", "angles", "--out", out], 1,
                   "no usable pose calibration sequence", out)


def check_anatomical(rec, forward, from_pose):
    """The anatomical convention: its own names, zero in the anatomical neutral (the arm hanging
    in the N-pose reads near 0 where forward reads -83 deg); the same numbers from the pose CSV."""
    out = os.path.join(TMP, "angles_anat.csv")
    run("export", rec, "--format", "angles", "--out", out, "--convention", "anatomical")
    a = AnglesCsv(out)
    worst = max(abs(x - y) for ra, rb in zip(a.values, from_pose.values) for x, y in zip(ra, rb))
    print(f"anatomical, pose CSV -> angles vs the solver's: largest difference {worst:.5f} deg")
    check(worst <= 5e-4, f"anatomical angles from the pose CSV: {worst} deg")
    check(len(a.rows) == len(forward.rows), "the same rows in both conventions")
    for name in ("shoulder_flexion", "shoulder_abduction", "shoulder_internal_rotation",
                 "elbow_flexion", "forearm_pronation", "wrist_flexion"):
        check(name in a.dof_names, f"anatomical DOF {name} in {a.dof_names}")
    check(a.dof_names[7:] == forward.dof_names[7:], "finger names shared by both conventions")
    # Forearm pronation = -elbow supination, slot by slot (docs/joint-angles.md).
    sup = forward.column("right", "elbow_supination")
    pro = a.column("right", "forearm_pronation")
    check(max(abs(x + y) for x, y in zip(sup, pro)) < 2e-4, "pronation = -supination")
    # The frame where the forward shoulder elevation is lowest (arm hanging): anatomical flexion
    # and abduction near zero there.
    elev = forward.column("right", "shoulder_elevation")
    i = elev.index(min(elev))
    flex = a.column("right", "shoulder_flexion")[i]
    abd = a.column("right", "shoulder_abduction")[i]
    print(f"arm hanging (t={a.t[i]:.2f} s): forward elevation {elev[i]:.1f} deg, anatomical "
          f"flexion {flex:.1f}, abduction {abd:.1f}")
    check(abs(flex) < 15 and abs(abd) < 15, "anatomical zero near the hanging arm")


TESTS = {
    "bvh_round_trip": test_bvh_round_trip,
    "csv_export": test_csv_export,
    "bvh_irregular_and_missing": test_bvh_irregular_and_missing,
    "export_bad_input": test_export_bad_input,
    "angles_export": test_angles_export,
    "angles_bad_input": test_angles_bad_input,
    "blender_import": test_blender_import,
}
TESTS[TEST]()
shutil.rmtree(TMP, ignore_errors=True)
print("ok")
