#include "device/device.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string_view>

#include "device/device_copy.hpp"
#include "device/recorded_calibration.hpp"
#include "device/stored_calibration.hpp"
#include "device/streams.hpp"
#include "fusion/status.hpp"
#include "store/gk_calib_blob.h"
#include "util/error.hpp"
#include "util/log.hpp"
#include "util/version.hpp"

namespace gk::device {
namespace {

constexpr std::int64_t kReadTimeoutNs = 20'000'000;  // how often a stream thread checks stop_
// Frames further apart than this widen the orientation filters' attitude covariance by the
// rotation the gap may hide (begin_frame): 5 sample periods at the slowest rate, 50 Hz. The
// rate: a brisk hand turn; the cap: beyond it the orientation is simply unknown.
constexpr float kMaxBridgedGapS = 0.1f;
constexpr float kGapRate_rad_s = 3.0f;
constexpr float kGapMaxSigmaRad = 1.0f;
constexpr float kGapRestartS = 0.25f;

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

std::uint32_t unit_flags(std::uint8_t status, std::uint8_t saturated) {
  std::uint32_t f = 0;
  if (status & GK_PROTO_UNIT_ACCEL_SATURATED || saturated & calibration::kAccelSaturated) {
    f |= GK_UNIT_FLAG_ACCEL_SATURATED;
  }
  if (status & GK_PROTO_UNIT_GYRO_SATURATED || saturated & calibration::kGyroSaturated) {
    f |= GK_UNIT_FLAG_GYRO_SATURATED;
  }
  if (status & GK_PROTO_UNIT_MAG_OVERFLOW || saturated & calibration::kMagSaturated) {
    f |= GK_UNIT_FLAG_MAG_SATURATED;
  }
  if (status & (GK_PROTO_UNIT_MISSING | GK_PROTO_UNIT_MAG_MISSING)) f |= GK_UNIT_FLAG_MISSING;
  if (status & GK_PROTO_UNIT_MAG_NOT_READY) f |= GK_UNIT_FLAG_STALE;
  return f;
}

// A compact unit's status bits (docs/protocol.md) as frame flags. The glove fused the unit
// itself: saturation is reported as in raw mode; a magnetometer that overflowed or does not answer
// means the glove's filter ran without it (6D), so the heading comes from the gyro alone, as
// GK_UNIT_FLAG_MAG_DISTURBED says; MAG_NOT_READY says nothing about an orientation. No
// ORIENTATION_VALID for a missing unit or one whose filter has not converged.
std::uint32_t compact_unit_flags(std::uint8_t status) {
  std::uint32_t f = GK_UNIT_FLAG_NO_SENSOR_DATA;
  if (status & GK_PROTO_UNIT_ACCEL_SATURATED) f |= GK_UNIT_FLAG_ACCEL_SATURATED;
  if (status & GK_PROTO_UNIT_GYRO_SATURATED) f |= GK_UNIT_FLAG_GYRO_SATURATED;
  if (status & GK_PROTO_UNIT_MAG_OVERFLOW) f |= GK_UNIT_FLAG_MAG_SATURATED;
  if (status & (GK_PROTO_UNIT_MAG_OVERFLOW | GK_PROTO_UNIT_MAG_MISSING)) {
    f |= GK_UNIT_FLAG_MAG_DISTURBED;
  }
  if (status & GK_PROTO_UNIT_MISSING) f |= GK_UNIT_FLAG_MISSING;
  if ((status & (GK_PROTO_UNIT_MISSING | GK_PROTO_UNIT_ORIENTATION_INVALID)) == 0) {
    f |= GK_UNIT_FLAG_ORIENTATION_VALID;
  }
  return f;
}

// A compact quaternion whose norm is further than this from 1 is no rotation and the frame is
// refused. Q14 rounds each of the four components by at most 0.5 / 16384 = 3.1e-5, so an exact
// unit quaternion arrives with a norm within 2 x 3.1e-5 = 6.1e-5 of 1 (the on-device float
// filter normalises every step, adding ~1e-7). 0.01 is 160 times that bound, and still refuses
// what a broken sender makes: zeros, a quaternion in another scale (Q15 read as Q14 has norm 2),
// garbage words.
constexpr float kCompactNormTolerance = 0.01f;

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

// A DEVICE_INFO in another protocol major version: the decoder hands it out as an unknown packet
// with the version byte of its header (protocol_major and the packet type are frozen forever).
bool foreign_major_hello(const gk_proto_packet &packet) {
  return packet.type == GK_PROTO_PKT_UNKNOWN &&
         packet.body.unknown.version != GK_PROTO_VERSION_MAJOR &&
         packet.body.unknown.type == GK_PROTO_PKT_DEVICE_INFO;
}

// 1st, 2nd, 4th, 8th ...: a sender that breaks every frame does not flood the log.
bool log_this_refusal(std::uint64_t refused) { return (refused & (refused - 1)) == 0; }

/// A store in @p directory, or the default one (GLOVEKIT_CONFIG_DIR, else the platform's).
store::CalibrationStore open_store(const std::optional<std::string> &directory) {
  if (directory) {
    if (directory->empty()) util::raise(GK_ERROR_INVALID_ARGUMENT, "directory is empty");
    return store::CalibrationStore(*directory);
  }
  store::CalibrationStore::OpenResult opened = store::CalibrationStore::from_environment();
  if (!opened.store) util::raise(GK_ERROR_IO, "{}", opened.error->message);
  return std::move(*opened.store);
}

template <std::size_t N>
void copy_text(char (&out)[N], std::string_view text) {
  const std::size_t n = std::min(text.size(), N - 1);
  std::copy_n(text.data(), n, out);
  out[n] = '\0';
}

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

}  // namespace

Link::Link(Device &device, std::size_t index, std::unique_ptr<transport::ByteStream> stream,
           StreamOpener reopen)
    : device_(device),
      index_(index),
      stream_(std::move(stream)),
      reopen_(std::move(reopen)),
      description_(stream_->describe()),
      answers_commands_(stream_->answers_commands()),
      device_paced_(stream_->device_paced()) {
  gk_proto_decoder_init(&decoder_);
  unit_of_segment_.fill(-1);
  stats_.struct_size = sizeof(gk_stats);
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
    util::raise(GK_ERROR_UNKNOWN, "cannot encode {}: {}", gk_proto_packet_type_string(type),
                gk_proto_result_string(r));
  }
  std::unique_lock write_lock(write_mutex_);
  const transport::IoResult w = stream_->write({frame, len});
  write_lock.unlock();
  if (w.status != transport::IoStatus::Ok) {
    util::raise(GK_ERROR_IO, "{}: cannot send {}: {}", description_,
                gk_proto_packet_type_string(type),
                w.status == transport::IoStatus::Closed ? "the stream is closed"
                                                        : stream_->error_message());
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
        util::raise(GK_ERROR_VERSION_MISMATCH,
                    "{}: no device info this library can read within {} ms: {}", description_,
                    kHelloTimeoutNs / 1'000'000,
                    protocol_mismatch(static_cast<unsigned>(foreign_major), -1));
      }
      util::raise(GK_ERROR_TIMEOUT, "{}: no device info within {} ms (is it a GloveKit glove?)",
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
          util::raise(GK_ERROR_VERSION_MISMATCH, "{}: {}", description_,
                      protocol_mismatch(packet_.body.unknown.version, -1));
        }
        if (packet_.type == GK_PROTO_PKT_UNKNOWN &&
            packet_.body.unknown.version != GK_PROTO_VERSION_MAJOR) {
          foreign_major = packet_.body.unknown.version;
        }
        if (packet_.type != GK_PROTO_PKT_DEVICE_INFO) continue;
        if (const std::string why = unusable_hello(packet_.body.device_info); !why.empty()) {
          util::raise(packet_.body.device_info.protocol_major != GK_PROTO_VERSION_MAJOR
                          ? GK_ERROR_VERSION_MISMATCH
                          : GK_ERROR_PROTOCOL,
                      "{}: {}", description_, why);
        }
        on_info(packet_.body.device_info);
      }
      if (have_info_ && n > 0) process({p, n}, util::now_ns());
      if (foreign_hello_seen_) {
        // Two gloves on one port while it was being opened (a stale hello of the glove that was
        // there before, then another's): which one is meant cannot be told.
        util::raise(GK_ERROR_PROTOCOL, "{} (while the port was being opened; open it again)",
                    foreign_why_);
      }
    } else if (r.status != transport::IoStatus::Timeout) {
      const std::string why = r.status == transport::IoStatus::EndOfStream
                                  ? "the stream ended before the device info"
                                  : stream_->error_message();
      util::raise(GK_ERROR_PROTOCOL, "{}: {}", description_, why);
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
      util::raise(GK_ERROR_TIMEOUT, "{} (asking for {} mode)", why, name);
    case CommandOutcome::Failed:
      util::raise(GK_ERROR_IO, "{} (asking for {} mode)", why, name);
  }
  if (reply.type == GK_PROTO_PKT_NACK) {
    const gk_proto_device_info in = info();
    if (reply.body.nack.reason == GK_PROTO_NACK_UNSUPPORTED) {
      util::raise(GK_ERROR_VERSION_MISMATCH,
                  "{}: glove {} (firmware {}.{}.{}) does not support {} mode (NACK UNSUPPORTED: "
                  "its firmware has no on-device fusion); update its firmware, or open it "
                  "without mode=compact",
                  description_, in.serial, in.firmware_major, in.firmware_minor, in.firmware_patch,
                  name);
    }
    util::raise(GK_ERROR_PROTOCOL, "{}: glove {} refused {} mode (NACK reason {})", description_,
                in.serial, name, reply.body.nack.reason);
  }
  if (reply.type != GK_PROTO_PKT_ACK) {
    util::raise(GK_ERROR_PROTOCOL, "{}: {} in reply to CMD_SET_MODE, where an ACK was expected",
                description_, gk_proto_packet_type_string(reply.type));
  }
  requested_mode_ = mode;
  compact_.store(mode == GK_PROTO_MODE_COMPACT, std::memory_order_release);
  {
    // The hello a recording keeps (hello_frame) then says which frames follow it.
    std::lock_guard lock(info_mutex_);
    info_.mode = static_cast<std::uint8_t>(mode);
  }
  util::log_info("{}: {} mode", description_, name);
}

