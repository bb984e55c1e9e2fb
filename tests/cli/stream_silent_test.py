#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""glovekit stream --frames N against a glove that falls silent (issue 18 item 6): a pty whose
master answers every command with the simulated glove's hello (so GET_INFO and START are answered)
and never sends a frame. Before, the command waited for ever; now the engine reports the link
DISCONNECTED after its data timeout (2 s), and the command ends after 10 s without a frame with
exit status 1, saying so, and the final statistics.

Usage: stream_silent_test.py GLOVEKIT_BINARY
"""
import os
import select
import subprocess
import sys
import tempfile
import threading
import time

from cli_common import check, runner

GLOVEKIT = sys.argv[1]
TMP = tempfile.mkdtemp(prefix="gk_stream_silent_")
run = runner(GLOVEKIT, timeout=60)


def hello_frame():
    """The simulated right glove's DEVICE_INFO frame, as `glovekit sim --wire` writes it."""
    wire = os.path.join(TMP, "right.wire")
    run("sim", "--side", "right", "--duration", "0.1", "--seed", "7", "--wire", wire)
    data = open(wire, "rb").read()
    end = data.index(b"\x00", 1)
    return data[:end + 1]


def main():
    reply = hello_frame()
    master, slave = os.openpty()
    path = os.ttyname(slave)
    stop = threading.Event()

    def answer():
        while not stop.is_set():
            ready, _, _ = select.select([master], [], [], 0.05)
            if ready:
                try:
                    if os.read(master, 4096):
                        os.write(master, reply)
                except OSError:
                    pass

    peer = threading.Thread(target=answer, daemon=True)
    peer.start()
    try:
        t0 = time.monotonic()
        p = subprocess.run([GLOVEKIT, "stream", f"serial://{path}?baud=115200", "--frames", "5",
                            "--no-table"], capture_output=True, text=True, timeout=40)
        took = time.monotonic() - t0
        print(f"[figure] stream --frames 5 on a silent glove ended after {took:.1f} s, "
              f"exit {p.returncode}")
        check(p.returncode == 1, f"exit {p.returncode}, expected 1\nstderr: {p.stderr}")
        check("link GK_LINK_STATE_DISCONNECTED" in p.stderr, "the data timeout reported: " + p.stderr)
        check("no frame for 10 s" in p.stderr, "why it ended: " + p.stderr)
        check("stopping after 0 of 5 frames" in p.stderr, p.stderr)
        check("final statistics" in p.stdout, "the statistics: " + p.stdout)
        check(10 <= took < 30, f"took {took:.1f} s")
    finally:
        stop.set()
        peer.join()
        os.close(master)
        os.close(slave)


main()
print("ok")
