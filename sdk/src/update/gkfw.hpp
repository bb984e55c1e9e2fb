// SPDX-License-Identifier: Apache-2.0
// The signed firmware image container `.gkfw` (docs/formats.md ".gkfw firmware image"): a fixed
// 128-byte little-endian header, the payload (the raw flash image) and an Ed25519 signature over
// header and payload. Keys, packing and checking live here; nothing in this file touches a device.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "util/version.hpp"

namespace gk::update {

inline constexpr std::size_t kHeaderSize = 128;
inline constexpr std::size_t kSignatureSize = 64;
inline constexpr std::size_t kPublicKeySize = 32;
inline constexpr std::size_t kSecretKeySize = 64;
inline constexpr std::uint16_t kFormatVersion = 1;
/// The image area of the STM32F405 (firmware/README.md): sectors 0-9. Sectors 10 and 11 hold the
/// calibration slots, which no firmware image may overwrite.
inline constexpr std::uint32_t kImageAreaStart = 0x08000000u;
inline constexpr std::uint32_t kImageAreaEnd = 0x080C0000u;

using PublicKey = std::array<std::uint8_t, kPublicKeySize>;
using SecretKey = std::array<std::uint8_t, kSecretKeySize>;
using Sha256 = std::array<std::uint8_t, 32>;

/// Why an image was refused. The values are gk_firmware_failure's (firmware.h).
enum class Failure : std::int32_t {
  None = 0,
  Malformed = 1,       ///< not a .gkfw, unknown format version, bad field, truncated, trailing data
  Hash = 2,            ///< the payload does not match the header's SHA-256 (altered payload)
  Signature = 3,       ///< the signature does not verify with the key (altered or foreign image)
  WrongHardware = 4,   ///< the image is for another board
  Downgrade = 5,       ///< older than the firmware on the glove, and no allow_downgrade
  Device = 6,          ///< the glove cannot be reached, or refused to enter its bootloader
  NoBootloader = 7,    ///< no DfuSe device appeared on USB
  Transfer = 8,        ///< the DfuSe transfer failed (the device stays in its bootloader)
  VerifyMismatch = 9,  ///< the flash read back differs from the image
  Io = 10,             ///< a local file could not be read or written
};

/// The header fields (docs/formats.md).
struct ImageHeader {
  std::uint16_t format_version = kFormatVersion;
  std::uint32_t hardware_id = 0;
  std::uint32_t firmware_version = 0;  ///< packed as GK_MAKE_VERSION (image_version_ok())
  std::uint32_t load_address = kImageAreaStart;
  std::uint32_t payload_length = 0;
  Sha256 payload_sha256{};
  std::array<std::uint8_t, 8> key_id{};  ///< first 8 bytes of SHA-256(public key of the signer)
};

/// A parsed image: header, payload, signature. parse() checks the structure and the hash;
/// verify() the signature.
struct Image {
  ImageHeader header;
  std::vector<std::uint8_t> payload;
  std::array<std::uint8_t, kSignatureSize> signature{};
  std::vector<std::uint8_t> signed_bytes;  ///< header + payload, the signed message
};

/// A refusal with its kind; thrown by the functions below (util::Error carries the C code).
struct ImageError {
  Failure failure;
  std::string message;
};

/// libsodium's initialisation, once per process (thread-safe, idempotent).
void init_crypto();

Sha256 sha256(std::span<const std::uint8_t> bytes);
std::array<std::uint8_t, 8> key_id(const PublicKey &key);

/// A new Ed25519 key pair from the system's random source.
void keygen(PublicKey &pub, SecretKey &secret);

/// Key files: one line, `glovekit-ed25519-public-v1 HEX` / `glovekit-ed25519-secret-v1 HEX`.
std::string format_public_key(const PublicKey &key);
std::string format_secret_key(const SecretKey &key);
/// Parse a key file's text; false (and @p why) for anything else.
bool parse_public_key(const std::string &text, PublicKey &out, std::string &why);
bool parse_secret_key(const std::string &text, SecretKey &out, std::string &why);

/// The development vendor public key compiled into the library (vendor_key.cpp).
const PublicKey &vendor_public_key();

/// Builds a signed image. Throws util::Error (Errc::invalid_argument) for an empty payload,
/// one that does not fit the image area from @p load_address, or an unaligned address.
std::vector<std::uint8_t> pack(std::span<const std::uint8_t> payload,
                               std::uint32_t firmware_version, std::uint32_t hardware_id,
                               std::uint32_t load_address, const SecretKey &secret);

/// Parses @p bytes. On a refusal returns false with @p error (Malformed or Hash).
bool parse(std::span<const std::uint8_t> bytes, Image &out, ImageError &error);
/// Checks the signature of a parsed image with @p key (Signature on failure).
bool verify(const Image &image, const PublicKey &key, ImageError &error);

/// Checks the header's range rules (the image area, alignment); shared by parse() and pack().
bool check_layout(std::uint32_t load_address, std::uint32_t length, std::string &why);

/// The largest major and minor an image may claim: a glove reports its version in DEVICE_INFO
/// with an 8-bit major and minor (docs/protocol.md), so an image claiming more could never be
/// compared with the glove it runs on. The patch may use all 12 bits of the packed field.
inline constexpr std::uint32_t kImageMajorMax = 0xFFu;
inline constexpr std::uint32_t kImageMinorMax = 0xFFu;
inline constexpr std::uint32_t kImagePatchMax = util::kPackedPatchMax;

/// Whether an image may claim @p v: at most 255.255.4095, what both the header's packed field
/// (10/10/12 bits) and a glove's DEVICE_INFO (8/8/16 bits) hold. parse() and pack() refuse others.
constexpr bool image_version_ok(const util::Version &v) {
  return v.major <= kImageMajorMax && v.minor <= kImageMinorMax && v.patch <= kImagePatchMax;
}

/// "X.Y.Z" of a packed version, and the reverse (false for anything else; parts must satisfy
/// image_version_ok()).
std::string version_string(std::uint32_t packed);
bool parse_version(const std::string &text, std::uint32_t &packed);

}  // namespace gk::update
