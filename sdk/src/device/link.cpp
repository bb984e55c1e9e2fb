// SPDX-License-Identifier: Apache-2.0
// The link: one glove's byte stream, its stream thread, the hello, reconnection and host commands
// (docs/transports.md). The decoded packets and the frame hand-off are link_frames.cpp.
#include "device/link.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string_view>

#include "device/device_copy.hpp"
#include "device/link_detail.hpp"
#include "protocol/gk_calib_blob.h"
#include "protocol/gk_sensor_units.h"
#include "skeleton/model.hpp"
#include "util/error.hpp"
#include "util/log.hpp"
#include "util/version.hpp"

namespace gk::device {
using namespace detail;  // device/link_detail.hpp

namespace {

constexpr std::int64_t kReadTimeoutNs = 20'000'000;  // how often a stream thread checks stop_

}  // namespace

Link::Link(LinkEvents &events, PoseTracker &poses, std::size_t index,
           std::unique_ptr<transport::ByteStream> stream, StreamOpener reopen,
           const EngineConfig &config)
    : events_(events),
      poses_(poses),
      config_(config),
      index_(index),
      stream_(std::move(stream)),
      reopen_(std::move(reopen)),
      description_(stream_->describe()),
      answers_commands_(stream_->answers_commands()),
      device_paced_(stream_->device_paced()),
      pipeline_(poses, description_, config_) {
  gk_proto_decoder_init(&decoder_);
}

Link::~Link() {
  stop();
  if (stream_) stream_->close();  // a feed:// link has none
}

void Link::send_command(gk_proto_packet_type type) {
  gk_proto_packet packet{};
  packet.type = type;
  send_packet(packet);
}

void Link::send_packet(gk_proto_packet &packet) {
  const gk_proto_packet_type type = packet.type;
  set_command_token(packet, take_token());
  std::uint8_t frame[GK_PROTO_MAX_FRAME_BYTES];
  std::size_t len = 0;
  const gk_proto_result r = gk_proto_encode(frame, sizeof frame, &len, &packet);
  if (r != GK_PROTO_OK) {
    util::raise(util::Errc::unknown, "cannot encode {}: {}", gk_proto_packet_type_string(type),
                gk_proto_result_string(r));
  }
  bool failed = false;
  std::string why;
  {
    // The failed write's message is taken in the same hold of write_mutex_ as the write: the
    // stream thread may swap stream_ for a reopened one as soon as the lock is released, and
    // another thread's next write would overwrite the stream's last error (link.hpp).
    std::lock_guard write_lock(write_mutex_);
    const transport::IoResult w = stream_->write({frame, len});
    failed = w.status != transport::IoStatus::Ok;
    if (failed) {
      why = w.status == transport::IoStatus::Closed ? "the stream is closed"
                                                    : stream_->error_message();
    }
  }
  if (failed) {
    util::raise(util::Errc::io, "{}: cannot send {}: {}", description_,
                gk_proto_packet_type_string(type), why);
  }
}

void Link::handshake() {
  send_command(GK_PROTO_PKT_CMD_GET_INFO);
  std::uint8_t buffer[4096];
  const std::int64_t deadline = util::now_ns() + kHelloTimeoutNs;
  int foreign_major = -1;  // the version byte of frames of another protocol major, if any came
  while (!have_info_) {
    const std::int64_t left = deadline - util::now_ns();
    if (left <= 0) {
      if (foreign_major >= 0) {
        util::raise(util::Errc::version_mismatch,
                    "{}: no device info this library can read within {} ms: {}", description_,
                    kHelloTimeoutNs / 1'000'000,
                    protocol_mismatch(static_cast<unsigned>(foreign_major), -1));
      }
      util::raise(util::Errc::timeout, "{}: no device info within {} ms (is it a GloveKit glove?)",
                  description_, kHelloTimeoutNs / 1'000'000);
    }
    const transport::IoResult r =
        stream_->read(buffer, std::chrono::nanoseconds(std::min(left, kReadTimeoutNs)));
    if (r.status == transport::IoStatus::Ok) {
      // Only the hello matters here; samples before it cannot be converted and are dropped.
      const std::uint8_t *p = buffer;
      std::size_t n = r.bytes;
      while (!have_info_ && gk_proto_decoder_next(&decoder_, &p, &n, &packet_)) {
        if (foreign_major_hello(packet_)) {
          util::raise(util::Errc::version_mismatch, "{}: {}", description_,
                      protocol_mismatch(packet_.body.unknown.version, -1));
        }
        if (packet_.type == GK_PROTO_PKT_UNKNOWN &&
            packet_.body.unknown.version != GK_PROTO_VERSION_MAJOR) {
          foreign_major = packet_.body.unknown.version;
        }
        if (packet_.type != GK_PROTO_PKT_DEVICE_INFO) continue;
        if (const std::string why = unusable_hello(packet_.body.device_info); !why.empty()) {
          util::raise(packet_.body.device_info.protocol_major != GK_PROTO_VERSION_MAJOR
                          ? util::Errc::version_mismatch
                          : util::Errc::protocol,
                      "{}: {}", description_, why);
        }
        on_info(packet_.body.device_info);
      }
      if (!have_info_ && decoder_.last_malformed_type == GK_PROTO_PKT_DEVICE_INFO) {
        // A hello with a valid CRC that the decoder refused: the glove answered, and waiting
        // for the timeout would only end in "no device info" (is it a glove?) without a reason.
        util::raise(
            util::Errc::protocol,
            "{}: the glove's DEVICE_INFO is malformed ({}: {}): its fields are not what "
            "docs/protocol.md allows (side 0 or 1, at most 18 units, segments 0..17, "
            "a printable serial number, the whole 1.2 extension), so the glove is not "
            "used (is its firmware a GloveKit one?)",
            description_,
            gk_proto_result_string(static_cast<gk_proto_result>(decoder_.last_malformed_result)),
            decoder_.last_malformed_result == GK_PROTO_ERR_TRUNCATED
                ? "the packet ends inside its fields"
                : "a field out of range");
      }
      if (have_info_ && n > 0) process({p, n}, util::now_ns());
      if (foreign_hello_seen_) {
        // Two gloves on one port while it was being opened (a stale hello of the glove that was
        // there before, then another's): which one is meant cannot be told.
        util::raise(util::Errc::protocol, "{} (while the port was being opened; open it again)",
                    foreign_why_);
      }
    } else if (r.status != transport::IoStatus::Timeout) {
      const std::string why = r.status == transport::IoStatus::EndOfStream
                                  ? "the stream ended before the device info"
                                  : stream_->error_message();
      util::raise(util::Errc::protocol, "{}: {}", description_, why);
    }
  }
}

void Link::set_mode(gk_proto_mode mode) {
  const char *name = mode == GK_PROTO_MODE_COMPACT ? "compact" : "raw";
  gk_proto_packet request{};
  request.type = GK_PROTO_PKT_CMD_SET_MODE;
  request.body.set_mode.mode = static_cast<std::uint8_t>(mode);
  gk_proto_packet reply{};
  std::string why;
  switch (command(request, kHelloTimeoutNs, reply, why)) {
    case CommandOutcome::Replied:
      break;
    case CommandOutcome::Timeout:
      util::raise(util::Errc::timeout, "{} (asking for {} mode)", why, name);
    case CommandOutcome::Failed:
      util::raise(util::Errc::io, "{} (asking for {} mode)", why, name);
  }
  if (reply.type == GK_PROTO_PKT_NACK) {
    const gk_proto_device_info in = info();
    if (reply.body.nack.reason == GK_PROTO_NACK_UNSUPPORTED) {
      util::raise(util::Errc::version_mismatch,
                  "{}: glove {} (firmware {}.{}.{}) does not support {} mode (NACK UNSUPPORTED: "
                  "its firmware has no on-device fusion); update its firmware, or open it "
                  "without mode=compact",
                  description_, in.serial, in.firmware_major, in.firmware_minor, in.firmware_patch,
                  name);
    }
    util::raise(util::Errc::protocol, "{}: glove {} refused {} mode (NACK {})", description_,
                in.serial, name, nack_reason_text(reply.body.nack.reason));
  }
  if (reply.type != GK_PROTO_PKT_ACK) {
    util::raise(util::Errc::protocol, "{}: {} in reply to CMD_SET_MODE, where an ACK was expected",
                description_, gk_proto_packet_type_string(reply.type));
  }
  requested_mode_ = mode;
  compact_.store(mode == GK_PROTO_MODE_COMPACT, std::memory_order_release);
  {
    // The hello a recording keeps (hello_frame) then says which frames follow it.
    std::lock_guard lock(mutex_);
    info_.mode = static_cast<std::uint8_t>(mode);
  }
  util::log_info("{}: {} mode", description_, name);
}

std::string Link::unusable_hello(const gk_proto_device_info &hello) const {
  if (hello.protocol_major != GK_PROTO_VERSION_MAJOR) {
    return protocol_mismatch(hello.protocol_major, hello.protocol_minor);
  }
  if (hello.serial[0] == '\0' && answers_commands_) {
    // The serial number is the glove's identity: its calibration file and its own copy are
    // keyed by it, and a glove that comes back is recognised by it. Shared by every glove
    // without one, it would give one glove's calibration to another and take any such glove
    // for the one that left. A recording of such a glove still replays (nothing is kept or
    // reconnected there).
    return fmt::format(
        "the {} glove reports no serial number (DEVICE_INFO serial is empty); GloveKit tells "
        "gloves apart by it (their calibration, their reconnection), so a glove without one is "
        "not used: give its firmware a serial number",
        wire_side_name(hello.side));
  }
  if (const std::string why = hello_sensor_problem(hello); !why.empty()) {
    return fmt::format(
        "the {} glove's DEVICE_INFO {}: its samples cannot be converted as docs/protocol.md "
        "defines them, so the glove is not used (is its firmware a GloveKit one?)",
        wire_side_name(hello.side), why);
  }
  return {};
}

std::string Link::foreign_hello(const gk_proto_device_info &hello) const {
  // The identity is the first hello's, kept in info_ (replaced only by the same glove's).
  if (const std::string why = unusable_hello(hello); !why.empty()) {
    return fmt::format("{}: a hello that cannot be used arrived where glove {} was: {}",
                       description_, glove_name(info_), why);
  }
  if (std::strncmp(hello.serial, info_.serial, sizeof info_.serial) == 0 &&
      hello.side == info_.side) {
    return {};
  }
  return fmt::format(
      "{}: another glove said hello (glove {}) where glove {} was; its data is not used, "
      "waiting for {}",
      description_, glove_name(hello), glove_name(info_), glove_name(info_));
}

void Link::restart_rebooted() {
  restarted_since_frame_ = true;
  util::log_warning("{}: glove {} rebooted while streaming; starting it again", description_,
                    glove_name(info_));
  // As after a reconnection: the glove's clock and sequence restarted, the filters start afresh.
  try {
    restart_stream();
  } catch (const util::Error &e) {
    // The stream's next read reports the loss, or the data timeout a glove that stays silent.
    util::log_warning("{}", e.what());
  }
}

void Link::restart_stream() {
  sent_cue_ = GK_PROTO_CUE_NONE;  // the glove restarted without a cue: the next frame resends it
  pipeline_.restart();
  if (requested_mode_ != GK_PROTO_MODE_RAW) {
    // The glove came back in raw mode (it booted): the mode first, then START. Its ACK is not
    // waited for (this is the stream thread); a NACK is logged by handle().
    gk_proto_packet mode{};
    mode.type = GK_PROTO_PKT_CMD_SET_MODE;
    mode.body.set_mode.mode = static_cast<std::uint8_t>(requested_mode_);
    send_packet(mode);
  }
  send_command(GK_PROTO_PKT_CMD_START);
}

bool Link::command_waiting() {
  std::lock_guard lock(replies_.mutex);
  return replies_.awaited_token != 0;
}

void Link::run() {
  std::uint8_t buffer[4096];
  while (!stop_.load(std::memory_order_relaxed)) {
    if (foreign_hello_seen_) {
      // Another glove's hello came with the bytes processed last (a reconnection's rest, or
      // before start()): its data is not used; reopened as after a loss, where a reopen exists.
      foreign_hello_seen_ = false;
      go_down(GK_LINK_STATE_WRONG_GLOVE, foreign_why_, false, util::now_ns());
      if (!reopen_) break;
      continue;
    }
    if (down_) {
      if (!reconnect()) break;
      continue;
    }
    const std::int64_t read_from_ns = util::now_ns();
    const transport::IoResult r = stream_->read(buffer, std::chrono::nanoseconds(kReadTimeoutNs));
    std::int64_t received_ns = util::now_ns();
    // Only time spent waiting for bytes is silence of the glove: not the time this thread spent
    // in a slow frame callback, while the glove's bytes queued up in the port.
    silent_ns_ += received_ns - read_from_ns;
    if (r.status == transport::IoStatus::Ok) {
      // A recording replayed as fast as it runs gives the times the bytes arrived at live: the
      // clock mapping (frame t_ns, the solver's time steps) is then the live run's.
      if (const std::optional<std::int64_t> arrival = stream_->arrival_host_ns()) {
        received_ns = *arrival;
      }
      const std::span<const std::uint8_t> bytes(buffer, r.bytes);
      events_.link_bytes(index_, received_ns, bytes);
      process(bytes, received_ns);  // a frame in it sets silent_ns_ back to 0
    } else if (r.status == transport::IoStatus::Timeout) {
      std::lock_guard lock(mutex_);
      update_stats_locked(received_ns);
    }
    if (r.status == transport::IoStatus::Ok || r.status == transport::IoStatus::Timeout) {
      if (device_paced_ && silent_ns_ >= data_timeout_ns_ && !foreign_hello_seen_) {
        if (command_waiting()) {
          // A glove may send no frame while it works on a command (a flash erase for the
          // calibration copy takes 1 to 4 s); the command has its own timeout.
          silent_ns_ = 0;
          continue;
        }
        const gk_proto_device_info in = info();
        go_down(GK_LINK_STATE_DISCONNECTED,
                fmt::format("{}: no frame for {} ms while streaming: the glove fell silent (data "
                            "timeout: {} frame periods at {} Hz, at least {} ms){}",
                            description_, silent_ns_ / 1'000'000, kDataTimeoutPeriods,
                            in.sample_rate_hz, kDataTimeoutFloorNs / 1'000'000,
                            reopen_ ? "; reopening it" : ""),
                true, received_ns);
        if (!reopen_) break;
      }
      continue;
    }
    if (r.status == transport::IoStatus::EndOfStream) {
      // The end of a recording or of a finite simulated session: over, not lost. The state
      // changes with ended_, under its lock: a waiter woken with Errc::disconnected finds it
      // ENDED, and the link callback (after) finds wait() answering so.
      bool changed = false;
      {
        std::lock_guard lock(mutex_);
        gk_proto_decoder_finish(&decoder_);
        update_stats_locked(received_ns);
        ended_ = true;
        changed = store_link_state(GK_LINK_STATE_ENDED);
      }
      published_.notify_all();
      poses_.set_streaming(side_, false);
      if (changed) {
        announce_link_state(GK_LINK_STATE_ENDED, fmt::format("{}: the stream ended", description_));
      }
      break;
    }
    // A lost link, an OS error or close(): reopened below when the transport can come back.
    lose_link(r.status, received_ns);
    if (!reopen_ || r.status == transport::IoStatus::Closed) break;
  }
}

void Link::lose_link(transport::IoStatus status, std::int64_t now_ns) {
  const std::string why = status == transport::IoStatus::Closed
                              ? std::string("the stream was closed")
                              : stream_->error_message();
  go_down(
      GK_LINK_STATE_DISCONNECTED,
      fmt::format("{}: {}{}", description_, why, reopen_ ? "; reopening it when it returns" : ""),
      status == transport::IoStatus::Disconnected, now_ns);
}

void Link::go_down(gk_link_state state, const std::string &why, bool disconnect,
                   std::int64_t now_ns) {
  util::log_error("{}", why);
  bool changed = false;
  {
    // The state changes with ended_, under its lock: a waiter that wait() wakes with
    // Errc::disconnected finds the new state, and the link callback (after) finds wait()
    // answering Errc::disconnected.
    std::lock_guard lock(mutex_);
    if (disconnect) ++stats_.disconnects;
    gk_proto_decoder_finish(&decoder_);
    update_stats_locked(now_ns);
    ended_ = true;  // wait() answers Errc::disconnected until frames come again
    changed = store_link_state(state);
  }
  published_.notify_all();
  poses_.set_streaming(side_, false);
  down_ = true;
  // The dead port is released at once: it holds an flock, which would refuse the reopen of
  // the same device file.
  if (reopen_) stream_->close();
  if (changed) announce_link_state(state, why);
}

bool Link::wait_for_stop(std::int64_t ns) {
  std::unique_lock lock(mutex_);
  return stop_cv_.wait_for(lock, std::chrono::nanoseconds(ns), [this] { return stop_.load(); });
}

void Link::set_link_state(gk_link_state state, const std::string &message) {
  if (store_link_state(state)) announce_link_state(state, message);
}

bool Link::store_link_state(gk_link_state state) {
  return link_state_.exchange(state, std::memory_order_acq_rel) != state;
}

void Link::announce_link_state(gk_link_state state, const std::string &message) {
  util::log_info("{}", message);
  events_.link_state_changed(side_, state, message);
}

bool Link::reconnect() {
  std::int64_t delay_ns = kReopenFirstDelayNs;
  std::string last_refusal;
  std::uint8_t buffer[4096];
  for (;;) {
    if (wait_for_stop(delay_ns)) return false;
    delay_ns = std::min(delay_ns * 2, kReopenMaxDelayNs);
    std::unique_ptr<transport::ByteStream> fresh;
    try {
      fresh = reopen_();
    } catch (const util::Error &e) {
      if (last_refusal != e.what()) util::log_debug("{}: not back yet: {}", description_, e.what());
      last_refusal = e.what();
      continue;
    }
    last_refusal.clear();
    set_link_state(GK_LINK_STATE_RECONNECTING,
                   fmt::format("{}: the port is back; reading the glove's hello", description_));
    {
      std::lock_guard lock(write_mutex_);  // commands of other threads write to stream_
      std::swap(stream_, fresh);
    }
    fresh.reset();  // the dead stream, closed by lose_link()
    std::span<const std::uint8_t> rest;
    std::string why;
    const Hello hello = read_hello(buffer, rest, why);
    if (hello != Hello::Same) {
      stream_->close();  // as lose_link(): free the port for the next attempt
      if (hello == Hello::Stopped) {
        set_link_state(GK_LINK_STATE_DISCONNECTED,
                       fmt::format("{}: stopped while reconnecting", description_));
        return false;
      }
      if (hello == Hello::Other) delay_ns = kReopenMaxDelayNs;  // it is not leaving soon
      set_link_state(hello == Hello::Other ? GK_LINK_STATE_WRONG_GLOVE : GK_LINK_STATE_DISCONNECTED,
                     why);
      continue;
    }
    // The glove restarted its clock and its sequence, and the hand moved meanwhile: the clock
    // mapping and the filters start afresh (each filter initialises from its next samples, at
    // once right, where a continued one would hold a stale orientation with a confident
    // covariance for seconds). The calibration stays: it is the same glove. t_ns goes on
    // increasing from the last frame's (docs/transports.md "Clock mapping").
    gk_proto_decoder_reset_sequence(&decoder_);
    try {
      restart_stream();
    } catch (const util::Error &e) {
      stream_->close();
      set_link_state(GK_LINK_STATE_DISCONNECTED, e.what());
      continue;
    }
    {
      std::lock_guard lock(mutex_);
      ended_ = false;
    }
    down_ = false;
    silent_ns_ = 0;  // the data timeout counts from the START
    poses_.set_streaming(side_, true);
    reconnects_.fetch_add(1, std::memory_order_relaxed);
    set_link_state(GK_LINK_STATE_STREAMING, fmt::format("{}: glove {} is back; streaming again",
                                                        description_, info().serial));
    if (!rest.empty()) process(rest, util::now_ns());
    return true;
  }
}

Link::Hello Link::read_hello(std::span<std::uint8_t> buffer, std::span<const std::uint8_t> &rest,
                             std::string &why) {
  try {
    send_command(GK_PROTO_PKT_CMD_GET_INFO);
  } catch (const util::Error &e) {
    why = e.what();
    return Hello::Failed;
  }
  const gk_proto_device_info known = info();
  const std::int64_t deadline = util::now_ns() + kHelloTimeoutNs;
  for (;;) {
    if (stop_.load()) return Hello::Stopped;
    const std::int64_t left = deadline - util::now_ns();
    if (left <= 0) {
      why = fmt::format("{}: the port is back but no glove said hello within {} ms", description_,
                        kHelloTimeoutNs / 1'000'000);
      return Hello::Failed;
    }
    const transport::IoResult r =
        stream_->read(buffer, std::chrono::nanoseconds(std::min(left, kReadTimeoutNs)));
    if (r.status == transport::IoStatus::Timeout) continue;
    if (r.status != transport::IoStatus::Ok) {
      why = fmt::format("{}: lost again before the hello: {}", description_,
                        r.status == transport::IoStatus::EndOfStream ? "the stream ended"
                                                                     : stream_->error_message());
      return Hello::Failed;
    }
    const std::int64_t received_ns = util::now_ns();
    events_.link_bytes(index_, received_ns, buffer.first(r.bytes));
    const std::uint8_t *p = buffer.data();
    std::size_t n = r.bytes;
    bool got = false;
    while (!got && gk_proto_decoder_next(&decoder_, &p, &n, &packet_)) {
      // Whatever comes before the hello (samples of an unknown glove, stale replies) is dropped.
      got = packet_.type == GK_PROTO_PKT_DEVICE_INFO || foreign_major_hello(packet_);
    }
    {
      std::lock_guard lock(mutex_);
      update_stats_locked(received_ns);
    }
    if (!got) continue;
    if (packet_.type == GK_PROTO_PKT_UNKNOWN) {
      // The glove came back with a firmware of another protocol major version.
      why = fmt::format("{}: the glove that answered cannot be used where glove {} was: {}",
                        description_, glove_name(known),
                        protocol_mismatch(packet_.body.unknown.version, -1));
      return Hello::Other;
    }
    const gk_proto_device_info &hello = packet_.body.device_info;
    if (std::string other = foreign_hello(hello); !other.empty()) {
      why = std::move(other);
      return Hello::Other;
    }
    on_info(hello);
    rest = {p, n};
    return Hello::Same;
  }
}

void Link::start() {
  if (feed_) {
    start_feed();
    set_link_state(GK_LINK_STATE_STREAMING, fmt::format("{}: started", describe()));
    return;
  }
  if (down_ && !reopen_) {
    util::raise(util::Errc::disconnected,
                "{}: the link is gone and this transport cannot be reopened", description_);
  }
  // Down but reopenable: the stream thread starts in its reconnect loop (START follows the
  // hello); the state stays DISCONNECTED until the glove is back.
  if (!down_) send_command(GK_PROTO_PKT_CMD_START);
  {
    std::lock_guard lock(mutex_);
    ended_ = down_;
  }
  if (!down_) {
    poses_.set_streaming(side_, true);
    set_link_state(GK_LINK_STATE_STREAMING, fmt::format("{}: started", description_));
  }
  stop_.store(false);
  silent_ns_ = 0;  // the data timeout counts from the START
  thread_ = std::thread([this] { run(); });
}

void Link::stop() {
  if (feed_) {
    stop_feed();
    if (link_state() == GK_LINK_STATE_STREAMING)
      set_link_state(GK_LINK_STATE_CONNECTED, fmt::format("{}: stopped", describe()));
    return;
  }
  if (!thread_.joinable()) return;
  {
    std::lock_guard lock(mutex_);  // a back-off between its check and its sleep sees it
    stop_.store(true);
  }
  stop_cv_.notify_all();
  thread_.join();
  if (!down_) {
    try {
      send_command(GK_PROTO_PKT_CMD_STOP);
    } catch (const util::Error &e) {
      util::log_debug("{}", e.what());  // a recording has no one to stop
    }
  }
  {
    std::lock_guard lock(mutex_);
    ended_ = true;
  }
  published_.notify_all();
  poses_.set_streaming(side_, false);
  // DISCONNECTED, WRONG_GLOVE and ENDED stay: they say what the link is, started or not.
  if (link_state() == GK_LINK_STATE_STREAMING)
    set_link_state(GK_LINK_STATE_CONNECTED, fmt::format("{}: stopped", description_));
}

gk_proto_device_info Link::info() const {
  std::lock_guard lock(mutex_);
  return info_;
}

calibration::SensorRanges Link::ranges() const {
  std::lock_guard lock(mutex_);
  return ranges_;
}

GloveInfo Link::glove_info() const {
  const gk_proto_device_info in = info();  // a copy (the stream thread may replace it)
  GloveInfo out;
  out.side = side_;
  out.serial.assign(in.serial, std::find(in.serial, in.serial + sizeof in.serial, '\0'));
  out.firmware_major = in.firmware_major;
  out.firmware_minor = in.firmware_minor;
  out.firmware_patch = in.firmware_patch;
  out.hardware_id = in.hardware_id;
  out.protocol_major = in.protocol_major;
  out.protocol_minor = in.protocol_minor;
  out.unit_count = in.unit_count;
  out.rate_hz = static_cast<double>(in.sample_rate_hz);
  out.gyro_range_rad_s = in.gyro_range_dps * calibration::kRadPerDeg;
  out.accel_range_m_s2 = in.accel_range_g * calibration::kStandardGravity_m_s2;
  return out;
}

std::vector<std::uint8_t> Link::hello_frame() const {
  gk_proto_packet packet{};
  packet.type = GK_PROTO_PKT_DEVICE_INFO;
  packet.body.device_info = info();
  packet.body.device_info.token = 0;
  std::vector<std::uint8_t> frame(GK_PROTO_MAX_FRAME_BYTES);
  std::size_t len = 0;
  if (gk_proto_encode(frame.data(), frame.size(), &len, &packet) != GK_PROTO_OK) len = 0;
  frame.resize(len);
  return frame;
}

namespace detail {

const char *side_name(gk_side side) { return side == GK_SIDE_LEFT ? "left" : "right"; }

const char *wire_side_name(std::uint8_t side) {
  return side == GK_PROTO_SIDE_LEFT ? "left" : "right";
}

// A glove as messages name it: its serial number (printable ASCII of at most 24 characters, as
// the decoder checked) and its side.
std::string glove_name(const gk_proto_device_info &info) {
  if (info.serial[0] == '\0') {
    return fmt::format("without a serial number ({} side)", wire_side_name(info.side));
  }
  return fmt::format("'{}' ({} side)", info.serial, wire_side_name(info.side));
}

// What a glove of another protocol major version is told (docs/protocol.md, "Versioning": the
// host refuses to stream and reports the mismatch). @p minor < 0: not known (the packet's
// header byte is all a foreign major's hello shows this library).
std::string protocol_mismatch(unsigned glove_major, int glove_minor) {
  const std::string glove = glove_minor < 0 ? fmt::format("{}", glove_major)
                                            : fmt::format("{}.{}", glove_major, glove_minor);
  return fmt::format("the glove speaks protocol {}, this library {}.{}: {}", glove,
                     GK_PROTO_VERSION_MAJOR, GK_PROTO_VERSION_MINOR,
                     glove_major > GK_PROTO_VERSION_MAJOR
                         ? "update GloveKit to a version that speaks it"
                         : "update the glove's firmware (docs/firmware-update.md)");
}

// 1st, 2nd, 4th, 8th ...: a sender that breaks every frame does not flood the log.
bool log_this_refusal(std::uint64_t refused) { return (refused & (refused - 1)) == 0; }

void append_line(std::string &text, std::string_view line) {
  if (!text.empty()) text += '\n';
  text += line;
}

// DEVICE_INFO 1.2's calib_problem in words: why the firmware does not fuse with its stored copy
// (the status numbers are the shared blob reader's, gk_calib_blob_status, worded by it).
std::string firmware_calibration_refusal(const gk_proto_device_info &info) {
  static constexpr const char *kSensors[] = {"", "accel", "gyro", "mag"};
  const gk_proto_calib_problem &p = info.calib_problem;
  std::string where;
  if (p.unit != GK_PROTO_CALIB_PROBLEM_NO_UNIT) {
    where = fmt::format(", unit {}{}{}", p.unit, p.sensor >= 1 && p.sensor <= 3 ? " " : "",
                        p.sensor >= 1 && p.sensor <= 3 ? kSensors[p.sensor] : "");
  }
  return fmt::format(
      "the glove's firmware refuses its stored calibration copy (status {}: {}{}, at byte {}); "
      "its units fuse on the datasheet scales in compact mode (UNCALIBRATED)",
      p.status, gk_calib_blob_status_text(static_cast<gk_calib_blob_status>(p.status)), where,
      p.offset);
}

std::string hello_sensor_problem(const gk_proto_device_info &info) {
  int gyro_fs = -1;
  int accel_fs = -1;
  for (std::uint8_t fs = 0; fs < 4; ++fs) {
    if (gk_su_gyro_range_dps(fs) == info.gyro_range_dps) gyro_fs = fs;
    if (gk_su_accel_range_g(fs) == info.accel_range_g) accel_fs = fs;
  }
  if (gyro_fs < 0) {
    return fmt::format(
        "reports a gyro range of +-{} deg/s, not one of the MPU9250's (250, 500, "
        "1000, 2000)",
        info.gyro_range_dps);
  }
  if (accel_fs < 0) {
    return fmt::format(
        "reports an accelerometer range of +-{} g, not one of the MPU9250's (2, "
        "4, 8, 16)",
        info.accel_range_g);
  }
  if (info.mag_range_uT != GK_SU_MAG_RANGE_UT) {
    return fmt::format("reports a magnetometer range of +-{} uT, not the AK8963's {}",
                       info.mag_range_uT, GK_SU_MAG_RANGE_UT);
  }
  const auto fs_gyro = static_cast<std::uint8_t>(gyro_fs);
  const auto fs_accel = static_cast<std::uint8_t>(accel_fs);
  if (info.gyro_scale_ndps_per_lsb != gk_su_gyro_ndps_per_lsb(fs_gyro)) {
    return fmt::format(
        "reports a gyro scale of {} ndps per count at +-{} deg/s, where the "
        "MPU9250's is {}",
        info.gyro_scale_ndps_per_lsb, info.gyro_range_dps, gk_su_gyro_ndps_per_lsb(fs_gyro));
  }
  if (info.accel_scale_ng_per_lsb != gk_su_accel_ng_per_lsb(fs_accel)) {
    return fmt::format(
        "reports an accelerometer scale of {} ng per count at +-{} g, where the "
        "MPU9250's is {}",
        info.accel_scale_ng_per_lsb, info.accel_range_g, gk_su_accel_ng_per_lsb(fs_accel));
  }
  if (info.mag_scale_nuT_per_lsb != GK_SU_MAG_NUT_PER_LSB) {
    return fmt::format("reports a magnetometer scale of {} nuT per count, where the AK8963's is {}",
                       info.mag_scale_nuT_per_lsb, GK_SU_MAG_NUT_PER_LSB);
  }
  std::array<int, GK_PROTO_SEGMENT_COUNT> unit_of{};
  unit_of.fill(-1);
  for (std::uint8_t u = 0; u < info.unit_count; ++u) {
    const std::uint8_t segment = info.units[u].segment;  // < 18: the decoder checked
    if (unit_of[segment] >= 0) {
      return fmt::format("gives units {} and {} the same segment, {}", unit_of[segment], u,
                         skeleton::segment_name(static_cast<skeleton::Segment>(segment)));
    }
    unit_of[segment] = u;
  }
  return {};
}

calibration::GyroRange gyro_range(std::uint16_t dps) {
  if (dps <= 250) return calibration::GyroRange::Dps250;
  if (dps <= 500) return calibration::GyroRange::Dps500;
  if (dps <= 1000) return calibration::GyroRange::Dps1000;
  return calibration::GyroRange::Dps2000;
}

calibration::AccelRange accel_range(std::uint16_t g) {
  if (g <= 2) return calibration::AccelRange::G2;
  if (g <= 4) return calibration::AccelRange::G4;
  if (g <= 8) return calibration::AccelRange::G8;
  return calibration::AccelRange::G16;
}

}  // namespace detail

}  // namespace gk::device