void Link::on_info(const gk_proto_device_info &info) {
  // Conversions are rebuilt only here, never per frame.
  calibration::SensorRanges ranges;
  ranges.gyro = gyro_range(info.gyro_range_dps);
  ranges.accel = accel_range(info.accel_range_g);
  // The same glove announcing itself again (a reboot, or its boot hello after the reply to
  // GET_INFO) keeps its calibration: only another glove or another range starts from nominal.
  const bool same_glove = have_info_ && std::strcmp(info.serial, info_.serial) == 0 &&
                          info.side == info_.side && ranges.gyro == ranges_.gyro &&
                          ranges.accel == ranges_.accel;
  // Protocol 1.2: each unit's AK8963 fuse-ROM ASA, for its nominal mag scale (AK8963 datasheet
  // 8.3.11: up to +-50 % per axis); 128 (no adjustment) where the device does not say.
  std::array<std::array<std::uint8_t, 3>, GK_UNITS_PER_SIDE> asa = unknown_asa();
  if (gk_proto_device_info_has_unit_state(&info)) {
    for (std::uint8_t u = 0; u < info.unit_count && u < GK_UNITS_PER_SIDE; ++u) {
      const gk_proto_unit_state &us = info.unit_state[u];
      if (info.units[u].segment < GK_UNITS_PER_SIDE && (us.flags & GK_PROTO_UNIT_STATE_ASA_VALID)) {
        asa[info.units[u].segment] = {us.mag_asa[0], us.mag_asa[1], us.mag_asa[2]};
      }
    }
    // Once per problem: the boot hello and the reply to GET_INFO carry the same one.
    const bool repeated = have_info_ && gk_proto_device_info_has_unit_state(&info_) &&
                          info_.calib_problem.status == info.calib_problem.status &&
                          info_.calib_problem.unit == info.calib_problem.unit &&
                          info_.calib_problem.offset == info.calib_problem.offset;
    if (info.calib_problem.status != 0 && !repeated) {
      util::log_warning("{}: {}", description_, firmware_calibration_refusal(info));
    }
  }
  bool asa_changed = false;
  {
    std::lock_guard lock(info_mutex_);
    info_ = info;
    asa_changed = asa != mag_asa_;
    mag_asa_ = asa;
  }
  have_info_ = true;
  data_timeout_ns_ = data_timeout_ns(info.sample_rate_hz);
  // A recording of a compact stream (its hello says so) stays compact; a glove that reboots
  // (raw) while compact was asked for keeps the link compact: it is asked again on reopen.
  if (info.mode == GK_PROTO_MODE_COMPACT) compact_.store(true, std::memory_order_release);
  // side_ and ranges_ are read by API threads without a lock: written only when they change,
  // which the same glove saying hello again (a reconnection) never does.
  const gk_side side = info.side == GK_PROTO_SIDE_LEFT ? GK_SIDE_LEFT : GK_SIDE_RIGHT;
  if (side != side_) side_ = side;
  if (ranges.gyro != ranges_.gyro || ranges.accel != ranges_.accel) ranges_ = ranges;
  nominal_ = calibration::UnitConversion::from(calibration::nominal_calibration(ranges));
  unit_of_segment_.fill(-1);
  {
    std::lock_guard lock(pending_mutex_);  // calibration_ is read by API threads under it
    if (!same_glove) calibrated_.fill(false);
    if (!same_glove || asa_changed) {
      // Units without a calibration run on their nominal one, which the ASA is part of.
      for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
        calibration::SensorRanges unit_ranges = ranges;
        unit_ranges.mag_asa = asa[seg];
        if (!calibrated_[seg]) calibration_[seg] = calibration::nominal_calibration(unit_ranges);
      }
    }
    for (std::uint8_t u = 0; u < info.unit_count && u < GK_UNITS_PER_SIDE; ++u) {
      const std::uint8_t seg = info.units[u].segment;
      if (seg < GK_UNITS_PER_SIDE) unit_of_segment_[seg] = static_cast<std::int8_t>(u);
      conversion_[u] =
          seg < GK_UNITS_PER_SIDE ? calibration::UnitConversion::from(calibration_[seg]) : nominal_;
    }
  }
  // Another glove, or another rate: its biases are learnt afresh (the same glove saying hello
  // again keeps what was learnt about its sensors).
  if (!same_glove || info.sample_rate_hz != gyro_bias_rate_hz_) {
    restart_gyro_bias(info.sample_rate_hz);
  }
  util::log_info("{}: {} glove {} firmware {}.{}.{}, {} units at {} Hz", description_,
                 side_ == GK_SIDE_LEFT ? "left" : "right", info.serial, info.firmware_major,
                 info.firmware_minor, info.firmware_patch, info.unit_count, info.sample_rate_hz);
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

calibration::UnitCalibration Link::nominal_calibration(std::size_t segment) const {
  calibration::SensorRanges r = ranges_;
  {
    std::lock_guard lock(info_mutex_);
    if (segment < GK_UNITS_PER_SIDE) r.mag_asa = mag_asa_[segment];
  }
  return calibration::nominal_calibration(r);
}

void Link::process(std::span<const std::uint8_t> bytes, std::int64_t received_ns) {
  const std::uint8_t *p = bytes.data();
  std::size_t n = bytes.size();
  // After another glove's hello nothing more is decoded: what follows is that glove's.
  while (!foreign_hello_seen_ && gk_proto_decoder_next(&decoder_, &p, &n, &packet_)) {
    handle(packet_, received_ns);
  }
  std::lock_guard lock(mutex_);
  update_stats_locked(received_ns);
}

