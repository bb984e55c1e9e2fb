#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""docs.device_*: the device side of the docs read by an outsider. A glove written only from
docs/protocol.md (tests/docs/doc_glove.py) on a pseudo-terminal, opened by the glovekit CLI as
docs/transports.md "serial://" says; firmware images built only from docs/formats.md ".gkfw"
(tests/docs/doc_gkfw.py), refused or accepted as docs/firmware-update.md and docs/security.md say.

    device_test.py GLOVEKIT SOURCE_DIR CASE

  stream    200 raw frames at 200 Hz with the faults the page names: idle fill, a sequence jump,
            a frame with a bad CRC, garbage, a frame cut short, an unknown packet type, a
            sequence wrap, a reboot's hello; `stream --stats-json` gives the counters
            docs/protocol.md "Decoder behaviour" and gk_stats predict, and every good frame;
            the port is raw 8N1 at the URI's rate
  values    the frames the C API hands out (through the Python binding) are the counts times
            DEVICE_INFO's scales, the AK8963's ASA applied and its axes mapped
            (docs/sensor-calibration.md), each unit at the segment DEVICE_INFO gives it, the
            status bits as unit flags
  compact   `?mode=compact`: CMD_SET_MODE compact before START, COMPACT_SAMPLES in Q14 give
            q_world_from_imu renormalised, no sensor data, the status bits as flags; a frame with
            a quaternion of norm 0.5 and one of 17 units are refused whole, the others used
  hello     what `gk_device_open()` answers, per docs/transports.md's serial:// error table: a
            glove of another protocol major (newer, older), an empty serial number, malformed
            hellos and hellos of ranges, scales or segments the library cannot read, a silent
            port, a busy port, a path that is no terminal, a missing one, a bad baud and key
  firmware  docs/formats.md ".gkfw": `firmware pack` with a key file written here gives the
            image built here byte for byte (Ed25519 is deterministic); images damaged as the
            page lists are refused with the documented exit codes; `firmware dfu` writes the
            payload at its address in the page's DfuSe layout; `update` against the glove
            on the pty refuses another board and a downgrade before the reboot command (the
            glove sees none), and sends the reboot with the documented magic otherwise
