#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""glovekit solve and export of recordings and raw IMU CSVs, end to end: a simulated recording or
IMU CSV is solved by the engine (pose calibration from the sequence at its start) and scored
against the simulator's own ground truth, computed here independently of the C++ code.

Usage: solve_test.py GLOVEKIT_BINARY TEST_NAME
"""
import bisect
import math
import os
import random
import subprocess
import sys
import tempfile

from angles_common import DOF_COUNT, AnglesCsv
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


def fingertip_rmse_mm(solved, want):
    """Per-axis fingertip RMSE of a solved pose CSV against the truth, each solved frame paired
    with the nearest true frame of its side (within 3 ms); returns (rmse_mm, fingertips)."""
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
    check(n > 0, "some solved fingertips")
    return math.sqrt(sq / n) * 1000.0, n


def test_solve_recording():
    rec = os.path.join(TMP, "r.gkrec")
    truth = os.path.join(TMP, "truth.csv")
    pose = os.path.join(TMP, "pose.csv")
    run("-q", "sim", "--duration", "25", "--seed", "4", "--record", rec,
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
    # The solved t_s is the glove's clock, the truth's the simulator's true time: the simulated
    # clock drifts (tens of ppm), so each solved frame is paired with the nearest true one.
    rmse_mm, n = fingertip_rmse_mm(read_pose_csv(pose), read_pose_csv(truth))
    check(n > 5 * 2 * 1200, f"enough solved fingertips: {n}")
    print(f"fingertip RMSE of glovekit solve vs the simulator truth: {rmse_mm:.2f} mm ({n} tips)")
    check(rmse_mm < 8.0, f"fingertip RMSE {rmse_mm:.2f} mm")
    # The same recording straight to BVH: solved by the engine inside export.
    bvh = os.path.join(TMP, "r.bvh")
    run("export", rec, "--format", "bvh", "--out", bvh)
    text = open(bvh).read()
    check(text.startswith("HIERARCHY") and "MOTION" in text, "a BVH came out")


def test_solve_recorded_calibration():
    """A recording carries its calibration (docs/recording.md "Calibration records"): solve uses
    it (default sensor errors, a wizard calibration stored when it was recorded, none when it is
    solved), --calibration FILE uses a file instead, --recalibrate finds the poses again."""
    cfg = os.path.join(TMP, "cfg")
    os.makedirs(cfg)
    os.environ["GLOVEKIT_CONFIG_DIR"] = cfg
    run("-q", "calibrate", "sim://?motion=wizard&realtime=0&seed=2", "--yes")
    files = sorted(os.path.join(cfg, f) for f in os.listdir(cfg) if f.endswith(".json"))
    check(len(files) == 2, f"the wizard stored both gloves: {files}")
    rec = os.path.join(TMP, "cal.gkrec")
    run("-q", "sim", "--duration", "12", "--seed", "2", "--record", rec)
    os.environ["GLOVEKIT_CONFIG_DIR"] = os.path.join(TMP, "empty")  # nothing stored now
    pose = os.path.join(TMP, "cal.csv")
    p = run("solve", rec, "--out", pose)
    check("the one the recording carries" in p.stdout, p.stdout)
    check("left: 1200 frames, 1200 poses" in p.stdout and "right: 1200 frames, 1200 poses" in p.stdout,
          f"a pose for every frame: {p.stdout}")
    # The stored files, given: the same calibration, the same bytes.
    with_files = os.path.join(TMP, "cal_files.csv")
    run("solve", rec, "--out", with_files, "--calibration", files[0], "--calibration", files[1])
    with open(pose, "rb") as a, open(with_files, "rb") as b:
        check(a.read() == b.read(), "--calibration with the recorded calibration's files")
    # --recalibrate: the pose calibration from the holds at the start, poses after them.
    again = os.path.join(TMP, "cal_again.csv")
    p = run("solve", rec, "--out", again, "--recalibrate")
    check("pose calibration: facing" in p.stdout, p.stdout)
    check("1200 poses" not in p.stdout and " 0 poses" not in p.stdout,
          f"poses only after the holds: {p.stdout}")
    run("export", rec, "--format", "csv", "--out", os.path.join(TMP, "cal_export.csv"),
        "--recalibrate")
    # Bad input: a missing file, a file of another glove, the options on a raw IMU CSV.
    out = os.path.join(TMP, "never.csv")
    p = run("solve", rec, "--out", out, "--calibration", os.path.join(TMP, "none.json"), expect=2)
    check("none.json" in p.stderr, p.stderr)
    other = os.path.join(TMP, "other.json")
    open(other, "w").write(open(files[0]).read().replace("SIM-L-0002", "SIM-L-0009"))
    p = run("solve", rec, "--out", out, "--calibration", other, expect=2)
    check("other.json" in p.stderr and "SIM-L-0009" not in p.stderr, p.stderr)
    check(not os.path.exists(out), "nothing written")


def test_solve_bad_input():
    out = os.path.join(TMP, "never.csv")
    p = run("solve", os.path.join(TMP, "missing.gkrec"), "--out", out, expect=1)
    check("no such file" in p.stderr, p.stderr)
    txt = os.path.join(TMP, "x.txt")
    open(txt, "w").write("hello\n")
    p = run("solve", txt, "--out", out, expect=2)
    check("INPUT must be a .gkrec recording (glovekit record) or a raw IMU CSV" in p.stderr,
          p.stderr)
    # A recording without the calibration sequence: refused with the reason, nothing written.
    rec = os.path.join(TMP, "fist.gkrec")
    run("-q", "sim", "--duration", "6", "--motion", "fist", "--record", rec)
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


def test_solve_imu_csv():
    imu = os.path.join(TMP, "imu.csv")
    truth = os.path.join(TMP, "truth.csv")
    pose = os.path.join(TMP, "pose.csv")
    run("-q", "sim", "--duration", "25", "--seed", "4", "--no-errors", "--imu-csv", imu,
        "--truth", truth)
    p = run("solve", imu, "--out", pose)
    check("pose calibration: facing" in p.stdout, p.stdout)
    check("left: 2500 frames" in p.stdout and "right: 2500 frames" in p.stdout, p.stdout)
    check(not os.path.exists(pose + ".partial"), "no partial file left")
    solved = read_pose_csv(pose)
    want = read_pose_csv(truth)
    # t_s comes from the input, which is the truth's own time: every solved row has its truth row.
    check(all(key in want for key in solved), "every solved (t_s, side, joint) is in the truth")
    rmse_mm, n = fingertip_rmse_mm(solved, want)
    check(n > 5 * 2 * 1200, f"enough solved fingertips: {n}")
    print(f"fingertip RMSE of glovekit solve of a raw IMU CSV vs the simulator truth: "
          f"{rmse_mm:.2f} mm ({n} tips)")
    # Exact samples (no noise, no sensor errors): pose calibration and solver alone.
    check(rmse_mm < 5.0, f"fingertip RMSE {rmse_mm:.2f} mm")
    # The same input, the same bytes: one thread, the device clock, no host timing.
    again = os.path.join(TMP, "pose2.csv")
    run("solve", imu, "--out", again)
    check(open(pose, "rb").read() == open(again, "rb").read(), "byte-identical output")
    # The sides one after the other instead of interleaved: merged in time order, same poses.
    lines = open(imu).read().splitlines()
    by_side = [lines[0]] + [l for l in lines[1:] if ",left," in l] + \
        [l for l in lines[1:] if ",right," in l]
    split = os.path.join(TMP, "split.csv")
    open(split, "w").write("\n".join(by_side) + "\n")
    split_pose = os.path.join(TMP, "split_pose.csv")
    run("solve", split, "--out", split_pose)
    check(read_pose_csv(split_pose) == solved, "sides one after the other solve the same")
    # export takes the raw IMU CSV too, solved the same way.
    out_csv = os.path.join(TMP, "exported.csv")
    run("export", imu, "--format", "csv", "--out", out_csv)
    check(open(out_csv, "rb").read() == open(pose, "rb").read(), "export csv == solve output")


def test_solve_imu_csv_bad_input():
    imu = os.path.join(TMP, "imu.csv")
    run("-q", "sim", "--duration", "0.05", "--no-errors", "--imu-csv", imu)
    lines = open(imu).read().splitlines()  # header + 5 frames x 2 sides x 18 units
    out = os.path.join(TMP, "never.csv")

    def refused(name, rows, code, *words):
        path = os.path.join(TMP, name)
        open(path, "w").write("\n".join(rows) + "\n")
        p = run("solve", path, "--out", out, expect=code)
        for w in words:
            check(w in p.stderr, f"{name}: '{w}' in {p.stderr!r}")
        check(not os.path.exists(out) and not os.path.exists(out + ".partial"),
              f"{name}: nothing written")
        return p

    def edit(row, column, value):
        c = lines[row].split(",")
        c[column] = value
        return ",".join(c)

    refused("columns.csv", lines[:5] + [",".join(lines[5].split(",")[:11])] + lines[6:], 2,
            "columns.csv:6: 11 columns, expected 12")
    refused("number.csv", lines[:7] + [edit(7, 4, "abc")] + lines[8:], 2,
            "number.csv:8: column 5 (gyr_y_rad_s): not a decimal number")
    refused("nan.csv", lines[:7] + [edit(7, 9, "nan")] + lines[8:], 2,
            "nan.csv:8: column 10 (mag_x_uT): NaN or infinity, expected a finite number")
    refused("unit.csv", lines[:3] + [edit(3, 2, "pinky")] + lines[4:], 2,
            "unit.csv:4: column 3 (unit): not a unit name (one of upper_arm")
    refused("side.csv", lines[:3] + [edit(3, 1, "middle")] + lines[4:], 2,
            "side.csv:4: column 2 (side): neither left nor right")
    # Line 20 is the first right row of the first frame: drop the left frame's last unit.
    refused("missing.csv", lines[:18] + lines[19:], 2,
            "missing.csv:2: the left frame at t_s=0 (lines 2-18) lacks units: "
            "little_distal")
    refused("twice.csv", lines[:3] + [lines[1]] + lines[4:], 2,
            "twice.csv:4: unit upper_arm appears twice in the left frame at t_s=0 "
            "(first at line 2)")
    # The second frame (both sides) before the first.
    back = [lines[0]] + lines[37:73] + lines[1:37] + lines[73:]
    refused("back.csv", back, 2, "back.csv:38: the left frame at t_s=0 is not after the "
            "previous left frame at t_s=0.01 (line 2)")
    refused("header.csv", [lines[0].replace("mag_z_uT", "mag_z")] + lines[1:], 2,
            "header.csv:1: the header is not the raw IMU CSV header")
    refused("empty.csv", [lines[0]], 2, "empty.csv: no sample rows after the header")
    truth = os.path.join(TMP, "truth.csv")
    run("-q", "sim", "--duration", "0.05", "--truth", truth)
    p = run("solve", truth, "--out", out, expect=2)
    check("this is a pose CSV" in p.stderr, p.stderr)
    # Well formed but too short for the calibration sequence: refused with the reason.
    p = run("solve", imu, "--out", out, expect=1)
    check("no usable pose calibration sequence at the start of the input" in p.stderr, p.stderr)
    check(not os.path.exists(out), "nothing written")


def test_solve_first_run():
    """Issue 19: a factory-fresh glove (default sensor errors, nothing stored, no sensor
    calibration) recorded by `glovekit sim` solves and exports: the engine's online gyro bias lets
    the pose calibration find the N-pose and the forward pose at the simulator's default gyro
    offsets and at +-5 deg/s (--gyro-offset 5), for several seeds."""
    os.environ["GLOVEKIT_CONFIG_DIR"] = tempfile.mkdtemp(prefix="gk_solve_cfg_")  # nothing stored
    for seed, offset in ((8, None), (1, None), (3, None), (2, "5"), (5, "5")):
        rec = os.path.join(TMP, f"fresh{seed}.gkrec")
        args = ["-q", "sim", "--duration", "20", "--seed", str(seed), "--record", rec]
        if offset is not None:
            args += ["--gyro-offset", offset]
        run(*args)
        pose = os.path.join(TMP, f"fresh{seed}.csv")
        p = run("solve", rec, "--out", pose)
        check("pose calibration: facing" in p.stdout, f"seed {seed}: {p.stdout}")
        exported = os.path.join(TMP, f"fresh{seed}_export.csv")
        run("export", rec, "--format", "csv", "--out", exported)
        for path in (pose, exported):
            check(len(read_pose_csv(path)) > 2 * 26 * 1000, f"seed {seed}: {path}: poses after "
                  "the holds")
    p = subprocess.run([GLOVEKIT, "sim", "--duration", "1", "--gyro-offset", "51"],
                       capture_output=True, text=True, timeout=60)
    check(p.returncode != 0 and "gyro-offset" in p.stderr, f"--gyro-offset 51: {p.stderr}")


def test_solve_imu_csv_gyro_offsets():
    """A raw IMU CSV as another tool would write it: the simulator's exact samples plus, per unit
    and axis, a constant gyro offset of up to +-5 deg/s (an uncalibrated MPU9250's zero-rate
    tolerance) and white gyro noise. `glovekit solve` learns each offset at the holds and finds
    the calibration poses."""
    imu = os.path.join(TMP, "imu_exact.csv")
    truth = os.path.join(TMP, "truth_offsets.csv")
    run("-q", "sim", "--duration", "25", "--seed", "6", "--no-errors", "--imu-csv", imu,
        "--truth", truth)
    rng = random.Random(19)
    offsets = {}
    lines = open(imu).read().splitlines()
    out = [lines[0]]
    check(lines[0].startswith("t_s,side,unit,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,"), lines[0])
    for line in lines[1:]:
        c = line.split(",")
        key = (c[1], c[2])
        if key not in offsets:
            offsets[key] = [math.radians(rng.uniform(-5.0, 5.0)) for _ in range(3)]
        for a in range(3):
            c[3 + a] = f"{float(c[3 + a]) + offsets[key][a] + rng.gauss(0.0, 0.0012):.7f}"
        out.append(",".join(c))
    biased = os.path.join(TMP, "imu_offsets.csv")
    open(biased, "w").write("\n".join(out) + "\n")
    largest = max(math.degrees(math.sqrt(sum(v * v for v in o))) for o in offsets.values())
    pose = os.path.join(TMP, "pose_offsets.csv")
    p = run("solve", biased, "--out", pose)
    check("pose calibration: facing" in p.stdout, p.stdout)
    rmse_mm, n = fingertip_rmse_mm(read_pose_csv(pose), read_pose_csv(truth))
    print(f"raw IMU CSV with gyro offsets up to {largest:.1f} deg/s (norm): fingertip RMSE "
          f"{rmse_mm:.2f} mm ({n} tips)")
    check(n > 5 * 2 * 1200, f"enough solved fingertips: {n}")
    check(rmse_mm < 5.0, f"fingertip RMSE {rmse_mm:.2f} mm")


def test_solve_angles():
    """solve --angles-out (docs/formats.md "Angles CSV"): a raw IMU CSV solved into poses and
    angles at once; one row per input frame after the pose calibration, the angles in degrees;
    bad combinations refused with nothing written."""
    imu = os.path.join(TMP, "angles_imu.csv")
    run("-q", "sim", "--duration", "10", "--seed", "3", "--side", "right", "--imu-csv", imu)
    pose = os.path.join(TMP, "angles_pose.csv")
    angles = os.path.join(TMP, "angles.csv")
    p = run("solve", imu, "--out", pose, "--angles-out", angles)
    a = AnglesCsv(angles)
    poses = int(p.stdout.split("right: ")[1].split(" frames, ")[1].split(" poses")[0])
    check(a.sides == ["right"] and len(a.rows) == poses and poses > 100,
          f"one row per solved frame: {len(a.rows)} rows, {poses} poses")
    check(f"wrote {angles}: angles CSV, {poses} rows, forward convention" in p.stdout, p.stdout)
    # The rows' times are the raw IMU CSV's t_s of the frames solved (its own time base).
    pose_times = sorted({float(line.split(",")[0]) for line in open(pose).readlines()[1:]})
    check(all(abs(x - y) < 2e-6 for x, y in zip(a.t, pose_times)), "t_s of the pose CSV")
    anat = os.path.join(TMP, "angles_anat.csv")
    run("-q", "solve", imu, "--out", pose, "--angles-out", anat, "--convention", "anatomical")
    b = AnglesCsv(anat)
    check("forearm_pronation" in b.dof_names and len(b.rows) == len(a.rows),
          f"anatomical names, the same rows: {b.dof_names[:7]}")
    never = os.path.join(TMP, "never.csv")
    p = run("solve", imu, "--out", never, "--convention", "anatomical", expect=2)
    check("--convention applies to --angles-out only" in p.stderr, p.stderr)
    p = run("solve", imu, "--out", never, "--angles-out", never, expect=2)
    check("--angles-out must differ from --out" in p.stderr, p.stderr)
    p = run("solve", imu, "--out", never, "--angles-out", anat + "2", "--convention", "x",
            expect=2)
    check("--convention: must be forward or anatomical" in p.stderr, p.stderr)
    check(not os.path.exists(never) and not os.path.exists(anat + "2"), "nothing written")


globals()["test_" + TEST]()
