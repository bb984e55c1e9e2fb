// SPDX-License-Identifier: Apache-2.0
// hid://: the hidapi backend of ReportDevice, enumeration and opening (hidapi 0.13, the hidraw
// backend on Linux; the same calls work with its Windows and macOS backends).
#include <errno.h>
#include <hidapi.h>

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <mutex>
#include <thread>
#include <utility>

#include "transport/hid_stream.hpp"
#include "util/error.hpp"
#include "util/log.hpp"

namespace gk::transport {
namespace {

// hidapi's wide strings (UTF-32 on Linux and macOS, UTF-16 on Windows) as UTF-8.
std::string utf8(const wchar_t *text) {
  std::string out;
  if (text == nullptr) return out;
  for (const wchar_t *p = text; *p != 0; ++p) {
    auto cp = static_cast<std::uint32_t>(*p);
    if constexpr (sizeof(wchar_t) == 2) {
      if (cp >= 0xD800 && cp < 0xDC00 && p[1] >= 0xDC00 && p[1] < 0xE000) {
        cp = 0x10000 + ((cp - 0xD800) << 10) + (static_cast<std::uint32_t>(p[1]) - 0xDC00);
        ++p;
      }
    }
    if (cp >= 0xD800 && cp < 0xE000) cp = 0xFFFD;  // a lone surrogate
    if (cp < 0x80) {
      out += static_cast<char>(cp);
    } else if (cp < 0x800) {
      out += static_cast<char>(0xC0 | (cp >> 6));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
      out += static_cast<char>(0xE0 | (cp >> 12));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
      out += static_cast<char>(0xF0 | (cp >> 18));
      out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    }
  }
  return out;
}

// hidapi keeps its last global error (hid_init, hid_enumerate, hid_open_path) in one unguarded
// variable and hid_init() is not thread-safe: every global call goes through this mutex.
std::mutex &global_mutex() {
  static std::mutex m;
  return m;
}

// hid_init() once per process; hid_exit() is never called (another user of hidapi in the
// process may still need it). Caller holds global_mutex().
bool ready_locked(std::string &why) {
  static bool tried = false;
  static bool ok = false;
  static std::string error;
  if (!tried) {
    tried = true;
    ok = hid_init() == 0;
    if (!ok) error = utf8(hid_error(nullptr));
  }
  why = error;
  return ok;
}

#if defined(__linux__)
constexpr const char *kNotFoundHint =
    "check that it is plugged in with a data cable and switched on (lsusb lists {0}); the "
    "kernel's hidraw driver must be loaded, and the udev rule 70-glovekit.rules installed so "
    "that its /dev/hidraw node is yours (the .deb installs it; docs/transports.md)";
constexpr const char *kHidPermissionHint =
    "install the udev rule 70-glovekit.rules (the .deb puts it in /usr/lib/udev/rules.d; from "
    "the source tree: sudo cp sdk/udev/70-glovekit.rules /etc/udev/rules.d/) && "
    "sudo udevadm control --reload && sudo udevadm trigger, then plug the glove in again "
    "(docs/transports.md)";
#else
constexpr const char *kNotFoundHint =
    "check that it is plugged in with a data cable and switched on (the system's USB device list "
    "shows {0})";
constexpr const char *kHidPermissionHint = "check the system's permissions for USB-HID devices";
#endif

std::string id_text(std::uint16_t vid, std::uint16_t pid) {
  return fmt::format("{:04x}:{:04x}", vid, pid);
}

// The interfaces of the ID whose descriptor is the glove's. Caller holds global_mutex().
std::vector<HidDeviceInfo> enumerate_locked(std::uint16_t vid, std::uint16_t pid) {
  std::vector<HidDeviceInfo> out;
  hid_device_info *list = hid_enumerate(vid, pid);
  for (const hid_device_info *d = list; d != nullptr; d = d->next) {
    if (d->usage_page != GK_HID_USAGE_PAGE || d->usage != GK_HID_USAGE) continue;
    HidDeviceInfo info;
    info.path = d->path != nullptr ? d->path : "";
    info.vendor_id = d->vendor_id;
    info.product_id = d->product_id;
    info.serial = utf8(d->serial_number);
    info.product = utf8(d->product_string);
    info.manufacturer = utf8(d->manufacturer_string);
    out.push_back(std::move(info));
  }
  hid_free_enumeration(list);
  return out;
}

// One opened interface. hidapi's per-device error string is replaced by every call on the
// device, reads and writes alike, without a lock; so calls are serialised here, and a read
// waits at most HidStream::kReadSlice, which bounds how long a command write waits for it.
class HidapiDevice final : public ReportDevice {
 public:
  explicit HidapiDevice(hid_device *device) : device_(device) {}
  ~HidapiDevice() override { close(); }