void Link::handle(const gk_proto_packet &packet, std::int64_t received_ns) {
  // The reply a Link::command waits for (link_commands.hpp) goes to it, a NACK unlogged.
  if (packet.type != GK_PROTO_PKT_RAW_SAMPLES && packet.type != GK_PROTO_PKT_COMPACT_SAMPLES &&
      replies_.offer(packet)) {
    return;
  }
  switch (packet.type) {
    case GK_PROTO_PKT_RAW_SAMPLES:
      if (have_info_) on_raw(packet.body.raw, received_ns);
      break;
    case GK_PROTO_PKT_COMPACT_SAMPLES:
      if (have_info_) on_compact(packet.body.compact, received_ns);
      break;
    case GK_PROTO_PKT_DEVICE_INFO:
      // Every hello, whenever it comes, is checked against the glove this link opened: the same
      // glove (a reboot) streams on, another one (gloves swapped on a UART adapter that stayed
      // plugged in, a recording spliced from two) takes the link down as WRONG_GLOVE.
      if (have_info_) {
        if (std::string why = foreign_hello(packet.body.device_info); !why.empty()) {
          foreign_hello_seen_ = true;
          foreign_why_ = std::move(why);
          break;
        }
      }
      {
        // The same glove announcing itself unasked while it streams: it rebooted on a link that
        // stayed up (a UART adapter, a Bluetooth module powered apart), and waits for START.
        // Once until its next frame: a peer that answers START with a hello again (no firmware
        // does; a broken one may) must not get START back for ever, and one that stays silent
        // is for the data timeout.
        const bool rebooted = have_info_ && packet.body.device_info.token == 0 &&
                              answers_commands_ && !restarted_since_frame_ &&
                              link_state() == GK_LINK_STATE_STREAMING;
        on_info(packet.body.device_info);
        if (rebooted) restart_rebooted();
      }
      break;
    case GK_PROTO_PKT_UNKNOWN:
      if (have_info_ && foreign_major_hello(packet)) {
        // The glove rebooted into a firmware of another protocol major version.
        foreign_hello_seen_ = true;
        foreign_why_ =
            fmt::format("{}: glove {} said hello again in another protocol: {}", description_,
                        glove_name(info_), protocol_mismatch(packet.body.unknown.version, -1));
      }
      break;
    case GK_PROTO_PKT_NACK:
      if (packet.body.nack.command == GK_PROTO_PKT_CMD_CALIB_CUE) {
        // A firmware before protocol 1.3 (UNKNOWN_COMMAND): the steps are shown on screen only.
        if (!cue_refused_.exchange(true)) {
          util::log_info("{}: the glove does not take calibration cues (reason {}); not sent again",
                         description_, packet.body.nack.reason);
        }
        break;
      }
      util::log_warning("{}: device refused {} (reason {})", description_,
                        gk_proto_packet_type_string(packet.body.nack.command),
                        packet.body.nack.reason);
      break;
    default:
      break;  // ACKs and replies to commands nobody waits for
  }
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
  clock_.restart();
  last_device_time_us_ = -1;
  for (auto &filter : filters_) filter.reset();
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

float Link::begin_frame(std::uint32_t sequence, std::uint32_t unit_count,
                        std::int64_t device_time_us, std::int64_t t_ns, std::int64_t received_ns) {
  gk_frame &f = work_;
  f.struct_size = sizeof(gk_frame);
  f.side = side_;
  f.index = frames_ + 1;
  f.sequence = sequence;
  f.unit_count = unit_count;
  f.device_time_us = device_time_us;
  f.received_ns = received_ns;
  f.t_ns = t_ns;
  bool switched = false;
  if (have_pending_.load(std::memory_order_acquire)) {
    // New calibrations from a finished run: the conversions switch between two frames.
    std::lock_guard lock(pending_mutex_);
    use_calibration_locked(pending_calibration_, pending_calibrated_);
    have_pending_.store(false, std::memory_order_release);
    switched = true;
  }
  // A replay: the recording's calibration changes, each at the frame the live run made it at.
  while (next_recorded_ < recorded_.size() && recorded_[next_recorded_].first_frame <= f.index) {
    const RecordedCalibration &rc = recorded_[next_recorded_++];
    if (rc.changed & RecordedCalibration::kSensor) {
      std::lock_guard lock(pending_mutex_);
      use_calibration_locked(rc.units, rc.calibrated);
      switched = true;
    }
    if (rc.changed & RecordedCalibration::kPose) due_pose_ = rc.pose;
  }
  // The one place a sensor calibration takes effect: the recording says so at this frame.
  if (switched)
    device_.record_calibration(*this, f.index, received_ns, RecordedCalibration::kSensor, nullptr);
  // The device clock gives each filter its step; a repeated or backward timestamp is skipped by
  // the filter (bad dt) and counted as a gap by the decoder.
  const float dt_s = last_device_time_us_ < 0
                         ? 0.0f
                         : static_cast<float>(device_time_us - last_device_time_us_) * 1e-6f;
  last_device_time_us_ = device_time_us;
  if (dt_s > kMaxBridgedGapS) {
    // Frames were lost (a noisy link, a pause): the filters bridge the gap with one gyro step
    // (eq. 13 over dt), which says little about the rotation that happened in it. Their
    // covariance must say so, or they trust the extrapolated orientation, refuse the
    // magnetometer as "disturbed" (its dip test runs on the wrong tilt, its heading gate on the
    // small P) and take many seconds to find the orientation again. The attitude variance grows
    // by the rotation a hand may make in the gap; what was learnt about the sensor (gyro bias,
    // hard-iron offset, field reference) stays, which a restart would throw away.
    const float sigma_rad = std::min(kGapMaxSigmaRad, dt_s * kGapRate_rad_s);
    for (auto &filter : filters_) {
      if (!filter.state().initialized) continue;
      if (dt_s > kGapRestartS) {
        filter.reset();
      } else {
        filter.bridge_gap(sigma_rad);
      }
    }
  }
  return dt_s;
}

bool Link::device_time_usable(std::uint64_t t_us, std::uint32_t sequence) {
  if (t_us <= static_cast<std::uint64_t>(kMaxDeviceTimeUs)) return true;
  ++refused_frames_;
  if (log_this_refusal(refused_frames_)) {
    util::log_warning(
        "{}: frame {} refused: its device time {} us is past the largest one taken, {} us "
        "(2^60 ns, 36.5 years) ({} refused so far)",
        description_, sequence, t_us, kMaxDeviceTimeUs, refused_frames_);
  }
  return false;
}

void Link::on_raw(const gk_proto_raw_samples &raw, std::int64_t received_ns) {
  // Checked before anything is used: a refused frame changes nothing (see on_compact).
  if (!device_time_usable(raw.t_us, raw.seq)) return;
  const auto t_us = static_cast<std::int64_t>(raw.t_us);
  const float dt_s = begin_frame(raw.seq, raw.unit_count, t_us,
                                 clock_.update(t_us * 1000, received_ns), received_ns);
  gk_frame &f = work_;
  const bool calibrating = calibrator_.running();
  std::uint32_t present = 0;
  calibration::RawUnitSample counts;
  calibration::UnitSample si;
  for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
    gk_unit_sample &out = f.units[seg];
    const int u = unit_of_segment_[seg];
    if (u < 0 || u >= raw.unit_count) {
      out = gk_unit_sample{};
      out.flags = GK_UNIT_FLAG_MISSING;
      out.q_world_from_imu[0] = 1.0f;
      continue;
    }
    const gk_proto_raw_unit &in = raw.units[u];
    std::copy(in.accel_lsb, in.accel_lsb + 3, counts.accel.begin());
    std::copy(in.gyro_lsb, in.gyro_lsb + 3, counts.gyro.begin());
    std::copy(in.mag_lsb, in.mag_lsb + 3, counts.mag.begin());
    calibration::convert_unit(counts, conversion_[static_cast<std::size_t>(u)], si);
    if (calibrating) {
      // The fits want the datasheet-scaled samples, whatever calibration is in use.
      calibration::convert_unit(counts, nominal_, nominal_si_[seg]);
      if ((in.status & (GK_PROTO_UNIT_MISSING | GK_PROTO_UNIT_MAG_MISSING)) == 0) {
        present |= 1u << seg;
      }
    }
    for (int a = 0; a < 3; ++a) {
      out.accel_m_s2[a] = static_cast<float>(si.accel_m_s2[a]);
      out.gyro_rad_s[a] = static_cast<float>(si.gyro_rad_s[a]);
      out.mag_uT[a] = static_cast<float>(si.mag_uT[a]);
    }
    out.flags = unit_flags(in.status, si.saturated) |
                (calibrated_[seg] ? 0u : std::uint32_t{GK_UNIT_FLAG_UNCALIBRATED});
    fuse(static_cast<std::size_t>(u), si, out, dt_s);
  }
  if (calibrating) calibrator_.add(nominal_si_, present, static_cast<double>(dt_s));
  publish_frame();
}

void Link::on_compact(const gk_proto_compact_samples &compact, std::int64_t received_ns) {
  // The whole frame is checked before any of it is used: a refused frame changes nothing (no
  // frame index, clock update or pose) and the next good one is used as usual. The decoder has
  // already counted its sequence number, so it shows as refused, not as lost.
  if (!device_time_usable(compact.t_us, compact.seq)) return;
  std::string refusal;
  if (compact.unit_count != info_.unit_count) {
    refusal = fmt::format("it carries {} units where the hello announced {}", compact.unit_count,
                          info_.unit_count);
  }
  for (std::size_t u = 0; refusal.empty() && u < compact.unit_count; ++u) {
    const gk_proto_compact_unit &in = compact.units[u];
    if (in.status & (GK_PROTO_UNIT_MISSING | GK_PROTO_UNIT_ORIENTATION_INVALID)) continue;
    float norm2 = 0.0f;
    for (const std::int16_t c : in.q_nav_from_imu_q14) {
      const auto v = static_cast<float>(gk_proto_q14_to_double(c));
      norm2 += v * v;
    }
    const float norm = std::sqrt(norm2);
    if (std::abs(norm - 1.0f) > kCompactNormTolerance) {
      const std::uint8_t seg = u < info_.unit_count ? info_.units[u].segment : 0xFF;
      refusal = fmt::format("unit {} ({}) has a quaternion of norm {:.4f}, not a rotation", u,
                            seg < GK_UNITS_PER_SIDE
                                ? skeleton::segment_name(static_cast<skeleton::Segment>(seg))
                                : std::string_view("no segment"),
                            norm);
    }
  }
  if (!refusal.empty()) {
    ++refused_frames_;
    if (log_this_refusal(refused_frames_)) {
      util::log_warning("{}: compact frame {} refused: {} ({} refused so far)", description_,
                        compact.seq, refusal, refused_frames_);
    }
    return;
  }
  const auto t_us = static_cast<std::int64_t>(compact.t_us);
  begin_frame(compact.seq, compact.unit_count, t_us, clock_.update(t_us * 1000, received_ns),
              received_ns);
  gk_frame &f = work_;
  for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
    gk_unit_sample &out = f.units[seg];
    out = gk_unit_sample{};  // no samples: the glove sent only the orientation
    out.q_world_from_imu[0] = 1.0f;
    const int u = unit_of_segment_[seg];
    if (u < 0 || u >= compact.unit_count) {
      out.flags = GK_UNIT_FLAG_MISSING | GK_UNIT_FLAG_NO_SENSOR_DATA;
      continue;
    }
    const gk_proto_compact_unit &in = compact.units[static_cast<std::size_t>(u)];
    out.flags = compact_unit_flags(in.status);
    if ((out.flags & GK_UNIT_FLAG_ORIENTATION_VALID) == 0) continue;
    // The glove's q_nav_from_imu: nav is East-North-Up, the engine's world frame (DESIGN.md),
    // so it is q_world_from_imu as the host's own filter gives it; renormalised after Q14.
    float q[4];
    float norm2 = 0.0f;
    for (int a = 0; a < 4; ++a) {
      q[a] = static_cast<float>(gk_proto_q14_to_double(in.q_nav_from_imu_q14[a]));
      norm2 += q[a] * q[a];
    }
    const float inv = 1.0f / std::sqrt(norm2);
    for (int a = 0; a < 4; ++a) out.q_world_from_imu[a] = q[a] * inv;
  }
  publish_frame();
}

void Link::use_calibration_locked(
    const std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &next,
    const std::array<bool, GK_UNITS_PER_SIDE> &calibrated) {
  calibration_ = next;
  calibrated_ = calibrated;
  // The filters restart from the new samples: their state (and the online hard-iron offset)
  // was learnt on the old scales and would take seconds to unlearn, drifting meanwhile.
  for (auto &filter : filters_) filter.reset();
  for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
    const int u = unit_of_segment_[seg];
    if (u >= 0)
      conversion_[static_cast<std::size_t>(u)] =
          calibration::UnitConversion::from(calibration_[seg]);
  }
  // The samples now have the new calibration's bias removed: the estimators start from it.
  restart_gyro_bias(gyro_bias_rate_hz_);
}

void Link::publish_frame() {
  const gk_frame &f = work_;
  silent_ns_ = 0;  // the data timeout counts from the last frame
  restarted_since_frame_ = false;
  {
    std::lock_guard lock(mutex_);
    latest_ = f;
    ++frames_;
    ++rate_window_frames_;
    for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg)
      flags_window_[seg] |= f.units[seg].flags;
  }
  published_.notify_all();
  if (due_pose_) apply_recorded_pose();
  PoseCalibrationChange change;
  const gk_hand_pose *pose = device_.poses_.on_frame(f, &change);
  // The one place a pose calibration takes effect (whoever set it): recorded at this frame.
  if (change.changed) {
    device_.record_calibration(*this, f.index, f.received_ns, RecordedCalibration::kPose,
                               &change.calibration);
  }
  device_.deliver(f);
  if (pose != nullptr) device_.deliver(*pose);
  update_calibration_cue();
}

