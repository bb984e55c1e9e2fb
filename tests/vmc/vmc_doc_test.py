#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""What docs/vmc.md says of the datagrams themselves, the signs of known postures and the rate,
judged from the raw UDP datagrams with an OSC 1.0 decoder written from that spec (stdlib only).

vmc_judge.py (liblo) checks every bone's value against the recorded poses; liblo unpacks the
bundles, so it cannot see what this checks: each datagram an OSC bundle with the time tag
"immediately", at most 1200 bytes, `/VMC/Ext/T` first in every bundle, a side's pose as two
bundles (T, OK and at most 13 bones; T and at most 5 bones) with one T, no Root by default; the
signs of the simulated wearer's forward pose and rest pose; and the rate of glovekitd's --vmc.

    vmc_doc_test.py GLOVEKIT GLOVEKITD CASE   CASE: datagrams, service_rate, service_calibrates
"""
import math
import os
import re
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

BONES = ["UpperArm", "LowerArm", "Hand"] + [
    f + j for f in ("Thumb", "Index", "Middle", "Ring", "Little")
    for j in ("Proximal", "Intermediate", "Distal")]
ALL_BONES = {side + b for side in ("Left", "Right") for b in BONES}
MAX_BUNDLE_BYTES = 1200


def fail(what):
    sys.exit("FAILED: " + what)


def check(cond, what):
    if not cond:
        fail(what)


# ---- OSC 1.0 (opensoundcontrol.org spec 1.0): padded strings, big-endian int32/float32,
# bundles "#bundle\0" + 64-bit time tag + (int32 size, element)*. ------------------------------
def osc_string(data, i):
    end = data.index(b"\x00", i)
    s = data[i:end].decode("ascii")
    return s, (end + 4) & ~3


def osc_message(data):
    address, i = osc_string(data, 0)
    tags, i = osc_string(data, i)
    check(tags.startswith(","), f"{address}: type tag string {tags!r}")
    args = []
    for t in tags[1:]:
        if t == "i":
            args.append(struct.unpack(">i", data[i:i + 4])[0])
            i += 4
        elif t == "f":
            args.append(struct.unpack(">f", data[i:i + 4])[0])
            i += 4
        elif t == "s":
            s, i = osc_string(data, i)
            args.append(s)
        else:
            fail(f"{address}: OSC type {t!r} not used by VMC")
    check(i == len(data), f"{address}: {len(data) - i} bytes after the arguments")
    return address, tags[1:], args


def osc_bundle(data):
    check(data[:8] == b"#bundle\x00", f"a datagram that is not an OSC bundle: {data[:16]!r}")
    timetag = struct.unpack(">Q", data[8:16])[0]
    elements, i = [], 16
    while i < len(data):
        n = struct.unpack(">i", data[i:i + 4])[0]
        check(n > 0 and n % 4 == 0 and i + 4 + n <= len(data), f"bundle element size {n}")
        elements.append(osc_message(data[i + 4:i + 4 + n]))
        i += 4 + n
    return timetag, elements


class Receiver:
    """A UDP socket on loopback that keeps every datagram with its arrival time."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.datagrams = []
        self.running = True
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        while self.running:
            try:
                data = self.sock.recv(65536)
            except socket.timeout:
                continue
            self.datagrams.append((time.monotonic(), data))

    def stop(self):
        time.sleep(0.3)
        self.running = False
        self.thread.join()
        self.sock.close()


