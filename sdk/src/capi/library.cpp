// SPDX-License-Identifier: Apache-2.0
// Version, results, errors, logging and library lifetime: the entry points of
// docs/api-stability.md.
#include <glovekit/glovekit.h>

#include <algorithm>
#include <cstring>
#include <mutex>

#include "capi/error.hpp"
#include "capi/struct_size.hpp"
#include "device/discover.hpp"
#include "util/log.hpp"

namespace gk::capi {
namespace {

thread_local char t_last_error[kLastErrorCapacity] = "";

std::mutex g_init_mutex;
int g_init_count = 0;  // guarded by g_init_mutex
std::atomic<bool> g_initialized{false};

struct LogForward {
  gk_log_callback callback = nullptr;
  void *payload = nullptr;
};
LogForward g_log_forward;  // written only under the logger's own lock (set_log_sink)

void forward_log(util::LogLevel level, const char *message, void *payload) {
  const auto *forward = static_cast<const LogForward *>(payload);
  forward->callback(static_cast<gk_log_level>(level), message, forward->payload);
}

bool valid_level(const gk_log_level &level) {
  const std::int32_t bits = enum_bits(level);
  return bits >= GK_LOG_LEVEL_TRACE && bits <= GK_LOG_LEVEL_OFF;
}

}  // namespace

char *last_error_buffer() noexcept { return t_last_error; }

void log_last_error() noexcept {
  try {
    if (util::log_enabled(util::LogLevel::Debug)) {
      util::log_message(util::LogLevel::Debug, t_last_error);
    }
  } catch (...) {
    // Out of memory while logging the message: the code still reaches the caller.
  }
}

gk_result fail(gk_result code, std::string_view message) noexcept {
  const std::size_t length = std::min(message.size(), kLastErrorCapacity - 1);
  std::memmove(t_last_error, message.data(), length);  // memmove: message may be this buffer
  t_last_error[length] = '\0';
  log_last_error();
  return code;
}

gk_result require_initialized(const char *function) noexcept {
  if (g_initialized.load(std::memory_order_acquire)) return GK_OK;
  return failf(GK_ERROR_NOT_INITIALIZED, "{}: call gk_init() first", function);
}

}  // namespace gk::capi

using gk::capi::fail;
using gk::capi::failf;

