// SPDX-License-Identifier: Apache-2.0
// glovekitd's log: one line per event on stderr (the journal under systemd) or syslog when
// daemonised. Every refusal goes through here with its reason; token bytes never do.
#pragma once

#include <fmt/format.h>

#include <string>
#include <string_view>

namespace gk::service {

enum class LogLevel { error = 0, warning = 1, info = 2, debug = 3 };

/// Parses "error", "warning" (or "warn"), "info", "debug"; false for anything else.
bool parse_log_level(std::string_view text, LogLevel *out_level);

/// Sets the lowest level written and where lines go (syslog when @p to_syslog).
void log_configure(LogLevel level, bool to_syslog);

bool log_enabled(LogLevel level);

/// Writes one line; thread-safe (one write(2) per line, so lines never interleave).
void log_line(LogLevel level, std::string_view text);

template <typename... Args>
void logf(LogLevel level, fmt::format_string<Args...> format, Args &&...args) {
  if (!log_enabled(level)) return;
  log_line(level, fmt::format(format, std::forward<Args>(args)...));
}

}  // namespace gk::service
