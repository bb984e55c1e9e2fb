#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""glovekit calibrate, end to end on the simulated glove: the wizard with --yes on the `wizard`
motion (sweep, still, N-pose, forward pose) as fast as the engine runs, with the simulator's
default sensor errors; the result tables, the saved files; bad input; Ctrl-C.

Every run points GLOVEKIT_CONFIG_DIR at a fresh temporary directory: the wizard saves there, and
a device opens with what is stored there, never with the user's own calibration.

Usage: calibrate_test.py GLOVEKIT_BINARY TEST_NAME
"""
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

from cli_common import check

GLOVEKIT = sys.argv[1]
TEST = sys.argv[2]
SEGMENTS = ("upper_arm", "forearm", "hand", "thumb_metacarpal", "thumb_proximal", "thumb_distal",
            "index_proximal", "index_intermediate", "index_distal", "middle_proximal",
            "middle_intermediate", "middle_distal", "ring_proximal", "ring_intermediate",
            "ring_distal", "little_proximal", "little_intermediate", "little_distal")
WIZARD = "sim://?motion=wizard&realtime=0"


def fresh_config_dir():
    return tempfile.mkdtemp(prefix="gk_calibrate_")


def run(config_dir, *args, expect=0, stdin=subprocess.DEVNULL, timeout=300):
    env = dict(os.environ, GLOVEKIT_CONFIG_DIR=config_dir)
    p = subprocess.run([GLOVEKIT, *args], capture_output=True, text=True, timeout=timeout,
                       env=env, stdin=stdin)
    if p.returncode != expect:
        sys.exit(f"glovekit {' '.join(args)}: exit {p.returncode}, expected {expect}\n"
                 f"stdout: {p.stdout}\nstderr: {p.stderr}")
    return p


def result_tables(stdout):
    """[(side, accepted_count, {unit: row_text})] for every per-side result table, in order."""
    tables = []
    lines = stdout.splitlines()
    for i, line in enumerate(lines):
        m = re.match(r"^(left|right) glove: (\d+) of 18 units accepted$", line)
        if not m:
            continue
        rows = {}
        for row in lines[i + 2:i + 2 + 18]:  # after the header line
            cells = row.split()
            if cells and cells[0] in SEGMENTS:
                rows[cells[0]] = row
        tables.append((m.group(1), int(m.group(2)), rows))
    return tables


def test_wizard_completes():
    cfg = fresh_config_dir()
    p = run(cfg, "calibrate", WIZARD, "--yes")
    out = p.stdout
    check("\r" not in out and "\x1b[" not in out, "no terminal animation on a pipe")
    for title in ("sensor calibration", "gyro bias", "pose calibration"):
        check(f"{title}: accepted and applied" in out, f"{title} accepted:\n{out}")
    tables = result_tables(out)
    check([(s, n) for s, n, _ in tables] == [("left", 18), ("right", 18)] * 3,
          f"a table of 18 accepted units per side for each step: {[t[:2] for t in tables]}\n{out}")
    for side, _, rows in tables:
        check(sorted(rows) == sorted(SEGMENTS), f"{side}: a row per unit: {sorted(rows)}")
        check(all(" accepted " in r for r in rows.values()), f"{side}: every row accepted")
    # The sensor step's rows carry both ellipsoid residuals, the sphere coverage after calibration
    # and the gyro bias: the simulator's scale and bias errors (paper Table 1 sizes) fit to well
    # under 1 % of g, the coverage is at least the 25 % a fit needs, the bias is a few deg/s.
    for _, _, rows in tables[:2]:
        for unit, row in rows.items():
            m = re.search(r"accepted\s+([0-9.]+) % g\s+([0-9.]+) %\s+(\d+) %\s+(\d+) %\s+"
                          r"([0-9.]+) deg/s", row)
            check(m is not None, f"sensor row of {unit}: {row}")
            check(float(m.group(1)) < 1.0, f"{unit} accel residual: {row}")
            check(float(m.group(2)) < 2.0, f"{unit} mag residual: {row}")
            check(int(m.group(3)) >= 25 and int(m.group(4)) >= 25, f"{unit} coverage: {row}")
            check(0.0 < float(m.group(5)) < 20.0, f"{unit} gyro bias: {row}")
    # The gyro-bias step's rows: the bias and its standard error.
    for _, _, rows in tables[2:4]:
        for unit, row in rows.items():
            m = re.search(r"accepted\s+([0-9.]+) deg/s\s+([0-9.]+) deg/s", row)
            check(m is not None, f"gyro-bias row of {unit}: {row}")
            check(float(m.group(2)) < 0.1, f"{unit} bias standard error: {row}")
    # Non-TTY progress: one line per 10 % per side and step, ending at 100 %.
    for side in ("left", "right"):
        marks = re.findall(rf"^\s+{side}\s+(\d+) %", out, re.M)
        check(marks.count("100") == 3, f"{side}: 100 % once per step: {marks}")
        check(all(int(v) % 10 == 0 for v in marks), f"{side}: marks at 10 % steps: {marks}")
    # Saved: one file per glove in GLOVEKIT_CONFIG_DIR, named in the output, with every unit.
    files = sorted(f for f in os.listdir(cfg) if f.endswith(".json"))
    check(len(files) == 2, f"a calibration file per glove in {cfg}: {os.listdir(cfg)}")
    for f in files:
        path = os.path.join(cfg, f)
        check(f"saved to {path}" in out, f"{path} named in the output:\n{out}")
        record = json.load(open(path))
        check(isinstance(record, dict) and record, f"{path}: a JSON object")
    check(out.count("active: this session") == 0, "after the save the source is the file")


def test_bad_input():
    cfg = fresh_config_dir()
    p = run(cfg, "calibrate", "sim://?motion=wizard&bogus=1", "--yes", expect=2)
    check("bogus" in p.stderr, f"the bad URI key is named: {p.stderr}")
    p = run(cfg, "calibrate", "nosuch://x", "--yes", expect=2)
    check("nosuch" in p.stderr, f"the bad scheme is named: {p.stderr}")
    p = run(cfg, "calibrate", WIZARD, "--steps", "sensors,wobble", "--yes", expect=2)
    check("wobble" in p.stderr, f"the unknown step is named: {p.stderr}")
    p = run(cfg, "calibrate", WIZARD, "--timeout", "0", "--yes", expect=2)
    check("--timeout" in p.stderr, p.stderr)
    p = run(cfg, "calibrate", WIZARD, "--attempts", "0", "--yes", expect=2)
    check("--attempts" in p.stderr, p.stderr)
    # A still wearer never turns: the sensor step times out, is cancelled, and says which units
    # were not done, per side.
    p = run(cfg, "calibrate", "sim://?motion=rest", "--timeout", "0.5", "--yes", expect=1)
    check("not done after 0.5 s" in p.stderr and "cancelled" in p.stderr, p.stderr)
    check("left side: upper_arm" in p.stderr and "right side: upper_arm" in p.stderr, p.stderr)
    # Without --yes the wizard needs answers: a closed standard input is an error, not a hang.
    p = run(cfg, "calibrate", WIZARD, expect=1)
    check("--yes" in p.stderr, p.stderr)
    check(os.listdir(cfg) == [], f"nothing saved: {os.listdir(cfg)}")


def test_interrupt_changes_nothing():
    cfg = fresh_config_dir()
    # A first wizard run stores a calibration ...
    run(cfg, "calibrate", WIZARD, "--yes", "--steps", "sensors")
    stored = {f: open(os.path.join(cfg, f), "rb").read() for f in os.listdir(cfg)}
    check(len(stored) >= 2, f"a file per glove: {sorted(stored)}")
    # ... a second one is interrupted in its first step: the run is cancelled, nothing is saved.
    env = dict(os.environ, GLOVEKIT_CONFIG_DIR=cfg)
    child = subprocess.Popen([GLOVEKIT, "calibrate", "sim://?motion=rest", "--yes"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                             stdin=subprocess.DEVNULL)
    # Wait for the run to be going (its first progress line), then Ctrl-C.
    first = child.stdout.readline()
    while first and "Step 1 of 3" not in first:
        first = child.stdout.readline()
    check(first, "the wizard reached its first step")
    time.sleep(0.5)
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=30)
    check(child.returncode == 130, f"exit 130 on Ctrl-C, got {child.returncode}: {err}")
    check("cancelled" in err and "nothing stored was changed" in err, err)
    after = {f: open(os.path.join(cfg, f), "rb").read() for f in os.listdir(cfg)}
    check(after == stored, f"the stored files are unchanged: {sorted(after)} vs {sorted(stored)}")


def test_default_motion_completes():
    # Issue 19: the default motion never sweeps by itself; the wearer follows the wizard's cues.
    cfg = fresh_config_dir()
    p = run(cfg, "calibrate", "sim://?realtime=0", "--yes")
    for step in ("sensor calibration", "gyro bias", "pose calibration"):
        check(f"{step}: accepted and applied" in p.stdout, p.stdout)
    check(len(os.listdir(cfg)) == 2, f"a file per glove: {os.listdir(cfg)}")
    # Each step alone, on a new glove (its factory calibration in the flash).
    for step, name in (("sensors", "sensor calibration"), ("gyro", "gyro bias"),
                       ("pose", "pose calibration")):
        p = run(fresh_config_dir(), "calibrate", "sim://?realtime=0", "--yes", "--steps", step)
        check(f"{name}: accepted and applied" in p.stdout, p.stdout)


def test_factory_calibrate():
    # The production line on a glove with an empty flash: the result goes into the flash only.
    cfg = fresh_config_dir()
    p = run(cfg, "factory-calibrate", "sim://?factory=0&realtime=0")
    for side in ("left", "right"):
        check(f"{side} glove: sensor calibration: factory calibration in the glove's flash, "
              "18 of 18 units" in p.stdout, p.stdout)
    check(os.listdir(cfg) == [], f"nothing on this computer: {os.listdir(cfg)}")
    # A new simulated glove ships with one: stream says so.
    p = run(cfg, "stream", "sim://?realtime=0&frames=3")
    check("right glove: sensor calibration: factory calibration in the glove's flash" in p.stderr,
          p.stderr)
    p = run(cfg, "stream", "sim://?realtime=0&frames=3&factory=0")
    check("right glove: sensor calibration: none (nominal scales), 0 of 18 units" in p.stderr,
          p.stderr)
    # Not done in time: exit 1 with the reason, the flash unchanged.
    p = run(cfg, "factory-calibrate", "sim://?factory=0&realtime=0", "--timeout", "0.01",
            expect=1)
    check("not done after" in p.stderr, p.stderr)


globals()["test_" + TEST]()
