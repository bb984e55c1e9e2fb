# SPDX-License-Identifier: Apache-2.0
"""A glove written only from docs/protocol.md, for the docs.device_* tests
(tests/docs/device_test.py).

Nothing here imports the project's code: the framing (COBS between two 0x00 delimiters), the
CRC-32C, the packet header, DEVICE_INFO, RAW_SAMPLES, ACK/NACK and the command payloads are the
ones the page states, so that where the code and the page part, a test fails. The glove sits on
the master side of a pseudo-terminal (docs/transports.md "serial://": "the emulated firmware's
pty"); the program under test opens the slave as serial:///dev/pts/N.
"""
import os
import select
import struct
import time
import tty

# --- "CRC" and "Framing": docs/protocol.md's CRC-32C and COBS, written once for every docs test.
from doc_formats import cobs_decode, cobs_encode, crc32c, frame  # noqa: E402,F401


# --- "Packet header" and "Packets".
VERSION = 1
DEVICE_INFO, RAW_SAMPLES, ACK, NACK = 0x01, 0x02, 0x10, 0x11
TIME_SYNC_REPLY, CALIB_DATA = 0x12, 0x13
CMD_GET_INFO, CMD_START, CMD_STOP, CMD_SET_RATE, CMD_SET_MODE = 0x80, 0x81, 0x82, 0x83, 0x84
CMD_TIME_SYNC, CMD_READ_CALIB, CMD_WRITE_CALIB, CMD_REBOOT_BOOTLOADER, CMD_CALIB_CUE = (
    0x85, 0x86, 0x87, 0x88, 0x89)
NACK_UNKNOWN_COMMAND, NACK_MALFORMED, NACK_BAD_ARGUMENT, NACK_UNSUPPORTED = 1, 2, 3, 5
REBOOT_MAGIC = 0xB00710AD

# DEVICE_INFO's scales at the full scales the page's examples give.
GYRO_RANGE_DPS, ACCEL_RANGE_G, MAG_RANGE_UT = 2000, 16, 4912
GYRO_NDPS_PER_LSB, ACCEL_NG_PER_LSB, MAG_NUT_PER_LSB = 60975610, 488281, 150000000