void Link::update_calibration_cue() {
  if (!answers_commands_ || cue_refused_.load(std::memory_order_relaxed)) return;
  auto wanted = static_cast<gk_proto_calib_cue>(sensor_cue_.load(std::memory_order_acquire));
  if (device_.poses_.calibration_running()) {
    gk_calibration_status st{};
    st.struct_size = sizeof st;
    device_.poses_.calibration_status(side_, st);
    if (st.kind == GK_CALIBRATION_POSE) {
      // The side's stage (skeleton::PoseCalibrationStage): N-pose first, then the forward pose.
      wanted = st.done != 0   ? GK_PROTO_CUE_NONE
               : st.step == 0 ? GK_PROTO_CUE_N_POSE
                              : GK_PROTO_CUE_FORWARD_POSE;
    }
  }
  if (static_cast<std::uint8_t>(wanted) == sent_cue_) return;
  sent_cue_ = static_cast<std::uint8_t>(wanted);  // once, sent or not: no retry every frame
  gk_proto_packet cue{};
  cue.type = GK_PROTO_PKT_CMD_CALIB_CUE;
  cue.body.calib_cue.cue = static_cast<std::uint8_t>(wanted);
  try {
    send_packet(cue);  // the ACK is not waited for: this thread is the one that reads it
  } catch (const util::Error &e) {
    util::log_warning("{}", e.what());
  }
}

void Link::restart_gyro_bias(std::uint32_t rate_hz) {
  if (rate_hz == 0) rate_hz = 100;  // a hello without a rate: the estimators still run
  if (rate_hz != gyro_bias_rate_hz_) {
    calibration::GyroBiasParams params;
    params.rest.sample_rate_hz = static_cast<double>(rate_hz);
    for (auto &estimator : gyro_bias_) estimator = calibration::GyroBiasEstimator(params);
    gyro_bias_rate_hz_ = rate_hz;
  }
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    // By wire unit, as the filters; its segment says whether a calibration is in use. A feed's
    // samples come "calibrated" from the caller, but nothing says their gyro has no offset (a
    // raw IMU CSV from another tool): a feed learns every bias at its first hold.
    bool known = false;
    for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
      if (unit_of_segment_[seg] == static_cast<int>(u)) known = calibrated_[seg] && !feed_;
    }
    gyro_bias_[u].restart(Eigen::Vector3d::Zero(), known);
    gyro_bias_adoptions_[u] = 0;
  }
}

void Link::fuse(std::size_t unit, const calibration::UnitSample &si, gk_unit_sample &out,
                float dt_s) {
  fusion::Qekf<float> &filter = filters_[unit];
  fusion::QekfOutput<float> result;
  // The online gyro bias (calibration/gyro_bias.hpp, paper eq. 9 at every hold) is removed here,
  // before the filter, rather than handed to the filter's own bias state: that state is clipped
  // at 2 deg/s (QekfParams::gyro_bias_clip_rad_s, a bigger one there means a fault) and its rest
  // test compares the rate to it, so an uncalibrated MPU9250's offset of up to 5 deg/s per axis
  // would never be learnt there. The filter keeps estimating the small residual (drift between
  // holds), and every consumer of gk_unit_sample::gyro_rad_s (the pose calibration's stillness,
  // recordings of frames, applications) gets the corrected rate (docs/fusion.md, "Gyro bias").
  calibration::GyroBiasEstimator &bias = gyro_bias_[unit];
  bool at_rest = false;
  if ((out.flags &
       (GK_UNIT_FLAG_MISSING | GK_UNIT_FLAG_GYRO_SATURATED | GK_UNIT_FLAG_ACCEL_SATURATED)) == 0) {
    const bool was_known = bias.state().known;
    at_rest = bias.update(si.gyro_rad_s, si.accel_m_s2);
    if (bias.state().adoptions != gyro_bias_adoptions_[unit]) {
      gyro_bias_adoptions_[unit] = bias.state().adoptions;
      if (!was_known) {
        // The first estimate, taken at rest: the filter integrated the unknown bias (up to
        // 8.7 deg/s) since it started and is off by degrees. It restarts from the next sample,
        // at rest, where the accelerometer measures gravity alone: right at once, where the
        // accelerometer's correction would take seconds (and break the pose calibration's hold).
        filter.reset();
      } else {
        // A confirmed new bias (GyroBiasParams::jump_confirm_s): the filter's residual estimate
        // was learnt against the old one; it starts over from zero with its initial uncertainty.
        filter.restart_gyro_bias();
      }
    }
  }
  const Eigen::Vector3d gyro_corrected = bias.corrected(si.gyro_rad_s);
  for (int a = 0; a < 3; ++a) out.gyro_rad_s[a] = static_cast<float>(gyro_corrected[a]);
  if (at_rest) out.flags |= GK_UNIT_FLAG_AT_REST;
  const Eigen::Vector3f gyro = gyro_corrected.cast<float>();
  const Eigen::Vector3f accel = si.accel_m_s2.cast<float>();
  if (dt_s <= 0.0f) {
    // First frame: nothing to integrate yet; the filter initialises from the next sample on.
    out.q_world_from_imu[0] = 1.0f;
    out.q_world_from_imu[1] = out.q_world_from_imu[2] = out.q_world_from_imu[3] = 0.0f;
    return;
  }
  // A magnetometer value repeated from an earlier frame (AK8963 at 100 Hz) is not new
  // information: a 6D step then.
  if ((out.flags & (GK_UNIT_FLAG_STALE | GK_UNIT_FLAG_MAG_SATURATED | GK_UNIT_FLAG_MISSING)) == 0) {
    result = filter.update(gyro, accel, si.mag_uT.cast<float>(), dt_s);
  } else {
    result = filter.update(gyro, accel, dt_s);
  }
  const Eigen::Quaternionf &q = result.q_enu_from_imu;
  out.q_world_from_imu[0] = q.w();
  out.q_world_from_imu[1] = q.x();
  out.q_world_from_imu[2] = q.y();
  out.q_world_from_imu[3] = q.z();
  if (result.valid) out.flags |= GK_UNIT_FLAG_ORIENTATION_VALID;
  if (result.status & fusion::kStatusMagDisturbed) out.flags |= GK_UNIT_FLAG_MAG_DISTURBED;
  if (result.status & fusion::kStatusAtRest) out.flags |= GK_UNIT_FLAG_AT_REST;
}

void Link::update_stats_locked(std::int64_t now_ns) {
  const gk_proto_decoder_stats &d = decoder_.stats;
  stats_.side = side_;
  stats_.frames = frames_;
  stats_.bytes = d.bytes_in;
  stats_.crc_errors = d.crc_errors;
  stats_.framing_errors = d.framing_errors + d.oversize_frames + d.malformed + d.unknown_types +
                          d.version_mismatches + refused_frames_;
  stats_.bytes_skipped = d.bytes_skipped;
  stats_.gaps = d.seq_gaps;
  stats_.frames_lost = d.seq_missing;
  if (rate_window_start_ns_ == 0) rate_window_start_ns_ = now_ns;
  const std::int64_t span = now_ns - rate_window_start_ns_;
  if (span >= 1'000'000'000) {
    stats_.rate_hz = static_cast<double>(rate_window_frames_) * 1e9 / static_cast<double>(span);
    std::copy(flags_window_.begin(), flags_window_.end(), stats_.unit_flags);
    flags_window_.fill(0);
    rate_window_frames_ = 0;
    rate_window_start_ns_ = now_ns;
  }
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
      device_.record(index_, received_ns, bytes);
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
      // changes with ended_, under its lock: a waiter woken with GK_ERROR_DISCONNECTED finds it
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
      device_.poses_.set_streaming(side_, false);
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
    // GK_ERROR_DISCONNECTED finds the new state, and the link callback (after) finds wait()
    // answering GK_ERROR_DISCONNECTED.
    std::lock_guard lock(mutex_);
    if (disconnect) ++stats_.disconnects;
    gk_proto_decoder_finish(&decoder_);
    update_stats_locked(now_ns);
    ended_ = true;  // wait() answers GK_ERROR_DISCONNECTED until frames come again
    changed = store_link_state(state);
  }
  published_.notify_all();
  device_.poses_.set_streaming(side_, false);
  down_ = true;
  // The dead port is released at once: it holds an flock, which would refuse the reopen of
  // the same device file.
  if (reopen_) stream_->close();
  if (changed) announce_link_state(state, why);
}

bool Link::wait_for_stop(std::int64_t ns) {
  std::unique_lock lock(stop_mutex_);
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
  device_.deliver_link(side_, state, message);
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
    device_.poses_.set_streaming(side_, true);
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
    device_.record(index_, received_ns, buffer.first(r.bytes));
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
    util::raise(GK_ERROR_DISCONNECTED, "{}: the link is gone and this transport cannot be reopened",
                description_);
  }
  // Down but reopenable: the stream thread starts in its reconnect loop (START follows the
  // hello); the state stays DISCONNECTED until the glove is back.
  if (!down_) send_command(GK_PROTO_PKT_CMD_START);
  {
    std::lock_guard lock(mutex_);
    ended_ = down_;
  }
  if (!down_) {
    device_.poses_.set_streaming(side_, true);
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
    std::lock_guard lock(stop_mutex_);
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
  device_.poses_.set_streaming(side_, false);
  // DISCONNECTED, WRONG_GLOVE and ENDED stay: they say what the link is, started or not.
  if (link_state() == GK_LINK_STATE_STREAMING)
    set_link_state(GK_LINK_STATE_CONNECTED, fmt::format("{}: stopped", description_));
}

gk_proto_device_info Link::info() const {
  std::lock_guard lock(info_mutex_);
  return info_;
}

void Link::glove_info(gk_glove_info &out) const {
  const gk_proto_device_info in = info();  // a copy (the stream thread may replace it)
  out.side = side_;
  std::snprintf(out.serial, sizeof out.serial, "%s", in.serial);
  out.firmware_version =
      util::pack_saturated({in.firmware_major, in.firmware_minor, in.firmware_patch});
  out.hardware_id = in.hardware_id;
  out.protocol_version = GK_MAKE_VERSION(in.protocol_major, in.protocol_minor, 0);
  out.unit_count = in.unit_count;
  out.rate_hz = static_cast<float>(in.sample_rate_hz);
  out.gyro_range_rad_s = static_cast<float>(in.gyro_range_dps * calibration::kRadPerDeg);
  out.accel_range_m_s2 = static_cast<float>(in.accel_range_g * calibration::kStandardGravity_m_s2);
}

