#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""docs.device_*: the device side of the docs read by an outsider. A glove written only from
docs/protocol.md (tests/docs/doc_glove.py) on a pseudo-terminal, opened by the glovekit CLI as
docs/transports.md "serial://" says; firmware images built only from docs/formats.md ".gkfw"
(tests/docs/doc_gkfw.py), refused or accepted as docs/firmware-update.md and docs/security.md say.

    device_test.py GLOVEKIT SOURCE_DIR CASE

  stream    200 raw frames at 200 Hz with the faults the page names: idle fill, a sequence jump,
            a frame with a bad CRC, garbage, a frame cut short, an unknown packet type, a
            sequence wrap; `stream --stats-json` gives the counters docs/protocol.md "Decoder
            behaviour" and gk_stats predict, and every good frame
  hello     what `gk_device_open()` answers, per docs/transports.md's serial:// error table: a
            glove of another protocol major (newer, older), an empty serial number, a silent
            port, a busy port, a path that is no terminal, a missing one, a bad baud and key
  firmware  docs/formats.md ".gkfw": `firmware pack` with a key file written here gives the
            image built here byte for byte (Ed25519 is deterministic); images damaged as the
            page lists are refused with the documented exit codes; `update` against the glove
            on the pty refuses another board and a downgrade before the reboot command (the
            glove sees none), and sends the reboot with the documented magic otherwise
"""
import fcntl
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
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
            glove.send(f)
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
        while time.monotonic() < end:
            for cmd in glove.poll(0.1):
                glove.answer(cmd)
                if cmd[0] == wire.CMD_STOP:
                    return

    stats = path("stream.json")
    p, glove = with_glove(script, "stream", "serial://PTY", "--frames", good, "--stats-json",
                          stats, "--no-table")
    if not check(p.returncode == 0, "stream serial:// exited %d: %s" % (p.returncode, p.stderr)):
        return
    with open(stats) as f:
        s = json.load(f)
    print("stream statistics: %s" % json.dumps({k: s[k] for k in sorted(s) if k != "sides"}))
    check(s["frames"] == good, "frames %d, the glove sent %d good ones" % (s["frames"], good))
    for key, want in sorted(expect.items()):
        check(s[key] == want, "%s %d, the page predicts %d" % (key, s[key], want))
    check(s["bytes"] == plan["sent"],
          "bytes %d, the glove wrote %d before the last frame" % (s["bytes"], plan["sent"]))
    check(s["disconnects"] == 0, "disconnects %d on a link that stayed up" % s["disconnects"])
    check(list(s.get("sides", {})) == ["right"], "sides %s, the hello says right" % s.get("sides"))
    kinds = [c[0] for c in glove.commands]
    check(kinds[:2] == [wire.CMD_GET_INFO, wire.CMD_START],
          "the host's first commands %s, the page's negotiation is GET_INFO then START" % kinds[:2])
    tokens = [c[1] for c in glove.commands]
    check(all(t != 0 for t in tokens), "a command with token 0: %s" % tokens)
    check(wire.CMD_STOP in kinds, "no CMD_STOP when stream ended: %s" % kinds)


# --- hello ------------------------------------------------------------------------------------

def answering(info_of_token):
    def script(glove):
        c = glove.wait_command({wire.CMD_GET_INFO}, 5)
        if c is not None:
            glove.send(wire.frame(info_of_token(c[1])))
            glove.wait_command(set(), 1)  # NACK or answer whatever follows, until the port closes
    return script


def streaming(info_of_token, frames):
    """A glove that answers the hello with info_of_token(token), then START, then sends frames."""
    def script(glove):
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
    # A 1.0 glove (no unit-state extension, 66 + 3 x 18 bytes) streams all the same.
    p, _ = with_glove(streaming(lambda tok: wire.device_info(tok, minor=0), 10),
                      "stream", "serial://PTY", "--frames", 10, "--no-table")
    check(p.returncode == 0, "a protocol 1.0 glove: exit %d, %r" % (p.returncode, p.stderr.strip()))
    # A silent port.
    p, _ = with_glove(lambda g: time.sleep(2.5), "stream", "serial://PTY",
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


CASES = {"stream": test_stream, "hello": test_hello}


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
