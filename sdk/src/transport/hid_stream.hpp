// SPDX-License-Identifier: Apache-2.0
// hid://VID:PID[/SERIAL]: a USB-HID glove controller as a byte stream. The reports carry the
// framed wire stream in the shared layout of protocol/gk_hid_report.h (docs/protocol.md "USB HID
// reports"). Two layers, so that the stream logic is tested without a USB device:
// - ReportDevice: one HID interface, report in, report out (hid_hidapi.cpp: hidapi, the hidraw
//   backend on Linux; the tests: an in-process pipe to the firmware's own HID code);
// - HidStream: the ByteStream over a ReportDevice (unpacking, refusing bad reports, packing
//   commands, close() waking a blocked read).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "protocol/gk_hid_report.h"
#include "transport/byte_stream.hpp"

namespace gk::transport {

/// One HID interface, report by report. Reports are without a report ID (the glove's descriptor
/// declares none). read_report() is called from one thread at a time, write_report() from any
/// other one at the same time; close() once, when neither is inside.
class ReportDevice {
 public:
  virtual ~ReportDevice() = default;
  ReportDevice() = default;
  ReportDevice(const ReportDevice &) = delete;
  ReportDevice &operator=(const ReportDevice &) = delete;

  /// Waits at most @p timeout for one input report and copies it into @p report. Ok with bytes
  /// = the report's size as received (a report longer than @p report is cut to its size: give
  /// one byte more than GK_HID_REPORT_BYTES to see oversized ones), Timeout, Disconnected when
  /// the device went away, Error otherwise; error_message() says why.
  virtual IoResult read_report(std::span<std::uint8_t> report,
                               std::chrono::milliseconds timeout) = 0;
  /// Sends one output report; Ok with bytes = GK_HID_REPORT_BYTES, else as read_report.
  virtual IoResult write_report(std::span<const std::uint8_t, GK_HID_REPORT_BYTES> report) = 0;
  /// Releases the device (another program may open it afterwards).
  virtual void close() = 0;
  /// Why the last call failed.
  virtual std::string error_message() const = 0;
};

/// Opens the same HID interface again after it went away (the glove unplugged and plugged back
/// in, or reset). Returns the device, or throws util::Error while it is not there; called from
/// the engine's stream thread only.
using ReportDeviceOpener = std::function<std::unique_ptr<ReportDevice>()>;

/// The byte stream over a ReportDevice. read() is for one thread; write() and close() may be
/// called from any thread.
class HidStream final : public ByteStream {
 public:
  /// Longest wait inside one read_report(): a close() from another thread wakes a blocked
  /// read() within this (hidapi has no other way to interrupt hid_read_timeout()).
  static constexpr std::chrono::milliseconds kReadSlice{20};
  /// Refused or empty reports one read() looks past once its timeout has passed (the OS's
  /// report buffer: hidraw keeps 64).
  static constexpr int kMaxSkippedPastDeadline = 64;

  /// @p description: what describe() returns, e.g. "hid://1209:0001/GK-R-0001". @p reopen:
  /// how the interface is opened again (open_hid(): by VID:PID and serial number); empty when
  /// it cannot be, and then reopener() is empty too.
  HidStream(std::unique_ptr<ReportDevice> device, std::string description,
            ReportDeviceOpener reopen = {});
  ~HidStream() override;

  /// The stream bytes of the next reports. Waits at most @p timeout for the first one; bytes of
  /// a report that do not fit @p buffer are kept for the next call. A report with a bad size or
  /// length byte is refused whole (bad_reports(), error_message() names it and why, a warning
  /// is logged) and reading goes on: the reports after it are used as usual, so the decoder
  /// loses the frame it cut and nothing after. Disconnected once the device went away (with the
  /// OS's message), Closed after close().
  IoResult read(std::span<std::uint8_t> buffer, std::chrono::nanoseconds timeout) override;
  /// Packs @p bytes into output reports (63 bytes each) and sends them. Ok with all bytes, or
  /// the failing report's status with the bytes of the reports sent before it.
  IoResult write(std::span<const std::uint8_t> bytes) override;
  /// Makes reads and writes return Closed; a blocked read() returns within kReadSlice. The
  /// device is released as soon as no call is inside it.
  void close() override;
  std::string describe() const override;
  std::string error_message() const override;
  /// A new HidStream over what the ReportDeviceOpener opens, with the same description and
  /// opener (so that it can come back again); empty without an opener.
  Reopener reopener() const override;

