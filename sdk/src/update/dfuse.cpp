// SPDX-License-Identifier: Apache-2.0
// The DfuSe client (dfuse.hpp). Every request goes through UsbControl; every command is followed
// by GETSTATUS polls, waiting bwPollTimeout while the device says dfuDNBUSY (AN3156 section 6.1:
// the operation starts on the first GETSTATUS after the DNLOAD and its result is known on the next
// one).
#include "update/dfuse.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstring>
#include <string>

#include "update/bytes.hpp"
#include "util/error.hpp"

namespace gk::update {

const char *dfu_state_name(std::uint8_t s) {
  static const char *const names[] = {"appIDLE",          "appDETACH",   "dfuIDLE",
                                      "dfuDNLOAD-SYNC",   "dfuDNBUSY",   "dfuDNLOAD-IDLE",
                                      "dfuMANIFEST-SYNC", "dfuMANIFEST", "dfuMANIFEST-WAIT-RESET",
                                      "dfuUPLOAD-IDLE",   "dfuERROR"};
  return s < std::size(names) ? names[s] : "unknown state";
}

const char *dfu_status_name(std::uint8_t s) {
  static const char *const names[] = {
      "OK",      "errTARGET", "errFILE",    "errWRITE",     "errERASE",    "errCHECK_ERASED",
      "errPROG", "errVERIFY", "errADDRESS", "errNOTDONE",   "errFIRMWARE", "errVENDOR",
      "errUSBR", "errPOR",    "errUNKNOWN", "errSTALLEDPKT"};
  return s < std::size(names) ? names[s] : "unknown status";
}

namespace {

/// The layout string for a message: at most 80 bytes, every byte outside printable ASCII as
/// \xNN. It comes from the device, which may send anything.
std::string layout_for_message(const std::string &layout) {
  std::string out;
  for (std::size_t i = 0; i < layout.size() && i < 80; ++i) {
    const auto c = static_cast<unsigned char>(layout[i]);
    if (c >= 0x20 && c < 0x7F && c != '\\' && c != '\'') {
      out += static_cast<char>(c);
    } else {
      out += fmt::format("\\x{:02X}", c);
    }
  }
  if (layout.size() > 80) out += "...";
  return out;
}

/// Unsigned digits of @p base at @p pos (no sign, no space, no prefix: std::from_chars), at most
/// @p max; advances @p pos. False for no digits or a value above @p max.
bool parse_unsigned(const std::string &text, std::size_t &pos, int base, std::uint64_t max,
                    std::uint64_t &value) {
  const char *first = text.data() + pos;
  const char *last = text.data() + text.size();
  const auto [end, ec] = std::from_chars(first, last, value, base);
  if (ec != std::errc() || end == first || value > max) return false;
  pos += static_cast<std::size_t>(end - first);
  return true;
}

}  // namespace

std::vector<Sector> parse_memory_layout(const std::string &layout) {
  auto bad = [&](const char *why) -> std::vector<Sector> {
    util::raise(util::Errc::protocol, "DfuSe memory layout '{}': {}", layout_for_message(layout),
                why);
  };
  constexpr std::uint64_t k4GiB = 0x100000000ull;
  if (layout.empty() || layout[0] != '@') return bad("does not start with '@'");
  std::size_t pos = layout.find('/');
  if (pos == std::string::npos) return bad("no '/ADDRESS/' after the name");
  std::vector<Sector> sectors;
  while (pos < layout.size() && layout[pos] == '/') {
    ++pos;
    // ST writes the address as 0x08000000; the prefix is optional, a sign or a space is not.
    if (layout.compare(pos, 2, "0x") == 0 || layout.compare(pos, 2, "0X") == 0) pos += 2;
    std::uint64_t address = 0;
    if (!parse_unsigned(layout, pos, 16, k4GiB - 1, address)) {
      return bad("no hexadecimal start address below 4 GiB");
    }
    if (pos >= layout.size() || layout[pos] != '/') return bad("no '/' after the start address");
    ++pos;
    std::uint64_t next = address;
    for (;;) {
      // COUNT*SIZE: unsigned decimal numbers only. std::stoul took "-64" as 2^64 - 64, and
      // SIZE * unit could wrap past the 4 GiB check (fuzz target gkfw, issue 18).
      std::uint64_t count = 0, size = 0;
      if (!parse_unsigned(layout, pos, 10, 4096, count) || count == 0) {
        return bad("a sector group's COUNT is not a number in 1..4096");
      }
      if (pos >= layout.size() || layout[pos] != '*') return bad("no '*' in a sector group");
      ++pos;
      if (!parse_unsigned(layout, pos, 10, k4GiB, size) || size == 0) {
        return bad("a sector group's SIZE is not a number in 1..4294967296");
      }
      if (pos >= layout.size()) return bad("sector group cut off");
      const char unit = layout[pos];
      std::uint64_t scale = 1;
      if (unit == 'K') {
        scale = 1024;
        ++pos;
      } else if (unit == 'M') {
        scale = 1024 * 1024;
        ++pos;
      } else if (unit == ' ' || unit == 'B') {
        ++pos;
      }
      if (pos >= layout.size()) return bad("sector group has no type letter");
      const char type = layout[pos++];
      if (type < 'a' || type > 'g') return bad("sector type letter is not a-g");
      const unsigned bits = static_cast<unsigned>(type - 'a' + 1);  // 1 read, 2 erase, 4 write
      // size <= 2^32 and scale <= 2^20: the product cannot wrap a 64-bit integer.
      const std::uint64_t sector_bytes = size * scale;
      if (sector_bytes >= k4GiB) return bad("a sector of 4 GiB or more");
      for (std::uint64_t i = 0; i < count; ++i) {
        // next < 2^32 + 2^32 here: no wrap either.
        if (next + sector_bytes > k4GiB) return bad("sectors run past 4 GiB");
        sectors.push_back(Sector{static_cast<std::uint32_t>(next),
                                 static_cast<std::uint32_t>(sector_bytes), (bits & 2u) != 0,
                                 (bits & 4u) != 0});
        next += sector_bytes;
      }
      if (pos < layout.size() && layout[pos] == ',') {
        ++pos;
        continue;
      }
      break;
    }
  }
  if (sectors.empty()) return bad("no sectors");
  return sectors;
}

namespace {

constexpr std::uint8_t kOut = 0x21;  // host-to-device, class, interface
constexpr std::uint8_t kIn = 0xA1;   // device-to-host, class, interface
// A Cortex-M vector table starts with the initial stack pointer and the reset vector.
constexpr std::size_t kVectorBytes = 8;

struct Status {
  std::uint8_t status = 0;
  std::uint32_t poll_ms = 0;
  std::uint8_t state = 0;
};

class Session {
 public:
  Session(UsbControl &usb, const DfuseOptions &o, DfuseError &e) : usb_(usb), o_(o), e_(e) {}