gk_result Link::latest(gk_frame &out) const {
  std::lock_guard lock(mutex_);
  if (frames_ == 0) return GK_ERROR_TIMEOUT;
  out = latest_;
  return GK_OK;
}

gk_result Link::wait(std::uint64_t after_index, std::int64_t timeout_ns, gk_frame &out) const {
  std::unique_lock lock(mutex_);
  const auto ready = [&] { return frames_ > after_index || ended_; };
  if (!ready() && timeout_ns > 0) {
    published_.wait_for(lock, std::chrono::nanoseconds(timeout_ns), ready);
  }
  if (frames_ > after_index) {
    out = latest_;
    return GK_OK;
  }
  return ended_ ? GK_ERROR_DISCONNECTED : GK_ERROR_TIMEOUT;
}

void Link::stats(gk_stats &out) const {
  std::lock_guard lock(mutex_);
  out = stats_;
}

bool Link::finish_calibration(std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &next,
                              std::array<bool, GK_UNITS_PER_SIDE> &accepted,
                              gk_calibration_unit_result (&units)[GK_UNITS_PER_SIDE],
                              std::string &message) {
  {
    // The calibrations in use (written by the stream thread only when a run was applied, which
    // cannot happen while this run is being finished).
    std::lock_guard lock(pending_mutex_);
    next = have_pending_.load() ? pending_calibration_ : calibration_;
  }
  return calibrator_.finish(ranges_, next, accepted, units, message);
}

void Link::apply_calibration(
    const std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &next,
    const std::array<bool, GK_UNITS_PER_SIDE> &accepted, bool mark_calibrated) {
  std::lock_guard lock(pending_mutex_);
  pending_calibration_ = next;
  pending_calibrated_ = have_pending_.load() ? pending_calibrated_ : calibrated_;
  if (mark_calibrated) {
    for (std::size_t s = 0; s < GK_UNITS_PER_SIDE; ++s) {
      if (accepted[s]) pending_calibrated_[s] = true;
    }
  }
  have_pending_.store(true, std::memory_order_release);
}

void Link::replace_calibration(
    const std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &next,
    const std::array<bool, GK_UNITS_PER_SIDE> &calibrated) {
  std::lock_guard lock(pending_mutex_);
  pending_calibration_ = next;
  pending_calibrated_ = calibrated;
  have_pending_.store(true, std::memory_order_release);
}

void Link::active_calibration(std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &out,
                              std::array<bool, GK_UNITS_PER_SIDE> &calibrated) const {
  std::lock_guard lock(pending_mutex_);
  const bool pending = have_pending_.load(std::memory_order_acquire);
  out = pending ? pending_calibration_ : calibration_;
  calibrated = pending ? pending_calibrated_ : calibrated_;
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

std::unique_ptr<Device> Device::open(const std::string &uri) {
  // No transport and no stored calibration: what is pushed is all there is (device/feed.cpp).
  if (is_feed_uri(uri)) return open_feed(uri);
  const bool load = loads_stored_calibration(uri);
  const gk_proto_mode mode = requested_mode(uri);
  std::vector<std::unique_ptr<transport::ByteStream>> streams = open_streams(uri);
  std::vector<StreamOpener> reopen;
  // Each transport says how it comes back (ByteStream::reopener()): serial:// and hid:// do,
  // a recording and the simulator do not.
  for (const auto &stream : streams) reopen.push_back(stream->reopener());
  std::unique_ptr<Device> device = from_streams(std::move(streams), std::move(reopen), load, mode);
  // A recording's own calibration, or the one asked for instead (device/replay_calibration.cpp).
  if (is_replay_uri(uri)) device->use_replay_calibration(uri);
  return device;
}

std::unique_ptr<Device> Device::from_streams(
    std::vector<std::unique_ptr<transport::ByteStream>> streams, std::vector<StreamOpener> reopen,
    bool load, gk_proto_mode mode) {
  if (streams.empty()) util::raise(GK_ERROR_INVALID_ARGUMENT, "a device needs at least one stream");
  std::unique_ptr<Device> device(new Device());
  for (std::size_t i = 0; i < streams.size(); ++i) {
    if (!streams[i]) util::raise(GK_ERROR_INVALID_ARGUMENT, "stream {} is null", i);
    device->links_.push_back(
        std::make_unique<Link>(*device, device->links_.size(), std::move(streams[i]),
                               i < reopen.size() ? reopen[i] : StreamOpener{}));
  }
  const std::string what = device->links_.front()->describe();
  for (auto &link : device->links_) link->handshake();
  // Compact mode when asked for (after the hello, before anything else is asked); a glove that
  // says it is in another mode than asked (left so by an earlier session) is set back.
  for (auto &link : device->links_) {
    if (link->answers_commands() &&
        (mode != GK_PROTO_MODE_RAW || link->info().mode != GK_PROTO_MODE_RAW)) {
      link->set_mode(mode);
    }
  }
  for (std::size_t i = 0; i < device->links_.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (device->links_[i]->side() == device->links_[j]->side()) {
        util::raise(GK_ERROR_PROTOCOL, "{}: two gloves both say they are the {} side", what,
                    device->links_[i]->side() == GK_SIDE_LEFT ? "left" : "right");
      }
    }
    device->poses_.set_present(device->links_[i]->side(), true);
  }
  // Each glove's stored calibration (docs/calibration.md "Where the calibration is kept"). A
  // missing file means factory; an unusable one is left as it is, the glove opens uncalibrated,
  // and gk_calibration_get_info() says why.
  const store::CalibrationStore::OpenResult opened = store::CalibrationStore::from_environment();
  std::lock_guard lock(device->calibration_mutex_);  // for the rules; nobody else has it yet
  for (auto &link : device->links_) {
    StoredSide &st = device->stored_[static_cast<std::size_t>(link->side())];
    if (!opened.store) {
      st.message = opened.error->message;
      util::log_warning("{}: no stored calibration: {}", link->describe(), st.message);
      continue;
    }
    st.path = opened.store->path_for(link->info().serial, to_skeleton_side(link->side()));
    if (!load) continue;
    if (auto error = device->load_side_locked(*opened.store, *link);
        error && error->code != store::StoreErrorCode::NotFound) {
      util::log_warning("{}: stored calibration not used, the glove opens uncalibrated: {}",
                        link->describe(), error->message);
    }
  }
  device->publish_sources_locked();
  return device;
}

Device::~Device() {
  {
    // No link callback from gk_device_close(): its handle is being destroyed.
    std::lock_guard lock(callback_mutex_);
    link_callback_ = nullptr;
  }
  stop();
  std::lock_guard lock(record_mutex_);
  recording_.store(false);
  if (recorder_.is_open() && !recorder_.close()) util::log_error("{}", recorder_.error());
}

void Device::start() {
  std::lock_guard lock(control_mutex_);
  if (started_) util::raise(GK_ERROR_BAD_STATE, "the device is already started");
  for (auto &link : links_) link->start();
  started_ = true;
}

void Device::stop() {
  std::lock_guard lock(control_mutex_);
  for (auto &link : links_) link->stop();
  started_ = false;
}

Link *Device::link(gk_side side) {
  for (auto &l : links_) {
    if (l->side() == side) return l.get();
  }
  return nullptr;
}

const Link *Device::link(gk_side side) const {
  for (const auto &l : links_) {
    if (l->side() == side) return l.get();
  }
  return nullptr;
}

void Device::set_frame_callback(gk_frame_callback callback, void *payload) {
  std::lock_guard lock(callback_mutex_);  // waits for a running callback to return
  callback_ = callback;
  callback_payload_ = payload;
}

void Device::set_link_callback(gk_link_callback callback, void *payload) {
  std::lock_guard lock(callback_mutex_);  // waits for a running callback to return
  link_callback_ = callback;
  link_callback_payload_ = payload;
}

void Device::deliver_link(gk_side side, gk_link_state state, const std::string &message) {
  std::lock_guard lock(callback_mutex_);
  if (link_callback_ != nullptr)
    link_callback_(handle_, side, state, message.c_str(), link_callback_payload_);
}

void Device::deliver(const gk_frame &frame) {
  std::lock_guard lock(callback_mutex_);
  if (callback_ != nullptr) callback_(handle_, &frame, callback_payload_);
}

void Device::calibration_start(gk_calibration_kind kind, std::uint32_t flags) {
  std::lock_guard lock(calibration_mutex_);
  if (sensor_run_ != GK_CALIBRATION_NONE || poses_.calibration_running()) {
    util::raise(GK_ERROR_BAD_STATE, "a calibration is already running (finish or cancel it)");
  }
  if ((flags & GK_CALIBRATION_FLAG_FACTORY) != 0 && kind != GK_CALIBRATION_SENSORS) {
    util::raise(GK_ERROR_INVALID_ARGUMENT,
                "GK_CALIBRATION_FLAG_FACTORY applies to GK_CALIBRATION_SENSORS only");
  }
  if (kind == GK_CALIBRATION_POSE) {
    poses_.calibration_start((flags & GK_CALIBRATION_FLAG_AUTO_FINISH) != 0);
    return;
  }
  if ((flags & GK_CALIBRATION_FLAG_AUTO_FINISH) != 0) {
    util::raise(GK_ERROR_INVALID_ARGUMENT,
                "GK_CALIBRATION_FLAG_AUTO_FINISH applies to GK_CALIBRATION_POSE only");
  }
  const bool factory = (flags & GK_CALIBRATION_FLAG_FACTORY) != 0;
  if (factory) {
    for (const auto &link : links_) {
      if (link->answers_commands()) continue;
      util::raise(GK_ERROR_BAD_STATE,
                  "{}: a factory calibration is written into the glove's flash, and this glove "
                  "takes no commands (a recording)",
                  link->describe());
    }
  }
  if (is_feed()) {
    util::raise(GK_ERROR_BAD_STATE,
                "a feed:// device takes calibrated samples: sensor calibration is for gloves");
  }
  for (const auto &link : links_) {
    if (!link->compact()) continue;
    util::raise(GK_ERROR_BAD_STATE,
                "{}: the {} glove streams compact frames (mode=compact: orientations fused on the "
                "glove), which carry no raw samples; {} calibration needs them: open the glove "
                "without mode=compact (docs/transports.md, \"Compact mode\")",
                link->describe(), side_name(link->side()),
                kind == GK_CALIBRATION_SENSORS ? "sensor" : "gyro-bias");
  }
  factory_run_ = factory;
  for (auto &link : links_) {
    link->calibrator().start(kind, link->info().sample_rate_hz);
    link->set_sensor_cue(kind == GK_CALIBRATION_SENSORS ? GK_PROTO_CUE_SENSOR_SWEEP
                                                        : GK_PROTO_CUE_KEEP_STILL);
  }
  sensor_run_ = kind;
  util::log_info("{} calibration started", factory                          ? "factory sensor"
                                           : kind == GK_CALIBRATION_SENSORS ? "sensor"
                                                                            : "gyro bias");
}

