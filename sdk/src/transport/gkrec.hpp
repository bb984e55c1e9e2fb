// SPDX-License-Identifier: Apache-2.0
// The .gkrec recording format (docs/formats.md): a header with each link's identity and device
// info frame, then every chunk of wire bytes as it arrived, with its host timestamp. Replaying it
// feeds the same decoder with the same bytes, so a recording reproduces a session bit for bit.
//
// Layout (little-endian):
//   header:  magic "GKREC\r\n\x1a" (8) | u8 format major | u8 format minor | u16 link_count
//            | u32 header_bytes (all of the header, CRC included) | i64 start_host_ns
//            then per link: u16 name_len | name bytes | u16 hello_len | hello frame bytes
//            then u32 CRC-32C of all header bytes before it
//   records: u8 link | u8 kind (0: wire bytes, 1: calibration) | u16 length (1..65535)
//            | i64 host_ns | u32 CRC-32C of link..host_ns and the data | data[length]
// Version rule (docs/recording.md "Versions"): another major is refused; a newer minor is read,
// its unknown record kinds skipped; in a known minor an unknown kind is damage.
#pragma once

#include <cstdint>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

#include "util/files.hpp"

namespace gk::transport {

inline constexpr char kGkrecMagic[8] = {'G', 'K', 'R', 'E', 'C', '\r', '\n', '\x1a'};
/// The format version written: major 1, minor 1 (1.0, the first format, has only wire records;
/// 1.1 adds calibration records). Stored as two bytes, major first: a 1.0 file's u16 "1" reads
/// as major 1, minor 0.
inline constexpr std::uint8_t kGkrecFormatMajor = 1;
inline constexpr std::uint8_t kGkrecFormatMinor = 1;
inline constexpr std::size_t kGkrecRecordHeaderBytes = 16;
inline constexpr std::size_t kGkrecMaxLinks = 8;
inline constexpr std::size_t kGkrecMaxHeaderBytes = 1u << 20;

struct GkrecLink {
  std::string name;                 ///< e.g. "sim://?side=right", for humans
  std::vector<std::uint8_t> hello;  ///< the wire frame of the link's DEVICE_INFO (may be empty)
};

/// What a record holds (its kind byte).
enum class GkrecKind : std::uint8_t {
  Wire = 0,         ///< bytes exactly as read from the link
  Calibration = 1,  ///< the link's calibration from a frame on (device/recorded_calibration.hpp)
};

struct GkrecHeader {
  std::int64_t start_host_ns = 0;
  std::vector<GkrecLink> links;
  /// As read; the writer writes them (1.0 or 1.1: a tool may write the older format).
  std::uint8_t format_major = kGkrecFormatMajor;
  std::uint8_t format_minor = kGkrecFormatMinor;
};

/// A .gkrec file could not be read: the message names the file, the byte offset and the problem.
struct GkrecError {
  std::string message;
  std::uint64_t offset = 0;
};

/// Appends records to a new .gkrec file. Not thread-safe; the device serialises calls.
class GkrecWriter {
 public:
  GkrecWriter() = default;
  ~GkrecWriter();
  GkrecWriter(const GkrecWriter &) = delete;
  GkrecWriter &operator=(const GkrecWriter &) = delete;

  /// Starts a recording that replaces @p path when close() succeeds: the bytes go to a new
  /// temporary file next to it ("<path>.tmp-<random>", util/files.hpp), renamed onto @p path by
  /// close(). Writes the header. Returns false with @p error set.
  bool open(const std::string &path, const GkrecHeader &header, std::string &error);
  /// Appends one chunk of wire bytes (split into records of at most 65535 bytes). No allocation.
  bool write(std::uint8_t link, std::int64_t host_ns, std::span<const std::uint8_t> bytes);
  /// Appends one record of @p kind holding @p bytes whole (1..65535 bytes; false otherwise).
  bool write_record(std::uint8_t link, GkrecKind kind, std::int64_t host_ns,
                    std::span<const std::uint8_t> bytes);
  /// Flushes, syncs and renames the file into place; false if any write failed (error() says
  /// why; the temporary file is then removed and @p path left as it was).
  bool close();
  bool is_open() const { return file_.is_open(); }
  const std::string &error() const { return error_; }
  std::uint64_t bytes_written() const { return bytes_written_; }

 private:
  files::OutputFile file_;
  std::string path_;
  std::string error_;
  std::uint8_t format_minor_ = kGkrecFormatMinor;
  std::uint64_t bytes_written_ = 0;
  bool failed_ = false;
};

/// Reads a .gkrec file record by record.
class GkrecReader {
 public:
  struct Record {
    std::uint8_t link = 0;
    GkrecKind kind = GkrecKind::Wire;
    std::int64_t host_ns = 0;
    std::span<const std::uint8_t> data;  ///< valid until the next call of next(); empty if damaged
    /// A calibration record whose CRC fails, where the records after it are whole: it is handed
    /// out (without its data) so that the replay can say so and use the nominal calibration; the
    /// file is not refused for it. Its offset is in @ref offset.
    bool damaged = false;
    std::uint64_t offset = 0;  ///< byte offset of the record in the file
    std::uint64_t index = 0;   ///< its place among the file's records, from 0
  };

  GkrecReader() = default;
  ~GkrecReader();
  GkrecReader(const GkrecReader &) = delete;
  GkrecReader &operator=(const GkrecReader &) = delete;

  /// Opens @p path (a regular file: a FIFO, device or directory is refused without blocking),
  /// reads and checks the header, then scans every record once (CRC and bounds),
  /// so that a truncated or corrupt file is refused here, with the offset of the first bad byte.
  /// Records of a kind this library does not know, in a file of a newer minor version, are
  /// skipped (counted in skipped_records()); in a file of a known version they are damage.
  bool open(const std::string &path, GkrecError &error);
  const GkrecHeader &header() const { return header_; }
  /// Number of records handed out by next() (known after open's scan).
  std::uint64_t record_count() const { return record_count_; }
  /// Records of unknown kinds skipped (a newer minor version's).
  std::uint64_t skipped_records() const { return skipped_records_; }
  /// The next record, or false at the end of the file (or on a read error: error() says).
  bool next(Record &record);
  /// Back to the first record.
  void rewind();
  const GkrecError &error() const { return error_; }

 private:
  enum class Read { Record, Skipped, End, Failed };
  Read read_record(Record &record, bool keep_data);
  files::InputFile input_;
  std::FILE *file_ = nullptr;  // input_'s stream
  std::string path_;
  GkrecHeader header_;
  std::uint64_t data_start_ = 0;
  std::uint64_t offset_ = 0;
  std::uint64_t record_count_ = 0;
  std::uint64_t skipped_records_ = 0;
  std::uint64_t next_index_ = 0;
  std::vector<std::uint8_t> buffer_;
  GkrecError error_;
};

}  // namespace gk::transport
