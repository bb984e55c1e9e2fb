// SPDX-License-Identifier: Apache-2.0
// Fuzz entry of the HID input path: reports as the OS hands them over (any size 0..65 bytes)
// through HidStream (sdk/src/transport/hid_stream.cpp, gk_hid_report_unpack of
// sdk/src/protocol/gk_hid_report.c) into the frame decoder, as the engine reads a hid:// glove.
// Input: byte 0 sets the size of the caller's read buffer (1..80 bytes), then reports, each a
// size byte (taken modulo 66) and that many bytes.
// Invariants:
//  1. the stream bytes out of HidStream are exactly the data of the well-formed reports, in
//     order (a reference unpacker here: size 1..64, length byte <= 63 and inside the report);
//  2. reports() and bad_reports() count the well-formed and the refused reports;
//  3. gk_hid_report_unpack() of a report gives its length byte and the bytes after it, or a
//     result it names; packing those bytes again unpacks to the same;
//  4. round trip: gk_hid_reports_pack() of the stream into 64-byte reports and a second
//     HidStream over them give the stream back;
//  5. the decoder fed with HidStream's reads, chunk by chunk, delivers the same packets, and
//     counts the same, as fed with the reference bytes at once.
#include <algorithm>
#include <chrono>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "fuzz/fuzz_entries.hpp"
#include "protocol/gk_hid_report.h"
#include "protocol/gk_protocol.h"
#include "transport/hid_stream.hpp"
#include "util/log.hpp"

namespace gk::fuzz {
namespace {

using Bytes = std::vector<std::uint8_t>;

// Reports from memory; Disconnected after the last one (as a glove unplugged).
class MemoryReports final : public transport::ReportDevice {
 public:
  explicit MemoryReports(std::vector<Bytes> reports) : reports_(std::move(reports)) {}
  transport::IoResult read_report(std::span<std::uint8_t> report,
                                  std::chrono::milliseconds) override {
    if (next_ == reports_.size()) return {transport::IoStatus::Disconnected, 0};
    const Bytes &r = reports_[next_++];
    const std::size_t n = std::min(r.size(), report.size());
    if (n > 0) std::memcpy(report.data(), r.data(), n);
    return {transport::IoStatus::Ok, n};
  }
  transport::IoResult write_report(std::span<const std::uint8_t, GK_HID_REPORT_BYTES>) override {
    return {transport::IoStatus::Ok, GK_HID_REPORT_BYTES};
  }
  void close() override {}
  std::string error_message() const override { return "the fuzz input ended"; }