void Device::calibration_status(gk_side side, gk_calibration_status &out) const {
  const std::uint32_t size = out.struct_size;
  out = gk_calibration_status{};
  out.struct_size = size;
  out.side = side;
  if (poses_.calibration_running()) {
    poses_.calibration_status(side, out);
    return;
  }
  const Link *l = link(side);
  if (l != nullptr) l->calibrator().status(out);
}

void Device::calibration_unit_detail(gk_side side, std::size_t segment,
                                     gk_calibration_unit_detail &out) const {
  const std::uint32_t size = out.struct_size;
  out = gk_calibration_unit_detail{};
  out.struct_size = size;
  out.side = side;
  out.segment = static_cast<gk_segment>(segment);
  const Link *l = link(side);
  if (l == nullptr) return;
  l->calibrator().unit_detail(segment, out);
  if (poses_.calibration_running()) {
    // The holds are whole-side events: the unit's live figures are its side's.
    gk_calibration_status st{};
    st.struct_size = sizeof st;
    poses_.calibration_status(side, st);
    out.kind = GK_CALIBRATION_POSE;
    out.progress = st.units[segment].progress;
    out.done = st.units[segment].done;
    out.samples = static_cast<std::uint32_t>(st.frames);
  }
}

bool Device::calibration_finish(gk_calibration_report &report) {
  if (poses_.calibration_running()) return poses_.calibration_finish(report);
  std::lock_guard lock(calibration_mutex_);
  if (sensor_run_ == GK_CALIBRATION_NONE)
    util::raise(GK_ERROR_BAD_STATE, "no calibration is running");
  const std::uint32_t size = report.struct_size;
  report = gk_calibration_report{};
  report.struct_size = size;
  report.kind = sensor_run_;
  struct Outcome {
    std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> next{};
    std::array<bool, GK_UNITS_PER_SIDE> accepted{};
  };
  std::vector<Outcome> outcomes(links_.size());
  std::string message;
  bool ok = true;
  for (std::size_t i = 0; i < links_.size(); ++i) {
    Link &l = *links_[i];
    const auto s = static_cast<std::size_t>(l.side());
    report.side_present[s] = 1;
    std::string why;
    if (!l.finish_calibration(outcomes[i].next, outcomes[i].accepted, report.units[s], why)) {
      ok = false;
      if (!message.empty()) message += '\n';
      message += fmt::format("{} side: {}", l.side() == GK_SIDE_LEFT ? "left" : "right", why);
    }
  }
  const std::size_t n = std::min(message.size(), sizeof report.message - 1);
  std::copy_n(message.data(), n, report.message);
  report.message[n] = '\0';
  if (ok) {
    const std::string now_utc = store::utc_iso8601(std::chrono::system_clock::now());
    for (std::size_t i = 0; i < links_.size(); ++i) {
      links_[i]->apply_calibration(outcomes[i].next, outcomes[i].accepted,
                                   sensor_run_ == GK_CALIBRATION_SENSORS);
      links_[i]->calibrator().cancel();
      links_[i]->set_sensor_cue(GK_PROTO_CUE_NONE);
      const auto s = static_cast<std::size_t>(links_[i]->side());
      StoredSide &st = stored_[s];
      st.source = GK_CALIBRATION_SOURCE_SESSION;
      st.created_utc = now_utc;
      st.unsaved = true;
      if (sensor_run_ == GK_CALIBRATION_SENSORS) {
        // The fits' quality figures, kept with the calibration in the stored file.
        for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
          if (!outcomes[i].accepted[u]) continue;
          gk_calibration_unit_detail d{};
          d.struct_size = sizeof d;
          links_[i]->calibrator().unit_detail(u, d);
          store::UnitQuality q;
          q.accel_residual_rms_fraction = static_cast<double>(d.accel_residual);
          q.mag_residual_rms_fraction = static_cast<double>(d.mag_residual);
          q.accel_coverage_fraction =
              std::clamp(static_cast<double>(d.result_accel_coverage), 0.0, 1.0);
          q.mag_coverage_fraction =
              std::clamp(static_cast<double>(d.result_mag_coverage), 0.0, 1.0);
          q.accepted = true;
          st.quality[u] = q;
        }
      }
    }
    report.ok = 1;
    sensor_run_ = GK_CALIBRATION_NONE;
    publish_sources_locked();
    util::log_info("calibration applied");
    if (factory_run_) {
      // The production line's step: the result goes into each glove's flash only, marked as
      // the glove's factory calibration (docs/sensor-calibration.md "Factory calibration").
      factory_run_ = false;
      std::string errors;
      for (auto &link : links_) {
        StoredSide &st = stored_[static_cast<std::size_t>(link->side())];
        std::string why;
        if (write_device_copy(*link, factory_record_locked(*link), why)) {
          st.source = GK_CALIBRATION_SOURCE_DEVICE_FACTORY;
          st.created_utc = now_utc;
          st.unsaved = false;
          st.device_copy = true;
          util::log_info("{}: {} glove factory calibration written into its flash",
                         link->describe(), side_name(link->side()));
        } else {
          append_line(errors, why);
        }
      }
      sensor_report_ = report;
      have_sensor_report_ = true;
      sensor_report_seq_ = next_report_sequence();
      if (!errors.empty()) {
        util::raise(GK_ERROR_IO,
                    "the factory calibration is applied for this session only, a glove did not "
                    "store it: {}",
                    errors);
      }
      return true;
    }
  } else {
    for (auto &link : links_) link->calibrator().restart();
    util::log_warning("calibration refused:\n{}", message);
  }
  sensor_report_ = report;
  have_sensor_report_ = true;
  sensor_report_seq_ = next_report_sequence();
  return ok;
}

void Device::calibration_cancel() {
  if (poses_.calibration_running()) {
    poses_.calibration_cancel();
    return;
  }
  std::lock_guard lock(calibration_mutex_);
  if (sensor_run_ == GK_CALIBRATION_NONE)
    util::raise(GK_ERROR_BAD_STATE, "no calibration is running");
  for (auto &link : links_) {
    link->calibrator().cancel();
    link->set_sensor_cue(GK_PROTO_CUE_NONE);
  }
  sensor_run_ = GK_CALIBRATION_NONE;
  factory_run_ = false;
}

bool Device::calibration_report(gk_calibration_report &out) const {
  gk_calibration_report pose{};
  pose.struct_size = out.struct_size;
  std::uint64_t pose_seq = 0;
  const bool have_pose = poses_.last_report(pose, &pose_seq);
  std::lock_guard lock(calibration_mutex_);
  if (have_sensor_report_ && (!have_pose || sensor_report_seq_ > pose_seq)) {
    const std::uint32_t size = out.struct_size;
    out = sensor_report_;
    out.struct_size = size;
    return true;
  }
  if (!have_pose) return false;
  out = pose;
  return true;
}

void Device::require_no_run_locked(const char *what) const {
  if (sensor_run_ != GK_CALIBRATION_NONE || poses_.calibration_running()) {
    util::raise(GK_ERROR_BAD_STATE,
                "cannot {} the calibration while a calibration run is going (finish or cancel it)",
                what);
  }
}

void Device::sync_pose_runs_locked() const {
  std::chrono::system_clock::time_point when;
  const std::uint64_t runs = poses_.applied_runs(&when);
  if (runs == seen_pose_runs_) return;
  seen_pose_runs_ = runs;
  for (const auto &link : links_) {
    StoredSide &st = stored_[static_cast<std::size_t>(link->side())];
    st.pose_source = GK_CALIBRATION_SOURCE_SESSION;
    st.pose_created_utc = store::utc_iso8601(when);
    st.unsaved = true;
  }
  publish_sources_locked();
}

