// SPDX-License-Identifier: Apache-2.0
// The USB control-transfer interface the DfuSe client talks through. Two implementations: libusb
// (libusb_dfu.cpp, a real STM32 bootloader) and the simulated STM32 DfuSe device of the tests
// (tests/update/dfuse_sim.hpp). The client never sees which one it has.
#pragma once

#include <cstdint>
#include <span>
#include <string>

namespace gk::update {

enum class UsbStatus {
  Ok,
  Stall,     ///< the device answered with a STALL handshake (LIBUSB_ERROR_PIPE)
  Timeout,   ///< no answer within the timeout
  NoDevice,  ///< the device is gone (unplugged, or reset itself)
  Error,     ///< another USB error; UsbControl::error_message() says which
};

struct UsbResult {
  UsbStatus status = UsbStatus::Ok;
  std::size_t bytes = 0;  ///< bytes moved in the data stage
};

class UsbControl {
 public:
  virtual ~UsbControl() = default;
  UsbControl() = default;
  UsbControl(const UsbControl &) = delete;
  UsbControl &operator=(const UsbControl &) = delete;

  /// One control transfer on endpoint 0. @p request_type bit 7 gives the direction: IN transfers
  /// fill @p data, OUT transfers send it.
  virtual UsbResult control(std::uint8_t request_type, std::uint8_t request, std::uint16_t value,
                            std::uint16_t index, std::span<std::uint8_t> data,
                            std::uint32_t timeout_ms) = 0;
  /// The interface number of the DFU interface (wIndex of class requests).
  virtual std::uint16_t interface_number() const = 0;
  /// wTransferSize of the DFU functional descriptor: the largest DNLOAD/UPLOAD block.
  virtual std::uint16_t transfer_size() const = 0;
  /// The DfuSe memory layout string of alternate setting 0, e.g.
  /// "@Internal Flash  /0x08000000/04*016Kg,01*064Kg,07*128Kg".
  virtual std::string memory_layout() const = 0;
  /// Waits @p ms (bwPollTimeout). The simulated device only adds it up: tests never sleep.
  virtual void wait_ms(std::uint32_t ms) = 0;
  virtual std::string describe() const = 0;
  virtual std::string error_message() const { return {}; }
};

}  // namespace gk::update
