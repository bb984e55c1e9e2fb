// SPDX-License-Identifier: Apache-2.0
// The .gkfw container (gkfw.hpp, docs/formats.md ".gkfw firmware image").
#include "update/gkfw.hpp"

#include <fmt/format.h>
#include <sodium.h>

#include <algorithm>
#include <cstring>
#include <mutex>

#include "update/bytes.hpp"
#include "util/error.hpp"

namespace gk::update {

namespace {

constexpr std::uint8_t kMagic[8] = {'G', 'K', 'F', 'W', '\r', '\n', 0x1A, '\n'};
constexpr const char *kPublicTag = "glovekit-ed25519-public-v1";
constexpr const char *kSecretTag = "glovekit-ed25519-secret-v1";
// Field offsets in the header (docs/formats.md).
constexpr std::size_t kOffVersion = 8, kOffHeaderSize = 10, kOffHardware = 12, kOffFirmware = 16,
                      kOffLoad = 20, kOffLength = 24, kOffFlags = 28, kOffSha = 32, kOffKeyId = 64,
                      kOffReserved = 72;

std::string to_hex(std::span<const std::uint8_t> bytes) {
  std::string s;
  s.reserve(bytes.size() * 2);
  for (std::uint8_t b : bytes) s += fmt::format("{:02x}", b);
  return s;
}

bool from_hex(const std::string &hex, std::span<std::uint8_t> out) {
  if (hex.size() != out.size() * 2) return false;
  for (std::size_t i = 0; i < out.size(); ++i) {
    unsigned v = 0;
    for (int k = 0; k < 2; ++k) {
      const char c = hex[2 * i + static_cast<std::size_t>(k)];
      unsigned d = 0;
      if (c >= '0' && c <= '9') {
        d = static_cast<unsigned>(c - '0');
      } else if (c >= 'a' && c <= 'f') {
        d = static_cast<unsigned>(c - 'a' + 10);
      } else if (c >= 'A' && c <= 'F') {
        d = static_cast<unsigned>(c - 'A' + 10);
      } else {
        return false;
      }
      v = v * 16 + d;
    }
    out[i] = static_cast<std::uint8_t>(v);
  }
  return true;
}

bool parse_key_line(const std::string &text, const char *tag, std::span<std::uint8_t> out,
                    std::string &why) {
  std::string line = text;
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r' || line.back() == ' ')) {
    line.pop_back();
  }
  const std::string prefix = std::string(tag) + " ";
  if (line.rfind(prefix, 0) != 0) {
    why = fmt::format("not a GloveKit key file (expected a line starting with '{}')", tag);
    return false;
  }
  if (!from_hex(line.substr(prefix.size()), out)) {
    why = fmt::format("the key is not {} hex digits", out.size() * 2);
    return false;
  }
  return true;
}

std::vector<std::uint8_t> header_bytes(const ImageHeader &h) {
  std::vector<std::uint8_t> out(kMagic, kMagic + 8);
  put_u16(out, h.format_version);
  put_u16(out, static_cast<std::uint16_t>(kHeaderSize));
  put_u32(out, h.hardware_id);
  put_u32(out, h.firmware_version);
  put_u32(out, h.load_address);
  put_u32(out, h.payload_length);
  put_u32(out, 0);  // flags: none defined
  out.insert(out.end(), h.payload_sha256.begin(), h.payload_sha256.end());
  out.insert(out.end(), h.key_id.begin(), h.key_id.end());
  out.resize(kHeaderSize, 0);  // reserved, zero
  return out;
}

}  // namespace

void init_crypto() {
  static std::once_flag once;
  static int result = 0;
  std::call_once(once, [] { result = sodium_init(); });
  if (result < 0) util::raise(util::Errc::unknown, "libsodium could not be initialised");
}

Sha256 sha256(std::span<const std::uint8_t> bytes) {
  init_crypto();
  Sha256 out{};
  crypto_hash_sha256(out.data(), bytes.data(), bytes.size());
  return out;
}

std::array<std::uint8_t, 8> key_id(const PublicKey &key) {
  const Sha256 h = sha256(key);
  std::array<std::uint8_t, 8> id{};
  std::copy_n(h.begin(), id.size(), id.begin());
  return id;
}

void keygen(PublicKey &pub, SecretKey &secret) {
  init_crypto();
  if (crypto_sign_ed25519_keypair(pub.data(), secret.data()) != 0) {
    util::raise(util::Errc::unknown, "Ed25519 key generation failed");
  }
}

