// SPDX-License-Identifier: Apache-2.0
// The libusb backend of UsbControl (libusb_dfu.hpp).
#include "update/libusb_dfu.hpp"

#include <fmt/format.h>
#include <libusb.h>

#include <chrono>
#include <string>
#include <thread>

#include "util/error.hpp"

namespace gk::update {

namespace {

constexpr std::uint8_t kDfuClass = 0xFE, kDfuSubclass = 0x01, kDfuFunctionalType = 0x21;

struct Found {
  libusb_device *device = nullptr;
  std::uint8_t interface = 0;
  std::uint8_t alt_string = 0;  // iInterface of alternate setting 0: the memory layout
  std::uint16_t transfer_size = 2048;
};

class LibusbDfu final : public UsbControl {
 public:
  LibusbDfu(libusb_context *ctx, libusb_device_handle *handle, const Found &f, std::string layout,
            std::string name)
      : ctx_(ctx),
        handle_(handle),
        interface_(f.interface),
        transfer_size_(f.transfer_size),
        layout_(std::move(layout)),
        name_(std::move(name)) {}
  ~LibusbDfu() override {
    libusb_release_interface(handle_, interface_);
    libusb_close(handle_);
    libusb_exit(ctx_);
  }

  UsbResult control(std::uint8_t request_type, std::uint8_t request, std::uint16_t value,
                    std::uint16_t index, std::span<std::uint8_t> data,
                    std::uint32_t timeout_ms) override {
    const int r = libusb_control_transfer(handle_, request_type, request, value, index,
                                          data.empty() ? nullptr : data.data(),
                                          static_cast<std::uint16_t>(data.size()), timeout_ms);
    if (r >= 0) return {UsbStatus::Ok, static_cast<std::size_t>(r)};
    last_error_ = libusb_strerror(static_cast<libusb_error>(r));
    switch (r) {
      case LIBUSB_ERROR_PIPE:
        return {UsbStatus::Stall, 0};
      case LIBUSB_ERROR_TIMEOUT:
        return {UsbStatus::Timeout, 0};
      case LIBUSB_ERROR_NO_DEVICE:
        return {UsbStatus::NoDevice, 0};
      default:
        return {UsbStatus::Error, 0};
    }
  }
  std::uint16_t interface_number() const override { return interface_; }
  std::uint16_t transfer_size() const override { return transfer_size_; }
  std::string memory_layout() const override { return layout_; }
  void wait_ms(std::uint32_t ms) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(ms));
  }
  std::string describe() const override { return name_; }
  std::string error_message() const override { return last_error_; }

 private:
  libusb_context *ctx_;
  libusb_device_handle *handle_;
  std::uint8_t interface_;
  std::uint16_t transfer_size_;
  std::string layout_;
  std::string name_;
  std::string last_error_;
};

/// The DFU interface of @p dev, if it has one.
bool find_dfu_interface(libusb_device *dev, Found &out) {
  libusb_config_descriptor *config = nullptr;
  if (libusb_get_active_config_descriptor(dev, &config) != 0 &&
      libusb_get_config_descriptor(dev, 0, &config) != 0) {
    return false;
  }
  bool found = false;
  for (int i = 0; i < config->bNumInterfaces && !found; ++i) {
    const libusb_interface &itf = config->interface[i];
    for (int a = 0; a < itf.num_altsetting; ++a) {
      const libusb_interface_descriptor &d = itf.altsetting[a];
      if (d.bInterfaceClass != kDfuClass || d.bInterfaceSubClass != kDfuSubclass) continue;
      if (d.bAlternateSetting != 0) continue;
      out.device = dev;
      out.interface = d.bInterfaceNumber;
      out.alt_string = d.iInterface;
      // DFU functional descriptor (DFU 1.1 table 4.2): bLength, type 0x21, bmAttributes,
      // wDetachTimeOut, wTransferSize at offset 5.
      const unsigned char *extra = d.extra;
      int left = d.extra_length;
      while (left >= 2 && extra[0] >= 2 && extra[0] <= left) {
        if (extra[1] == kDfuFunctionalType && extra[0] >= 7) {
          out.transfer_size = static_cast<std::uint16_t>(extra[5] | (extra[6] << 8));
        }
        left -= extra[0];
        extra += extra[0];
      }
      found = true;
      break;
    }
  }
  libusb_free_config_descriptor(config);
  return found;
}

[[noreturn]] void raise_usb(int r, const std::string &what) {
  const util::Errc code = r == LIBUSB_ERROR_ACCESS ? util::Errc::permission_denied : util::Errc::io;
  util::raise(code, "{}: {}{}", what, libusb_strerror(static_cast<libusb_error>(r)),
              r == LIBUSB_ERROR_ACCESS
                  ? " (give your user access to the bootloader, 0483:df11: docs/firmware-update.md)"
                  : "");
}

}  // namespace

std::unique_ptr<UsbControl> open_libusb_dfu(std::uint16_t vendor_id, std::uint16_t product_id,
                                            std::uint32_t wait_ms) {
  libusb_context *ctx = nullptr;
  if (int r = libusb_init(&ctx); r != 0) raise_usb(r, "libusb_init");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(wait_ms);
  ssize_t seen = 0;
  for (;;) {
    libusb_device **list = nullptr;
    seen = libusb_get_device_list(ctx, &list);
    if (seen < 0) {
      libusb_exit(ctx);
      raise_usb(static_cast<int>(seen), "libusb_get_device_list");
    }
    Found f;
    for (ssize_t i = 0; i < seen && f.device == nullptr; ++i) {
      libusb_device_descriptor desc{};
      if (libusb_get_device_descriptor(list[i], &desc) != 0) continue;
      if (desc.idVendor != vendor_id || desc.idProduct != product_id) continue;
      find_dfu_interface(list[i], f);
    }
    if (f.device != nullptr) {
      libusb_device_handle *handle = nullptr;
      int r = libusb_open(f.device, &handle);
      const std::string name =
          fmt::format("usb {:04x}:{:04x} (bus {} address {})", vendor_id, product_id,
                      libusb_get_bus_number(f.device), libusb_get_device_address(f.device));
      libusb_free_device_list(list, 1);
      if (r != 0) {
        libusb_exit(ctx);
        raise_usb(r, "opening " + name);
      }
      libusb_set_auto_detach_kernel_driver(handle, 1);
      if ((r = libusb_claim_interface(handle, f.interface)) != 0 ||
          (r = libusb_set_interface_alt_setting(handle, f.interface, 0)) != 0) {
        libusb_close(handle);
        libusb_exit(ctx);
        raise_usb(r, "claiming the DFU interface of " + name);
      }
      unsigned char text[256] = {};
      std::string layout;
      if (f.alt_string != 0) {
        const int n = libusb_get_string_descriptor_ascii(handle, f.alt_string, text, sizeof text);
        if (n > 0) layout.assign(reinterpret_cast<const char *>(text), static_cast<std::size_t>(n));
      }
      return std::make_unique<LibusbDfu>(ctx, handle, f, layout, name);
    }
    libusb_free_device_list(list, 1);
    if (std::chrono::steady_clock::now() >= deadline) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  libusb_exit(ctx);
  util::raise(util::Errc::not_found,
              "no DfuSe bootloader {:04x}:{:04x} on USB{}: libusb enumerated {} USB device{}{}",
              vendor_id, product_id, wait_ms > 0 ? fmt::format(" within {} ms", wait_ms) : "", seen,
              seen == 1 ? "" : "s",
              seen == 0 ? " (no USB devices at all: no USB stack or no permission to see it)" : "");
}

}  // namespace gk::update
