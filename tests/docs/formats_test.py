#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""docs.format_*: the files the glovekit CLI writes, read by readers made only from the docs
(tests/docs/doc_formats.py), and files written from the docs, read by the CLI.

    formats_test.py GLOVEKIT SOURCE_DIR CASE

  gkrec            docs/recording.md "Layout", "Calibration records": `sim --record` and `record`
                   files field by field; the hello is docs/protocol.md's DEVICE_INFO frame; the
                   wire records' sample frames are the frames `replay` counts; rewritten from
                   the parse, the file is the same bytes
  wire             `sim --wire`: docs/protocol.md frames, hello first; the counts with the
                   DEVICE_INFO scales and docs/frames.md's AK8963 axis mapping are the samples
                   `--imu-csv` writes (--no-errors)
  imu_csv          docs/formats.md "IMU CSV (BROAD layout)": a file written here (columns in another
                   order, an extra one, nan references) fused by `fuse` into the documented frame
  calibration_blob docs/formats.md "Calibration blob": the v1 fixture in the documented layout,
                   sizes and CRC
  gkrec_written    docs/recording.md "Versions", "Damage": files written here (a newer minor
                   with an unknown record kind, 1.0, another major, damaged and cut records)
                   replay, or are refused with the documented offset and no crash
  pose_csv         docs/formats.md "Pose CSV", docs/frames.md: `sim --truth` and `solve` output
  angles_csv       docs/formats.md "Angles CSV": `solve --angles-out`, `export --format angles`
                   in both conventions; an angles CSV written here read by `rom`; bad ones refused
  raw_imu_csv      docs/formats.md "Raw IMU CSV": `sim --imu-csv`; rewritten with the freedoms
                   the doc gives (unit order, sides one after the other, CR LF, spaces, blank
                   lines), `solve` gives the same bytes; bad ones refused with FILE:LINE:
  calibration_file docs/formats.md "Calibration file": what `calibrate` saves, field by field;
                   a file written from the doc's example is used (the recording's calibration
                   record carries it back); a damaged one is refused with its path and problem
  conventions      docs/frames.md, docs/joint-angles.md: poses written here from the documented
                   frames (forward pose, N-pose, one joint turned by its documented axis and
                   sign) give the documented angles, limits never distort them; the
                   simulator's fist flexes the fingers positively