  bool fail(std::string message) {
    e_.message = std::move(message);
    return false;
  }

  bool transfer_failed(const UsbResult &r, const std::string &what) {
    switch (r.status) {
      case UsbStatus::Stall:
        return fail(fmt::format("{}: the device stalled the request", what));
      case UsbStatus::Timeout:
        return fail(fmt::format("{}: no answer within {} ms", what, o_.timeout_ms));
      case UsbStatus::NoDevice:
        e_.device_gone = true;
        return fail(fmt::format("{}: the device disconnected", what));
      case UsbStatus::Error:
      case UsbStatus::Ok:
        break;
    }
    return fail(fmt::format("{}: USB error: {}", what, usb_.error_message()));
  }

  bool out(std::uint8_t request, std::uint16_t value, std::span<std::uint8_t> data,
           const std::string &what) {
    const UsbResult r =
        usb_.control(kOut, request, value, usb_.interface_number(), data, o_.timeout_ms);
    if (r.status != UsbStatus::Ok) return transfer_failed(r, what);
    return true;
  }

  bool get_status(Status &s, const std::string &what) {
    std::uint8_t buf[6] = {};
    const UsbResult r =
        usb_.control(kIn, kDfuGetStatus, 0, usb_.interface_number(), buf, o_.timeout_ms);
    if (r.status != UsbStatus::Ok) return transfer_failed(r, what + " (GETSTATUS)");
    if (r.bytes != 6) {
      return fail(fmt::format("{}: GETSTATUS answered {} bytes, not 6", what, r.bytes));
    }
    s.status = buf[0];
    s.poll_ms = static_cast<std::uint32_t>(buf[1] | (buf[2] << 8) | (buf[3] << 16));
    s.state = buf[4];
    return true;
  }