def poses_of(datagrams):
    """Datagrams -> poses: each (side, T, arrival, {bone: (p, q_xyzw)}, ok args), checking the
    bundle layout of docs/vmc.md "What is sent"."""
    poses, open_poses = [], {}
    for arrival, data in datagrams:
        check(len(data) <= MAX_BUNDLE_BYTES, f"a datagram of {len(data)} bytes (at most 1200)")
        timetag, elements = osc_bundle(data)
        check(timetag == 1, f"bundle time tag {timetag:#x}, not 1 (immediately)")
        check(elements and elements[0][0] == "/VMC/Ext/T" and elements[0][1] == "f",
              f"a bundle whose first message is {elements[:1]}, not /VMC/Ext/T f")
        t = elements[0][2][0]
        rest = elements[1:]
        ok = None
        if rest and rest[0][0] == "/VMC/Ext/OK":
            ok = rest[0]
            rest = rest[1:]
            check(ok[1] == "iiii" and ok[2][:3] == [1, 3, 0] and ok[2][3] in (0, 1),
                  f"/VMC/Ext/OK {ok}")
        bones = {}
        for address, tags, args in rest:
            check(address != "/VMC/Ext/Root/Pos", "/VMC/Ext/Root/Pos sent though off by default")
            check(address == "/VMC/Ext/Bone/Pos" and tags == "sfffffff",
                  f"unexpected message {address} {tags}")
            check(args[0] in ALL_BONES, f"bone name {args[0]!r} not in docs/vmc.md's list")
            bones[args[0]] = (args[1:4], args[4:8])
        sides = {name[:4] if name.startswith("Left") else name[:5] for name in bones}
        check(len(sides) <= 1, f"one bundle with bones of both sides: {sorted(bones)}")
        check(t > 0, f"/VMC/Ext/T {t}: not seconds since the sender was made")
        side = sides.pop() if sides else None
        if ok is not None:  # the first bundle of a side's pose
            check(len(bones) <= 13, f"first bundle with {len(bones)} bones (at most 13)")
            check(ok[2][3] == 0 or len(bones) == 13,
                  f"a tracked pose's first bundle with {len(bones)} bones, not 13")
            pose = {"T": t, "arrival": arrival, "bones": dict(bones), "ok": ok[2], "side": side,
                    "bundles": 1}
            poses.append(pose)
            open_poses[side] = pose
        else:
            # The sides are sent from their own pose callbacks, so their bundles may interleave:
            # a second bundle belongs to the open pose of its side (its bones name it).
            pose = open_poses.pop(side, None)
            check(pose is not None and pose["T"] == t,
                  f"a second bundle ({side}, T {t}) that follows no first bundle of that T")
            check(len(bones) <= 5, f"second bundle with {len(bones)} bones (at most 5)")
            check(pose["ok"][3] == 0 or len(bones) == 5,
                  f"a tracked pose's second bundle with {len(bones)} bones, not 5")
            pose["bones"].update(bones)
            pose["bundles"] = 2
    return poses


def rotate(q_xyzw, v):
    x, y, z, w = q_xyzw
    # v' = q v q^-1 for a unit quaternion (w, x, y, z), Hamilton.
    tx, ty, tz = 2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])
    return (v[0] + w * tx + (y * tz - z * ty), v[1] + w * ty + (z * tx - x * tz),
            v[2] + w * tz + (x * ty - y * tx))


def check_forward(side, bones):
    """The arm straight forward (the end of the pose calibration's forward hold)."""
    # In Unity's axes (+X right, +Y up, +Z forward) the T-pose upper arm points out to its
    # side: +X for the right arm, -X for the left.
    out = (1.0, 0.0, 0.0) if side == "Right" else (-1.0, 0.0, 0.0)
    fwd = rotate(bones[side + "UpperArm"][1], out)
    check(fwd[2] > 0.9, f"{side}UpperArm at the end of the forward hold points {fwd} in "
          f"Unity axes, not forward (+Z)")
    # docs/vmc.md: the right arm forward is 90 degrees about Unity -Y, the left about +Y.
    x, y, z, w = bones[side + "UpperArm"][1]
    axis_y = y * (1 if w >= 0 else -1)
    check((axis_y < -0.6) if side == "Right" else (axis_y > 0.6),
          f"{side}UpperArm forward: q = {bones[side + 'UpperArm'][1]}, expected 90 deg "
          f"about {'-' if side == 'Right' else '+'}Y")


def run(cmd, env, timeout=120):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)


