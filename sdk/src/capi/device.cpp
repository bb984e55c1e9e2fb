// SPDX-License-Identifier: Apache-2.0
// Device entry points: open by URI, start/stop, frames, statistics, recording.
#include <glovekit/glovekit.h>

#include <array>
#include <cstring>
#include <memory>
#include <string>
#include <utility>

#include "capi/convert.hpp"
#include "capi/error.hpp"
#include "capi/handles.hpp"
#include "device/device.hpp"
#include "service/auto_uri.hpp"
#include "util/clock.hpp"
#include "util/error.hpp"
#include "util/log.hpp"

namespace {

using gk::capi::check_device;
using gk::capi::check_out;
using gk::capi::fail;
using gk::capi::failf;
using gk::capi::fill_out;
using gk::capi::find_link;
using gk::capi::guard;

gk_result open_uri(gk_device **out_device, const std::string &uri) {
  if (gk::service::is_service_uri(uri)) {
    if (gk_result r = gk::capi::svc::device_open(out_device, uri.c_str()); r != GK_OK) return r;
  } else {
    auto handle = std::make_unique<gk_device>();
    handle->engine = gk::device::Device::open(uri);
    handle->engine->set_handle(handle.get());
    *out_device = handle.release();
  }
  (*out_device)->uri = uri;
  return GK_OK;
}

/// auto://: the local service if it answers (opening it is the test: nothing listening fails at
/// once), else the simulator. Either way the log says which and why (docs/transports.md).
gk_result open_auto(gk_device **out_device, const char *uri) {
  const gk::service::AutoUri parsed = gk::service::parse_auto_uri(uri);
  if (parsed.socket_path.empty()) {
    gk::util::log_info("auto://: no local service socket on this system; using the simulator {}",
                       parsed.sim_uri);
    return open_uri(out_device, parsed.sim_uri);
  }
  try {
    const gk_result r = open_uri(out_device, parsed.service_uri());
    if (r == GK_OK) {
      gk::util::log_info("auto://: using the GloveKit service at {} ({})", parsed.socket_path,
                         parsed.socket_origin);
    }
    return r;
  } catch (const gk::util::Error &e) {
    // Nothing listening is the usual case (INFO); a service that is there but refuses or does
    // not answer is worth a WARNING, and the application still gets a device.
    const bool absent = e.code() == gk::util::Errc::not_found;
    gk::util::log(absent ? gk::util::LogLevel::Info : gk::util::LogLevel::Warning,
                  "auto://: {} at {} ({}): {}; using the simulator {}",
                  absent ? "no GloveKit service" : "the GloveKit service did not open",
                  parsed.socket_path, parsed.socket_origin, e.what(), parsed.sim_uri);
  }
  return open_uri(out_device, parsed.sim_uri);
}

}  // namespace

