# SPDX-License-Identifier: Apache-2.0
"""The .gkfw firmware image and its key files written only from docs/formats.md ".gkfw firmware
image", for the docs.device_firmware test (tests/docs/device_test.py). Nothing here imports the
project's code. Ed25519 is RFC 8032's (section 5.1, the reference arithmetic, with hashlib's
SHA-512), which libsodium's crypto_sign_ed25519_detached implements: signing is deterministic, so
an image built here and one `glovekit firmware pack` writes with the same key must be equal.
"""
import hashlib
import struct

# --- Ed25519, RFC 8032 section 5.1 (slow and simple: a few signatures per test).
_P = 2 ** 255 - 19
_L = 2 ** 252 + 27742317777372353535851937790883648493
_D = -121665 * pow(121666, _P - 2, _P) % _P
_SQRT_M1 = pow(2, (_P - 1) // 4, _P)


def _add(a, b):
    x1, y1, z1, t1 = a
    x2, y2, z2, t2 = b
    aa = (y1 - x1) * (y2 - x2) % _P
    bb = (y1 + x1) * (y2 + x2) % _P
    cc = 2 * t1 * t2 * _D % _P
    dd = 2 * z1 * z2 % _P
    e, f, g, h = bb - aa, dd - cc, dd + cc, bb + aa
    return (e * f % _P, g * h % _P, f * g % _P, e * h % _P)


def _mul(s, p):
    q = (0, 1, 1, 0)
    while s > 0:
        if s & 1:
            q = _add(q, p)
        p = _add(p, p)
        s >>= 1
    return q


def _recover_x(y, sign):
    x2 = (y * y - 1) * pow(_D * y * y + 1, _P - 2, _P)
    x = pow(x2, (_P + 3) // 8, _P)
    if (x * x - x2) % _P != 0:
        x = x * _SQRT_M1 % _P
    if x & 1 != sign:
        x = _P - x
    return x


_GY = 4 * pow(5, _P - 2, _P) % _P
_GX = _recover_x(_GY, 0)
_G = (_GX, _GY, 1, _GX * _GY % _P)


def _compress(p):
    zinv = pow(p[2], _P - 2, _P)
    x, y = p[0] * zinv % _P, p[1] * zinv % _P
    return int.to_bytes(y | ((x & 1) << 255), 32, "little")


def _h(m):
    return int.from_bytes(hashlib.sha512(m).digest(), "little")


def _expand(seed):
    h = hashlib.sha512(seed).digest()
    a = int.from_bytes(h[:32], "little")
    a &= (1 << 254) - 8
    a |= 1 << 254
    return a, h[32:]


def public_key(seed):
    a, _ = _expand(seed)
    return _compress(_mul(a, _G))


def sign(seed, message):
    a, prefix = _expand(seed)
    pub = _compress(_mul(a, _G))
    r = _h(prefix + message) % _L
    big_r = _compress(_mul(r, _G))
    s = (r + _h(big_r + pub + message) * a) % _L
    return big_r + int.to_bytes(s, 32, "little")


# RFC 8032 section 7.1, TEST 2: the implementation above is Ed25519.
assert sign(bytes.fromhex("4ccd089b28ff96da9db6c346ec114e0f5b8a319f35aba624da8cf6ed4fb8a6fb"),
            b"\x72").hex() == (
    "92a009a9f0d4cab8720e820b5f642540a2b27b5416503f8fb3762223ebdb69da"
    "085ac1e43e15996e458f3613d0f11d8c387b2eaeb4302aeeb00d291612bb0c00")


# --- Key files: "Text files of one line".
def public_key_text(seed):
    return "glovekit-ed25519-public-v1 %s\n" % public_key(seed).hex()


def secret_key_text(seed):
    return "glovekit-ed25519-secret-v1 %s%s\n" % (seed.hex(), public_key(seed).hex())


# --- The image: header (128 bytes) + payload + Ed25519 signature over both.
MAGIC = bytes([0x47, 0x4B, 0x46, 0x57, 0x0D, 0x0A, 0x1A, 0x0A])
IMAGE_AREA = (0x08000000, 0x080C0000)


def make_version(major, minor, patch):
    """GK_MAKE_VERSION: major << 22, minor << 12, patch."""
    return (major << 22) | (minor << 12) | patch


def header(payload, hardware_id, version, seed, load_address=IMAGE_AREA[0], flags=0,
           format_version=1, header_size=128, reserved=bytes(56)):
    key_id = hashlib.sha256(public_key(seed)).digest()[:8]
    h = MAGIC + struct.pack("<HHIIIII", format_version, header_size, hardware_id, version,
                            load_address, len(payload), flags)
    h += hashlib.sha256(payload).digest() + key_id + reserved
    assert len(h) == 128
    return h


def image(payload, hardware_id, version, seed, **fields):
    signed = header(payload, hardware_id, version, seed, **fields) + payload
    return signed + sign(seed, signed)


def resign(data, seed):
    """The image with its header or payload changed and a valid signature over the change."""
    return data[:-64] + sign(seed, data[:-64])


# --- .dfu files: ST's DfuSe format (UM0391) as docs/formats.md ".dfu files" describes it.
def _dfu_crc(data):
    """CRC-32, reflected polynomial 0xEDB88320, initial 0xFFFFFFFF, no final inversion."""
    crc = 0xFFFFFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0xEDB88320 if crc & 1 else crc >> 1
    return crc


def read_dfuse(data):
    """The one element of a one-target DfuSe file: (address, bytes); raises ValueError naming the
    first field that is not as the doc says."""
    def need(cond, what):
        if not cond:
            raise ValueError(what)
    need(len(data) >= 11 + 274 + 8 + 16, "shorter than prefix, target, element and suffix")
    need(data[:5] == b"DfuSe", "prefix signature")
    need(data[5] == 1, "prefix version %d" % data[5])
    size, targets = struct.unpack_from("<IB", data, 6)
    need(size == len(data) - 16, "image size %d for a file of %d bytes" % (size, len(data)))
    need(targets == 1, "%d targets" % targets)
    at = 11
    need(data[at:at + 6] == b"Target", "target signature")
    alt, named = struct.unpack_from("<BI", data, at + 6)
    name = data[at + 11:at + 11 + 255].split(b"\x00", 1)[0]
    target_size, elements = struct.unpack_from("<II", data, at + 266)
    need(alt == 0 and named == 1 and name == b"Internal Flash",
         "target alt %d named %d %r" % (alt, named, name))
    need(elements == 1, "%d elements" % elements)
    at += 274
    address, length = struct.unpack_from("<II", data, at)
    need(target_size == 8 + length, "target size %d for an element of %d" % (target_size, length))
    payload = data[at + 8:at + 8 + length]
    at += 8 + length
    need(at == len(data) - 16, "bytes between the element and the suffix")
    device, product, vendor, bcd_dfu = struct.unpack_from("<HHHH", data, at)
    need((device, product, vendor, bcd_dfu) == (0xFFFF, 0xDF11, 0x0483, 0x011A),
         "suffix ids %04x %04x %04x %04x" % (device, product, vendor, bcd_dfu))
    need(data[at + 8:at + 11] == b"UFD" and data[at + 11] == 16, "suffix signature or length")
    need(struct.unpack_from("<I", data, at + 12)[0] == _dfu_crc(data[:-4]), "suffix CRC")
    return address, payload
