// SPDX-License-Identifier: Apache-2.0
// DfuSe file writer (dfu_file.hpp). Layout from UM0391: prefix 11 bytes, target prefix 274 bytes,
// element header 8 bytes, data, suffix 16 bytes; all multi-byte fields little-endian.
#include "update/dfu_file.hpp"

#include <cstring>

#include "update/bytes.hpp"

namespace gk::update {

std::uint32_t dfu_crc(std::span<const std::uint8_t> bytes) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::uint8_t b : bytes) {
    crc ^= b;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return crc;
}

std::vector<std::uint8_t> write_dfuse_file(std::span<const std::uint8_t> payload,
                                           std::uint32_t address) {
  constexpr std::size_t kPrefix = 11, kTargetPrefix = 274, kElementHeader = 8;
  const std::uint32_t element_bytes = static_cast<std::uint32_t>(kElementHeader + payload.size());
  std::vector<std::uint8_t> out;
  out.reserve(kPrefix + kTargetPrefix + element_bytes + 16);
  // Prefix: signature, bVersion 1, DFUImageSize (the file without the suffix), bTargets.
  for (char c : {'D', 'f', 'u', 'S', 'e'}) out.push_back(static_cast<std::uint8_t>(c));
  out.push_back(0x01);
  put_u32(out, static_cast<std::uint32_t>(kPrefix + kTargetPrefix + element_bytes));
  out.push_back(1);
  // Target prefix: signature, bAlternateSetting, bTargetNamed, szTargetName[255], dwTargetSize,
  // dwNbElements.
  for (char c : {'T', 'a', 'r', 'g', 'e', 't'}) out.push_back(static_cast<std::uint8_t>(c));
  out.push_back(0);  // alternate setting 0: the bootloader's internal flash
  put_u32(out, 1);
  const char name[] = "Internal Flash";
  const std::size_t name_at = out.size();
  out.resize(name_at + 255, 0);
  std::memcpy(out.data() + name_at, name, sizeof name - 1);
  put_u32(out, element_bytes);
  put_u32(out, 1);
  // The element.
  put_u32(out, address);
  put_u32(out, static_cast<std::uint32_t>(payload.size()));
  out.insert(out.end(), payload.begin(), payload.end());
  // Suffix: bcdDevice (any), idProduct, idVendor, bcdDFU 0x011A (DfuSe), "UFD", bLength, dwCRC.
  put_u16(out, 0xFFFF);
  put_u16(out, kDfuseProductId);
  put_u16(out, kStVendorId);
  put_u16(out, 0x011A);
  out.push_back('U');
  out.push_back('F');
  out.push_back('D');
  out.push_back(16);
  put_u32(out, dfu_crc(out));
  return out;
}

}  // namespace gk::update