"""
import json
import math
import os
import re
import shutil
import stat
import struct
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import doc_formats as doc  # noqa: E402

GLOVEKIT = None
SOURCE = None
TMP = None
failures = []


def check(cond, message):
    if not cond:
        failures.append(message)
        print("FAIL: " + message)
    return cond


def run(*args, expect=0, env=None):
    p = subprocess.run([GLOVEKIT] + [str(a) for a in args], capture_output=True, text=True,
                       timeout=120, env=env, cwd=TMP)
    if expect is not None and p.returncode != expect:
        failures.append("glovekit %s: exit %d, expected %d\nstdout: %s\nstderr: %s" %
                        (" ".join(map(str, args)), p.returncode, expect, p.stdout[-2000:],
                         p.stderr[-2000:]))
        print("FAIL: " + failures[-1])
    return p


def path(name):
    return os.path.join(TMP, name)


def fresh_config():
    d = tempfile.mkdtemp(dir=TMP, prefix="config-")
    return dict(os.environ, GLOVEKIT_CONFIG_DIR=d), d


# ------------------------------------------------------------------------------------------
# .gkrec (docs/recording.md)


def replay_frames(name):
    """Frames per side that `glovekit replay --fast` counts (its --stats-json, docs/cli.md)."""
    stats = path(name + ".stats.json")
    p = run("replay", path(name), "--fast", "--no-table", "--stats-json", stats, expect=None)
    if p.returncode != 0:
        return None, p
    with open(stats, encoding="utf-8") as f:
        s = json.load(f)
    # docs/cli.md (stream --stats-json): these keys, and the same per side under `sides`.
    keys = {"frames", "crc_errors", "framing_errors", "bytes_skipped", "gaps", "frames_lost",
            "bytes", "rate_hz", "disconnects"}
    check(set(s) == keys | {"sides"} and all(set(v) == keys for v in s["sides"].values()),
          "%s: --stats-json keys %s" % (name, sorted(s)))
    return {side: v["frames"] for side, v in s["sides"].items()}, p


def check_gkrec(name):
    with open(path(name), "rb") as f:
        data = f.read()
    try:
        rec = doc.read_gkrec(data)
    except ValueError as e:
        check(False, "%s: the documented layout does not read it: %s" % (name, e))
        return None
    check((rec.major, rec.minor) == (1, 1), "%s: version %d.%d, docs say 1.1" %
          (name, rec.major, rec.minor))
    check(len(rec.links) == 2, "%s: %d links, one per glove expected" % (name, len(rec.links)))
    hellos = []
    for i, (link_name, hello) in enumerate(rec.links):
        packets, bad = doc.split_frames(hello)
        ok = check(bad == 0 and len(packets) == 1,
                   "%s: link %d's hello is not one DEVICE_INFO wire frame" % (name, i))
        info = doc.device_info(packets[0]) if ok else None
        hellos.append(info)
        if info:
            check(info["side"] in link_name, "%s: link %d is named %r but its hello says %s" %
                  (name, i, link_name, info["side"]))
            check(info["unit_count"] == 18, "%s: hello has %d units" % (name, info["unit_count"]))
    kinds = {r["kind"] for r in rec.records}
    check(kinds <= {doc.KIND_WIRE, doc.KIND_CALIBRATION}, "%s: record kinds %s" % (name, kinds))
    for link in range(len(rec.links)):
        mine = [r for r in rec.records if r["link"] == link]
        check(mine and mine[0]["kind"] == doc.KIND_CALIBRATION,
              "%s: link %d's first record is not a calibration record (docs/recording.md: each "
              "link's first bytes come after one)" % (name, link))
        for r in mine:
            if r["kind"] != doc.KIND_CALIBRATION:
                continue
            c = doc.calibration_record(r["data"])
            where = "%s: calibration record at byte %d" % (name, r["offset"])
            check(c["version"] == 1, where + ": payload version %d" % c["version"])
            check(c["changed"] in (1, 2, 3), where + ": changed bits %d" % c["changed"])
            check(c["sensor_source"] in DOC_SOURCES and c["pose_source"] in DOC_SOURCES,
                  where + ": sources %d, %d; docs/recording.md lists %s" %
                  (c["sensor_source"], c["pose_source"], sorted(DOC_SOURCES)))
            check(c["unit_mask"] < 1 << 18, where + ": unit mask %#x" % c["unit_mask"])
            check(c["first_frame"] >= 1, where + ": first frame %d" % c["first_frame"])
            f = c["file"]
            check(f.get("schema") == "glovekit-calibration", where + ": not a calibration file")
            check(sorted(f.get("units", {})) == sorted(doc.SEGMENTS),
                  where + ": the calibration file lacks units (docs: every unit present)")
            if hellos[link]:
                check((f["device"]["serial"], f["device"]["side"]) ==
                      (hellos[link]["serial"], hellos[link]["side"]),
                      where + ": another glove than the link's hello")
        first = doc.calibration_record(mine[0]["data"])
        check(first["changed"] == 3 and first["first_frame"] == 1 and first["frames_before"] == 0,
              "%s: link %d's first calibration record: changed %d, first frame %d, frames "
              "before %d; a recording from the start has 3, 1, 0" %
              (name, link, first["changed"], first["first_frame"], first["frames_before"]))
    # The wire records hold the link's bytes: their sample frames are the frames a replay counts.
    frames, _ = replay_frames(name)
    for link, info in enumerate(hellos):
        stream = b"".join(r["data"] for r in rec.records
                          if r["link"] == link and r["kind"] == doc.KIND_WIRE)
        packets, bad = doc.split_frames(stream)
        samples = sum(1 for p in packets if p[1] == doc.RAW_SAMPLES)
        check(bad == 0, "%s: link %d's wire bytes hold %d bad frames" % (name, link, bad))
        if frames and info:
            check(samples == frames[info["side"]],
                  "%s: link %d has %d RAW_SAMPLES frames, replay counts %d" %
                  (name, link, samples, frames[info["side"]]))
    check(doc.write_gkrec(rec) == data,
          "%s: written back from the documented fields, the file differs" % name)
    return rec


# 0 none (nominal), 1 host file, 2 glove's copy, 3 this session, 4 factory calibration in flash.
DOC_SOURCES = {0, 1, 2, 3, 4}


def test_gkrec():
    run("sim", "--seed", 5, "--duration", 3, "--record", path("sim.gkrec"))
    rec = check_gkrec("sim.gkrec")
    # docs/recording.md, docs/transports.md, docs/calibration.md "Recordings": a replay uses the
    # calibration the recording carries by default (calibration=recorded), none with
    # calibration=none.
    env, _ = fresh_config()
    said = {}
    for query in ("realtime=0", "realtime=0&calibration=recorded", "realtime=0&calibration=none"):
        p = run("stream", "replay://%s?%s" % (path("sim.gkrec"), query), "--no-table", env=env)
        said[query] = [x for x in p.stderr.splitlines() if "sensor calibration:" in x]
    check(said["realtime=0"] == said["realtime=0&calibration=recorded"] and
          all("18 of 18 units" in x for x in said["realtime=0"]) and
          all("0 of 18 units" in x for x in said["realtime=0&calibration=none"]),
          "replay's default calibration is not the recorded one: %s" % said)
    if rec:
        # A new sim:// glove opens with its factory calibration from its flash (source 4).
        c = doc.calibration_record(rec.records[0]["data"])
        check(c["sensor_source"] in (0, 4), "sim.gkrec: first sensor source %d" %
              c["sensor_source"])
    env, _ = fresh_config()
    run("record", "sim://?realtime=0&frames=150&seed=2", path("rec.gkrec"), "--seconds", 1,
        env=env)
    check_gkrec("rec.gkrec")


def test_gkrec_written():
    run("sim", "--seed", 6, "--duration", 2, "--record", path("base.gkrec"))
    with open(path("base.gkrec"), "rb") as f:
        base = doc.read_gkrec(f.read())
    frames, _ = replay_frames("base.gkrec")
    check(frames == {"left": 200, "right": 200}, "base.gkrec replays %s frames" % frames)

    def write(name, rec):
        with open(path(name), "wb") as f:
            f.write(doc.write_gkrec(rec))

    def variant(**kw):
        r = doc.Gkrec()
        r.major, r.minor, r.start_ns = base.major, base.minor, base.start_ns
        r.links = list(base.links)
        r.records = [dict(x) for x in base.records]
        for k, v in kw.items():
            setattr(r, k, v)
        return r

    unknown = {"link": 0, "kind": 9, "host_ns": base.records[1]["host_ns"], "data": b"future"}
    # A newer minor version: a record of an unknown kind is skipped, the rest replays.
    r = variant(minor=2)
    r.records.insert(2, dict(unknown))
    write("minor2.gkrec", r)
    got, p = replay_frames("minor2.gkrec")
    check(got == frames, "a 1.2 file with an unknown record kind: %s, expected %s (%s)" %
          (got, frames, p.stderr.strip()[-300:]))
    # The same record in a 1.1 file is damage: refused with the record's offset.
    r = variant()
    r.records.insert(2, dict(unknown))
    data = doc.write_gkrec(r)
    write("unknown_kind.gkrec", r)
    offset = doc.read_gkrec(data).records[2]["offset"]
    p = run("replay", path("unknown_kind.gkrec"), "--fast", "--no-table", expect=1)
    check("byte offset %d" % offset in p.stderr and "unknown_kind.gkrec" in p.stderr,
          "unknown kind in a 1.1 file: the message lacks the file or byte offset %d: %s" %
          (offset, p.stderr.strip()))
    # Version 1.0: no calibration records; read as before.
    r = variant(minor=0)
    r.records = [x for x in r.records if x["kind"] == doc.KIND_WIRE]
    write("v10.gkrec", r)
    got, p = replay_frames("v10.gkrec")
    check(got == frames, "a 1.0 file replays %s frames, expected %s (%s)" %
          (got, frames, p.stderr.strip()[-300:]))
    # Another major version: refused, giving the file's version.
    write("major2.gkrec", variant(major=2))
    p = run("replay", path("major2.gkrec"), "--fast", "--no-table", expect=1)
    check("CORRUPT" in p.stderr and "2" in p.stderr and "version" in p.stderr,
          "major version 2: %s" % p.stderr.strip())
    # A damaged wire record: refused at its offset; the file is not modified.
    whole = doc.write_gkrec(base)
    victim = next(x for x in base.records[len(base.records) // 2:] if x["kind"] == 0)
    damaged = bytearray(whole)
    damaged[victim["offset"] + 16 + len(victim["data"]) // 2] ^= 0x40
    with open(path("damaged.gkrec"), "wb") as f:
        f.write(damaged)
    p = run("replay", path("damaged.gkrec"), "--fast", "--no-table", expect=1)
    check("byte offset %d" % victim["offset"] in p.stderr,
          "a damaged record at byte %d: %s" % (victim["offset"], p.stderr.strip()))
    with open(path("damaged.gkrec"), "rb") as f:
        check(f.read() == bytes(damaged), "the damaged recording was modified")
    # Cut inside a record: refused at that record's start; cut between records: shorter, valid.
    with open(path("cut.gkrec"), "wb") as f:
        f.write(whole[:victim["offset"] + 20])
    p = run("replay", path("cut.gkrec"), "--fast", "--no-table", expect=1)
    check("byte offset %d" % victim["offset"] in p.stderr, "a cut record: %s" % p.stderr.strip())
    with open(path("short.gkrec"), "wb") as f:
        f.write(whole[:victim["offset"]])
    got, p = replay_frames("short.gkrec")
    check(got is not None and 0 < sum(got.values()) < sum(frames.values()),
          "a file cut between records: %s (%s)" % (got, p.stderr.strip()[-300:]))
    # A damaged calibration record with whole records after it: the file still replays, and the
    # warning names the record's byte offset.
    calib = next(x for x in base.records if x["kind"] == doc.KIND_CALIBRATION)
    bad = bytearray(whole)
    bad[calib["offset"] + 16 + 30] ^= 0x01
    with open(path("bad_calib.gkrec"), "wb") as f:
        f.write(bad)
    got, p = replay_frames("bad_calib.gkrec")
    check(got == frames, "a damaged calibration record: replayed %s, expected %s (%s)" %
          (got, frames, p.stderr.strip()[-300:]))
    check(str(calib["offset"]) in p.stderr,
          "a damaged calibration record: the warning does not name byte %d: %s" %
          (calib["offset"], p.stderr.strip()[-500:]))
    # The header: a wrong CRC is damage at offset 0.
    hdr = bytearray(whole)
    hdr[30] ^= 0x01
    with open(path("header.gkrec"), "wb") as f:
        f.write(hdr)
    p = run("replay", path("header.gkrec"), "--fast", "--no-table", expect=1)
    check("byte offset 0" in p.stderr, "a damaged header: %s" % p.stderr.strip())


def test_wire():
    """`sim --wire` (docs/cli.md): the byte stream as a glove sends it, hello first, one file per
    side; with --no-errors its counts, scaled by DEVICE_INFO and the AK8963 mapped onto the
    accelerometer axes as docs/frames.md says (imu_x = mag_y, imu_y = mag_x, imu_z = -mag_z),
    are the error-free samples `--imu-csv` writes of the same run."""
    run("sim", "--seed", 8, "--duration", 1, "--no-errors", "--wire", path("w.bin"),
        "--imu-csv", path("w.csv"))
    _, rows = doc.read_csv_rows(path("w.csv"))
    truth = {}
    for r in rows:
        truth.setdefault((r[1], r[2]), []).append([float(v) for v in r[3:]])
    for side in ("left", "right"):
        name = path("w.%s.bin" % side)
        if not check(os.path.isfile(name), "sim --wire wrote no %s" % name):
            continue
        with open(name, "rb") as f:
            packets, bad = doc.split_frames(f.read())
        check(bad == 0, "%s: %d bad frames" % (name, bad))
        info = doc.device_info(packets[0])
        check(info["side"] == side, "%s: the hello is the %s glove's" % (name, info["side"]))
        samples = [doc.raw_samples(p) for p in packets[1:] if p[1] == doc.RAW_SAMPLES]
        check(len(samples) == 100, "%s: %d sample frames for 1 s at 100 Hz" % (name, len(samples)))
        check(all(b["seq"] == a["seq"] + 1 and b["t_us"] > a["t_us"]
                  for a, b in zip(samples, samples[1:])), "%s: seq or t_us do not count up" % name)
        # Mean over the first 50 frames (the still N-pose), beating the noise down.
        worst_g, worst_uT = 0.0, 0.0
        for i, segment in enumerate(info["segments"]):
            want = truth[(side, doc.SEGMENTS[segment])][:50]
            got = [u["units"][i] for u in samples[:50]]
            acc = [sum(g["accel"][a] for g in got) / 50 * info["accel_ng_per_lsb"] * 1e-9
                   for a in range(3)]
            mag = [sum(g["mag"][a] for g in got) / 50 * info["mag_nuT_per_lsb"] * 1e-9
                   for a in range(3)]
            mag_imu = (mag[1], mag[0], -mag[2])
            acc_true = [sum(w[3 + a] for w in want) / 50 / 9.80665 for a in range(3)]
            mag_true = [sum(w[6 + a] for w in want) / 50 for a in range(3)]
            worst_g = max(worst_g, max(abs(a - b) for a, b in zip(acc, acc_true)))
            worst_uT = max(worst_uT, max(abs(a - b) for a, b in zip(mag_imu, mag_true)))
        check(worst_g < 0.01, "%s: accelerometer counts x scale differ from the samples by "
              "%.4f g" % (name, worst_g))
        check(worst_uT < 1.0, "%s: AK8963 counts mapped as docs/frames.md says differ from the "
              "samples by %.2f uT" % (name, worst_uT))
        print("%s: %d frames; accel within %.4f g, mag within %.2f uT" %
              (name, len(samples), worst_g, worst_uT))


def test_imu_csv():
    """docs/formats.md "IMU CSV (BROAD layout)" written here: columns by name in any order, an
    extra column, `nan` references; `fuse` gives one `t_s,qw,qx,qy,qz` row per sample, and
    q_enu_from_imu follows the documented frames: at rest, with the specific force +g along the
    IMU's +Z and the field's horizontal part along its +X, the IMU's X points north, so the
    orientation is +90 deg about ENU's up axis."""
    header = ["movement", "mag_z_uT", "acc_x_m_s2", "t_s", "gyr_z_rad_s", "extra", "acc_z_m_s2",
              "mag_x_uT", "gyr_x_rad_s", "acc_y_m_s2", "gyr_y_rad_s", "mag_y_uT", "ref_qw",
              "ref_qx", "ref_qy", "ref_qz"]
    sample = {"movement": "0", "mag_z_uT": "-40", "acc_x_m_s2": "0", "gyr_z_rad_s": "0",
              "extra": "anything", "acc_z_m_s2": "9.81", "mag_x_uT": "20", "gyr_x_rad_s": "0",
              "acc_y_m_s2": "0", "gyr_y_rad_s": "0", "mag_y_uT": "0", "ref_qw": "nan",
              "ref_qx": "nan", "ref_qy": "nan", "ref_qz": "nan"}
    n = 2000
    with open(path("imu_in.csv"), "w", encoding="ascii") as f:
        f.write(",".join(header) + "\n")
        for i in range(n):
            row = dict(sample, t_s="%.4f" % (0.005 * i))
            f.write(",".join(row[c] for c in header) + "\n")
    run("fuse", "--input", path("imu_in.csv"), "--output", path("q.csv"), "--mag-delay-ms", 0)
    head, rows = doc.read_csv_rows(path("q.csv"))
    check(head == ["t_s", "qw", "qx", "qy", "qz"], "fuse output header %s" % head)
    check(len(rows) == n, "fuse wrote %d rows for %d samples" % (len(rows), n))
    if rows:
        q = [float(v) for v in rows[-1][1:]]
        want = doc.qaxis(Z, 90)
        d = min(max(abs(a - b) for a, b in zip(q, want)), max(abs(a + b) for a, b in zip(q, want)))
        check(d < 0.02, "at rest, IMU x north, z up: q_enu_from_imu %s, expected %s" % (q, want))
    # A value out of the documented range: FILE:LINE: column C (NAME).
    with open(path("imu_in.csv"), encoding="ascii") as f:
        lines = f.read().split("\n")
    cells = lines[5].split(",")
    cells[header.index("gyr_z_rad_s")] = "1e4"
    lines[5] = ",".join(cells)
    with open(path("imu_bad.csv"), "w", encoding="ascii") as f:
        f.write("\n".join(lines))
    p = run("fuse", "--input", path("imu_bad.csv"), "--output", path("q2.csv"), expect=2)
    check(re.search(r"imu_bad\.csv:6: column 5 \(gyr_z_rad_s\)", p.stderr) is not None,
          "an out-of-range gyro value: %s" % p.stderr.strip())
    check(not os.path.exists(path("q2.csv")), "fuse wrote its output on error")