extern "C" {

GK_API int64_t gk_now_ns(void) { return gk::util::now_ns(); }

GK_API gk_result gk_enumerate_devices(gk_device_info *infos, uint32_t capacity, uint32_t *count) {
  return guard("gk_enumerate_devices", [&] {
    if (gk_result r = gk::capi::require_initialized("gk_enumerate_devices"); r != GK_OK) return r;
    if (count == nullptr) {
      return fail(GK_ERROR_INVALID_ARGUMENT, "gk_enumerate_devices: count is NULL");
    }
    if (capacity > 0 && infos == nullptr) {
      return fail(GK_ERROR_INVALID_ARGUMENT, "gk_enumerate_devices: infos is NULL");
    }
    // The caller's array has the caller's sizeof as its stride: infos[0].struct_size.
    if (gk_result r = gk::capi::check_array("gk_enumerate_devices", "infos", infos, capacity);
        r != GK_OK) {
      return r;
    }
    const auto found = gk::device::enumerate();
    *count = static_cast<uint32_t>(found.size());
    const auto n = std::min<std::size_t>(capacity, found.size());
    for (std::size_t i = 0; i < n; ++i) {
      gk_device_info full = gk::capi::full_out<gk_device_info>();
      gk::capi::device_info_to_c(found[i], full);
      gk::capi::copy_out(gk::capi::at_stride(infos, i), full);
    }
    if (capacity > 0 && found.size() > capacity) {
      return failf(GK_ERROR_BUFFER_TOO_SMALL, "gk_enumerate_devices: {} devices, capacity {}",
                   found.size(), capacity);
    }
    return GK_OK;
  });
}

GK_API gk_result gk_device_open(gk_device **out_device, const char *uri) {
  return guard("gk_device_open", [&] {
    if (out_device == nullptr)
      return fail(GK_ERROR_INVALID_ARGUMENT, "gk_device_open: out_device is NULL");
    *out_device = nullptr;
    if (gk_result r = gk::capi::require_initialized("gk_device_open"); r != GK_OK) return r;
    if (uri == nullptr) return fail(GK_ERROR_INVALID_ARGUMENT, "gk_device_open: uri is NULL");
    if (gk::service::is_auto_uri(uri)) return open_auto(out_device, uri);
    return open_uri(out_device, uri);
  });
}

GK_API gk_result gk_device_get_uri(const gk_device *device, char *buffer, uint32_t capacity,
                                   uint32_t *out_length) {
  return guard("gk_device_get_uri", [&] {
    if (gk_result r = check_device("gk_device_get_uri", device); r != GK_OK) return r;
    if (out_length == nullptr) {
      return fail(GK_ERROR_INVALID_ARGUMENT, "gk_device_get_uri: out_length is NULL");
    }
    if (capacity > 0 && buffer == nullptr) {
      return fail(GK_ERROR_INVALID_ARGUMENT, "gk_device_get_uri: buffer is NULL");
    }
    *out_length = static_cast<uint32_t>(device->uri.size());
    if (device->uri.size() >= capacity) {
      return failf(GK_ERROR_BUFFER_TOO_SMALL, "gk_device_get_uri: {} bytes needed, capacity {}",
                   device->uri.size() + 1, capacity);
    }
    std::memcpy(buffer, device->uri.c_str(), device->uri.size() + 1);
    return GK_OK;
  });
}

GK_API gk_result gk_device_close(gk_device *device) {
  return guard("gk_device_close", [&] {
    // Closing from the device's own callback would wait for that callback: refused, still open.
    if (device != nullptr && device->engine) device->engine->refuse_in_callback("closing");
    delete device;
    return GK_OK;
  });
}

GK_API gk_result gk_device_start(gk_device *device) {
  return guard("gk_device_start", [&] {
    if (gk::capi::is_service(device)) return gk::capi::svc::device_start(device);
    if (gk_result r = check_device("gk_device_start", device); r != GK_OK) return r;
    device->engine->start();
    return GK_OK;
  });
}

GK_API gk_result gk_device_stop(gk_device *device) {
  return guard("gk_device_stop", [&] {
    if (gk::capi::is_service(device)) return gk::capi::svc::device_stop(device);
    if (gk_result r = check_device("gk_device_stop", device); r != GK_OK) return r;
    device->engine->stop();
    return GK_OK;
  });
}

GK_API int32_t gk_device_has_side(const gk_device *device, gk_side side) {
  if (gk::capi::is_service(device)) return gk::capi::svc::device_has_side(device, side);
  if (device == nullptr || !device->engine) return 0;
  const std::int32_t bits = gk::capi::enum_bits(side);
  if (bits != GK_SIDE_LEFT && bits != GK_SIDE_RIGHT) return 0;
  return device->engine->link(side) != nullptr ? 1 : 0;
}

GK_API gk_result gk_device_get_glove_info(const gk_device *device, gk_side side,
                                          gk_glove_info *out_info) {
  return guard("gk_device_get_glove_info", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_get_glove_info(device, side, out_info);
    const char *fn = "gk_device_get_glove_info";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = check_out(fn, "out_info", out_info); r != GK_OK) return r;
    const gk::device::Link *link = nullptr;
    if (gk_result r = find_link(fn, device, side, link); r != GK_OK) return r;
    fill_out(out_info,
             [&](gk_glove_info &full) { gk::capi::glove_info_to_c(link->glove_info(), full); });
    return GK_OK;
  });
}

