#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Issue 18 items 2, 5 and 8 through the glovekit CLI (docs/cli.md, docs/conventions.md "How
GloveKit reads and writes files"):

  planted_names   a world-writable KEY.tmp / a symlink OUT.tmp or OUT.partial planted next to the
                  output of firmware keygen/pack/dfu, export and solve is never opened: the key
                  is 0600 and ours, the symlink's target keeps its bytes
  special_inputs  a FIFO, /dev/zero or a directory as recording, CSV, firmware image or
                  calibration file is refused at once (each run has a timeout: a blocked open
                  fails the test instead of hanging it)
  export_bounds   --rate nan/inf/-1/0/100000 refused; a resampled export over its frame bound
                  refused; a 1e308 m position refused instead of "within inf mm"

Usage: files_test.py GLOVEKIT TEST
"""
import glob
import os
import shutil
import stat
import subprocess
import sys
import tempfile

from cli_common import check

GLOVEKIT = sys.argv[1]
TMP = tempfile.mkdtemp(prefix="gk_files_cli_")
LIMIT_S = 20  # far above any of these runs (each well under a second when refused)


def run(*args, expect=0, env=None):
    try:
        p = subprocess.run([GLOVEKIT, *args], capture_output=True, text=True, timeout=LIMIT_S,
                           env=env)
    except subprocess.TimeoutExpired:
        sys.exit(f"FAILED: glovekit {' '.join(args)} did not finish within {LIMIT_S} s (blocked)")
    if p.returncode != expect:
        sys.exit(f"FAILED: glovekit {' '.join(args)}: exit {p.returncode}, expected {expect}\n"
                 f"stdout: {p.stdout}\nstderr: {p.stderr}")
    return p


def path(name):
    return os.path.join(TMP, name)


def plant(name, victim_text="precious"):
    """A symlink `name` -> a victim file; returns the victim's path."""
    victim = path("victim_" + os.path.basename(name))
    with open(victim, "w") as f:
        f.write(victim_text)
    os.symlink(victim, name)
    return victim


def check_victim(victim, what):
    check(open(victim).read() == "precious", f"{what}: the planted symlink's target was written")


def no_temporaries(out):
    left = glob.glob(glob.escape(out) + ".tmp-*")
    check(not left, f"temporary files left: {left}")


def test_planted_names():
    # keygen: a world-writable KEY.tmp pre-created by another user must not become the key.
    key = path("key")
    with open(key + ".tmp", "w") as f:
        f.write("attacker")
    os.chmod(key + ".tmp", 0o666)
    if os.getuid() == 0:
        os.chown(key + ".tmp", 65534, 65534)  # another user's, where we may give it away
    pub_victim = plant(key + ".pub.tmp")
    run("firmware", "keygen", "--out", key)
    st = os.stat(key)
    check(stat.S_IMODE(st.st_mode) == 0o600, f"secret key mode {oct(st.st_mode)}")
    check(st.st_uid == os.getuid(), "the secret key file is ours")
    check(open(key + ".tmp").read() == "attacker", "the planted KEY.tmp was not written")
    check(open(key).read().startswith("glovekit-ed25519-secret-v1 "), "the key is in KEY")
    check_victim(pub_victim, "keygen (public key)")

    fw_bin = path("fw.bin")
    with open(fw_bin, "wb") as f:
        f.write(bytes(range(256)) * 40)
    image = path("fw.gkfw")
    victim = plant(image + ".tmp")
    run("firmware", "pack", fw_bin, "--version", "0.2.0", "--hardware", "0x53494D01", "--key",
        key, "--out", image)
    check_victim(victim, "pack")
    check(os.path.getsize(image) == 128 + 10240 + 64, "the image is in place")
    no_temporaries(image)

    dfu = path("fw.dfu")
    victim = plant(dfu + ".tmp")
    run("firmware", "dfu", image, "--pubkey", key + ".pub", "--out", dfu)
    check_victim(victim, "dfu")
    check(open(dfu, "rb").read(5) == b"DfuSe", "the .dfu is in place")

    truth = path("truth.csv")
    run("-q", "sim", "--duration", "0.1", "--truth", truth)
    out = path("out.bvh")
    victim = plant(out + ".tmp")
    run("export", truth, "--format", "bvh", "--out", out)
    check_victim(victim, "export")
    check(open(out).read().startswith("HIERARCHY"), "the BVH is in place")
    no_temporaries(out)

    rec = path("r.gkrec")
    run("-q", "sim", "--duration", "25", "--seed", "4", "--record", rec)
    pose = path("pose.csv")
    victims = [plant(pose + ".partial"), plant(pose + ".tmp")]
    run("solve", rec, "--out", pose)
    for v in victims:
        check_victim(v, "solve")
    check(open(pose).readline().startswith("t_s,side,joint,"), "the pose CSV is in place")
    no_temporaries(pose)

    # A symlink AT the output is replaced by the new file; the file it pointed to is unchanged.
    elsewhere = path("elsewhere.csv")
    with open(elsewhere, "w") as f:
        f.write("precious")
    link = path("link.csv")
    os.symlink(elsewhere, link)
    run("export", truth, "--format", "csv", "--out", link)
    check(not os.path.islink(link), "the symlink at the output was replaced by the file")
    check_victim(elsewhere, "export onto a symlink")