  /// Input reports refused so far (bad size or length byte).
  std::uint64_t bad_reports() const { return bad_reports_.load(); }
  /// Input reports accepted so far.
  std::uint64_t reports() const { return reports_.load(); }

 private:
  bool enter();  // false when closed; counts a call inside
  void leave();  // releases the device if closed meanwhile and no call is left inside
  void set_error(std::string message);
  IoResult fail(IoStatus status, std::string message);

  const std::string description_;
  const ReportDeviceOpener reopen_;
  std::unique_ptr<ReportDevice> device_;

  mutable std::mutex mutex_;  // guards device_'s lifetime, active_, closed_, error_
  int active_ = 0;
  bool closed_ = false;
  std::atomic<bool> closing_{false};  // read()'s loop checks it between slices
  bool gone_ = false;                 // read thread only: the device went away
  std::string error_;

  // read thread only: bytes of the last report that did not fit the caller's buffer.
  std::uint8_t pending_[GK_HID_REPORT_DATA_MAX] = {};
  std::size_t pending_at_ = 0;
  std::size_t pending_len_ = 0;

  std::atomic<std::uint64_t> reports_{0};
  std::atomic<std::uint64_t> bad_reports_{0};
};

/// What hid://VID:PID[/SERIAL] selects.
struct HidSelector {
  std::uint16_t vendor_id = GK_HID_VENDOR_ID;
  std::uint16_t product_id = GK_HID_PRODUCT_ID;
  std::optional<std::string> serial;  ///< nullopt: every glove interface with the ID
};

/// Parses the part after "hid://" (percent-decoded): "" (the GloveKit VID:PID), "VID:PID" or
/// "VID:PID/SERIAL" with VID and PID of 1-4 hex digits, neither 0. On failure returns nullopt
/// and sets @p error to a message naming the problem and the expected form.
std::optional<HidSelector> parse_hid_selector(std::string_view text, std::string &error);

/// "hid://1209:0001" or "hid://1209:0001/SERIAL" (the serial percent-encoded where needed).
std::string hid_uri(std::uint16_t vendor_id, std::uint16_t product_id, std::string_view serial);

/// A GloveKit HID interface found on this computer.
struct HidDeviceInfo {
  std::string path;  ///< the OS's device path (a /dev/hidraw node on Linux), for opening
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;
  std::string serial;        ///< iSerialNumber in UTF-8, "" if the device has none
  std::string product;       ///< iProduct in UTF-8
  std::string manufacturer;  ///< iManufacturer in UTF-8
};

/// Whether this build has a HID backend (hidapi); without one, enumerate_hid() finds nothing
/// and open_hid() says so.
bool hid_backend_available();

/// The GloveKit interfaces with @p vendor_id:@p product_id (the usage page and usage of the
/// glove's report descriptor, GK_HID_USAGE_PAGE and GK_HID_USAGE, tell them from other HID
/// devices under a shared ID). Empty when there are none or HID cannot be used here (logged).
std::vector<HidDeviceInfo> enumerate_hid(std::uint16_t vendor_id, std::uint16_t product_id);

/// Opens what @p selector names: every glove interface with its ID (one per wrist controller),
/// or the one with its serial. Each stream reopens its own glove: by VID:PID and that
/// interface's serial number (any interface of the VID:PID in turn when it has none; the
/// engine's hello check refuses another glove). Throws util::Error: Errc::not_found naming the
/// VID:PID (and the serials that are there) when none is connected, with what to check;
/// Errc::permission_denied when the OS refuses the device (on Linux: the udev rule);
/// Errc::io for other failures of the HID library.
std::vector<std::unique_ptr<HidStream>> open_hid(const HidSelector &selector);

}  // namespace gk::transport
