# SPDX-License-Identifier: Apache-2.0
"""Readers and writers of GloveKit's files written only from the docs' text, for the docs.format_*
tests (tests/docs/formats_test.py), and the one CRC-32C and COBS framing of docs/protocol.md that
every docs test uses (the doc glove, doc_glove.py; the service client, svc_wire.py: the service
protocol shares the glove protocol's framing). Nothing here imports the project's code: every
offset, field order, unit and rule is the one docs/recording.md, docs/protocol.md,
docs/formats.md and docs/joint-angles.md state, so that where the code and the docs part, a test
fails.
"""
import json
import math
import struct

# --- docs/protocol.md "CRC": CRC-32C, reflected polynomial 0x82F63B78, init and xorout 0xFFFFFFFF.
_CRC_TABLE = []
for _n in range(256):
    _c = _n
    for _ in range(8):
        _c = (_c >> 1) ^ 0x82F63B78 if _c & 1 else _c >> 1
    _CRC_TABLE.append(_c)


def crc32c(data, crc=0):
    crc ^= 0xFFFFFFFF
    for b in data:
        crc = _CRC_TABLE[(crc ^ b) & 0xFF] ^ (crc >> 8)
    return crc ^ 0xFFFFFFFF


assert crc32c(b"123456789") == 0xE3069283  # the check value docs/protocol.md gives


# --- docs/protocol.md "Framing": 0x00 COBS(packet || crc32c as u32 LE) 0x00.
def cobs_encode(data):
    """Canonical COBS: pieces of <= 253 non-zero bytes get code k + 1 (a zero implied after
    them), a run of 254 gets 0xFF (no zero implied), and no empty block after a final 0xFF."""
    out = bytearray([0])
    code_at, code, last_was_run = 0, 1, False
    for b in data:
        last_was_run = False
        if b == 0:
            out[code_at] = code
            code_at, code = len(out), 1
            out.append(0)
        else:
            out.append(b)
            code += 1
            if code == 0xFF:
                out[code_at] = code
                code_at, code = len(out), 1
                out.append(0)
                last_was_run = True
    if last_was_run:
        out.pop()
    else:
        out[code_at] = code
    return bytes(out)


def frame(packet):
    """0x00 COBS(packet || crc32c(packet) as u32 LE) 0x00."""
    return b"\x00" + cobs_encode(packet + struct.pack("<I", crc32c(packet))) + b"\x00"


def cobs_decode(body):
    """Each block: code byte k+1, then k bytes, then an implied 0x00 unless k = 254 or at the end."""
    out = bytearray()
    i = 0
    while i < len(body):
        code = body[i]
        if code == 0 or i + code > len(body):
            raise ValueError("bad COBS code at %d" % i)
        out += body[i + 1:i + code]
        i += code
        if code != 0xFF and i < len(body):
            out.append(0)
    return bytes(out)


def split_frames(stream):
    """Decoded packets (CRC checked) of a byte stream; returns (packets, bad_frames)."""
    packets, bad = [], 0
    for piece in bytes(stream).split(b"\x00"):
        if not piece:
            continue  # an empty frame between two delimiters, or idle fill
        try:
            data = cobs_decode(piece)
        except ValueError:
            bad += 1
            continue
        if len(data) < 6 or crc32c(data[:-4]) != struct.unpack("<I", data[-4:])[0]:
            bad += 1
            continue
        packets.append(data[:-4])
    return packets, bad


DEVICE_INFO, RAW_SAMPLES = 0x01, 0x02


def device_info(packet):
    """docs/protocol.md "DEVICE_INFO (0x01)": the fields the tests compare."""
    if packet[1] != DEVICE_INFO:
        raise ValueError("not a DEVICE_INFO packet (type 0x%02x)" % packet[1])
    p = packet[2:]
    serial = p[12:36].split(b"\x00", 1)[0].decode("ascii")
    return {"protocol": (p[0], p[1]), "firmware": (p[4], p[5], struct.unpack("<H", p[6:8])[0]),
            "hardware_id": struct.unpack("<I", p[8:12])[0], "serial": serial,
            "side": "left" if p[36] == 0 else "right", "unit_count": p[39],
            "rate_hz": struct.unpack("<H", p[40:42])[0],
            "accel_ng_per_lsb": struct.unpack("<I", p[54:58])[0],
            "mag_nuT_per_lsb": struct.unpack("<I", p[58:62])[0],
            "gyro_ndps_per_lsb": struct.unpack("<I", p[50:54])[0],
            "segments": [p[66 + 3 * i] for i in range(p[39])]}


def raw_samples(packet):
    """docs/protocol.md "RAW_SAMPLES (0x02)": seq, t_us, and per unit the counts as sent."""
    p = packet[2:]
    seq, t_us, flags, count = struct.unpack_from("<IQBB", p, 0)
    units = []
    for i in range(count):
        v = struct.unpack_from("<9hB", p, 14 + 19 * i)
        units.append({"accel": v[0:3], "gyro": v[3:6], "mag": v[6:9], "status": v[9]})
    return {"seq": seq, "t_us": t_us, "flags": flags, "units": units}