"""
import fcntl
import hashlib
import json
import math
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import termios
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import doc_gkfw as gkfw  # noqa: E402
import doc_glove as wire  # noqa: E402

GLOVEKIT = None
SOURCE = None
TMP = None
failures = []


def check(cond, message):
    if not cond:
        failures.append(message)
        print("FAIL: " + message)
    return cond


def path(name):
    return os.path.join(TMP, name)


def run(*args, timeout=60):
    env = dict(os.environ)
    env["GLOVEKIT_CONFIG_DIR"] = path("config")  # no calibration file of this machine is read
    env["GLOVEKIT_SERVICE_SOCKET"] = path("no-service.sock")
    return subprocess.run([GLOVEKIT] + [str(a) for a in args], capture_output=True, text=True,
                          timeout=timeout, env=env)


class GloveThread(threading.Thread):
    """Runs a script against the glove while the CLI runs in the foreground."""

    def __init__(self, glove, script):
        super().__init__(daemon=True)
        self.glove, self.script, self.error = glove, script, None

    def run(self):
        try:
            self.script(self.glove)
        except Exception as e:  # reported by the test, not lost in the thread
            self.error = "%s: %s" % (type(e).__name__, e)


def with_glove(script, *args, timeout=60):
    glove = wire.Glove()
    t = GloveThread(glove, script)
    t.start()
    try:
        p = run(*[a.replace("PTY", glove.path) if isinstance(a, str) else a for a in args],
                timeout=timeout)
    finally:
        glove.host_done = True
        t.join(10)
        glove.close()
    check(t.error is None, "the glove of %s: %s" % (" ".join(map(str, args)), t.error))
    return p, glove


# --- stream -----------------------------------------------------------------------------------

UNITS = 18
RATE_HZ = 200


def unit_values(seq):
    """Per unit counts that vary with seq, so a repeated or misread frame would show."""
    units = []
    for i in range(UNITS):
        a = (i * 100 - 900, -(seq % 1000), 2048)
        g = ((seq * 3) % 32767 - 16000, i, -i)
        m = (100 + i, -50, 200)
        units.append((a, g, m, 0))
    return units


def test_stream():
    good = 200
    first_seq = 0xFFFFFFFF - 30  # the wrap to 0 comes at the 31st frame: not a gap (the page)
    expect = {"crc_errors": 0, "framing_errors": 0, "bytes_skipped": 0, "gaps": 0,
              "frames_lost": 0}
    plan = {}

    def script(glove):
        c = glove.wait_command({wire.CMD_GET_INFO}, 5)
        if c is None:
            raise AssertionError("no CMD_GET_INFO within 5 s of the port's opening")
        glove.send(wire.frame(wire.device_info(c[1], rate_hz=RATE_HZ)))
        c = glove.wait_command({wire.CMD_START}, 5)
        if c is None:
            raise AssertionError("no CMD_START after the hello")
        glove.send(wire.frame(wire.ack(c[1], c[0])))
        # The port as the host set it (docs/transports.md "serial://"): raw, 8N1, no software
        # flow control, the URI's rate (a pty ignores it, but keeps it).
        plan["termios"] = termios.tcgetattr(glove.slave)
        seq, t_us, sent_good = first_seq, 1_000_000, 0
        start = time.monotonic()
        while sent_good < good:
            n = sent_good
            f = wire.frame(wire.raw_samples(seq, t_us, unit_values(seq)))
            if n == 20:
                glove.send(b"\x00\x00\x00")  # idle fill: empty frames, no error
            if n == 40:
                seq += 5  # five frames the device never sent: one gap of 5
                expect["gaps"] += 1
                expect["frames_lost"] += 5
                f = wire.frame(wire.raw_samples(seq, t_us, unit_values(seq)))
            if n == 60:
                # This frame's CRC fails: a data byte of the body changed (never to 0x00). Its
                # seq is lost, so the next good frame makes a gap of 1.
                bad = bytearray(f)
                bad[30] = bad[30] ^ 0x40 if bad[30] ^ 0x40 else 0x7F
                glove.send(bad)
                expect["crc_errors"] += 1
                expect["bytes_skipped"] += len(bad) - 2
                expect["gaps"] += 1
                expect["frames_lost"] += 1
                seq += 1
                f = wire.frame(wire.raw_samples(seq, t_us, unit_values(seq)))
            if n == 80:
                glove.send(b"\x00\x05\x01\x02\x00")  # not COBS: a code byte past the end
                expect["framing_errors"] += 1
                expect["bytes_skipped"] += 3
            if n == 100:
                # A packet type of a later minor (0x7E, valid CRC): handed out as UNKNOWN and
                # counted in unknown_types, which gk_stats adds to framing_errors.
                glove.send(wire.frame(bytes([wire.VERSION, 0x7E]) + b"later minor"))
                expect["framing_errors"] += 1
            if n == 120:
                # Cut short (a link drop): the frame's first 100 bytes without the trailing
                # delimiter. The next frame's leading one ends it, and that frame decodes.
                cut = f[:100]
                glove.send(cut)
                try:
                    data = wire.cobs_decode(cut[1:])
                    ok_cobs = len(data) >= 6
                except ValueError:
                    ok_cobs = False
                expect["crc_errors" if ok_cobs else "framing_errors"] += 1
                expect["bytes_skipped"] += len(cut) - 1
                expect["gaps"] += 1
                expect["frames_lost"] += 1
                seq += 1
                f = wire.frame(wire.raw_samples(seq, t_us, unit_values(seq)))
            if n == 170:
                # docs/security.md: a device time past 2^60 ns is refused as a framing error;
                # its seq arrived (no gap), the frame is not used.
                glove.send(wire.frame(wire.raw_samples(seq, 2 ** 60 // 1000 + 1, unit_values(seq))))
                expect["framing_errors"] += 1
                seq += 1
                f = wire.frame(wire.raw_samples(seq, t_us, unit_values(seq)))
            if n == 150:
                # The glove reboots on a link that stays up: its boot hello (token 0) and seq
                # from 0 again. "An unsolicited DEVICE_INFO ... resets sequence tracking, so a
                # reboot is not counted as a gap."
                glove.send(wire.frame(wire.device_info(0, rate_hz=RATE_HZ)))
                seq = 0
                f = wire.frame(wire.raw_samples(seq, t_us, unit_values(seq)))
            glove.send(f)
            plan["through_last_frame"] = glove.sent
            plan["last_seq"] = seq & 0xFFFFFFFF
            sent_good += 1
            seq += 1
            t_us += 1_000_000 // RATE_HZ
            # Paced like a glove (the data timeout is for a silent one, not for this test).
            wait = start + sent_good / RATE_HZ - time.monotonic()
            while wait > 0:
                for cmd in glove.poll(wait):
                    glove.answer(cmd)
                wait = start + sent_good / RATE_HZ - time.monotonic()
        plan["sent"] = glove.sent
        # Answer what comes after (STOP) until the port closes.
        end = time.monotonic() + 5
        while time.monotonic() < end and not glove.host_done:
            for cmd in glove.poll(0.1):
                glove.answer(cmd)
                if cmd[0] == wire.CMD_STOP:
                    return

    stats = path("stream.json")
    p, glove = with_glove(script, "stream", "serial://PTY?baud=460800", "--frames", good,
                          "--stats-json", stats, "--no-table")
    if not check(p.returncode == 0, "stream serial:// exited %d: %s" % (p.returncode, p.stderr)):
        return
    with open(stats) as f:
        s = json.load(f)
    print("stream statistics: %s" % json.dumps({k: s[k] for k in sorted(s) if k != "sides"}))
    check(s["frames"] == good, "frames %d, the glove sent %d good ones" % (s["frames"], good))
    for key, want in sorted(expect.items()):
        check(s[key] == want, "%s %d, the page predicts %d" % (key, s[key], want))
    # Every byte up to the last frame's delimiter was read; a reply the glove sent after it
    # (an ACK to a late command) may or may not have been.
    check(plan["through_last_frame"] <= s["bytes"] <= plan["sent"],
          "bytes %d, the glove wrote %d through the last frame and %d in all"
          % (s["bytes"], plan["through_last_frame"], plan["sent"]))
    check(s["disconnects"] == 0, "disconnects %d on a link that stayed up" % s["disconnects"])
    check(list(s.get("sides", {})) == ["right"], "sides %s, the hello says right" % s.get("sides"))
    iflag, _, cflag, lflag, ispeed, ospeed, _ = plan["termios"]
    check(cflag & termios.CSIZE == termios.CS8 and not cflag & (termios.PARENB | termios.CSTOPB)
          and not cflag & termios.CRTSCTS, "the port is not 8N1 without RTS/CTS: cflag 0x%x"
          % cflag)
    check(not iflag & (termios.IXON | termios.IXOFF | termios.ICRNL | termios.ISTRIP)
          and not lflag & (termios.ICANON | termios.ECHO | termios.ISIG),
          "the port is not raw: iflag 0x%x lflag 0x%x" % (iflag, lflag))
    check(ispeed == ospeed == termios.B460800, "the port's rate is not the URI's 460800 baud")
    kinds = [c[0] for c in glove.commands]
    check(kinds[:2] == [wire.CMD_GET_INFO, wire.CMD_START],
          "the host's first commands %s, the page's negotiation is GET_INFO then START" % kinds[:2])
    tokens = [c[1] for c in glove.commands]
    check(all(t != 0 for t in tokens), "a command with token 0: %s" % tokens)
    check(wire.CMD_STOP in kinds, "no CMD_STOP when stream ended: %s" % kinds)
    check(wire.CMD_TIME_SYNC not in kinds, "the host sent CMD_TIME_SYNC, which docs/protocol.md "
          "says the SDK does not: %s" % kinds)
    print("commands from the host: %s" % " ".join("0x%02X" % k for k in kinds))


# --- values -----------------------------------------------------------------------------------

# Unit i of the frames is body segment SEGMENT_OF_UNIT[i] (DEVICE_INFO's per-unit list, "in unit
# order"): a permutation, so a host that read the frames in segment order would be caught.
SEGMENT_OF_UNIT = [(5 * i + 3) % UNITS for i in range(UNITS)]
ASA = [(100 + 9 * i) % 256 for i in range(UNITS)]  # per unit, all three axes; 128 = no adjustment


def counts_of(seq, i):
    accel = (300 * i - 2500, 1000 - 50 * i + seq, 2048 - 3 * seq)
    gyro = (16 * i - 100, -164 + seq, 328)
    mag = (100 + 10 * i, -50 - seq, 300 - 7 * i)
    return accel, gyro, mag


def status_of(i):
    """A few units carry status bits (docs/protocol.md "Status bits")."""
    return {1: 0x01, 2: 0x02, 3: 0x04, 4: 0x08, 5: 0x20}.get(i, 0)


def test_values():
    import numpy as np  # Debian's python3-numpy (tests/docs/CMakeLists.txt runs /usr/bin/python3)
    sys.path.insert(0, os.path.join(SOURCE, "bindings", "python", "src"))
    import glovekit  # noqa: E402 - the binding over the C API, as a user program reads frames
    from glovekit import capi

    frames_sent = 60

    def info(token):
        p = bytearray(wire.device_info(token, rate_hz=RATE_HZ))
        for i in range(UNITS):
            p[2 + 66 + 3 * i] = SEGMENT_OF_UNIT[i]
            ext = 2 + 66 + 3 * UNITS + 7 + 5 * i
            p[ext:ext + 3] = bytes([ASA[i]] * 3)
        return bytes(p)

    def script(glove):
        c = glove.wait_command({wire.CMD_GET_INFO}, 5)
        glove.send(wire.frame(info(c[1])))
        c = glove.wait_command({wire.CMD_START}, 5)
        glove.send(wire.frame(wire.ack(c[1], c[0])))
        for seq in range(frames_sent):
            units = [counts_of(seq, i) + (status_of(i),) for i in range(UNITS)]
            glove.send(wire.frame(wire.raw_samples(seq, 5_000_000 + seq * 5000, units)))
            for cmd in glove.poll(1.0 / RATE_HZ):
                glove.answer(cmd)
        while not glove.host_done:
            for cmd in glove.poll(0.05):
                glove.answer(cmd)

    glove = wire.Glove()
    t = GloveThread(glove, script)
    t.start()
    os.environ["GLOVEKIT_CONFIG_DIR"] = path("config")
    try:
        with glovekit.open("serial://" + glove.path) as dev:
            store = dev.on_frame_records()
            dev.start()
            deadline = time.monotonic() + 10
            while len(store) < frames_sent and time.monotonic() < deadline:
                time.sleep(0.02)
            dev.stop()
            rec = store.records()
    finally:
        glove.host_done = True
        t.join(5)
        glove.close()
    check(t.error is None, "the glove: %s" % t.error)
    check(len(rec) == frames_sent, "%d frames of %d" % (len(rec), frames_sent))
    g = 9.80665
    worst = {"accel": 0.0, "gyro": 0.0, "mag": 0.0}
    flag = capi.UnitFlag
    for r in rec:
        seq = int(r["sequence"])
        check(int(r["device_time_us"]) == 5_000_000 + seq * 5000,
              "frame seq %d: device_time_us %d" % (seq, int(r["device_time_us"])))
        for i in range(UNITS):
            u = r["units"][SEGMENT_OF_UNIT[i]]
            accel, gyro, mag = counts_of(seq, i)
            want_a = np.array(accel) * wire.ACCEL_NG_PER_LSB * 1e-9 * g
            want_g = np.radians(np.array(gyro) * wire.GYRO_NDPS_PER_LSB * 1e-9)
            # ASA in the AK8963's own axes (AK8963 datasheet 8.3.11), then x <- y, y <- x, z <- -z.
            h = np.array(mag) * wire.MAG_NUT_PER_LSB * 1e-9 * ((ASA[i] - 128) * 0.5 / 128 + 1)
            want_m = np.array([h[1], h[0], -h[2]])
            worst["accel"] = max(worst["accel"], float(np.max(np.abs(u["accel_m_s2"] - want_a))))
            worst["gyro"] = max(worst["gyro"], float(np.max(np.abs(u["gyro_rad_s"] - want_g))))
            if status_of(i) & 0x2C:  # MAG_OVERFLOW, MAG_NOT_READY, UNIT_MISSING: no new field
                continue
            worst["mag"] = max(worst["mag"], float(np.max(np.abs(u["mag_uT"] - want_m))))
    print("largest difference from docs/protocol.md's counts x scale: accel %.2e m/s^2, gyro "
          "%.2e rad/s, mag %.2e uT over %d frames" % (worst["accel"], worst["gyro"], worst["mag"],
                                                      len(rec)))
    check(worst["accel"] < 1e-4, "accel_m_s2 differs from counts x accel_scale x g by %.3g"
          % worst["accel"])
    check(worst["gyro"] < 1e-6, "gyro_rad_s differs from counts x gyro_scale in rad by %.3g"
          % worst["gyro"])
    check(worst["mag"] < 1e-3, "mag_uT differs from the ASA-adjusted, axis-mapped counts by %.3g"
          % worst["mag"])
    last = rec[-1]
    for i, bit, name in ((1, flag.ACCEL_SATURATED, "ACCEL_SATURATED"),
                         (2, flag.GYRO_SATURATED, "GYRO_SATURATED"),
                         (3, flag.MAG_SATURATED, "MAG_OVERFLOW -> MAG_SATURATED"),
                         (4, flag.STALE, "MAG_NOT_READY -> STALE"),
                         (5, flag.MISSING, "UNIT_MISSING -> MISSING"),
                         (0, flag.UNCALIBRATED, "nominal scales -> UNCALIBRATED")):
        flags = int(last["units"][SEGMENT_OF_UNIT[i]]["flags"])
        check(flags & int(bit), "unit %d (segment %d): %s not set, flags 0x%x"
              % (i, SEGMENT_OF_UNIT[i], name, flags))
    clean = int(last["units"][SEGMENT_OF_UNIT[6]]["flags"])
    check(not clean & int(flag.ACCEL_SATURATED | flag.GYRO_SATURATED | flag.MAG_SATURATED |
                          flag.STALE | flag.MISSING),
          "unit 6 (status 0): flags 0x%x" % clean)


# --- compact ----------------------------------------------------------------------------------

def compact_q(seq, i):
    """Unit i turned by 7 i + seq/10 degrees about the axis (1, 2, 2)/3, w >= 0 as the page asks."""
    half = math.radians(7 * i + seq / 10) / 2
    return (math.cos(half), math.sin(half) / 3, 2 * math.sin(half) / 3, 2 * math.sin(half) / 3)


def test_compact():
    import numpy as np
    sys.path.insert(0, os.path.join(SOURCE, "bindings", "python", "src"))
    import glovekit  # noqa: E402
    from glovekit import capi

    frames_sent = 60
    bad_norm, bad_count = 15, 30  # frames the page says the engine refuses whole
    modes = []

    def script(glove):
        mode = 0
        c = glove.wait_command({wire.CMD_GET_INFO}, 5)
        glove.send(wire.frame(wire.device_info(c[1], rate_hz=RATE_HZ)))
        started = False
        seq = 0
        end = time.monotonic() + 10
        while time.monotonic() < end and not glove.host_done:
            for kind, token, body in glove.poll(1.0 / RATE_HZ):
                if kind == wire.CMD_SET_MODE:
                    mode = body[0]
                    modes.append(mode)
                    glove.send(wire.frame(wire.ack(token, kind)))
                elif kind == wire.CMD_START:
                    started = True
                    glove.send(wire.frame(wire.ack(token, kind)))
                else:
                    glove.answer((kind, token, body))
            if not started or seq >= frames_sent:
                continue
            if mode != 1:
                raise AssertionError("START before CMD_SET_MODE compact")
            units = [(compact_q(seq, i), 0) for i in range(UNITS)]
            units[2] = (compact_q(seq, 2), wire.STATUS_ORIENTATION_INVALID)
            units[3] = ((0.0, 0.0, 0.0, 0.0), wire.STATUS_UNIT_MISSING)
            if seq == bad_norm:
                units[9] = ((0.5, 0.0, 0.0, 0.0), 0)  # norm 0.5: no rotation
            if seq == bad_count:
                units = units[:UNITS - 1]
            glove.send(wire.frame(wire.compact_samples(seq, 1000 + seq * 5000, units)))
            seq += 1

    glove = wire.Glove()
    t = GloveThread(glove, script)
    t.start()
    os.environ["GLOVEKIT_CONFIG_DIR"] = path("config")
    try:
        with glovekit.open("serial://%s?mode=compact" % glove.path) as dev:
            store = dev.on_frame_records()
            dev.start()
            deadline = time.monotonic() + 10
            while len(store) < frames_sent - 2 and time.monotonic() < deadline:
                time.sleep(0.02)
            time.sleep(0.1)
            stats = dev.stats(capi.Side.RIGHT)
            dev.stop()
            rec = store.records()
    finally:
        glove.host_done = True
        t.join(5)
        glove.close()
    check(t.error is None, "the glove: %s" % t.error)
    check(modes == [1], "CMD_SET_MODE payloads %s, want one compact (1)" % modes)
    seqs = [int(r["sequence"]) for r in rec]
    want = [q for q in range(frames_sent) if q not in (bad_norm, bad_count)]
    check(seqs == want, "frames of seq %s, want all but %d and %d"
          % (seqs, bad_norm, bad_count))
    check(stats.framing_errors == 2 and stats.frames_lost == 0,
          "framing_errors %d (want 2: the two refused frames), frames_lost %d (want 0)"
          % (stats.framing_errors, stats.frames_lost))
    flag = capi.UnitFlag
    worst = 0.0
    for r in rec:
        seq = int(r["sequence"])
        for i in range(UNITS):
            u = r["units"][i]
            flags = int(u["flags"])
            check(flags & int(flag.NO_SENSOR_DATA) and not np.any(u["accel_m_s2"]),
                  "seq %d unit %d: flags 0x%x, accel %s" % (seq, i, flags, u["accel_m_s2"]))
            valid = bool(flags & int(flag.ORIENTATION_VALID))
            if i == 2 or i == 3:
                check(not valid, "seq %d unit %d: ORIENTATION_VALID on a unit with status 0x%02x"
                      % (seq, i, 0x40 if i == 2 else 0x20))
                if i == 3:
                    check(flags & int(flag.MISSING), "seq %d unit 3: UNIT_MISSING not MISSING"
                          % seq)
                continue
            check(valid, "seq %d unit %d: no ORIENTATION_VALID" % (seq, i))
            sent = np.array([round(c * wire.Q14_ONE) for c in compact_q(seq, i)]) / wire.Q14_ONE
            sent /= np.linalg.norm(sent)
            got = np.array(u["q_world_from_imu"], dtype=float)
            worst = max(worst, float(min(np.max(np.abs(got - sent)), np.max(np.abs(got + sent)))))
    print("compact: %d frames, q_world_from_imu within %.2e of the Q14 values renormalised"
          % (len(rec), worst))
    check(worst < 1e-6, "q_world_from_imu differs from the Q14 quaternion by %.3g" % worst)


# --- hello ------------------------------------------------------------------------------------

def answering(info_of_token):
    def script(glove):
        c = glove.wait_command({wire.CMD_GET_INFO}, 5)
        if c is not None:
            glove.send(wire.frame(info_of_token(c[1])))
            glove.wait_command(set(), 1)  # NACK or answer whatever follows, until the port closes
    return script


def streaming(info_of_token, frames):
    """A glove that answers the hello with info_of_token(token), then START, then sends frames
    (started=True: the hello was answered already)."""
    def script(glove, started=False):
        if not started:
            c = glove.wait_command({wire.CMD_GET_INFO}, 5)
            if c is None:
                return
            glove.send(wire.frame(info_of_token(c[1])))
        c = glove.wait_command({wire.CMD_START}, 5)
        if c is None:
            return
        glove.send(wire.frame(wire.ack(c[1], c[0])))
        for seq in range(frames):
            glove.send(wire.frame(wire.raw_samples(seq, 1000 + seq * 5000, unit_values(seq))))
            for cmd in glove.poll(0.005):
                glove.answer(cmd)
        glove.wait_command({wire.CMD_STOP}, 2)
    return script


def library_version():
    """The protocol version the docs say this library speaks (docs/protocol.md's first line)."""
    with open(os.path.join(SOURCE, "docs", "protocol.md")) as f:
        m = re.search(r"^Version (\d+)\.(\d+) ", f.read(), re.M)
    return "%s.%s" % (m.group(1), m.group(2))


def test_hello():
    ours = library_version()
    # A newer glove: the packet header's version byte 2 (docs/protocol.md "Versioning").
    t0 = time.monotonic()
    p, _ = with_glove(answering(lambda tok: wire.device_info(tok, major=2)),
                      "stream", "serial://PTY", "--frames", 1, "--no-table")
    took = time.monotonic() - t0
    want = "the glove speaks protocol 2, this library %s: update GloveKit" % ours
    check(p.returncode == 1 and want in p.stderr,
          "a protocol 2 glove: exit %d, stderr %r; docs/transports.md: %r"
          % (p.returncode, p.stderr.strip(), want))
    check(took < 1.9, "a protocol 2 glove is refused at its hello, not after the 2 s timeout "
          "(took %.2f s)" % took)
    # An older glove (major 0): "... update the glove's firmware".
    p, _ = with_glove(answering(lambda tok: wire.device_info(tok, major=0)),
                      "stream", "serial://PTY", "--frames", 1, "--no-table")
    check(p.returncode == 1 and "update the glove's firmware" in p.stderr,
          "a protocol 0 glove: exit %d, %r" % (p.returncode, p.stderr.strip()))
    # An empty serial number.
    p, _ = with_glove(answering(lambda tok: wire.device_info(tok, serial=b"")),
                      "stream", "serial://PTY", "--frames", 1, "--no-table")
    check(p.returncode == 1 and "reports no serial number" in p.stderr,
          "an empty serial: exit %d, %r" % (p.returncode, p.stderr.strip()))
    # Hellos a glove must not send (docs/protocol.md "DEVICE_INFO", docs/security.md "Bytes from
    # a glove"): refused at once with what is wrong, never read another way or waited out.
    def edited(change):
        def info(tok):
            p = bytearray(wire.device_info(tok))
            change(p)
            return bytes(p)
        return info

    def put(offset, fmt, value):
        return lambda p: struct.pack_into(fmt, p, 2 + offset, value)

    for what, info, says in (
            ("side 2", edited(put(36, "<B", 2)), "DEVICE_INFO is malformed"),
            ("19 units", edited(put(39, "<B", 19)), "DEVICE_INFO is malformed"),
            ("segment 18", edited(put(66, "<B", 18)), "DEVICE_INFO is malformed"),
            ("a control character in the serial", edited(put(13, "<B", 0x07)),
             "DEVICE_INFO is malformed"),
            ("a 1.2 hello cut inside its extension", lambda tok: wire.device_info(tok)[:-1],
             "DEVICE_INFO is malformed (GK_PROTO_ERR_TRUNCATED"),
            ("a gyro range of 300 deg/s", edited(put(44, "<H", 300)), "gyro range of +-300"),
            ("an accelerometer scale not its range's", edited(put(54, "<I", 244141)),
             "accelerometer scale of 244141"),
            ("units 0 and 1 both the upper arm", edited(put(66 + 3, "<B", 0)),
             "units 0 and 1 the same segment, upper_arm")):
        t0 = time.monotonic()
        p, _ = with_glove(answering(info), "stream", "serial://PTY", "--frames", 1, "--no-table")
        took = time.monotonic() - t0
        check(p.returncode == 1 and says in p.stderr and took < 1.9,
              "a hello with %s: exit %d after %.1f s, %r (want %r at once)"
              % (what, p.returncode, took, p.stderr.strip(), says))
    # A glove that says it stores a calibration blob (DEVICE_INFO flags bit 1) but cannot hand
    # over a usable one opens uncalibrated, and "the log and gk_calibration_info::message say
    # why" (docs/sensor-calibration.md): garbage, a NACK (docs/protocol.md "NACK reasons").
    def blob_glove(reply):
        def script(glove):
            c = glove.wait_command({wire.CMD_GET_INFO}, 5)
            info = bytearray(wire.device_info(c[1]))
            info[2 + 38] |= 0x02
            glove.send(wire.frame(bytes(info)))
            c = glove.wait_command({wire.CMD_READ_CALIB}, 5)
            offset, length = struct.unpack("<IH", c[2][:6])
            glove.send(wire.frame(reply(c[1], offset, length)))
            streaming(None, 5)(glove, started=True)
        return script

    garbage = bytes(range(64))
    for what, reply, says in (
            ("64 bytes of garbage",
             lambda tok, off, n: bytes([wire.VERSION, wire.CALIB_DATA]) +
             struct.pack("<HIIH", tok, off, 64, 64) + garbage,
             "the glove's calibration copy is not usable"),
            ("a NACK STORAGE_ERROR", lambda tok, off, n: wire.nack(tok, wire.CMD_READ_CALIB, 7),
             "refused CMD_READ_CALIB at offset 0: STORAGE_ERROR")):
        p, _ = with_glove(blob_glove(reply), "stream", "serial://PTY", "--frames", 5,
                          "--no-table")
        check(p.returncode == 0 and says in p.stderr and "nominal scales" in p.stderr,
              "a stored blob of %s: exit %d, %r (want it opened, uncalibrated, the log saying %r)"
              % (what, p.returncode, p.stderr.strip(), says))
    # A 1.0 glove (no unit-state extension, 66 + 3 x 18 bytes) streams all the same.
    p, _ = with_glove(streaming(lambda tok: wire.device_info(tok, minor=0), 10),
                      "stream", "serial://PTY", "--frames", 10, "--no-table")
    check(p.returncode == 0, "a protocol 1.0 glove: exit %d, %r" % (p.returncode, p.stderr.strip()))
    # A silent port.
    p, _ = with_glove(lambda g: g.poll(2.5), "stream", "serial://PTY",
                      "--frames", 1, "--no-table")
    check(p.returncode == 1 and "no device info within 2000 ms (is it a GloveKit glove?)"
          in p.stderr, "a silent port: exit %d, %r" % (p.returncode, p.stderr.strip()))
    # A port another program holds (docs/transports.md: an flock() that holds against others).
    glove = wire.Glove()
    holder = os.open(glove.path, os.O_RDWR | os.O_NOCTTY)
    fcntl.flock(holder, fcntl.LOCK_EX | fcntl.LOCK_NB)
    p = run("stream", "serial://" + glove.path, "--frames", 1, "--no-table")
    os.close(holder)
    glove.close()
    check(p.returncode == 1 and "is busy" in p.stderr,
          "a locked port: exit %d, %r" % (p.returncode, p.stderr.strip()))
    # The port held by a program that streams from it: TIOCEXCL, a second open is "busy".
    def streamer(glove):
        streaming(lambda tok: wire.device_info(tok, rate_hz=100), 150)(glove)
    glove = wire.Glove()
    t = GloveThread(glove, streamer)
    t.start()
    env = dict(os.environ, GLOVEKIT_CONFIG_DIR=path("config"),
               GLOVEKIT_SERVICE_SOCKET=path("no-service.sock"))
    first = subprocess.Popen([GLOVEKIT, "stream", "serial://" + glove.path, "--frames", "150",
                              "--no-table"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True, env=env)
    while not any(c[0] == wire.CMD_START for c in glove.commands) and first.poll() is None:
        time.sleep(0.02)
    p = run("stream", "serial://" + glove.path, "--frames", 1, "--no-table")
    first_err = first.communicate(timeout=30)[1]
    glove.host_done = True
    t.join(10)
    glove.close()
    check(p.returncode == 1 and "is busy" in p.stderr,
          "a second open of a streaming port: exit %d, %r" % (p.returncode, p.stderr.strip()))
    check(first.returncode == 0, "the first program, while another tried its port: exit %d, %r"
          % (first.returncode, first_err.strip()))
    # Not a terminal, missing, bad options.
    with open(path("plain"), "w") as f:
        f.write("x")
    p = run("stream", "serial://" + path("plain"), "--frames", 1, "--no-table")
    check(p.returncode != 0 and "is not a serial port (not a terminal device)" in p.stderr,
          "a plain file: exit %d, %r" % (p.returncode, p.stderr.strip()))
    p = run("stream", "serial://" + path("missing"), "--frames", 1, "--no-table")
    check(p.returncode == 1 and "serial port '%s' does not exist" % path("missing") in p.stderr,
          "a missing port: exit %d, %r" % (p.returncode, p.stderr.strip()))
    for query, words in (("baud=1234", ["1234", "921600"]), ("flow=xonxoff", ["rtscts"]),
                         ("speed=9600", ["speed", "baud"])):
        p = run("stream", "serial://%s?%s" % (path("missing"), query), "--frames", 1, "--no-table")
        check(p.returncode == 2 and all(w in p.stderr for w in words),
              "serial://...?%s: exit %d, %r (docs/cli.md: 2, naming %s)"
              % (query, p.returncode, p.stderr.strip(), words))


# --- firmware ---------------------------------------------------------------------------------

HARDWARE_ID = 0x444F4301  # the doc glove's DEVICE_INFO hardware_id
SEED = hashlib.sha256(b"docs.device_firmware signer").digest()
OTHER_SEED = hashlib.sha256(b"docs.device_firmware another signer").digest()


def write(name, data, mode=0o644):
    fd = os.open(path(name), os.O_WRONLY | os.O_CREAT | os.O_TRUNC, mode)
    with os.fdopen(fd, "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())
    return path(name)


def payload_of(n):
    """A flash image: a vector table (stack pointer, reset vector) and then counting bytes."""
    body = struct.pack("<II", 0x20020000, 0x08000189)
    return body + bytes((i * 7 + 3) & 0xFF for i in range(n - len(body)))


def glove_for_update(firmware, reboot_reply="ack"):
    """The doc glove as `firmware update` meets it: the hello, then CMD_REBOOT_BOOTLOADER with the
    page's magic, ACKed (then the glove is gone: it "reboots") or NACKed UNSUPPORTED."""
    def script(glove):
        end = time.monotonic() + 8
        while time.monotonic() < end and not glove.host_done:
            for kind, token, body in glove.poll(0.05):
                if kind == wire.CMD_GET_INFO:
                    glove.send(wire.frame(wire.device_info(token, firmware=firmware)))
                elif kind == wire.CMD_REBOOT_BOOTLOADER:
                    magic = struct.unpack("<I", body[:4])[0]
                    if magic != wire.REBOOT_MAGIC:
                        glove.send(wire.frame(wire.nack(token, kind, wire.NACK_BAD_ARGUMENT)))
                    elif reboot_reply == "ack":
                        glove.send(wire.frame(wire.ack(token, kind)))
                        time.sleep(0.2)
                        return
                    elif reboot_reply == "nack":
                        glove.send(wire.frame(wire.nack(token, kind, wire.NACK_UNSUPPORTED)))
                else:
                    glove.answer((kind, token, body))
    return script


def test_firmware():
    pub = write("key.pub", gkfw.public_key_text(SEED))
    key = write("key", gkfw.secret_key_text(SEED), 0o600)
    other_pub = write("other.pub", gkfw.public_key_text(OTHER_SEED))
    payload = payload_of(5000)
    version = gkfw.make_version(1, 5, 0)
    good = gkfw.image(payload, HARDWARE_ID, version, SEED)
    write("good.gkfw", good)
    write("fw.bin", payload)

    # pack with the key written here gives the image built here, byte for byte.
    p = run("firmware", "pack", path("fw.bin"), "--version", "1.5.0", "--hardware",
            "0x%08X" % HARDWARE_ID, "--key", key, "--out", path("packed.gkfw"))
    if check(p.returncode == 0, "pack with a key file written from the doc: exit %d, %r"
             % (p.returncode, p.stderr.strip())):
        with open(path("packed.gkfw"), "rb") as f:
            packed = f.read()
        first = next((i for i in range(min(len(packed), len(good))) if packed[i] != good[i]),
                     None)
        check(packed == good, "pack's image differs from docs/formats.md's: %d vs %d bytes, "
              "first difference at offset %s" % (len(packed), len(good), first))

    p = run("firmware", "verify", path("good.gkfw"), "--pubkey", pub)
    check(p.returncode == 0, "verify of an image built from the doc: exit %d, %r"
          % (p.returncode, p.stderr.strip()))
    p = run("firmware", "verify", path("good.gkfw"), "--pubkey", other_pub)
    check(p.returncode == 3, "verify with another key: exit %d (want 3), %r"
          % (p.returncode, p.stderr.strip()))
    p = run("firmware", "verify", path("good.gkfw"))
    check(p.returncode == 3, "verify against the vendor key of an image it did not sign: exit %d"
          % p.returncode)

    # Every rule of the header, broken alone: the image is signed again, so only that rule can
    # refuse it (docs/formats.md "Checks, in this order": malformed, exit 3).
    def field(offset, fmt, value):
        b = bytearray(good[:-64])
        struct.pack_into(fmt, b, offset, value)
        return gkfw.resign(bytes(b), SEED)

    last = 0x080C0000 - len(payload)
    broken = {
        "magic": field(0, "<B", 0x48),
        "format version 2": field(8, "<H", 2),
        "header size 129": field(10, "<H", 129),
        "flags 1": field(28, "<I", 1),
        "a reserved byte": field(100, "<B", 1),
        "version 1.256.0": field(16, "<I", gkfw.make_version(1, 256, 0)),
        "version 256.0.0": field(16, "<I", gkfw.make_version(256, 0, 0)),
        "an unaligned address": field(20, "<I", 0x08000002),
        "an address below flash": field(20, "<I", 0x07FFF000),
        "a payload into sector 10": field(20, "<I", last + 4),
        "payload length 0": gkfw.image(b"", HARDWARE_ID, version, SEED),
        "a length past the file": field(24, "<I", len(payload) + 4),
        "truncated": good[:-1],
        "bytes after the signature": good + b"\x00",
        "an altered payload": good[:200] + bytes([good[200] ^ 1]) + good[201:],
        "an altered header (hardware id)": good[:12] + b"\x02" + good[13:],
        "an altered signature": good[:-1] + bytes([good[-1] ^ 1]),
    }
    for what, data in broken.items():
        p = run("firmware", "verify", write("broken.gkfw", data), "--pubkey", pub)
        check(p.returncode == 3, "verify of an image with %s: exit %d (want 3), %r"
              % (what, p.returncode, p.stderr.strip()))
        for words in (("truncated", "truncated"), ("bytes after the signature",
                                                  "bytes after the signature")):
            if what == words[0]:
                check(words[1] in p.stderr, "%s: the message %r lacks %r"
                      % (what, p.stderr.strip(), words[1]))
    # .dfu (docs/formats.md ".dfu files"): the payload at the load address, read by a DfuSe
    # reader written from that paragraph; only verified images are converted.
    at = 0x08004000
    shifted = write("shifted.gkfw", gkfw.image(payload, HARDWARE_ID, version, SEED,
                                               load_address=at))
    p = run("firmware", "dfu", shifted, "--out", path("fw.dfu"), "--pubkey", pub)
    if check(p.returncode == 0, "firmware dfu: exit %d, %r" % (p.returncode, p.stderr.strip())):
        with open(path("fw.dfu"), "rb") as f:
            try:
                address, body = gkfw.read_dfuse(f.read())
                check(address == at and body == payload, "the .dfu element is at 0x%08X with %d "
                      "bytes, the image's payload at 0x%08X with %d" % (address, len(body), at,
                                                                       len(payload)))
            except ValueError as e:
                check(False, "the .dfu file is not docs/formats.md's: %s" % e)
    p = run("firmware", "dfu", shifted, "--out", path("other.dfu"), "--pubkey", other_pub)
    check(p.returncode == 3 and not os.path.exists(path("other.dfu")),
          "firmware dfu of an image of another key: exit %d (want 3)" % p.returncode)
    # The largest image: the whole image area.
    big = gkfw.image(payload_of(786432), HARDWARE_ID, version, SEED)
    p = run("firmware", "verify", write("big.gkfw", big), "--pubkey", pub)
    check(p.returncode == 0, "verify of a 786432-byte payload (the image area): exit %d, %r"
          % (p.returncode, p.stderr.strip()))
    p = run("firmware", "verify", write("huge.gkfw", big + bytes(1)), "--pubkey", pub)
    check(p.returncode == 3, "verify of a 786625-byte file: exit %d (want 3)" % p.returncode)
    os.mkfifo(path("fifo.gkfw"))
    p = run("firmware", "verify", path("fifo.gkfw"), "--pubkey", pub, timeout=10)
    check(p.returncode == 2 and "not a regular file" in p.stderr,
          "verify of a FIFO: exit %d (want 2), %r" % (p.returncode, p.stderr.strip()))

    # update: every refusal before the reboot command; the glove sees no CMD_REBOOT_BOOTLOADER.
    def update(image_version, glove_firmware, *extra, reboot_reply="ack"):
        name = write("up.gkfw", gkfw.image(payload, HARDWARE_ID, gkfw.make_version(*image_version),
                                          SEED))
        p, glove = with_glove(glove_for_update(glove_firmware, reboot_reply), "firmware", "update",
                              name, "--device", "serial://PTY", "--pubkey", pub, "--wait", "0.3",
                              *extra)
        reboots = [c for c in glove.commands if c[0] == wire.CMD_REBOOT_BOOTLOADER]
        return p, reboots

    for image_v, glove_v, extra, want, why in (
            ((0, 1, 4095), (0, 1, 4096), (), 4, "0.1.4095 on a glove of 0.1.4096 (a downgrade)"),
            ((0, 1, 5), (0, 1, 4096), (), 4, "0.1.5 on a glove of 0.1.4096 (a downgrade)"),
            ((1, 4, 1), (1, 4, 2), (), 4, "1.4.1 on a glove of 1.4.2 (a downgrade)"),
            ((0, 2, 0), (0, 1, 4096), (), 6, "0.2.0 on a glove of 0.1.4096"),
            ((1, 4, 2), (1, 4, 2), (), 6, "1.4.2 again (the same version may be reinstalled)"),
            ((1, 4, 1), (1, 4, 2), ("--allow-downgrade",), 6, "1.4.1 with --allow-downgrade")):
        p, reboots = update(image_v, glove_v, *extra)
        check(p.returncode == want, "update %s: exit %d (want %d), %r"
              % (why, p.returncode, want, p.stderr.strip()))
        if want == 4:
            check(not reboots and "nothing on the device was changed" in p.stderr,
                  "update %s: refused after the reboot command, or without saying nothing was "
                  "changed: %r" % (why, p.stderr.strip()))
        else:
            magic = [struct.unpack("<I", c[2][:4])[0] for c in reboots]
            check(magic == [wire.REBOOT_MAGIC], "update %s: CMD_REBOOT_BOOTLOADER magics %s"
                  % (why, ["0x%08X" % m for m in magic]))
            # docs/firmware-update.md "If an update is interrupted": ACKed, no DfuSe device.
            check(all(w in p.stderr for w in ("acknowledged the reboot",
                                              "nothing was erased or written",
                                              "--device dfu:// --hardware 0x%08X" % HARDWARE_ID)),
                  "update %s, ACKed, no bootloader: %r" % (why, p.stderr.strip()))
    p, reboots = update((1, 5, 0), (1, 4, 2), reboot_reply="nack")
    check(p.returncode == 5, "update of a glove that NACKs the reboot: exit %d (want 5), %r"
          % (p.returncode, p.stderr.strip()))
    # "no answer within 2 s ends the update, still with nothing touched".
    t0 = time.monotonic()
    p, reboots = update((1, 5, 0), (1, 4, 2), reboot_reply="silent")
    took = time.monotonic() - t0
    check(p.returncode == 5 and len(reboots) >= 1 and 1.5 < took < 6 and all(
        w in p.stderr for w in ("did not acknowledge CMD_REBOOT_BOOTLOADER", "nothing was erased")),
        "update of a glove that does not answer the reboot: exit %d after %.1f s, %r"
        % (p.returncode, took, p.stderr.strip()))
    # Another board: an image for 0x444F4302.
    other = write("other.gkfw", gkfw.image(payload, HARDWARE_ID + 1, version, SEED))
    p, glove = with_glove(glove_for_update((1, 4, 2)), "firmware", "update", other, "--device",
                          "serial://PTY", "--pubkey", pub, "--wait", "0.3")
    check(p.returncode == 4 and not [c for c in glove.commands
                                     if c[0] == wire.CMD_REBOOT_BOOTLOADER],
          "update of another board's image: exit %d (want 4), %r" % (p.returncode,
                                                                     p.stderr.strip()))
    # A bad image is refused before the glove is opened at all (step 1).
    p, glove = with_glove(glove_for_update((1, 4, 2)), "firmware", "update", path("good.gkfw"),
                          "--device", "serial://PTY", "--pubkey", other_pub, "--wait", "0.3")
    check(p.returncode == 3 and not glove.commands and "nothing on the device was changed"
          in p.stderr,
          "update of an image of another key: exit %d (want 3), commands to the glove %s"
          % (p.returncode, [hex(c[0]) for c in glove.commands]))
    # The simulated glove (docs/firmware-update.md "Testing without hardware"): hardware id
    # 0x53494D01, firmware 0.1.0, NACKs the reboot.
    sim = write("sim.gkfw", gkfw.image(payload, 0x53494D01, gkfw.make_version(0, 1, 0), SEED))
    p = run("firmware", "update", sim, "--device", "sim://?side=right", "--pubkey", pub)
    check(p.returncode == 5, "update of the simulated glove: exit %d (want 5), %r"
          % (p.returncode, p.stderr.strip()))
    # dfu://: the hardware id must be given and equal.
    p = run("firmware", "update", path("good.gkfw"), "--device", "dfu://", "--pubkey", pub)
    check(p.returncode == 4, "update --device dfu:// without --hardware: exit %d (want 4)"
          % p.returncode)
    p = run("firmware", "update", path("good.gkfw"), "--device", "dfu://", "--pubkey", pub,
            "--hardware", "0x%X" % (HARDWARE_ID + 1))
    check(p.returncode == 4, "update --device dfu:// with another --hardware: exit %d (want 4)"
          % p.returncode)
    p = run("firmware", "update", path("good.gkfw"), "--device", "dfu://", "--pubkey", pub,
            "--hardware", str(HARDWARE_ID))
    check(p.returncode == 6, "update --device dfu:// --hardware %d (decimal) on a machine without "
          "USB: exit %d (want 6), %r" % (HARDWARE_ID, p.returncode, p.stderr.strip()))


CASES = {"stream": test_stream, "values": test_values, "compact": test_compact, "hello": test_hello,
         "firmware": test_firmware}


def main():
    global GLOVEKIT, SOURCE, TMP
    if len(sys.argv) != 4 or sys.argv[3] not in CASES:
        sys.exit("usage: device_test.py GLOVEKIT SOURCE_DIR {%s}" % "|".join(sorted(CASES)))
    GLOVEKIT, SOURCE = sys.argv[1], sys.argv[2]
    TMP = tempfile.mkdtemp(prefix="gk-docs-device-")
    os.makedirs(path("config"))
    try:
        CASES[sys.argv[3]]()
    finally:
        shutil.rmtree(TMP, ignore_errors=True)
    if failures:
        print("%d failure(s)" % len(failures))
        sys.exit(1)
    print("ok")


if __name__ == "__main__":
    main()
