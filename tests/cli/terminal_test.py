#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The CLI as a user's terminal and a script see it (docs/cli.md): the live table and the pose
view fit the terminal they are drawn on (80x24, larger, smaller) and redraw in place, progress bars only on a
terminal and never with -q, one exit code per kind of failure in every command, fuse refuses a
CSV of several IMUs, `list --json` as documented, each -v line once.

The terminal is a pseudo-terminal given a size (TIOCSWINSZ) before the tool starts; the table is
read back frame by frame (each refresh starts with "home, clear").

Usage: terminal_test.py GLOVEKIT_BINARY TEST_NAME
"""
import fcntl
import json
import os
import pty
import select
import struct
import subprocess
import sys
import tempfile
import termios
import time

from cli_common import check, runner

GLOVEKIT = sys.argv[1]
TEST = sys.argv[2]
TMP = tempfile.mkdtemp(prefix="gk_terminal_")
os.environ["GLOVEKIT_CONFIG_DIR"] = os.path.join(TMP, "config")  # never the user's store

run = runner(GLOVEKIT, timeout=120)
CLEAR = "\x1b[H\x1b[J"
UNITS = ["upper_arm", "forearm", "hand", "thumb_metacarpal", "thumb_proximal", "thumb_distal",
         "index_proximal", "index_intermediate", "index_distal", "middle_proximal",
         "middle_intermediate", "middle_distal", "ring_proximal", "ring_intermediate",
         "ring_distal", "little_proximal", "little_intermediate", "little_distal"]


def run_on_terminal(args, rows, columns, timeout=90):
    """Runs glovekit with stdin, stdout and stderr on a pty of rows x columns; returns (exit
    code, everything it wrote, with the pty's CR LF made LF)."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, columns, 0, 0))
    p = subprocess.Popen([GLOVEKIT, *args], stdin=slave, stdout=slave, stderr=slave,
                         close_fds=True)
    os.close(slave)
    out = b""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        ready, _, _ = select.select([master], [], [], 0.2)
        if ready:
            try:
                chunk = os.read(master, 65536)
            except OSError:  # EIO: the tool has exited and closed the pty
                break
            if not chunk:
                break
            out += chunk
        elif p.poll() is not None:
            break
    os.close(master)
    try:
        code = p.wait(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        sys.exit(f"FAILED: glovekit {' '.join(args)} did not end")
    return code, out.decode(errors="replace").replace("\r\n", "\n")


def table_frames(text):
    """The redraws of the live table: what follows each "home, clear" up to the next one (the
    last one without the final statistics that follow it)."""
    parts = text.split(CLEAR)
    check(len(parts) >= 3, "the table was redrawn at least twice: " + repr(text[:400]))
    frames = parts[1:]
    frames[-1] = frames[-1].split("final statistics:")[0]
    return [f[:-1].split("\n") if f.endswith("\n") else f.split("\n") for f in frames]


def stream_on_terminal(rows, columns):
    code, text = run_on_terminal(["stream", "sim://?seed=1", "--frames", "150"], rows, columns)
    check(code == 0, f"stream exit {code}: {text[-600:]}")
    check("final statistics:" in text, "final statistics: " + text[-600:])
    return table_frames(text)


def test_table_fits_80x24():
    frames = stream_on_terminal(24, 80)
    for lines in frames:
        # At most 23 lines each ending in a newline: the cursor stays on the 24th, nothing scrolls.
        check(len(lines) <= 23, f"{len(lines)} lines on a 24-line terminal:\n" + "\n".join(lines))
        for line in lines:
            check(len(line) <= 80, f"a line of {len(line)} columns on an 80-column one: {line!r}")
    last = "\n".join(frames[-1])
    for unit in UNITS:  # every unit of both gloves, side by side
        row = [line for line in frames[-1] if line.startswith(unit + " ")]
        check(len(row) == 1 and row[0].count("|") == 2, f"{unit}: one row for both gloves: {last}")
        check(row[0].split("|")[1].split()[-1] == "ok", f"{unit} left status: {row[0]}")
    check(" left: frame" in last and "right: frame" in last, "a status line per glove: " + last)
    check("Ctrl-C stops" in frames[-1][-1], "the key is the last line: " + last)


def test_table_grows():
    frames = stream_on_terminal(50, 100)
    lines = frames[-1]
    check(len(lines) == 41, f"the full table on a 50-line terminal: {len(lines)} lines")
    check(lines[0].startswith("left glove: frame") and "right glove: frame" in "\n".join(lines),
          "a block per glove: " + "\n".join(lines))
    check(sum(1 for line in lines if "|a| m/s2" in line) == 2, "its column header per glove")
    check(lines[-1] == "Ctrl-C to stop", "the last line: " + lines[-1])


def test_table_small_terminal():
    frames = stream_on_terminal(15, 60)
    for lines in frames:
        check(len(lines) <= 14, f"{len(lines)} lines on a 15-line terminal")
        check(all(len(line) <= 60 for line in lines), "cut to 60 columns: " + "\n".join(lines))
    last = "\n".join(frames[-1])
    check("... 10 more units: a taller terminal shows them" in last, "units counted: " + last)
    check(frames[-1][-1].startswith("st: M missing"), "the key kept: " + last)


def test_pose_view_fits_80x24():
    # motion=calibration: the holds, then the rest pose; faster than real time, so the poses
    # show after a few seconds.
    code, text = run_on_terminal(["stream", "sim://?seed=1&motion=calibration&realtime=0",
                                  "--pose", "--frames", "2500"], 24, 80)
    check(code == 0, f"stream --pose exit {code}: {text[-600:]}")
    frames = table_frames(text)
    for lines in frames:
        check(len(lines) <= 23, f"{len(lines)} lines on a 24-line terminal:\n" + "\n".join(lines))
        for line in lines:
            check(len(line) <= 80, f"a line of {len(line)} columns on an 80-column one: {line!r}")
    last = frames[-1]
    joined = "\n".join(last)
    check("poses: left frame" in last[0] and "right frame" in last[0], "both poses: " + joined)
    for what in ("little_tip", "finger, deg", "little", "shoulder_elevation", "wrist_deviation"):
        check(what in joined, f"{what} in the compact view: " + joined)
    # A terminal with room for it: the full view, a block per glove.
    code, text = run_on_terminal(["stream", "sim://?seed=1&motion=calibration&realtime=0",
                                  "--pose", "--frames", "2500"], 50, 160)
    joined = "\n".join(table_frames(text)[-1])
    check("left pose of frame" in joined and "right pose of frame" in joined, "full view: " + joined)


def test_progress_only_on_terminal():
    truth = os.path.join(TMP, "t.csv")
    # A pipe: no bar.
    p = run("sim", "--duration", "0.5", "--truth", truth)
    check("simulating [" not in p.stderr and "\r" not in p.stderr, "no bar into a pipe: " + p.stderr)
    rec = os.path.join(TMP, "r.gkrec")
    p = run("record", "sim://?realtime=0", rec, "--seconds", "0.3")
    check("recording " + rec not in p.stderr, "no record bar into a pipe: " + p.stderr)
    # The same into a file.
    with open(os.path.join(TMP, "err.txt"), "w+") as err:
        subprocess.run([GLOVEKIT, "sim", "--duration", "0.5", "--truth", truth], stderr=err,
                       stdout=subprocess.DEVNULL, check=True, timeout=60)
        err.seek(0)
        text = err.read()
        check("simulating [" not in text, "no bar into a file: " + text)
    # A terminal: the bar, up to 100 %; with -q none.
    code, text = run_on_terminal(["sim", "--duration", "0.5", "--truth", truth], 24, 80)
    check(code == 0 and "simulating [#########################] 100%" in text,
          "the bar on a terminal: " + text[-300:])
    code, text = run_on_terminal(["-q", "sim", "--duration", "0.5", "--truth", truth], 24, 80)
    check(code == 0 and "simulating [" not in text, "-q silences the bar: " + text[-300:])
    code, text = run_on_terminal(["record", "sim://?realtime=0", rec, "--seconds", "0.3"], 24, 80)
    check(code == 0 and "recording " + rec in text and "100%" in text, "record bar: " + text)
    code, text = run_on_terminal(["-q", "record", "sim://?realtime=0", rec, "--seconds", "0.3"],
                                 24, 80)
    check(code == 0 and "recording " + rec not in text, "-q silences record: " + text)
    # The calibration wizard: its progress lines into a pipe (one per 10 %), none with -q.
    wizard = ["calibrate", "sim://?realtime=0", "--yes", "--steps", "gyro", "--no-save"]
    p = run(*wizard)
    check(" 100 %" in p.stdout and "gyro bias: accepted" in p.stdout, "wizard progress: " + p.stdout)
    p = run("-q", *wizard)
    check(" 100 %" not in p.stdout and "gyro bias: accepted" in p.stdout, "-q wizard: " + p.stdout)


def test_exit_codes():
    absent = os.path.join(TMP, "absent")
    out = os.path.join(TMP, "out.csv")
    # A missing input is one kind of failure in every command: exit 1, the file named.
    for args in (["solve", absent + ".gkrec", "--out", out],
                 ["export", absent + ".csv", "--format", "csv", "--out", out],
                 ["export", absent + ".gkrec", "--format", "bvh", "--out", out],
                 ["fuse", "--input", absent + ".csv", "--output", out],
                 ["rom", absent + ".gkrec"],
                 ["replay", absent + ".gkrec"],
                 ["firmware", "info", absent + ".gkfw"]):
        p = run(*args, expect=1)
        check(absent in p.stderr and ("no such file" in p.stderr or "does not exist" in p.stderr),
              f"{args[0]}: the missing file named: {p.stderr}")
        check(not os.path.exists(out), f"{args[0]}: nothing written")
    # A directory is the wrong kind of input: exit 2 in each.
    for args in (["solve", TMP, "--out", out], ["export", TMP, "--format", "csv", "--out", out],
                 ["fuse", "--input", TMP, "--output", out]):
        p = run(*args, expect=2)
        check("is a directory" in p.stderr or "regular file" in p.stderr, p.stderr)
    run("solve", "--bogus", expect=2)


def test_fuse_refuses_multi_unit():
    imu = os.path.join(TMP, "units.csv")
    run("sim", "--duration", "0.5", "--imu-csv", imu)
    out = os.path.join(TMP, "q.csv")
    p = run("fuse", "--input", imu, "--output", out, expect=2)
    for column in ("side", "unit", "t_s", "gyr_x_rad_s", "acc_z_m_s2", "mag_x_uT"):
        check(column in p.stderr, f"the message names {column}: {p.stderr}")
    check("glovekit solve" in p.stderr, "points to solve: " + p.stderr)
    check(not os.path.exists(out), "nothing written")
    # Several IMUs without a unit column: rows that share a time.
    same_t = os.path.join(TMP, "same_t.csv")
    with open(same_t, "w") as f:
        f.write("t_s,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2\n")
        f.write("0,0,0,0,0,0,9.8\n0,0,0,0,0,0,9.8\n0.01,0,0,0,0,0,9.8\n")
    p = run("fuse", "--input", same_t, "--output", out, expect=2)
    check("sample 2 (t_s 0.000000) is not after sample 1" in p.stderr and "gyr_x_rad_s" in
          p.stderr, p.stderr)
    check(not os.path.exists(out), "nothing written")
    # One IMU's CSV is fused.
    one = os.path.join(TMP, "one.csv")
    with open(one, "w") as f:
        f.write("t_s,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2\n")
        for i in range(50):
            f.write(f"{i * 0.01:.2f},0,0,0.1,0,0,9.81\n")
    run("fuse", "--input", one, "--output", out)
    check(len(open(out).read().splitlines()) == 51, "a row per sample")


def test_list_json():
    os.environ["GLOVEKIT_SERIAL_PORTS"] = os.path.join(TMP, "no-such-tty")
    p = run("list", "--json")
    doc = json.loads(p.stdout)  # stdout is the JSON and nothing else
    check(isinstance(doc, dict) and list(doc) == ["devices"], "{\"devices\": [...]}: " + p.stdout)
    check(isinstance(doc["devices"], list) and doc["devices"], "a non-empty list: " + p.stdout)
    for d in doc["devices"]:
        check(sorted(d) == ["name", "serial", "uri"] and all(isinstance(v, str) for v in
                                                             d.values()), f"a row: {d}")
    table = run("list").stdout.splitlines()[1:]
    check([r.split()[0] for r in table if r.strip()] == [d["uri"] for d in doc["devices"]],
          "the table's rows in its order")


def test_verbose_once():
    p = run("-v", "stream", "sim://?realtime=0", "--frames", "20", "--no-table")
    lines = [line for line in p.stderr.splitlines() if line.startswith("glovekit info:")]
    check(lines, "-v gives info lines: " + p.stderr)
    repeated = sorted({line for line in lines if lines.count(line) > 1})
    check(not repeated, "lines printed more than once:\n" + "\n".join(repeated))
    for side in ("left", "right"):
        hello = [line for line in lines if f"{side} glove SIM-" in line and "units at" in line]
        check(len(hello) == 1, f"the {side} glove's hello once: {hello}")
    p = run("-q", "stream", "sim://?realtime=0", "--frames", "20", "--no-table")
    check(p.stderr == "", "-q: nothing but errors: " + p.stderr)


TESTS = {
    "table_fits_80x24": test_table_fits_80x24,
    "table_grows": test_table_grows,
    "table_small_terminal": test_table_small_terminal,
    "pose_view_fits_80x24": test_pose_view_fits_80x24,
    "progress_only_on_terminal": test_progress_only_on_terminal,
    "exit_codes": test_exit_codes,
    "fuse_refuses_multi_unit": test_fuse_refuses_multi_unit,
    "list_json": test_list_json,
    "verbose_once": test_verbose_once,
}
TESTS[TEST]()
print("ok")
