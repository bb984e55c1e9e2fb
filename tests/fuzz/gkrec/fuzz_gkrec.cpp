// SPDX-License-Identifier: Apache-2.0
// Fuzz entry of the .gkrec reader (sdk/src/transport/gkrec.cpp). The reader opens a path, as
// replay:// does, so the input is written to a regular file in a private temporary directory
// first (not fmemopen or a /proc/self/fd link, so that whatever the reader checks when it
// opens, a regular file, no symlink, passes as it does for a real recording).
// Invariants:
//  1. a refusal names the file and an offset inside it (or 0);
//  2. an accepted file has 1..kGkrecMaxLinks links and as many records as open() counted;
//  3. every record names a link of the header and holds 1..65535 bytes (none when damaged: only
//     a calibration record may be, and it hands out no data), and the header and the records
//     account for every byte of the file (unless records of a newer minor version were skipped);
//  4. rewind() gives the same records again;
//  5. round trip: GkrecWriter writing the header and the records back (each with its kind) gives
//     the input, byte for byte (the format has one encoding of each recording), when no record
//     was damaged or skipped and the file's minor version is one the writer writes.
// Each input is tried as given, then with its CRCs fixed up (a broken invariant numbered 10 + n),
// so that mutations get past the CRC-32C checks to the fields behind them.
#include <fcntl.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz/fuzz_entries.hpp"
#include "protocol/gk_protocol.h"
#include "transport/gkrec.hpp"

namespace gk::fuzz {
namespace {

struct Scratch {
  std::string dir, in, out;
  Scratch() {
    // TMPDIR if set, else /dev/shm (memory: a disk's journal made the target 4 times slower).
    const char *tmp = std::getenv("TMPDIR");
    std::string base = tmp != nullptr && *tmp != '\0' ? tmp : "/tmp";
    if ((tmp == nullptr || *tmp == '\0') && std::filesystem::is_directory("/dev/shm")) {
      base = "/dev/shm";
    }
    std::string pattern = base + "/gk-fuzz-gkrec-XXXXXX";
    if (mkdtemp(pattern.data()) == nullptr) std::abort();  // the harness, not the reader
    dir = pattern;
    in = dir + "/in.gkrec";
    out = dir + "/out.gkrec";
  }
  ~Scratch() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

void write_file(const std::string &path, const std::uint8_t *data, std::size_t size) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) std::abort();
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd, data + done, size - done);
    if (n <= 0) std::abort();
    done += static_cast<std::size_t>(n);
  }
  ::close(fd);
}

std::vector<std::uint8_t> read_back(const std::string &path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

struct Rec {
  std::uint8_t link;
  transport::GkrecKind kind;
  bool damaged;
  std::int64_t host_ns;
  std::vector<std::uint8_t> data;
  bool operator==(const Rec &) const = default;
};

// The input with its CRCs made to match (the header's, then each whole record's while the
// record lengths stay inside the bytes), so that mutations reach the checks behind them.
std::vector<std::uint8_t> with_crcs_fixed(const std::uint8_t *data, std::size_t size) {
  std::vector<std::uint8_t> b(data, data + size);
  auto put32 = [&](std::size_t at, std::uint32_t v) {
    for (int i = 0; i < 4; ++i)
      b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v >> (8 * i));
  };
  if (size < 28) return b;
  const std::size_t header =
      b[12] | b[13] << 8 | b[14] << 16 | static_cast<std::size_t>(b[15]) << 24;
  if (header < 28 || header > size) return b;
  put32(header - 4, gk_proto_crc32c(0, b.data(), header - 4));
  for (std::size_t at = header; at + transport::kGkrecRecordHeaderBytes <= size;) {
    const std::size_t len = b[at + 2] | b[at + 3] << 8;
    if (at + transport::kGkrecRecordHeaderBytes + len > size) break;
    std::uint32_t crc = gk_proto_crc32c(0, b.data() + at, 12);
    crc = gk_proto_crc32c(crc, b.data() + at + transport::kGkrecRecordHeaderBytes, len);
    put32(at + 12, crc);
    at += transport::kGkrecRecordHeaderBytes + len;
  }
  return b;
}

int check(const std::uint8_t *data, std::size_t size) {
  static Scratch scratch;
  write_file(scratch.in, data, size);
  transport::GkrecReader reader;
  transport::GkrecError error;
  if (!reader.open(scratch.in, error)) {
    if (error.message.find(scratch.in) == std::string::npos) return 1;
    if (error.offset > size) return 1;
    return 0;
  }
  const transport::GkrecHeader &header = reader.header();
  if (header.links.empty() || header.links.size() > transport::kGkrecMaxLinks) return 2;
  std::size_t header_bytes = 24 + 4;
  for (const transport::GkrecLink &l : header.links)
    header_bytes += 4 + l.name.size() + l.hello.size();
  std::vector<Rec> records;
  std::size_t accounted = header_bytes;
  transport::GkrecReader::Record r;
  bool damaged = false;
  while (reader.next(r)) {
    if (r.link >= header.links.size()) return 3;
    if (r.damaged && (r.kind != transport::GkrecKind::Calibration || !r.data.empty())) return 3;
    if (!r.damaged && (r.data.empty() || r.data.size() > 0xFFFF)) return 3;
    damaged = damaged || r.damaged;
    accounted += transport::kGkrecRecordHeaderBytes + r.data.size();
    records.push_back(Rec{r.link, r.kind, r.damaged, r.host_ns, {r.data.begin(), r.data.end()}});
  }
  if (!reader.error().message.empty()) return 2;  // open() scanned the same bytes
  if (records.size() != reader.record_count()) return 2;
  if (damaged || reader.skipped_records() > 0) return 0;  // no byte count, no round trip
  if (accounted != size) return 3;
  reader.rewind();
  for (const Rec &want : records) {
    if (!reader.next(r)) return 4;
    if (!(Rec{r.link, r.kind, r.damaged, r.host_ns, {r.data.begin(), r.data.end()}} == want)) {
      return 4;
    }
  }
  if (reader.next(r)) return 4;

  // A newer minor version is read (docs/recording.md "Versions"), but the writer writes only the
  // versions it knows: no round trip for it.
  if (header.format_minor > transport::kGkrecFormatMinor) return 0;
  std::filesystem::remove(scratch.out);
  transport::GkrecWriter writer;
  std::string why;
  if (!writer.open(scratch.out, header, why)) return 5;
  for (const Rec &rec : records) {
    if (!writer.write_record(rec.link, rec.kind, rec.host_ns, rec.data)) return 5;
  }
  if (!writer.close()) return 5;
  const std::vector<std::uint8_t> again = read_back(scratch.out);
  if (again.size() != size || (size > 0 && std::memcmp(again.data(), data, size) != 0)) return 5;
  return 0;
}

}  // namespace

int gkrec(const std::uint8_t *data, std::size_t size) {
  if (const int broken = check(data, size)) return broken;
  const std::vector<std::uint8_t> fixed = with_crcs_fixed(data, size);
  if (const int broken = check(fixed.data(), fixed.size())) return 10 + broken;
  return 0;
}

}  // namespace gk::fuzz

GK_FUZZ_DEFINE_MAIN(gk::fuzz::gkrec)
