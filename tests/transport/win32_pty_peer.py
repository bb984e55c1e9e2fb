#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The Linux end of a COM port that wine maps to a pty (scripts/test-windows.sh).

Opens a pty pair, links WINEPREFIX/dosdevices/<com> to its slave, prints the slave's path and
then serves the master until killed or hung up:
  echo            every byte read is written back (tests/transport/serial_win32_test.cpp);
  wire FILE RATE  FILE's bytes are written at RATE bytes/s, in 64-byte slices, and whatever the
                  program writes is read and dropped (the simulated glove's recorded wire bytes,
                  for `glovekit stream serial://COMn` under wine).
In echo mode the 8 bytes FF 'HANGUP' LF make the peer close the master at once: the slave end
then sees what a pulled USB adapter or a dropped Bluetooth link looks like to a tty.
"""
import os
import pty
import select
import sys
import time
import tty

HANGUP = b"\xffHANGUP\n"


def main() -> int:
    if len(sys.argv) < 4:
        print("usage: win32_pty_peer.py WINEPREFIX COMn echo | wire FILE RATE", file=sys.stderr)
        return 2
    prefix, com, mode = sys.argv[1], sys.argv[2].lower(), sys.argv[3]
    master, slave = pty.openpty()
    slave_path = os.ttyname(slave)
    tty.setraw(slave)  # no echo, no line discipline: the Windows program sets 8N1 itself
    link = os.path.join(prefix, "dosdevices", com)
    if os.path.lexists(link):
        os.unlink(link)
    os.symlink(slave_path, link)
    # The slave stays open here too, so that the pty lives between the test program's opens.
    print(slave_path, flush=True)
    try:
        if mode == "echo":
            return echo(master)
        if mode == "wire":
            return wire(master, sys.argv[4], float(sys.argv[5]))
        print(f"win32_pty_peer.py: unknown mode {mode}", file=sys.stderr)
        return 2
    finally:
        if os.path.lexists(link):
            os.unlink(link)


def echo(master: int) -> int:
    tail = b""
    while True:
        select.select([master], [], [])
        try:
            data = os.read(master, 4096)
        except OSError:
            return 0
        seen = tail + data
        if HANGUP in seen:
            os.close(master)
            # Keep running a moment so that the slave's reader sees the hang-up, not our exit.
            time.sleep(3)
            return 0
        tail = seen[-len(HANGUP):]
        os.write(master, data)


def wire(master: int, path: str, rate: float) -> int:
    with open(path, "rb") as f:
        data = f.read()
    start = time.monotonic()
    sent = 0
    while sent < len(data):
        due = start + (sent + 64) / rate
        while True:
            left = due - time.monotonic()
            r, _, _ = select.select([master], [], [], max(left, 0))
            if r:
                try:
                    os.read(master, 4096)  # host commands: nobody answers them
                except OSError:
                    return 0
            if left <= 0:
                break
        os.write(master, data[sent:sent + 64])
        sent += 64
    # Then stay, reading and dropping, until killed.
    while True:
        select.select([master], [], [])
        try:
            os.read(master, 4096)
        except OSError:
            return 0


if __name__ == "__main__":
    sys.exit(main())
