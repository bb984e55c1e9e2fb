// SPDX-License-Identifier: Apache-2.0
#include "util/log.hpp"

#include <cstdio>
#include <mutex>
#include <string>

namespace gk::util {
namespace {

const char *level_name(LogLevel level) {
  switch (level) {
    case LogLevel::Trace:
      return "trace";
    case LogLevel::Debug:
      return "debug";
    case LogLevel::Info:
      return "info";
    case LogLevel::Warning:
      return "warning";
    case LogLevel::Error:
      return "error";
    case LogLevel::Off:
      break;
  }
  return "?";
}

void stderr_sink(LogLevel level, const char *message, void * /*payload*/) {
  std::fprintf(stderr, "glovekit %s: %s\n", level_name(level), message);
}

struct Logger {
  std::mutex mutex;  // serialises sink calls and sink replacement
  LogSink sink = &stderr_sink;
  void *payload = nullptr;
  std::atomic<int> threshold{static_cast<int>(LogLevel::Warning)};
};

Logger &logger() {
  static Logger instance;  // constructed on first use, so logging works during static init too
  return instance;
}

// Set while this thread runs the sink.
thread_local bool t_in_sink = false;

}  // namespace

void set_log_sink(LogSink sink, LogLevel min_level, void *payload) {
  Logger &l = logger();
  std::lock_guard lock(l.mutex);
  l.sink = sink != nullptr ? sink : &stderr_sink;
  l.payload = sink != nullptr ? payload : nullptr;
  l.threshold.store(static_cast<int>(min_level), std::memory_order_relaxed);
}

void set_log_threshold(LogLevel min_level) {
  logger().threshold.store(static_cast<int>(min_level), std::memory_order_relaxed);
}

LogLevel log_threshold() {
  return static_cast<LogLevel>(logger().threshold.load(std::memory_order_relaxed));
}

void log_message(LogLevel level, std::string_view message) {
  if (!log_enabled(level) || level == LogLevel::Off) return;
  // A sink that calls back into the library (which may log) must not deadlock on the lock it is
  // called under: messages raised from inside the sink on this thread are dropped.
  if (t_in_sink) return;
  Logger &l = logger();
  const std::string text(message);
  std::lock_guard lock(l.mutex);
  t_in_sink = true;
  l.sink(level, text.c_str(), l.payload);
  t_in_sink = false;
}

bool in_log_sink() { return t_in_sink; }

}  // namespace gk::util