# --- docs/recording.md "Layout".
GKREC_MAGIC = bytes([0x47, 0x4B, 0x52, 0x45, 0x43, 0x0D, 0x0A, 0x1A])
KIND_WIRE, KIND_CALIBRATION = 0, 1


class Gkrec:
    def __init__(self):
        self.major, self.minor = 1, 1
        self.start_ns = 0
        self.links = []    # (name, hello bytes)
        self.records = []  # dicts: link, kind, host_ns, data, offset


def read_gkrec(data):
    """Parses a whole .gkrec; raises ValueError(offset, what) at the first damage."""
    if len(data) < 24 or data[:8] != GKREC_MAGIC:
        raise ValueError(0, "magic")
    rec = Gkrec()
    rec.major, rec.minor = data[8], data[9]
    links, header_size = struct.unpack_from("<HI", data, 10)
    rec.start_ns = struct.unpack_from("<q", data, 16)[0]
    if not 1 <= links <= 8:
        raise ValueError(0, "link count %d" % links)
    if header_size > len(data) or crc32c(data[:header_size - 4]) != struct.unpack_from(
            "<I", data, header_size - 4)[0]:
        raise ValueError(0, "header CRC")
    at = 24
    for _ in range(links):
        n = struct.unpack_from("<H", data, at)[0]
        name = data[at + 2:at + 2 + n].decode("utf-8")
        at += 2 + n
        n = struct.unpack_from("<H", data, at)[0]
        hello = data[at + 2:at + 2 + n]
        at += 2 + n
        rec.links.append((name, hello))
    if at != header_size - 4:
        raise ValueError(0, "header size %d, fields end at %d" % (header_size, at + 4))
    at = header_size
    while at < len(data):
        if at + 16 > len(data):
            raise ValueError(at, "truncated record header")
        link, kind, n, host_ns, crc = struct.unpack_from("<BBHqI", data, at)
        payload = data[at + 16:at + 16 + n]
        if n == 0 or len(payload) != n:
            raise ValueError(at, "truncated record")
        if crc32c(data[at:at + 12] + payload) != crc:
            raise ValueError(at, "record CRC")
        if link >= links:
            raise ValueError(at, "link %d" % link)
        rec.records.append({"link": link, "kind": kind, "host_ns": host_ns, "data": payload,
                            "offset": at})
        at += 16 + n
    return rec


def write_gkrec(rec):
    """The file docs/recording.md describes, from a Gkrec (CRCs computed here)."""
    body = bytearray()
    for name, hello in rec.links:
        raw = name.encode("utf-8")
        body += struct.pack("<H", len(raw)) + raw + struct.pack("<H", len(hello)) + hello
    header_size = 24 + len(body) + 4
    head = bytearray(GKREC_MAGIC) + bytes([rec.major, rec.minor])
    head += struct.pack("<HIq", len(rec.links), header_size, rec.start_ns) + body
    out = head + struct.pack("<I", crc32c(head))
    for r in rec.records:
        first = struct.pack("<BBHq", r["link"], r["kind"], len(r["data"]), r["host_ns"])
        out += first + struct.pack("<I", crc32c(first + r["data"])) + r["data"]
    return bytes(out)


def calibration_record(payload):
    """docs/recording.md "Calibration records": the 24-byte head, then a calibration file."""
    if len(payload) < 24:
        raise ValueError("calibration record of %d bytes" % len(payload))
    version, changed, sensor_source, pose_source = payload[0], payload[1], payload[2], payload[3]
    unit_mask, first_frame, frames_before = struct.unpack_from("<IQQ", payload, 4)
    return {"version": version, "changed": changed, "sensor_source": sensor_source,
            "pose_source": pose_source, "unit_mask": unit_mask, "first_frame": first_frame,
            "frames_before": frames_before,
            "file": json.loads(payload[24:].decode("utf-8"))}


# --- docs/formats.md "Pose CSV" and docs/frames.md.
JOINTS = ["palm", "wrist"] + ["thumb_" + j for j in ("metacarpal", "proximal", "distal", "tip")] + [
    f + "_" + j for f in ("index", "middle", "ring", "little")
    for j in ("metacarpal", "proximal", "intermediate", "distal", "tip")] + ["shoulder", "elbow"]
assert len(JOINTS) == 28
POSE_HEADER = "t_s,side,joint,px_m,py_m,pz_m,qw,qx,qy,qz"

# --- docs/formats.md "Raw IMU CSV".
SEGMENTS = ["upper_arm", "forearm", "hand", "thumb_metacarpal", "thumb_proximal", "thumb_distal"] + [
    f + "_" + p for f in ("index", "middle", "ring", "little")
    for p in ("proximal", "intermediate", "distal")]
assert len(SEGMENTS) == 18
IMU_HEADER = ("t_s,side,unit,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,"
              "mag_x_uT,mag_y_uT,mag_z_uT")

# --- docs/joint-angles.md "Every angle": the 27 slots' names per convention.
_FINGER_DOFS = [f + "_" + d for f in ("index", "middle", "ring", "little")
                for d in ("mcp_flexion", "mcp_abduction", "pip_flexion", "dip_flexion")]