def expect_refused(args, code, needle, env=None):
    p = run(*args, expect=code, env=env)
    check(needle in p.stderr, f"glovekit {' '.join(args)}: '{needle}' not in: {p.stderr}")


def test_special_inputs():
    fifo_rec = path("take.gkrec")
    os.mkfifo(fifo_rec)
    fifo_csv = path("poses.csv")
    os.mkfifo(fifo_csv)
    fifo_img = path("fw.gkfw")
    os.mkfifo(fifo_img)
    out = path("out.csv")
    fifo_kind = "is a FIFO (named pipe), not a regular file"
    expect_refused(["export", fifo_rec, "--format", "csv", "--out", out], 2, fifo_kind)
    expect_refused(["solve", fifo_rec, "--out", out], 2, fifo_kind)
    expect_refused(["stream", "replay://" + fifo_rec + "?realtime=0", "--frames", "1"], 1,
                   fifo_kind)
    expect_refused(["export", fifo_csv, "--format", "csv", "--out", out], 2, fifo_kind)
    expect_refused(["solve", fifo_csv, "--out", out], 2, fifo_kind)
    expect_refused(["fuse", "--input", fifo_csv, "--output", out], 2, fifo_kind)
    expect_refused(["firmware", "verify", fifo_img], 2, fifo_kind)
    expect_refused(["firmware", "verify", "/dev/zero"], 2, "is a character device")
    expect_refused(["export", "/dev/zero", "--format", "csv", "--out", out], 2,
                   "/dev/zero: is a character device, not a regular file")
    expect_refused(["export", TMP, "--format", "csv", "--out", out], 2, "is a directory")
    check(not os.path.exists(out), "nothing written")
    no_temporaries(out)

    # A FIFO as calibration file: the glove opens all the same (a calibration that cannot be
    # read is not used), without blocking; the message names the file.
    config = path("config")
    os.mkdir(config)
    cal = os.path.join(config, "calibration-SIM-R-0001-right.json")
    os.mkfifo(cal)
    env = dict(os.environ, GLOVEKIT_CONFIG_DIR=config)
    p = run("stream", "sim://?seed=1&side=right&realtime=0&frames=20", "--frames", "5", env=env)
    check("final statistics" in p.stdout, p.stdout + p.stderr)


def test_export_bounds():
    truth = path("truth.csv")
    run("-q", "sim", "--duration", "0.1", "--truth", truth)
    out = path("out.csv")
    for rate in ["nan", "inf", "-1", "0", "100000", "1000.5"]:
        expect_refused(["export", truth, "--format", "csv", "--rate", rate, "--out", out], 2,
                       "--rate must be a number of Hz from 0.1 to 1000")
    run("export", truth, "--format", "csv", "--rate", "1000", "--out", out)
    check(len(open(out).read().splitlines()) > 1, "1000 Hz accepted")

    # Two frames per side 300 s apart: 1000 Hz would make 300001 frames, above the bound.
    lines = open(truth).read().splitlines()
    times = []
    for line in lines[1:]:
        t = line.split(",")[0]
        if t not in times:
            times.append(t)
    first, second = times[0], times[1]
    sparse = [lines[0]] + [l for l in lines[1:] if l.split(",")[0] == first]
    sparse += [l.replace(second + ",", "300.000000,", 1)
               for l in lines[1:] if l.split(",")[0] == second]
    far = path("far.csv")
    with open(far, "w") as f:
        f.write("\n".join(sparse) + "\n")
    big = path("big.csv")
    expect_refused(["export", far, "--format", "csv", "--rate", "1000", "--out", big], 2,
                   "frames per side, more than an export writes (200000)")
    check(not os.path.exists(big), "nothing written")

    # A position of 1e308 m is no pose: refused, not "within inf mm".
    f = lines[3].split(",")
    f[3] = "1e308"
    huge = path("huge.csv")
    with open(huge, "w") as fh:
        fh.write("\n".join(lines[:3] + [",".join(f)] + lines[4:]) + "\n")
    bvh = path("huge.bvh")
    expect_refused(["export", huge, "--format", "bvh", "--out", bvh], 2,
                   "1e+308 is outside [-100, 100] m")
    check(not os.path.exists(bvh), "nothing written")


if __name__ == "__main__":
    try:
        globals()["test_" + sys.argv[2]]()
    finally:
        shutil.rmtree(TMP, ignore_errors=True)
    print("ok")
