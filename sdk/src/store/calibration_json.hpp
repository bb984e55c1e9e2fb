// SPDX-License-Identifier: Apache-2.0
// The JSON form of a CalibrationRecord (docs/formats.md "Calibration file"): indented, units in
// the key names, every double written so that it reads back bit-exactly. Decoding is strict and
// treats the text as untrusted input: every refusal names the file, the JSON path and the problem.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "store/calibration_record.hpp"
#include "store/store_error.hpp"

namespace gk::store {

/// Largest calibration file read, bytes. A full record is about 25 KiB; anything far larger is
/// not one, and is refused before parsing.
inline constexpr std::size_t kMaxCalibrationFileBytes = 1u << 20;
/// Deepest nesting of objects and arrays read (the root object is level 1). A calibration file
/// has kCalibrationJsonLegalDepth (root, units, unit, sensor, matrix, row); anything deeper is
/// refused before the JSON parser runs, so that nothing recursive ever sees a hostile depth.
inline constexpr std::size_t kMaxCalibrationJsonDepth = 32;
inline constexpr std::size_t kCalibrationJsonLegalDepth = 6;
/// Most keys in one object (a calibration file has at most 26, kCalibrationJsonLegalKeys); more is
/// refused before parsing (an object's keys are searched linearly when they are inserted).
inline constexpr std::size_t kMaxCalibrationJsonObjectKeys = 256;
/// Most keys a calibration file has in one object: the 26 hand joints of
/// pose.hand_geometry.joint_radius_m.
inline constexpr std::size_t kCalibrationJsonLegalKeys = 26;

/// The JSON text of @p record: 2-space indentation, numeric arrays on one line, keys in a fixed
/// order, a final newline; schema "glovekit-calibration", version "1.0". Doubles use the shortest
/// representation that parses back to the same bits (17 significant digits at most).
/// Precondition: validate(record) is nullopt (JSON has no non-finite numbers); the store checks.
std::string encode_calibration_json(const CalibrationRecord &record);

struct DecodeResult {
  std::optional<CalibrationRecord> record;  ///< set on success
  std::optional<StoreError> error;          ///< set on failure
  /// Damage that did not stop the load ("<file_name>: <json path>: <problem>; ..."): a
  /// pose.body_measurements or pose.hand_geometry block that cannot be used is read as absent
  /// (the device keeps the lengths it has), the rest of the file loads.
  std::vector<std::string> warnings;
  bool ok() const { return record.has_value(); }
};

/// Parses and checks the contents of a calibration file. @p file_name only labels messages.
/// Errors (StoreError::message = "<file_name>: <json path>: <problem>"). No message carries bytes
/// of @p text: a path shows a key only when it is a field or segment name of the format, any
/// other key by its position ("units.<key 3>"), values are described, not quoted (numbers are
/// printed as parsed).
/// - Corrupt: empty, larger than kMaxCalibrationFileBytes, nested deeper than
///   kMaxCalibrationJsonDepth or an object of more than kMaxCalibrationJsonObjectKeys keys (with
///   the byte offset, line and column), not JSON (the same), truncated (the text ends inside the
///   document), a wrong type, a missing or
///   unknown field, a non-finite number, an unknown unit name, a duplicated key, a value that
///   fails validate() (e.g. a singular or implausible matrix);
/// - VersionMismatch: no "schema" or another schema than "glovekit-calibration", or a schema
///   version whose major number is not kSchemaVersionMajor;
/// - OtherDevice: @p expected is given and the file's serial number or side differ.
/// Unknown fields are refused unless the file's minor version is newer than ours (then they are
/// the appended fields of that version and ignored).
DecodeResult decode_calibration_json(std::string_view text, std::string_view file_name,
                                     const std::optional<DeviceIdentity> &expected = std::nullopt);

}  // namespace gk::store
