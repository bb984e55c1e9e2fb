#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""glovekitd judged by an outsider's client written from docs/service-protocol.md and
docs/service.md alone (tests/docs/svc_wire.py: stdlib Python, no code of ours).

    service_doc_test.py GLOVEKITD GLOVEKIT_CLI CASE

CASE: unix (HELLO, WELCOME, FRAME, LINK_STATE, PING, REQUESTs over the Unix socket),
poses (a pose calibration by REQUEST, then POSE and EVENT), tcp (the token over TCP),
refusals (the documented REFUSED and BYE replies to bad clients), daemon (the flags, files,
lock, exit statuses and signals of docs/service.md), clients (what glovekit prints with the
service absent, full, restarted, and `glovekit list`). Each starts its own glovekitd on a socket
in a private directory, loopback only, and runs in seconds.
"""
import math
import os
import re
import signal
import socket
import stat
import struct
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
SOURCE_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
import svc_wire as w  # noqa: E402


def fail(what):
    sys.exit("FAILED: " + what)


def check(cond, what):
    if not cond:
        fail(what)


class Service:
    """One glovekitd in the foreground on a private socket and configuration directory."""

    def __init__(self, glovekitd, tmp, device="sim://", extra=(), env=None, wait=True):
        self.tmp = tmp
        self.socket_path = os.path.join(tmp, "run", "glovekit", "service.sock")
        self.ready = os.path.join(tmp, "ready")
        if os.path.exists(self.ready):
            os.unlink(self.ready)
        self.env = dict(os.environ, GLOVEKIT_CONFIG_DIR=os.path.join(tmp, "config"),
                        XDG_RUNTIME_DIR=os.path.join(tmp, "run"))
        self.env.update(env or {})
        os.makedirs(self.env["XDG_RUNTIME_DIR"], mode=0o700, exist_ok=True)
        self.log_path = os.path.join(tmp, f"glovekitd-{time.monotonic_ns()}.log")
        self.log = open(self.log_path, "w")
        self.cmd = [glovekitd, "--foreground", "--device", device, "--ready-file", self.ready,
                    *extra]
        self.proc = subprocess.Popen(self.cmd, stdout=self.log, stderr=subprocess.STDOUT,
                                     env=self.env)
        if wait:
            self.wait_ready()

    def wait_ready(self):
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            if os.path.exists(self.ready):
                text = open(self.ready).read()
                if text.startswith("ready"):
                    self.ports = [int(x) for x in text.split()[1:]]
                    return text
            if self.proc.poll() is not None:
                fail(f"glovekitd exited {self.proc.returncode}: {self.log_text()}")
            time.sleep(0.02)
        fail("glovekitd did not write its ready file in 20 s: " + self.log_text())

    def log_text(self):
        if not self.log.closed:
            self.log.flush()
        return open(self.log_path).read()

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            code = self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            fail("glovekitd did not exit within 15 s of SIGTERM")
        self.log.close()
        return code


class Conn:
    def __init__(self, sock):
        self.sock = sock
        self.stream = w.Stream()
        self.pending = []
        self.closed = False
        self.events = []  # every EVENT next() returned, whoever read past it

    @staticmethod
    def unix(path):
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        s.connect(path)
        return Conn(s)

    @staticmethod
    def tcp(port):
        s = socket.create_connection(("127.0.0.1", port))
        return Conn(s)

    def send(self, packet):
        self.sock.sendall(w.frame_packet(packet))

    def send_raw(self, data):
        self.sock.sendall(data)

    def next(self, timeout=5.0):
        """The next message (name, dict), or None when the service closed the connection."""
        deadline = time.monotonic() + timeout
        while not self.pending:
            if self.closed:
                return None
            left = deadline - time.monotonic()
            if left <= 0:
                fail("no message from the service within %.1f s" % timeout)
            self.sock.settimeout(left)
            try:
                data = self.sock.recv(65536)
            except socket.timeout:
                continue
            except ConnectionResetError:
                fail("the service reset the connection instead of closing it after its reply")
            if not data:
                self.closed = True
                continue
            for packet in self.stream.feed(data):
                self.pending.append(w.parse(packet))
        m = self.pending.pop(0)
        if m[0] == "EVENT":
            self.events.append(m[1])
        return m

    def until(self, name, timeout=5.0, seen=None):
        deadline = time.monotonic() + timeout
        while True:
            m = self.next(max(0.01, deadline - time.monotonic()))
            if m is None:
                fail(f"connection closed while waiting for {name}")
            if seen is not None:
                seen.append(m)
            if m[0] == name:
                return m[1]

    def close(self):
        self.sock.close()


def handshake(conn, **kw):
    conn.send(w.hello(**kw))
    name, m = conn.next()
    if name != "WELCOME":
        fail(f"HELLO answered with {name} {m}")
    return m


def refused(conn, packet_or_bytes, raw=False):
    """Sends a first message and expects REFUSED, then the close (EOF, not a reset)."""
    if raw:
        conn.send_raw(packet_or_bytes)
    else:
        conn.send(packet_or_bytes)
    msg = conn.next()
    check(msg is not None, "the service closed without a REFUSED")
    name, m = msg
    check(name == "REFUSED", f"expected REFUSED, got {name} {m}")
    check(conn.next() is None, "the service did not close after REFUSED")
    return w.REFUSAL.get(m["reason"], m["reason"]), m["text"]


def quat_norm(q):
    return math.sqrt(sum(x * x for x in q))


# ---- unix ---------------------------------------------------------------------------------------
def check_welcome(m, service_uri):
    check(m["magic"] == w.MAGIC, f"WELCOME magic {m['magic']:#x}")
    check(m["client_id"] != 0, "WELCOME client_id 0")
    major, minor, patch = m["library_version"] >> 22, (m["library_version"] >> 12) & 0x3FF, \
        m["library_version"] & 0xFFF
    check(m["service_name"].startswith("glovekitd "), f"service_name {m['service_name']!r}")
    check(m["device_uri"] == service_uri, f"device_uri {m['device_uri']!r}, expected "
          f"{service_uri!r}")
    for s in range(2):
        side = m["side"][s]
        check(side["present"], f"side {s} not present on sim://")
        check(side["info"]["side"] == s, f"side state {s} has glove_info.side {side['info']}")
        check(side["info"]["unit_count"] == 18, f"side {s} unit_count {side['info']}")
        check(abs(side["info"]["rate_hz"] - 100.0) < 1.0, f"side {s} rate {side['info']}")
        check(side["info"]["serial"], f"side {s}: empty serial")
    return major, minor, patch


def check_frames(frames, gaps):
    by_side = {0: [], 1: []}
    for f in frames:
        by_side[f["side"]].append(f)
    for s, fs in by_side.items():
        check(len(fs) >= 20, f"side {s}: only {len(fs)} FRAMEs in a second at 100 Hz")
        for a, b in zip(fs, fs[1:]):
            dropped = gaps.get((s, id(b)), 0)
            check(b["sequence"] == (a["sequence"] + 1 + dropped) & 0xFFFFFFFF,
                  f"side {s}: sequence {a['sequence']} then {b['sequence']} "
                  f"({dropped} dropped by GAP)")
            check(b["index"] == a["index"] + 1 + dropped, f"side {s}: index {a['index']} then "
                  f"{b['index']}")
            check(b["t_ns"] > a["t_ns"], f"side {s}: t_ns not increasing")
            check(b["device_time_us"] > a["device_time_us"], f"side {s}: device time")
            # 100 Hz: 10 ms a frame on the host clock and on the glove's (us).
            step_us = (b["device_time_us"] - a["device_time_us"]) / (1 + dropped)
            check(9000 < step_us < 11000, f"side {s}: device_time_us step {step_us}")
        for f in fs:
            check(f["unit_count"] == 18, f"unit_count {f['unit_count']}")
            check(f["received_ns"] >= f["t_ns"] - 50_000_000,
                  f"received_ns {f['received_ns']} long before t_ns {f['t_ns']}")
            for u, unit in enumerate(f["units"]):
                a = quat_norm(unit["accel_m_s2"])
                check(2.0 < a < 40.0, f"side {s} unit {u}: |accel| {a} m/s^2")
                m = quat_norm(unit["mag_uT"])
                check(10.0 < m < 200.0, f"side {s} unit {u}: |mag| {m} uT")
                g = quat_norm(unit["gyro_rad_s"])
                check(g < 35.0, f"side {s} unit {u}: |gyro| {g} rad/s")
                check(unit["flags"] < (1 << 10), f"unit flags {unit['flags']:#x}: bits not listed")
                if unit["flags"] & (1 << 6):  # ORIENTATION_VALID
                    n = quat_norm(unit["q_world_from_imu"])
                    check(abs(n - 1) < 1e-4, f"side {s} unit {u}: |q_world_from_imu| {n}")
        check(any(u["flags"] & (1 << 6) for u in fs[-1]["units"]),
              f"side {s}: no unit orientation valid after a second")


def case_unix(glovekitd, cli, tmp):
    svc = Service(glovekitd, tmp)
    try:
        conn = Conn.unix(svc.socket_path)
        welcome = handshake(conn, wants=w.WANT_FRAMES | w.WANT_EVENTS, sides=0x03)
        version = check_welcome(welcome, "sim://")
        # service_name is `glovekitd VERSION`, library_version that version packed as
        # GK_MAKE_VERSION (major << 22 | minor << 12 | patch).
        v = subprocess.run([glovekitd, "--version"], capture_output=True, text=True).stdout
        check(welcome["service_name"] == v.strip(), f"service_name {welcome['service_name']!r}, "
              f"glovekitd --version {v.strip()!r}")
        check("glovekitd %d.%d.%d" % version == v.strip(), f"library_version {version} against "
              f"{v.strip()!r}")
        check(welcome["wants"] == w.WANT_FRAMES | w.WANT_EVENTS,
              f"WELCOME wants {welcome['wants']:#x}")
        check(welcome["sides"] == 0x03, f"WELCOME sides {welcome['sides']:#x}")
        check(welcome["caps"] == 0, "RING granted though the HELLO did not ask for it")
        frames, gaps, seen = [], {}, []
        pending_gap = {}
        t_end = time.monotonic() + 1.2
        while time.monotonic() < t_end:
            name, m = conn.next()
            seen.append(name)
            if name == "FRAME":
                frames.append(m)
                if m["side"] in pending_gap:
                    gaps[(m["side"], id(m))] = pending_gap.pop(m["side"])
            elif name == "GAP":
                check(m["stream"] == 0, "a GAP of poses to a client that asked for none")
                pending_gap[m["side"]] = pending_gap.get(m["side"], 0) + m["dropped"]
            elif name == "POSE":
                fail("a POSE to a client that did not ask for poses")
        check_frames(frames, gaps)
        # PING -> PONG with the same values.
        conn.send(w.ping(0x0102030405060708, -5))
        pong = conn.until("PONG")
        check((pong["nonce"], pong["t_ns"]) == (0x0102030405060708, -5), f"PONG {pong}")
        # REQUESTs: GET_GLOVE_INFO (1), GET_LINK_STATE (3), GET_ANGLE_CONVENTION (23), unknown
        # side (enum 2: the codec refuses it in the service, so the connection goes).
        conn.send(w.request(7, 1, bytes([1])))
        reply = conn.until("REPLY")
        check(reply["request_id"] == 7 and reply["op"] == 1 and reply["result"] == 0,
              f"GET_GLOVE_INFO reply {reply}")
        r = w.Reader(reply["payload"], 0)
        info = w.glove_info(r, "gk_glove_info")
        check(r.rest() == 0, f"gk_glove_info: {r.rest()} bytes after its fields")
        check(info == welcome["side"][1]["info"], f"GET_GLOVE_INFO {info} != WELCOME's")
        conn.send(w.request(8, 3, bytes([0])))
        reply = conn.until("REPLY")
        check(reply["has_payload"] and len(reply["payload"]) == 1 and
              reply["payload"][0] == 1, f"GET_LINK_STATE left: {reply} (expected STREAMING)")
        conn.send(w.request(9, 23))
        reply = conn.until("REPLY")
        check(reply["result"] == 0 and reply["payload"] in (b"\x00", b"\x01"),
              f"GET_ANGLE_CONVENTION {reply}")
        # An operation that fails in the device: GET_LATEST_POSE without a pose calibration.
        conn.send(w.request(10, 5, bytes([0])))
        reply = conn.until("REPLY")
        check(reply["result"] < 0 and reply["message"] and not reply["has_payload"],
              f"GET_LATEST_POSE without a pose calibration: {reply}")
        # A second client: the first is told (EVENT CLIENT_CONNECTED with the new client's id).
        other = Conn.unix(svc.socket_path)
        w2 = handshake(other, wants=0, sides=0, name="second")
        check(w2["client_id"] != welcome["client_id"], "two clients with one client_id")
        ev = conn.until("EVENT")
        check(ev["kind"] == 1 and ev["client_id"] == w2["client_id"] and "second" in ev["text"],
              f"EVENT {ev}: not CLIENT_CONNECTED of \"second\"")
        other.close()
        ev = conn.until("EVENT")
        check(ev["kind"] == 2 and ev["client_id"] == w2["client_id"], f"EVENT {ev}")
        conn.close()
    finally:
        code = svc.stop()
    check(code == 0, f"glovekitd exit {code} after SIGTERM")
    n = len(frames)
    print(f"ok: WELCOME, {n} FRAMEs decoded by the page's tables, PONG, 4 REPLYs, 2 EVENTs")


# ---- poses --------------------------------------------------------------------------------------
def case_poses(glovekitd, cli, tmp):
    svc = Service(glovekitd, tmp, device="sim://?realtime=0&seed=2")
    try:
        conn = Conn.unix(svc.socket_path)
        mine = handshake(conn, wants=w.WANT_POSES | w.WANT_EVENTS, sides=0x02)
        watcher = Conn.unix(svc.socket_path)
        handshake(watcher, wants=w.WANT_EVENTS, sides=0)
        ev = conn.until("EVENT")  # the watcher's CLIENT_CONNECTED
        # CALIB_START (6): kind POSE (3), flags AUTO_FINISH (1 << 0).
        conn.send(w.request(1, 6, bytes([3]) + struct.pack("<I", 1)))
        reply = conn.until("REPLY", timeout=10)
        check(reply["result"] == 0 and not reply["has_payload"], f"CALIB_START {reply}")
        # The other client is told, with the id of who did it.
        ev = watcher.until("EVENT")
        check(w.EVENT_KINDS[ev["kind"]] == "CALIBRATION_STARTED" and
              ev["client_id"] == mine["client_id"] and ev["result"] == 0, f"EVENT {ev}")
        poses, seen = [], []
        deadline = time.monotonic() + 30
        while len(poses) < 50 and time.monotonic() < deadline:
            name, m = conn.next(timeout=30)
            seen.append(name)
            if name == "POSE":
                poses.append(m)
            elif name == "FRAME":
                fail("a FRAME to a client that asked for poses only")
        check(len(poses) >= 50, f"{len(poses)} POSEs within 30 s of the pose calibration")
        for p in poses:
            check(p["side"] == 1, f"a POSE of side {p['side']} to a client of the right side")
            check(p["size"] == 3 + 1505, f"POSE of {p['size']} bytes, the page says 3 + 1505")
            check(p["motion_flags"] & ~0x03 == 0, f"motion.flags {p['motion_flags']:#x}")
            check(p["rates_known"] >> 28 == 0, f"rates_known {p['rates_known']:#x}")
            # Bit sets as they are: 27 angles, 18 units, the 4 gk_pose_flag bits.
            for key, bits in (("dof_valid", 27), ("dof_at_limit", 27), ("dof_beyond_limit", 27),
                              ("measured_units", 18), ("flags", 4)):
                check(p[key] >> bits == 0, f"POSE.{key} {p[key]:#x}: bits past {bits}")
            check(p["measured_units"] == (1 << 18) - 1, "sim:// measures every unit")
            check(all(math.isfinite(a) and abs(a) <= 2 * math.pi for a in p["joint_angles_rad"]),
                  f"joint angles {p['joint_angles_rad']} rad")
            for j, joint in enumerate(p["joints"]):
                check(joint["valid"] in (0, 1), f"joint {j} valid {joint['valid']}")
                if joint["valid"]:
                    n = quat_norm(joint["orientation"])
                    check(abs(n - 1) < 1e-4, f"joint {j}: |orientation| {n}")
                    d = quat_norm(joint["position_m"])
                    check(d < 2.0, f"joint {j}: {d} m from the body origin")
                    check(0 < joint["radius_m"] < 0.05, f"joint {j}: radius {joint['radius_m']}")
                if not p["rates_known"] >> j & 1:
                    check(p["omega_body_rad_s"][j] == [0.0, 0.0, 0.0],
                          f"joint {j}: rate {p['omega_body_rad_s'][j]} where not known")
            # The right shoulder is to the user's right (+X of the body frame).
            check(p["joints"][26]["position_m"][0] > 0.05,
                  f"right shoulder at x = {p['joints'][26]['position_m'][0]}")
        for a, b in zip(poses, poses[1:]):
            check(b["index"] > a["index"] and b["t_ns"] > a["t_ns"], "POSEs out of order")
        check(poses[0]["motion_flags"] & 0x02, "the first POSE has no RESTART flag")
        check(any(p["motion_flags"] & 0x01 for p in poses), "no POSE with RATES")
        # The run finished by itself in the engine: every client, the one that started it too,
        # is told as CALIBRATION_FINISHED from the service (client 0), applied.
        ev = watcher.until("EVENT", timeout=10)
        check(w.EVENT_KINDS[ev["kind"]] == "CALIBRATION_FINISHED" and ev["client_id"] == 0
              and ev["result"] == 0 and "applied" in ev["text"], f"the watcher: EVENT {ev}")
        # A client that stops reading: its queue fills, the service drops its poses and tells
        # it with a GAP before the next POSE of that side; the indices say the same count.
        last = poses[-1]["index"]
        while conn.pending:
            name, m = conn.next()
            if name == "POSE":
                last = m["index"]
        time.sleep(1.5)
        gap, total = None, 0
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            name, m = conn.next(timeout=20)
            if name == "GAP":
                check(m["side"] == 1 and m["stream"] == 1, f"GAP {m} to a right-poses client")
                total += m["dropped"]
                # dropped: since the previous GAP of this side and stream; total: since the
                # client connected (this client lost nothing before).
                check(m["dropped"] > 0 and m["total_dropped"] == total, f"GAP {m}, {total} "
                      f"dropped in all by the GAPs so far")
                gap = m
            elif name == "POSE":
                if gap is not None:
                    check(m["index"] == last + 1 + gap["dropped"],
                          f"after a GAP of {gap['dropped']} the POSE index went from {last} to "
                          f"{m['index']}")
                    break
                last = m["index"]
        check(gap is not None, "no GAP after 1.5 s without reading a sim://?realtime=0 stream")
        watcher.close()
        # The EVENT is queued behind the poses this client had not read yet.
        deadline = time.monotonic() + 10
        while not any(w.EVENT_KINDS[e["kind"]] == "CALIBRATION_FINISHED" for e in conn.events):
            check(time.monotonic() < deadline, f"no CALIBRATION_FINISHED to the client that "
                  f"started the run in 10 s: EVENTs {conn.events}")
            conn.next(timeout=10)
        finished = [e for e in conn.events if w.EVENT_KINDS[e["kind"]] == "CALIBRATION_FINISHED"]
        check(len(finished) == 1 and finished[0]["client_id"] == 0 and finished[0]["result"] == 0,
              f"the client that started the run: EVENTs {conn.events}")
        kinds = conn.events
        # CALIB_INFO (12) of the right side after the calibration: has_pose.
        conn.send(w.request(2, 12, bytes([1])))
        reply = conn.until("REPLY")
        r = w.Reader(reply["payload"], 0)
        info = {"side": r.enum({0, 1}), "source": r.enum(set(range(5))),
                "calibrated_units": r.u32(), "pose_source": r.enum(set(range(5))),
                "has_pose": r.u32(), "unsaved": r.u32(), "created_utc": r.string(24),
                "path": r.string(1024), "device_copy": r.u32(), "message": r.string(512)}
        check(r.rest() == 0, f"gk_calibration_info: {r.rest()} trailing bytes")
        check(info["side"] == 1 and info["has_pose"] == 1, f"CALIB_INFO {info}")
        conn.close()
    finally:
        svc.stop()
    print(f"ok: {len(poses)} POSEs of 1508 bytes, unit quaternions, motion flags, "
          f"{len(kinds)} EVENTs, CALIB_INFO, a GAP of {gap['dropped']} matching the indices")


# ---- requests -----------------------------------------------------------------------------------
def ask(conn, request_id, op, args=b"", expect_ok=True):
    conn.send(w.request(request_id, op, args))
    while True:
        reply = conn.until("REPLY")
        if reply["request_id"] == request_id:
            break
    check(reply["op"] == op, f"REPLY of op {reply['op']} to a REQUEST of op {op}")
    if expect_ok:
        check(reply["result"] == 0 and reply["message"] == "",
              f"op {op}: result {reply['result']} {reply['message']!r}")
    return reply, w.Reader(reply["payload"], 0)


def done(r, what):
    check(r.rest() == 0, f"{what}: {r.rest()} bytes after the fields docs/service-protocol.md "
          f"lists")


def case_requests(glovekitd, cli, tmp):
    """The operations' payloads as "Payloads of the public structs" lists them."""
    svc = Service(glovekitd, tmp)
    try:
        conn = Conn.unix(svc.socket_path)
        handshake(conn, wants=w.WANT_EVENTS, sides=0x03)
        watcher = Conn.unix(svc.socket_path)
        watcher_id = handshake(watcher, wants=w.WANT_EVENTS, sides=0)["client_id"]
        conn.until("EVENT")
        time.sleep(1.5)  # the link's rate is measured over a second
        _, r = ask(conn, 1, 2, bytes([0]))  # GET_STATS
        st = {"side": r.enum({0, 1}), "frames": r.u64(), "bytes": r.u64(), "crc_errors": r.u64(),
              "framing_errors": r.u64(), "bytes_skipped": r.u64(), "gaps": r.u64(),
              "frames_lost": r.u64(), "disconnects": r.u64(), "rate_hz": r.f64(),
              "unit_flags": [r.u32() for _ in range(18)]}
        done(r, "gk_stats")
        check(st["side"] == 0 and st["frames"] > 10 and st["bytes"] > 100 * st["frames"] and
              st["crc_errors"] == 0 and 50 < st["rate_hz"] < 150, f"GET_STATS {st}")
        _, r = ask(conn, 2, 4, bytes([1]))  # GET_LATEST_FRAME
        f = w.frame_body(r)
        done(r, "gk_frame")
        check(f["side"] == 1 and f["unit_count"] == 18, f"GET_LATEST_FRAME {f['side']}")
        _, r = ask(conn, 3, 7, bytes([0]))  # CALIB_STATUS
        cs = {"kind": r.enum({0, 1, 2, 3}), "side": r.enum({0, 1}), "step": r.u32(),
              "progress": r.f32(), "still_s": r.f32(), "done": r.u32(), "frames": r.u64(),
              "units": [(r.f32(), r.u32()) for _ in range(18)], "reason": r.string(128)}
        done(r, "gk_calibration_status")
        check(cs["kind"] == 0 and cs["side"] == 0, f"CALIB_STATUS with no run: {cs}")
        _, r = ask(conn, 4, 11, bytes([1, 5]))  # CALIB_UNIT_DETAIL right, segment 5
        ud = {"side": r.enum({0, 1}), "segment": r.enum(set(range(18))),
              "kind": r.enum({0, 1, 2, 3}), "progress": r.f32(), "done": r.u32(),
              "samples": r.u32(), "accel_coverage": r.f32(), "mag_coverage": r.f32(),
              "rest_samples": r.u32(), "result_kind": r.enum({0, 1, 2, 3}), "accepted": r.u32(),
              "accel_residual": r.f32(), "mag_residual": r.f32(),
              "result_accel_coverage": r.f32(), "result_mag_coverage": r.f32(),
              "gyro_bias_rad_s": r.f32s(3), "gyro_bias_std_rad_s": r.f32(),
              "reason": r.string(96)}
        done(r, "gk_calibration_unit_detail")
        check(ud["side"] == 1 and ud["segment"] == 5, f"CALIB_UNIT_DETAIL {ud}")
        _, r = ask(conn, 5, 19)  # GET_BODY_MEASUREMENTS
        body = r.f32s(5)
        done(r, "gk_body_measurements")
        check(all(0.05 < x < 1.0 for x in body), f"body measurements {body} m")
        _, r = ask(conn, 6, 21, bytes([0]))  # GET_HAND_GEOMETRY
        geometry = r.f32s(68)
        done(r, "gk_hand_geometry (272 bytes)")
        check(all(abs(x) < 0.3 for x in geometry), f"hand geometry {geometry[:6]} m")
        check(all(0 < x < 0.05 for x in geometry[-26:]), "joint radii")
        _, r = ask(conn, 7, 27, bytes([0]) + struct.pack("<I", 2))  # GET_JOINT_LIMIT
        lower, upper = r.f32(), r.f32()
        done(r, "GET_JOINT_LIMIT")
        check(-math.pi - 1e-6 <= lower < upper <= math.pi + 1e-6, f"joint limit [{lower}, {upper}] rad")
        # A range the API checks travels and comes back as its INVALID_ARGUMENT and message.
        reply, _ = ask(conn, 8, 27, bytes([0]) + struct.pack("<I", 27), expect_ok=False)
        check(reply["result"] < 0 and reply["message"] and not reply["has_payload"],
              f"GET_JOINT_LIMIT dof 27: {reply}")
        # A setting changed: the REPLY to this client, an EVENT SETTING_CHANGED to the other.
        _, r = ask(conn, 9, 23)
        convention = r.u8()
        done(r, "GET_ANGLE_CONVENTION")
        ask(conn, 10, 22, bytes([1 - convention]))
        ev = watcher.until("EVENT")
        check(w.EVENT_KINDS[ev["kind"]] == "SETTING_CHANGED" and ev["result"] == 0 and
              ev["client_id"] != watcher_id and ev["text"], f"EVENT {ev}")
        _, r = ask(conn, 11, 23)
        check(r.u8() == 1 - convention, "SET_ANGLE_CONVENTION did not change it")
        # CALIB_FINISH with no run: refused with a message (no report of a run that never was).
        reply, _ = ask(conn, 12, 8, expect_ok=False)
        check(reply["result"] < 0 and reply["message"], f"CALIB_FINISH with no run: {reply}")
        # RECORD_START / RECORD_STOP: the file on the service's machine; EVENTs to the other.
        path = os.path.join(tmp, "x.gkrec")
        ask(conn, 13, 16, w.wstr(path, 1024))
        ev = watcher.until("EVENT")
        check(w.EVENT_KINDS[ev["kind"]] == "RECORDING_STARTED" and path in ev["text"],
              f"EVENT {ev}")
        time.sleep(0.2)
        ask(conn, 14, 17)
        ev = watcher.until("EVENT")
        check(w.EVENT_KINDS[ev["kind"]] == "RECORDING_STOPPED", f"EVENT {ev}")
        check(os.path.getsize(path) > 1000, "the recording is (nearly) empty")
        # A relative path names no place on the service's machine: refused, nothing written in
        # the service's working directory.
        for rid, op, rel in ((15, 13, "rel-dir"), (16, 16, "rel.gkrec")):
            reply, _ = ask(conn, rid, op, w.wstr(rel, 1024), expect_ok=False)
            check(reply["result"] == -2 and "absolute" in reply["message"],
                  f"op {op} with the relative path {rel!r}: {reply}")
            check(not os.path.exists(os.path.join(tmp, rel)), f"{rel} written")
        conn.close()
        watcher.close()
    finally:
        code = svc.stop()
    check(code == 0, f"exit {code}")
    print("ok: 14 operations, each payload exactly the fields of the page's table; "
          "SETTING_CHANGED and RECORDING_* EVENTs to the other client")


