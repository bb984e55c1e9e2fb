// SPDX-License-Identifier: Apache-2.0
#include "transport/gkrec.hpp"

#include <fmt/format.h>

#include <cstring>

#include "protocol/gk_protocol.h"

namespace gk::transport {
namespace {

void put_u16(std::vector<std::uint8_t> &out, std::uint16_t v) {
  out.push_back(static_cast<std::uint8_t>(v));
  out.push_back(static_cast<std::uint8_t>(v >> 8));
}
void put_u32(std::uint8_t *out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_i64(std::uint8_t *out, std::int64_t value) {
  const auto v = static_cast<std::uint64_t>(value);
  for (int i = 0; i < 8; ++i) out[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint16_t get_u16(const std::uint8_t *p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::uint32_t get_u32(const std::uint8_t *p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
std::int64_t get_i64(const std::uint8_t *p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return static_cast<std::int64_t>(v);
}

}  // namespace

GkrecWriter::~GkrecWriter() { close(); }

bool GkrecWriter::open(const std::string &path, const GkrecHeader &header, std::string &error) {
  close();
  if (header.links.empty() || header.links.size() > kGkrecMaxLinks) {
    error = fmt::format("{}: a recording needs 1..{} links", path, kGkrecMaxLinks);
    return false;
  }
  std::vector<std::uint8_t> bytes(kGkrecMagic, kGkrecMagic + 8);
  if (header.format_major != kGkrecFormatMajor || header.format_minor > kGkrecFormatMinor) {
    error = fmt::format("{}: this library writes format version {}.0 to {}.{}", path,
                        kGkrecFormatMajor, kGkrecFormatMajor, kGkrecFormatMinor);
    return false;
  }
  bytes.push_back(header.format_major);
  bytes.push_back(header.format_minor);
  put_u16(bytes, static_cast<std::uint16_t>(header.links.size()));
  bytes.resize(bytes.size() + 4 + 8);  // header_bytes (filled below), start_host_ns
  put_i64(bytes.data() + bytes.size() - 8, header.start_host_ns);
  for (const GkrecLink &link : header.links) {
    if (link.name.size() > 0xFFFF || link.hello.size() > 0xFFFF) {
      error = fmt::format("{}: link name or hello too long", path);
      return false;
    }
    put_u16(bytes, static_cast<std::uint16_t>(link.name.size()));
    bytes.insert(bytes.end(), link.name.begin(), link.name.end());
    put_u16(bytes, static_cast<std::uint16_t>(link.hello.size()));
    bytes.insert(bytes.end(), link.hello.begin(), link.hello.end());
  }
  put_u32(bytes.data() + 12, static_cast<std::uint32_t>(bytes.size() + 4));
  std::uint8_t crc[4];
  put_u32(crc, gk_proto_crc32c(0, bytes.data(), bytes.size()));
  bytes.insert(bytes.end(), crc, crc + 4);

  if (auto e = file_.open(path, files::FileMode::Shared)) {
    error = fmt::format("cannot create {}: {}", path, e->message);
    return false;
  }
  path_ = path;
  format_minor_ = header.format_minor;
  failed_ = false;
  error_.clear();
  if (auto e = file_.write(bytes.data(), bytes.size())) {
    error = fmt::format("cannot write {}: {}", path, e->message);
    file_.discard();
    return false;
  }
  bytes_written_ = bytes.size();
  return true;
}

bool GkrecWriter::write(std::uint8_t link, std::int64_t host_ns,
                        std::span<const std::uint8_t> bytes) {
  if (!file_.is_open() || failed_) return false;
  while (!bytes.empty()) {
    const std::size_t n = std::min<std::size_t>(bytes.size(), 0xFFFF);
    std::uint8_t head[kGkrecRecordHeaderBytes];
    head[0] = link;
    head[1] = 0;
    head[2] = static_cast<std::uint8_t>(n);
    head[3] = static_cast<std::uint8_t>(n >> 8);
    put_i64(head + 4, host_ns);
    std::uint32_t crc = gk_proto_crc32c(0, head, 12);
    crc = gk_proto_crc32c(crc, bytes.data(), n);
    put_u32(head + 12, crc);
    std::optional<files::FileError> e = file_.write(head, sizeof head);
    if (!e) e = file_.write(bytes.data(), n);
    if (e) {
      failed_ = true;
      error_ = fmt::format("cannot write {}: {}", path_, e->message);
      return false;
    }
    bytes_written_ += sizeof head + n;
    bytes = bytes.subspan(n);
  }
  return true;
}

bool GkrecWriter::write_record(std::uint8_t link, GkrecKind kind, std::int64_t host_ns,
                               std::span<const std::uint8_t> bytes) {
  if (!file_.is_open() || failed_) return false;
  if (kind == GkrecKind::Calibration && format_minor_ < 1) {
    failed_ = true;
    error_ = fmt::format("cannot write {}: a version 1.0 file has no calibration records", path_);
    return false;
  }
  if (bytes.empty() || bytes.size() > 0xFFFF) {
    failed_ = true;
    error_ = fmt::format("cannot write {}: a record of {} bytes (1..65535)", path_, bytes.size());
    return false;
  }
  std::uint8_t head[kGkrecRecordHeaderBytes];
  head[0] = link;
  head[1] = static_cast<std::uint8_t>(kind);
  head[2] = static_cast<std::uint8_t>(bytes.size());
  head[3] = static_cast<std::uint8_t>(bytes.size() >> 8);
  put_i64(head + 4, host_ns);
  std::uint32_t crc = gk_proto_crc32c(0, head, 12);
  crc = gk_proto_crc32c(crc, bytes.data(), bytes.size());
  put_u32(head + 12, crc);
  std::optional<files::FileError> e = file_.write(head, sizeof head);
  if (!e) e = file_.write(bytes.data(), bytes.size());
  if (e) {
    failed_ = true;
    error_ = fmt::format("cannot write {}: {}", path_, e->message);
    return false;
  }
  bytes_written_ += sizeof head + bytes.size();
  return true;
}

bool GkrecWriter::close() {
  if (!file_.is_open()) return !failed_;
  // A recording whose write failed (a full disk) is not put in place, and not thrown away: its
  // records up to the failure are kept under the temporary name, which the error gives.
  if (!failed_) {
    if (auto e = file_.commit()) {
      failed_ = true;
      error_ = fmt::format("cannot write {}: {}", path_, e->message);
    }
  }
  if (failed_ && file_.is_open()) {
    const std::filesystem::path kept = file_.release();
    if (!kept.empty()) error_ += fmt::format(" (what was recorded is kept in {})", kept.string());
  }
  return !failed_;
}

GkrecReader::~GkrecReader() = default;

bool GkrecReader::open(const std::string &path, GkrecError &error) {
  path_ = path;
  // The one reader (util/files.hpp): a FIFO as recording is refused at once, not blocked on.
  file_ = nullptr;
  if (auto e = input_.open(path)) {
    error = {fmt::format("cannot open {}", e->message), 0};
    return false;
  }
  file_ = input_.stream();
  auto fail = [&](std::uint64_t at, const std::string &what) {
    error = {fmt::format("{}: byte offset {}: {}", path, at, what), at};
    return false;
  };
  // Header: its size comes first, so the whole of it is checked by its CRC before any field
  // inside is trusted.
  std::uint8_t fixed[24];
  if (std::fread(fixed, 1, sizeof fixed, file_) != sizeof fixed) {
    return fail(0, "file too short for a .gkrec header (24 bytes)");
  }
  if (std::memcmp(fixed, kGkrecMagic, 8) != 0) return fail(0, "not a .gkrec file (bad magic)");
  // Byte 8 is the major version, byte 9 the minor (a 1.0 file's u16 1 reads as 1.0).
  const std::uint8_t major = fixed[8];
  const std::uint8_t minor = fixed[9];
  if (major != kGkrecFormatMajor) {
    return fail(8, fmt::format("format version {}.{}: this library reads major version {} "
                               "(docs/recording.md, \"Versions\")",
                               major, minor, kGkrecFormatMajor));
  }
  const std::uint32_t header_bytes = get_u32(fixed + 12);
  if (header_bytes < sizeof fixed + 4 || header_bytes > kGkrecMaxHeaderBytes) {
    return fail(12, fmt::format("header size {} is impossible", header_bytes));
  }
  std::vector<std::uint8_t> head(fixed, fixed + sizeof fixed);
  head.resize(header_bytes);
  if (std::fread(head.data() + sizeof fixed, 1, header_bytes - sizeof fixed, file_) !=
      header_bytes - sizeof fixed) {
    return fail(0, fmt::format("header truncated ({} bytes announced)", header_bytes));
  }
  if (get_u32(head.data() + header_bytes - 4) !=
      gk_proto_crc32c(0, head.data(), header_bytes - 4)) {
    return fail(
        0, fmt::format("the header ({} bytes) fails its CRC-32C: corrupt header", header_bytes));
  }
  const std::uint16_t link_count = get_u16(head.data() + 10);
  if (link_count == 0 || link_count > kGkrecMaxLinks) {
    return fail(10, fmt::format("link count {} (1..{})", link_count, kGkrecMaxLinks));
  }
  header_.format_major = major;
  header_.format_minor = minor;
  header_.start_host_ns = get_i64(head.data() + 16);
  header_.links.clear();
  std::size_t pos = sizeof fixed;
  const std::size_t end = header_bytes - 4;
  for (std::uint16_t i = 0; i < link_count; ++i) {
    GkrecLink link;
    for (int field = 0; field < 2; ++field) {
      if (pos + 2 > end) return fail(pos, "header fields overrun the header");
      const std::uint16_t len = get_u16(head.data() + pos);
      pos += 2;
      if (pos + len > end) return fail(pos - 2, "header fields overrun the header");
      if (field == 0) {
        link.name.assign(head.begin() + static_cast<long>(pos),
                         head.begin() + static_cast<long>(pos + len));
      } else {
        link.hello.assign(head.begin() + static_cast<long>(pos),
                          head.begin() + static_cast<long>(pos + len));
      }
      pos += len;
    }
    header_.links.push_back(std::move(link));
  }
  if (pos != end) return fail(pos, "header has bytes after its last field");
  data_start_ = header_bytes;
  offset_ = data_start_;
  // Scan every record once so that damage anywhere is reported now, with its offset.
  Record record;
  record_count_ = 0;
  skipped_records_ = 0;
  next_index_ = 0;
  // A damaged calibration record is passed over only when what follows it is whole (a record
  // or the end of the file): a length field hit by the damage would put the next one anywhere.
  // (A flag and an offset, not std::optional: GCC -O1 sees its value as maybe uninitialised.)
  bool after_damaged = false;
  std::uint64_t damaged_at = 0;
  for (;;) {
    const Read r = read_record(record, false);
    if (r == Read::Failed && after_damaged) {
      error_ = {fmt::format("{}: byte offset {}: calibration record CRC mismatch, and the bytes "
                            "after it are no record (corrupt data)",
                            path, damaged_at),
                damaged_at};
    }
    if (r == Read::End || r == Read::Failed) break;
    after_damaged = false;
    if (r == Read::Skipped) {
      ++skipped_records_;
      continue;
    }
    ++record_count_;
    if (record.damaged) {
      after_damaged = true;
      damaged_at = record.offset;
    }
  }
  if (!error_.message.empty()) {
    error = error_;
    return false;
  }
  rewind();
  return true;
}

GkrecReader::Read GkrecReader::read_record(Record &record, bool keep_data) {
  std::uint8_t head[kGkrecRecordHeaderBytes];
  const std::size_t got = std::fread(head, 1, sizeof head, file_);
  if (got == 0 && std::feof(file_)) return Read::End;  // clean end
  auto fail = [&](std::uint64_t at, const std::string &what) {
    error_ = {fmt::format("{}: byte offset {}: {}", path_, at, what), at};
    return Read::Failed;
  };
  if (got != sizeof head) return fail(offset_, "record header truncated");
  const std::uint8_t link = head[0];
  if (link >= header_.links.size()) {
    return fail(offset_, fmt::format("record names link {} of {}", link, header_.links.size()));
  }
  const std::uint8_t kind = head[1];
  // Kind 1 exists from minor version 1 on; kinds a newer minor version added are skipped.
  const bool known = kind == 0 || (kind == 1 && header_.format_minor >= 1);
  if (!known && header_.format_minor <= kGkrecFormatMinor) {
    return fail(offset_, fmt::format("unknown record kind {} in a version {}.{} file", kind,
                                     header_.format_major, header_.format_minor));
  }
  const std::uint16_t length = get_u16(head + 2);
  if (length == 0) return fail(offset_, "empty record");
  buffer_.resize(length);
  if (std::fread(buffer_.data(), 1, length, file_) != length) {
    return fail(offset_, fmt::format("record data truncated ({} bytes announced)", length));
  }
  std::uint32_t crc = gk_proto_crc32c(0, head, 12);
  crc = gk_proto_crc32c(crc, buffer_.data(), length);
  const bool crc_ok = crc == get_u32(head + 12);
  // A damaged calibration record does not make the recording unreadable (open() checks that the
  // records after it are whole): the replay says so and uses the nominal calibration.
  if (!crc_ok && kind != 1) return fail(offset_, "record CRC mismatch (corrupt data)");
  record.offset = offset_;
  offset_ += kGkrecRecordHeaderBytes + length;
  if (!known) return Read::Skipped;
  record.link = link;
  record.kind = static_cast<GkrecKind>(kind);
  record.host_ns = get_i64(head + 4);
  record.damaged = !crc_ok;
  record.index = next_index_++;
  record.data = keep_data && crc_ok ? std::span<const std::uint8_t>(buffer_)
                                    : std::span<const std::uint8_t>{};
  return Read::Record;
}

bool GkrecReader::next(Record &record) {
  if (file_ == nullptr) return false;
  for (;;) {
    const Read r = read_record(record, true);
    if (r == Read::Record) return true;
    if (r != Read::Skipped) return false;
  }
}

void GkrecReader::rewind() {
  if (file_ == nullptr) return;
  std::fseek(file_, static_cast<long>(data_start_), SEEK_SET);
  offset_ = data_start_;
  next_index_ = 0;
  error_ = {};
}

}  // namespace gk::transport
