// SPDX-License-Identifier: Apache-2.0
#include "service/log.hpp"

#include <syslog.h>
#include <unistd.h>

#include <atomic>

namespace gk::service {
namespace {
std::atomic<int> g_level{static_cast<int>(LogLevel::info)};
std::atomic<bool> g_syslog{false};

const char *level_name(LogLevel level) {
  switch (level) {
    case LogLevel::error:
      return "error";
    case LogLevel::warning:
      return "warning";
    case LogLevel::info:
      return "info";
    case LogLevel::debug:
      return "debug";
  }
  return "?";
}
}  // namespace

bool parse_log_level(std::string_view text, LogLevel *out_level) {
  if (text == "error")
    *out_level = LogLevel::error;
  else if (text == "warning" || text == "warn")
    *out_level = LogLevel::warning;
  else if (text == "info")
    *out_level = LogLevel::info;
  else if (text == "debug")
    *out_level = LogLevel::debug;
  else
    return false;
  return true;
}

void log_configure(LogLevel level, bool to_syslog) {
  g_level.store(static_cast<int>(level));
  if (to_syslog && !g_syslog.load()) openlog("glovekitd", LOG_PID, LOG_USER);
  g_syslog.store(to_syslog);
}

bool log_enabled(LogLevel level) { return static_cast<int>(level) <= g_level.load(); }

void log_line(LogLevel level, std::string_view text) {
  if (!log_enabled(level)) return;
  if (g_syslog.load()) {
    static constexpr int kPriority[] = {LOG_ERR, LOG_WARNING, LOG_INFO, LOG_DEBUG};
    syslog(kPriority[static_cast<int>(level)], "%.*s", static_cast<int>(text.size()), text.data());
    return;
  }
  std::string line = fmt::format("glovekitd: {}: {}\n", level_name(level), text);
  // One write per line: lines from the callback threads and the loop never interleave.
  ssize_t written = ::write(STDERR_FILENO, line.data(), line.size());
  (void)written;  // nowhere left to report a failed log write
}

}  // namespace gk::service
