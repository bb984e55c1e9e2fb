// SPDX-License-Identifier: Apache-2.0
// The errors of the calibration store: a code a caller can branch on and a message for humans that
// names the file and the problem (issue 6, "Bad input, nothing lost").
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "util/error.hpp"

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

/// The engine error a code is raised as (util::Error): NotFound -> not_found, Corrupt ->
/// corrupt_data, VersionMismatch -> version_mismatch, OtherDevice -> corrupt_data, Invalid ->
/// invalid_argument, Io -> io.
util::Errc to_errc(StoreErrorCode code);

struct StoreError {
  StoreErrorCode code = StoreErrorCode::Io;
  /// Complete sentence(s) for a human, starting with the file's path when a file is concerned,
  /// e.g. "/home/u/.config/glovekit/calibration-GK1-left.json: units.hand.accel.correction[2][1]:
  /// expected a number, found a string".
  std::string message;
};

}  // namespace gk::store
