// SPDX-License-Identifier: Apache-2.0
// The simulated STM32F405 DfuSe bootloader (dfuse_sim.hpp).
#include "update/dfuse_sim.hpp"

#include <algorithm>
#include <cstring>

#include "update/bytes.hpp"
#include "update/dfuse.hpp"

namespace gk::update::test {

namespace {

// STM32F405 flash: sectors 0-3 16 KiB, 4 64 KiB, 5-11 128 KiB (RM0090 table 5).
constexpr std::uint32_t kSectorSize[12] = {16384,  16384,  16384,  16384,  65536,  131072,
                                           131072, 131072, 131072, 131072, 131072, 131072};
// Typical sector erase times at x32 parallelism (STM32F405 datasheet, table "Flash memory
// programming"): 16 KiB 250 ms, 64 KiB 550 ms, 128 KiB 1100 ms; a 2 KiB block of word writes
// (16 us each) about 8 ms, reported as 10 ms.
std::uint32_t erase_ms(std::uint32_t size) {
  return size == 16384 ? 250 : size == 65536 ? 550 : 1100;
}
constexpr std::uint32_t kProgramMs = 10;
constexpr std::uint32_t kCommandMs = 1;
const char *const kLayout = "@Internal Flash  /0x08000000/04*016Kg,01*064Kg,07*128Kg";

class SimUsb final : public UsbControl {
 public:
  explicit SimUsb(DfuseSimDevice &dev) : dev_(dev) {}
  UsbResult control(std::uint8_t request_type, std::uint8_t request, std::uint16_t value,
                    std::uint16_t index, std::span<std::uint8_t> data, std::uint32_t) override {
    if (index != 0) return {UsbStatus::Stall, 0};
    return dev_.control(request_type, request, value, data);
  }
  std::uint16_t interface_number() const override { return 0; }
  std::uint16_t transfer_size() const override { return DfuseSimDevice::kTransferSize; }
  std::string memory_layout() const override { return kLayout; }
  void wait_ms(std::uint32_t ms) override { dev_.wait(ms); }
  std::string describe() const override { return "simulated STM32F405 DfuSe bootloader"; }
  std::string error_message() const override { return "simulated USB error"; }

