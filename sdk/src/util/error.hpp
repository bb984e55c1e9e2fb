// SPDX-License-Identifier: Apache-2.0
// The one exception type of the engine: an engine error code and a message for humans. Thrown below
// the C boundary on set-up paths (never per frame), caught by capi/, which maps the code onto the
// public gk_result (capi/error.hpp, the only place that knows both).
#pragma once

#include <fmt/format.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

namespace gk::util {

/// Why a set-up path of the engine failed: what a caller branches on. One value per kind of
/// failure the engine reports; at the C boundary capi::to_gk_result() maps each onto the
/// GK_ERROR_ of the same name (Errc::bad_state -> GK_ERROR_BAD_STATE). Failures only the C
/// boundary can see (no gk_init(), a caller's short buffer, bad_alloc) have no value here.
enum class Errc : std::uint8_t {
  unknown,             ///< an internal failure with no better code (a library call failed)
  invalid_argument,    ///< an argument, URI, parameter or value is malformed or out of range
  not_found,           ///< a device, port, file, side or record does not exist
  io,                  ///< an operating-system or library I/O call failed; the message says which
  timeout,             ///< a peer did not answer, or a window did not fill, in the time allowed
  bad_state,           ///< the object is not in a state that allows the call (not started, busy)
  protocol,            ///< a peer broke the wire protocol or refused a command
  corrupt_data,        ///< a file, recording or blob failed its checks
  disconnected,        ///< the link to the device is gone
  permission_denied,   ///< the OS refused access (the message says how to fix it)
  version_mismatch,    ///< a peer, file or firmware is of an incompatible version
  calibration_failed,  ///< a calibration step was refused; the message says why
};

/// The enumerator's name ("invalid_argument"), for logs and test output.
constexpr std::string_view errc_name(Errc code) noexcept {
  switch (code) {
    case Errc::unknown:
      return "unknown";
    case Errc::invalid_argument:
      return "invalid_argument";
    case Errc::not_found:
      return "not_found";
    case Errc::io:
      return "io";
    case Errc::timeout:
      return "timeout";
    case Errc::bad_state:
      return "bad_state";
    case Errc::protocol:
      return "protocol";
    case Errc::corrupt_data:
      return "corrupt_data";
    case Errc::disconnected:
      return "disconnected";
    case Errc::permission_denied:
      return "permission_denied";
    case Errc::version_mismatch:
      return "version_mismatch";
    case Errc::calibration_failed:
      return "calibration_failed";
  }
  return "(not an Errc)";
}

class Error : public std::runtime_error {
 public:
  Error(Errc code, std::string message) : std::runtime_error(std::move(message)), code_(code) {}
  Errc code() const noexcept { return code_; }

 private:
  Errc code_;
};

template <typename... Args>
[[noreturn]] void raise(Errc code, fmt::format_string<Args...> format, Args &&...args) {
  throw Error(code, fmt::format(format, std::forward<Args>(args)...));
}

}  // namespace gk::util
