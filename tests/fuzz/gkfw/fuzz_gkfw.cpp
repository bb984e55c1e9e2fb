// SPDX-License-Identifier: Apache-2.0
// Fuzz entry of the firmware update's decoders (sdk/src/update): the .gkfw image parser, the
// key-file and version parsers (the same bytes read as text), and the DfuSe memory layout
// string a bootloader reports (the bytes read as that string when they start with '@').
// Each image is tried as given, then with the header's SHA-256 fixed up (a broken invariant
// numbered 10 + n). Invariants:
//  1. a refused image is Malformed or Hash, with a message;
//  2. an accepted image: its payload has the header's length and fits the image area, the
//     signed bytes are the file's first 128 + length bytes and the signature its last 64, the
//     payload's SHA-256 is the header's; verify() with the vendor key either passes or says
//     Signature;
//  3. round trip: pack() of the accepted payload and header fields with a test key parses back
//     to the same fields, header bytes equal to the input's but for the key id, and verifies;
//  4. the .dfu file written for an accepted payload reads back (an independent reader of
//     UM0391 here): prefix, one target, one element at the load address with the payload,
//     suffix with the DFU CRC;
//  5. an accepted key file formats to a line that parses back to the same key;
//  6. an accepted version string formats to one that parses back to the same packed value;
//  7. an accepted memory layout has sectors of non-zero size that end at or below 4 GiB, at
//     most 4096 per group; a refused one throws util::Error with util::Errc::protocol.
#include <sodium.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <span>
#include <string>

#include "fuzz/fuzz_entries.hpp"
#include "update/dfu_file.hpp"
#include "update/dfuse.hpp"
#include "update/gkfw.hpp"
#include "util/error.hpp"