extern "C" {

GK_API uint32_t gk_version(void) { return GK_VERSION; }

GK_API const char *gk_version_string(void) {
#define GK_STR2(x) #x
#define GK_STR(x) GK_STR2(x)
  return GK_STR(GK_VERSION_MAJOR) "." GK_STR(GK_VERSION_MINOR) "." GK_STR(GK_VERSION_PATCH);
#undef GK_STR
#undef GK_STR2
}

GK_API const char *gk_result_string(gk_result result) {
  switch (gk::capi::enum_bits(result)) {
    case GK_OK:
      return "GK_OK";
    case GK_ERROR_UNKNOWN:
      return "GK_ERROR_UNKNOWN";
    case GK_ERROR_INVALID_ARGUMENT:
      return "GK_ERROR_INVALID_ARGUMENT";
    case GK_ERROR_NOT_INITIALIZED:
      return "GK_ERROR_NOT_INITIALIZED";
    case GK_ERROR_NOT_FOUND:
      return "GK_ERROR_NOT_FOUND";
    case GK_ERROR_IO:
      return "GK_ERROR_IO";
    case GK_ERROR_TIMEOUT:
      return "GK_ERROR_TIMEOUT";
    case GK_ERROR_BUFFER_TOO_SMALL:
      return "GK_ERROR_BUFFER_TOO_SMALL";
    case GK_ERROR_BAD_STATE:
      return "GK_ERROR_BAD_STATE";
    case GK_ERROR_PROTOCOL:
      return "GK_ERROR_PROTOCOL";
    case GK_ERROR_CORRUPT_DATA:
      return "GK_ERROR_CORRUPT_DATA";
    case GK_ERROR_OUT_OF_MEMORY:
      return "GK_ERROR_OUT_OF_MEMORY";
    case GK_ERROR_DISCONNECTED:
      return "GK_ERROR_DISCONNECTED";
    case GK_ERROR_PERMISSION_DENIED:
      return "GK_ERROR_PERMISSION_DENIED";
    case GK_ERROR_VERSION_MISMATCH:
      return "GK_ERROR_VERSION_MISMATCH";
    case GK_ERROR_CALIBRATION_FAILED:
      return "GK_ERROR_CALIBRATION_FAILED";
    case GK_RESULT_MAX_ENUM:
      break;
  }
  return "GK_ERROR_UNRECOGNIZED";
}

GK_API const char *gk_last_error_message(void) { return gk::capi::t_last_error; }

GK_API gk_result gk_set_log_callback(gk_log_callback callback, gk_log_level min_level,
                                     void *payload) {
  return gk::capi::guard("gk_set_log_callback", [&] {
    if (!gk::capi::valid_level(min_level)) {
      return failf(GK_ERROR_INVALID_ARGUMENT,
                   "gk_set_log_callback: min_level {} is not a gk_log_level",
                   gk::capi::enum_bits(min_level));
    }
    if (gk::util::in_log_sink()) {
      // The sink runs under the logger's lock, which replacing it takes.
      return failf(GK_ERROR_BAD_STATE,
                   "gk_set_log_callback: called from the log callback, which it would wait for; "
                   "call it from another thread (docs/threading.md)");
    }
    const auto level = static_cast<gk::util::LogLevel>(min_level);
    if (callback == nullptr) {
      gk::util::set_log_sink(nullptr, level, nullptr);
      return GK_OK;
    }
    // Detach first so that no sink call reads g_log_forward while it changes.
    gk::util::set_log_sink(nullptr, gk::util::LogLevel::Off, nullptr);
    gk::capi::g_log_forward = {callback, payload};
    gk::util::set_log_sink(&gk::capi::forward_log, level, &gk::capi::g_log_forward);
    return GK_OK;
  });
}

GK_API gk_result gk_init(const gk_init_options *options) {
  return gk::capi::guard("gk_init", [&] {
    gk_init_options effective = GK_INIT_OPTIONS_INIT;
    effective.log_level = static_cast<gk_log_level>(gk::util::log_threshold());
    if (options != nullptr) {
      // The first version of the struct ends after log_level; members past struct_size keep
      // their defaults, so programs built against older headers keep working.
      if (gk_result r =
              gk::capi::check_size<gk_init_options>("gk_init", "options", options->struct_size);
          r != GK_OK) {
        return r;
      }
      // Its bytes, not a load as gk_log_level: the caller's value is checked below.
      std::memcpy(&effective.log_level, &options->log_level, sizeof effective.log_level);
    }
    if (!gk::capi::valid_level(effective.log_level)) {
      return failf(GK_ERROR_INVALID_ARGUMENT, "gk_init: log_level {} is not a gk_log_level",
                   gk::capi::enum_bits(effective.log_level));
    }
    std::lock_guard lock(gk::capi::g_init_mutex);
    if (options != nullptr) {
      gk::util::set_log_threshold(static_cast<gk::util::LogLevel>(effective.log_level));
    }
    if (gk::capi::g_init_count == 0) {
      gk::util::log_info("GloveKit {} initialised", gk_version_string());
    }
    ++gk::capi::g_init_count;
    gk::capi::g_initialized.store(true, std::memory_order_release);
    return GK_OK;
  });
}

GK_API gk_result gk_shutdown(void) {
  return gk::capi::guard("gk_shutdown", [&] {
    std::lock_guard lock(gk::capi::g_init_mutex);
    if (gk::capi::g_init_count == 0) {
      return fail(GK_ERROR_NOT_INITIALIZED, "gk_shutdown: no gk_init() to undo");
    }
    if (--gk::capi::g_init_count == 0) {
      // Discovery's probe threads still inside a port's open() end here (bounded; see
      // device/discover.cpp for why they cannot be cancelled).
      gk::device::wait_for_probes(gk::device::kShutdownProbeWait);
      gk::capi::g_initialized.store(false, std::memory_order_release);
      gk::util::log_info("GloveKit shut down");
    }
    return GK_OK;
  });
}

GK_API int32_t gk_is_initialized(void) {
  return gk::capi::g_initialized.load(std::memory_order_acquire) ? 1 : 0;
}

}  // extern "C"