 private:
  std::vector<Bytes> reports_;
  std::size_t next_ = 0;
};

void discard_log(util::LogLevel, const char *, void *) {}

struct Read {
  Bytes bytes;
  std::vector<std::size_t> chunks;
  std::uint64_t reports = 0, bad_reports = 0;
  bool ended = false;
};

Read read_all(std::vector<Bytes> reports, std::size_t buffer_size) {
  const std::size_t count = reports.size();
  transport::HidStream stream(std::make_unique<MemoryReports>(std::move(reports)), "hid://fuzz");
  Read out;
  Bytes buffer(buffer_size);
  // Every call takes at least one report or ends: a bound on the calls.
  for (std::size_t calls = 0; calls <= 2 * count + 64 * 64 + 2; ++calls) {
    const transport::IoResult r = stream.read(buffer, std::chrono::nanoseconds(0));
    if (r.status == transport::IoStatus::Ok) {
      out.bytes.insert(out.bytes.end(), buffer.begin(),
                       buffer.begin() + static_cast<long>(r.bytes));
      if (r.bytes > 0) out.chunks.push_back(r.bytes);
    } else if (r.status == transport::IoStatus::Disconnected) {
      out.ended = true;
      break;
    } else if (r.status != transport::IoStatus::Timeout) {
      break;
    }
  }
  out.reports = stream.reports();
  out.bad_reports = stream.bad_reports();
  return out;
}

struct Decoded {
  std::uint64_t packets = 0;
  std::uint64_t hash = 14695981039346656037ull;
};

void decode(gk_proto_decoder &d, Decoded &out, const std::uint8_t *p, std::size_t n) {
  gk_proto_packet packet;
  while (gk_proto_decoder_next(&d, &p, &n, &packet)) {
    ++out.packets;
    out.hash = (out.hash ^ static_cast<std::uint64_t>(packet.type)) * 1099511628211ull;
  }
}

}  // namespace

int hid(const std::uint8_t *data, std::size_t size) {
  static const bool quiet = [] {
    util::set_log_sink(discard_log, util::LogLevel::Warning, nullptr);
    return true;
  }();
  (void)quiet;
  if (size == 0) return 0;
  const std::size_t buffer_size = 1 + data[0] % 80;
  std::vector<Bytes> reports;
  Bytes reference;
  std::uint64_t good = 0, bad = 0;
  for (std::size_t at = 1; at < size;) {
    const std::size_t n = std::min<std::size_t>(data[at] % 66, size - at - 1);
    Bytes r(data + at + 1, data + at + 1 + n);
    at += 1 + n;
    const bool ok =
        n >= 1 && n <= GK_HID_REPORT_BYTES && r[0] <= GK_HID_REPORT_DATA_MAX && r[0] + 1u <= n;
    const std::uint8_t *payload = nullptr;
    std::size_t len = 0;
    const gk_hid_result result = gk_hid_report_unpack(&payload, &len, r.data(), r.size());
    if (std::strcmp(gk_hid_result_string(result), "GK_HID_ERR_UNRECOGNIZED") == 0) return 3;
    if ((result == GK_HID_OK) != ok) return 3;
    if (ok) {
      if (len != r[0] || (len > 0 && payload != r.data() + 1) || (len == 0 && payload != nullptr))
        return 3;
      std::uint8_t packed[GK_HID_REPORT_BYTES];
      std::size_t taken = 0;
      if (gk_hid_report_pack(packed, &taken, payload, len) != GK_HID_OK || taken != len) return 3;
      const std::uint8_t *again = nullptr;
      std::size_t again_len = 0;
      if (gk_hid_report_unpack(&again, &again_len, packed, sizeof packed) != GK_HID_OK ||
          again_len != len || (len > 0 && std::memcmp(again, payload, len) != 0)) {
        return 3;
      }
      if (std::any_of(packed + 1 + len, packed + sizeof packed,
                      [](std::uint8_t b) { return b != 0; })) {
        return 3;
      }
      reference.insert(reference.end(), r.begin() + 1, r.begin() + 1 + r[0]);
      ++good;
    } else {
      if (payload != nullptr || len != 0) return 3;
      ++bad;
    }
    reports.push_back(std::move(r));
  }
  const Read got = read_all(reports, buffer_size);
  if (!got.ended || got.bytes != reference) return 1;
  if (got.reports != good || got.bad_reports != bad) return 2;

  if (reference.empty()) return 0;  // nothing to pack (and no report buffer to pass)
  Bytes packed(GK_HID_REPORTS_FOR_BYTES(reference.size()) * GK_HID_REPORT_BYTES);
  std::size_t count = 0;
  if (gk_hid_reports_pack(packed.data(), packed.size() / GK_HID_REPORT_BYTES, &count,
                          reference.data(), reference.size()) != GK_HID_OK ||
      count != GK_HID_REPORTS_FOR_BYTES(reference.size())) {
    return 4;
  }
  std::vector<Bytes> again;
  for (std::size_t i = 0; i < count; ++i) {
    again.emplace_back(packed.begin() + static_cast<long>(i * GK_HID_REPORT_BYTES),
                       packed.begin() + static_cast<long>((i + 1) * GK_HID_REPORT_BYTES));
  }
  const Read round = read_all(std::move(again), GK_HID_REPORT_BYTES);
  if (!round.ended || round.bytes != reference || round.bad_reports != 0) return 4;

  static gk_proto_decoder whole, chunked;  // 1 KiB each: static keeps the stack small
  gk_proto_decoder_init(&whole);
  gk_proto_decoder_init(&chunked);
  Decoded a, b;
  decode(whole, a, reference.data(), reference.size());
  std::size_t at = 0;
  for (std::size_t n : got.chunks) {
    decode(chunked, b, got.bytes.data() + at, n);
    at += n;
  }
  if (a.packets != b.packets || a.hash != b.hash ||
      std::memcmp(&whole.stats, &chunked.stats, sizeof whole.stats) != 0) {
    return 5;
  }
  return 0;
}

}  // namespace gk::fuzz

GK_FUZZ_DEFINE_MAIN(gk::fuzz::hid)
