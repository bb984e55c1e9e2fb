// SPDX-License-Identifier: Apache-2.0
// hid://: the byte stream over HID reports, and the URI's VID:PID[/SERIAL] part. Portable: the
// hidapi backend is hid_hidapi.cpp; a build without hidapi gets the fallback at the end.
#include "transport/hid_stream.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cstring>
#include <utility>

#include "util/error.hpp"
#include "util/log.hpp"

namespace gk::transport {
namespace {

// Why a report was refused, for error_message() and the log.
std::string refusal(gk_hid_result result, std::span<const std::uint8_t> report) {
  switch (result) {
    case GK_HID_ERR_REPORT_SIZE:
      if (report.size() > GK_HID_REPORT_BYTES) {
        return fmt::format(
            "{} bytes, more than the {} of a report (a report ID? the glove's "
            "reports have none)",
            report.size(), GK_HID_REPORT_BYTES);
      }
      return fmt::format("{} bytes, a report has 1..{}", report.size(), GK_HID_REPORT_BYTES);
    case GK_HID_ERR_LENGTH:
      return fmt::format("its length byte is {}, at most {} stream bytes fit a report", report[0],
                         GK_HID_REPORT_DATA_MAX);
    case GK_HID_ERR_TRUNCATED:
      return fmt::format("its length byte is {} but the report has only {} bytes", report[0],
                         report.size());
    default:
      return gk_hid_result_string(result);
  }
}

// Refused reports are logged, but a glove that sends nothing else must not flood the log.
bool worth_logging(std::uint64_t count) { return count <= 10 || count % 1000 == 0; }

}  // namespace

HidStream::HidStream(std::unique_ptr<ReportDevice> device, std::string description,
                     ReportDeviceOpener reopen)
    : description_(std::move(description)), reopen_(std::move(reopen)), device_(std::move(device)) {
  if (!device_) {
    util::raise(util::Errc::invalid_argument, "{}: no HID device to read", description_);
  }
}

Reopener HidStream::reopener() const {
  if (!reopen_) return {};
  return [open = reopen_, description = description_]() -> std::unique_ptr<ByteStream> {
    std::unique_ptr<ReportDevice> device = open();
    if (!device) {
      util::raise(util::Errc::io, "{}: the HID device could not be opened again", description);
    }
    return std::make_unique<HidStream>(std::move(device), description, open);
  };
}

HidStream::~HidStream() { close(); }

bool HidStream::enter() {
  std::lock_guard lock(mutex_);
  if (closed_) return false;
  ++active_;
  return true;
}

void HidStream::leave() {
  std::lock_guard lock(mutex_);
  if (--active_ == 0 && closed_ && device_) {
    device_->close();
    device_.reset();
  }
}

void HidStream::close() {
  std::lock_guard lock(mutex_);
  if (closed_) return;
  closed_ = true;
  closing_.store(true);
  if (active_ == 0 && device_) {
    device_->close();
    device_.reset();
  }
}

void HidStream::set_error(std::string message) {
  std::lock_guard lock(mutex_);
  error_ = std::move(message);
}

IoResult HidStream::fail(IoStatus status, std::string message) {
  // No prefix: the engine names the link (describe()) in front of every stream's message, as it
  // does for serial://; a prefix here too read "hid://...: hid://...: the pipe was unplugged".
  set_error(std::move(message));
  return {status, 0};
}

std::string HidStream::describe() const { return description_; }

std::string HidStream::error_message() const {
  std::lock_guard lock(mutex_);
  return error_;
}

IoResult HidStream::read(std::span<std::uint8_t> buffer, std::chrono::nanoseconds timeout) {
  if (!enter()) return {IoStatus::Closed, 0};
  struct Leave {
    HidStream *self;
    ~Leave() { self->leave(); }
  } leave_on_return{this};
  if (buffer.empty()) return {IoStatus::Ok, 0};  // nowhere to put a report: do not take one

  // The rest of the last report first: it arrived before anything still in the device.
  if (pending_len_ > 0) {
    const std::size_t n = std::min(pending_len_, buffer.size());
    std::memcpy(buffer.data(), pending_ + pending_at_, n);
    pending_at_ += n;
    pending_len_ -= n;
    return {IoStatus::Ok, n};
  }
  if (gone_) return {IoStatus::Disconnected, 0};

  using Clock = std::chrono::steady_clock;
  const Clock::time_point deadline = Clock::now() + timeout;
  // One byte more than a report, so that an oversized one is seen (and refused) as such.
  std::array<std::uint8_t, GK_HID_REPORT_BYTES + 1> report{};
  int skipped = 0;  // refused and empty reports in this call
  for (;;) {
    if (closing_.load()) return {IoStatus::Closed, 0};
    const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now());
    const auto slice = std::clamp(left, std::chrono::milliseconds(0), kReadSlice);
    const IoResult r = device_->read_report(report, slice);
    if (closing_.load()) return {IoStatus::Closed, 0};
    if (r.status == IoStatus::Timeout) {
      if (Clock::now() >= deadline) return {IoStatus::Timeout, 0};
      continue;
    }
    if (r.status != IoStatus::Ok) {
      if (r.status == IoStatus::Disconnected) gone_ = true;
      return fail(r.status, device_->error_message());
    }
    const std::span<const std::uint8_t> got(report.data(), std::min(r.bytes, report.size()));
    const std::uint8_t *data = nullptr;
    std::size_t n = 0;
    const gk_hid_result unpacked = gk_hid_report_unpack(&data, &n, got.data(), got.size());
    if (unpacked != GK_HID_OK) {
      // Refused whole: a report whose length cannot be trusted has no byte that can be. The
      // decoder then loses the frame this report was part of, and nothing after it.
      const std::uint64_t count = ++bad_reports_;
      const std::string why =
          fmt::format("input report refused ({}): {}; {} refused so far",
                      gk_hid_result_string(unpacked), refusal(unpacked, got), count);
      if (worth_logging(count)) util::log_warning("{}: {}", description_, why);
      set_error(why);
    } else {
      ++reports_;
      if (n > 0) {
        const std::size_t now = std::min(n, buffer.size());
        std::memcpy(buffer.data(), data, now);
        std::memcpy(pending_, data + now, n - now);
        pending_at_ = 0;
        pending_len_ = n - now;
        return {IoStatus::Ok, now};
      }
    }
    // A refused or empty report: look at the next one, even past the deadline, so that what
    // is queued behind it is not reported as a timeout; but a device sending nothing else
    // does not keep the caller here for more than a report buffer's worth past it.
    if (++skipped > kMaxSkippedPastDeadline && Clock::now() >= deadline) {
      return {IoStatus::Timeout, 0};
    }
  }
}

