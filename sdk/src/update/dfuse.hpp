// SPDX-License-Identifier: Apache-2.0
// The DfuSe client (ST AN3156 "USB DFU protocol used in the STM32 bootloader"): set the address
// pointer, erase the sectors the image covers, download blocks, poll GETSTATUS for bwPollTimeout,
// read back with UPLOAD and compare, then leave (manifest: the bootloader jumps to the image).
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "update/usb_control.hpp"

namespace gk::update {

// DFU 1.1 class requests (AN3156 section 3).
enum DfuRequest : std::uint8_t {
  kDfuDetach = 0,
  kDfuDnload = 1,
  kDfuUpload = 2,
  kDfuGetStatus = 3,
  kDfuClrStatus = 4,
  kDfuGetState = 5,
  kDfuAbort = 6,
};

// DFU device states (DFU 1.1 section 6.1.2; the DfuSe bootloader uses dfuIDLE upward).
enum DfuState : std::uint8_t {
  kAppIdle = 0,
  kAppDetach = 1,
  kDfuIdle = 2,
  kDfuDnloadSync = 3,
  kDfuDnBusy = 4,
  kDfuDnloadIdle = 5,
  kDfuManifestSync = 6,
  kDfuManifest = 7,
  kDfuManifestWaitReset = 8,
  kDfuUploadIdle = 9,
  kDfuError = 10,
};

// bStatus codes.
enum DfuStatus : std::uint8_t {
  kStatusOk = 0,
  kErrTarget = 1,
  kErrFile = 2,
  kErrWrite = 3,
  kErrErase = 4,
  kErrCheckErased = 5,
  kErrProg = 6,
  kErrVerify = 7,
  kErrAddress = 8,
  kErrNotDone = 9,
  kErrFirmware = 10,
  kErrVendor = 11,
  kErrUsbr = 12,
  kErrPor = 13,
  kErrUnknown = 14,
  kErrStalledPkt = 15,
};

// DfuSe commands, the first byte of a DNLOAD with wValue 0 (AN3156 section 6).
inline constexpr std::uint8_t kCmdGetCommands = 0x00;
inline constexpr std::uint8_t kCmdSetAddress = 0x21;
inline constexpr std::uint8_t kCmdErase = 0x41;
inline constexpr std::uint8_t kCmdReadUnprotect = 0x92;

const char *dfu_state_name(std::uint8_t state);
const char *dfu_status_name(std::uint8_t status);

/// One flash sector of the device's memory layout.
struct Sector {
  std::uint32_t address = 0;
  std::uint32_t size = 0;
  bool erasable = true;  ///< 'e' or 'g' in the layout string
  bool writable = true;  ///< 'g' or 'f'... ('a' read-only)
};

/// Parses a DfuSe memory layout string ("@Name /0xADDR/N*SSSu,..."). Throws util::Error
/// (Errc::protocol) for a malformed one.
std::vector<Sector> parse_memory_layout(const std::string &layout);

/// What the progress callback reports.
enum class Phase { Erase, Download, Verify, Leave };

struct DfuseOptions {
  /// Called after each sector, block and read-back block: (phase, done, total) in bytes.
  std::function<void(Phase, std::uint64_t, std::uint64_t)> progress;
  std::uint32_t timeout_ms = 5000;  ///< per control transfer
  /// GETSTATUS polls per command before the device counts as hung (each waits bwPollTimeout).
  int max_polls = 200;
};

/// How far a run got before it failed: what the device's flash holds now.
enum class Reached {
  Nothing,   ///< no erase was sent: the flash is as it was
  Erase,     ///< an erase was sent: the image is incomplete, its vector table still erased
  Written,   ///< all written and read back but the vector table, written last, not read back
  Verified,  ///< read back equal to the image; only leaving DFU mode failed
};

/// Why a DfuSe run failed. Unless the device is gone it stays in its bootloader; a new run starts
/// over from the erase.
struct DfuseError {
  bool verify_mismatch = false;  ///< everything went through but the read-back differed
  Reached reached = Reached::Nothing;
  bool device_gone = false;  ///< the failing transfer found no device (unplugged, power lost)
  std::string message;
};

/// Programs @p payload at @p address and reads it back; on success leaves DFU mode (the device
/// resets into the new image). The first 8 bytes (a Cortex-M vector table's stack pointer and
/// reset vector) are written after the rest has been written and read back, so that the board
/// never boots a half-written image: until they are written, it locks up at reset. Returns false
/// with @p error on any failure. Before the first erase, a device left in dfuERROR or mid-transfer
/// by an earlier run is brought back to dfuIDLE (CLRSTATUS / ABORT), which is what makes a second
/// run recover.
bool dfuse_program(UsbControl &usb, std::span<const std::uint8_t> payload, std::uint32_t address,
                   const DfuseOptions &options, DfuseError &error);

}  // namespace gk::update