# ---- one_side -----------------------------------------------------------------------------------
def case_one_side(glovekitd, cli, tmp):
    """A device with the left glove only: WELCOME's right side state is "not present" with its
    glove info all zero but its side, link_state 0; no frame of the right side."""
    svc = Service(glovekitd, tmp, device="sim://?side=left")
    try:
        conn = Conn.unix(svc.socket_path)
        welcome = handshake(conn, wants=w.WANT_FRAMES, sides=0x03)
        left, right = welcome["side"]
        check(left["present"] and left["info"]["side"] == 0, f"left side state {left}")
        zero = {"side": 1, "serial": "", "firmware_version": 0, "hardware_id": 0,
                "protocol_version": 0, "unit_count": 0, "rate_hz": 0.0,
                "gyro_range_rad_s": 0.0, "accel_range_m_s2": 0.0}
        check(not right["present"] and right["link_state"] == 0 and right["info"] == zero,
              f"absent right glove's side state {right}")
        for _ in range(30):
            f = conn.until("FRAME")
            check(f["side"] == 0, "a FRAME of the absent right glove")
        reply, _ = ask(conn, 1, 1, bytes([1]), expect_ok=False)
        check(reply["result"] < 0 and reply["message"] and not reply["has_payload"],
              f"GET_GLOVE_INFO of the absent glove: {reply}")
    finally:
        code = svc.stop()
    check(code == 0, f"exit {code}")
    print(f"ok: absent side state all zero; 30 FRAMEs of the left only; GET_GLOVE_INFO right: "
          f"{reply['result']} {reply['message']!r}")