def case_datagrams(glovekit, glovekitd, tmp):
    """The simulated wearer's pose calibration (N-pose, forward pose) then its rest pose: the
    first poses are the end of the forward hold, the last the held rest pose."""
    rx = Receiver()
    env = dict(os.environ, GLOVEKIT_CONFIG_DIR=tmp)
    p = run([glovekit, "stream", "sim://?realtime=0&motion=calibration&duration=11", "--vmc",
             f"127.0.0.1:{rx.port}", "--frames", "1500", "--no-table"], env)
    rx.stop()
    check(p.returncode == 0, f"glovekit stream --vmc: exit {p.returncode}\n{p.stderr}")
    m = re.search(r"VMC 127\.0\.0\.1:\d+: (\d+) poses, (\d+) bundles, (\d+) messages, "
                  r"(\d+) send failures", p.stdout)
    check(m, f"no VMC statistics line: {p.stdout}")
    sent_poses, sent_bundles, sent_messages, failures = map(int, m.groups())
    poses = poses_of([d for d in rx.datagrams])
    check(len(poses) > 100, f"{len(poses)} poses decoded")
    check(sent_bundles == 2 * sent_poses, f"{sent_bundles} bundles for {sent_poses} poses: a "
          f"side's pose goes as two bundles")
    received = len(rx.datagrams)
    if received == sent_bundles:  # no datagram lost on loopback: the counts agree exactly
        n_msgs = sum(len(osc_bundle(d)[1]) for _, d in rx.datagrams)
        check(n_msgs == sent_messages, f"{n_msgs} messages received, {sent_messages} sent")
    by_side = {"Left": [], "Right": []}
    for q in poses:
        check(q["bundles"] == 2, f"a pose (T {q['T']}) in {q['bundles']} bundle(s)")
        if q["ok"][3] == 1:
            check(set(n[len(q["side"]):] for n in q["bones"]) == set(BONES),
                  f"a tracked pose without every bone: {sorted(q['bones'])}")
        for name, (_, quat) in q["bones"].items():
            n = math.sqrt(sum(c * c for c in quat))
            check(abs(n - 1) < 1e-4, f"{name}: |q| = {n}")
        by_side[q["side"]].append(q)
    for side, qs in by_side.items():
        check(len(qs) > 50, f"{len(qs)} {side} poses")
        # Non-decreasing: float32 seconds, so poses of sim://?realtime=0, whose t_ns may be 1 ns
        # apart, can share one T (docs/vmc.md "What is sent").
        for a, b in zip(qs, qs[1:]):
            check(b["T"] >= a["T"], f"{side}: /VMC/Ext/T {a['T']} then {b['T']}")
        check_forward(side, qs[0]["bones"])
        out = (1.0, 0.0, 0.0) if side == "Right" else (-1.0, 0.0, 0.0)
        last = qs[-1]["bones"]
        down = rotate(last[side + "UpperArm"][1], out)
        check(down[1] < -0.9, f"{side}UpperArm in the rest pose points {down}, not down (-Y)")
        # The rest pose's fingers are curled (flexion 0.25 rad at the MCP): a negative rotation
        # about +Z on the right hand, a positive one on the left.
        for finger in ("Index", "Middle", "Ring", "Little"):
            x, y, z, w = last[side + finger + "Proximal"][1]
            angle_z = 2 * math.atan2(z, w)
            check((angle_z < -0.1) if side == "Right" else (angle_z > 0.1),
                  f"{side}{finger}Proximal curled: rotation {math.degrees(angle_z):.1f} deg "
                  f"about +Z, docs/vmc.md gives {'negative' if side == 'Right' else 'positive'}")
    print(f"ok: {received} of {sent_bundles} bundles, every one '#bundle' with time tag 1, "
          f"<= 1200 bytes, T first, 2 per pose (OK + <= 13 bones, <= 5 bones); forward and rest "
          f"signs of both sides; {failures} send failures")


