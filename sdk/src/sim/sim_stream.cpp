// SPDX-License-Identifier: Apache-2.0
#include "sim/sim_stream.hpp"

#include "util/log.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cstring>
#include <stdexcept>

namespace gk::sim {

using skeleton::Side;
using transport::IoResult;
using transport::IoStatus;

namespace {

// The wearer's tasks are the cues of CMD_CALIB_CUE, value for value.
static_assert(static_cast<int>(WearerTask::FollowMotion) == GK_PROTO_CUE_NONE &&
              static_cast<int>(WearerTask::SensorSweep) == GK_PROTO_CUE_SENSOR_SWEEP &&
              static_cast<int>(WearerTask::KeepStill) == GK_PROTO_CUE_KEEP_STILL &&
              static_cast<int>(WearerTask::NPose) == GK_PROTO_CUE_N_POSE &&
              static_cast<int>(WearerTask::ForwardPose) == GK_PROTO_CUE_FORWARD_POSE &&
              GK_PROTO_CUE_LAST == GK_PROTO_CUE_FORWARD_POSE);

// Room for replies and frames not yet read: far more than one frame plus the replies to a burst
// of commands; reserved once so that the per-frame path never allocates.
constexpr std::size_t kPendingCapacity = 64 * 1024;

std::string describe_config(const SimConfig &c, Side side) {
  return fmt::format("sim://?side={}&seed={}&motion={}&rate={}", skeleton::side_name(side), c.seed,
                     motion_name(c.motion), c.rate_hz);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// SimStream

SimLockstep::SimLockstep(std::size_t gloves) : made_(gloves, 0), taking_part_(gloves, true) {}

bool SimLockstep::wait_turn(std::size_t g, std::uint64_t k,
                            std::chrono::steady_clock::time_point deadline) {
  std::unique_lock lock(mutex_);
  const auto ready = [&] {
    for (std::size_t h = 0; h < made_.size(); ++h) {
      if (h != g && taking_part_[h] && made_[h] < k) return false;
    }
    return true;
  };
  return changed_.wait_until(lock, deadline, ready);
}

void SimLockstep::made(std::size_t g, std::uint64_t count) {
  {
    std::lock_guard lock(mutex_);
    made_[g] = count;
  }
  changed_.notify_all();
}

void SimLockstep::set_taking_part(std::size_t g, bool taking_part) {
  {
    std::lock_guard lock(mutex_);
    taking_part_[g] = taking_part;
  }
  changed_.notify_all();
}

SimStream::SimStream(const SimConfig &config, Side side) : SimStream(config, side, nullptr, 0) {}

SimStream::SimStream(const SimConfig &config, Side side, std::shared_ptr<SimLockstep> lockstep,
                     std::size_t index)
    : side_(side),
      realtime_(config.realtime),
      max_frames_(config.max_frames),
      lockstep_(std::move(lockstep)),
      lockstep_index_(index),
      description_(describe_config(config, side)),
      on_frame_(config.on_frame),
      glove_(config, side),
      frame_(std::make_unique<SideFrame>()) {
  pending_.reserve(kPendingCapacity);
  replies_.resize(kPendingCapacity);
  // The glove's flash got its factory calibration when glove_ was built (about 0.2 s per glove,
  // ten times that under the sanitizers): before the open time, as the frames are due from the
  // link's coming up, not from the flash's making.
  open_time_ = Clock::now();
  open_device_us_ = glove_.next_frame_device_us();
  // The firmware announces itself when the link comes up.
  std::array<std::uint8_t, kMaxFrameBytes> hello{};
  const std::size_t n = glove_.encode_device_info(0, hello);
  append(std::span<const std::uint8_t>(hello.data(), n));
}

std::uint64_t SimStream::device_now_us(Clock::time_point now) const {
  if (!realtime_) return glove_.next_frame_device_us();
  const double elapsed_us = std::chrono::duration<double, std::micro>(now - open_time_).count() *
                            (1.0 + glove_.sim().clock_drift_ppm() * 1e-6);
  return open_device_us_ + static_cast<std::uint64_t>(std::max(0.0, elapsed_us));
}

SimStream::Clock::time_point SimStream::host_time_of(std::uint64_t device_us) const {
  const double rel_us = static_cast<double>(device_us - open_device_us_) /
                        (1.0 + glove_.sim().clock_drift_ppm() * 1e-6);
  return open_time_ + std::chrono::duration_cast<Clock::duration>(
                          std::chrono::duration<double, std::micro>(rel_us));
}

void SimStream::append(std::span<const std::uint8_t> bytes) {
  if (pending_pos_ == pending_.size()) {
    pending_.clear();
    pending_pos_ = 0;
  } else if (pending_.size() + bytes.size() > kPendingCapacity && pending_pos_ > 0) {
    pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(pending_pos_));
    pending_pos_ = 0;  // the read bytes make room (no reallocation: the capacity stays)
  }
  if (pending_.size() + bytes.size() > kPendingCapacity) {
    // The host sends commands but never reads: a real controller's transmit queue overflows too.
    if (replies_dropped_++ == 0) {
      util::log_warning("{}: host commands but does not read; dropping device bytes", description_);
    }
    return;
  }
  pending_.insert(pending_.end(), bytes.begin(), bytes.end());
}

IoResult SimStream::read(std::span<std::uint8_t> buffer, std::chrono::nanoseconds timeout) {
  std::unique_lock lock(mutex_);
  const Clock::time_point deadline = Clock::now() + timeout;
  for (;;) {
    if (closed_) return {IoStatus::Closed, 0};
    if (pending_pos_ < pending_.size()) {
      const std::size_t n = std::min(buffer.size(), pending_.size() - pending_pos_);
      std::memcpy(buffer.data(), pending_.data() + pending_pos_, n);
      pending_pos_ += n;
      return {IoStatus::Ok, n};
    }
    const Clock::time_point now = Clock::now();
    if (max_frames_ != 0 && frames_sent_ >= max_frames_) {
      if (lockstep_) lockstep_->set_taking_part(lockstep_index_, false);
      return {IoStatus::EndOfStream, 0};
    }
    if (glove_.streaming() && lockstep_) {
      // Not under our lock: commands written meanwhile (CMD_STOP) must not wait for the turn.
      lock.unlock();
      const bool turn = lockstep_->wait_turn(lockstep_index_, frames_sent_, deadline);
      lock.lock();
      if (!turn) return {IoStatus::Timeout, 0};
      if (closed_ || !glove_.streaming()) continue;
    }
    if (glove_.streaming()) {
      const Clock::time_point due = realtime_ ? host_time_of(glove_.next_frame_device_us()) : now;
      if (due <= now) {
        std::array<std::uint8_t, kMaxFrameBytes> bytes;
        const std::size_t n = glove_.encode_next_frame(*frame_, bytes);
        append(std::span<const std::uint8_t>(bytes.data(), n));
        ++frames_sent_;
        if (lockstep_) lockstep_->made(lockstep_index_, frames_sent_);
        if (on_frame_) {
          // frame_ is written only here, on the reading thread; writers may run meanwhile.
          lock.unlock();
          on_frame_(*frame_);
          lock.lock();
        }
        continue;
      }
      if (now >= deadline) return {IoStatus::Timeout, 0};
      cv_.wait_until(lock, std::min(due, deadline));
      continue;
    }
    if (now >= deadline) return {IoStatus::Timeout, 0};
    cv_.wait_until(lock, deadline);
  }
}

IoResult SimStream::write(std::span<const std::uint8_t> bytes) {
  std::lock_guard lock(mutex_);
  if (closed_) return {IoStatus::Closed, 0};
  // The firmware's transmit queue is what is left of the pending bytes' room: replies that do
  // not fit are dropped by the firmware (counted, the host retries), as on a real controller.
  const std::size_t unread = pending_.size() - pending_pos_;
  const std::size_t room = kPendingCapacity > unread ? kPendingCapacity - unread : 0;
  const std::size_t n = glove_.receive(bytes, device_now_us(Clock::now()),
                                       std::span<std::uint8_t>(replies_.data(), room));
  if (n > 0) append(std::span<const std::uint8_t>(replies_.data(), n));
  // A stopped glove holds nobody back; a started one (again) takes part from its own count.
  if (lockstep_) lockstep_->set_taking_part(lockstep_index_, glove_.streaming() || !started_once_);
  if (glove_.streaming()) started_once_ = true;
  cv_.notify_all();
  return {IoStatus::Ok, bytes.size()};
}

void SimStream::close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  cv_.notify_all();
  if (lockstep_) lockstep_->set_taking_part(lockstep_index_, false);
}

std::string SimStream::describe() const { return description_; }

std::uint64_t SimStream::frames_sent() const {
  std::lock_guard lock(mutex_);
  return frames_sent_;
}

WearerTask SimStream::wearer_task() const {
  std::lock_guard lock(mutex_);
  return glove_.sim().wearer().task();
}

std::uint64_t SimStream::rx_bad_frames() const {
  std::lock_guard lock(mutex_);
  return glove_.rx_bad_frames();
}

std::vector<std::unique_ptr<SimStream>> make_sim_streams(const SimConfig &config) {
  if (auto e = validate(config)) throw std::invalid_argument(*e);
  std::vector<std::unique_ptr<SimStream>> streams;
  std::shared_ptr<SimLockstep> lockstep;
  if (!config.realtime && config.sides == SideSelection::Both) {
    lockstep = std::make_shared<SimLockstep>(2);
  }
  if (config.sides != SideSelection::Right) {
    streams.push_back(std::make_unique<SimStream>(config, Side::Left, lockstep, 0));
  }
  if (config.sides != SideSelection::Left) {
    streams.push_back(std::make_unique<SimStream>(config, Side::Right, lockstep, streams.size()));
  }
  return streams;
}

namespace {

template <typename T>
T parse_number(std::string_view key, std::string_view value) {
  T out{};
  const char *end = value.data() + value.size();
  const auto [ptr, ec] = std::from_chars(value.data(), end, out);
  if (ec != std::errc() || ptr != end || value.empty()) {
    throw std::invalid_argument(
        fmt::format("sim URI: '{}' is not a valid number for '{}'", value, key));
  }
  return out;
}

bool parse_flag(std::string_view key, std::string_view value) {
  if (value == "1" || value == "true" || value == "on") return true;
  if (value == "0" || value == "false" || value == "off") return false;
  throw std::invalid_argument(fmt::format("sim URI: '{}' must be 0 or 1, got '{}'", key, value));
}

}  // namespace

SimConfig parse_sim_uri(std::string_view uri) {
  constexpr std::string_view kScheme = "sim://";
  if (uri.substr(0, kScheme.size()) != kScheme) {
    throw std::invalid_argument(fmt::format("sim URI must start with 'sim://', got '{}'", uri));
  }
  std::string_view rest = uri.substr(kScheme.size());
  if (!rest.empty() && rest.front() == '/') rest.remove_prefix(1);
  if (!rest.empty() && rest.front() != '?') {
    throw std::invalid_argument(
        fmt::format("sim URI: unexpected path '{}' (use sim://?key=value)", rest));
  }
  if (!rest.empty()) rest.remove_prefix(1);
  SimConfig c;
  bool gyro_offset_given = false;
  while (!rest.empty()) {
    const std::size_t amp = rest.find('&');
    const std::string_view item = rest.substr(0, amp);
    rest = amp == std::string_view::npos ? std::string_view{} : rest.substr(amp + 1);
    if (item.empty()) continue;
    const std::size_t eq = item.find('=');
    if (eq == std::string_view::npos) {
      throw std::invalid_argument(fmt::format("sim URI: '{}' is not key=value", item));
    }
    const std::string_view key = item.substr(0, eq);
    const std::string_view value = item.substr(eq + 1);
    if (key == "seed") {
      c.seed = parse_number<std::uint64_t>(key, value);
    } else if (key == "motion") {
      const auto kind = motion_from_name(value);
      if (!kind) {
        std::string names;
        for (std::string_view n : motion_names())
          names += fmt::format("{}{}", names.empty() ? "" : ", ", n);
        throw std::invalid_argument(
            fmt::format("sim URI: unknown motion '{}' (one of {})", value, names));
      }
      c.motion = *kind;
    } else if (key == "rate") {
      const auto rate = parse_number<unsigned>(key, value);
      if (rate < kMinRateHz || rate > kMaxRateHz) {
        throw std::invalid_argument(
            fmt::format("sim URI: rate must be {}..{} Hz, got {}", kMinRateHz, kMaxRateHz, value));
      }
      c.rate_hz = static_cast<std::uint16_t>(rate);
    } else if (key == "side") {
      if (value == "left") {
        c.sides = SideSelection::Left;
      } else if (value == "right") {
        c.sides = SideSelection::Right;
      } else if (value == "both") {
        c.sides = SideSelection::Both;
      } else {
        throw std::invalid_argument(
            fmt::format("sim URI: side must be left, right or both, got '{}'", value));
      }
    } else if (key == "realtime") {
      c.realtime = parse_flag(key, value);
    } else if (key == "autostart") {
      c.autostart = parse_flag(key, value);
    } else if (key == "mode") {
      if (value == "raw") {
        c.mode = GK_PROTO_MODE_RAW;
      } else if (value == "compact") {
        c.mode = GK_PROTO_MODE_COMPACT;
      } else {
        throw std::invalid_argument(
            fmt::format("sim URI: mode must be raw or compact, got '{}'", value));
      }
    } else if (key == "errors") {
      c.imu.sensor_errors = c.imu.mounting_errors = parse_flag(key, value);
    } else if (key == "gyro_offset") {
      // Half-width of each unit's seeded gyro zero-rate offset per axis, deg/s (sim/imu.hpp).
      c.imu.error_sizes.gyro_bias_dps = parse_number<double>(key, value);
      gyro_offset_given = true;
      if (!(c.imu.error_sizes.gyro_bias_dps >= 0.0 && c.imu.error_sizes.gyro_bias_dps <= 50.0)) {
        throw std::invalid_argument(
            fmt::format("sim URI: gyro_offset must be 0..50 deg/s, got {}", value));
      }
    } else if (key == "noise") {
      c.imu.noise_enabled = parse_flag(key, value);
    } else if (key == "magnet") {
      c.environment.magnet.enabled = parse_flag(key, value);
    } else if (key == "wearer") {
      c.wearer_follows_cues = parse_flag(key, value);
    } else if (key == "factory") {
      c.factory_calibration = parse_flag(key, value);
    } else if (key == "frames") {
      c.max_frames = parse_number<std::uint64_t>(key, value);
    } else if (key == "duration") {
      c.motion_duration_s = parse_number<double>(key, value);
    } else if (key == "heading") {
      c.environment.heading_deg = parse_number<double>(key, value);
    } else if (key == "missing") {
      // Comma-separated segment names: those units do not answer.
      std::string_view names = value;
      while (!names.empty()) {
        const std::size_t comma = names.find(',');
        const std::string_view name = names.substr(0, comma);
        names = comma == std::string_view::npos ? std::string_view{} : names.substr(comma + 1);
        const auto seg = skeleton::segment_from_name(name);
        if (!seg) {
          throw std::invalid_argument(fmt::format(
              "sim URI: missing: '{}' is not a segment name (upper_arm .. little_distal)", name));
        }
        c.missing_units_mask |= 1u << static_cast<unsigned>(*seg);
      }
    } else {
      throw std::invalid_argument(
          fmt::format("sim URI: unknown key '{}' (known: seed, motion, rate, side, realtime, "
                      "autostart, mode, errors, gyro_offset, "
                      "noise, magnet, duration, heading, missing, frames, factory, wearer)",
                      key));
    }
  }
  if (gyro_offset_given && !c.imu.sensor_errors) {
    // errors=0&gyro_offset=D: error-free sensors but for the gyro offset (what the engine's
    // online gyro bias leaves, measured alone).
    c.imu.error_sizes = ErrorSizes::only_gyro_offset(c.imu.error_sizes.gyro_bias_dps);
    c.imu.sensor_errors = true;
  }
  if (auto e = validate(c)) throw std::invalid_argument(fmt::format("sim URI: {}", *e));
  return c;
}

}  // namespace gk::sim