namespace gk::fuzz {
namespace {

using update::Failure;

std::uint32_t le32(std::span<const std::uint8_t> b, std::size_t at) {
  return static_cast<std::uint32_t>(b[at]) | (static_cast<std::uint32_t>(b[at + 1]) << 8) |
         (static_cast<std::uint32_t>(b[at + 2]) << 16) |
         (static_cast<std::uint32_t>(b[at + 3]) << 24);
}

// A fixed test key (seed 0x01 0x02 ...), never a real one.
const update::SecretKey &test_secret() {
  static const update::SecretKey key = [] {
    update::init_crypto();
    unsigned char seed[crypto_sign_ed25519_SEEDBYTES];
    for (std::size_t i = 0; i < sizeof seed; ++i) seed[i] = static_cast<unsigned char>(i + 1);
    update::PublicKey pub{};
    update::SecretKey secret{};
    crypto_sign_ed25519_seed_keypair(pub.data(), secret.data(), seed);
    return secret;
  }();
  return key;
}

bool dfu_reads_back(std::span<const std::uint8_t> f, std::span<const std::uint8_t> payload,
                    std::uint32_t address) {
  constexpr std::size_t kPrefix = 11, kTarget = 274, kElement = 8, kSuffix = 16;
  if (f.size() != kPrefix + kTarget + kElement + payload.size() + kSuffix) return false;
  if (std::memcmp(f.data(), "DfuSe", 5) != 0 || f[5] != 1 || f[10] != 1) return false;
  if (le32(f, 6) != f.size() - kSuffix) return false;  // DFUImageSize: all but the suffix
  const std::size_t t = kPrefix;
  if (std::memcmp(f.data() + t, "Target", 6) != 0 || f[t + 6] != 0) return false;
  if (le32(f, t + 266) != kElement + payload.size() || le32(f, t + 270) != 1) return false;
  const std::size_t e = t + kTarget;
  if (le32(f, e) != address || le32(f, e + 4) != payload.size()) return false;
  if (!std::equal(payload.begin(), payload.end(), f.begin() + static_cast<long>(e + kElement))) {
    return false;
  }
  const std::size_t s = f.size() - kSuffix;
  // bcdDevice, idProduct, idVendor, bcdDFU 0x011A (DfuSe), "UFD", bLength, dwCRC.
  if (le32(f, s + 2) != (std::uint32_t{update::kStVendorId} << 16 | update::kDfuseProductId))
    return false;
  if (f[s + 6] != 0x1A || f[s + 7] != 0x01) return false;
  if (std::memcmp(f.data() + s + 8, "UFD", 3) != 0 || f[s + 11] != kSuffix) return false;
  return le32(f, s + 12) == update::dfu_crc(f.first(f.size() - 4));
}

int check_image(std::span<const std::uint8_t> bytes) {
  update::Image image;
  update::ImageError error;
  if (!update::parse(bytes, image, error)) {
    if (error.failure != Failure::Malformed && error.failure != Failure::Hash) return 1;
    return error.message.empty() ? 1 : 0;
  }
  const update::ImageHeader &h = image.header;
  std::string why;
  if (image.payload.size() != h.payload_length ||
      !update::check_layout(h.load_address, h.payload_length, why)) {
    return 2;
  }
  if (bytes.size() != update::kHeaderSize + h.payload_length + update::kSignatureSize) return 2;
  if (!std::equal(image.signed_bytes.begin(), image.signed_bytes.end(), bytes.begin()) ||
      image.signed_bytes.size() != update::kHeaderSize + h.payload_length) {
    return 2;
  }
  if (!std::equal(image.signature.begin(), image.signature.end(),
                  bytes.end() - static_cast<long>(update::kSignatureSize))) {
    return 2;
  }
  if (update::sha256(image.payload) != h.payload_sha256) return 2;
  update::ImageError verify_error;
  if (!update::verify(image, update::vendor_public_key(), verify_error) &&
      verify_error.failure != Failure::Signature) {
    return 2;
  }

  const std::vector<std::uint8_t> packed =
      update::pack(image.payload, h.firmware_version, h.hardware_id, h.load_address, test_secret());
  update::Image again;
  if (!update::parse(packed, again, error)) return 3;
  const update::ImageHeader &g = again.header;
  if (g.format_version != h.format_version || g.hardware_id != h.hardware_id ||
      g.firmware_version != h.firmware_version || g.load_address != h.load_address ||
      g.payload_length != h.payload_length || g.payload_sha256 != h.payload_sha256 ||
      again.payload != image.payload) {
    return 3;
  }
  // Header bytes: all equal but the key id (64..71), the signer's.
  if (!std::equal(packed.begin(), packed.begin() + 64, bytes.begin()) ||
      !std::equal(packed.begin() + 72, packed.begin() + 128, bytes.begin() + 72)) {
    return 3;
  }
  update::PublicKey pub{};
  std::memcpy(pub.data(), test_secret().data() + 32, pub.size());
  if (!update::verify(again, pub, verify_error)) return 3;

  if (!dfu_reads_back(update::write_dfuse_file(image.payload, h.load_address), image.payload,
                      h.load_address)) {
    return 4;
  }
  return 0;
}

int check_text(const std::string &text) {
  update::PublicKey pub{};
  std::string why;
  if (update::parse_public_key(text, pub, why)) {
    update::PublicKey again{};
    if (!update::parse_public_key(update::format_public_key(pub), again, why) || again != pub)
      return 5;
  } else if (why.empty()) {
    return 5;
  }
  update::SecretKey secret{};
  if (update::parse_secret_key(text, secret, why)) {
    update::SecretKey again{};
    if (!update::parse_secret_key(update::format_secret_key(secret), again, why) ||
        again != secret) {
      return 5;
    }
  } else if (why.empty()) {
    return 5;
  }
  std::uint32_t packed = 0;
  if (update::parse_version(text, packed)) {
    std::uint32_t again = 0;
    if (!update::parse_version(update::version_string(packed), again) || again != packed) return 6;
  }
  if (!text.empty() && text[0] == '@') {
    try {
      const std::vector<update::Sector> sectors = update::parse_memory_layout(text);
      // Each group ends at a ',' or starts after a '/': fewer groups than both together.
      const auto groups = static_cast<std::size_t>(std::count(text.begin(), text.end(), ',') +
                                                   std::count(text.begin(), text.end(), '/'));
      if (sectors.empty() || sectors.size() > 4096 * groups) {
        std::fprintf(stderr, "gkfw invariant 7: %zu sectors from %zu groups\n", sectors.size(),
                     groups);
        return 7;
      }
      for (std::size_t i = 0; i < sectors.size(); ++i) {
        const update::Sector &s = sectors[i];
        if (s.size == 0 || std::uint64_t{s.address} + s.size > 0x100000000ull) {
          std::fprintf(stderr, "gkfw invariant 7: sector %zu of %zu at 0x%08X, %u bytes\n", i,
                       sectors.size(), s.address, s.size);
          return 7;
        }
      }
    } catch (const util::Error &e) {
      if (e.code() != util::Errc::protocol) return 7;
    }
  }
  return 0;
}

}  // namespace

int gkfw(const std::uint8_t *data, std::size_t size) {
  const std::span<const std::uint8_t> bytes(data, size);
  if (const int broken = check_image(bytes)) return broken;
  // The same image with the header's SHA-256 made to match its payload, so that mutations of
  // the header and payload reach the accepted path (round trip, .dfu) behind the hash check.
  if (size >= update::kHeaderSize) {
    const std::size_t length = le32(bytes, 24);
    if (length <= size - update::kHeaderSize) {
      std::vector<std::uint8_t> fixed(data, data + size);
      const update::Sha256 h = update::sha256(bytes.subspan(update::kHeaderSize, length));
      std::copy(h.begin(), h.end(), fixed.begin() + 32);
      if (const int broken = check_image(fixed)) return 10 + broken;
    }
  }
  return check_text(std::string(reinterpret_cast<const char *>(data), size));
}

}  // namespace gk::fuzz

GK_FUZZ_DEFINE_MAIN(gk::fuzz::gkfw)
