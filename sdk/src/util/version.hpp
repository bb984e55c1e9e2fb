// SPDX-License-Identifier: Apache-2.0
// Versions as (major, minor, patch) tuples at the width their source carries, and the one packer
// of the public packed form (GK_MAKE_VERSION: 10/10/12 bits). A glove's DEVICE_INFO carries an
// 8-bit major, an 8-bit minor and a 16-bit patch (docs/protocol.md), wider than the packed
// patch: every decision (the downgrade rule) compares tuples; packed values are for display and
// for the public API only.
#pragma once

#include <compare>
#include <cstdint>
#include <string>

namespace gk::util {

/// A version, each component at its full width.
struct Version {
  std::uint32_t major = 0;
  std::uint32_t minor = 0;
  std::uint32_t patch = 0;
  friend constexpr auto operator<=>(const Version &, const Version &) = default;
};

/// The largest component GK_MAKE_VERSION's fields hold: 10, 10 and 12 bits.
inline constexpr std::uint32_t kPackedMajorMax = 0x3FFu;
inline constexpr std::uint32_t kPackedMinorMax = 0x3FFu;
inline constexpr std::uint32_t kPackedPatchMax = 0xFFFu;

/// Whether @p v packs without loss.
constexpr bool fits_packed(const Version &v) {
  return v.major <= kPackedMajorMax && v.minor <= kPackedMinorMax && v.patch <= kPackedPatchMax;
}

/// The public packed form of @p v (GK_MAKE_VERSION), each component saturated at its field's
/// largest value: 0.1.4096 packs as 0.1.4095, never as 0.1.0 (a plain shift would carry the patch
/// into the minor field). Saturation keeps the order (a <= b gives pack(a) <= pack(b)) but may
/// make two versions equal, so nothing may decide on packed values of versions that do not fit.
constexpr std::uint32_t pack_saturated(const Version &v) {
  const std::uint32_t major = v.major < kPackedMajorMax ? v.major : kPackedMajorMax;
  const std::uint32_t minor = v.minor < kPackedMinorMax ? v.minor : kPackedMinorMax;
  const std::uint32_t patch = v.patch < kPackedPatchMax ? v.patch : kPackedPatchMax;
  return (major << 22) | (minor << 12) | patch;
}

/// The tuple of a packed version (every 32-bit value is one).
constexpr Version unpack(std::uint32_t packed) {
  return Version{packed >> 22, (packed >> 12) & kPackedMinorMax, packed & kPackedPatchMax};
}

/// "major.minor.patch".
inline std::string to_string(const Version &v) {
  return std::to_string(v.major) + "." + std::to_string(v.minor) + "." + std::to_string(v.patch);
}

}  // namespace gk::util