# ---- ended --------------------------------------------------------------------------------------
def case_ended(glovekitd, cli, tmp):
    """A finite source ends with LINK_STATE ENDED; the service goes on serving requests. Each
    client gets it in its own minor: without ring_head for 1.0, with it (0: no ring) for 1.2 and
    later."""
    svc = Service(glovekitd, tmp, device="sim://?frames=40", extra=["--ring-kib", "0"])
    try:
        old, new = Conn.unix(svc.socket_path), Conn.unix(svc.socket_path)
        welcome = handshake(old, wants=w.WANT_FRAMES, sides=0x03, minor=0, name="old")
        check(welcome["minor"] == w.MINOR, f"WELCOME of minor {welcome['minor']}")
        handshake(new, wants=0, sides=0x03, name="new")
        counts = {}
        for conn, minor in ((old, 0), (new, w.MINOR)):
            ended, frames = set(), 0
            while len(ended) < 2:
                name, m = conn.next(timeout=10)
                if name == "FRAME":
                    frames += 1
                elif name == "LINK_STATE":
                    text_bytes = 2 + len(m["text"].encode()) + 1
                    size = 5 + text_bytes + (8 if minor >= 2 else 0)
                    check(m["minor"] == minor and m["size"] == size,
                          f"LINK_STATE to a 1.{minor} client: minor {m['minor']}, {m['size']} "
                          f"bytes, expected {size}")
                    check(minor < 2 or m["ring_head"] == 0,
                          f"ring_head {m['ring_head']} from a service without a ring")
                    check(m["text"], "LINK_STATE without its text")
                    if w.LINK_STATES[m["state"]] == "ENDED":
                        ended.add(m["side"])
            counts[minor] = frames
        check(0 < counts[0] <= 80 and counts[w.MINOR] == 0,
              f"FRAMEs from sim://?frames=40 of two sides: {counts}")
        old.send(w.request(3, 3, bytes([1]), minor=0))
        reply = old.until("REPLY")
        check(reply["result"] == 0 and reply["payload"] == bytes([4]),
              f"GET_LINK_STATE after the end: {reply} (expected ENDED)")
    finally:
        code = svc.stop()
    check(code == 0, f"exit {code}")
    print(f"ok: {counts[0]} FRAMEs, LINK_STATE ENDED of both sides to a 1.0 client (no "
          f"ring_head) and a 1.{w.MINOR} one (ring_head 0), requests served after the end")


