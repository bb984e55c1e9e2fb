// SPDX-License-Identifier: Apache-2.0
// The device copy of a calibration (issue 6 item 3, docs/formats.md "Calibration blob (device
// copy)"): a compact, versioned binary form of one CalibrationRecord that the glove keeps in its
// flash (CMD_WRITE_CALIB / CMD_READ_CALIB), so that the calibration travels with the glove to the
// next PC. The JSON file (calibration_json.hpp) is the host copy; this is its smaller twin.
//
// Layout, little-endian, written and read byte by byte (never a struct laid over the bytes):
// a 16-byte header (magic "GKCL", format major and minor, length, CRC-32C) and the body (device
// identity, times, versions, a presence mask and per present unit the ranges, the three
// corrections and biases and the quality figures, then the pose calibration). Numbers are
// float32: 18 units and the pose take about 3.6 KiB, inside the 4096 bytes of the firmware's
// store (GK_FW_CALIB_CAPACITY), where float64 would need 6.8 KiB. The rounding (relative
// 2^-24 = 6e-8) is far below what the sensors resolve; docs/formats.md gives the figures.
//
// The device moves the blob as opaque bytes. The bytes are written and walked by the one codec
// beside the protocol (protocol/gk_calib_blob.h, which the firmware compiles too); this file maps
// its C records to CalibrationRecord, validates the record and words every refusal.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "store/calibration_record.hpp"
#include "store/store_error.hpp"

namespace gk::store {

/// The first four bytes of every blob: "GKCL" (GloveKit CaLibration), u32 little-endian.
inline constexpr std::uint32_t kBlobMagic = 0x4C434B47u;
/// Format version written by this library. A blob of a newer major version is refused
/// (BlobErrorCode::NewerVersion); a newer minor version only appends fields at the end of the
/// body, which are then ignored.
inline constexpr std::uint8_t kBlobVersionMajor = 1;
inline constexpr std::uint8_t kBlobVersionMinor = 0;
/// Bytes of the header: magic u32, major u8, minor u8, flags u16 (GK_CALIB_BLOB_FLAG_*), length
/// u32, crc u32.
inline constexpr std::size_t kBlobHeaderBytes = 16;
/// The storage of the firmware (GK_FW_CALIB_CAPACITY) and of the simulator
/// (sim::kCalibCapacityBytes): the default capacity the encoder fits into. A device states its
/// own in DEVICE_INFO calib_capacity_bytes.
inline constexpr std::size_t kDefaultBlobCapacityBytes = 4096;
/// Longest reason text stored per unit, bytes (its length is a u8).
inline constexpr std::size_t kMaxBlobReasonBytes = 255;
/// Largest blob for a full record with no reason texts: 18 units, pose, the longest serial and
/// version strings. Reasons fill the rest of the capacity (encode_blob shortens them to fit).
inline constexpr std::size_t kMaxBlobBytesWithoutReasons = 3585;

/// Why a blob was refused.
enum class BlobErrorCode : std::uint8_t {
  Truncated = 0,     ///< fewer bytes than the header, or than the header's length says
  BadMagic = 1,      ///< not a calibration blob (or a foreign one): the magic differs
  BadLength = 2,     ///< the header's length is below the header size or below the bytes given
  BadCrc = 3,        ///< the CRC-32C does not match: the bytes were damaged
  NewerVersion = 4,  ///< a format major version this library cannot read
  Malformed = 5,     ///< CRC good, but a field is out of range or the body ends inside a field
  OtherDevice = 6,   ///< a valid blob of another serial number or side
  Invalid = 7,       ///< the decoded record fails validate() (implausible values)
  TooLarge = 8,      ///< encode_blob(): the record does not fit the capacity
};

/// "Truncated", "BadMagic", ...
std::string_view blob_error_code_name(BlobErrorCode code);
/// The store's code for the same problem, as decode_calibration_json gives it for a file:
/// NewerVersion -> VersionMismatch, OtherDevice -> OtherDevice, TooLarge -> Invalid, the rest
/// (Invalid included: an implausible stored record is corrupt data) -> Corrupt.
StoreErrorCode to_store_error_code(BlobErrorCode code);

struct BlobError {
  BlobErrorCode code = BlobErrorCode::Malformed;
  /// A sentence for a human naming the problem, e.g. "calibration blob: CRC-32C 0x1234abcd does
  /// not match the content's 0x9f00e2c1 (the bytes were damaged)". Text from the blob is quoted
  /// with quoted_for_message().
  std::string message;
};

/// The blob of @p record, at most @p capacity_bytes long (the device's calib_capacity_bytes).
/// Refuses (nullopt, @p error set) a record that fails validate() (Invalid) and one whose fixed
/// part does not fit (TooLarge: only with a capacity below kMaxBlobBytesWithoutReasons).
/// Reason texts are shortened so that the blob fits: each to the same longest length, cut at a
/// UTF-8 character boundary and ended with "..."; at the default capacity a full record keeps
/// about 490 bytes of reasons. Quaternions are normalised in double before the float32 rounding.
/// The result is decoded again before it is returned, so what comes out always decodes.
std::optional<std::vector<std::uint8_t>> encode_blob(
    const CalibrationRecord &record, BlobError &error,
    std::size_t capacity_bytes = kDefaultBlobCapacityBytes);

/// Parses and checks a blob read from a device; the bytes are untrusted. In this order: the
/// header (Truncated, BadMagic, NewerVersion, BadLength), the CRC-32C over every byte but the
/// CRC field (BadCrc), the body (Malformed: a side not 0/1, a serial length not 1..24, a
/// presence bit above unit 17, a created time outside years 0000..9999, a flag byte not 0/1, a
/// reason that is not UTF-8, the body ending inside a field, or bytes after the last field of a
/// blob not of a newer minor version), the device (OtherDevice, when @p expected is given) and
/// validate() on the result (Invalid, with the record path and the problem).
/// Float32 values come back as the nearest double of the stored float: a round trip is exact to
/// float precision, and created times to the second.
std::optional<CalibrationRecord> decode_blob(
    std::span<const std::uint8_t> bytes, BlobError &error,
    const std::optional<DeviceIdentity> &expected = std::nullopt);

/// Seconds since 1970-01-01T00:00:00Z of a "YYYY-MM-DDThh:mm:ssZ" time (is_utc_iso8601), as
/// the blob stores it; nullopt for any other text. A leap second (ss = 60) is the same Unix
/// time as the next minute's :00, as POSIX time has no leap seconds.
std::optional<std::int64_t> unix_seconds_from_utc(std::string_view text);
/// The "YYYY-MM-DDThh:mm:ssZ" text of @p unix_seconds; nullopt outside years 0000..9999.
std::optional<std::string> utc_from_unix_seconds(std::int64_t unix_seconds);

}  // namespace gk::store
