#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""The judge of GloveKit's VMC output (docs/vmc.md "How it is tested").

Runs one liblo OSC server per target (python3-liblo: a real OSC implementation, not ours), runs
gk_vmc_feed against them, then checks what liblo decoded against the poses the feed wrote: every
bone of every pose at every target exactly once, the argument types, /VMC/Ext/T and /VMC/Ext/OK,
and each rotation and position against the values this script computes itself from the pose by
docs/vmc.md's rules, with rotation matrices (not the sender's quaternion code).

    vmc_judge.py FEED --uri URI --targets K --poses N [--rate HZ] [--max-err-deg D] [--figures]

Exit 0 when every check holds; otherwise a message naming the first failure. --figures prints the
figures of docs/vmc.md (rate, messages decoded per target, worst rotation error).
"""
import argparse
import math
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time

import liblo
import numpy as np

# docs/vmc.md "Bones": (name without side, GloveKit joint index, parent bone or None).
# gk_joint values: wrist 1, thumb metacarpal 2, proximal 3, distal 4; index 7-9 (proximal,
# intermediate, distal), middle 12-14, ring 17-19, little 22-24; shoulder 26, elbow 27.
BONES = [("UpperArm", 26, None), ("LowerArm", 27, "UpperArm"), ("Hand", 1, "LowerArm"),
         ("ThumbProximal", 2, "Hand"), ("ThumbIntermediate", 3, "ThumbProximal"),
         ("ThumbDistal", 4, "ThumbIntermediate")]
for finger, base in (("Index", 7), ("Middle", 12), ("Ring", 17), ("Little", 22)):
    BONES += [(finger + "Proximal", base, "Hand"),
              (finger + "Intermediate", base + 1, finger + "Proximal"),
              (finger + "Distal", base + 2, finger + "Intermediate")]
JOINT_OF = {name: joint for name, joint, _ in BONES}
JOINT_COUNT = 28
S = np.diag([1.0, 1.0, -1.0])  # body axes -> Unity axes (Z reversed)


def fail(what):
    sys.exit("FAILED: " + what)


def matrix_of_wxyz(w, x, y, z):
    q = np.array([w, x, y, z], dtype=float)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rot_y(deg):
    a = math.radians(deg)
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


# The T-pose: the forward pose (every joint frame = the body frame) with the arm swung out: the
# right arm -90 degrees about +Y (forward -Z turns to +X), the left arm +90 degrees.
T_POSE = {"right": rot_y(-90.0), "left": rot_y(90.0)}
assert np.allclose(T_POSE["right"] @ np.array([0, 0, -1.0]), [1, 0, 0])


def angle_deg(a, b):
    """The angle of the rotation between rotation matrices a and b, degrees (well-conditioned)."""
    e = a.T @ b
    s = np.linalg.norm([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]]) / 2
    c = (np.trace(e) - 1) / 2
    return math.degrees(math.atan2(s, c))


def read_poses(path):
    poses = []
    with open(path) as f:
        for line in f:
            v = line.split()
            side, t_s, index = v[0], np.float32(float(v[1])), int(v[2])
            joints = []
            for j in range(JOINT_COUNT):
                a = v[3 + 8 * j: 3 + 8 * (j + 1)]
                joints.append({"valid": int(a[0]) != 0,
                               "p": np.array([float(x) for x in a[1:4]]),
                               "R": matrix_of_wxyz(*[float(x) for x in a[4:8]])})
            poses.append({"side": side, "t": t_s, "index": index, "joints": joints})
    return poses


def expected_bones(pose):
    """name -> (rotation matrix in Unity axes, local position in Unity axes), valid bones only."""
    side, joints = pose["side"], pose["joints"]
    t = T_POSE[side]
    prefix = "Right" if side == "right" else "Left"
    out = {}
    for name, joint, parent in BONES:
        j = joints[joint]
        if parent is None:
            local = j["R"] @ t.T
            offset = j["p"]
            valid = j["valid"]
        else:
            p = joints[JOINT_OF[parent]]
            local = t @ p["R"].T @ j["R"] @ t.T
            offset = t @ p["R"].T @ (j["p"] - p["p"])
            valid = j["valid"] and p["valid"]
        if valid:
            out[prefix + name] = (S @ local @ S, S @ offset)
    return out


class Target:
    """One liblo server: every message it decodes, in order, grouped under the last /VMC/Ext/T."""

    def __init__(self):
        self.server = liblo.ServerThread()
        # A larger receive buffer (up to net.core.rmem_max): on a loaded machine this Python
        # thread can be off the CPU for a while, and UDP drops what overflows the buffer; the
        # judge is to count what the sender sent, not how well Python keeps up.
        sock = socket.socket(fileno=self.server.fileno())
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        finally:
            sock.detach()
        self.server.add_method(None, None, self.on_message)
        self.lock = threading.Lock()
        self.current_t = None
        self.bones = {}  # (T, name) -> list of (types, args)
        self.ok = {}  # T -> list of args
        self.other = []
        self.messages = 0
        self.arrival = {}  # T -> monotonic time of its first datagram

    def on_message(self, path, args, types, src):
        with self.lock:
            self.messages += 1
            if path == "/VMC/Ext/T" and types == "f":
                self.current_t = np.float32(args[0])
                self.arrival.setdefault(self.current_t, time.monotonic())
            elif path == "/VMC/Ext/OK":
                self.ok.setdefault(self.current_t, []).append((types, args))
            elif path == "/VMC/Ext/Bone/Pos" and args:
                self.bones.setdefault((self.current_t, args[0]), []).append((types, args))
            else:
                self.other.append((path, types))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("feed")
    ap.add_argument("--uri", required=True)
    ap.add_argument("--targets", type=int, default=2)
    ap.add_argument("--poses", type=int, default=200)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--max-err-deg", type=float, default=0.01)
    ap.add_argument("--max-pos-err-m", type=float, default=1e-5)
    ap.add_argument("--figures", action="store_true")
    a = ap.parse_args()

    targets = [Target() for _ in range(a.targets)]
    for tg in targets:
        tg.server.start()
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "poses.txt")
        cmd = [a.feed, "--uri", a.uri, "--poses", str(a.poses), "--rate", str(a.rate),
               "--out", out]
        for tg in targets:
            cmd += ["--target", f"127.0.0.1:{tg.server.port}"]
        env = dict(os.environ, GLOVEKIT_CONFIG_DIR=tmp)
        t0 = time.monotonic()
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=180, env=env)
        wall_s = time.monotonic() - t0
        if p.returncode != 0:
            fail(f"gk_vmc_feed exit {p.returncode}: {p.stderr}")
        time.sleep(0.3)  # the last datagrams on their way through loopback
        for tg in targets:
            tg.server.stop()
        poses = read_poses(out)
    sender_stats = [line.split() for line in p.stdout.splitlines() if line.startswith("target")]
    if len(sender_stats) != a.targets:
        fail(f"expected {a.targets} target lines from the feed, got: {p.stdout}")

    sides = sorted({q["side"] for q in poses})
    for side in sides:
        n = sum(1 for q in poses if q["side"] == side)
        if n != a.poses:
            fail(f"the feed wrote {n} {side} poses, expected {a.poses}")
    keys = [(q["side"], q["t"]) for q in poses]
    if len(set(keys)) != len(keys):
        fail("two poses of one side share a /VMC/Ext/T value: the judge cannot tell them apart")

    # The left and the right pose of one instant may carry the same /VMC/Ext/T (float32 seconds,
    # the sides' frames stamped by one clock): each of them brings its own /VMC/Ext/OK under that
    # T, while bones stay apart by name (Left..., Right...).
    poses_at_t = {}
    for q in poses:
        poses_at_t[q["t"]] = poses_at_t.get(q["t"], 0) + 1

    worst_deg = 0.0
    worst_pos = 0.0
    expected_total = 0
    for k, tg in enumerate(targets):
        stats = dict(zip(sender_stats[k][2::2], sender_stats[k][3::2]))
        if int(stats["failures"]) != 0:
            fail(f"target {k}: {stats['failures']} send failures")
        if int(stats["messages"]) != tg.messages:
            missing = [f"{q['side']} {q['index']}" for q in poses if q["t"] not in tg.ok]
            fail(f"target {k}: sent {stats['messages']} messages, liblo decoded {tg.messages}; "
                 f"poses with no /VMC/Ext/OK: {len(missing)}, first {missing[:5]}")
        if tg.other:
            fail(f"target {k}: unexpected messages {tg.other[:3]}")
        seen = 0
        for q in poses:
            exp = expected_bones(q)
            if k == 0:
                expected_total += len(exp)
            oks = tg.ok.get(q["t"], [])
            if len(oks) != poses_at_t[q["t"]] or any(
                    ok[0] != "iiii" or list(ok[1][:3]) != [1, 3, 0] for ok in oks):
                fail(f"target {k}, {q['side']} pose {q['index']}: /VMC/Ext/OK {oks}")
            for name, (rot, pos) in exp.items():
                got = tg.bones.get((q["t"], name), [])
                if len(got) != 1:
                    fail(f"target {k}, {q['side']} pose {q['index']}: {name} received "
                         f"{len(got)} times, expected once")
                types, args = got[0]
                if types != "sfffffff":
                    fail(f"target {k}: {name} has types {types}, expected sfffffff")
                x, y, z, w = args[4:8]
                err = angle_deg(matrix_of_wxyz(w, x, y, z), rot)
                perr = float(np.max(np.abs(np.array(args[1:4]) - pos)))
                if err > worst_deg:
                    worst_deg = err
                worst_pos = max(worst_pos, perr)
                if err > a.max_err_deg:
                    fail(f"target {k}, {q['side']} pose {q['index']}, {name}: rotation off by "
                         f"{err:.5f} deg (limit {a.max_err_deg})")
                if perr > a.max_pos_err_m:
                    fail(f"target {k}, {q['side']} pose {q['index']}, {name}: position off by "
                         f"{perr:.2e} m")
                seen += 1
        received = sum(len(v) for v in tg.bones.values())
        if received != seen:
            fail(f"target {k}: {received} bone messages, {seen} belong to the poses sent")
        if a.figures:
            rates = []
            for side in sides:
                times = sorted(tg.arrival[q["t"]] for q in poses if q["side"] == side)
                if len(times) > 1 and times[-1] > times[0]:
                    rates.append(f"{side} {(len(times) - 1) / (times[-1] - times[0]):.1f} Hz")
            print(f"target {k}: poses arrived at {', '.join(rates)}")
            print(f"target {k}: bundles sent {stats['bundles']}, messages sent "
                  f"{stats['messages']}, decoded by liblo {tg.messages}, bone messages "
                  f"{received} of {expected_total} expected")
    bones_per_pose = expected_total / max(1, len(poses))
    if a.figures:
        print(f"sides {','.join(sides)}: {a.poses} poses each, {len(poses)} in all, "
              f"{bones_per_pose:.1f} bones per pose; {a.targets} targets; feed wall time "
              f"{wall_s:.2f} s (the pose calibration included)")
        print(f"worst rotation error {worst_deg:.6f} deg, worst position error {worst_pos:.2e} m")
        for line in p.stdout.splitlines():
            if line.startswith("send_us"):
                print("one send() (every bone of a pose to every target), us: " + line[8:])
    print(f"ok: {len(poses)} poses x {a.targets} targets, every bone received once, "
          f"worst rotation error {worst_deg:.6f} deg")


if __name__ == "__main__":
    main()