GK_API gk_result gk_device_get_latest_frame(const gk_device *device, gk_side side,
                                            gk_frame *out_frame) {
  return guard("gk_device_get_latest_frame", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_get_latest_frame(device, side, out_frame);
    const char *fn = "gk_device_get_latest_frame";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = check_out(fn, "out_frame", out_frame); r != GK_OK) return r;
    const gk::device::Link *link = nullptr;
    if (gk_result r = find_link(fn, device, side, link); r != GK_OK) return r;
    gk::device::Frame frame;
    if (fill_out(out_frame, [&](gk_frame &full) {
          const gk::util::Result r = link->latest(frame);
          if (!r) return gk::capi::to_gk_result(r.code());
          gk::capi::frame_to_c(frame, full);
          return GK_OK;
        }) != GK_OK) {
      return fail(GK_ERROR_TIMEOUT, "gk_device_get_latest_frame: no frame has arrived yet");
    }
    return GK_OK;
  });
}

GK_API gk_result gk_device_wait_frame(const gk_device *device, gk_side side, uint64_t after_index,
                                      int64_t timeout_ns, gk_frame *out_frame) {
  return guard("gk_device_wait_frame", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_wait_frame(device, side, after_index, timeout_ns, out_frame);
    const char *fn = "gk_device_wait_frame";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = check_out(fn, "out_frame", out_frame); r != GK_OK) return r;
    if (timeout_ns < 0) {
      return failf(GK_ERROR_INVALID_ARGUMENT, "{}: timeout_ns {} is negative", fn, timeout_ns);
    }
    const gk::device::Link *link = nullptr;
    if (gk_result r = find_link(fn, device, side, link); r != GK_OK) return r;
    gk::device::Frame frame;
    const gk_result r = fill_out(out_frame, [&](gk_frame &full) {
      const gk::util::Result got = link->wait(after_index, timeout_ns, frame);
      if (!got) return gk::capi::to_gk_result(got.code());
      gk::capi::frame_to_c(frame, full);
      return GK_OK;
    });
    if (r == GK_ERROR_TIMEOUT) return failf(r, "{}: no frame within {} ns", fn, timeout_ns);
    if (r == GK_ERROR_DISCONNECTED) return failf(r, "{}: the stream has ended", fn);
    return r;
  });
}

GK_API gk_result gk_device_set_frame_callback(gk_device *device, gk_frame_callback callback,
                                              void *payload) {
  return guard("gk_device_set_frame_callback", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_set_frame_callback(device, callback, payload);
    if (gk_result r = check_device("gk_device_set_frame_callback", device); r != GK_OK) return r;
    gk::device::FrameListener listener;
    if (callback != nullptr) {
      // The frame is made into a gk_frame for the callback only (capi/convert.cpp).
      listener = [device, callback, payload](const gk::device::Frame &frame) {
        gk_frame out{};
        gk::capi::frame_to_c(frame, out);
        callback(device, &out, payload);
      };
    }
    device->engine->set_frame_listener(std::move(listener));
    return GK_OK;
  });
}

GK_API gk_result gk_device_get_stats(const gk_device *device, gk_side side, gk_stats *out_stats) {
  return guard("gk_device_get_stats", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_get_stats(device, side, out_stats);
    const char *fn = "gk_device_get_stats";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = check_out(fn, "out_stats", out_stats); r != GK_OK) return r;
    const gk::device::Link *link = nullptr;
    if (gk_result r = find_link(fn, device, side, link); r != GK_OK) return r;
    fill_out(out_stats, [&](gk_stats &full) { gk::capi::stats_to_c(link->stats(), full); });
    return GK_OK;
  });
}

