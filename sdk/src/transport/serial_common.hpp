// SPDX-License-Identifier: Apache-2.0
// What the serial:// backends share (serial_posix.cpp, serial_win32.cpp): the checks of the
// options before any port is touched, and the messages of the failures both platforms have, so
// that a missing, busy or hung-up port reads the same on every system.
#pragma once

#include <string>
#include <string_view>

#include "transport/serial_stream.hpp"

namespace gk::transport::serial_detail {

/// Throws Errc::invalid_argument for a rate outside standard_baud_rates() or an empty path;
/// @p example is this platform's way to name a port, for the message ("serial://COM3?baud=...").
void check_options(const std::string &path, const SerialOptions &options, std::string_view example);

/// "serial://PATH?baud=N[&flow=rtscts]": the stream's describe().
std::string description(const std::string &path, const SerialOptions &options);

/// Errc::not_found: "serial port 'PATH' does not exist".
[[noreturn]] void raise_missing(const std::string &path);

/// Errc::io: the port is held by another program (a second GloveKit app, a terminal program);
/// @p how says how this platform knows ("holds it exclusively", "has it open and locked").
[[noreturn]] void raise_busy(const std::string &path, std::string_view how,
                             std::string_view examples);

/// The Disconnected message of a read that found the port gone; @p detail is the OS's reason
/// (may be empty).
std::string hangup_message(std::string_view detail);

/// The Timeout message of a write that could not hand over all bytes in time.
std::string write_timeout_message(const SerialOptions &options, std::size_t done,
                                  std::size_t total);

}  // namespace gk::transport::serial_detail