def test_calibration_blob():
    """tests/store/data/calibration_blob_v1.bin, the blob every reader must read, in the layout
    and size docs/formats.md "Calibration blob (device copy)" gives."""
    with open(os.path.join(SOURCE, "tests", "store", "data", "calibration_blob_v1.bin"),
              "rb") as f:
        data = f.read()
    try:
        blob = doc.read_blob(data)
    except (ValueError, struct.error) as e:
        check(False, "the v1 blob does not read in the documented layout: %s" % e)
        return
    check(blob["end"] == blob["length"] == len(data), "the documented fields end at %d of %d" %
          (blob["end"], len(data)))
    check(blob["version"] == (1, 0) and blob["side"] in (0, 1) and
          blob["unit_mask"] < 1 << 18, "header or side: %s" % blob)
    # "A unit takes 175 bytes plus its reason, the pose 29 bytes plus 16 per unit".
    rest = 16 + 1 + 1 + len(blob["serial"]) + 8 + 1 + len(blob["library_version"]) + 1 + \
        len(blob["firmware_version"]) + 4 + 4
    size = rest + sum(175 + len(u["reason"].encode()) for u in blob["units"].values()) + 1
    if blob["pose_present"]:
        size += 28 + 16 * len(blob["pose"]["units"])
    check(size == len(data), "sizes as documented give %d bytes, the blob has %d" %
          (size, len(data)))
    for s, u in blob["units"].items():
        check(u["gyro_range"] <= 3 and u["accel_range"] <= 3 and u["accepted"] in (0, 1),
              "unit %d: ranges %d, %d" % (s, u["gyro_range"], u["accel_range"]))
        for sensor in ("accel", "gyro", "mag"):
            m = u[sensor]["correction"]
            check(det3([m[0:3], m[3:6], m[6:9]]) > 0, "unit %d %s: det <= 0" % (s, sensor))
    for s, q in blob.get("pose", {}).get("units", {}).items():
        check(abs(math.sqrt(sum(c * c for c in q)) - 1) < 1e-6, "pose unit %d: |q| != 1" % s)
    # Damage: the CRC covers everything but its own field.
    for at in (5, 20, len(data) - 1):
        bad = bytearray(data)
        bad[at] ^= 0x10
        try:
            doc.read_blob(bytes(bad))
            check(False, "a blob damaged at byte %d passes the documented CRC" % at)
        except ValueError:
            pass


# ------------------------------------------------------------------------------------------
# Pose CSV (docs/formats.md "Pose CSV")


def read_pose_csv(name):
    header, rows = doc.read_csv_rows(path(name))
    check(",".join(header) == doc.POSE_HEADER, "%s: header %s" % (name, header))
    frames = []  # (t, side, {joint: (p, q)})
    last_t = {}
    for n, r in enumerate(rows, 2):
        if not check(len(r) == 10, "%s:%d: %d fields" % (name, n, len(r))):
            return frames
        t, side, joint = float(r[0]), r[1], r[2]
        p = tuple(float(v) for v in r[3:6])
        q = tuple(float(v) for v in r[6:10])
        if not frames or frames[-1][0] != t or frames[-1][1] != side:
            check(side in ("left", "right"), "%s:%d: side %s" % (name, n, side))
            check(t > last_t.get(side, -1e300), "%s:%d: time not increasing" % (name, n))
            last_t[side] = t
            frames.append((t, side, {}, []))
        frames[-1][2][joint] = (p, q)
        frames[-1][3].append(joint)
        check(abs(math.sqrt(sum(c * c for c in q)) - 1) < 2e-6, "%s:%d: |q| != 1" % (name, n))
        check(all(abs(c) <= 100 for c in p), "%s:%d: position beyond 100 m" % (name, n))
    return frames