# ---- tcp ----------------------------------------------------------------------------------------
def case_tcp(glovekitd, cli, tmp):
    svc = Service(glovekitd, tmp, extra=["--listen", "127.0.0.1:0"])
    try:
        check(len(svc.ports) == 1 and svc.ports[0] > 0, f"ready file ports {svc.ports}")
        token_path = os.path.join(tmp, "config", "service.token")
        st = os.lstat(token_path)
        check(stat.S_ISREG(st.st_mode) and stat.S_IMODE(st.st_mode) == 0o600,
              f"{token_path}: mode {oct(st.st_mode)}, the page says a regular file 0600")
        dst = os.stat(os.path.dirname(token_path))
        check(stat.S_IMODE(dst.st_mode) == 0o700, f"config dir mode {oct(dst.st_mode)}")
        text = open(token_path, "rb").read()
        check(len(text) == 65 and text.endswith(b"\n") and
              all(c in b"0123456789abcdef" for c in text[:64]),
              f"token file content is not 64 lowercase hex digits and a newline ({len(text)} B)")
        token = bytes.fromhex(text[:64].decode())
        port = svc.ports[0]
        conn = Conn.tcp(port)
        welcome = handshake(conn, token=token, wants=w.WANT_FRAMES, sides=0x01,
                            caps=w.CAP_RING)
        check(welcome["caps"] & w.CAP_RING == 0, "RING granted over TCP")
        f = conn.until("FRAME")
        check(f["side"] == 0, "a FRAME of the right side to a left-only client")
        # A path from a TCP client is taken as from a local one (docs/service.md "Requests and
        # events": the token makes it the service's user).
        path = os.path.join(tmp, "tcp.gkrec")
        ask(conn, 1, 16, w.wstr(path, 1024))
        ask(conn, 2, 17)
        check(os.path.exists(path), "RECORD_START over TCP wrote nothing")
        conn.close()
        wrong = bytes(b ^ 0x5A for b in token)
        for what, tok in (("wrong token", wrong), ("no token", None)):
            reason, rtext = refused(Conn.tcp(port), w.hello(token=tok))
            check(reason == "TOKEN", f"{what}: REFUSED {reason} ({rtext})")
            for leak in (text[:64].decode(), text[:64].decode().upper(), wrong.hex()):
                check(leak not in rtext, f"{what}: the REFUSED text holds the token")
        # A Unix client needs no token.
        handshake(Conn.unix(svc.socket_path), wants=0).__class__
    finally:
        code = svc.stop()
    log = svc.log_text()
    check(text[:64].decode() not in log and wrong.hex() not in log, "the log holds the token")
    check("wrong token" in log and "no token" in log, "the log does not say wrong/no token:\n" + log)
    # docs/service.md "Logs": every client welcomed with its name, peer and subscription.
    check(re.search(r'"doc-client" \(tcp 127\.0\.0\.1:\d+\) welcomed: frames of left', log) and
          re.search(r'"doc-client" \(pid \d+ uid \d+\) welcomed: nothing of both sides', log),
          "the log's welcome lines do not name the peer and the subscription:\n" + log)
    check(code == 0, f"exit {code}")
    # "To revoke every remote client, delete the file and restart the service."
    os.unlink(token_path)
    svc = Service(glovekitd, tmp, extra=["--listen", "127.0.0.1:0"])
    try:
        fresh = open(token_path, "rb").read()
        check(fresh != text and len(fresh) == 65, "the restarted service kept the old token")
        reason, _ = refused(Conn.tcp(svc.ports[0]), w.hello(token=token))
        check(reason == "TOKEN", f"the revoked token: REFUSED {reason}")
        handshake(Conn.tcp(svc.ports[0]), token=bytes.fromhex(fresh[:64].decode()), wants=0)
    finally:
        svc.stop()
    print(f"ok: token file 0600 in a 0700 directory, WELCOME over TCP with the token, "
          f"REFUSED TOKEN for a wrong one and none, no token bytes in replies or the log, "
          f"revoked by deleting the file")


