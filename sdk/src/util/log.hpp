// SPDX-License-Identifier: Apache-2.0
// Logging for every stage: one process-wide sink, a level threshold checked before formatting.
#pragma once

#include <fmt/format.h>

#include <atomic>
#include <string_view>

namespace gk::util {

/// Severity, same order and values as gk_log_level in the public header.
enum class LogLevel : int { Trace = 0, Debug = 1, Info = 2, Warning = 3, Error = 4, Off = 5 };

/// Receives formatted messages. Calls are serialised; the message is valid during the call only.
using LogSink = void (*)(LogLevel level, const char *message, void *payload);

/// Replaces the sink (nullptr: standard error) and the threshold. When it returns, no call into
/// the previous sink is running.
void set_log_sink(LogSink sink, LogLevel min_level, void *payload);

/// Changes only the threshold, keeping the sink.
void set_log_threshold(LogLevel min_level);

/// Current threshold; messages below it are dropped before they are formatted.
LogLevel log_threshold();

/// Delivers one message to the sink if its level passes the threshold.
void log_message(LogLevel level, std::string_view message);
/// Whether the calling thread is inside the sink (the program's log callback): set_log_sink()
/// would wait there for the lock the sink is called under, so the C API refuses it.
bool in_log_sink();

inline bool log_enabled(LogLevel level) { return level >= log_threshold(); }

template <typename... Args>
void log(LogLevel level, fmt::format_string<Args...> format, Args &&...args) {
  if (!log_enabled(level)) return;
  log_message(level, fmt::format(format, std::forward<Args>(args)...));
}

template <typename... Args>
void log_debug(fmt::format_string<Args...> f, Args &&...a) {
  log(LogLevel::Debug, f, std::forward<Args>(a)...);
}
template <typename... Args>
void log_info(fmt::format_string<Args...> f, Args &&...a) {
  log(LogLevel::Info, f, std::forward<Args>(a)...);
}
template <typename... Args>
void log_warning(fmt::format_string<Args...> f, Args &&...a) {
  log(LogLevel::Warning, f, std::forward<Args>(a)...);
}
template <typename... Args>
void log_error(fmt::format_string<Args...> f, Args &&...a) {
  log(LogLevel::Error, f, std::forward<Args>(a)...);
}

}  // namespace gk::util
