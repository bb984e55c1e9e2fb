// SPDX-License-Identifier: Apache-2.0
// A simulated STM32F405 system bootloader in DfuSe mode (ST AN3156) behind the UsbControl
// interface the libusb backend implements: the DFU state machine (dfuIDLE, dfuDNLOAD-SYNC,
// dfuDNBUSY, dfuDNLOAD-IDLE, dfuMANIFEST-SYNC, dfuMANIFEST, dfuUPLOAD-IDLE, dfuERROR with status
// codes), the DfuSe commands (set address pointer, erase sector, mass erase, get commands), and a
// flash model with the F405's sectors (4 x 16 KiB, 1 x 64 KiB, 7 x 128 KiB at 0x08000000) that
// only clears bits when programmed and must be erased first. Time is simulated: bwPollTimeout
// is the datasheet's typical erase/program time, and the client's waits are added up, never slept.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "update/usb_control.hpp"

namespace gk::update::test {

/// Where the board loses power (it is bus-powered: unplugging it is a power loss). The operation
/// under way is cut short and every later transfer finds no device (libusb's
/// LIBUSB_ERROR_NO_DEVICE); the flash keeps what was done. power_up() starts it again.
enum class PowerCut {
  None,
  Erase,     ///< during the Nth sector erase (0-based, in the order sent): half the sector erased
  Program,   ///< during the Nth programming DNLOAD (in the order sent): its first half programmed
  ReadBack,  ///< at the Nth read-back UPLOAD (in the order sent)
  Leave,     ///< at the zero-length DNLOAD that asks to leave DFU mode
  Manifest,  ///< during the manifestation (the GETSTATUS after it): the bootloader never jumped
};

struct SimFaults {
  int stall_at_transfer = -1;          ///< the Nth control transfer (0-based) is STALLed
  int error_at_block = -1;             ///< programming DNLOAD block N (wValue - 2) fails: errPROG
  int disconnect_at_transfer = -1;     ///< from the Nth transfer on, the device is gone
  bool flip_bit_when_writing = false;  ///< a weak cell: the first byte written loses bit 0
  PowerCut power_cut = PowerCut::None;
  int power_cut_index = 0;  ///< N of PowerCut::Erase, Program, ReadBack (from set_faults())
};

/// What the chip runs after a reset.
enum class Runs {
  Bootloader,  ///< the ROM DfuSe bootloader, on USB as 0483:df11
  Firmware,    ///< the code at 0x08000000 (whether that image is complete is the flash's business)
  Nothing,     ///< locked up: the vector table at 0x08000000 is erased or invalid; not on USB
  Unpowered,
};

class DfuseSimDevice {
 public:
  static constexpr std::uint32_t kFlashBase = 0x08000000u;
  static constexpr std::uint32_t kFlashSize = 1024u * 1024u;
  static constexpr std::uint16_t kTransferSize = 2048;

  DfuseSimDevice();

  /// A USB connection to the device (a new one after a disconnect: the bootloader is still
  /// running, so it re-enumerates in dfuIDLE with its flash as it was); nullptr when no DFU
  /// device is on USB (no power, or the chip runs something else).
  std::unique_ptr<UsbControl> connect();

  /// A power-on reset with the flash as it is. With BOOT0 high the ROM bootloader runs; with
  /// BOOT0 low (the board's normal boot) the Cortex-M4 loads its stack pointer and reset vector
  /// from 0x08000000 (RM0090 2.4: the F405 has no "empty flash" check that would start the
  /// bootloader instead): an erased or invalid vector table locks the core up. Returns runs().
  Runs power_up(bool boot0_high);
  /// The application asking for the bootloader (CMD_REBOOT_BOOTLOADER, firmware/port/stm32f4/
  /// system.c): a reset into the ROM bootloader.
  void reboot_to_bootloader();
  Runs runs() const { return runs_; }
  /// What a BOOT0-low reset would start, from the vector table at 0x08000000.
  Runs boot_from_flash() const;
  /// Writes a plausible vector table (stack pointer in SRAM, Thumb reset vector in the flash) at
  /// the start of @p image, so that a complete image boots (Runs::Firmware).
  static void put_vector_table(std::vector<std::uint8_t> &image);

  /// Faults for the coming transfers; transfer numbers count from this call.
  void set_faults(const SimFaults &faults);

  const std::vector<std::uint8_t> &flash() const { return flash_; }
  std::vector<std::uint8_t> &flash() { return flash_; }
  bool left_dfu() const { return left_; }  ///< manifested: jumped to the image
  std::uint32_t jump_address() const { return jump_address_; }
  bool connected() const { return connected_; }
  std::uint8_t state() const { return state_; }
  std::uint8_t status() const { return status_; }
  int transfers() const { return transfers_; }  ///< since the last set_faults()
  int erases() const { return erases_; }        ///< sector erase commands executed
  std::uint64_t waited_ms() const { return now_ms_; }
  /// Whether every byte outside [@p begin, @p end) of the flash still holds its initial value.
  bool untouched_outside(std::uint32_t begin, std::uint32_t end) const;
  /// The index of the sector holding @p address, or -1.
  static int sector_of(std::uint32_t address);

  /// The control request, as the device sees it (UsbControl of connect()).
  UsbResult control(std::uint8_t request_type, std::uint8_t request, std::uint16_t value,
                    std::span<std::uint8_t> data);
  void wait(std::uint32_t ms) { now_ms_ += ms; }

 private:
  enum class Op { None, SetAddress, Erase, MassErase, Write, Leave, Bad };
  UsbResult stall();
  void start_op(Op op, std::uint32_t address, std::vector<std::uint8_t> data, int block);
  void finish_op();
  bool status_reply(std::span<std::uint8_t> data);  // false: the device died before answering

  std::vector<std::uint8_t> flash_;
  std::vector<std::uint8_t> initial_;
  std::uint8_t state_;
  std::uint8_t status_ = 0;
  std::uint32_t pointer_ = kFlashBase;
  bool left_ = false;
  bool connected_ = true;
  Runs runs_ = Runs::Bootloader;
  int erases_started_ = 0;  // for PowerCut::Erase, Program and ReadBack
  int writes_started_ = 0;
  int uploads_ = 0;
  void cut_power();
  std::uint32_t jump_address_ = 0;
  SimFaults faults_;
  int transfers_ = 0;
  int erases_ = 0;
  std::uint64_t now_ms_ = 0;
  // The command received by the last DNLOAD, run on the next GETSTATUS (AN3156 6.1).
  Op pending_ = Op::None;
  std::uint32_t pending_address_ = 0;
  std::vector<std::uint8_t> pending_data_;
  int pending_block_ = -1;
  std::uint64_t busy_until_ms_ = 0;
};

}  // namespace gk::update::test