 private:
  DfuseSimDevice &dev_;
};

}  // namespace

DfuseSimDevice::DfuseSimDevice() : flash_(kFlashSize, 0xFF), state_(kDfuIdle) {
  // An old image in sectors 0-1 and a calibration blob in sector 10: what must survive or go.
  for (std::size_t i = 0; i < 20000; ++i) flash_[i] = static_cast<std::uint8_t>(i * 7 + 1);
  put_vector_table(flash_);
  for (std::size_t i = 0; i < 4096; ++i) flash_[0xC0000 + i] = static_cast<std::uint8_t>(i ^ 0x5A);
  initial_ = flash_;
}

void DfuseSimDevice::put_vector_table(std::vector<std::uint8_t> &image) {
  if (image.size() < 8) image.resize(8, 0xFF);
  set_u32(image.data(), 0x20020000u);      // initial SP: the top of SRAM1+2
  set_u32(image.data() + 4, 0x08000189u);  // Reset_Handler past the F405's 98 vectors, Thumb bit
}

Runs DfuseSimDevice::boot_from_flash() const {
  const std::uint32_t sp = get_u32(flash_.data());
  const std::uint32_t reset = get_u32(flash_.data() + 4);
  // The core faults on a stack pointer outside RAM or a reset vector without the Thumb bit or
  // outside the flash (0xFFFFFFFF, erased, is both), and its HardFault vector is no better: lockup.
  const bool sp_ok =
      (sp > 0x20000000u && sp <= 0x20020000u) || (sp > 0x10000000u && sp <= 0x10010000u);
  const bool reset_ok = (reset & 1u) != 0 && reset >= kFlashBase && reset < kFlashBase + kFlashSize;
  return sp_ok && reset_ok ? Runs::Firmware : Runs::Nothing;
}

Runs DfuseSimDevice::power_up(bool boot0_high) {
  runs_ = boot0_high ? Runs::Bootloader : boot_from_flash();
  connected_ = runs_ == Runs::Bootloader;
  state_ = kDfuIdle;
  status_ = kStatusOk;
  pending_ = Op::None;
  pointer_ = kFlashBase;
  left_ = false;
  return runs_;
}

void DfuseSimDevice::reboot_to_bootloader() { power_up(true); }

void DfuseSimDevice::cut_power() {
  runs_ = Runs::Unpowered;
  connected_ = false;
  pending_ = Op::None;
}

std::unique_ptr<UsbControl> DfuseSimDevice::connect() {
  if (runs_ != Runs::Bootloader) return nullptr;
  if (!connected_) {
    // Re-enumeration after a disconnect: the bootloader runs on (the device was never reset into
    // the application) and starts over in dfuIDLE.
    connected_ = true;
    state_ = kDfuIdle;
    status_ = kStatusOk;
    pending_ = Op::None;
  }
  return std::make_unique<SimUsb>(*this);
}

void DfuseSimDevice::set_faults(const SimFaults &faults) {
  faults_ = faults;
  transfers_ = 0;
  erases_started_ = 0;
  writes_started_ = 0;
  uploads_ = 0;
}

int DfuseSimDevice::sector_of(std::uint32_t address) {
  std::uint32_t at = kFlashBase;
  for (int i = 0; i < 12; ++i) {
    if (address >= at && address < at + kSectorSize[i]) return i;
    at += kSectorSize[i];
  }
  return -1;
}

bool DfuseSimDevice::untouched_outside(std::uint32_t begin, std::uint32_t end) const {
  for (std::uint32_t i = 0; i < kFlashSize; ++i) {
    const std::uint32_t a = kFlashBase + i;
    if ((a < begin || a >= end) && flash_[i] != initial_[i]) return false;
  }
  return true;
}

UsbResult DfuseSimDevice::stall() {
  state_ = kDfuError;
  status_ = kErrStalledPkt;
  return {UsbStatus::Stall, 0};
}

void DfuseSimDevice::start_op(Op op, std::uint32_t address, std::vector<std::uint8_t> data,
                              int block) {
  pending_ = op;
  pending_address_ = address;
  pending_data_ = std::move(data);
  pending_block_ = block;
  state_ = kDfuDnloadSync;
}

void DfuseSimDevice::finish_op() {
  const Op op = pending_;
  pending_ = Op::None;
  std::uint8_t result = kStatusOk;
  const auto in_flash = [](std::uint64_t a, std::uint64_t n) {
    return a >= kFlashBase && a + n <= std::uint64_t{kFlashBase} + kFlashSize;
  };
  switch (op) {
    case Op::None:
      break;
    case Op::SetAddress:
      if (!in_flash(pending_address_, 1)) {
        result = kErrTarget;
      } else {
        pointer_ = pending_address_;
      }
      break;
    case Op::Erase: {
      const int s = sector_of(pending_address_);
      if (s < 0) {
        result = kErrTarget;
        break;
      }
      std::uint32_t start = 0;
      for (int i = 0; i < s; ++i) start += kSectorSize[i];
      std::fill_n(flash_.begin() + start, kSectorSize[s], 0xFF);
      ++erases_;
      break;
    }
    case Op::MassErase:
      std::fill(flash_.begin(), flash_.end(), 0xFF);
      ++erases_;
      break;
    case Op::Write: {
      if (!in_flash(pending_address_, pending_data_.size())) {
        result = kErrTarget;
        break;
      }
      if (pending_block_ == faults_.error_at_block) {
        result = kErrProg;
        break;
      }
      // NOR flash: programming only clears bits; the bootloader reads back what it wrote.
      const std::size_t off = pending_address_ - kFlashBase;
      for (std::size_t i = 0; i < pending_data_.size(); ++i) {
        flash_[off + i] = static_cast<std::uint8_t>(flash_[off + i] & pending_data_[i]);
      }
      if (faults_.flip_bit_when_writing && !pending_data_.empty()) {
        flash_[off] = static_cast<std::uint8_t>(flash_[off] ^ 0x01);
        faults_.flip_bit_when_writing = false;
        break;  // the weak cell reads back as written by luck: only the host's read-back sees it
      }
      if (!std::equal(pending_data_.begin(), pending_data_.end(), flash_.begin() + off)) {
        result = kErrVerify;  // written over bytes that were not erased
      }
      break;
    }
    case Op::Leave:
      break;
    case Op::Bad:
      result = kErrTarget;
      break;
  }
  status_ = result;
  state_ = result == kStatusOk ? kDfuDnloadIdle : kDfuError;
}

bool DfuseSimDevice::status_reply(std::span<std::uint8_t> data) {
  std::uint32_t poll = 0;
  if (state_ == kDfuDnloadSync) {
    // The command starts now; its result is known after bwPollTimeout (AN3156 6.1).
    switch (pending_) {
      case Op::Erase: {
        const int s = sector_of(pending_address_);
        poll = erase_ms(s >= 0 ? kSectorSize[s] : 16384);
        break;
      }
      case Op::MassErase:
        poll = 12000;
        break;
      case Op::Write:
        poll = kProgramMs;
        break;
      default:
        poll = kCommandMs;
        break;
    }
    state_ = kDfuDnBusy;
    busy_until_ms_ = now_ms_ + poll;
    // A power cut while this operation runs: it is cut short half way (the answer that started
    // it still went out), and the board is dark from the next transfer on.
    const std::size_t off = pending_address_ - kFlashBase;
    if (pending_ == Op::Erase && faults_.power_cut == PowerCut::Erase &&
        erases_started_++ == faults_.power_cut_index) {
      const int sector = sector_of(pending_address_);
      if (sector >= 0) {
        std::uint32_t start = 0;
        for (int i = 0; i < sector; ++i) start += kSectorSize[i];
        std::fill_n(flash_.begin() + start, kSectorSize[sector] / 2, 0xFF);
      }
      cut_power();
    } else if (pending_ == Op::Write && faults_.power_cut == PowerCut::Program &&
               writes_started_++ == faults_.power_cut_index &&
               off + pending_data_.size() <= flash_.size()) {
      for (std::size_t i = 0; i < pending_data_.size() / 2; ++i) {
        flash_[off + i] = static_cast<std::uint8_t>(flash_[off + i] & pending_data_[i]);
      }
      cut_power();
    }
  } else if (state_ == kDfuDnBusy) {
    if (now_ms_ < busy_until_ms_) {
      poll = static_cast<std::uint32_t>(busy_until_ms_ - now_ms_);  // asked too early: still busy
    } else {
      finish_op();
    }
  } else if (state_ == kDfuManifestSync) {
    if (faults_.power_cut == PowerCut::Manifest) {
      cut_power();
      return false;  // dark before it answered
    }
    state_ = kDfuManifest;
  }
  data[0] = status_;
  data[1] = static_cast<std::uint8_t>(poll);
  data[2] = static_cast<std::uint8_t>(poll >> 8);
  data[3] = static_cast<std::uint8_t>(poll >> 16);
  data[4] = state_;
  data[5] = 0;
  if (state_ == kDfuManifest) {
    // The bootloader jumps to the image: the USB device is gone.
    left_ = true;
    jump_address_ = pointer_;
    connected_ = false;
    runs_ = boot_from_flash();
  }
  return true;
}

UsbResult DfuseSimDevice::control(std::uint8_t request_type, std::uint8_t request,
                                  std::uint16_t value, std::span<std::uint8_t> data) {
  const int n = transfers_++;
  if (n == faults_.disconnect_at_transfer) connected_ = false;
  const bool in = (request_type & 0x80) != 0;
  if (connected_ && request == kDfuUpload && in && value >= 2 &&
      faults_.power_cut == PowerCut::ReadBack && uploads_++ == faults_.power_cut_index) {
    cut_power();
  }
  if (connected_ && request == kDfuDnload && !in && data.empty() &&
      faults_.power_cut == PowerCut::Leave) {
    cut_power();
  }
  if (!connected_) return {UsbStatus::NoDevice, 0};
  if (n == faults_.stall_at_transfer) return stall();
  if ((request_type & 0x7F) != 0x21) return stall();  // class request to the interface only
  switch (request) {
    case kDfuDnload: {
      if (in || (state_ != kDfuIdle && state_ != kDfuDnloadIdle)) return stall();
      if (value == 1 || data.size() > kTransferSize) return stall();
      if (value >= 2) {
        start_op(Op::Write, pointer_ + static_cast<std::uint32_t>(value - 2) * kTransferSize,
                 std::vector<std::uint8_t>(data.begin(), data.end()), value - 2);
        return {UsbStatus::Ok, data.size()};
      }
      if (data.empty()) {
        if (state_ != kDfuDnloadIdle) return stall();
        state_ = kDfuManifestSync;
        return {UsbStatus::Ok, 0};
      }
      const std::uint8_t cmd = data[0];
      const std::uint32_t address = data.size() == 5 ? get_u32(data.data() + 1) : 0;
      Op op = Op::Bad;
      if (cmd == kCmdGetCommands && data.size() == 1) op = Op::None;
      if (cmd == kCmdSetAddress && data.size() == 5) op = Op::SetAddress;
      if (cmd == kCmdErase && data.size() == 1) op = Op::MassErase;
      if (cmd == kCmdErase && data.size() == 5) op = Op::Erase;
      start_op(op, address, {}, -1);
      return {UsbStatus::Ok, data.size()};
    }
    case kDfuUpload: {
      if (!in || (state_ != kDfuIdle && state_ != kDfuUploadIdle)) return stall();
      if (value == 0) {
        const std::uint8_t cmds[4] = {kCmdGetCommands, kCmdSetAddress, kCmdErase,
                                      kCmdReadUnprotect};
        const std::size_t k = std::min<std::size_t>(data.size(), 4);
        std::memcpy(data.data(), cmds, k);
        state_ = kDfuUploadIdle;
        return {UsbStatus::Ok, k};
      }
      if (value == 1 || data.size() > kTransferSize) return stall();
      const std::uint64_t address =
          std::uint64_t{pointer_} + std::uint64_t{value - 2u} * kTransferSize;
      if (address < kFlashBase || address + data.size() > std::uint64_t{kFlashBase} + kFlashSize) {
        return stall();
      }
      std::memcpy(data.data(), flash_.data() + (address - kFlashBase), data.size());
      state_ = kDfuUploadIdle;
      return {UsbStatus::Ok, data.size()};
    }
    case kDfuGetStatus:
      if (!in || data.size() < 6) return stall();
      if (!status_reply(data)) return {UsbStatus::NoDevice, 0};
      return {UsbStatus::Ok, 6};
    case kDfuClrStatus:
      if (in || state_ != kDfuError) return stall();
      state_ = kDfuIdle;
      status_ = kStatusOk;
      return {UsbStatus::Ok, 0};
    case kDfuGetState:
      if (!in || data.empty()) return stall();
      data[0] = state_;
      return {UsbStatus::Ok, 1};
    case kDfuAbort:
      if (in || state_ == kDfuError || state_ == kDfuDnBusy || state_ == kDfuManifest) {
        return stall();
      }
      state_ = kDfuIdle;
      pending_ = Op::None;
      return {UsbStatus::Ok, 0};
    default:
      return stall();
  }
}

}  // namespace gk::update::test