# ---- refusals -----------------------------------------------------------------------------------
def expect_bye(conn, packet, why, raw=False):
    if raw:
        conn.send_raw(packet)
    else:
        conn.send(packet)
    m = conn.until("BYE")
    check(w.BYE_REASON[m["reason"]] == "PROTOCOL_ERROR", f"{why}: BYE {m}")
    while conn.next() is not None:
        pass
    return m["text"]


def case_refusals(glovekitd, cli, tmp):
    svc = Service(glovekitd, tmp, extra=["--max-clients", "2"])
    path = svc.socket_path
    results = []
    try:
        # Another major: REFUSED VERSION, the text naming both versions.
        reason, text = refused(Conn.unix(path), w.hello(major=2, minor=0))
        check(reason == "VERSION" and "2." in text and "1." in text,
              f"major 2: REFUSED {reason}: {text}")
        results.append("VERSION")
        # A first frame with a bad CRC, a first message that is not a HELLO, bad magic.
        bad = bytearray(w.frame_packet(w.hello()))
        bad[5] ^= 0x01
        for what, data, raw in (("bad CRC", bytes(bad), True),
                                ("PING first", w.ping(1, 2), False),
                                ("bad magic", w.hello()[:3] + struct.pack("<I", ~w.MAGIC & 0xFFFFFFFF)
                                 + w.hello()[7:], False),
                                ("wants bit 3", w.hello(wants=0x08), False),
                                ("sides bit 2", w.hello(sides=0x04), False),
                                # str(64): n = 65, a NUL inside, an overlong UTF-8 form.
                                ("name of 64 characters", w.hello()[:45] + struct.pack("<H", 65)
                                 + b"n" * 64 + b"\x00" + struct.pack("<I", 0), False),
                                ("name with a NUL", w.hello()[:45] + b"\x04\x00a\x00b\x00"
                                 + struct.pack("<I", 0), False),
                                ("overlong UTF-8", w.hello()[:45] + b"\x04\x00\xc0\xafx\x00"
                                 + struct.pack("<I", 0), False),
                                ("has_token 2", w.hello()[:12] + b"\x02" + w.hello()[13:],
                                 False),
                                ("trailing bytes", w.hello() + b"\x00", False)):
            reason, text = refused(Conn.unix(path), data, raw=raw)
            check(reason == "MALFORMED", f"{what}: REFUSED {reason}: {text}")
        results.append("MALFORMED x10")
        # ... and the longest name, 63 characters and the NUL, is welcomed.
        c = Conn.unix(path)
        handshake(c, name="n" * 63, wants=0)
        c.close()
        # An oversize frame as the first message: longer than GK_SVC_MAX_FRAME_BYTES.
        reason, text = refused(Conn.unix(path), b"\x00" + b"\x01" * 9000 + b"\x00", raw=True)
        check(reason == "MALFORMED", f"oversize first frame: REFUSED {reason}: {text}")
        # A packet over GK_SVC_MAX_PACKET_BYTES with a valid CRC (a HELLO of a newer minor with
        # 8200 appended bytes): refused, not read.
        reason, text = refused(Conn.unix(path), w.hello(minor=3, extra=b"\x01" * 8200))
        check(reason == "MALFORMED", f"oversize packet: REFUSED {reason}: {text}")
        results.append("oversize x2")
        # A HELLO of a newer minor with fields appended: welcomed, the bytes ignored.
        c = Conn.unix(path)
        handshake(c, minor=7, extra=b"\x99" * 16, wants=0)
        # ... and a message of a type unknown to us from that newer-minor peer is skipped.
        c.send(struct.pack("<BBB", 1, 7, 0x3E) + b"abc")
        c.send(w.ping(42, 43, minor=7))
        pong = c.until("PONG")
        check(pong["nonce"] == 42, f"PONG {pong}")
        c.close()
        results.append("newer minor")
        # After the WELCOME: malformed bytes give BYE PROTOCOL_ERROR with the reason.
        for what, packet, raw in (
                ("trailing bytes", w.ping(1, 2) + b"\x00", False),
                ("wrong direction", struct.pack("<BBB", 1, 2, w.PONG) + bytes(16), False),
                ("unknown type", struct.pack("<BBB", 1, 2, 0x3E), False),
                ("unknown op", w.request(1, 999), False),
                ("bad enum", w.request(1, 1, b"\x02"), False),
                ("oversize", b"\x00" + b"\x01" * 9000 + b"\x00", True),
                ("major 2", struct.pack("<BBBQq", 2, 0, w.PING, 1, 2), False)):
            c = Conn.unix(path)
            handshake(c, wants=0)
            text = expect_bye(c, packet, what, raw=raw)
            check(text, f"{what}: BYE without a reason")
            results.append(text)
            if what in ("trailing bytes", "bad enum", "unknown op"):
                # docs/service.md: the decoder's reason with the field and its offset.
                check("offset" in text and "GK_SVC_ERR_" in text, f"{what}: BYE text {text!r}")
        del results[-7:]
        results.append("BYE PROTOCOL_ERROR x7")
        # Fewer than 7 decoded bytes (header + CRC): a COBS refusal, so MALFORMED.
        reason, text = refused(Conn.unix(path), b"\x00" + w.cobs_encode(b"\x01\x02\x01\x05\x06\x07")
                               + b"\x00", raw=True)
        check(reason == "MALFORMED" and "COBS" in text, f"6-byte frame: REFUSED {reason}: {text}")
        # FULL: --max-clients 2.
        a, b = Conn.unix(path), Conn.unix(path)
        handshake(a, wants=0)
        handshake(b, wants=0)
        reason, text = refused(Conn.unix(path), w.hello(wants=0))
        check(reason == "FULL", f"third client of 2: REFUSED {reason}: {text}")
        a.close()
        b.close()
        results.append("FULL")
        # No HELLO within 2 s: REFUSED MALFORMED.
        c = Conn.unix(path)
        t0 = time.monotonic()
        msg = c.next(timeout=6)
        check(msg is not None and msg[0] == "REFUSED" and w.REFUSAL[msg[1]["reason"]] ==
              "MALFORMED", f"silent client: {msg}")
        waited = time.monotonic() - t0
        check(1.5 < waited < 5, f"the silent client was refused after {waited:.1f} s, not 2 s")
        results.append("silent 2 s")
        # The service still serves.
        c = Conn.unix(path)
        handshake(c, wants=w.WANT_FRAMES)
        c.until("FRAME")
        c.close()
    finally:
        code = svc.stop()
    check(code == 0, f"exit {code}")
    print("ok: " + ", ".join(results))


# ---- daemon -------------------------------------------------------------------------------------
def run(cmd, env, timeout=30):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)