_THUMB_DOFS = ["thumb_cmc_flexion", "thumb_cmc_abduction", "thumb_mcp_flexion", "thumb_ip_flexion"]
DOFS = {
    "forward": ["shoulder_elevation", "shoulder_abduction", "shoulder_rotation", "elbow_flexion",
                "elbow_supination", "wrist_flexion", "wrist_deviation"] + _THUMB_DOFS +
               _FINGER_DOFS,
    "anatomical": ["shoulder_flexion", "shoulder_abduction", "shoulder_internal_rotation",
                   "elbow_flexion", "forearm_pronation", "wrist_flexion", "wrist_ulnar_deviation"] +
                  _THUMB_DOFS + _FINGER_DOFS,
}
assert all(len(v) == 27 for v in DOFS.values())


def angles_header(convention, sides=("left", "right")):
    cols = ["t_s"]
    for side in sides:
        cols += ["%s_%s_deg" % (side, d) for d in DOFS[convention]]
    cols += ["%s_dof_valid" % side for side in sides]
    return cols


def read_csv_rows(path):
    with open(path, encoding="ascii", newline="") as f:
        lines = f.read().split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return lines[0].split(","), [line.split(",") for line in lines[1:]]


# --- Quaternions (w, x, y, z), Hamilton (docs/frames.md).
def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def qaxis(axis, deg):
    n = math.sqrt(sum(c * c for c in axis))
    h = math.radians(deg) / 2
    return (math.cos(h),) + tuple(math.sin(h) * c / n for c in axis)


def quat_from_columns(x, y, z):
    """The rotation whose columns (the frame's axes in the outer frame) are x, y, z."""
    m = [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]]
    t = m[0][0] + m[1][1] + m[2][2]
    if t > 0:
        s = math.sqrt(t + 1) * 2
        return (s / 4, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s)
    i = max(range(3), key=lambda k: m[k][k])
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(1 + m[i][i] - m[j][j] - m[k][k]) * 2
    q = [0.0] * 4
    q[0] = (m[k][j] - m[j][k]) / s
    q[1 + i] = s / 4
    q[1 + j] = (m[j][i] + m[i][j]) / s
    q[1 + k] = (m[k][i] + m[i][k]) / s
    return tuple(q)


def mirror_yz(q):
    """M R M with M = diag(-1, 1, 1): the left side of docs/joint-angles.md "The left side"."""
    w, x, y, z = q
    return (w, x, -y, -z)


def rotate(q, v):
    w, x, y, z = qmul(qmul(q, (0.0,) + tuple(v)), (q[0], -q[1], -q[2], -q[3]))
    return (x, y, z)


# --- docs/formats.md "Calibration blob (device copy)".
BLOB_MAGIC = 0x4C434B47


class _Reader:
    def __init__(self, data, at):
        self.data, self.at = data, at

    def take(self, fmt):
        v = struct.unpack_from("<" + fmt, self.data, self.at)
        self.at += struct.calcsize("<" + fmt)
        return v if len(v) > 1 else v[0]

    def text(self):
        n = self.take("B")
        s = self.data[self.at:self.at + n]
        if len(s) != n:
            raise ValueError("text runs past the end")
        self.at += n
        return s.decode("utf-8")


def read_blob(data):
    """The header, then the body in the documented order; raises ValueError on damage."""
    if len(data) < 16:
        raise ValueError("shorter than the header")
    magic, major, minor, flags, length, crc = struct.unpack_from("<IBBHII", data, 0)
    if magic != BLOB_MAGIC:
        raise ValueError("magic %#x" % magic)
    if length < 16 or length > len(data):
        raise ValueError("length %d" % length)
    if crc32c(data[:12] + data[16:length]) != crc:
        raise ValueError("CRC")
    r = _Reader(data[:length], 16)
    blob = {"version": (major, minor), "flags": flags, "length": length}
    blob["side"] = r.take("B")
    blob["serial"] = r.text()
    blob["created"] = r.take("q")
    blob["library_version"] = r.text()
    blob["firmware_version"] = r.text()
    blob["hardware_id"] = r.take("I")
    mask = blob["unit_mask"] = r.take("I")
    units = {}
    for s in range(32):
        if not mask & (1 << s):
            continue
        u = {"gyro_range": r.take("B"), "accel_range": r.take("B"), "asa": r.take("3B")}
        for sensor in ("accel", "gyro", "mag"):
            u[sensor] = {"correction": r.take("9f"), "bias": r.take("3f")}
        u["field_norm_uT"] = r.take("f")
        u["quality"] = r.take("5f")
        u["accepted"] = r.take("B")
        u["reason"] = r.text()
        units[s] = u
    blob["units"] = units
    blob["pose_present"] = r.take("B")
    if blob["pose_present"]:
        pose = {"created": r.take("q"), "q_world_from_body": r.take("4f")}
        pmask = pose["unit_mask"] = r.take("I")
        pose["units"] = {s: r.take("4f") for s in range(32) if pmask & (1 << s)}
        blob["pose"] = pose
    blob["end"] = r.at
    return blob