  IoResult read_report(std::span<std::uint8_t> report, std::chrono::milliseconds timeout) override {
    // A writer waiting for the device goes first: the reader comes back every slice anyway.
    while (writers_waiting_.load() > 0) std::this_thread::yield();
    std::lock_guard lock(io_mutex_);
    if (device_ == nullptr) return {IoStatus::Closed, 0};
    const int n =
        hid_read_timeout(device_, report.data(), report.size(), static_cast<int>(timeout.count()));
    if (n < 0) {
      // hidapi returns -1 for every failure of an opened device: on hidraw that is the node
      // going away (poll error or hang-up, ENODEV), the one failure a read has in practice.
      set_error(fmt::format("the glove went away (hid_read: {})", utf8(hid_error(device_))));
      return {IoStatus::Disconnected, 0};
    }
    if (n == 0) return {IoStatus::Timeout, 0};
    return {IoStatus::Ok, static_cast<std::size_t>(n)};
  }

  IoResult write_report(std::span<const std::uint8_t, GK_HID_REPORT_BYTES> report) override {
    // Report ID 0 in front: the descriptor has no report IDs (gk_hid_report.h).
    std::uint8_t buffer[1 + GK_HID_REPORT_BYTES];
    buffer[0] = 0;
    std::memcpy(buffer + 1, report.data(), report.size());
    writers_waiting_.fetch_add(1);
    std::lock_guard lock(io_mutex_);
    writers_waiting_.fetch_sub(1);
    if (device_ == nullptr) return {IoStatus::Closed, 0};
    const int n = hid_write(device_, buffer, sizeof buffer);
    if (n < 0) {
      set_error(fmt::format("the glove went away (hid_write: {})", utf8(hid_error(device_))));
      return {IoStatus::Disconnected, 0};
    }
    return {IoStatus::Ok, report.size()};
  }

  void close() override {
    std::lock_guard lock(io_mutex_);
    if (device_ != nullptr) hid_close(device_);
    device_ = nullptr;
  }

  std::string error_message() const override {
    std::lock_guard lock(error_mutex_);
    return error_;
  }

 private:
  void set_error(std::string message) {
    std::lock_guard lock(error_mutex_);
    error_ = std::move(message);
  }