std::optional<store::StoreError> Device::load_side_locked(const store::CalibrationStore &store,
                                                          Link &link) {
  const gk_side side = link.side();
  StoredSide &st = stored_[static_cast<std::size_t>(side)];
  const std::string serial = link.info().serial;
  st.path = store.path_for(serial, to_skeleton_side(side));
  if (serial.empty()) {
    return store::StoreError{
        store::StoreErrorCode::NotFound,
        fmt::format(
            "{}: the {} glove reports no serial number, so no stored calibration is its own",
            link.describe(), side_name(side))};
  }
  store::LoadResult host = store.load(serial, to_skeleton_side(side));
  std::optional<StoredCopy> host_copy;
  if (host.record) host_copy = StoredCopy{std::move(*host.record), GK_CALIBRATION_SOURCE_HOST_FILE};
  // The glove's own copy (its flash, issue 6 item 3), read over the link; choose_newer() picks
  // the newer of the two, so a glove calibrated on another PC brings its calibration along.
  std::string device_why;
  std::optional<StoredCopy> device_copy;
  if (std::optional<store::CalibrationRecord> r = read_device_copy(link, device_why)) {
    const gk_calibration_source source =
        r->factory ? GK_CALIBRATION_SOURCE_DEVICE_FACTORY : GK_CALIBRATION_SOURCE_DEVICE;
    device_copy = StoredCopy{std::move(*r), source};
  }
  st.device_copy = device_copy.has_value();
  std::optional<StoredCopy> chosen = choose_newer(std::move(host_copy), std::move(device_copy));
  std::string refused;  // the copies' problems, also when the other copy is used instead
  if (host.error && host.error->code != store::StoreErrorCode::NotFound) {
    refused = host.error->message;
  }
  // Damage the file survived (a block of lengths read as absent): said whichever copy is used.
  for (const std::string &w : host.warnings) {
    util::log_warning("{}", w);
    append_line(refused, w);
  }
  if (!device_why.empty()) append_line(refused, device_why);
  {
    // Protocol 1.2: the firmware's own check of the copy it fuses with in compact mode.
    const gk_proto_device_info info = link.info();
    if (gk_proto_device_info_has_unit_state(&info) && info.calib_problem.status != 0) {
      append_line(refused,
                  fmt::format("{}: {}", link.describe(), firmware_calibration_refusal(info)));
    }
  }
  if (!chosen) {
    st.message = refused;
    if (host.error) return host.error;
    return store::StoreError{store::StoreErrorCode::NotFound,
                             fmt::format("{}: no calibration file", st.path.string())};
  }
  const store::CalibrationRecord &record = chosen->record;
  const std::string where =
      chosen->source == GK_CALIBRATION_SOURCE_HOST_FILE ? st.path.string()
      : chosen->source == GK_CALIBRATION_SOURCE_DEVICE_FACTORY
          ? fmt::format("{} (the glove's factory calibration)", link.describe())
          : fmt::format("{} (the glove's own copy)", link.describe());
  if (auto why = mismatch_with_glove(record, link.ranges())) {
    store::StoreError error{store::StoreErrorCode::OtherDevice, fmt::format("{}: {}", where, *why)};
    append_line(refused, error.message);
    st.message = refused;
    return error;
  }
  // The pose first: it is the part that can still be refused (skeleton::validate), and then
  // nothing of the record is applied.
  if (record.pose) {
    try {
      poses_.set_calibration(side, record.pose->calibration);
    } catch (const util::Error &e) {
      store::StoreError error{store::StoreErrorCode::Corrupt,
                              fmt::format("{}: {}", where, e.what())};
      append_line(refused, error.message);
      st.message = refused;
      return error;
    }
    restore_body_locked(side, record.pose->measurements, record.pose->geometry, where, refused);
  } else {
    poses_.clear_calibration(side);
  }
  std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> next{};
  std::array<bool, GK_UNITS_PER_SIDE> calibrated{};
  bool any_unit = false;
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    // A record carries the ASA it was fitted with; a unit without one gets the device's.
    next[u] = record.units[u] ? record.units[u]->calibration : link.nominal_calibration(u);
    calibrated[u] = record.units[u].has_value();
    st.quality[u] = record.units[u] ? record.units[u]->quality : store::UnitQuality{};
    any_unit = any_unit || calibrated[u];
  }
  link.replace_calibration(next, calibrated);
  st.source = any_unit ? chosen->source : GK_CALIBRATION_SOURCE_FACTORY;
  st.created_utc = any_unit ? record.created_utc : std::string();
  st.pose_source = record.pose ? chosen->source : GK_CALIBRATION_SOURCE_FACTORY;
  st.pose_created_utc = record.pose ? record.pose->created_utc : std::string();
  st.unsaved = false;
  st.message = refused;
  publish_sources_locked();
  util::log_info("{}: {} glove calibration from {} ({} units{}, made {})", link.describe(),
                 side_name(side), where, std::count(calibrated.begin(), calibrated.end(), true),
                 record.pose ? ", pose" : "", record.created_utc);
  return std::nullopt;
}

void Device::restore_body_locked(gk_side side,
                                 const std::optional<skeleton::BodyMeasurements> &measurements,
                                 const std::optional<skeleton::HandGeometry> &geometry,
                                 const std::string &where, std::string &refused) {
  // A file of schema 1.0 has neither block: the lengths in use stay (the defaults, unless the
  // application set its own). A block without the other: the measurements bring their default
  // hand; a hand alone keeps the measurements in use for the arm.
  if (!measurements && !geometry) return;
  const skeleton::BodyMeasurements m = measurements ? *measurements : poses_.measurements();
  const skeleton::HandGeometry g =
      geometry ? *geometry : skeleton::HandGeometry::from_measurements(m);
  try {
    poses_.restore_body(side, m, g);
  } catch (const util::Error &e) {
    // The reader validated both blocks; this guards a file of a newer library's wider ranges.
    const std::string why = fmt::format(
        "{}: the stored lengths are not used ({}); the lengths in use stay", where, e.what());
    util::log_warning("{}", why);
    append_line(refused, why);
  }
}

store::CalibrationRecord Device::record_of_locked(const Link &link) const {
  const gk_side side = link.side();
  const StoredSide &st = stored_[static_cast<std::size_t>(side)];
  store::CalibrationRecord record;
  record.serial = link.info().serial;
  record.side = to_skeleton_side(side);
  record.library_version = store::library_version_string();
  record.firmware_version = firmware_version_string(link.info());
  record.hardware_id = link.info().hardware_id;
  std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> active{};
  std::array<bool, GK_UNITS_PER_SIDE> calibrated{};
  link.active_calibration(active, calibrated);
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    if (!calibrated[u]) continue;
    store::UnitRecord unit{active[u], st.quality[u]};
    // A calibrated unit was accepted by its run; its bias is the one in use (a later gyro-bias
    // run refreshes it).
    unit.quality.accepted = true;
    unit.quality.reason.clear();
    unit.quality.gyro_bias_norm_rad_s = active[u].gyro.bias.norm();
    record.units[u] = std::move(unit);
  }
  if (std::optional<skeleton::SideCalibration> pose = poses_.calibration(side)) {
    // With the lengths the pose is solved with (docs/body-model.md "Saved with the
    // calibration").
    record.pose = store::PoseRecord{st.pose_created_utc, *pose, poses_.measurements(),
                                    poses_.hand_geometry(side)};
  }
  // When the calibration was made: the newer of its parts (the fixed-width form orders as time).
  record.created_utc = std::max(st.created_utc, st.pose_created_utc);
  if (record.pose && record.pose->created_utc.empty())
    record.pose->created_utc = record.created_utc;
  if (record.created_utc.empty()) {
    record.created_utc = store::utc_iso8601(std::chrono::system_clock::now());
  }
  return record;
}

void Device::reset_side_locked(Link &link) {
  std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> nominal{};
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) nominal[u] = link.nominal_calibration(u);
  link.replace_calibration(nominal, std::array<bool, GK_UNITS_PER_SIDE>{});
  poses_.clear_calibration(link.side());
  StoredSide &st = stored_[static_cast<std::size_t>(link.side())];
  const std::filesystem::path path = st.path;
  st = StoredSide{};
  st.path = path;
  publish_sources_locked();
}

store::CalibrationRecord Device::factory_record_locked(const Link &link) const {
  // The glove's sensor calibration as record_of_locked() stores it, without the pose (a mounting
  // belongs to a wearer, not to the glove) and dated by the factory run alone.
  store::CalibrationRecord record = record_of_locked(link);
  record.pose.reset();
  record.created_utc = stored_[static_cast<std::size_t>(link.side())].created_utc;
  record.factory = true;
  return record;
}

void Device::calibration_info(gk_side side, gk_calibration_info &out) const {
  const std::uint32_t size = out.struct_size;
  out = gk_calibration_info{};
  out.struct_size = size;
  out.side = side;
  const Link *l = link(side);
  if (l == nullptr) return;
  std::lock_guard lock(calibration_mutex_);
  sync_pose_runs_locked();
  std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> active{};
  std::array<bool, GK_UNITS_PER_SIDE> calibrated{};
  l->active_calibration(active, calibrated);
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    if (calibrated[u]) out.calibrated_units |= 1u << u;
  }
  out.has_pose = poses_.calibrated(side) ? 1u : 0u;
  const StoredSide &st = stored_[static_cast<std::size_t>(side)];
  out.source = st.source;
  out.pose_source = out.has_pose != 0 ? st.pose_source : GK_CALIBRATION_SOURCE_FACTORY;
  out.unsaved = st.unsaved ? 1u : 0u;
  copy_text(out.created_utc, std::max(st.created_utc, st.pose_created_utc));
  copy_text(out.path, st.path.string());
  out.device_copy = st.device_copy ? 1u : 0u;
  copy_text(out.message, st.message);
}

void Device::calibration_save(const std::optional<std::string> &directory) {
  std::lock_guard lock(calibration_mutex_);
  require_no_run_locked("save");
  sync_pose_runs_locked();
  const store::CalibrationStore store = open_store(directory);
  std::string errors;
  std::optional<gk_result> code;
  bool saved_any = false;
  for (auto &l : links_) {
    StoredSide &st = stored_[static_cast<std::size_t>(l->side())];
    const store::CalibrationRecord record = record_of_locked(*l);
    const bool has_units = std::any_of(record.units.begin(), record.units.end(),
                                       [](const auto &u) { return u.has_value(); });
    if (!has_units && !record.pose) {
      util::log_info("{}: the {} glove has no calibration to save", l->describe(),
                     side_name(l->side()));
      continue;
    }
    if (auto error = store.save(record)) {
      append_line(errors, error->message);
      if (!code) code = store::to_gk_result(error->code);
      continue;
    }
    // The glove's own copy, after the host file: a glove that cannot take it (a recording, no
    // flash, a refusal) still has the host file, and the message says why.
    saved_any = true;
    std::string device_why;
    const bool on_glove = l->answers_commands() && write_device_copy(*l, record, device_why);
    if (on_glove) {
      st.device_copy = true;
    } else if (l->answers_commands()) {
      util::log_warning("{}: the {} glove's own copy was not written: {}", l->describe(),
                        side_name(l->side()), device_why);
    }
    st.path = store.path_for(record.serial, record.side);
    if (has_units) st.source = GK_CALIBRATION_SOURCE_HOST_FILE;
    if (record.pose) st.pose_source = GK_CALIBRATION_SOURCE_HOST_FILE;
    st.unsaved = false;
    st.message.clear();
    if (!on_glove && l->answers_commands()) {
      st.message = fmt::format("the glove's own copy was not written: {}", device_why);
    }
    util::log_info("{}: {} glove calibration saved to {}{}", l->describe(), side_name(l->side()),
                   st.path.string(), on_glove ? " and to the glove" : "");
  }
  publish_sources_locked();
  if (code) util::raise(*code, "{}", errors);
  if (!saved_any) {
    util::raise(
        GK_ERROR_BAD_STATE,
        "no glove has a calibration to save: run a calibration first (docs/calibration.md)");
  }
}

