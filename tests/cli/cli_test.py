#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""End-to-end tests of the glovekit CLI: real files, real processes, exit codes and messages.

Usage: cli_test.py GLOVEKIT_BINARY TEST_NAME [BROAD_DIR]
The accuracy check of `fuse` computes the BROAD metric (data/broad/README.md) independently of
the C++ evaluation program.
"""
import json
import math
import os
import subprocess
import sys
import tempfile

from cli_common import check, runner

GLOVEKIT = sys.argv[1]
TEST = sys.argv[2]
BROAD = sys.argv[3] if len(sys.argv) > 3 else ""
TMP = tempfile.mkdtemp(prefix="gk_cli_")


run = runner(GLOVEKIT)


def read_csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
        rows = [line.strip().split(",") for line in f if line.strip()]
    return header, rows


def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def test_fuse_broad():
    trial = os.path.join(BROAD, "05_undisturbed_slow_rotation_with_breaks_B.csv")
    if not os.path.exists(trial):
        print("BROAD data not found; skipped")
        return
    out = os.path.join(TMP, "fused.csv")
    run("fuse", "--input", trial, "--output", out)
    h_in, rows_in = read_csv(trial)
    h_out, rows_out = read_csv(out)
    check(h_out == ["t_s", "qw", "qx", "qy", "qz"], "output header")
    check(len(rows_in) == len(rows_out), "one output row per input row")
    col = {n: i for i, n in enumerate(h_in)}
    sq = []
    for ri, ro in zip(rows_in, rows_out):
        check(abs(float(ri[col["t_s"]]) - float(ro[0])) < 1e-5, "t_s copied")
        if ri[col["movement"]] != "1":
            continue
        ref = [float(ri[col[k]]) for k in ("ref_qw", "ref_qx", "ref_qy", "ref_qz")]
        if any(math.isnan(v) for v in ref):
            continue
        est = [float(v) for v in ro[1:]]
        err = qmul(est, (ref[0], -ref[1], -ref[2], -ref[3]))
        n = math.sqrt(sum(v * v for v in err))
        w = min(1.0, abs(err[0] / n))
        sq.append((2 * math.acos(w)) ** 2)
    rmse_deg = math.degrees(math.sqrt(sum(sq) / len(sq)))
    print(f"fuse on trial 05: total RMSE {rmse_deg:.2f} deg over {len(sq)} samples")
    check(rmse_deg < 3.0, f"trial 05 total RMSE {rmse_deg:.2f} deg")


def test_fuse_bad_input():
    p = run("fuse", "--input", os.path.join(TMP, "absent.csv"), "--output",
            os.path.join(TMP, "o.csv"), expect=1)
    check("absent.csv: no such file" in p.stderr, "missing file named: " + p.stderr)
    bad = os.path.join(TMP, "bad.csv")
    with open(bad, "w") as f:
        f.write("t_s,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2\n")
        f.write("0,0,0,0,0,0,9.8\n0.01,0,0,zz,0,0,9.8\n")
    p = run("fuse", "--input", bad, "--output", os.path.join(TMP, "o.csv"), expect=2)
    check("bad.csv:3" in p.stderr, "bad line named: " + p.stderr)


def test_stream_sim():
    stats = os.path.join(TMP, "stats.json")
    run("stream", "sim://?realtime=0&rate=200", "--frames", "300", "--no-table", "--stats-json",
        stats)
    with open(stats) as f:
        s = json.load(f)
    for key in ("frames", "crc_errors", "gaps", "bytes", "rate_hz", "disconnects"):
        check(key in s, "stats key " + key)
    # --frames counts the first side's frames; unpaced, the other side runs at its own speed.
    check(s["sides"]["left"]["frames"] >= 300, f"left frames {s['sides']['left']['frames']}")
    check(s["sides"]["right"]["frames"] > 0, "right frames")
    check(s["crc_errors"] == 0 and s["gaps"] == 0, "clean stream")
    check(set(s["sides"]) == {"left", "right"}, "both sides")


def test_bad_arguments():
    p = run("stream", "warp://x", "--frames", "1", expect=2)
    check("unknown device URI scheme 'warp://'" in p.stderr, p.stderr)
    p = run("stream", "sim://?rate=5", "--frames", "1", expect=2)
    check("rate" in p.stderr, p.stderr)
    p = run("replay", os.path.join(TMP, "absent.gkrec"), expect=1)
    check("absent.gkrec" in p.stderr, p.stderr)
    p = run("sim", "--rate", "5", expect=2)
    check("rate" in p.stderr.lower(), p.stderr)
    # Counts and seeds are whole numbers: CLI11 alone read "-5" as 2^64 - 5 (stream for ever)
    # and a number too large for 64 bits as 2^64 - 1; --frames 0 would have meant "no limit".
    for command in (["stream", "sim://"], ["replay", os.path.join(TMP, "absent.gkrec")]):
        for value, reason in (("-5", "not a whole number"), ("0", "at least 1"),
                              ("1e3", "not a whole number"), (" 5", "not a whole number"),
                              ("99999999999999999999", "too large")):
            p = run(*command, "--frames", value, expect=2)
            check("--frames" in p.stderr and reason in p.stderr, f"{command} {value}: {p.stderr}")
    for value, reason in (("-1", "not a whole number"), ("18446744073709551616", "too large")):
        p = run("sim", "--seed", value, "--duration", "0.05", expect=2)
        check("--seed" in p.stderr and reason in p.stderr, f"--seed {value}: {p.stderr}")
    p = run("sim", "--seed", "18446744073709551615", "--duration", "0.05")
    check("simulated 5 frames" in p.stdout, p.stdout)


def test_sim_outputs_and_replay():
    wire = os.path.join(TMP, "w.bin")
    rec = os.path.join(TMP, "r.gkrec")
    truth = os.path.join(TMP, "truth.csv")
    imu = os.path.join(TMP, "imu.csv")
    run("sim", "--seed", "3", "--duration", "1", "--rate", "100", "--side", "right", "--wire",
        wire, "--record", rec, "--truth", truth, "--imu-csv", imu)
    data = open(wire, "rb").read()
    check(data[0] == 0 and data[-1] == 0, "wire bytes are delimited frames")
    check(data.count(0) >= 2 * 101, "hello and 100 frames")
    h, rows = read_csv(truth)
    check(h == ["t_s", "side", "joint", "px_m", "py_m", "pz_m", "qw", "qx", "qy", "qz"], "truth header")
    check(len(rows) == 100 * 28, f"28 joints per frame: {len(rows)}")
    check(rows[0][2] == "palm" and rows[27][2] == "elbow", "joint names")
    h, rows = read_csv(imu)
    check(h[:3] == ["t_s", "side", "unit"] and h[-1] == "mag_z_uT", "imu header")
    check(len(rows) == 100 * 18 and rows[0][2] == "upper_arm", "18 units per frame")
    stats = os.path.join(TMP, "replay.json")
    run("replay", rec, "--fast", "--no-table", "--stats-json", stats)
    with open(stats) as f:
        s = json.load(f)
    check(s["frames"] >= 100, f"replayed frames {s['frames']}")
    check(s["crc_errors"] == 0, "replay clean")
    # A damaged recording is refused, naming the file and the offset; the file is not touched.
    damaged = os.path.join(TMP, "damaged.gkrec")
    blob = bytearray(open(rec, "rb").read())
    # A byte of the last record: wire bytes, whose damage refuses the file (a damaged calibration
    # record is replayed with a warning on the nominal calibration instead: docs/recording.md).
    blob[len(blob) - 2] ^= 0xFF
    open(damaged, "wb").write(blob)
    p = run("replay", damaged, "--fast", "--no-table", expect=1)
    check("byte offset" in p.stderr and "damaged.gkrec" in p.stderr, p.stderr)
    check(open(damaged, "rb").read() == bytes(blob), "damaged file left as it was")


def test_sigterm_ends_cleanly():
    import signal
    import time
    stats = os.path.join(TMP, "term.json")
    p = subprocess.Popen([GLOVEKIT, "stream", "sim://", "--no-table", "--stats-json", stats],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.5)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=30)
    check(p.returncode == 130, f"exit {p.returncode} after SIGTERM: {err}")
    check("final statistics" in out, "final statistics printed: " + out)
    with open(stats) as f:
        s = json.load(f)
    check(s["frames"] > 0 and s["crc_errors"] == 0, "statistics written")


TESTS = {
    "sigterm_ends_cleanly": test_sigterm_ends_cleanly,
    "fuse_broad": test_fuse_broad,
    "fuse_bad_input": test_fuse_bad_input,
    "stream_sim": test_stream_sim,
    "bad_arguments": test_bad_arguments,
    "sim_outputs_and_replay": test_sim_outputs_and_replay,
}
TESTS[TEST]()
print("ok")
