// SPDX-License-Identifier: Apache-2.0
// Error translation at the C boundary: every entry point runs its body through guard(), which
// turns C++ exceptions into result codes and records the message for gk_last_error_message().
#pragma once

#include <glovekit/glovekit.h>

#include <fmt/format.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

#include "util/error.hpp"

namespace gk::capi {

/// The engine's error type (util/error.hpp): an engine error code and a message.
using util::Errc;
using util::Error;

/// The gk_result a C caller sees for an engine error: the one place that maps util::Errc onto the
/// public codes (each onto the GK_ERROR_ of the same name). No default: a new Errc does not
/// compile (-Werror=switch) until it is given its code here.
constexpr gk_result to_gk_result(Errc code) noexcept {
  switch (code) {
    case Errc::unknown:
      return GK_ERROR_UNKNOWN;
    case Errc::invalid_argument:
      return GK_ERROR_INVALID_ARGUMENT;
    case Errc::not_found:
      return GK_ERROR_NOT_FOUND;
    case Errc::io:
      return GK_ERROR_IO;
    case Errc::timeout:
      return GK_ERROR_TIMEOUT;
    case Errc::bad_state:
      return GK_ERROR_BAD_STATE;
    case Errc::protocol:
      return GK_ERROR_PROTOCOL;
    case Errc::corrupt_data:
      return GK_ERROR_CORRUPT_DATA;
    case Errc::disconnected:
      return GK_ERROR_DISCONNECTED;
    case Errc::permission_denied:
      return GK_ERROR_PERMISSION_DENIED;
    case Errc::version_mismatch:
      return GK_ERROR_VERSION_MISMATCH;
    case Errc::calibration_failed:
      return GK_ERROR_CALIBRATION_FAILED;
  }
  return GK_ERROR_UNKNOWN;  // not an enumerator: only a corrupted value gets here
}

/// The value of an enum argument as the caller passed it. C lets a caller pass any int32_t for a
/// gk_* enum (each is pinned to 32 bits), and in C++ loading a value outside the enumerators'
/// range as the enum type is undefined behaviour (UBSan: "load of value 4294967295, which is not
/// a valid value for type 'gk_side'"); so every enum argument is read through its bytes first and
/// checked, and used as the enum only once it is known to be one. Take @p value by reference:
/// a copy would be such a load.
template <typename E>
std::int32_t enum_bits(const E &value) noexcept {
  static_assert(std::is_enum_v<E> && sizeof(E) == sizeof(std::int32_t));
  std::int32_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  return bits;
}

/// The longest message gk_last_error_message() holds, with its NUL (glovekit.h says so): each
/// thread's message lives in a fixed buffer, so that recording a failure allocates nothing. A
/// refused call that an application makes every frame (gk_device_get_pose_at() asked for a time
/// too far ahead) must not cost an allocation each time (docs/pose.md).
inline constexpr std::size_t kLastErrorCapacity = 1024;

/// The calling thread's message buffer, kLastErrorCapacity bytes.
char *last_error_buffer() noexcept;

/// Logs the message just written into last_error_buffer(), at Debug level if that is enabled.
void log_last_error() noexcept;

/// Records @p message (cut at kLastErrorCapacity - 1 bytes) as the calling thread's last error
/// and returns @p code.
gk_result fail(gk_result code, std::string_view message) noexcept;

/// fail() with a message formatted straight into the thread's buffer (no allocation). An
/// argument must not point into that buffer (gk_last_error_message()'s text).
template <typename... Args>
gk_result failf(gk_result code, fmt::format_string<Args...> format, Args &&...args) noexcept {
  char *buffer = last_error_buffer();
  try {
    const auto written =
        fmt::format_to_n(buffer, kLastErrorCapacity - 1, format, std::forward<Args>(args)...);
    *written.out = '\0';
  } catch (...) {
    return fail(code, "(message could not be formatted)");
  }
  log_last_error();
  return code;
}

/// Fails with GK_ERROR_NOT_INITIALIZED unless gk_init() is in effect.
gk_result require_initialized(const char *function) noexcept;

/// Runs @p body (returning gk_result) and converts any exception into a result code.
template <typename Body>
gk_result guard(const char *function, Body &&body) noexcept {
  try {
    return body();
  } catch (const Error &e) {
    return fail(to_gk_result(e.code()), fmt::format("{}: {}", function, e.what()));
  } catch (const std::bad_alloc &) {
    return fail(GK_ERROR_OUT_OF_MEMORY, std::string(function) + ": out of memory");
  } catch (const std::exception &e) {
    return fail(GK_ERROR_UNKNOWN, std::string(function) + ": " + e.what());
  } catch (...) {
    return fail(GK_ERROR_UNKNOWN, std::string(function) + ": unknown exception");
  }
}

}  // namespace gk::capi