def case_daemon(glovekitd, cli, tmp):
    env = dict(os.environ, GLOVEKIT_CONFIG_DIR=os.path.join(tmp, "config"),
               XDG_RUNTIME_DIR=os.path.join(tmp, "run"))
    os.makedirs(env["XDG_RUNTIME_DIR"], mode=0o700)
    # A bad command line: exit 2.
    for bad in (["--no-such-flag"], ["--max-clients", "0"], ["--ring-kib", "100"],
                ["--log-level", "loud"]):
        p = run([glovekitd, "--foreground", *bad], env)
        check(p.returncode == 2, f"glovekitd {' '.join(bad)}: exit {p.returncode}, expected 2")
    # docs/service.md's table of options against --help: the same options, the same defaults.
    doc = open(os.path.join(SOURCE_DIR, "docs", "service.md")).read()
    table = {}
    for line in doc.splitlines():
        m = re.match(r"\| `(--[a-z-]+)[^`]*` \| ([^|]*) \|", line)
        if m:
            table[m.group(1)] = m.group(2).strip().strip("`")
    helptext = run([glovekitd, "--help"], env).stdout
    flags = {}
    for m in re.finditer(r"^  (?:-h,)?(--[a-z-]+)(\S*)", helptext, re.M):
        flags[m.group(1)] = m.group(2)
    for flag in set(flags) - {"--help", "--version"}:
        check(flag in table, f"glovekitd {flag} is not in docs/service.md's table of options")
        default = flags[flag].rpartition("=")[2] if "=" in flags[flag] else None
        if default is not None:
            check(table[flag] == default, f"{flag}: --help's default {default}, docs/service.md "
                  f"says {table[flag]}")
    for flag in table:
        check(flag in flags, f"docs/service.md gives {flag}, glovekitd --help does not")
    # Cannot start (a device that does not open): exit 1 with the reason.
    p = run([glovekitd, "--foreground", "--device", "sim://?bogus=1",
             "--socket", os.path.join(tmp, "x.sock")], env)
    check(p.returncode == 1 and "bogus" in p.stderr, f"bad device: {p.returncode} {p.stderr}")
    # Flags whose value is wrong: exit 1 with the reason (docs/service.md "Exit status").
    for bad, reason in ((["--listen", "0.0.0.0:0"], "--allow-remote"),
                        (["--listen", "127.0.0.1"], "expected HOST:PORT"),
                        (["--vmc", "nohost"], "expected HOST:PORT"),
                        (["--vmc", "127.0.0.1:0"], "1..65535")):
        p = run([glovekitd, "--foreground", "--socket", os.path.join(tmp, "z.sock"), *bad], env)
        check(p.returncode == 1 and reason in p.stderr,
              f"glovekitd {' '.join(bad)}: exit {p.returncode}: {p.stderr}")
    # A token file open to the group: refused at start (exit 1), naming the path and the fix.
    tok = os.path.join(tmp, "loose.token")
    with open(tok, "w") as f:
        f.write("ab" * 32 + "\n")
    os.chmod(tok, 0o644)
    p = run([glovekitd, "--foreground", "--listen", "127.0.0.1:0", "--token-file", tok,
             "--socket", os.path.join(tmp, "y.sock")], env)
    check(p.returncode == 1 and tok in p.stderr and "chmod 600" in p.stderr and
          "ab" * 32 not in p.stderr, f"token 0644: exit {p.returncode}: {p.stderr}")
    # "either case and a CRLF are read too"; a symlink, a short token, a FIFO: refused.
    upper = os.path.join(tmp, "upper.token")
    with open(upper, "wb") as f:
        f.write(b"AB12" * 16 + b"\r\n")
    os.chmod(upper, 0o600)
    svc = Service(glovekitd, tmp, extra=["--listen", "127.0.0.1:0", "--token-file", upper,
                                         "--socket", os.path.join(tmp, "u.sock")])
    try:
        handshake(Conn.tcp(svc.ports[0]), token=bytes.fromhex("ab12" * 16), wants=0)
    finally:
        svc.stop()
    check(open(upper, "rb").read() == b"AB12" * 16 + b"\r\n", "the service rewrote the token")
    short = os.path.join(tmp, "short.token")
    with open(short, "w") as f:
        f.write("ab" * 31 + "a\n")
    os.chmod(short, 0o600)
    link = os.path.join(tmp, "link.token")
    os.symlink(upper, link)
    fifo = os.path.join(tmp, "fifo.token")
    os.mkfifo(fifo, 0o600)
    for bad in (short, link, fifo):
        p = run([glovekitd, "--foreground", "--listen", "127.0.0.1:0", "--token-file", bad,
                 "--socket", os.path.join(tmp, "v.sock")], env, timeout=10)
        check(p.returncode == 1 and bad in p.stderr and "ab12" not in p.stderr.lower() and
              "abab" not in p.stderr, f"token file {bad}: exit {p.returncode}: {p.stderr}")
    # The default socket, its directory, its lock; the ready file.
    svc = Service(glovekitd, tmp, extra=["--listen", "127.0.0.1:0", "--listen", "127.0.0.1:0"])
    try:
        check(len(svc.ports) == 2, f"ready file: {open(svc.ready).read()!r} for two --listen")
        st = os.lstat(svc.socket_path)
        check(stat.S_ISSOCK(st.st_mode), f"no socket at {svc.socket_path}")
        check(stat.S_IMODE(st.st_mode) == 0o600, f"socket mode {oct(st.st_mode)}")
        dst = os.lstat(os.path.dirname(svc.socket_path))
        check(stat.S_IMODE(dst.st_mode) == 0o700, f"socket dir mode {oct(dst.st_mode)}")
        lock = svc.socket_path + ".lock"
        check(os.path.exists(lock) and str(svc.proc.pid) in open(lock).read(),
              f"{lock}: no pid {svc.proc.pid} in it")
        p = run([glovekitd, "--foreground"], env)
        check(p.returncode == 1 and "another glovekitd is running for this socket" in p.stderr
              and str(svc.proc.pid) in p.stderr, f"second glovekitd: {p.returncode} {p.stderr}")
        conn = Conn.unix(svc.socket_path)
        handshake(conn, wants=0)
        svc.proc.send_signal(signal.SIGTERM)
        m = conn.until("BYE", timeout=10)
        check(w.BYE_REASON[m["reason"]] == "SHUTDOWN", f"BYE {m} on SIGTERM")
    finally:
        code = svc.stop()
    check(code == 0, f"exit {code} after SIGTERM")
    check(not os.path.exists(svc.socket_path), "the socket file is left after SIGTERM")
    # The default socket's directory open to others is refused (a given --socket's is not ours
    # to judge, docs/service.md "One per user").
    loose_run = os.path.join(tmp, "loose")
    os.makedirs(os.path.join(loose_run, "glovekit"), mode=0o755)
    os.chmod(os.path.join(loose_run, "glovekit"), 0o755)
    p = run([glovekitd, "--foreground"], dict(env, XDG_RUNTIME_DIR=loose_run))
    check(p.returncode == 1 and "0700" in p.stderr,
          f"default socket in a 0755 directory: exit {p.returncode} {p.stderr}")
    # Without --foreground: returns 0 once listening (then stopped by its pid in the lock).
    sock2 = os.path.join(tmp, "run", "bg", "s.sock")
    os.makedirs(os.path.dirname(sock2), mode=0o700)
    try:
        # Read to EOF, as `$(glovekitd)` or a supervisor does: the daemon must not hold the pipes.
        p = run([glovekitd, "--socket", sock2], env, timeout=10)
    except subprocess.TimeoutExpired:
        if os.path.exists(sock2 + ".lock"):
            os.kill(int(open(sock2 + ".lock").read().split()[0]), signal.SIGTERM)
        fail("glovekitd without --foreground kept the caller's stdout/stderr open: a reader of "
             "its output waits for the daemon to exit")
    check(p.returncode == 0, f"daemonised glovekitd: exit {p.returncode} {p.stderr}")
    check(os.path.exists(sock2), "daemonised glovekitd returned before its socket exists")
    pid = int(open(sock2 + ".lock").read().split()[0])
    os.kill(pid, signal.SIGTERM)
    for _ in range(300):
        if not os.path.exists(sock2):
            break
        time.sleep(0.02)
    check(not os.path.exists(sock2), "the daemon left its socket after SIGTERM")
    # The systemd user unit.
    unit = open(os.path.join(SOURCE_DIR, "samples", "service", "glovekitd.service")).read()
    check("ExecStart=" in unit and "--foreground" in unit, "unit without a foreground ExecStart")
    print("ok: exit 2 / 1 / 0, token 0644 refused, socket 0600 in 0700, lock with pid, second "
          "instance refused, BYE SHUTDOWN, socket removed, daemon mode")


