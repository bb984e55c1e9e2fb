# SPDX-License-Identifier: Apache-2.0
"""The service protocol as docs/service-protocol.md writes it, from that page's text alone.

An outsider's codec (Python stdlib only): the framing (COBS, CRC-32C: the glove protocol's, as
the page says, from doc_formats.py), the packet header, the field notation of "Fields", the
enums, and the messages' byte tables. Used by
tests/docs/service_doc_test.py against a running glovekitd; it shares no code with
sdk/src/protocol, so where it and the service disagree one of them disagrees with the page.
"""
import os
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import doc_formats  # noqa: E402
from doc_formats import cobs_encode, crc32c  # noqa: E402,F401  (w.cobs_encode in the tests)

MAJOR, MINOR = 1, 3
MAGIC = 0x56534B47  # "G K S V"
MAX_PACKET_BYTES = 8192
MAX_FRAME_BYTES = 8231

# "Messages": client to service 0x01..0x3F, service to client 0x40..0x7F.
HELLO, REQUEST, PING = 0x01, 0x02, 0x03
WELCOME, REFUSED, FRAME, POSE, LINK_STATE, GAP, EVENT, REPLY, PONG, BYE = range(0x40, 0x4A)
TYPE_NAMES = {HELLO: "HELLO", REQUEST: "REQUEST", PING: "PING", WELCOME: "WELCOME",
              REFUSED: "REFUSED", FRAME: "FRAME", POSE: "POSE", LINK_STATE: "LINK_STATE",
              GAP: "GAP", EVENT: "EVENT", REPLY: "REPLY", PONG: "PONG", BYE: "BYE"}

# "Enums".
REFUSAL = {1: "VERSION", 2: "TOKEN", 3: "FULL", 4: "BUSY", 5: "MALFORMED", 6: "PERMISSION"}
BYE_REASON = {1: "SHUTDOWN", 2: "PROTOCOL_ERROR", 3: "DEVICE_CLOSED"}
LINK_STATES = {0: "CONNECTED", 1: "STREAMING", 2: "DISCONNECTED", 3: "RECONNECTING", 4: "ENDED",
               5: "WRONG_GLOVE"}
EVENT_KINDS = {1: "CLIENT_CONNECTED", 2: "CLIENT_DISCONNECTED", 3: "CALIBRATION_STARTED",
               4: "CALIBRATION_FINISHED", 5: "CALIBRATION_CANCELLED", 6: "CALIBRATION_SAVED",
               7: "CALIBRATION_LOADED", 8: "CALIBRATION_RESET", 9: "RECORDING_STARTED",
               10: "RECORDING_STOPPED", 11: "SETTING_CHANGED", 12: "RECENTERED"}
WANT_FRAMES, WANT_POSES, WANT_EVENTS = 0x01, 0x02, 0x04
CAP_RING = 0x01
UNITS, JOINTS, ANGLES = 18, 28, 27


class WireError(Exception):
    pass


# ---- CRC-32C and COBS ("Framing and CRC"): the glove protocol's, in doc_formats.py ------------
def cobs_decode(data):
    try:
        return doc_formats.cobs_decode(data)
    except ValueError as e:
        raise WireError(f"COBS: {e}") from None


frame_packet = doc_formats.frame  # 0x00 COBS(packet || CRC-32C) 0x00, as the glove protocol


def unframe(cobs_bytes):
    """COBS bytes between two delimiters -> the packet (CRC checked)."""
    raw = cobs_decode(cobs_bytes)
    if len(raw) < 7:
        raise WireError(f"{len(raw)} decoded bytes, fewer than header + CRC")
    packet, crc = raw[:-4], struct.unpack("<I", raw[-4:])[0]
    if crc32c(packet) != crc:
        raise WireError("CRC mismatch")
    return packet


# The worked example of the page, byte for byte.
_PING_EXAMPLE = bytes.fromhex("01020308070605040302010" "0CA9A3B00000000")
assert frame_packet(_PING_EXAMPLE) == bytes.fromhex(
    "000C0102030807060504030201" "04CA9A3B010101" "05512DF637" "00")