  hid_device *device_;
  std::mutex io_mutex_;
  std::atomic<int> writers_waiting_{0};
  mutable std::mutex error_mutex_;
  std::string error_;
};

// Opens one interface found by enumerate_locked(). Throws util::Error as open_hid() says.
// Caller holds global_mutex().
std::unique_ptr<ReportDevice> open_interface_locked(const HidDeviceInfo &d,
                                                    const std::string &uri) {
  errno = 0;
  hid_device *device = hid_open_path(d.path.c_str());
  if (device == nullptr) {
    const int e = errno;
    const std::string text = utf8(hid_error(nullptr));
    if (e == EACCES || e == EPERM || text.find("Permission denied") != std::string::npos) {
      util::raise(util::Errc::permission_denied, "{}: permission denied opening {}: {}", uri,
                  d.path, kHidPermissionHint);
    }
    util::raise(util::Errc::io, "{}: cannot open {}: {}", uri, d.path, text);
  }
  return std::make_unique<HidapiDevice>(device);
}

// How the interface of @p first is opened again once it went away: the glove with its serial
// number under the same VID:PID, wherever the OS puts it (an unplugged and replugged glove
// usually gets another /dev/hidraw node). An interface without a serial number cannot be told
// from another glove's by the OS: then each attempt takes the next interface of the VID:PID,
// its old node first, and the engine's hello check (device/device.cpp) refuses another glove
// until the right one is taken.
ReportDeviceOpener reopener_of(const HidDeviceInfo &first) {
  return [vid = first.vendor_id, pid = first.product_id, serial = first.serial, path = first.path,
          attempt = std::size_t{0}]() mutable -> std::unique_ptr<ReportDevice> {
    const std::string uri = hid_uri(vid, pid, serial);
    std::unique_ptr<ReportDevice> device;
    std::string opened_at;
    {
      std::lock_guard lock(global_mutex());
      std::string why;
      if (!ready_locked(why)) {
        util::raise(util::Errc::io, "{}: the HID library (hidapi) did not start: {}", uri, why);
      }
      std::vector<HidDeviceInfo> found = enumerate_locked(vid, pid);
      if (!serial.empty()) {
        std::erase_if(found, [&](const HidDeviceInfo &d) { return d.serial != serial; });
      } else {
        std::stable_partition(found.begin(), found.end(),
                              [&](const HidDeviceInfo &d) { return d.path == path; });
      }
      if (found.empty()) util::raise(util::Errc::not_found, "{}: the glove is not connected", uri);
      const HidDeviceInfo &d = found[attempt++ % found.size()];
      device = open_interface_locked(d, uri);
      opened_at = d.path;
    }
    // Logged outside hidapi's lock: a log callback may call into GloveKit.
    util::log_debug("{}: opened again at {}", uri, opened_at);
    return device;
  };
}

}  // namespace

bool hid_backend_available() { return true; }

std::vector<HidDeviceInfo> enumerate_hid(std::uint16_t vendor_id, std::uint16_t product_id) {
  std::lock_guard lock(global_mutex());
  std::string why;
  if (!ready_locked(why)) {
    util::log_warning("USB-HID gloves cannot be listed: the HID library did not start ({})", why);
    return {};
  }
  return enumerate_locked(vendor_id, product_id);
}

std::vector<std::unique_ptr<HidStream>> open_hid(const HidSelector &selector) {
  const std::string ids = id_text(selector.vendor_id, selector.product_id);
  const std::string uri =
      hid_uri(selector.vendor_id, selector.product_id, selector.serial.value_or(""));
  std::lock_guard lock(global_mutex());
  std::string why;
  if (!ready_locked(why)) {
    util::raise(util::Errc::io, "{}: the HID library (hidapi) did not start: {}", uri, why);
  }
  const std::vector<HidDeviceInfo> found =
      enumerate_locked(selector.vendor_id, selector.product_id);
  if (found.empty()) {
    util::raise(util::Errc::not_found, "{}: no GloveKit glove with USB ID {} is connected; {}", uri,
                ids, fmt::format(fmt::runtime(kNotFoundHint), ids));
  }
  std::vector<const HidDeviceInfo *> chosen;
  for (const HidDeviceInfo &d : found) {
    if (!selector.serial || d.serial == *selector.serial) chosen.push_back(&d);
  }
  if (chosen.empty()) {
    std::string serials;
    for (const HidDeviceInfo &d : found) {
      serials += fmt::format("{}'{}'", serials.empty() ? "" : ", ", d.serial);
    }
    util::raise(util::Errc::not_found,
                "{}: no glove with serial number '{}' is connected; with USB ID {} there are: {} "
                "(gk_enumerate_devices / glovekit list shows their URIs)",
                uri, *selector.serial, ids, serials);
  }
  std::vector<std::unique_ptr<HidStream>> streams;
  for (const HidDeviceInfo *d : chosen) {
    // The description keeps the node it was first opened at, also after a reopen elsewhere
    // (the engine's messages stay the same; the debug log names the new node).
    const std::string description =
        fmt::format("{} ({})", hid_uri(d->vendor_id, d->product_id, d->serial), d->path);
    streams.push_back(
        std::make_unique<HidStream>(open_interface_locked(*d, uri), description, reopener_of(*d)));
  }
  return streams;
}

}  // namespace gk::transport