IoResult HidStream::write(std::span<const std::uint8_t> bytes) {
  if (!enter()) return {IoStatus::Closed, 0};
  struct Leave {
    HidStream *self;
    ~Leave() { self->leave(); }
  } leave_on_return{this};

  std::size_t done = 0;
  std::array<std::uint8_t, GK_HID_REPORT_BYTES> report{};
  while (done < bytes.size()) {
    if (closing_.load()) return {IoStatus::Closed, done};
    std::size_t taken = 0;
    (void)gk_hid_report_pack(report.data(), &taken, bytes.data() + done, bytes.size() - done);
    const IoResult r = device_->write_report(report);
    if (r.status != IoStatus::Ok) {
      const IoResult failed = fail(r.status, device_->error_message());
      return {failed.status, done};
    }
    done += taken;
  }
  return {IoStatus::Ok, done};
}

// ---- hid://VID:PID[/SERIAL] ---------------------------------------------------------------

namespace {

constexpr const char *kForm =
    "expected hid://VID:PID or hid://VID:PID/SERIAL with VID and PID in hex (e.g. "
    "hid://1209:0001), "
    "or hid:// for the GloveKit glove";

bool parse_id(std::string_view digits, const char *what, std::string_view text, std::uint16_t &out,
              std::string &error) {
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value, 16);
  if (digits.empty() || digits.size() > 4 || ec != std::errc() ||
      end != digits.data() + digits.size()) {
    error =
        fmt::format("hid://{}: {} '{}' is not 1 to 4 hex digits; {}", text, what, digits, kForm);
    return false;
  }
  if (value == 0) {
    error = fmt::format("hid://{}: {} 0 names no device (hidapi would take it for 'any'); {}", text,
                        what, kForm);
    return false;
  }
  out = static_cast<std::uint16_t>(value);
  return true;
}

}  // namespace

std::optional<HidSelector> parse_hid_selector(std::string_view text, std::string &error) {
  HidSelector selector;
  if (text.empty()) return selector;
  const std::size_t slash = text.find('/');
  const std::string_view ids = text.substr(0, slash);
  const std::size_t colon = ids.find(':');
  if (colon == std::string_view::npos) {
    error = fmt::format("hid://{}: no ':' between vendor and product ID; {}", text, kForm);
    return std::nullopt;
  }
  if (!parse_id(ids.substr(0, colon), "vendor ID", text, selector.vendor_id, error) ||
      !parse_id(ids.substr(colon + 1), "product ID", text, selector.product_id, error)) {
    return std::nullopt;
  }
  if (slash != std::string_view::npos) {
    const std::string_view serial = text.substr(slash + 1);
    if (serial.empty()) {
      error = fmt::format("hid://{}: empty serial number after '/'; {}", text, kForm);
      return std::nullopt;
    }
    for (const char c : serial) {
      if (static_cast<unsigned char>(c) < 0x20 || c == 0x7F) {
        error = fmt::format("hid://{}: the serial number has a control character (0x{:02X})", text,
                            static_cast<unsigned char>(c));
        return std::nullopt;
      }
    }
    selector.serial = std::string(serial);
  }
  return selector;
}

std::string hid_uri(std::uint16_t vendor_id, std::uint16_t product_id, std::string_view serial) {
  std::string uri = fmt::format("hid://{:04x}:{:04x}", vendor_id, product_id);
  if (serial.empty()) return uri;
  uri += '/';
  for (const char c : serial) {
    const auto u = static_cast<unsigned char>(c);
    const bool plain = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                       c == '-' || c == '_' || c == '.' || c == '~';
    if (plain) {
      uri += c;
    } else {
      uri += fmt::format("%{:02X}", u);
    }
  }
  return uri;
}

#if !defined(GK_HAVE_HIDAPI)
// Built without hidapi (the mingw-w64 cross build: hidapi is not packaged for it). The URI is
// still checked, so a typo is reported as such, but nothing can be opened.
bool hid_backend_available() { return false; }

std::vector<HidDeviceInfo> enumerate_hid(std::uint16_t, std::uint16_t) { return {}; }

std::vector<std::unique_ptr<HidStream>> open_hid(const HidSelector &selector) {
  util::raise(util::Errc::not_found,
              "{}: this build of GloveKit has no USB-HID backend (it was built without hidapi); "
              "use the glove's Bluetooth serial link (docs/transports.md)",
              hid_uri(selector.vendor_id, selector.product_id, selector.serial.value_or("")));
}
#endif

}  // namespace gk::transport