# ---- clients ------------------------------------------------------------------------------------
def case_clients(glovekitd, cli, tmp):
    env = dict(os.environ, GLOVEKIT_CONFIG_DIR=os.path.join(tmp, "config"),
               XDG_RUNTIME_DIR=os.path.join(tmp, "run"))
    os.makedirs(env["XDG_RUNTIME_DIR"], mode=0o700)
    sock = os.path.join(tmp, "run", "glovekit", "service.sock")
    # Absent: NOT_FOUND, where it looked and how to start one.
    p = run([cli, "stream", f"service://?socket={sock}", "--frames", "10", "--no-table"], env)
    check(p.returncode != 0 and sock in p.stderr and "glovekitd" in p.stderr,
          f"no service: exit {p.returncode}: {p.stderr}")
    absent = p.stderr.strip().splitlines()[-1]
    # auto:// without the service: the simulator.
    p = run([cli, "stream", "--frames", "10", "--no-table"], env)
    check(p.returncode == 0 and "using the GloveKit service" not in p.stderr,
          f"auto:// without a service: {p.returncode} {p.stderr}")
    svc = Service(glovekitd, tmp, extra=["--max-clients", "1"])
    try:
        p = run([cli, "list"], env)
        rows = [line.split()[0] for line in p.stdout.splitlines() if "://" in line]
        check(p.returncode == 0 and rows[:2] == ["service:///left", "service:///right"],
              f"glovekit list with the service: {p.stdout} {p.stderr}")
        p = run([cli, "list", "--json"], env)
        import json
        uris = [d["uri"] for d in json.loads(p.stdout)["devices"]]
        check(uris[:2] == ["service:///left", "service:///right"] and "sim://" in uris,
              f"glovekit list --json with the service: {uris}")
        p = run([cli, "stream", "--frames", "10", "--no-table"], env)
        check(p.returncode == 0 and "using the GloveKit service at service://?socket=" in
              p.stderr, f"auto:// with the service: {p.returncode} {p.stderr}")
        hold = Conn.unix(svc.socket_path)
        handshake(hold, wants=0)
        p = run([cli, "stream", f"service://?socket={sock}", "--frames", "10", "--no-table"],
                env)
        check(p.returncode != 0 and "FULL" in p.stderr, f"full service: {p.returncode} "
              f"{p.stderr}")
        full = p.stderr.strip().splitlines()[-1]
        # auto:// with the service full: the simulator, with a warning saying why.
        p = run([cli, "stream", "--frames", "10", "--no-table"], env)
        check(p.returncode == 0 and "FULL" in p.stderr and
              "using the GloveKit service" not in p.stderr,
              f"auto:// with the service full: {p.returncode} {p.stderr}")
        hold.close()
        # Restart: a streaming client waits through it and goes on.
        time.sleep(0.2)
        stream = subprocess.Popen([cli, "stream", f"service://?socket={sock}", "--frames",
                                   "400", "--no-table"], stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True, env=env)
        time.sleep(1.0)
        svc.stop()
        time.sleep(0.5)
        svc = Service(glovekitd, tmp, extra=["--max-clients", "1"])
        out, err = stream.communicate(timeout=30)
        check(stream.returncode == 0, f"stream through a restart: exit {stream.returncode}: "
              f"{err}")
        check("left: 400 frames" in out, f"stream through a restart: {out}")
        check("service closed the connection" in err, f"no word of the restart: {err}")
    finally:
        svc.stop()
    print(f"ok: absent: {absent!r}; full: {full!r}; list; auto://; restart")


class FakeService:
    """A Unix socket that plays a service: answers each connection with the given bytes (or
    nothing), then holds it open until stopped."""

    def __init__(self, path, answer):
        import threading
        self.listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.listener.bind(path)
        self.listener.listen(8)
        self.listener.settimeout(0.1)
        self.answer = answer
        self.held = []
        self.running = True
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        while self.running:
            try:
                c, _ = self.listener.accept()
            except socket.timeout:
                continue
            self.held.append(c)
            if self.answer:
                c.sendall(self.answer)

    def stop(self):
        self.running = False
        self.thread.join()
        for c in self.held:
            c.close()
        self.listener.close()


class FakeWelcomer:
    """A service written from the page: WELCOMEs every client, sends it `frames` FRAMEs of the
    left glove at 100 Hz, then falls silent; records every packet each connection sends."""

    def __init__(self, path, frames, replies=None):
        import threading
        self.replies = replies or {}  # op -> function(request_id) -> REPLY packet
        self.listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.listener.bind(path)
        self.listener.listen(8)
        self.listener.settimeout(0.1)
        self.frames = frames
        self.log = []  # (connection number, monotonic s, packet type)
        self.running = True
        self.threads = []
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        import threading
        n = 0
        while self.running:
            try:
                c, _ = self.listener.accept()
            except socket.timeout:
                continue
            n += 1
            t = threading.Thread(target=self.serve, args=(c, n), daemon=True)
            t.start()
            self.threads.append(t)

    def serve(self, c, n):
        stream = w.Stream()
        c.settimeout(0.05)
        sent = False
        while self.running:
            try:
                data = c.recv(65536)
            except socket.timeout:
                continue
            except OSError:
                break
            if not data:
                self.log.append((n, time.monotonic(), "EOF"))
                break
            for packet in stream.feed(data):
                self.log.append((n, time.monotonic(), w.TYPE_NAMES.get(packet[2], packet[2])))
                if packet[2] == w.REQUEST:
                    # Settings succeed without a payload; anything else is GK_ERROR_BAD_STATE
                    # (-8) with a message, which the client must take as the call's failure.
                    request_id, op = struct.unpack("<IH", packet[3:9])
                    if op in self.replies:
                        c.sendall(w.frame_packet(self.replies[op](request_id)))
                        continue
                    setting = op in (18, 20, 22, 24, 26)
                    reply = struct.pack("<BBBIHi", w.MAJOR, w.MINOR, w.REPLY, request_id, op,
                                        0 if setting else -8)
                    reply += w.wstr("" if setting else "not in this fake service", 512) + b"\x00"
                    c.sendall(w.frame_packet(reply))
                if packet[2] == w.HELLO and not sent:
                    sent = True
                    c.sendall(w.frame_packet(w.welcome(client_id=n)))
                    t0 = time.monotonic_ns()
                    for i in range(self.frames):
                        t = t0 + i * 10_000_000
                        c.sendall(w.frame_packet(w.frame(0, i + 1, 100 + i, 5_000_000 + i * 10_000,
                                                         t, t + 200_000)))
                    self.log.append((n, time.monotonic(), "SILENT"))  # from here: nothing
        c.close()

    def stop(self):
        self.running = False
        self.thread.join()
        for t in self.threads:
            t.join()
        self.listener.close()


def case_fake_service(glovekitd, cli, tmp):
    """The SDK's client against a service written from the page (WELCOME and FRAME encoded by
    svc_wire.py): it reads the frames, and keeps the keepalive of docs/transports.md."""
    env = dict(os.environ, GLOVEKIT_CONFIG_DIR=os.path.join(tmp, "config"))
    path = os.path.join(tmp, "fake.sock")
    fake = FakeWelcomer(path, frames=30)
    try:
        p = run([cli, "stream", f"service:///left?socket={path}", "--frames", "30",
                 "--no-table"], env)
        check(p.returncode == 0 and "left: 30 frames" in p.stdout,
              f"30 FRAMEs of the page's layout: exit {p.returncode}: {p.stdout} {p.stderr}")
        # keepalive_ms 900: a PING after 300 ms of silence, the connection dropped after 900 ms
        # without a PONG, then a new connection (a new HELLO).
        # The first run's connection may still log its EOF: count only the connections after.
        time.sleep(0.2)
        done_before = max(e[0] for e in fake.log)
        s = subprocess.Popen([cli, "stream", f"service:///left?socket={path}&keepalive_ms=900",
                              "--frames", "1000", "--no-table"], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=env)
        time.sleep(3.0)
        s.send_signal(signal.SIGTERM)
        s.communicate(timeout=15)
    finally:
        fake.stop()
    log = [e for e in fake.log if e[0] > done_before]
    check(log, "the keepalive run never connected")
    first = [e for e in log if e[0] == log[0][0]]
    check(first[0][2] == "HELLO", f"the client's first message: {first[0]}")
    silent = [e[1] for e in first if e[2] == "SILENT"]
    check(silent, f"the fake never welcomed the client: {log}")
    pings = [e for e in first if e[2] == "PING"]
    check(pings, f"no PING in 3 s of silence with keepalive_ms 900: {log}")
    ping_after = pings[0][1] - silent[0]
    check(0.25 < ping_after < 0.9, f"first PING {ping_after:.2f} s into the silence, not ~0.3 s")
    eof = [e for e in first if e[2] == "EOF"]
    check(eof, f"the client kept a silent connection for 3 s with keepalive_ms 900: {log}")
    drop_after = eof[0][1] - silent[0]
    check(0.7 < drop_after < 2.0, f"dropped {drop_after:.2f} s into the silence, not ~0.9 s")
    again = [e for e in log if e[0] != first[0][0] and e[2] == "HELLO"]
    check(again, f"no reconnection after the drop: {log}")
    print(f"ok: 30 FRAMEs of the page's layout read; PING {ping_after:.2f} s and drop "
          f"{drop_after:.2f} s into the silence (keepalive_ms 900), reconnected")


