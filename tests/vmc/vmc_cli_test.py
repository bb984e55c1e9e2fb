#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""`glovekit stream --vmc` end to end (docs/vmc.md "How it is tested").

    vmc_cli_test.py GLOVEKIT cli_oscdump OSCDUMP   every bone name printed by liblo's oscdump
    vmc_cli_test.py GLOVEKIT bad_targets [...]     each bad --vmc refused with its reason, exit 2
"""
import os
import re
import socket
import subprocess
import sys
import tempfile
import time

SIDES = ("Left", "Right")
BONES = ["UpperArm", "LowerArm", "Hand"] + [
    f + j for f in ("Thumb", "Index", "Middle", "Ring", "Little")
    for j in ("Proximal", "Intermediate", "Distal")]


def fail(what):
    sys.exit("FAILED: " + what)


def free_udp_port():
    """A UDP port nobody uses now (the kernel's choice; oscdump needs a number)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run_glovekit(glovekit, args, config_dir, timeout=120):
    env = dict(os.environ, GLOVEKIT_CONFIG_DIR=config_dir)
    return subprocess.run([glovekit, *args], capture_output=True, text=True, timeout=timeout,
                          env=env)


def cli_oscdump(glovekit, oscdump):
    with tempfile.TemporaryDirectory() as tmp:
        port = free_udp_port()
        dump_path = os.path.join(tmp, "dump.txt")
        with open(dump_path, "w") as dump_file:
            # -L: line-buffered, so what it decoded is in the file when it is stopped.
            dump = subprocess.Popen([oscdump, "-L", str(port)], stdout=dump_file,
                                    stderr=subprocess.PIPE, text=True)
            try:
                time.sleep(0.5)  # oscdump binds its port
                if dump.poll() is not None:
                    fail(f"oscdump {port} exited: {dump.stderr.read()}")
                p = run_glovekit(glovekit, ["stream", "sim://?realtime=0", "--vmc",
                                            f"127.0.0.1:{port}", "--frames", "1200",
                                            "--no-table"], tmp)
                time.sleep(0.5)
            finally:
                dump.terminate()
                dump.wait(timeout=10)
        if p.returncode != 0:
            fail(f"glovekit stream --vmc: exit {p.returncode}\n{p.stdout}\n{p.stderr}")
        m = re.search(r"VMC 127\.0\.0\.1:\d+: (\d+) poses, (\d+) bundles, (\d+) messages, "
                      r"(\d+) send failures", p.stdout)
        if not m:
            fail(f"no VMC statistics line in: {p.stdout}")
        poses, bundles, messages, failures = map(int, m.groups())
        if poses == 0 or bundles == 0 or failures != 0:
            fail(f"VMC statistics: {m.group(0)}")
        text = open(dump_path).read()
    names = set(re.findall(r'/VMC/Ext/Bone/Pos sfffffff "(\w+)"', text))
    for side in SIDES:
        for bone in BONES:
            if side + bone not in names:
                fail(f"oscdump printed no /VMC/Ext/Bone/Pos for {side + bone}; it printed "
                     f"{sorted(names)}")
    if not re.search(r"/VMC/Ext/OK iiii 1 3 0 [01]", text):
        fail("oscdump printed no /VMC/Ext/OK iiii 1 3 0 x")
    if not re.search(r"/VMC/Ext/T f \d", text):
        fail("oscdump printed no /VMC/Ext/T f")
    print(f"ok: {len(names)} bone names, {poses} poses sent in {bundles} bundles")


def bad_targets(glovekit):
    cases = [
        ("127.0.0.1", "expected HOST:PORT"),
        ("127.0.0.1:", "the port is empty"),
        (":39539", "the host is empty"),
        ("127.0.0.1:0", "not a number in 1..65535"),
        ("127.0.0.1:70000", "not a number in 1..65535"),
        ("127.0.0.1:39x", "not a number in 1..65535"),
        ("::1:39539", "IPv6 address goes in brackets"),
        ("[::1:39539", "no ']'"),
        ("[::1]:39539", "IPv6 is not supported"),
        ("no-such-host.invalid:39539", "cannot resolve host 'no-such-host.invalid'"),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        for target, reason in cases:
            # A good target first: one bad target refuses the whole command.
            p = run_glovekit(glovekit, ["stream", "sim://?realtime=0", "--vmc", "127.0.0.1:9",
                                        "--vmc", target, "--frames", "50", "--no-table"], tmp)
            if p.returncode != 2:
                fail(f"--vmc {target}: exit {p.returncode}, expected 2\n{p.stdout}{p.stderr}")
            if reason not in p.stderr or target not in p.stderr:
                fail(f"--vmc {target}: stderr does not say '{reason}': {p.stderr}")
            if "final statistics" in p.stdout:
                fail(f"--vmc {target}: the stream ran: {p.stdout}")
    print(f"ok: {len(cases)} bad targets refused")


def main():
    glovekit, name = sys.argv[1], sys.argv[2]
    if name == "cli_oscdump":
        cli_oscdump(glovekit, sys.argv[3])
    elif name == "bad_targets":
        bad_targets(glovekit)
    else:
        fail("unknown test " + name)


if __name__ == "__main__":
    main()