def device_info(token, serial=b"DOC-R-0001", side=1, units=18, rate_hz=200, firmware=(1, 4, 2),
                hardware_id=0x444F4301, minor=2, major=VERSION, streaming=False):
    """DEVICE_INFO (0x01): the 66 fixed bytes, the per-unit list and, from minor 2 on, the
    unit-state extension (calib_status 0, every unit's ASA valid at 128: no adjustment)."""
    p = struct.pack("<BBHBBHI", major, minor, token, firmware[0], firmware[1], firmware[2],
                    hardware_id)
    p += serial.ljust(24, b"\x00")[:24]
    p += struct.pack("<BBBB", side, 0, 1 if streaming else 0, units)
    p += struct.pack("<HHHHH", rate_hz, 1000, GYRO_RANGE_DPS, ACCEL_RANGE_G, MAG_RANGE_UT)
    p += struct.pack("<IIII", GYRO_NDPS_PER_LSB, ACCEL_NG_PER_LSB, MAG_NUT_PER_LSB, 4096)
    assert len(p) == 66
    for i in range(units):
        p += bytes([i, i // 6, i % 6])  # segment i, SPI string, chip select
    if minor >= 2:
        p += struct.pack("<BBBI", 0, 0xFF, 0, 0)
        p += bytes([128, 128, 128, 0x01, 0]) * units
    return bytes([major, DEVICE_INFO]) + p


def raw_samples(seq, t_us, units):
    """RAW_SAMPLES (0x02): units is a list of (accel[3], gyro[3], mag[3], status)."""
    p = struct.pack("<IQBB", seq & 0xFFFFFFFF, t_us, 0, len(units))
    for accel, gyro, mag, status in units:
        p += struct.pack("<9hB", *accel, *gyro, *mag, status)
    return bytes([VERSION, RAW_SAMPLES]) + p


COMPACT_SAMPLES = 0x03
Q14_ONE = 16384
STATUS_UNIT_MISSING, STATUS_ORIENTATION_INVALID = 0x20, 0x40


def compact_samples(seq, t_us, units):
    """COMPACT_SAMPLES (0x03): units is a list of (q_nav_from_imu (w, x, y, z) as floats, status);
    each component as Q14, rounded to nearest and saturated ("Q14" on the page)."""
    p = struct.pack("<IQBB", seq & 0xFFFFFFFF, t_us, 0, len(units))
    for q, status in units:
        p += struct.pack("<4hB", *[max(-32768, min(32767, round(c * Q14_ONE))) for c in q], status)
    return bytes([VERSION, COMPACT_SAMPLES]) + p


def ack(token, command):
    return bytes([VERSION, ACK]) + struct.pack("<HB", token, command)


def nack(token, command, reason):
    return bytes([VERSION, NACK]) + struct.pack("<HBB", token, command, reason)


class Glove:
    """The device end of a pty: reads the host's command frames, answers them as the page's
    "Commands and replies" say, and sends what the test asks for."""

    def __init__(self):
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)  # no echo or line editing before the host sets the port up
        self.path = os.ttyname(self.slave)
        self.rx = bytearray()
        self.commands = []  # (type, token, payload after the token)
        self.sent = 0       # bytes written to the host
        self.host_done = False  # set by the test when the program under test has exited

    def close(self):
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def send(self, data):
        view = memoryview(bytes(data))
        while view:
            select.select([], [self.master], [], 1.0)
            n = os.write(self.master, view)
            view = view[n:]
            self.sent += n

    def poll(self, timeout_s):
        """Reads what the host wrote; returns the commands decoded (CRC checked)."""
        out = []
        ready, _, _ = select.select([self.master], [], [], timeout_s)
        if not ready:
            return out
        try:
            self.rx += os.read(self.master, 4096)
        except OSError:
            return out  # the host closed the port
        while b"\x00" in self.rx:
            piece, _, rest = bytes(self.rx).partition(b"\x00")
            self.rx = bytearray(rest)
            if not piece:
                continue
            data = cobs_decode(piece)
            packet, crc = data[:-4], struct.unpack("<I", data[-4:])[0]
            if crc32c(packet) != crc or packet[0] != VERSION or packet[1] < 0x80:
                raise AssertionError("the host sent a frame the page does not describe: %s"
                                     % data.hex())
            token = struct.unpack("<H", packet[2:4])[0]
            command = (packet[1], token, packet[4:])
            self.commands.append(command)
            out.append(command)
        return out

    def wait_command(self, types, timeout_s):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not self.host_done:
            for c in self.poll(0.05):
                if c[0] in types:
                    return c
                self.answer(c)
        return None

    def answer(self, command, info=None):
        """The reply the page's command table gives, for what a glove that streams raw frames
        needs; anything else is NACKed UNKNOWN_COMMAND, as a device must."""
        kind, token, body = command
        if kind == CMD_GET_INFO:
            self.send(frame(info or device_info(token)))
        elif kind in (CMD_START, CMD_STOP, CMD_CALIB_CUE):
            self.send(frame(ack(token, kind)))
        elif kind == CMD_TIME_SYNC:
            host_t_ns = struct.unpack("<q", body[:8])[0]
            t_us = int(time.monotonic() * 1e6)
            self.send(frame(bytes([VERSION, TIME_SYNC_REPLY]) +
                            struct.pack("<HqQQ", token, host_t_ns, t_us, t_us)))
        elif kind == CMD_READ_CALIB:
            offset = struct.unpack("<I", body[:4])[0]
            self.send(frame(bytes([VERSION, CALIB_DATA]) +
                            struct.pack("<HIIH", token, offset, 0, 0)))
        else:
            self.send(frame(nack(token, kind, NACK_UNKNOWN_COMMAND)))