  /// After a DNLOAD: polls until dfuDNLOAD-IDLE (or @p final_state), waiting bwPollTimeout while
  /// the device is busy.
  bool wait_done(const std::string &what, std::uint8_t final_state = kDfuDnloadIdle) {
    for (int poll = 0; poll < o_.max_polls; ++poll) {
      Status s;
      if (!get_status(s, what)) return false;
      if (s.state == kDfuError || s.status != kStatusOk) {
        return fail(fmt::format("{}: the device reports {} (state {})", what,
                                dfu_status_name(s.status), dfu_state_name(s.state)));
      }
      if (s.state == final_state) return true;
      if (s.state != kDfuDnBusy && s.state != kDfuDnloadSync && s.state != kDfuManifestSync) {
        return fail(fmt::format("{}: unexpected device state {}", what, dfu_state_name(s.state)));
      }
      usb_.wait_ms(s.poll_ms);
    }
    return fail(fmt::format("{}: still busy after {} status polls", what, o_.max_polls));
  }

  bool command(std::uint8_t cmd, std::uint32_t address, const std::string &what) {
    std::uint8_t buf[5] = {cmd, 0, 0, 0, 0};
    set_u32(buf + 1, address);
    return out(kDfuDnload, 0, buf, what) && wait_done(what);
  }

  /// Writes @p data at @p at: the address pointer, then DNLOAD blocks of wTransferSize, block n
  /// (wValue n + 2) at the pointer + n x wTransferSize, each polled until done.
  bool write(std::uint32_t at, std::span<const std::uint8_t> data,
             const std::function<void(std::uint64_t)> &done) {
    if (!command(kCmdSetAddress, at, fmt::format("set address 0x{:08X}", at))) return false;
    const std::size_t block = usb_.transfer_size();
    std::vector<std::uint8_t> chunk(block);
    for (std::size_t off = 0, i = 0; off < data.size(); off += block, ++i) {
      const std::size_t n = std::min(block, data.size() - off);
      std::memcpy(chunk.data(), data.data() + off, n);
      const std::string what =
          fmt::format("download block {} (0x{:08X}, {} bytes)", i, at + off, n);
      if (!out(kDfuDnload, static_cast<std::uint16_t>(2 + i), std::span(chunk.data(), n), what) ||
          !wait_done(what)) {
        return false;
      }
      done(off + n);
    }
    return true;
  }

  /// Reads @p expected back from @p at with UPLOAD (from dfuIDLE, block n at the pointer +
  /// n x wTransferSize) and compares.
  bool read_back(std::uint32_t at, std::span<const std::uint8_t> expected,
                 const std::function<void(std::uint64_t)> &done) {
    if (!to_idle("before read-back") || !command(kCmdSetAddress, at, "set address for read-back") ||
        !to_idle("before read-back")) {
      return false;
    }
    const std::size_t block = usb_.transfer_size();
    std::vector<std::uint8_t> chunk(block);
    for (std::size_t off = 0, i = 0; off < expected.size(); off += block, ++i) {
      const std::size_t n = std::min(block, expected.size() - off);
      const std::string what = fmt::format("read back block {} (0x{:08X})", i, at + off);
      const UsbResult r =
          usb_.control(kIn, kDfuUpload, static_cast<std::uint16_t>(2 + i), usb_.interface_number(),
                       std::span(chunk.data(), n), o_.timeout_ms);
      if (r.status != UsbStatus::Ok) return transfer_failed(r, what);
      if (r.bytes != n) return fail(fmt::format("{}: {} bytes instead of {}", what, r.bytes, n));
      if (std::memcmp(chunk.data(), expected.data() + off, n) != 0) {
        std::size_t k = 0;
        while (chunk[k] == expected[off + k]) ++k;
        e_.verify_mismatch = true;
        return fail(
            fmt::format("read-back differs at 0x{:08X}: flash has 0x{:02X}, the image "
                        "0x{:02X}",
                        at + off + k, chunk[k], expected[off + k]));
      }
      done(off + n);
    }
    return true;
  }

  /// Brings the device to dfuIDLE from whatever an earlier run left (AN3156: CLRSTATUS leaves
  /// dfuERROR, ABORT leaves the -IDLE and -SYNC states).
  bool to_idle(const std::string &what) {
    for (int attempt = 0; attempt < 4; ++attempt) {
      Status s;
      if (!get_status(s, what)) return false;
      if (s.state == kDfuIdle && s.status == kStatusOk) return true;
      if (s.state == kDfuError) {
        if (!out(kDfuClrStatus, 0, {}, what + " (CLRSTATUS)")) return false;
      } else if (s.state == kDfuDnBusy) {
        usb_.wait_ms(s.poll_ms);
      } else {
        if (!out(kDfuAbort, 0, {}, what + " (ABORT)")) return false;
      }
    }
    return fail(fmt::format("{}: the device does not return to dfuIDLE", what));
  }