# ---- Fields ("Fields") --------------------------------------------------------------------------
class Reader:
    def __init__(self, packet, offset=3):
        self.b = packet
        self.o = offset

    def take(self, n, what):
        if self.o + n > len(self.b):
            raise WireError(f"{what}: the bytes end inside the field (offset {self.o})")
        v = self.b[self.o:self.o + n]
        self.o += n
        return v

    def u8(self, what="u8"):
        return self.take(1, what)[0]

    def u16(self, what="u16"):
        return struct.unpack("<H", self.take(2, what))[0]

    def u32(self, what="u32"):
        return struct.unpack("<I", self.take(4, what))[0]

    def u64(self, what="u64"):
        return struct.unpack("<Q", self.take(8, what))[0]

    def i32(self, what="i32"):
        return struct.unpack("<i", self.take(4, what))[0]

    def i64(self, what="i64"):
        return struct.unpack("<q", self.take(8, what))[0]

    def f32(self, what="f32"):
        return struct.unpack("<f", self.take(4, what))[0]

    def f64(self, what="f64"):
        return struct.unpack("<d", self.take(8, what))[0]

    def f32s(self, k, what="f32[]"):
        return list(struct.unpack(f"<{k}f", self.take(4 * k, what)))

    def boolean(self, what="bool"):
        v = self.u8(what)
        if v not in (0, 1):
            raise WireError(f"{what}: bool {v}")
        return v == 1

    def enum(self, values, what="enum"):
        v = self.u8(what)
        if v not in values:
            raise WireError(f"{what}: enum value {v} not in {sorted(values)}")
        return v

    def result(self, what="result"):
        v = self.i32(what)
        if v > 0:
            raise WireError(f"{what}: positive gk_result {v}")
        return v

    def string(self, capacity, what="str"):
        n = self.u16(what)
        if n == 0 or n > capacity:
            raise WireError(f"{what}: str n = {n} (capacity {capacity})")
        raw = self.take(n, what)
        if raw[-1] != 0 or 0 in raw[:-1]:
            raise WireError(f"{what}: not one NUL at the end")
        return raw[:-1].decode("utf-8")  # strict: the page's UTF-8 rules

    def rest(self):
        return len(self.b) - self.o

    def end(self, packet_minor, what):
        """Same or older minor: the packet ends exactly here; newer: trailing bytes ignored."""
        if self.rest() and packet_minor <= MINOR:
            raise WireError(f"{what}: {self.rest()} trailing bytes in a packet of minor "
                            f"{packet_minor}")


def wstr(text, capacity):
    raw = text.encode() + b"\x00"
    assert len(raw) <= capacity
    return struct.pack("<H", len(raw)) + raw


# ---- Messages ("Messages") ----------------------------------------------------------------------
def hello(wants=WANT_FRAMES | WANT_POSES | WANT_EVENTS, sides=0x03, token=None, name="doc-client",
          major=MAJOR, minor=MINOR, caps=0, extra=b""):
    p = struct.pack("<BBBIIB", major, minor, HELLO, MAGIC, wants, sides)
    p += bytes([1 if token is not None else 0]) + (token if token is not None else bytes(32))
    p += wstr(name, 64)
    if minor >= 1:
        p += struct.pack("<I", caps)
    return p + extra


def ping(nonce, t_ns, minor=MINOR):
    return struct.pack("<BBBQq", MAJOR, minor, PING, nonce, t_ns)


def request(request_id, op, args=b"", minor=MINOR):
    return struct.pack("<BBBIH", MAJOR, minor, REQUEST, request_id, op) + args


def welcome(client_id=1, wants=WANT_FRAMES | WANT_EVENTS, sides=0x03, serials=("FAKE-L", "FAKE-R"),
            library_version=(0 << 22) | (12 << 12) | 2, caps=0):
    """A WELCOME of a service with both gloves present and streaming at 100 Hz."""
    p = struct.pack("<BBBIIIIB", MAJOR, MINOR, WELCOME, MAGIC, client_id, library_version,
                    wants, sides)
    p += wstr("fake-service 1.0", 64) + wstr("sim://", 512)
    for side in range(2):
        p += bytes([1, 1])  # present, STREAMING
        p += bytes([side]) + wstr(serials[side], 32)
        p += struct.pack("<IIIIfff", 0x000C0002, 1, 1, 18, 100.0, 34.9, 156.9)
    return p + struct.pack("<I", caps)


def frame(side, index, sequence, device_time_us, t_ns, received_ns):
    """A FRAME of 18 units at rest: gravity up, a field of 50 uT, identity orientations."""
    p = struct.pack("<BBBBQIBqqq", MAJOR, MINOR, FRAME, side, index, sequence, UNITS,
                    device_time_us, t_ns, received_ns)
    unit = struct.pack("<9fI4f", 0.0, 0.0, 9.81, 0.0, 0.0, 0.0, 20.0, 0.0, -45.0, 1 << 6,
                       1.0, 0.0, 0.0, 0.0)
    return p + unit * UNITS


def glove_info(r, what):
    return {"side": r.enum({0, 1}, what + ".side"), "serial": r.string(32, what + ".serial"),
            "firmware_version": r.u32(), "hardware_id": r.u32(), "protocol_version": r.u32(),
            "unit_count": r.u32(), "rate_hz": r.f32(), "gyro_range_rad_s": r.f32(),
            "accel_range_m_s2": r.f32()}


