// SPDX-License-Identifier: Apache-2.0
// DfuSe files (.dfu, ST UM0391 "DfuSe File Format"): prefix "DfuSe", one target (alternate
// setting 0, "Internal Flash") with one element at the image's load address, and the 16-byte DFU
// suffix (DFU 1.1 appendix B) whose CRC dfu-suffix and dfu-util check.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace gk::update {

/// The STM32 system bootloader's USB identity, written into the suffix.
inline constexpr std::uint16_t kStVendorId = 0x0483;
inline constexpr std::uint16_t kDfuseProductId = 0xDF11;

/// The CRC-32 of the DFU suffix: reflected polynomial 0xEDB88320, initial value 0xFFFFFFFF and,
/// unlike zlib's, no final inversion (DFU 1.1 appendix B; dfu-util's dfu_file.c agrees).
std::uint32_t dfu_crc(std::span<const std::uint8_t> bytes);

/// The whole .dfu file for @p payload at @p address.
std::vector<std::uint8_t> write_dfuse_file(std::span<const std::uint8_t> payload,
                                           std::uint32_t address);

}  // namespace gk::update
