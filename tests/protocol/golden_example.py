#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Independent reference for the worked example of docs/protocol.md and tests/protocol/golden_test.cpp.

Builds the example RAW_SAMPLES packet with Python's struct module, computes CRC-32C bit by bit
(no tables) and COBS-encodes it, so the golden bytes do not come from the C code they check.
Run: python3 golden_example.py
"""
import struct


def crc32c(data: bytes) -> int:
    crc = 0xFFFFFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0x82F63B78 if crc & 1 else crc >> 1
    return crc ^ 0xFFFFFFFF


def cobs(data: bytes) -> bytes:
    out, block = bytearray(), bytearray()
    for i, b in enumerate(data):
        if b == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(b)
            if len(block) == 254 and i + 1 < len(data):
                out += b"\xff" + block
                block = bytearray()
    out += bytes([len(block) + 1]) + block
    return bytes(out)


def hexdump(b: bytes) -> str:
    return "\n".join(" ".join("%02X" % x for x in b[i:i + 16]) for i in range(0, len(b), 16))


def example_packet() -> bytes:
    version, ptype = 1, 0x02
    seq, t_us, flags, units = 7, 1_000_000, 0x00, 2
    p = struct.pack("<BBIQBB", version, ptype, seq, t_us, flags, units)
    # unit 0: lying flat, 1 g on +z at +-16 g (2048 LSB/g), a little rotation, some field
    p += struct.pack("<9hB", 0, 0, 2048, 1, -2, 3, 100, -50, 200, 0x00)
    # unit 1: accel x pinned at full scale, no new mag sample
    p += struct.pack("<9hB", -32768, 0, 0, 0, 0, 0, 0, 0, 0, 0x09)
    return p


if __name__ == "__main__":
    assert crc32c(b"123456789") == 0xE3069283
    pkt = example_packet()
    crc = crc32c(pkt)
    body = pkt + struct.pack("<I", crc)
    frame = b"\x00" + cobs(body) + b"\x00"
    print("packet (%d bytes):\n%s" % (len(pkt), hexdump(pkt)))
    print("crc32c = 0x%08X" % crc)
    print("frame (%d bytes):\n%s" % (len(frame), hexdump(frame)))
    print("C array:")
    print(", ".join("0x%02X" % x for x in frame))
