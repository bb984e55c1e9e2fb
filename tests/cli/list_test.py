#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""glovekit list end to end: the table, --json, the message when only the simulator is found,
and a serial port that answers the hello (a pty whose master replies with the simulated glove's
DEVICE_INFO frame, as `glovekit sim --wire` wrote it: the SDK's own encoder, no second one here).

Usage: list_test.py GLOVEKIT_BINARY TEST_NAME
"""
import json
import os
import select
import subprocess
import sys
import tempfile
import threading

from cli_common import check, runner

GLOVEKIT = sys.argv[1]
TEST = sys.argv[2]
TMP = tempfile.mkdtemp(prefix="gk_list_")

run = runner(GLOVEKIT, timeout=60)


def table_rows(stdout):
    lines = [line for line in stdout.splitlines() if line.strip()]
    check(lines and lines[0].split() == ["URI", "NAME", "SERIAL"], "table header: " + stdout)
    return lines[1:]


def hello_frame():
    """The first frame of the simulated right glove's byte stream: its DEVICE_INFO (token 0)."""
    wire = os.path.join(TMP, "right.wire")
    run("sim", "--side", "right", "--duration", "0.1", "--seed", "7", "--wire", wire)
    data = open(wire, "rb").read()
    check(data[:1] == b"\x00", "the wire starts with a delimiter")
    end = data.index(b"\x00", 1)
    return data[:end + 1]


class HelloPeer:
    """A pty whose master answers every chunk it receives with the hello frame."""

    def __init__(self, reply):
        self.master, self.slave = os.openpty()
        self.path = os.ttyname(self.slave)
        self.reply = reply
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        while not self.stop.is_set():
            ready, _, _ = select.select([self.master], [], [], 0.05)
            if not ready:
                continue
            try:
                if os.read(self.master, 4096):
                    os.write(self.master, self.reply)
            except OSError:
                pass

    def close(self):
        self.stop.set()
        self.thread.join()
        os.close(self.master)
        os.close(self.slave)


def test_only_simulator():
    # A port that does not exist: probed, skipped, never an error.
    os.environ["GLOVEKIT_SERIAL_PORTS"] = os.path.join(TMP, "no-such-tty")
    p = run("list")
    rows = table_rows(p.stdout)
    check(any(r.startswith("sim://") for r in rows), "sim:// listed: " + p.stdout)
    check(not any(r.startswith("serial://") for r in rows), "no serial port listed: " + p.stdout)
    if all(r.startswith("sim://") for r in rows):  # a machine without any glove attached
        check("No glove found, only the simulator" in p.stderr, "the message: " + p.stderr)
        check("GLOVEKIT_SERIAL_PORTS" in p.stderr, "the hint: " + p.stderr)
    p = run("list", "--json")
    devices = json.loads(p.stdout)["devices"]
    check({"uri": "sim://", "name": "GloveKit simulated gloves (both sides)", "serial": "SIM"}
          in devices, "sim:// in the JSON: " + p.stdout)


def test_serial_glove():
    peer = HelloPeer(hello_frame())
    silent_master, silent_slave = os.openpty()
    try:
        os.environ["GLOVEKIT_SERIAL_PORTS"] = ":".join([peer.path, os.ttyname(silent_slave)])
        p = run("list")
        rows = table_rows(p.stdout)
        uri = f"serial://{peer.path}?baud=115200"
        mine = [r for r in rows if r.startswith(uri + " ")]
        check(len(mine) == 1, f"{uri} listed once: " + p.stdout)
        check("GloveKit glove (right), firmware 0.1.0" in mine[0], mine[0])
        check(mine[0].split()[-1] == "SIM-R-0007", "serial from the hello: " + mine[0])
        check(not any(os.ttyname(silent_slave) in r for r in rows), "silent port not listed")
        check(rows[-1].startswith("sim://"), "the simulator last: " + p.stdout)
        check("No glove found" not in p.stderr, "no 'only the simulator' message: " + p.stderr)
        p = run("list", "--json")
        devices = json.loads(p.stdout)["devices"]
        check({"uri": uri, "name": "GloveKit glove (right), firmware 0.1.0",
               "serial": "SIM-R-0007"} in devices, "the glove in the JSON: " + p.stdout)
    finally:
        peer.close()
        os.close(silent_master)
        os.close(silent_slave)


def test_list_bad_arguments():
    p = run("list", "--bogus", expect=2)
    check("--bogus" in p.stderr, p.stderr)
    p = run("list", "extra", expect=2)
    check("extra" in p.stderr, p.stderr)


TESTS = {
    "only_simulator": test_only_simulator,
    "serial_glove": test_serial_glove,
    "bad_arguments": test_list_bad_arguments,
}
TESTS[TEST]()
print("ok")
