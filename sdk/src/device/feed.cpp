// SPDX-License-Identifier: Apache-2.0
// feed:// devices: no transport, no hello. The caller pushes each side's calibrated SI samples
// (gk_device_push_samples) and the engine runs them through the same per-frame pipeline as a
// glove's decoded frames (FramePipeline::feed, then Link::publish_frame in link_frames.cpp): one
// QEKF per unit, the pose tracker with its calibration run, the latest frame and pose, callbacks.
// Everything runs on the pushing thread before the push returns, so the result depends only on
// what was pushed (glovekit solve of a raw IMU CSV is reproducible byte for byte).
#include <fmt/format.h>

#include <cmath>
#include <cstdio>

#include "device/device.hpp"
#include "device/uri.hpp"
#include "skeleton/model.hpp"
#include "util/clock.hpp"
#include "util/error.hpp"
#include "util/log.hpp"

namespace gk::device {
namespace {

// Flags the engine sets from fusion; ignored on input, so a frame's units can be pushed again.
constexpr std::uint32_t kFeedOutputFlags =
    GK_UNIT_FLAG_ORIENTATION_VALID | GK_UNIT_FLAG_MAG_DISTURBED | GK_UNIT_FLAG_AT_REST;

constexpr long long kDefaultFeedRateHz = 100;
constexpr long long kMaxFeedRateHz = 10'000;  // fits gk_proto_device_info::sample_rate_hz

const char *feed_side_label(gk_side side) { return side == GK_SIDE_LEFT ? "left" : "right"; }

/// The first non-finite value of @p unit ("gyro_rad_s[1] = nan"), or "".
std::string non_finite(const FrameUnit &unit) {
  const struct {
    const char *name;
    const Eigen::Vector3d &v;
  } vectors[] = {
      {"accel_m_s2", unit.accel_m_s2}, {"gyro_rad_s", unit.gyro_rad_s}, {"mag_uT", unit.mag_uT}};
  for (const auto &vec : vectors) {
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(vec.v[a])) return fmt::format("{}[{}] = {}", vec.name, a, vec.v[a]);
    }
  }
  return {};
}

}  // namespace

bool is_feed_uri(const std::string &uri) { return uri.rfind("feed://", 0) == 0; }

std::unique_ptr<Device> Device::open_feed(const std::string &text, const EngineConfig &config) {
  std::string error;
  const auto uri = parse_uri(text, error);
  if (!uri) util::raise(util::Errc::invalid_argument, "{}", error);
  long long rate_hz = 0;
  if (!check_keys(*uri, {"side", "rate"}, error) ||
      !get_int(*uri, "rate", 1, kMaxFeedRateHz, kDefaultFeedRateHz, rate_hz, error)) {
    util::raise(util::Errc::invalid_argument, "feed://: {}", error);
  }
  if (!uri->path.empty()) {
    util::raise(util::Errc::invalid_argument,
                "feed:// takes no path ('{}'): feed://?side=left|right|both&rate=HZ", uri->path);
  }
  const std::string side = uri->get("side").value_or("both");
  std::vector<gk_side> sides;
  if (side == "left" || side == "both") sides.push_back(GK_SIDE_LEFT);
  if (side == "right" || side == "both") sides.push_back(GK_SIDE_RIGHT);
  if (sides.empty()) {
    util::raise(util::Errc::invalid_argument, "feed://: side={} is not left, right or both", side);
  }
  std::unique_ptr<Device> device(new Device(config));
  for (const gk_side s : sides) {
    device->links_.push_back(std::make_unique<Link>(static_cast<LinkEvents &>(*device),
                                                    device->poses_, device->links_.size(), s,
                                                    static_cast<std::uint32_t>(rate_hz), config));
    device->poses_.set_present(s, true);
  }
  util::log_info("{}: {} side(s) fed by the caller at {} Hz", text, sides.size(), rate_hz);
  return device;
}

Link::Link(LinkEvents &events, PoseTracker &poses, std::size_t index, gk_side side,
           std::uint32_t rate_hz, const EngineConfig &config)
    : events_(events),
      poses_(poses),
      config_(config),
      index_(index),
      description_(fmt::format("feed://?side={}", feed_side_label(side))),
      answers_commands_(false),
      device_paced_(false),
      pipeline_(poses, description_, config_),
      feed_(std::make_unique<Feed>()) {
  gk_proto_decoder_init(&decoder_);  // never fed: its statistics stay 0
  side_ = side;
  // What gk_device_get_glove_info reports: no firmware, hardware or wire protocol, and no ranges
  // (samples arrive in SI units with the caller's saturation flags).
  info_ = gk_proto_device_info{};
  info_.side = side == GK_SIDE_LEFT ? GK_PROTO_SIDE_LEFT : GK_PROTO_SIDE_RIGHT;
  std::snprintf(info_.serial, sizeof info_.serial, "%s", "feed");
  info_.unit_count = GK_UNITS_PER_SIDE;
  info_.sample_rate_hz = static_cast<std::uint16_t>(rate_hz);
  info_.max_sample_rate_hz = info_.sample_rate_hz;
  have_info_ = true;
  pipeline_.configure_feed(side, rate_hz);
}