def case_service_rate(glovekit, glovekitd, tmp):
    """glovekitd --vmc with a stored pose calibration: every pose of both gloves at 100 Hz."""
    env = dict(os.environ, GLOVEKIT_CONFIG_DIR=os.path.join(tmp, "config"),
               XDG_RUNTIME_DIR=os.path.join(tmp, "run"))
    os.makedirs(env["XDG_RUNTIME_DIR"], mode=0o700)
    p = run([glovekit, "-q", "calibrate", "sim://?realtime=0", "--steps", "pose", "--yes"], env)
    check(p.returncode == 0, f"glovekit calibrate --steps pose: {p.returncode} {p.stderr}")
    rx = Receiver()
    ready = os.path.join(tmp, "ready")
    d = subprocess.Popen([glovekitd, "--foreground", "--device", "sim://", "--vmc",
                          f"127.0.0.1:{rx.port}", "--ready-file", ready],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    try:
        deadline = time.monotonic() + 20
        while not os.path.exists(ready) and time.monotonic() < deadline and d.poll() is None:
            time.sleep(0.02)
        check(os.path.exists(ready), "glovekitd --vmc did not get ready")
        time.sleep(2.5)
    finally:
        d.terminate()
        log = d.communicate(timeout=15)[0]
    rx.stop()
    check(d.returncode == 0, f"glovekitd exit {d.returncode}: {log}")
    poses = poses_of(rx.datagrams)
    for side in ("Left", "Right"):
        qs = [q for q in poses if q["side"] == side]
        check(len(qs) > 50, f"{len(qs)} {side} poses from glovekitd --vmc in 2.5 s: {log}")
        span = qs[-1]["arrival"] - qs[0]["arrival"]
        rate = (len(qs) - 1) / span
        steps = sorted(b["T"] - a["T"] for a, b in zip(qs, qs[1:]))
        median_ms = 1000 * steps[len(steps) // 2]
        check(80 < rate < 120, f"{side}: {rate:.1f} poses/s arrived, the device's 100 Hz")
        check(9.0 < median_ms < 11.0, f"{side}: /VMC/Ext/T steps of {median_ms:.2f} ms (10 ms)")
        print(f"{side}: {len(qs)} poses, {rate:.1f} Hz, /VMC/Ext/T step median {median_ms:.2f} ms")
    print("ok: glovekitd --vmc sends every pose of both gloves at the device rate")


def case_service_calibrates(glovekit, glovekitd, tmp):
    """glovekitd --vmc without a stored pose calibration starts one that applies itself once
    the wearer held the N-pose and the forward pose (docs/service.md "VMC"); faster than real
    time here. Its first poses are the end of the forward hold."""
    env = dict(os.environ, GLOVEKIT_CONFIG_DIR=os.path.join(tmp, "config"),
               XDG_RUNTIME_DIR=os.path.join(tmp, "run"))
    os.makedirs(env["XDG_RUNTIME_DIR"], mode=0o700)
    rx = Receiver()
    d = subprocess.Popen([glovekitd, "--foreground", "--device", "sim://?realtime=0&frames=2000",
                          "--vmc", f"127.0.0.1:{rx.port}"], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, env=env)
    try:
        deadline = time.monotonic() + 30
        while len(rx.datagrams) < 40 and time.monotonic() < deadline and d.poll() is None:
            time.sleep(0.05)
    finally:
        d.terminate()
        log = d.communicate(timeout=15)[0]
    rx.stop()
    poses = poses_of(rx.datagrams)
    for side in ("Left", "Right"):
        qs = [q for q in poses if q["side"] == side]
        check(qs, f"no {side} pose from glovekitd --vmc without a stored calibration: {log}")
        check_forward(side, qs[0]["bones"])
    print(f"ok: glovekitd --vmc calibrated by itself; {len(poses)} poses, the first of each "
          f"side with its arm forward")


def main():
    glovekit, glovekitd, name = sys.argv[1], sys.argv[2], sys.argv[3]
    with tempfile.TemporaryDirectory(prefix="gk-vmcdoc-") as tmp:
        {"datagrams": case_datagrams, "service_rate": case_service_rate,
         "service_calibrates": case_service_calibrates}[name](
            glovekit, glovekitd, tmp)


if __name__ == "__main__":
    main()
