// The errors of the calibration store: a code a caller can branch on and a message for humans that
// names the file and the problem (issue 6, "Bad input, nothing lost").
#pragma once

#include <glovekit/glovekit.h>

#include <cstdint>
#include <string>
#include <string_view>

namespace gk::store {

enum class StoreErrorCode : std::uint8_t {
  NotFound = 0,  ///< no calibration file for this device (or nothing to reset)
  Corrupt = 1,   ///< not JSON, truncated, wrong type, missing/unknown field, implausible value
  VersionMismatch = 2,  ///< a foreign schema or a newer major version of ours
  OtherDevice = 3,      ///< a valid file, but of another serial number or side
  Invalid = 4,          ///< save(): the record failed validate(); nothing was written
  Io = 5,               ///< an operating-system call failed (the message has errno's text)
};

/// "NotFound", "Corrupt", ...
std::string_view store_error_code_name(StoreErrorCode code);

/// The C result a code maps onto at the C boundary: NotFound -> GK_ERROR_NOT_FOUND, Corrupt ->
/// GK_ERROR_CORRUPT_DATA, VersionMismatch -> GK_ERROR_VERSION_MISMATCH, OtherDevice ->
/// GK_ERROR_CORRUPT_DATA, Invalid -> GK_ERROR_INVALID_ARGUMENT, Io -> GK_ERROR_IO.
gk_result to_gk_result(StoreErrorCode code);

struct StoreError {
  StoreErrorCode code = StoreErrorCode::Io;
  /// Complete sentence(s) for a human, starting with the file's path when a file is concerned,
  /// e.g. "/home/u/.config/glovekit/calibration-GK1-left.json: units.hand.accel.correction[2][1]:
  /// expected a number, found a string".
  std::string message;
};

}  // namespace gk::store
