#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The user's lengths on the command line (docs/cli.md "Body measurements and hand lengths"):
--body FILE.json and --hand-length ... on calibrate (saved with the pose calibration) and solve
(the poses use them), and every bad input refused with its reason, nothing written.

Usage: body_test.py GLOVEKIT_BINARY TEST_NAME
"""
import json
import math
import os
import sys
import tempfile

from cli_common import check, runner

GLOVEKIT = sys.argv[1]
TEST = sys.argv[2]
TMP = tempfile.mkdtemp(prefix="gk_body_")
os.environ["GLOVEKIT_CONFIG_DIR"] = os.path.join(TMP, "config")  # never the user's store

run = runner(GLOVEKIT, timeout=300)

BODY = {
    "body_measurements": {"hand_length_m": 0.192, "forearm_length_m": 0.25},
    "hand_geometry": {"fingers": {"index": {"distal_m": 0.0245}}},
    "right_hand_geometry": {"thumb": {"metacarpal_m": 0.047},
                            "joint_radius_m": {"palm": 0.021}},
}


def write_json(name, value):
    path = os.path.join(TMP, name)
    with open(path, "w") as f:
        f.write(value if isinstance(value, str) else json.dumps(value))
    return path


def test_body_calibrate_saves():
    body = write_json("body.json", BODY)
    run("calibrate", "sim://?realtime=0", "--yes", "--steps", "pose", "--body", body,
        "--upper-arm-length", "0.31")
    config = os.environ["GLOVEKIT_CONFIG_DIR"]
    files = sorted(f for f in os.listdir(config) if f.endswith(".json"))
    check(len(files) == 2, f"one file per glove: {files}")
    for name in files:
        with open(os.path.join(config, name)) as f:
            saved = json.load(f)
        check(saved["version"] == "1.1", f"{name}: version {saved['version']}")
        m = saved["pose"]["body_measurements"]
        check(abs(m["hand_length_m"] - 0.192) < 1e-6, f"{name}: {m}")
        check(abs(m["upper_arm_length_m"] - 0.31) < 1e-6, f"{name}: {m}")
        check(abs(m["hand_width_m"] - 0.085) < 1e-6, f"{name}: the default width: {m}")
        g = saved["pose"]["hand_geometry"]
        check(abs(g["fingers"]["index"]["distal_m"] - 0.0245) < 1e-6, f"{name}: index distal")
        thumb = g["thumb"]["metacarpal_m"]
        if name.endswith("-right.json"):
            check(abs(thumb - 0.047) < 1e-6, f"{name}: the right thumb {thumb}")
            check(abs(g["joint_radius_m"]["palm"] - 0.021) < 1e-6, f"{name}: the palm radius")
        else:
            # the default of the new hand length (docs/body-model.md: 0.251 HL)
            check(abs(thumb - 0.251 * 0.192) < 1e-6, f"{name}: the left thumb {thumb}")
    # The next open restores them: a stream without --body solves with the saved hand.
    run("stream", "sim://?realtime=0", "--frames", "20", "--no-table")
    # A recording of the same gloves (seed 1) solved with these files: their lengths come along.
    rec = os.path.join(TMP, "same_gloves.gkrec")
    run("-q", "sim", "--duration", "8", "--seed", "1", "--record", rec)
    out = os.path.join(TMP, "with_files.csv")
    args = []
    for name in files:
        args += ["--calibration", os.path.join(config, name)]
    run("-q", "solve", rec, "--out", out, *args)
    poses = read_positions(out)
    frames = sorted({(t, side) for (t, side, _) in poses})
    check(len(frames) > 100, f"{len(frames)} solved frames")
    for t, side in frames:
        d = math.dist(poses[(t, side, "index_tip")], poses[(t, side, "index_distal")])
        check(abs(d - 0.0245) < 5e-6, f"{side} index distal {d} at t={t}")
        d = math.dist(poses[(t, side, "shoulder")], poses[(t, side, "elbow")])
        check(abs(d - 0.31) < 5e-6, f"{side} upper arm {d} at t={t}")
        d = math.dist(poses[(t, side, "thumb_metacarpal")], poses[(t, side, "thumb_proximal")])
        want = 0.047 if side == "right" else 0.251 * 0.192
        check(abs(d - want) < 5e-6, f"{side} thumb metacarpal {d} at t={t}")


def read_positions(path):
    """{(t_s, side, joint): (x, y, z)} of a pose CSV."""
    out = {}
    with open(path) as f:
        f.readline()
        for line in f:
            c = line.strip().split(",")
            out[(c[0], c[1], c[2])] = tuple(float(v) for v in c[3:6])
    return out


def test_body_solve_uses_them():
    rec = os.path.join(TMP, "take.gkrec")
    run("-q", "sim", "--duration", "12", "--seed", "2", "--record", rec)
    body = write_json("solve_body.json", BODY)
    out = os.path.join(TMP, "poses.csv")
    run("-q", "solve", rec, "--out", out, "--body", body, "--upper-arm-length", "0.31",
        "--recalibrate")
    poses = read_positions(out)
    frames = sorted({(t, side) for (t, side, _) in poses})
    check(len(frames) > 100, f"{len(frames)} solved frames")
    worst = {"index distal": 0.0, "upper arm": 0.0}
    for t, side in frames:
        tip, dip = poses[(t, side, "index_tip")], poses[(t, side, "index_distal")]
        worst["index distal"] = max(worst["index distal"], abs(math.dist(tip, dip) - 0.0245))
        shoulder, elbow = poses[(t, side, "shoulder")], poses[(t, side, "elbow")]
        worst["upper arm"] = max(worst["upper arm"], abs(math.dist(shoulder, elbow) - 0.31))
    print(f"largest length error over {len(frames)} poses: "
          + ", ".join(f"{k} {v * 1e6:.2f} um" for k, v in worst.items()))
    # the pose CSV prints positions to the micrometre
    check(max(worst.values()) < 5e-6, f"lengths of the solved poses: {worst}")


def test_body_bad_input():
    out = os.path.join(TMP, "never.csv")
    rec = os.path.join(TMP, "bad_input.gkrec")
    run("-q", "sim", "--duration", "0.5", "--record", rec)
    cases = [
        ("missing.json", None, 1, "no such file"),
        ("not_json.json", '{"hand_geometry": [1, 2', 2, "not JSON (at byte"),
        ("deep.json", "[" * 50 + "]" * 50, 2, "nested deeper"),
        ("keys.json", "{" + ",".join(f'"k{i}": 0' for i in range(100)) + "}", 2,
         "an object with more than 64 keys"),
        ("unknown.json", {"hands": 1}, 2, "<key 1>: unknown field"),
        ("type.json", {"hand_geometry": {"fingers": {"ring": {"proximal_m": "long"}}}}, 2,
         "hand_geometry.fingers.ring.proximal_m: expected a number"),
        ("point.json", {"hand_geometry": {"thumb": {"cmc_m": [0.0, 0.0]}}}, 2,
         "hand_geometry.thumb.cmc_m: expected an array of 3 numbers"),
        ("cm.json", {"hand_geometry": {"fingers": {"index": {"distal_m": 2.4}}}}, 2,
         "fingers.index.distal_m = 2.4 m is outside the human range"),
        ("knuckle.json", {"left_hand_geometry": {"fingers": {"little": {"mcp_m": [0.03, 0, 0.01]}}}},
         2, "left hand: gk_device_set_hand_geometry: hand geometry fingers.little.mcp_m[2]"),
        ("radius.json", {"hand_geometry": {"joint_radius_m": {"knee": 0.01}}}, 2,
         "hand_geometry.joint_radius_m.<key 1>: not a hand joint name"),
        ("measure.json", {"body_measurements": {"forearm_length_m": 0}}, 2, "forearm_length_m"),
    ]
    for i, (name, content, code, message) in enumerate(cases):
        path = os.path.join(TMP, name) if content is None else write_json(name, content)
        # every case on solve, a few on stream too (one helper serves both: body_cli.cpp)
        commands = [["solve", rec, "--out", out]]
        if i % 3 == 0:
            commands.append(["stream", "sim://?realtime=0", "--frames", "5"])
        for cmd in commands:
            p = run(*cmd, "--body", path, expect=code)
            check(message in p.stderr, f"{name}: {p.stderr}")
            check(not os.path.exists(out), f"{name}: nothing written")
        if name == "type.json":
            check("long" not in p.stderr, f"the file's bytes are not echoed: {p.stderr}")
    p = run("stream", "sim://?realtime=0", "--frames", "5", "--hand-width", "0.85", expect=2)
    check("hand_width_m = 0.85 m is outside the human range" in p.stderr, p.stderr)
    p = run("calibrate", "sim://?realtime=0", "--yes", "--steps", "pose", "--hand-length", "-1",
            expect=2)
    check("hand_length_m" in p.stderr, p.stderr)
    check(not os.path.exists(os.environ["GLOVEKIT_CONFIG_DIR"]), "calibrate stored nothing")


{"body_calibrate_saves": test_body_calibrate_saves,
 "body_solve_uses_them": test_body_solve_uses_them,
 "body_bad_input": test_body_bad_input}[TEST]()
print(f"{TEST}: ok")