std::string format_public_key(const PublicKey &key) {
  return fmt::format("{} {}\n", kPublicTag, to_hex(key));
}
std::string format_secret_key(const SecretKey &key) {
  return fmt::format("{} {}\n", kSecretTag, to_hex(key));
}
bool parse_public_key(const std::string &text, PublicKey &out, std::string &why) {
  return parse_key_line(text, kPublicTag, out, why);
}
bool parse_secret_key(const std::string &text, SecretKey &out, std::string &why) {
  if (!parse_key_line(text, kSecretTag, out, why)) return false;
  // libsodium's secret key is seed || public key: a damaged file is caught here, not after a
  // signature that nobody can verify.
  init_crypto();
  PublicKey derived{};
  std::array<std::uint8_t, kSecretKeySize> again{};
  if (crypto_sign_ed25519_seed_keypair(derived.data(), again.data(), out.data()) != 0 ||
      sodium_memcmp(derived.data(), out.data() + 32, 32) != 0) {
    sodium_memzero(again.data(), again.size());
    why = "the secret key is damaged (its public half does not match its seed)";
    return false;
  }
  sodium_memzero(again.data(), again.size());
  return true;
}

bool check_layout(std::uint32_t load_address, std::uint32_t length, std::string &why) {
  if (length == 0) {
    why = "the payload is empty";
    return false;
  }
  if (load_address % 4 != 0) {
    why = fmt::format("load address 0x{:08X} is not word-aligned", load_address);
    return false;
  }
  if (load_address < kImageAreaStart || load_address >= kImageAreaEnd ||
      length > kImageAreaEnd - load_address) {
    why = fmt::format(
        "{} bytes at 0x{:08X} do not fit the image area 0x{:08X}-0x{:08X} (sectors 0-9; the "
        "calibration slots in sectors 10-11 are never written)",
        length, load_address, kImageAreaStart, kImageAreaEnd - 1);
    return false;
  }
  return true;
}

std::vector<std::uint8_t> pack(std::span<const std::uint8_t> payload,
                               std::uint32_t firmware_version, std::uint32_t hardware_id,
                               std::uint32_t load_address, const SecretKey &secret) {
  init_crypto();
  std::string why;
  if (payload.size() > kImageAreaEnd - kImageAreaStart) {
    util::raise(util::Errc::invalid_argument,
                "the payload ({} bytes) is larger than the image area", payload.size());
  }
  if (!check_layout(load_address, static_cast<std::uint32_t>(payload.size()), why)) {
    util::raise(util::Errc::invalid_argument, "{}", why);
  }
  if (!image_version_ok(util::unpack(firmware_version))) {
    util::raise(util::Errc::invalid_argument,
                "firmware version {} cannot be put in an image: a glove reports major and minor "
                "in 8 bits, so at most {}.{}.{}",
                version_string(firmware_version), kImageMajorMax, kImageMinorMax, kImagePatchMax);
  }
  ImageHeader h;
  h.hardware_id = hardware_id;
  h.firmware_version = firmware_version;
  h.load_address = load_address;
  h.payload_length = static_cast<std::uint32_t>(payload.size());
  h.payload_sha256 = sha256(payload);
  PublicKey pub{};
  std::memcpy(pub.data(), secret.data() + 32, pub.size());
  h.key_id = key_id(pub);
  std::vector<std::uint8_t> out = header_bytes(h);
  out.insert(out.end(), payload.begin(), payload.end());
  std::array<std::uint8_t, kSignatureSize> sig{};
  if (crypto_sign_ed25519_detached(sig.data(), nullptr, out.data(), out.size(), secret.data()) !=
      0) {
    util::raise(util::Errc::unknown, "Ed25519 signing failed");
  }
  out.insert(out.end(), sig.begin(), sig.end());
  return out;
}

