// SPDX-License-Identifier: Apache-2.0
// UsbControl over libusb-1.0: the DFU interface of an STM32 system bootloader (0483:DF11) or any
// DfuSe device, found by USB ID.
#pragma once

#include <cstdint>
#include <memory>

#include "update/usb_control.hpp"

namespace gk::update {

/// Waits up to @p wait_ms for a USB device @p vendor_id:@p product_id with a DFU interface
/// (class 0xFE, subclass 1) and opens it: claims the interface, selects alternate setting 0 and
/// reads wTransferSize from the DFU functional descriptor. Throws util::Error:
/// Errc::not_found when none appears (the message says how many USB devices libusb saw, so an
/// empty bus, e.g. a machine without a USB stack, is told apart from one without a bootloader),
/// Errc::permission_denied when the OS refuses access, Errc::io for other libusb errors.
std::unique_ptr<UsbControl> open_libusb_dfu(std::uint16_t vendor_id, std::uint16_t product_id,
                                            std::uint32_t wait_ms);

}  // namespace gk::update
