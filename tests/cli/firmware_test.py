#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""glovekit firmware end to end (docs/firmware-update.md): keygen, pack, verify, info, dfu and
update as real processes on real files. The tests sign with their own generated keys; the
vendor key compiled into the tool refuses them. `update` runs against the simulated glove
(sim://?side=right: hardware 0x53494D01, firmware 0.1.0, no bootloader) and against libusb with
no device present (dfu://). Every refusal of bad input exits with its own code and says that
nothing on the device was changed.

Usage: firmware_test.py GLOVEKIT_BINARY TEST_NAME
"""
import json
import os
import shutil
import stat
import subprocess
import sys
import tempfile

from cli_common import check, runner

GLOVEKIT = sys.argv[1]
TEST = sys.argv[2]
TMP = tempfile.mkdtemp(prefix="gk_firmware_")
SIM_HW = "0x53494D01"
SIM = "sim://?side=right"

run = runner(GLOVEKIT, timeout=60)


def path(name):
    return os.path.join(TMP, name)


def make_key(name="key"):
    run("firmware", "keygen", "--out", path(name))
    return path(name), path(name) + ".pub"


def make_bin(size=12345):
    with open(path("fw.bin"), "wb") as f:
        f.write(bytes((i * 37 + 11) & 0xFF for i in range(size)))
    return path("fw.bin")


def make_image(key, version="0.2.0", hardware=SIM_HW, name="fw.gkfw"):
    run("firmware", "pack", make_bin(), "--version", version, "--hardware", hardware, "--key", key,
        "--out", path(name))
    return path(name)


def test_keys_pack_verify_info():
    secret, pub = make_key()
    mode = stat.S_IMODE(os.stat(secret).st_mode)
    check(mode == 0o600, f"the secret key is private: mode {oct(mode)}")
    check(open(pub).read().startswith("glovekit-ed25519-public-v1 "), "public key file")
    # keygen never overwrites a key.
    p = run("firmware", "keygen", "--out", secret, expect=1)
    check("exists" in p.stderr, p.stderr)
    image = make_image(secret, version="1.2.3", hardware="0x47460405")
    check(os.path.getsize(image) == 128 + 12345 + 64, "image size: header + payload + signature")
    p = run("firmware", "verify", image, "--pubkey", pub)
    check("good" in p.stdout and "1.2.3" in p.stdout, p.stdout)
    # The vendor key compiled into the tool did not sign it.
    p = run("firmware", "verify", image, expect=3)
    check("bad signature" in p.stderr and "signed by key" in p.stderr, p.stderr)
    # Another key of our own neither.
    _, other_pub = make_key("other")
    p = run("firmware", "verify", image, "--pubkey", other_pub, expect=3)
    check("bad signature" in p.stderr, p.stderr)
    p = run("firmware", "info", image, "--pubkey", pub, "--json")
    info = json.loads(p.stdout)
    check(info["hardware_id"] == "0x47460405", str(info))
    check(info["firmware_version"] == "1.2.3", str(info))
    check(info["load_address"] == "0x08000000", str(info))
    check(info["payload_length"] == 12345, str(info))
    check(info["signature"].startswith("good"), str(info))
    p = run("firmware", "info", image)  # the vendor key: readable, but not good
    check("NOT good" in p.stdout and "1.2.3" in p.stdout, p.stdout)


def test_bad_images():
    secret, pub = make_key()
    image = make_image(secret)
    data = open(image, "rb").read()
    cases = {
        "truncated": data[:-10],
        "trailing": data + b"\0",
        "payload": data[:500] + bytes([data[500] ^ 1]) + data[501:],
        "header": data[:16] + bytes([data[16] ^ 1]) + data[17:],  # the version, after signing
        "signature": data[:-1] + bytes([data[-1] ^ 1]),
        "not an image": b"hello world" * 20,
    }
    says = {
        "truncated": "truncated",
        "trailing": "after the signature",
        "payload": "SHA-256",
        "header": "altered",
        "signature": "bad signature",
        "not an image": "magic",
    }
    for name, content in cases.items():
        bad = path("bad.gkfw")
        with open(bad, "wb") as f:
            f.write(content)
        p = run("firmware", "verify", bad, "--pubkey", pub, expect=3)
        check(says[name] in p.stderr, f"{name}: {p.stderr}")
        p = run("firmware", "dfu", bad, "--pubkey", pub, "--out", path("bad.dfu"), expect=3)
        check(not os.path.exists(path("bad.dfu")), f"{name}: no .dfu written")
        p = run("firmware", "update", bad, "--pubkey", pub, "--device", SIM, expect=3)
        check(says[name] in p.stderr and "nothing on the device was changed" in p.stderr,
              f"{name}: {p.stderr}")
    run("firmware", "verify", path("missing.gkfw"), expect=1)
    # Bad command lines.
    run("firmware", "pack", make_bin(), "--version", "1.2", "--hardware", "1", "--key", secret,
        "--out", path("x.gkfw"), expect=2)
    run("firmware", "pack", make_bin(), "--version", "1.2.3", "--hardware", "zz", "--key",
        secret, "--out", path("x.gkfw"), expect=2)
    p = run("firmware", "pack", make_bin(), "--version", "1.2.3", "--hardware", "1", "--key",
            secret, "--address", "0x080C0000", "--out", path("x.gkfw"), expect=2)
    check("image area" in p.stderr, p.stderr)
    p = run("firmware", "pack", make_bin(), "--version", "1.2.3", "--hardware", "1", "--key", pub,
            "--out", path("x.gkfw"), expect=1)
    check("not a GloveKit key file" in p.stderr, p.stderr)
    check(not os.path.exists(path("x.gkfw")), "nothing written on error")


def test_update_refusals():
    secret, pub = make_key()
    # Wrong hardware id: the simulated glove is 0x53494D01.
    p = run("firmware", "update", make_image(secret, hardware="0x12345678"), "--pubkey", pub,
            "--device", SIM, expect=4)
    check("wrong hardware id" in p.stderr and "nothing on the device was changed" in p.stderr,
          p.stderr)
    # Downgrade: the glove runs 0.1.0.
    old = make_image(secret, version="0.0.9")
    p = run("firmware", "update", old, "--pubkey", pub, "--device", SIM, expect=4)
    check("downgrade refused" in p.stderr and "--allow-downgrade" in p.stderr, p.stderr)
    check("nothing on the device was changed" in p.stderr, p.stderr)
    # Allowed, the image goes on to the reboot, which the simulator refuses: exit 5.
    p = run("firmware", "update", old, "--pubkey", pub, "--device", SIM, "--allow-downgrade",
            expect=5)
    check("refused to reboot" in p.stderr, p.stderr)
    # An upgrade: checked, then the reboot command, refused by the simulator.
    p = run("firmware", "update", make_image(secret, version="0.2.0"), "--pubkey", pub,
            "--device", SIM, expect=5)
    check("refused to reboot" in p.stderr and "no bootloader" in p.stderr, p.stderr)
    # Signed by the test key, checked with the vendor key (the default): refused.
    p = run("firmware", "update", make_image(secret), "--device", SIM, expect=3)
    check("bad signature" in p.stderr, p.stderr)
    # dfu:// cannot tell the board: --hardware is required, and must match.
    image = make_image(secret, hardware="0x47460405")
    p = run("firmware", "update", image, "--pubkey", pub, "--device", "dfu://", expect=4)
    check("--hardware" in p.stderr, p.stderr)
    p = run("firmware", "update", image, "--pubkey", pub, "--device", "dfu://", "--hardware",
            "0x47460406", expect=4)
    check("wrong hardware id" in p.stderr, p.stderr)
    run("firmware", "update", image, "--pubkey", pub, "--device", "dfu://zz", expect=2)


def test_update_no_device():
    secret, pub = make_key()
    image = make_image(secret, hardware="0x47460405")
    p = run("firmware", "update", image, "--pubkey", pub, "--device", "dfu://", "--hardware",
            "0x47460405", expect=6)
    check("no DfuSe bootloader 0483:df11 on USB" in p.stderr, p.stderr)
    check("libusb enumerated" in p.stderr, p.stderr)


def test_dfu_file():
    secret, pub = make_key()
    image = make_image(secret, hardware="0x47460405")
    dfu = path("fw.dfu")
    run("firmware", "dfu", image, "--pubkey", pub, "--out", dfu)
    data = open(dfu, "rb").read()
    check(data[:5] == b"DfuSe" and data[-8:-5] == b"UFD", "DfuSe prefix and DFU suffix")
    check(len(data) == 11 + 274 + 8 + 12345 + 16, f".dfu size {len(data)}")
    # The vendor key refuses the test image: no .dfu of an unverified image.
    run("firmware", "dfu", image, "--out", path("vendor.dfu"), expect=3)
    check(not os.path.exists(path("vendor.dfu")), "no .dfu written")
    suffix = shutil.which("dfu-suffix")
    util = shutil.which("dfu-util")
    if not suffix or not util:
        print("dfu-util not installed: the file checks by dfu-suffix/dfu-util are skipped")
        return
    p = subprocess.run([suffix, "-c", dfu], capture_output=True, text=True)
    check(p.returncode == 0 and "0x0483" in p.stdout.replace("Vendor ID:\t", ""),
          f"dfu-suffix -c: {p.returncode} {p.stdout} {p.stderr}")
    p = subprocess.run([util, "-D", dfu], capture_output=True, text=True)
    out = p.stdout + p.stderr
    check("Match vendor ID from file: 0483" in out and "Warning" not in out, out)
    check("No DFU capable USB device available" in out, out)


TESTS = {
    "keys_pack_verify_info": test_keys_pack_verify_info,
    "bad_images": test_bad_images,
    "update_refusals": test_update_refusals,
    "update_no_device": test_update_no_device,
    "dfu_file": test_dfu_file,
}
try:
    TESTS[TEST]()
finally:
    shutil.rmtree(TMP, ignore_errors=True)
print("ok")