def check_pose_frames(name, frames, left_first):
    order_ok = True
    for t, side, joints, order in frames:
        if order != doc.JOINTS:
            order_ok = False
            break
    check(order_ok, "%s: a frame's rows are not the 28 joints in the documented order" % name)
    if left_first:
        # sim --truth: the left side's frame before the right's of the same time.
        pairs = [(a[0], a[1], b[0], b[1]) for a, b in zip(frames[0::2], frames[1::2])]
        check(all(sa == "left" and sb == "right" for _, sa, _, sb in pairs),
              "%s: the sides' frames do not alternate left, right" % name)

    def same_q(a, b):
        return max(abs(x - y) for x, y in zip(a, b)) < 2e-7 or \
            max(abs(x + y) for x, y in zip(a, b)) < 2e-7

    worst_palm = 0.0
    for t, side, j, _ in frames[:200]:
        check(same_q(j["wrist"][1], j["palm"][1]), "%s t=%g %s: palm and wrist orientations "
              "differ (docs: the same)" % (name, t, side))
        for f in ("index", "middle", "ring", "little"):
            check(same_q(j[f + "_metacarpal"][1], j["wrist"][1]),
                  "%s t=%g %s: %s_metacarpal is not the hand's orientation" % (name, t, side, f))
            check(same_q(j[f + "_tip"][1], j[f + "_distal"][1]),
                  "%s t=%g %s: %s_tip is not the distal's orientation" % (name, t, side, f))
        check(same_q(j["thumb_tip"][1], j["thumb_distal"][1]),
              "%s t=%g %s: thumb_tip is not the distal's orientation" % (name, t, side))
        mid = [(a + b) / 2 for a, b in zip(j["wrist"][0], j["middle_proximal"][0])]
        worst_palm = max(worst_palm, max(abs(a - b) for a, b in zip(mid, j["palm"][0])))
        sx, sy, sz = j["shoulder"][0]
        check((sx < 0) == (side == "left") and abs(sy) < 1e-5 and abs(sz) < 1e-5,
              "%s t=%g %s: shoulder at %s, not on the body frame's X axis on its side" %
              (name, t, side, j["shoulder"][0]))
    check(worst_palm < 2e-6, "%s: palm is %.2g m from halfway between the wrist and the middle "
          "MCP" % (name, worst_palm))
    left = [f for f in frames if f[1] == "left"]
    right = [f for f in frames if f[1] == "right"]
    if left and right:
        lx, rx = left[0][2]["shoulder"][0][0], right[0][2]["shoulder"][0][0]
        check(abs(lx + rx) < 1e-5, "%s: the body origin is not midway between the shoulders "
              "(%g, %g)" % (name, lx, rx))


def test_pose_csv():
    run("sim", "--seed", 3, "--duration", 12, "--truth", path("truth.csv"), "--record",
        path("s.gkrec"))
    frames = read_pose_csv("truth.csv")
    check(len([f for f in frames if f[1] == "left"]) == 1200, "truth.csv: %d left frames" %
          len([f for f in frames if f[1] == "left"]))
    check_pose_frames("truth.csv", frames, left_first=True)
    run("solve", path("s.gkrec"), "--out", path("solved.csv"))
    solved = read_pose_csv("solved.csv")
    check(len(solved) > 100, "solved.csv: %d frames" % len(solved))
    check_pose_frames("solved.csv", solved, left_first=False)


# ------------------------------------------------------------------------------------------
# Angles CSV (docs/formats.md "Angles CSV")


def read_angles(name, convention, sides=("left", "right")):
    header, rows = doc.read_csv_rows(path(name))
    check(header == doc.angles_header(convention, sides),
          "%s: the header is not the documented one for %s, %s: %s" %
          (name, convention, sides, header[:4]))
    with open(path(name), encoding="ascii") as f:
        f.readline()
        first = f.readline().strip().split(",")
    k = len(sides) * 27
    check(re.fullmatch(r"-?\d+\.\d{6}", first[0]) is not None, "%s: t_s %r not 6 decimals" %
          (name, first[0]))
    check(all(re.fullmatch(r"-?\d+\.\d{4}", c) for c in first[1:1 + k]),
          "%s: angles not 4 decimals: %s" % (name, first[1:6]))
    table = []
    last = -1e300
    for n, r in enumerate(rows, 2):
        if not check(len(r) == len(header), "%s:%d: %d fields" % (name, n, len(r))):
            break
        t = float(r[0])
        check(t > last, "%s:%d: t_s not increasing" % (name, n))
        last = t
        values = [float(v) for v in r[1:1 + k]]
        check(all(math.isfinite(v) and abs(v) <= 3600 for v in values), "%s:%d: a cell is not "
              "finite or beyond 3600 deg" % (name, n))
        masks = [int(v) for v in r[1 + k:]]
        check(all(0 <= m < 1 << 27 for m in masks), "%s:%d: masks %s" % (name, n, masks))
        table.append((t, values, masks))
    return table


def write_angles(name, convention, sides, rows):
    with open(path(name), "w", encoding="ascii", newline="\n") as f:
        f.write(",".join(doc.angles_header(convention, sides)) + "\n")
        for t, values, masks in rows:
            f.write(",".join(["%.6f" % t] + ["%.4f" % v for v in values] +
                             [str(m) for m in masks]) + "\n")


def test_angles_csv():
    run("sim", "--seed", 4, "--duration", 12, "--record", path("a.gkrec"))
    run("solve", path("a.gkrec"), "--out", path("p.csv"), "--angles-out", path("fw.csv"))
    fw = read_angles("fw.csv", "forward")
    poses = read_pose_csv("p.csv")
    left_t = [f[0] for f in poses if f[1] == "left"]
    check(len(fw) > 100 and all(any(abs(t - lt) < 1e-6 for lt in left_t[:len(fw) + 5])
                                for t, _, _ in fw[:50]),
          "fw.csv: its t_s are not the pose CSV's frame times")
    check(all(m == (1 << 27) - 1 for _, _, ms in fw for m in ms),
          "fw.csv: a frame of the simulated glove is not all valid")
    run("export", path("a.gkrec"), "--format", "angles", "--convention", "anatomical", "--out",
        path("an.csv"))
    an = read_angles("an.csv", "anatomical")
    check(len(an) == len(fw), "anatomical export %d rows, solve %d" % (len(an), len(fw)))
    # Slots that map one to one (docs/joint-angles.md "Which slots map one to one").
    sign = {4: -1, 6: -1, 20: -1, 24: -1}
    worst = 0.0
    for (_, a, _), (_, b, _) in zip(an, fw):
        for side in (0, 27):
            for d in range(3, 27):
                worst = max(worst, abs(a[side + d] - sign.get(d, 1) * b[side + d]))
    check(worst < 2e-4, "anatomical slot = +-forward slot off by %.5f deg" % worst)
    run("export", path("a.gkrec"), "--format", "angles", "--side", "right", "--out",
        path("right.csv"))
    read_angles("right.csv", "forward", ("right",))

    # A file written from the doc: rom reads it (min, max, their first times, validity).
    rows = []
    for i in range(5):
        values = [0.0] * 27
        values[13] = [10.0, 55.5, -3.25, 55.5, 20.0][i]  # index_pip_flexion
        mask = (1 << 27) - 1
        if i == 2:
            mask &= ~(1 << 13)  # not valid: rom leaves it out
        rows.append((1.5 + 0.01 * i, values, [mask]))
    write_angles("mine.csv", "forward", ("right",), rows)
    p = run("rom", path("mine.csv"), "--csv")
    line = next((x for x in p.stdout.splitlines() if x.startswith("right,index_pip_flexion,")),
                "")
    cells = line.split(",")
    check(len(cells) >= 8 and cells[2] == "4" and float(cells[3]) == 10.0 and
          abs(float(cells[4]) - 1.5) < 1e-9 and float(cells[5]) == 55.5 and
          abs(float(cells[6]) - 1.51) < 1e-9,
          "rom of a file written from the doc: %r" % line)
    # Bad files: refused with FILE:LINE: column C (NAME), never quoting the text.
    with open(path("mine.csv"), encoding="ascii") as f:
        text = f.read().split("\n")
    bad = list(text)
    bad[2] = bad[2].replace("55.5000", "nan", 1)
    with open(path("nan.csv"), "w", encoding="ascii") as f:
        f.write("\n".join(bad))
    p = run("rom", path("nan.csv"), expect=2)
    check(re.search(r"nan\.csv:3: column 15 \(right_index_pip_flexion_deg\)", p.stderr) is not None
          and "'nan'" not in p.stderr, "rom of a nan cell: %s" % p.stderr.strip())
    cols = text[0].split(",")
    cols[1], cols[2] = cols[2], cols[1]
    with open(path("order.csv"), "w", encoding="ascii") as f:
        f.write("\n".join([",".join(cols)] + text[1:]))
    p = run("rom", path("order.csv"), expect=2)
    check("column 2" in p.stderr, "rom of a reordered header: %s" % p.stderr.strip())


# ------------------------------------------------------------------------------------------
# Raw IMU CSV (docs/formats.md "Raw IMU CSV")