  UsbControl &usb_;
  const DfuseOptions &o_;
  DfuseError &e_;
};

}  // namespace

bool dfuse_program(UsbControl &usb, std::span<const std::uint8_t> payload, std::uint32_t address,
                   const DfuseOptions &o, DfuseError &error) {
  error = DfuseError{};
  Session s(usb, o, error);
  auto progress = [&](Phase p, std::uint64_t done, std::uint64_t total) {
    if (o.progress) o.progress(p, done, total);
  };
  const std::uint64_t end = std::uint64_t{address} + payload.size();
  if (payload.empty()) return s.fail("nothing to program");
  const std::uint16_t block = usb.transfer_size();
  if (block == 0) return s.fail("the device's wTransferSize is 0");

  // The sectors the image covers, from the device's own layout: the image must lie in erasable,
  // writable flash, checked before anything is sent.
  std::vector<Sector> sectors;
  try {
    sectors = parse_memory_layout(usb.memory_layout());
  } catch (const util::Error &e) {
    return s.fail(e.what());
  }
  std::vector<Sector> covered;
  std::uint64_t at = address;
  for (const Sector &sec : sectors) {
    const std::uint64_t sec_end = std::uint64_t{sec.address} + sec.size;
    if (sec_end <= address || sec.address >= end) continue;
    if (sec.address > at) break;
    if (!sec.erasable || !sec.writable) {
      return s.fail(fmt::format("sector at 0x{:08X} is not erasable and writable", sec.address));
    }
    covered.push_back(sec);
    at = sec_end;
  }
  if (at < end) {
    return s.fail(fmt::format("0x{:08X}-0x{:08X} is not in the device's flash ({})", address,
                              end - 1, usb.memory_layout()));
  }
  const std::uint64_t blocks = (payload.size() + block - 1) / block;
  if (blocks + 2 > 0xFFFF) return s.fail("the image needs more than 65533 DNLOAD blocks");

  if (!s.to_idle("entering dfuIDLE")) return false;

  std::uint64_t erase_total = 0, erased = 0;
  for (const Sector &sec : covered) erase_total += sec.size;
  progress(Phase::Erase, 0, erase_total);
  error.reached = Reached::Erase;
  for (const Sector &sec : covered) {
    if (!s.command(kCmdErase, sec.address, fmt::format("erase 0x{:08X}", sec.address))) {
      return false;
    }
    erased += sec.size;
    progress(Phase::Erase, erased, erase_total);
  }

  // The first 8 bytes, the stack pointer and reset vector of the image's vector table, go last,
  // after the rest is written and read back: while they are erased, a BOOT0-low reset finds
  // 0xFFFFFFFF there and the core locks up instead of running a half-written image (the F405
  // falls back to nothing else), and once they are written everything behind them is known good.
  const std::size_t head = std::min<std::size_t>(kVectorBytes, payload.size());
  const std::span<const std::uint8_t> body = payload.subspan(head);
  if (!body.empty()) {
    progress(Phase::Download, 0, body.size());
    if (!s.write(address + static_cast<std::uint32_t>(head), body,
                 [&](std::uint64_t done) { progress(Phase::Download, done, body.size()); })) {
      return false;
    }
    progress(Phase::Verify, 0, body.size());
    if (!s.read_back(address + static_cast<std::uint32_t>(head), body,
                     [&](std::uint64_t done) { progress(Phase::Verify, done, body.size()); })) {
      return false;
    }
  }
  if (!s.to_idle("before the vector table") ||
      !s.write(address, payload.first(head), [](std::uint64_t) {})) {
    return false;
  }
  error.reached = Reached::Written;
  if (!s.read_back(address, payload.first(head), [](std::uint64_t) {})) return false;
  error.reached = Reached::Verified;

  // Leave: address pointer to the image, a zero-length DNLOAD, then GETSTATUS starts the
  // manifestation; the bootloader resets into the image, so the device may vanish at once.
  if (!s.to_idle("before leaving") ||
      !s.command(kCmdSetAddress, address, "set address to leave DFU mode") ||
      !s.out(kDfuDnload, 0, {}, "leave DFU mode")) {
    return false;
  }
  std::uint8_t buf[6] = {};
  const UsbResult r = usb.control(kIn, kDfuGetStatus, 0, usb.interface_number(), buf, o.timeout_ms);
  if (r.status == UsbStatus::Ok && r.bytes == 6 && (buf[4] == kDfuError || buf[0] != kStatusOk)) {
    return s.fail(fmt::format("leave DFU mode: the device reports {} (state {})",
                              dfu_status_name(buf[0]), dfu_state_name(buf[4])));
  }
  progress(Phase::Leave, 1, 1);
  return true;
}

}  // namespace gk::update
