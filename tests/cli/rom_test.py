#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""glovekit rom end to end (docs/cli.md "rom"): the range of motion of every joint angle of a
simulated recording (default sensor errors), checked against the angles CSV that glovekit export
writes of the same recording, computed here from the file: per side and DOF the min and max over
the frames where the angle is valid, the first time of each; and the "no poses" error.

Usage: rom_test.py GLOVEKIT_BINARY TEST_NAME
"""
import json
import os
import shutil
import sys
import tempfile

from angles_common import DOF_COUNT, AnglesCsv
from cli_common import check, runner

GLOVEKIT = sys.argv[1]
TEST = sys.argv[2]
TMP = tempfile.mkdtemp(prefix="gk_rom_")
run = runner(GLOVEKIT)


def expected_rom(a):
    """{(side, dof name): (valid frames, min, t_min, max, t_max)} from an AnglesCsv."""
    out = {}
    for side in a.sides:
        for d, name in enumerate(a.dof_names):
            col = a.column(side, name)
            idx = [i for i in range(len(col)) if a.is_valid(i, side, d)]
            if not idx:
                out[(side, name)] = (0, None, None, None, None)
                continue
            i_min = min(idx, key=lambda i: (col[i], i))
            i_max = min(idx, key=lambda i: (-col[i], i))
            out[(side, name)] = (len(idx), col[i_min], a.t[i_min], col[i_max], a.t[i_max])
    return out


def parse_table(text):
    """{(side, dof name): (min, t_min, max, t_max, range)} from the readable table."""
    out, side = {}, None
    for line in text.splitlines():
        if line.endswith(" frames, t_s " + line.split(" frames, t_s ")[-1]) and " side: " in line:
            side = line.split(" side: ")[0]
            continue
        f = line.split()
        if side and len(f) >= 6 and f[0] != "angle":
            out[(side, f[0])] = tuple(float(x) for x in f[1:6])
    return out


def test_table_matches_angles():
    rec = os.path.join(TMP, "rom.gkrec")
    run("-q", "sim", "--duration", "14", "--seed", "6", "--record", rec)
    angles = os.path.join(TMP, "rom.csv")
    run("-q", "export", rec, "--format", "angles", "--out", angles)
    a = AnglesCsv(angles)
    want = expected_rom(a)
    # --csv on the angles CSV: the same numbers as the file (4 decimals), the times of extremes
    # are row times of the file.
    p = run("rom", angles, "--csv")
    lines = p.stdout.strip().splitlines()
    check(lines[0] == "side,dof,valid_frames,min_deg,t_min_s,max_deg,t_max_s,range_deg,"
          "typical_lo_deg,typical_hi_deg,beyond_typical", lines[0])
    check(len(lines) == 1 + 2 * DOF_COUNT, f"{len(lines) - 1} rows: one per side and DOF")
    rows = {}
    for line in lines[1:]:
        side, name, n, *v = line.split(",")
        rows[(side, name)] = (int(n), *[float(x) if x else None for x in v])
        # The flag: beyond the typical range by more than 1 deg (docs/cli.md "rom").
        r = rows[(side, name)]
        if r[0]:
            beyond = r[1] < r[6] - 1.0 or r[3] > r[7] + 1.0
            check(int(r[8]) == int(beyond), f"{side} {name}: beyond_typical {r[8]} for {r}")
    for key, (n, lo, t_lo, hi, t_hi) in want.items():
        got = rows[key]
        check(got[0] == n, f"{key}: {got[0]} valid frames, the file has {n}")
        if n == 0:
            continue
        check(abs(got[1] - lo) < 1e-9 and abs(got[3] - hi) < 1e-9,
              f"{key}: min/max {got[1]}/{got[3]}, the file {lo}/{hi}")
        check(abs(got[2] - t_lo) < 1e-6 and abs(got[4] - t_hi) < 1e-6,
              f"{key}: times of extremes {got[2]}/{got[4]}, the file {t_lo}/{t_hi}")
        check(abs(got[5] - (hi - lo)) < 2e-4, f"{key}: range")
    moving = [k for k, v in want.items() if v[0] and v[3] - v[1] > 10]
    check(len(moving) > 10, f"the motion moves many joints more than 10 deg: {moving}")
    # The readable table of the recording itself (solved again): every frame of each side (the
    # two-side angles CSV holds only the frames both sides have), so compared with each side's
    # own export; the same ranges to 0.1 deg, the times to 0.01 s.
    want, files = {}, {}
    for side in ("left", "right"):
        one = os.path.join(TMP, f"rom_{side}.csv")
        run("-q", "export", rec, "--format", "angles", "--out", one, "--side", side)
        files[side] = AnglesCsv(one)
        want.update(expected_rom(files[side]))
    p = run("rom", rec)
    print(p.stdout[:1400])
    check("forward convention, degrees" in p.stdout, p.stdout[:200])
    check("min" in p.stdout and "at t_s" in p.stdout and "range" in p.stdout, "column heads")
    table = parse_table(p.stdout)
    check(len(table) == 2 * DOF_COUNT, f"{len(table)} table rows")
    for key, (n, lo, t_lo, hi, t_hi) in want.items():
        if n == 0:
            continue
        got = table[key]
        check(abs(got[0] - lo) <= 0.051 and abs(got[2] - hi) <= 0.051,
              f"table {key}: {got}, the file {lo:.4f} {hi:.4f}")
        # The time of an extreme: a frame whose angle in the file is that extreme (the file's 4
        # decimals can tie two frames that the table tells apart).
        f = files[key[0]]
        col = f.column(*key)
        for t, v in ((got[1], lo), (got[3], hi)):
            i = min(range(len(f.t)), key=lambda i: abs(f.t[i] - t))
            check(abs(f.t[i] - t) <= 0.0006 and abs(col[i] - v) <= 1e-4,
                  f"table {key}: extreme at t={t}: the file has {col[i]} at {f.t[i]}, not {v}")
    # The anatomical convention: the forward-pose hold has the humerus internally rotated 90 deg,
    # past the typical 70 (docs/joint-angles.md): flagged with the amount.
    p = run("rom", rec, "--convention", "anatomical")
    flagged = [line for line in p.stdout.splitlines() if "beyond typical: " in line]
    check(any(line.split()[0] == "shoulder_internal_rotation" for line in flagged),
          f"internal rotation beyond its typical range: {flagged}")
    for line in flagged:
        f = line.split()
        lo, hi = float(f[6]), float(f[8])
        amount = float(line.split("beyond typical: ")[1].split()[0])
        which = "above" if " deg above" in line else "below"
        want_amount = float(f[3]) - hi if which == "above" else lo - float(f[1])
        check(amount > 1.0 and abs(amount - want_amount) < 0.6,
              f"the amount beyond the typical range: {line}")
    # A pose CSV (solve's): the angles from its orientations, the same ranges as the recording's.
    pose = os.path.join(TMP, "rom_pose.csv")
    run("-q", "solve", rec, "--out", pose)
    from_pose = run("rom", pose, "--csv").stdout.strip().splitlines()
    from_rec = run("rom", rec, "--csv").stdout.strip().splitlines()
    check(from_pose[0] == from_rec[0] and len(from_pose) == len(from_rec), "the same rows")
    for a_line, b_line in zip(from_pose[1:], from_rec[1:]):
        a_f, b_f = a_line.split(","), b_line.split(",")
        check(a_f[:3] == b_f[:3], f"{a_line} / {b_line}")
        # min, max, range (the times may pick another frame of a near tie at 0.0001 deg).
        for c in (3, 5, 7):
            check(abs(float(a_f[c]) - float(b_f[c])) < 2e-3,
                  f"pose CSV vs recording: {a_line} / {b_line}")
    # --json: the same as --csv.
    j = json.loads(run("rom", angles, "--json").stdout)
    check(j["convention"] == "forward" and j["unit"] == "deg", str(j)[:200])
    for side in j["sides"]:
        for d in side["dofs"]:
            r = rows[(side["side"], d["dof"])]
            check(d["valid_frames"] == r[0], f"json {d}")
            if r[0]:
                check(abs(d["min_deg"] - r[1]) < 1e-9 and abs(d["t_max_s"] - r[4]) < 1e-6,
                      f"json {d} vs csv {r}")
    p = run("rom", angles, "--csv", "--json", expect=2)
    check("--csv and --json" in p.stderr, p.stderr)
    # An angles CSV is in its header's convention.
    p = run("rom", angles, "--convention", "anatomical", expect=2)
    check("forward convention (its header)" in p.stderr, p.stderr)


def test_no_poses():
    """A recording without poses says why and exits 1; other inputs that have no angles say what
    to give instead (exit 2)."""
    fist = os.path.join(TMP, "fist.gkrec")
    run("-q", "sim", "--duration", "4", "--motion", "fist", "--record", fist)
    p = run("rom", fist, expect=1)
    check("no poses, so no joint angles" in p.stderr and "no usable pose calibration sequence"
          in p.stderr, p.stderr)
    check("left side: " in p.stderr and "right side: " in p.stderr, f"why, per side: {p.stderr}")
    check(p.stdout == "", "no table")
    p = run("rom", os.path.join(TMP, "absent.gkrec"), expect=1)
    check("absent.gkrec: no such file" in p.stderr, p.stderr)
    other = os.path.join(TMP, "other.txt")
    open(other, "w").write("hello\n")
    p = run("rom", other, expect=2)
    check("RECORDING must be a .gkrec recording, a raw IMU CSV, a pose CSV or an angles CSV"
          in p.stderr, p.stderr)
    # A damaged angles CSV names the line and column, never its text.
    rec = os.path.join(TMP, "short.gkrec")
    run("-q", "sim", "--duration", "10", "--seed", "2", "--side", "left", "--record", rec)
    angles = os.path.join(TMP, "short.csv")
    run("-q", "export", rec, "--format", "angles", "--out", angles)
    lines = open(angles).read().splitlines()
    bad = os.path.join(TMP, "bad.csv")
    cells = lines[3].split(",")
    cells[5] = "SECRETnan"
    open(bad, "w").write("\n".join(lines[:3] + [",".join(cells)] + lines[4:]) + "\n")
    p = run("rom", bad, expect=2)
    check("bad.csv:4: column 6" in p.stderr and "SECRET" not in p.stderr, p.stderr)
    open(bad, "w").write("\n".join(lines[:1]) + "\n")
    p = run("rom", bad, expect=2)
    check("no rows after the header" in p.stderr, p.stderr)
    head = lines[0].split(",")
    cases = [
        # a renamed column: refused naming the column and what it must be
        ([",".join(head[:3] + ["left_SECRET_deg"] + head[4:])] + lines[1:], "bad.csv:1: header column 4: expected left_"),
        # a row short of a field
        (lines[:2] + [",".join(lines[2].split(",")[:-1])] + lines[3:], "bad.csv:3: expected 29 fields, found 28"),
        # time going backwards
        (lines[:2] + [lines[3], lines[2]] + lines[4:], "bad.csv:4: column 1 (t_s): time does not increase"),
        # a validity mask that is no integer
        (lines[:2] + [",".join(lines[2].split(",")[:-1] + ["1.5"])] + lines[3:], "bad.csv:3: column 29 (left_dof_valid): not a bit mask"),
    ]
    for text, needle in cases:
        open(bad, "w").write("\n".join(text) + "\n")
        p = run("rom", bad, expect=2)
        check(needle in p.stderr and "SECRET" not in p.stderr, f"{needle!r} in {p.stderr}")


{"table_matches_angles": test_table_matches_angles, "no_poses": test_no_poses}[TEST]()
shutil.rmtree(TMP, ignore_errors=True)
print("ok")