def test_raw_imu_csv():
    run("sim", "--seed", 2, "--duration", 12, "--imu-csv", path("imu.csv"))
    header, rows = doc.read_csv_rows(path("imu.csv"))
    check(",".join(header) == doc.IMU_HEADER, "imu.csv: header %s" % header)
    frames = []
    for n, r in enumerate(rows, 2):
        if not check(len(r) == 12, "imu.csv:%d: %d fields" % (n, len(r))):
            return
        key = (r[0], r[1])
        if not frames or frames[-1][0] != key:
            frames.append((key, []))
        frames[-1][1].append(r)
    last = {}
    for (t, side), units in frames:
        check(sorted(u[2] for u in units) == sorted(doc.SEGMENTS),
              "imu.csv t_s=%s %s: not the 18 units once each" % (t, side))
        check(float(t) >= last.get(side, -1e300) + 1e-6, "imu.csv: %s frame at %s not 1 us later"
              % (side, t))
        last[side] = float(t)
    check(frames[0][0] == ("0.000000", "left") and frames[1][0] == ("0.000000", "right"),
          "imu.csv: not left then right frames from t_s 0: %s" % [f[0] for f in frames[:2]])
    # At rest (the N-pose hold at the start) the specific force is g, up, and nothing turns.
    for r in frames[0][1] + frames[1][1]:
        g = math.sqrt(sum(float(v) ** 2 for v in r[6:9]))
        check(abs(g - 9.81) < 0.02, "imu.csv first frame %s: |acc| = %.4f m/s^2" % (r[2], g))
        check(all(abs(float(v)) < 1e-3 for v in r[3:6]), "imu.csv first frame %s: gyro %s at "
              "rest" % (r[2], r[3:6]))
    # The same samples with the doc's freedoms: units in another order, the left side's frames
    # before the right's, CR LF, spaces around fields, blank lines, other spellings of the same
    # numbers. solve must give the same poses.
    out = [" , ".join(header) + "\r\n"]
    for want in ("left", "right"):
        for (t, side), units in frames:
            if side != want:
                continue
            for u in reversed(units):
                cells = [u[0], u[1], u[2]] + ["%.17e" % float(v) for v in u[3:]]
                out.append(" " + ",\t".join(cells) + " \r\n")
            out.append("\r\n")
    with open(path("imu2.csv"), "w", encoding="ascii", newline="") as f:
        f.write("".join(out))
    run("solve", path("imu.csv"), "--out", path("p1.csv"))
    run("solve", path("imu2.csv"), "--out", path("p2.csv"))
    with open(path("p1.csv"), "rb") as a, open(path("p2.csv"), "rb") as b:
        one, two = a.read(), b.read()
    check(len(one) > 1000 and one == two,
          "solve of the same samples in another documented layout gives other poses")
    # Bad files: a unit twice, a frame without a unit.
    lines = open(path("imu.csv"), encoding="ascii").read().split("\n")
    twice = list(lines)
    twice[3] = twice[2]
    with open(path("twice.csv"), "w", encoding="ascii") as f:
        f.write("\n".join(twice))
    p = run("solve", path("twice.csv"), "--out", path("x.csv"), expect=2)
    check(re.search(r"twice\.csv:4:", p.stderr) is not None and "twice" in p.stderr,
          "a unit twice: %s" % p.stderr.strip())
    lacking = lines[:5] + lines[6:]
    with open(path("lacking.csv"), "w", encoding="ascii") as f:
        f.write("\n".join(lacking))
    p = run("solve", path("lacking.csv"), "--out", path("x.csv"), expect=2)
    check("lacking.csv:" in p.stderr and "thumb_proximal" in p.stderr,
          "a frame without a unit: %s" % p.stderr.strip())
    check(not os.path.exists(path("x.csv")), "solve wrote its output on error")


# ------------------------------------------------------------------------------------------
# Calibration file (docs/formats.md "Calibration file")

UNIT_KEYS = {"ranges", "accel", "gyro", "mag", "quality"}
QUALITY_KEYS = {"accel_residual_rms_fraction", "mag_residual_rms_fraction",
                "accel_coverage_fraction", "mag_coverage_fraction", "gyro_bias_norm_rad_s",
                "accepted", "reason"}
BODY_KEYS = {"hand_length_m", "hand_width_m", "forearm_length_m", "upper_arm_length_m",
             "shoulder_width_m"}
TIME_RE = r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ"
VERSION_RE = r"\d+\.\d+\.\d+"


def det3(m):
    return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
            m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
            m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))


def is_matrix(m):
    return isinstance(m, list) and len(m) == 3 and all(
        isinstance(r, list) and len(r) == 3 and all(isinstance(v, (int, float)) for v in r)
        for r in m)


def is_vec3(v):
    return isinstance(v, list) and len(v) == 3 and all(isinstance(c, (int, float)) for c in v)


def unit_quat(q):
    return isinstance(q, list) and len(q) == 4 and abs(math.sqrt(sum(c * c for c in q)) - 1) < 1e-6


def check_calibration_json(where, f, serial, side):
    check(set(f) <= {"schema", "version", "device", "created_utc", "library_version", "units",
                     "pose"}, where + ": keys %s" % sorted(f))
    check(f.get("schema") == "glovekit-calibration", where + ": schema")
    check(f.get("version") == "1.1", where + ": version %r" % f.get("version"))
    d = f.get("device", {})
    check(set(d) == {"serial", "side", "hardware_id", "firmware_version"}, where + ": device")
    check(d.get("serial") == serial and d.get("side") == side, where + ": device %s" % d)
    check(isinstance(d.get("hardware_id"), int) and 0 <= d["hardware_id"] < 1 << 32,
          where + ": hardware_id")
    check(re.fullmatch(VERSION_RE, str(d.get("firmware_version"))) is not None,
          where + ": firmware_version")
    check(re.fullmatch(TIME_RE, str(f.get("created_utc"))) is not None, where + ": created_utc")
    check(re.fullmatch(VERSION_RE, str(f.get("library_version"))) is not None,
          where + ": library_version")
    units = f.get("units", {})
    check(set(units) <= set(doc.SEGMENTS), where + ": unit names %s" % sorted(units))
    for name, u in units.items():
        w = "%s: units.%s" % (where, name)
        check(set(u) == UNIT_KEYS, w + ": keys %s" % sorted(u))
        r = u["ranges"]
        check(r["gyro_full_scale_dps"] in (250, 500, 1000, 2000) and
              r["accel_full_scale_g"] in (2, 4, 8, 16) and len(r["mag_asa"]) == 3 and
              all(isinstance(a, int) and 0 <= a <= 255 for a in r["mag_asa"]), w + ": ranges")
        for sensor, bias in (("accel", "bias_m_s2"), ("gyro", "bias_rad_s"), ("mag", "bias_uT")):
            s = u[sensor]
            keys = {"correction", bias} | ({"field_norm_uT"} if sensor == "mag" else set())
            check(set(s) == keys, w + ".%s: keys %s" % (sensor, sorted(s)))
            check(is_matrix(s["correction"]) and det3(s["correction"]) > 0,
                  w + ".%s.correction: not a 3x3 matrix with det > 0" % sensor)
            check(is_vec3(s[bias]), w + ".%s.%s" % (sensor, bias))
        check(0 <= u["mag"]["field_norm_uT"] <= 500, w + ".mag.field_norm_uT")
        q = u["quality"]
        check(set(q) == QUALITY_KEYS, w + ".quality: keys %s" % sorted(q))
        check(0 <= q["accel_coverage_fraction"] <= 1 and 0 <= q["mag_coverage_fraction"] <= 1 and
              q["accel_residual_rms_fraction"] >= 0 and q["mag_residual_rms_fraction"] >= 0,
              w + ".quality ranges")
        check(isinstance(q["accepted"], bool) and isinstance(q["reason"], str) and
              (q["reason"] == "" or not q["accepted"]), w + ".quality.accepted/reason")
    pose = f.get("pose")
    if pose is None:
        return
    check(set(pose) <= {"created_utc", "q_world_from_body_wxyz", "units", "body_measurements",
                        "hand_geometry"}, where + ": pose keys %s" % sorted(pose))
    check(re.fullmatch(TIME_RE, str(pose.get("created_utc"))) is not None,
          where + ": pose.created_utc")
    check(unit_quat(pose.get("q_world_from_body_wxyz")), where + ": pose.q_world_from_body_wxyz")
    for name, u in pose.get("units", {}).items():
        check(name in doc.SEGMENTS and set(u) == {"q_segment_from_imu_wxyz"} and
              unit_quat(u["q_segment_from_imu_wxyz"]), where + ": pose.units.%s" % name)
    if "body_measurements" in pose:
        check(set(pose["body_measurements"]) == BODY_KEYS, where + ": pose.body_measurements")
    if "hand_geometry" in pose:
        g = pose["hand_geometry"]
        check(set(g) == {"fingers", "thumb", "joint_radius_m"}, where + ": hand_geometry keys")
        check(set(g["fingers"]) == {"index", "middle", "ring", "little"} and all(
            set(v) == {"metacarpal_base_m", "mcp_m", "proximal_m", "intermediate_m", "distal_m"}
            and is_vec3(v["metacarpal_base_m"]) and is_vec3(v["mcp_m"])
            for v in g["fingers"].values()), where + ": hand_geometry.fingers")
        check(set(g["thumb"]) == {"cmc_m", "metacarpal_m", "proximal_m", "distal_m"},
              where + ": hand_geometry.thumb")
        check(set(g["joint_radius_m"]) == set(doc.JOINTS) - {"shoulder", "elbow"},
              where + ": hand_geometry.joint_radius_m keys")