void Device::calibration_load(const std::optional<std::string> &directory) {
  std::lock_guard lock(calibration_mutex_);
  require_no_run_locked("load");
  sync_pose_runs_locked();
  const store::CalibrationStore store = open_store(directory);
  std::string errors;
  std::optional<gk_result> worst;  // an unusable copy outranks a missing one
  for (auto &l : links_) {
    auto error = load_side_locked(store, *l);
    if (!error) continue;
    const gk_result code = store::to_gk_result(error->code);
    if (error->code == store::StoreErrorCode::NotFound) {
      append_line(errors, fmt::format("{} (the {} glove keeps what it had)", error->message,
                                      side_name(l->side())));
      if (!worst) worst = code;
    } else {
      append_line(errors, fmt::format("{} (the file is left as it was; the {} glove keeps what it "
                                      "had)",
                                      error->message, side_name(l->side())));
      if (!worst || *worst == GK_ERROR_NOT_FOUND) worst = code;
    }
  }
  if (worst) util::raise(*worst, "{}", errors);
}

void Device::calibration_reset(const std::optional<std::string> &directory) {
  std::lock_guard lock(calibration_mutex_);
  require_no_run_locked("reset");
  sync_pose_runs_locked();
  const store::CalibrationStore store = open_store(directory);
  std::string errors;
  std::optional<gk_result> code;
  for (auto &l : links_) {
    reset_side_locked(*l);
    // The glove's own copy goes too, or it would come back at the next open.
    if (const DeviceCopyResult cleared = clear_device_copy(*l);
        !cleared.ok() && cleared.status != DeviceCopyStatus::NotAsked) {
      append_line(errors, cleared.message);
      if (!code) code = GK_ERROR_IO;
    }
    const std::string serial = l->info().serial;
    if (serial.empty()) continue;
    stored_[static_cast<std::size_t>(l->side())].path =
        store.path_for(serial, to_skeleton_side(l->side()));
    if (auto error = store.reset(serial, to_skeleton_side(l->side()));
        error && error->code != store::StoreErrorCode::NotFound) {
      append_line(errors, error->message);
      if (!code) code = store::to_gk_result(error->code);
    }
  }
  util::log_info("calibration reset to factory");
  if (code) util::raise(*code, "{}", errors);
}

void Device::set_pose_callback(gk_pose_callback callback, void *payload) {
  std::lock_guard lock(callback_mutex_);
  pose_callback_ = callback;
  pose_callback_payload_ = payload;
}

void Device::deliver(const gk_hand_pose &pose) {
  std::lock_guard lock(callback_mutex_);
  if (pose_callback_ != nullptr) pose_callback_(handle_, &pose, pose_callback_payload_);
}

void Link::apply_recorded_pose() {
  const std::optional<skeleton::SideCalibration> pose = *due_pose_;
  due_pose_.reset();
  // The recording's pose calibration replaces whatever a pose calibration run started on the
  // replay would find: the live run used this one from this frame on.
  if (device_.poses_.calibration_running()) {
    try {
      device_.poses_.calibration_cancel();
      util::log_info(
          "{}: the recording's pose calibration applies from frame {}; the pose "
          "calibration run of this replay is cancelled",
          description_, work_.index);
    } catch (const util::Error &) {
      // finished or cancelled meanwhile
    }
  }
  try {
    if (pose) {
      device_.poses_.set_calibration(side_, *pose);
    } else {
      device_.poses_.clear_calibration(side_);
    }
  } catch (const util::Error &e) {
    util::log_warning("{}: the recording's pose calibration at frame {} is not used: {}",
                      description_, work_.index, e.what());
  }
}

std::uint64_t Link::frames_published() const {
  std::lock_guard lock(mutex_);
  return frames_;
}

void Link::calibration_in_use(std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &out,
                              std::array<bool, GK_UNITS_PER_SIDE> &calibrated) const {
  std::lock_guard lock(pending_mutex_);
  out = calibration_;
  calibrated = calibrated_;
}

void Link::set_recorded_calibrations(std::vector<RecordedCalibration> changes) {
  recorded_ = std::move(changes);
  next_recorded_ = 0;
}

RecordedGlove Device::recorded_glove(const Link &link) const {
  const gk_proto_device_info info = link.info();
  RecordedGlove glove;
  glove.serial = info.serial;
  glove.side = link.side();
  glove.firmware_version = firmware_version_string(info);
  glove.hardware_id = info.hardware_id;
  glove.ranges = link.ranges();
  return glove;
}

void Device::publish_sources_locked() const {
  for (std::size_t s = 0; s < 2; ++s) {
    sensor_source_[s].store(static_cast<std::uint8_t>(stored_[s].source));
    pose_source_[s].store(static_cast<std::uint8_t>(stored_[s].pose_source));
  }
  published_pose_runs_.store(seen_pose_runs_);
}

void Device::write_calibration_record(std::size_t index, const Link &link, std::int64_t host_ns,
                                      RecordedCalibration &rc) {
  const auto s = static_cast<std::size_t>(link.side());
  rc.sensor_source = static_cast<gk_calibration_source>(sensor_source_[s].load());
  rc.pose_source = static_cast<gk_calibration_source>(pose_source_[s].load());
  // A pose calibration run finished since the device last said where its calibration came from.
  if ((rc.changed & RecordedCalibration::kPose) &&
      poses_.applied_runs() != published_pose_runs_.load()) {
    rc.pose_source = GK_CALIBRATION_SOURCE_SESSION;
  }
  if (!rc.pose) rc.pose_source = GK_CALIBRATION_SOURCE_FACTORY;
  std::string why;
  const std::vector<std::uint8_t> bytes =
      encode_recorded_calibration(rc, recorded_glove(link), why);
  if (bytes.empty()) {
    util::log_warning("{}: the calibration at frame {} cannot be recorded: {}", link.describe(),
                      rc.first_frame, why);
    return;
  }
  if (recorder_.is_open() &&
      !recorder_.write_record(static_cast<std::uint8_t>(index), transport::GkrecKind::Calibration,
                              host_ns, bytes)) {
    util::log_error("recording stopped: {}", recorder_.error());
    recording_.store(false);
  }
}

void Device::record_calibration(const Link &link, std::uint64_t frame, std::int64_t host_ns,
                                std::uint8_t changed,
                                const std::optional<skeleton::SideCalibration> *pose) {
  if (!recording_.load(std::memory_order_relaxed)) return;
  const std::size_t index = link.index();
  RecordedCalibration rc;
  rc.changed = changed;
  link.calibration_in_use(rc.units, rc.calibrated);
  rc.pose = pose != nullptr ? *pose : poses_.calibration(link.side());
  std::lock_guard lock(record_mutex_);
  if (index >= recording_links_.size() || !recording_links_[index].begun) return;
  // Frames count from 1 at the link's first recorded frame (docs/recording.md).
  rc.first_frame = frame - recording_links_[index].frames_before;
  write_calibration_record(index, link, host_ns, rc);
}

void Device::record_start(const std::string &path) {
  std::lock_guard control(control_mutex_);
  if (is_feed()) util::raise(GK_ERROR_BAD_STATE, "a feed:// device has no byte stream to record");
  transport::GkrecHeader header;
  header.start_host_ns = util::now_ns();
  for (const auto &l : links_) header.links.push_back({l->describe(), l->hello_frame()});
  std::lock_guard lock(record_mutex_);
  if (recorder_.is_open()) util::raise(GK_ERROR_BAD_STATE, "already recording");
  std::string error;
  if (!recorder_.open(path, header, error)) util::raise(GK_ERROR_IO, "{}", error);
  recording_links_ = {};
  recording_.store(true);
  util::log_info("recording to {}", path);
}

void Device::record_stop() {
  std::lock_guard lock(record_mutex_);
  if (!recorder_.is_open()) {
    util::raise(GK_ERROR_BAD_STATE, "not recording");
  }
  recording_.store(false);
  if (!recorder_.close()) util::raise(GK_ERROR_IO, "{}", recorder_.error());
}

void Device::record(std::size_t link, std::int64_t host_ns, std::span<const std::uint8_t> bytes) {
  if (!recording_.load(std::memory_order_relaxed)) return;
  std::unique_lock lock(record_mutex_);
  if (link < recording_links_.size() && !recording_links_[link].begun && recorder_.is_open()) {
    // The link's first bytes in this recording (its stream thread, before they are processed):
    // first the calibration in force, from the first frame they bring.
    lock.unlock();
    const Link &l = *links_[link];
    RecordedCalibration rc;
    rc.changed = RecordedCalibration::kSensor | RecordedCalibration::kPose;
    l.calibration_in_use(rc.units, rc.calibrated);
    rc.pose = poses_.calibration(l.side());
    rc.first_frame = 1;
    rc.frames_before = l.frames_published();
    lock.lock();
    if (!recorder_.is_open()) return;
    recording_links_[link] = {true, rc.frames_before};
    write_calibration_record(link, l, host_ns, rc);
    if (!recorder_.is_open() || !recording_.load()) return;
  }
  if (recorder_.is_open() && !recorder_.write(static_cast<std::uint8_t>(link), host_ns, bytes)) {
    util::log_error("recording stopped: {}", recorder_.error());
    recording_.store(false);
  }
}

}  // namespace gk::device