bool parse(std::span<const std::uint8_t> bytes, Image &out, ImageError &error) {
  auto refuse = [&](Failure f, std::string why) {
    error = ImageError{f, std::move(why)};
    return false;
  };
  if (bytes.size() < kHeaderSize || std::memcmp(bytes.data(), kMagic, 8) != 0) {
    return refuse(Failure::Malformed, bytes.size() < 8 || std::memcmp(bytes.data(), kMagic, 8) != 0
                                          ? "not a .gkfw image (no GKFW magic)"
                                          : fmt::format("truncated: {} bytes, shorter than the "
                                                        "{}-byte header",
                                                        bytes.size(), kHeaderSize));
  }
  const std::uint8_t *p = bytes.data();
  ImageHeader h;
  h.format_version = get_u16(p + kOffVersion);
  if (h.format_version != kFormatVersion) {
    return refuse(Failure::Malformed,
                  fmt::format("format version {} is not supported (this tool reads version {})",
                              h.format_version, kFormatVersion));
  }
  if (get_u16(p + kOffHeaderSize) != kHeaderSize) {
    return refuse(Failure::Malformed, fmt::format("header size {} is not {}",
                                                  get_u16(p + kOffHeaderSize), kHeaderSize));
  }
  h.hardware_id = get_u32(p + kOffHardware);
  h.firmware_version = get_u32(p + kOffFirmware);
  h.load_address = get_u32(p + kOffLoad);
  h.payload_length = get_u32(p + kOffLength);
  if (get_u32(p + kOffFlags) != 0) {
    return refuse(Failure::Malformed,
                  fmt::format("unknown flags 0x{:08X} (none are defined)", get_u32(p + kOffFlags)));
  }
  if (std::any_of(p + kOffReserved, p + kHeaderSize, [](std::uint8_t b) { return b != 0; })) {
    return refuse(Failure::Malformed, "reserved header bytes 72-127 are not zero");
  }
  if (!image_version_ok(util::unpack(h.firmware_version))) {
    return refuse(Failure::Malformed,
                  fmt::format("firmware version {} (header offset {}) is above {}.{}.{}: no glove "
                              "can report it (DEVICE_INFO has an 8-bit major and minor)",
                              version_string(h.firmware_version), kOffFirmware, kImageMajorMax,
                              kImageMinorMax, kImagePatchMax));
  }
  std::copy_n(p + kOffSha, 32, h.payload_sha256.begin());
  std::copy_n(p + kOffKeyId, 8, h.key_id.begin());
  std::string why;
  if (!check_layout(h.load_address, h.payload_length, why)) {
    return refuse(Failure::Malformed, why);
  }
  const std::size_t expected = kHeaderSize + h.payload_length + kSignatureSize;
  if (bytes.size() < expected) {
    return refuse(Failure::Malformed,
                  fmt::format("truncated: {} bytes, the header announces {} ({}-byte payload and "
                              "the {}-byte signature)",
                              bytes.size(), expected, h.payload_length, kSignatureSize));
  }
  if (bytes.size() > expected) {
    return refuse(Failure::Malformed,
                  fmt::format("{} bytes after the signature (the header announces {} in all)",
                              bytes.size() - expected, expected));
  }
  out.header = h;
  out.payload.assign(p + kHeaderSize, p + kHeaderSize + h.payload_length);
  std::copy_n(p + kHeaderSize + h.payload_length, kSignatureSize, out.signature.begin());
  out.signed_bytes.assign(p, p + kHeaderSize + h.payload_length);
  if (sha256(out.payload) != h.payload_sha256) {
    return refuse(Failure::Hash,
                  "the payload does not match its SHA-256 in the header (altered or damaged)");
  }
  return true;
}

bool verify(const Image &image, const PublicKey &key, ImageError &error) {
  init_crypto();
  if (crypto_sign_ed25519_verify_detached(image.signature.data(), image.signed_bytes.data(),
                                          image.signed_bytes.size(), key.data()) == 0) {
    return true;
  }
  const bool other_key = image.header.key_id != key_id(key);
  error = ImageError{Failure::Signature,
                     other_key ? fmt::format("bad signature: the image was signed by key {}, not "
                                             "by the expected key {}",
                                             to_hex(image.header.key_id), to_hex(key_id(key)))
                               : "bad signature: the header or payload was altered after signing"};
  return false;
}

std::string version_string(std::uint32_t packed) { return util::to_string(util::unpack(packed)); }

bool parse_version(const std::string &text, std::uint32_t &packed) {
  unsigned long parts[3] = {0, 0, 0};
  std::size_t pos = 0;
  for (int i = 0; i < 3; ++i) {
    const std::size_t start = pos;
    while (pos < text.size() && text[pos] >= '0' && text[pos] <= '9' && pos - start < 5) ++pos;
    if (pos == start) return false;
    parts[i] = std::stoul(text.substr(start, pos - start));
    if (i < 2) {
      if (pos >= text.size() || text[pos] != '.') return false;
      ++pos;
    }
  }
  if (pos != text.size()) return false;
  const util::Version v{static_cast<std::uint32_t>(parts[0]), static_cast<std::uint32_t>(parts[1]),
                        static_cast<std::uint32_t>(parts[2])};
  if (!image_version_ok(v)) return false;
  packed = util::pack_saturated(v);
  return true;
}

}  // namespace gk::update