# The example of docs/formats.md "Calibration file", for the simulated right glove.
DOC_EXAMPLE_UNIT = {
    "ranges": {"gyro_full_scale_dps": 2000, "accel_full_scale_g": 16, "mag_asa": [128, 128, 128]},
    "accel": {"correction": [[1.0021453378012646, -0.0031298374571028, 0.0012907361893331],
                             [-0.0031298374571028, 0.99735129081735, 0.0008276234501183],
                             [0.0012907361893331, 0.0008276234501183, 1.0040571826315539]],
              "bias_m_s2": [0.0712, -0.1345, 0.2211]},
    "gyro": {"correction": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
             "bias_rad_s": [0.0121, -0.0087, 0.0043]},
    "mag": {"correction": [[1.0712439017362012, 0.0213, -0.0104],
                           [0.0188, 0.9610317734221007, 0.0391],
                           [-0.0121, 0.0365, 1.0134097711239562]],
            "bias_uT": [12.5, -33.75, 41.0625], "field_norm_uT": 48.41296018551317},
    "quality": {"accel_residual_rms_fraction": 0.0018, "mag_residual_rms_fraction": 0.0094,
                "accel_coverage_fraction": 0.42, "mag_coverage_fraction": 0.86,
                "gyro_bias_norm_rad_s": 0.015533, "accepted": True, "reason": ""},
}