def frame_body(r):
    f = {"side": r.enum({0, 1}, "FRAME.side"), "index": r.u64(), "sequence": r.u32(),
         "unit_count": r.u8("FRAME.unit_count"), "device_time_us": r.i64(), "t_ns": r.i64(),
         "received_ns": r.i64(), "units": []}
    if f["unit_count"] > UNITS:
        raise WireError(f"FRAME.unit_count {f['unit_count']}")
    for _ in range(UNITS):
        f["units"].append({"accel_m_s2": r.f32s(3), "gyro_rad_s": r.f32s(3), "mag_uT": r.f32s(3),
                           "flags": r.u32(), "q_world_from_imu": r.f32s(4)})
    return f


def pose_body(r, packet_minor):
    p = {"side": r.enum({0, 1}, "POSE.side"), "index": r.u64(), "t_ns": r.i64(),
         "device_time_us": r.i64(), "flags": r.u32(), "measured_units": r.u32(),
         "dof_valid": r.u32(), "dof_at_limit": r.u32(), "dof_beyond_limit": r.u32(),
         "joint_angles_rad": r.f32s(ANGLES), "joints": []}
    for _ in range(JOINTS):
        p["joints"].append({"position_m": r.f32s(3), "orientation": r.f32s(4),
                            "radius_m": r.f32(), "valid": r.u32()})
    if packet_minor >= 2:
        p["motion_flags"] = r.u32()
        p["rates_known"] = r.u32()
        p["omega_body_rad_s"] = [r.f32s(3) for _ in range(JOINTS)]
    return p


def parse(packet):
    """A packet from the service -> (type name, dict). Raises WireError on what the page refuses."""
    if len(packet) < 3:
        raise WireError("packet shorter than its header")
    major, minor, kind = packet[0], packet[1], packet[2]
    r = Reader(packet)
    if kind == REFUSED:  # frozen in every major
        m = {"reason": r.u8("REFUSED.reason"), "text": r.string(256, "REFUSED.text")}
        return "REFUSED", dict(m, major=major, minor=minor)
    if major != MAJOR:
        raise WireError(f"major {major}")
    if not 0x40 <= kind <= 0x7F:
        raise WireError(f"type 0x{kind:02X} travels to the service")
    if kind == WELCOME:
        m = {"magic": r.u32(), "client_id": r.u32(), "library_version": r.u32(),
             "wants": r.u32(), "sides": r.u8(), "service_name": r.string(64, "service_name"),
             "device_uri": r.string(512, "device_uri"), "side": []}
        for s in range(2):
            present = r.boolean("present")
            state = r.enum(LINK_STATES, "link_state")
            m["side"].append({"present": present, "link_state": state,
                              "info": glove_info(r, f"side[{s}]")})
        m["caps"] = r.u32() if minor >= 1 else 0
    elif kind == FRAME:
        m = frame_body(r)
    elif kind == POSE:
        m = pose_body(r, minor)
    elif kind == LINK_STATE:
        m = {"side": r.enum({0, 1}, "LINK_STATE.side"), "state": r.enum(LINK_STATES, "state"),
             "text": r.string(256, "LINK_STATE.text")}
        m["ring_head"] = r.u64() if minor >= 2 else None
    elif kind == GAP:
        m = {"side": r.enum({0, 1}, "GAP.side"), "stream": r.enum({0, 1}, "GAP.stream"),
             "dropped": r.u64(), "total_dropped": r.u64()}
    elif kind == EVENT:
        m = {"kind": r.enum(EVENT_KINDS, "EVENT.kind"), "client_id": r.u32(),
             "result": r.result("EVENT.result"), "text": r.string(256, "EVENT.text")}
        m["ring_head"] = r.u64() if minor >= 2 else None
    elif kind == REPLY:
        m = {"request_id": r.u32(), "op": r.u16(), "result": r.result("REPLY.result"),
             "message": r.string(512, "REPLY.message"), "has_payload": r.boolean("has_payload")}
        m["payload"] = r.take(r.rest(), "payload") if m["has_payload"] else b""
    elif kind == PONG:
        m = {"nonce": r.u64(), "t_ns": r.i64()}
    elif kind == BYE:
        m = {"reason": r.enum(BYE_REASON, "BYE.reason"), "text": r.string(256, "BYE.text")}
    else:
        raise WireError(f"unknown type 0x{kind:02X}")
    r.end(minor, TYPE_NAMES[kind])
    m["major"], m["minor"], m["size"] = major, minor, len(packet)
    return TYPE_NAMES[kind], m


class Stream:
    """Bytes in arbitrary chunks -> packets: every 0x00 ends a frame ("Decoder")."""

    def __init__(self):
        self.buf = bytearray()
        self.synced = False

    def feed(self, data):
        out = []
        for b in data:
            if b == 0:
                if self.synced and self.buf:
                    out.append(unframe(bytes(self.buf)))
                self.buf.clear()
                self.synced = True
            elif self.synced:
                self.buf.append(b)
                if len(self.buf) > MAX_FRAME_BYTES:
                    raise WireError("frame longer than GK_SVC_MAX_FRAME_BYTES")
        return out