std::string Link::describe() const { return description_; }

void Link::start_feed() {
  {
    std::lock_guard feed_lock(feed_->mutex);
    feed_->started = true;
  }
  {
    std::lock_guard lock(mutex_);
    ended_ = false;
  }
  poses_.set_streaming(side_, true);
}

void Link::stop_feed() {
  {
    std::lock_guard feed_lock(feed_->mutex);  // waits for a push in progress
    if (!feed_->started) return;
    feed_->started = false;
  }
  {
    std::lock_guard lock(mutex_);
    ended_ = true;
  }
  published_.notify_all();
  poses_.set_streaming(side_, false);
}

void Link::push(std::int64_t device_time_us, std::span<const FrameUnit> units) {
  std::lock_guard feed_lock(feed_->mutex);
  const char *side = feed_side_label(side_);
  if (!feed_->started) {
    util::raise(util::Errc::bad_state, "the device is not started (gk_device_start)");
  }
  // Everything is checked before anything changes: a refused frame leaves no trace.
  if (device_time_us < 0) {
    util::raise(util::Errc::invalid_argument, "{} side: device_time_us {} is negative", side,
                device_time_us);
  }
  if (device_time_us > kMaxDeviceTimeUs) {
    // Its nanoseconds would overflow the host time it maps to (t_ns below, the clock mapping).
    util::raise(util::Errc::invalid_argument,
                "{} side: device_time_us {} is past the largest device time, {} us (2^60 ns, "
                "36.5 years); frame skipped",
                side, device_time_us, kMaxDeviceTimeUs);
  }
  if (device_time_us <= pipeline_.last_device_time_us()) {
    util::raise(util::Errc::invalid_argument,
                "{} side: device_time_us {} is not after the previous frame's {} (time must "
                "increase); frame skipped",
                side, device_time_us, pipeline_.last_device_time_us());
  }
  for (std::size_t seg = 0; seg < units.size(); ++seg) {
    const FrameUnit &in = units[seg];
    const std::string_view unit = skeleton::segment_name(static_cast<skeleton::Segment>(seg));
    if (const std::uint32_t unknown = in.flags & ~(kFeedInputFlags | kFeedOutputFlags)) {
      util::raise(util::Errc::invalid_argument,
                  "{} side, unit {} ({}), device_time_us {}: unknown flag bits 0x{:x}; frame "
                  "skipped",
                  side, unit, seg, device_time_us, unknown);
    }
    if (in.flags & GK_UNIT_FLAG_MISSING) continue;  // its values are not used
    if (const std::string bad = non_finite(in); !bad.empty()) {
      util::raise(util::Errc::invalid_argument,
                  "{} side, unit {} ({}), device_time_us {}: {} is not finite; frame skipped", side,
                  unit, seg, device_time_us, bad);
    }
  }

  // The device clock maps linearly onto the host clock from the first frame: t_ns keeps the
  // pushed spacing whatever the pace of the calls (the solver's filters step on it).
  const std::int64_t received_ns = util::now_ns();
  if (feed_->t0_device_us < 0) {
    feed_->t0_device_us = device_time_us;
    feed_->t0_host_ns = received_ns;
  }
  const std::int64_t t_ns = feed_->t0_host_ns + (device_time_us - feed_->t0_device_us) * 1000;
  const auto sequence = static_cast<std::uint32_t>(frames_ + 1);
  const std::uint64_t index = take_handoff(received_ns);
  pipeline_.feed(device_time_us, units, sequence, index, t_ns, received_ns);
  publish_frame();
  std::lock_guard lock(mutex_);
  update_stats_locked(received_ns);
}

void Device::push_samples(gk_side side, std::int64_t device_time_us,
                          std::span<const FrameUnit> units) {
  refuse_in_callback("a push");
  if (!is_feed()) {
    util::raise(util::Errc::bad_state,
                "{} is not a feed:// device (its samples come from its gloves; open "
                "feed://?side=left|right|both to push samples)",
                links_.empty() ? std::string("the device") : links_.front()->describe());
  }
  Link *l = link(side);
  if (l == nullptr) {
    util::raise(util::Errc::not_found, "the feed has no {} side (feed://?side={} or side=both)",
                feed_side_label(side), feed_side_label(side));
  }
  l->push(device_time_us, units);
}

}  // namespace gk::device