def test_calibration_file():
    # "Where": GLOVEKIT_CONFIG_DIR when set and not empty, else an absolute XDG_CONFIG_HOME's
    # glovekit/, else ~/.config/glovekit; missing directories are made with mode 0700.
    home = tempfile.mkdtemp(dir=TMP, prefix="home-")
    xdg = os.path.join(home, "xdg")
    env = dict(os.environ, GLOVEKIT_CONFIG_DIR="", XDG_CONFIG_HOME=xdg, HOME=home)
    p = run("calibrate", "sim://?motion=wizard&realtime=0", "--yes", env=env)
    config = os.path.join(xdg, "glovekit")
    check(os.path.isfile(os.path.join(config, "calibration-SIM-L-0001-left.json")),
          "with XDG_CONFIG_HOME=%s the file is not in its glovekit/: %s" % (xdg, p.stdout[-300:]))
    check(os.path.isdir(config) and stat.S_IMODE(os.stat(config).st_mode) == 0o700,
          "the config directory the store made is not mode 0700")
    env2 = dict(os.environ, GLOVEKIT_CONFIG_DIR="", XDG_CONFIG_HOME="relative/dir", HOME=home)
    run("calibrate", "sim://?motion=wizard&realtime=0", "--yes", "--steps", "gyro", env=env2)
    check(os.path.isfile(os.path.join(home, ".config", "glovekit",
                                      "calibration-SIM-R-0001-right.json")) and
          not os.path.exists(os.path.join(TMP, "relative")),
          "a relative XDG_CONFIG_HOME is not ignored for ~/.config/glovekit")
    version = run("--version").stdout.split()[-1]
    for serial, side in (("SIM-L-0001", "left"), ("SIM-R-0001", "right")):
        name = os.path.join(config, "calibration-%s-%s.json" % (serial, side))
        if not check(os.path.isfile(name), "calibrate saved no %s (%s)" % (name, p.stdout[-300:])):
            continue
        check(name in p.stdout, "calibrate does not name %s" % name)
        check(stat.S_IMODE(os.stat(name).st_mode) == 0o600, "%s: mode %o" %
              (name, stat.S_IMODE(os.stat(name).st_mode)))
        size = os.path.getsize(name)
        # docs/formats.md "Limits": a valid file with 18 units is about 35 KiB.
        check(30 * 1024 <= size <= 40 * 1024, "%s: %d bytes, docs say about 35 KiB" %
              (name, size))
        with open(name, encoding="utf-8") as f:
            saved = json.load(f)
        check_calibration_json(name, saved, serial, side)
        check(saved["library_version"] == version, "library_version %s, glovekit --version %s" %
              (saved["library_version"], version))
        check(sorted(saved["units"]) == sorted(doc.SEGMENTS) and "pose" in saved and
              "hand_geometry" in saved["pose"], "%s: not all 18 units and a pose" % name)

    # A file written from the doc's example: the device uses it; the recording's calibration
    # record carries it back (docs/recording.md), value for value.
    env, config = fresh_config()
    hello = doc.device_info(doc.split_frames(check_gkrec_hello())[0][0])
    mine = {"schema": "glovekit-calibration", "version": "1.1",
            "device": {"serial": hello["serial"], "side": hello["side"],
                       "hardware_id": hello["hardware_id"],
                       "firmware_version": "%d.%d.%d" % hello["firmware"]},
            "created_utc": "2026-12-13T11:05:42Z", "library_version": "0.3.0",
            "units": {"hand": DOC_EXAMPLE_UNIT},
            "pose": {"created_utc": "2026-12-13T11:09:03Z",
                     "q_world_from_body_wxyz": [0.9238795325112867, 0.0, 0.0, 0.3826834323650898],
                     "units": {"hand": {"q_segment_from_imu_wxyz": [0.7071067811865476,
                                                                    0.7071067811865475, 0.0,
                                                                    0.0]}},
                     "body_measurements": {"hand_length_m": 0.185, "hand_width_m": 0.085,
                                           "forearm_length_m": 0.265, "upper_arm_length_m": 0.3,
                                           "shoulder_width_m": 0.36}}}
    name = os.path.join(config, "calibration-%s-%s.json" % (hello["serial"], hello["side"]))
    with open(name, "w", encoding="utf-8") as f:
        json.dump(mine, f, indent=2)
    uri = "sim://?side=right&factory=0&realtime=0&frames=20"
    run("record", uri, path("mine.gkrec"), "--seconds", 1, env=env)
    with open(path("mine.gkrec"), "rb") as f:
        rec = doc.read_gkrec(f.read())
    # Records that name the same frame apply in file order: the last one for frame 1 holds from
    # the first frame (docs/recording.md "Calibration records").
    at_start = [doc.calibration_record(r["data"]) for r in rec.records
                if r["kind"] == doc.KIND_CALIBRATION and r["link"] == 0]
    at_start = [c for c in at_start if c["first_frame"] == 1]
    c = at_start[-1]
    check(c["sensor_source"] == 1 and c["pose_source"] == 1,
          "a host file from the doc: recorded sources %d, %d (1: host file)" %
          (c["sensor_source"], c["pose_source"]))
    check(c["unit_mask"] == 1 << doc.SEGMENTS.index("hand"),
          "a host file with the hand only: unit mask %#x" % c["unit_mask"])
    got = c["file"]
    hand = dict(got["units"].get("hand", {}))
    quality = hand.pop("quality", None)
    check(hand == {k: v for k, v in DOC_EXAMPLE_UNIT.items() if k != "quality"},
          "the hand's calibration read from the doc's example came back as %s" %
          json.dumps(hand)[:400])
    # docs/recording.md: the record carries the conversion in use, not the fits' figures.
    check(quality == {"accel_residual_rms_fraction": 0.0, "mag_residual_rms_fraction": 0.0,
                      "accel_coverage_fraction": 0.0, "mag_coverage_fraction": 0.0,
                      "gyro_bias_norm_rad_s": 0.0, "accepted": True, "reason": ""},
          "the recorded hand's quality: %s" % quality)
    check(all(u["quality"]["accepted"] is False and u["quality"]["reason"] == "not calibrated"
              for n, u in got["units"].items() if n != "hand"),
          "a unit the file lacks is recorded as calibrated")
    gp = got.get("pose", {})
    check(gp.get("q_world_from_body_wxyz") == mine["pose"]["q_world_from_body_wxyz"] and
          gp.get("units", {}).get("hand") == mine["pose"]["units"]["hand"],
          "the pose calibration came back as %s" % json.dumps(gp)[:400])

    # Damaged files: the glove opens and streams, uncalibrated; the message names the file and
    # the problem, never its text.
    text = json.dumps(mine, indent=2)
    for label, damaged, problem in (
            ("truncated", text[:len(text) // 2], "truncated"),
            ("unknown unit", text.replace('"hand": {\n      "ranges"', '"pinky_toe": {\n'
                                          '      "ranges"', 1), "unknown unit name"),
            ("a string for a number", text.replace("0.0712", '"0.0712"', 1),
             "expected a number, found string")):
        with open(name, "w", encoding="utf-8") as f:
            f.write(damaged)
        p = run("stream", uri, "--no-table", env=env)
        check(name in p.stderr and problem in p.stderr and "pinky_toe" not in p.stderr,
              "a calibration file with %s: %s" % (label, p.stderr.strip()[-600:]))
        with open(name, encoding="utf-8") as f:
            check(f.read() == damaged, "the damaged calibration file was changed")


def check_gkrec_hello():
    """The right simulated glove's hello, from a recording."""
    env, _ = fresh_config()
    run("record", "sim://?side=right&factory=0&realtime=0&frames=5", path("hello.gkrec"),
        "--seconds", 0.1, env=env)
    with open(path("hello.gkrec"), "rb") as f:
        return doc.read_gkrec(f.read()).links[0][1]


# ------------------------------------------------------------------------------------------
# Conventions (docs/frames.md, docs/joint-angles.md)

X, Y, Z = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
ARM = ["shoulder", "elbow"]
HAND_BELOW_WRIST = [j for j in doc.JOINTS if j not in ("shoulder", "elbow")]


def pose_frame(right_q):
    """The joints' q_body_from_joint of both sides from the right side's (left: the mirror)."""
    return {"right": right_q, "left": {j: doc.mirror_yz(q) for j, q in right_q.items()}}


def turned(base, joints, q):
    """base with `joints` turned by q (body axes, applied after their current orientation's
    parent turn: q * q_body_from_joint)."""
    out = dict(base)
    for j in joints:
        out[j] = doc.qmul(q, base[j])
    return out


def test_conventions():
    ident = (1.0, 0.0, 0.0, 0.0)
    forward = {j: ident for j in doc.JOINTS}
    # docs/frames.md: in the N-pose, right side +Z = body +Y, +Y = body +X, +X = body +Z.
    q_n = doc.quat_from_columns(Z, X, Y)
    npose = {j: q_n for j in doc.JOINTS}
    # ... left side +Z = body +Y, +Y = body -X, +X = body -Z: the mirror image.
    q_nl = doc.quat_from_columns((0, 0, -1), (-1, 0, 0), Y)
    check(max(abs(a - b) for a, b in zip(q_nl, doc.mirror_yz(q_n))) < 1e-12,
          "docs/frames.md's left N-pose is not the mirror of its right N-pose")
    index_below_pip = ["index_intermediate", "index_distal", "index_tip"]
    index_below_mcp = ["index_proximal"] + index_below_pip
    below_elbow = ["elbow"] + HAND_BELOW_WRIST  # the forearm (elbow row) and everything below
    below_wrist = HAND_BELOW_WRIST
    frames = [
        # (what, right-side joints, forward angles, anatomical angles) angles: {dof: deg}
        ("forward pose", forward, {}, {"shoulder_flexion": 90, "shoulder_internal_rotation": 90}),
        ("N-pose", npose, {"shoulder_elevation": -90, "shoulder_rotation": -90}, {}),
        # index PIP flexion: the intermediate about the proximal's -X, + towards the palm.
        ("index PIP +30", turned(forward, index_below_pip, doc.qaxis((-1, 0, 0), 30)),
         {"index_pip_flexion": 30}, {"shoulder_flexion": 90, "shoulder_internal_rotation": 90,
                                     "index_pip_flexion": 30}),
        # hyperextended 30 deg: beyond the default limit (-5), and never clipped from poses.
        ("index PIP -30", turned(forward, index_below_pip, doc.qaxis((-1, 0, 0), -30)),
         {"index_pip_flexion": -30}, None),
        ("index MCP +40", turned(forward, index_below_mcp, doc.qaxis((-1, 0, 0), 40)),
         {"index_mcp_flexion": 40}, None),
        # MCP abduction about the hand's +Y: forward + towards the thumb.
        ("index MCP abduction +15", turned(forward, index_below_mcp, doc.qaxis(Y, 15)),
         {"index_mcp_abduction": 15}, None),
        ("ring MCP abduction +15", turned(forward, ["ring_proximal", "ring_intermediate",
                                                    "ring_distal", "ring_tip"], doc.qaxis(Y, 15)),
         {"ring_mcp_abduction": 15}, None),
        # elbow flexion about the upper arm's +Y.
        ("elbow +30", turned(forward, below_elbow, doc.qaxis(Y, 30)), {"elbow_flexion": 30},
         None),
        # wrist flexion about the forearm's -X.
        ("wrist +25", turned(forward, below_wrist, doc.qaxis((-1, 0, 0), 25)),
         {"wrist_flexion": 25}, None),
        # elbow supination about the forearm's -Z: + turns the palm up.
        ("supination +20", turned(forward, below_elbow, doc.qaxis((0, 0, -1), 20)),
         {"elbow_supination": 20}, None),
    ]
    # Positions: any within 100 m (export reads them, the angles come from orientations).
    lines = [doc.POSE_HEADER]
    for k, (_, joints, _, _) in enumerate(frames):
        for side, qs in (("left", pose_frame(joints)["left"]), ("right", joints)):
            for j in doc.JOINTS:
                q = qs[j]
                lines.append("%.6f,%s,%s,%.6f,%.6f,%.6f,%.9f,%.9f,%.9f,%.9f" % (
                    0.01 * k, side, j, 0.0, 0.0, -0.1 * (1 + doc.JOINTS.index(j)), *q))
    with open(path("poses.csv"), "w", encoding="ascii") as f:
        f.write("\n".join(lines) + "\n")
    # Palm down in the forward pose, fingers forward: the flexed index tip bends down.
    tip = doc.rotate(doc.qaxis((-1, 0, 0), 30), (0, 0, -1))
    check(tip[1] < 0, "docs' PIP axis (-X) and sign do not curl the finger towards the palm")
    thumb = doc.rotate(doc.qaxis(Y, 15), (0, 0, -1))
    check(thumb[0] < 0, "docs' abduction axis (+Y) does not move the right index to the thumb "
          "(-X for a right hand palm down)")
    results = {}
    for convention in ("forward", "anatomical"):
        for limits in ("clamp", "measure"):
            out = "angles-%s-%s.csv" % (convention, limits)
            run("export", path("poses.csv"), "--format", "angles", "--convention", convention,
                "--limits", limits, "--out", path(out))
            results[(convention, limits)] = read_angles(out, convention)
    names = {c: doc.DOFS[c] for c in ("forward", "anatomical")}
    for (convention, limits), table in results.items():
        check(len(table) == len(frames), "%s: %d rows for %d frames" %
              (convention, len(table), len(frames)))
        for (what, _, fw, an), (_, values, masks) in zip(frames, table):
            want = fw if convention == "forward" else an
            if want is None:
                continue
            for s, side in enumerate(("left", "right")):
                for d, dof in enumerate(names[convention]):
                    got = values[27 * s + d]
                    expected = want.get(dof, 0.0)
                    check(abs(got - expected) < 0.01,
                          "%s, %s side, %s convention (--limits %s): %s = %.4f, docs say %g" %
                          (what, side, convention, limits, dof, got, expected))
                check(masks[s] == (1 << 27) - 1, "%s %s: validity %d" % (what, side, masks[s]))
    check_shoulder()
    check_pose_csv_validity()
    # The simulator's default motion starts in the N-pose (docs/calibration.md): its truth's
    # first frame has every joint frame of both sides as docs/frames.md gives the N-pose (the
    # thumb's orientation is the model's own, docs/calibration.md "The thumb").
    run("sim", "--seed", 1, "--duration", 0.05, "--truth", path("n.csv"))
    first = read_pose_csv("n.csv")[:2]
    want_q = {"right": q_n, "left": q_nl}
    for t, side, joints, _ in first:
        for j, (_, q) in joints.items():
            if j.startswith("thumb"):
                continue
            d = min(max(abs(a - b) for a, b in zip(q, want_q[side])),
                    max(abs(a + b) for a, b in zip(q, want_q[side])))
            check(d < 2e-6, "sim --truth t=0 %s %s: q %s is not docs/frames.md's N-pose %s" %
                  (side, j, q, want_q[side]))
    with open(os.path.join(SOURCE, "docs", "formats.md"), encoding="utf-8") as f:
        example = re.search(r"\n    (0\.000000,left,palm,[^\n]*)\n", f.read())
    with open(path("n.csv"), encoding="ascii") as f:
        check(example is not None and f.read().split("\n")[1] == example.group(1),
              "docs/formats.md's pose CSV example row is not sim --truth's first row")
    # The simulator's fist (its truth, through export): the fingers flex positively.
    run("sim", "--seed", 1, "--duration", 4, "--motion", "fist", "--side", "right", "--truth",
        path("fist.csv"))
    run("export", path("fist.csv"), "--format", "angles", "--out", path("fist-angles.csv"))
    table = read_angles("fist-angles.csv", "forward", ("right",))
    for dof in ("index_mcp_flexion", "index_pip_flexion", "little_dip_flexion"):
        d = doc.DOFS["forward"].index(dof)
        lo = min(v[d] for _, v, _ in table)
        hi = max(v[d] for _, v, _ in table)
        check(hi > 30 and lo > -2, "fist: %s from %.1f to %.1f deg, docs: flexion positive" %
              (dof, lo, hi))


def mat(q):
    w, x, y, z = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]


def mmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def transpose(a):
    return [list(r) for r in zip(*a)]


def anatomical_shoulder(q_body_from_upper_arm):
    """docs/joint-angles.md "The shoulder in detail", steps 1-3, as written there."""
    r_n = mat(doc.qmul(doc.qmul(doc.qaxis(X, -90), doc.qaxis((0, -1, 0), 0)), doc.qaxis(Z, -90)))
    d = mmul(mat(q_body_from_upper_arm), transpose(r_n))
    # ISB thorax axes: X anterior (body -Z), Y superior (body +Y), Z right (body +X).
    b = [[0, 0, -1], [0, 1, 0], [1, 0, 0]]  # rows: the ISB axes in body coordinates
    d_isb = mmul(mmul(b, d), transpose(b))
    # D = Rz(flexion) Rx(-abduction) Ry(internal rotation): the Z-X-Y decomposition.
    x = math.asin(max(-1.0, min(1.0, d_isb[2][1])))
    flexion = math.atan2(-d_isb[0][1], d_isb[1][1])
    rotation = math.atan2(-d_isb[2][0], d_isb[2][2])
    return math.degrees(flexion), -math.degrees(x), math.degrees(rotation)


def check_shoulder():
    """The forward shoulder R = Rx(elevation) R(-Y)(abduction) Rz(rotation) in body axes, and
    the anatomical angles by the doc's own three steps, on a few arm orientations; the forward
    pose gives 90, 0, 90 and the simulator's rest pose (-1.45, 0.08, -1.45 rad) 6.9, 4.6, 6.9."""
    rest = (math.degrees(-1.45), math.degrees(0.08), math.degrees(-1.45))
    cases = [rest, (20, 30, -50), (-120, 10, -100), (-60, 45, -30), (0, 0, 0)]
    lines = [doc.POSE_HEADER]
    for k, (e, a, r) in enumerate(cases):
        q = doc.qmul(doc.qmul(doc.qaxis(X, e), doc.qaxis((0, -1, 0), a)), doc.qaxis(Z, r))
        for side in ("left", "right"):
            qs = q if side == "right" else doc.mirror_yz(q)
            for j in doc.JOINTS:
                lines.append("%.6f,%s,%s,0,0,%.6f,%.9f,%.9f,%.9f,%.9f" %
                             (0.01 * k, side, j, -0.1 * (1 + doc.JOINTS.index(j)), *qs))
    with open(path("shoulder.csv"), "w", encoding="ascii") as f:
        f.write("\n".join(lines) + "\n")
    for convention in ("forward", "anatomical"):
        run("export", path("shoulder.csv"), "--format", "angles", "--convention", convention,
            "--out", path("shoulder-%s.csv" % convention))
    fw = read_angles("shoulder-forward.csv", "forward")
    an = read_angles("shoulder-anatomical.csv", "anatomical")
    for (e, a, r), (_, f_values, _), (_, a_values, _) in zip(cases, fw, an):
        q = doc.qmul(doc.qmul(doc.qaxis(X, e), doc.qaxis((0, -1, 0), a)), doc.qaxis(Z, r))
        want = anatomical_shoulder(q)
        for s, side in enumerate(("left", "right")):
            got_f = f_values[27 * s:27 * s + 3]
            got_a = a_values[27 * s:27 * s + 3]
            check(max(abs(x - y) for x, y in zip(got_f, (e, a, r))) < 0.01,
                  "shoulder %s %s: forward angles %s" % ((e, a, r), side, got_f))
            check(max(abs(x - y) for x, y in zip(got_a, want)) < 0.01,
                  "shoulder %s %s: anatomical %s, docs/joint-angles.md's steps give %s" %
                  ((e, a, r), side, got_a, tuple(round(v, 4) for v in want)))
    rest = an[0][1][27:30]
    check(max(abs(x - y) for x, y in zip(rest, (6.9, 4.6, 6.9))) < 0.05,
          "the simulator's rest pose reads %s anatomically; docs/joint-angles.md: 6.9, 4.6, 6.9"
          % rest)
    fwd = an[4][1][27:30]
    check(max(abs(x - y) for x, y in zip(fwd, (90, 0, 90))) < 0.01,
          "the forward pose reads %s anatomically; docs: 90, 0, 90" % fwd)


def check_pose_csv_validity():
    """docs/formats.md "Angles CSV": from a pose CSV an angle is valid where its segments have a
    row (the distal read from `index_tip` when `index_distal` has none); else it holds the
    side's previous value and its bit is clear."""
    ident = (1.0, 0.0, 0.0, 0.0)
    flexed = {j: ident for j in doc.JOINTS}
    for j in ("index_intermediate", "index_distal", "index_tip"):
        flexed[j] = doc.qaxis((-1, 0, 0), 30)
    frames = [(flexed, ()), ({j: ident for j in doc.JOINTS}, ("index_distal",)),
              ({j: ident for j in doc.JOINTS}, ("index_intermediate",))]
    lines = [doc.POSE_HEADER]
    for k, (qs, missing) in enumerate(frames):
        for j in doc.JOINTS:
            if j in missing:
                continue
            lines.append("%.6f,right,%s,0,0,%.6f,%.9f,%.9f,%.9f,%.9f" %
                         (0.01 * k, j, -0.1 * (1 + doc.JOINTS.index(j)), *qs[j]))
    with open(path("missing.csv"), "w", encoding="ascii") as f:
        f.write("\n".join(lines) + "\n")
    run("export", path("missing.csv"), "--format", "angles", "--out", path("missing-a.csv"))
    table = read_angles("missing-a.csv", "forward", ("right",))
    pip, dip = 13, 14
    all_valid = (1 << 27) - 1
    check(len(table) == 3, "missing.csv: %d rows" % len(table))
    if len(table) == 3:
        check(table[0][2][0] == all_valid and abs(table[0][1][pip] - 30) < 0.01,
              "frame 0: PIP %.3f, mask %d" % (table[0][1][pip], table[0][2][0]))
        check(table[1][2][0] == all_valid and abs(table[1][1][pip]) < 0.01 and
              abs(table[1][1][dip]) < 0.01,
              "without index_distal (its tip has a row): PIP %.3f DIP %.3f mask %d" %
              (table[1][1][pip], table[1][1][dip], table[1][2][0]))
        check(table[2][2][0] == all_valid & ~(1 << pip) & ~(1 << dip),
              "without index_intermediate: mask %d, PIP and DIP bits should be clear" %
              table[2][2][0])
        check(abs(table[2][1][pip] - table[1][1][pip]) < 0.01,
              "without index_intermediate the PIP does not hold the previous value: %.3f" %
              table[2][1][pip])


def main():
    global GLOVEKIT, SOURCE, TMP
    GLOVEKIT, SOURCE, case = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2]), sys.argv[3]
    TMP = tempfile.mkdtemp(prefix="gk-docs-%s-" % case)
    try:
        globals()["test_" + case]()
    finally:
        if not failures:
            shutil.rmtree(TMP, ignore_errors=True)
    if failures:
        print("%s: %d failure(s); files in %s" % (case, len(failures), TMP))
        sys.exit(1)
    print("%s: ok" % case)


if __name__ == "__main__":
    main()