GK_API const char *gk_link_state_string(gk_link_state state) {
  switch (gk::capi::enum_bits(state)) {
    case GK_LINK_STATE_CONNECTED:
      return "GK_LINK_STATE_CONNECTED";
    case GK_LINK_STATE_STREAMING:
      return "GK_LINK_STATE_STREAMING";
    case GK_LINK_STATE_DISCONNECTED:
      return "GK_LINK_STATE_DISCONNECTED";
    case GK_LINK_STATE_RECONNECTING:
      return "GK_LINK_STATE_RECONNECTING";
    case GK_LINK_STATE_ENDED:
      return "GK_LINK_STATE_ENDED";
    case GK_LINK_STATE_WRONG_GLOVE:
      return "GK_LINK_STATE_WRONG_GLOVE";
    case GK_LINK_STATE_MAX_ENUM:
      break;
  }
  return "GK_LINK_STATE_UNRECOGNIZED";
}

GK_API gk_result gk_device_get_link_state(const gk_device *device, gk_side side,
                                          gk_link_state *out_state) {
  return guard("gk_device_get_link_state", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_get_link_state(device, side, out_state);
    const char *fn = "gk_device_get_link_state";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (out_state == nullptr) return failf(GK_ERROR_INVALID_ARGUMENT, "{}: out_state is NULL", fn);
    const gk::device::Link *link = nullptr;
    if (gk_result r = find_link(fn, device, side, link); r != GK_OK) return r;
    *out_state = link->link_state();
    return GK_OK;
  });
}

GK_API gk_result gk_device_set_link_callback(gk_device *device, gk_link_callback callback,
                                             void *payload) {
  return guard("gk_device_set_link_callback", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_set_link_callback(device, callback, payload);
    if (gk_result r = check_device("gk_device_set_link_callback", device); r != GK_OK) return r;
    device->engine->set_link_callback(callback, payload);
    return GK_OK;
  });
}

GK_API gk_result gk_device_record_start(gk_device *device, const char *path) {
  return guard("gk_device_record_start", [&] {
    if (gk::capi::is_service(device)) return gk::capi::svc::device_record_start(device, path);
    if (gk_result r = check_device("gk_device_record_start", device); r != GK_OK) return r;
    if (path == nullptr || *path == '\0') {
      return fail(GK_ERROR_INVALID_ARGUMENT, "gk_device_record_start: path is NULL or empty");
    }
    device->engine->record_start(path);
    return GK_OK;
  });
}

GK_API gk_result gk_device_record_stop(gk_device *device) {
  return guard("gk_device_record_stop", [&] {
    if (gk::capi::is_service(device)) return gk::capi::svc::device_record_stop(device);
    if (gk_result r = check_device("gk_device_record_stop", device); r != GK_OK) return r;
    device->engine->record_stop();
    return GK_OK;
  });
}

GK_API gk_result gk_device_push_samples(gk_device *device, gk_side side, int64_t device_time_us,
                                        const gk_unit_sample *units, uint32_t unit_count) {
  return guard("gk_device_push_samples", [&] {
    if (gk::capi::is_service(device))
      return gk::capi::svc::device_push_samples(device, side, device_time_us, units, unit_count);
    const char *fn = "gk_device_push_samples";
    if (gk_result r = check_device(fn, device); r != GK_OK) return r;
    if (gk_result r = gk::capi::check_side(fn, side); r != GK_OK) return r;
    if (units == nullptr) return failf(GK_ERROR_INVALID_ARGUMENT, "{}: units is NULL", fn);
    if (unit_count == 0 || unit_count > GK_UNITS_PER_SIDE) {
      return failf(GK_ERROR_INVALID_ARGUMENT, "{}: unit_count {} is not 1..{}", fn, unit_count,
                   GK_UNITS_PER_SIDE);
    }
    std::array<gk::device::FrameUnit, GK_UNITS_PER_SIDE> in;
    for (std::uint32_t u = 0; u < unit_count; ++u) in[u] = gk::capi::unit_from_c(units[u]);
    device->engine->push_samples(side, device_time_us, {in.data(), unit_count});
    return GK_OK;
  });
}

}  // extern "C"