def case_hostile_replies(glovekitd, cli, tmp):
    """The C API over service:// against a service whose REPLYs decode but lie: a REPLY of
    another operation, a success without the result. Each must be GK_ERROR_PROTOCOL, never a
    value read from the wrong or a zeroed payload."""
    import ctypes
    lib = ctypes.CDLL(os.environ["GLOVEKIT_LIBRARY"])
    lib.gk_device_open.argtypes = [ctypes.POINTER(ctypes.c_void_p), ctypes.c_char_p]
    lib.gk_device_close.argtypes = [ctypes.c_void_p]
    lib.gk_device_get_angle_convention.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int)]
    lib.gk_device_get_joint_limit.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint32,
                                              ctypes.POINTER(ctypes.c_float),
                                              ctypes.POINTER(ctypes.c_float)]
    lib.gk_last_error_message.restype = ctypes.c_char_p
    GK_ERROR_PROTOCOL = -9
    lib.gk_init.argtypes = [ctypes.c_void_p]
    check(lib.gk_init(None) == 0, f"gk_init: {lib.gk_last_error_message()}")

    def reply(request_id, op, payload):
        p = struct.pack("<BBBIHi", w.MAJOR, w.MINOR, w.REPLY, request_id, op, 0) + w.wstr("", 512)
        return p + (b"\x01" + payload if payload is not None else b"\x00")
    path = os.path.join(tmp, "liar.sock")
    fake = FakeWelcomer(path, frames=0, replies={
        # GET_ANGLE_CONVENTION (23): success, has_payload 0.
        23: lambda rid: reply(rid, 23, None),
        # GET_JOINT_LIMIT (27): answered as GET_LIMIT_MODE (25) with its one-byte payload.
        27: lambda rid: reply(rid, 25, b"\x01"),
        # GET_LIMIT_MODE (25): the right answer, MEASURE (1): the fake is believed when right.
        25: lambda rid: reply(rid, 25, b"\x01")})
    dev = ctypes.c_void_p()
    try:
        r = lib.gk_device_open(ctypes.byref(dev), f"service://?socket={path}".encode())
        check(r == 0, f"gk_device_open of the fake: {r} {lib.gk_last_error_message()}")
        mode = ctypes.c_int(-1)
        lib.gk_device_get_limit_mode.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int)]
        r = lib.gk_device_get_limit_mode(dev, ctypes.byref(mode))
        check(r == 0 and mode.value == 1, f"GET_LIMIT_MODE answered right: {r} {mode.value}")
        convention = ctypes.c_int(7)
        r = lib.gk_device_get_angle_convention(dev, ctypes.byref(convention))
        msg = lib.gk_last_error_message().decode()
        check(r == GK_ERROR_PROTOCOL and convention.value == 7,
              f"a success without its result: {r} (convention {convention.value}): {msg}")
        lower, upper = ctypes.c_float(5.0), ctypes.c_float(5.0)
        r = lib.gk_device_get_joint_limit(dev, 0, 2, ctypes.byref(lower), ctypes.byref(upper))
        msg2 = lib.gk_last_error_message().decode()
        check(r == GK_ERROR_PROTOCOL and lower.value == 5.0 and upper.value == 5.0,
              f"a REPLY of GET_LIMIT_MODE to GET_JOINT_LIMIT: {r} ([{lower.value}, "
              f"{upper.value}]): {msg2}")
    finally:
        if dev:
            lib.gk_device_close(dev)
        lib.gk_shutdown()
        fake.stop()
    print(f"ok: GK_ERROR_PROTOCOL for a result-less success ({msg!r}) and for another "
          f"operation's REPLY ({msg2!r})")


def case_client_errors(glovekitd, cli, tmp):
    """docs/transports.md "Errors from gk_device_open()": what the CLI says for each."""
    env = dict(os.environ, GLOVEKIT_CONFIG_DIR=os.path.join(tmp, "config"),
               XDG_RUNTIME_DIR=os.path.join(tmp, "run"))
    os.makedirs(env["XDG_RUNTIME_DIR"], mode=0o700)
    seen = []

    def stream(uri, expect, code_name):
        p = run([cli, "stream", uri, "--frames", "5", "--no-table"], env, timeout=30)
        check(p.returncode != 0 and expect in p.stderr and code_name in p.stderr,
              f"{uri}: exit {p.returncode}, expected {code_name} and {expect!r}: {p.stderr}")
        seen.append(code_name)
        if os.environ.get("GK_SHOW"):
            print(p.stderr.strip().splitlines()[-1])
        return p.stderr
    # A service that never greets: GK_ERROR_TIMEOUT after timeout_ms.
    fake = os.path.join(tmp, "silent.sock")
    f = FakeService(fake, b"")
    try:
        t0 = time.monotonic()
        stream(f"service://?socket={fake}&timeout_ms=300", "", "GK_ERROR_TIMEOUT")
        check(time.monotonic() - t0 < 10, "the greeting's timeout_ms was not kept")
    finally:
        f.stop()
    # A newer service's REFUSED VERSION (major 2; REFUSED's layout is frozen in every major).
    fake = os.path.join(tmp, "major2.sock")
    text = "update your GloveKit"  # a text that names no version: the client names both
    f = FakeService(fake, w.frame_packet(bytes([2, 3, w.REFUSED, 1]) + w.wstr(text, 256)))
    try:
        err = stream(f"service://?socket={fake}", "VERSION", "GK_ERROR_VERSION_MISMATCH")
        check("2.3" in err and f"{w.MAJOR}.{w.MINOR}" in err,
              f"REFUSED VERSION: not both versions: {err}")
    finally:
        f.stop()
    # A peer that sends garbage: an error, no crash, no hang.
    fake = os.path.join(tmp, "garbage.sock")
    f = FakeService(fake, b"\x00" + bytes(range(1, 256)) * 40 + b"\x00")
    try:
        p = run([cli, "stream", f"service://?socket={fake}&timeout_ms=500", "--frames", "5",
                 "--no-table"], env, timeout=30)
        check(p.returncode in (1, 2) and "cannot open device" in p.stderr,
              f"garbage from the service: exit {p.returncode}: {p.stderr}")
    finally:
        f.stop()
    # Over TCP: a wrong token is PERMISSION_DENIED naming TOKEN, never the token's bytes.
    svc = Service(glovekitd, tmp, extra=["--listen", "127.0.0.1:0"])
    try:
        wrong = os.path.join(tmp, "wrong.token")
        with open(wrong, "w") as fh:
            fh.write("cd" * 32 + "\n")
        os.chmod(wrong, 0o600)
        real = open(os.path.join(tmp, "config", "service.token")).read().strip()
        err = stream(f"service://127.0.0.1:{svc.ports[0]}?token_file={wrong}", "TOKEN",
                     "GK_ERROR_PERMISSION_DENIED")
        check("cd" * 32 not in err and real not in err, "the client printed a token")
        # The right one (the default token file): it streams.
        p = run([cli, "stream", f"service://127.0.0.1:{svc.ports[0]}", "--frames", "20",
                 "--no-table"], env)
        check(p.returncode == 0 and "left: 20 frames" in p.stdout, f"TCP with the token: "
              f"{p.returncode} {p.stdout} {p.stderr}")
        # GLOVE that names no glove of the service.
        stream(f"service:///SIM-X-9999?socket={svc.socket_path}", "SIM-X-9999",
               "GK_ERROR_NOT_FOUND")
        # An unknown key, refused naming the keys allowed: docs/transports.md's table of keys,
        # the local ones for a local URI, the TCP ones for HOST:PORT.
        doc = open(os.path.join(SOURCE_DIR, "docs", "transports.md")).read()
        section = doc[doc.index("## service://"):doc.index("## ", doc.index("## service://") + 5)]
        keys = dict(re.findall(r"^\| `([a-z_]+)` \| [^|]* \| [^|]* \| ([^|]*) \|$", section,
                               re.M))
        for uri, only, other in ((f"service://?socket={svc.socket_path}&bogus=1", "local only",
                                  "TCP only"),
                                 (f"service://127.0.0.1:{svc.ports[0]}?bogus=1", "TCP only",
                                  "local only")):
            err = stream(uri, "bogus", "GK_ERROR_INVALID_ARGUMENT")
            allowed = set(re.search(r"allowed: ([a-z_, ]+)\)", err).group(1).split(", "))
            documented = {k for k, what in keys.items() if not what.startswith(other)}
            check(allowed == documented, f"{uri}: the client allows {sorted(allowed)}, "
                  f"docs/transports.md's table {sorted(documented)}")
    finally:
        svc.stop()
    print("ok: " + ", ".join(seen))


CASES = {"client_errors": case_client_errors, "hostile_replies": case_hostile_replies, "fake_service": case_fake_service, "unix": case_unix, "poses": case_poses, "ended": case_ended, "one_side": case_one_side, "requests": case_requests, "tcp": case_tcp, "refusals": case_refusals,
         "daemon": case_daemon, "clients": case_clients}


def main():
    glovekitd, cli, name = sys.argv[1], sys.argv[2], sys.argv[3]
    with tempfile.TemporaryDirectory(prefix="gk-svcdoc-") as tmp:
        CASES[name](glovekitd, cli, tmp)


if __name__ == "__main__":
    main()
