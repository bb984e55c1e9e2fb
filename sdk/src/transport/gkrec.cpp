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
  put_u16(bytes, kGkrecFormatVersion);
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
  const std::uint16_t version = get_u16(fixed + 8);
  if (version != kGkrecFormatVersion) {
    return fail(
        8, fmt::format("format version {} (this library reads {})", version, kGkrecFormatVersion));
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
  while (read_record(record, false)) ++record_count_;
  if (!error_.message.empty()) {
    error = error_;
    return false;
  }
  rewind();
  return true;
}

bool GkrecReader::read_record(Record &record, bool keep_data) {
  std::uint8_t head[kGkrecRecordHeaderBytes];
  const std::size_t got = std::fread(head, 1, sizeof head, file_);
  if (got == 0 && std::feof(file_)) return false;  // clean end
  auto fail = [&](std::uint64_t at, const std::string &what) {
    error_ = {fmt::format("{}: byte offset {}: {}", path_, at, what), at};
    return false;
  };
  if (got != sizeof head) return fail(offset_, "record header truncated");
  const std::uint8_t link = head[0];
  if (link >= header_.links.size()) {
    return fail(offset_, fmt::format("record names link {} of {}", link, header_.links.size()));
  }
  if (head[1] != 0) return fail(offset_, fmt::format("unknown record kind {}", head[1]));
  const std::uint16_t length = get_u16(head + 2);
  if (length == 0) return fail(offset_, "empty record");
  buffer_.resize(length);
  if (std::fread(buffer_.data(), 1, length, file_) != length) {
    return fail(offset_, fmt::format("record data truncated ({} bytes announced)", length));
  }
  std::uint32_t crc = gk_proto_crc32c(0, head, 12);
  crc = gk_proto_crc32c(crc, buffer_.data(), length);
  if (crc != get_u32(head + 12)) return fail(offset_, "record CRC mismatch (corrupt data)");
  record.link = link;
  record.host_ns = get_i64(head + 4);
  record.data =
      keep_data ? std::span<const std::uint8_t>(buffer_) : std::span<const std::uint8_t>{};
  offset_ += kGkrecRecordHeaderBytes + length;
  return true;
}

bool GkrecReader::next(Record &record) { return file_ != nullptr && read_record(record, true); }

void GkrecReader::rewind() {
  if (file_ == nullptr) return;
  std::fseek(file_, static_cast<long>(data_start_), SEEK_SET);
  offset_ = data_start_;
  error_ = {};
}

}  // namespace gk::transport
