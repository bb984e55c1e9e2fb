// SPDX-License-Identifier: Apache-2.0
// The link's frame hand-off, run by its stream thread (or a feed's push): the hello, the
// calibrations handed to its FramePipeline between two frames, the published frame, its pose and
// statistics. The frame maths is frame_pipeline.cpp.
#include "device/link.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "device/device_copy.hpp"
#include "device/link_detail.hpp"
#include "fusion/status.hpp"
#include "util/error.hpp"
#include "util/log.hpp"

namespace gk::device {
using namespace detail;  // device/link_detail.hpp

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
          util::log_info("{}: the glove does not take calibration cues ({}); not sent again",
                         description_, nack_reason_text(packet.body.nack.reason));
        }
        break;
      }
      util::log_warning("{}: device refused {}: {}", description_,
                        gk_proto_packet_type_string(packet.body.nack.command),
                        nack_reason_text(packet.body.nack.reason));
      break;
    default:
      break;  // ACKs and replies to commands nobody waits for
  }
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
  MagAsa asa = unknown_asa();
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
  // side_ is read by API threads without a lock: the first hello sets it, and a later hello of
  // another side is refused (foreign_hello) before it gets here.
  const gk_side side = info.side == GK_PROTO_SIDE_LEFT ? GK_SIDE_LEFT : GK_SIDE_RIGHT;
  if (side != side_) side_ = side;
  {
    // The hello, its ranges and the pipeline's calibration are read by API threads under it.
    std::lock_guard lock(mutex_);
    info_ = info;
    const bool asa_changed = asa != mag_asa_;
    mag_asa_ = asa;
    ranges_ = ranges;
    pipeline_.configure(info, side_, ranges, asa, same_glove, asa_changed);
  }
  have_info_ = true;
  data_timeout_ns_ = data_timeout_ns(info.sample_rate_hz);
  // A recording of a compact stream (its hello says so) stays compact; a glove that reboots
  // (raw) while compact was asked for keeps the link compact: it is asked again on reopen.
  if (info.mode == GK_PROTO_MODE_COMPACT) compact_.store(true, std::memory_order_release);
  // Once per glove at the info level: the boot hello that follows the reply to GET_INFO (and a
  // reconnection) is the same glove again, told at the debug level only (`glovekit -v` printed
  // the line twice).
  util::log(same_glove ? util::LogLevel::Debug : util::LogLevel::Info,
            "{}: {} glove {} firmware {}.{}.{}, {} units at {} Hz", description_,
            side_ == GK_SIDE_LEFT ? "left" : "right", info.serial, info.firmware_major,
            info.firmware_minor, info.firmware_patch, info.unit_count, info.sample_rate_hz);
}

calibration::UnitCalibration Link::nominal_calibration(std::size_t segment) const {
  calibration::SensorRanges r;
  {
    std::lock_guard lock(mutex_);
    r = ranges_;
    if (segment < GK_UNITS_PER_SIDE) r.mag_asa = mag_asa_[segment];
  }
  return calibration::nominal_calibration(r);
}

std::uint64_t Link::take_handoff(std::int64_t received_ns) {
  const std::uint64_t index = frames_ + 1;
  bool switched = false;
  if (have_pending_.load(std::memory_order_acquire)) {
    // New calibrations from a finished run: the conversions switch between two frames.
    std::lock_guard lock(mutex_);
    use_calibration_locked(pending_calibration_, pending_calibrated_);
    have_pending_.store(false, std::memory_order_release);
    switched = true;
  }
  // A replay: the recording's calibration changes, each at the frame the live run made it at.
  while (next_recorded_ < recorded_.size() && recorded_[next_recorded_].first_frame <= index) {
    const RecordedCalibration &rc = recorded_[next_recorded_++];
    if (rc.changed & RecordedCalibration::kSensor) {
      std::lock_guard lock(mutex_);
      use_calibration_locked(rc.units, rc.calibrated);
      switched = true;
    }
    if (rc.changed & RecordedCalibration::kPose) due_pose_ = rc.pose;
  }
  // The one place a sensor calibration takes effect: the recording says so at this frame.
  if (switched)
    events_.link_calibration_changed(*this, index, received_ns, RecordedCalibration::kSensor,
                                     nullptr);
  return index;
}

void Link::on_raw(const gk_proto_raw_samples &raw, std::int64_t received_ns) {
  // Checked before anything is used: a refused frame changes nothing (see on_compact).
  if (!pipeline_.device_time_usable(raw.t_us, raw.seq)) return;
  const std::uint64_t index = take_handoff(received_ns);
  const bool calibrating = calibrator_.running();
  const float dt_s = pipeline_.raw(raw, index, received_ns, calibrating);
  if (calibrating) {
    calibrator_.add(pipeline_.nominal_samples(), pipeline_.present_units(),
                    static_cast<double>(dt_s));
  }
  publish_frame();
}

void Link::on_compact(const gk_proto_compact_samples &compact, std::int64_t received_ns) {
  // A refused frame changes nothing: no frame index, clock update or pose (FramePipeline).
  if (!pipeline_.compact_usable(compact, info_)) return;
  pipeline_.compact(compact, take_handoff(received_ns), received_ns);
  publish_frame();
}

void Link::use_calibration_locked(
    const std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &next,
    const std::array<bool, GK_UNITS_PER_SIDE> &calibrated) {
  pipeline_.use_calibration(next, calibrated);
}

void Link::publish_frame() {
  const Frame &f = pipeline_.frame();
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
  const HandPose *pose = pipeline_.pose(&change);
  // The one place a pose calibration takes effect (whoever set it): recorded at this frame.
  if (change.changed) {
    events_.link_calibration_changed(*this, f.index, f.received_ns, RecordedCalibration::kPose,
                                     &change.calibration);
  }
  events_.link_frame(f);
  if (pose != nullptr) events_.link_pose(*pose);
  update_calibration_cue();
}

void Link::update_calibration_cue() {
  if (!answers_commands_ || cue_refused_.load(std::memory_order_relaxed)) return;
  auto wanted = static_cast<gk_proto_calib_cue>(sensor_cue_.load(std::memory_order_acquire));
  if (poses_.calibration_running()) {
    const CalibrationStatus st = poses_.calibration_status(side_);
    if (st.kind == CalibrationKind::pose) {
      // The side's stage (skeleton::PoseCalibrationStage): N-pose first, then the forward pose.
      wanted = st.done        ? GK_PROTO_CUE_NONE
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

void Link::update_stats_locked(std::int64_t now_ns) {
  const gk_proto_decoder_stats &d = decoder_.stats;
  stats_.side = side_;
  stats_.frames = frames_;
  stats_.bytes = d.bytes_in;
  stats_.crc_errors = d.crc_errors;
  stats_.framing_errors = d.framing_errors + d.oversize_frames + d.malformed + d.unknown_types +
                          d.version_mismatches + pipeline_.refused_frames();
  stats_.bytes_skipped = d.bytes_skipped;
  stats_.gaps = d.seq_gaps;
  stats_.frames_lost = d.seq_missing;
  if (rate_window_start_ns_ == 0) rate_window_start_ns_ = now_ns;
  const std::int64_t span = now_ns - rate_window_start_ns_;
  if (!rate_window_full_ && frames_ != rate_last_frames_) {
    // Before the first full second, the rate over the frames so far, from the read that brought
    // the first one to the read that brought the latest: a stream of half a second does not
    // end with 0 Hz in its statistics.
    if (rate_first_ns_ == 0) {
      rate_first_ns_ = now_ns;
      rate_first_frames_ = frames_;
    } else if (now_ns > rate_first_ns_) {
      stats_.rate_hz = static_cast<double>(frames_ - rate_first_frames_) * 1e9 /
                       static_cast<double>(now_ns - rate_first_ns_);
    }
    rate_last_frames_ = frames_;
  }
  if (span >= 1'000'000'000) {
    rate_window_full_ = true;
    stats_.rate_hz = static_cast<double>(rate_window_frames_) * 1e9 / static_cast<double>(span);
    stats_.unit_flags = flags_window_;
    flags_window_.fill(0);
    rate_window_frames_ = 0;
    rate_window_start_ns_ = now_ns;
  }
}

util::Result Link::latest(Frame &out) const {
  std::lock_guard lock(mutex_);
  if (frames_ == 0) return util::Errc::timeout;
  out = latest_;
  return {};
}

util::Result Link::wait(std::uint64_t after_index, std::int64_t timeout_ns, Frame &out) const {
  std::unique_lock lock(mutex_);
  const auto ready = [&] { return frames_ > after_index || ended_; };
  if (!ready() && timeout_ns > 0) {
    published_.wait_for(lock, std::chrono::nanoseconds(timeout_ns), ready);
  }
  if (frames_ > after_index) {
    out = latest_;
    return {};
  }
  return ended_ ? util::Errc::disconnected : util::Errc::timeout;
}

LinkStats Link::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

bool Link::finish_calibration(std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &next,
                              std::array<bool, GK_UNITS_PER_SIDE> &accepted,
                              std::array<UnitResult, GK_UNITS_PER_SIDE> &units,
                              std::string &message) {
  {
    // The calibrations in use (written by the stream thread only when a run was applied, which
    // cannot happen while this run is being finished).
    std::lock_guard lock(mutex_);
    next = have_pending_.load() ? pending_calibration_ : pipeline_.calibration();
  }
  return calibrator_.finish(ranges(), next, accepted, units, message);
}

void Link::apply_calibration(
    const std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &next,
    const std::array<bool, GK_UNITS_PER_SIDE> &accepted, bool mark_calibrated) {
  std::lock_guard lock(mutex_);
  pending_calibration_ = next;
  pending_calibrated_ = have_pending_.load() ? pending_calibrated_ : pipeline_.calibrated();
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
  std::lock_guard lock(mutex_);
  pending_calibration_ = next;
  pending_calibrated_ = calibrated;
  have_pending_.store(true, std::memory_order_release);
}

void Link::active_calibration(std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &out,
                              std::array<bool, GK_UNITS_PER_SIDE> &calibrated) const {
  std::lock_guard lock(mutex_);
  const bool pending = have_pending_.load(std::memory_order_acquire);
  out = pending ? pending_calibration_ : pipeline_.calibration();
  calibrated = pending ? pending_calibrated_ : pipeline_.calibrated();
}

void Link::apply_recorded_pose() {
  const std::optional<skeleton::SideCalibration> pose = *due_pose_;
  due_pose_.reset();
  // The recording's pose calibration replaces whatever a pose calibration run started on the
  // replay would find: the live run used this one from this frame on.
  if (poses_.calibration_running()) {
    try {
      poses_.calibration_cancel();
      util::log_info(
          "{}: the recording's pose calibration applies from frame {}; the pose "
          "calibration run of this replay is cancelled",
          description_, pipeline_.frame().index);
    } catch (const util::Error &) {
      // finished or cancelled meanwhile
    }
  }
  try {
    if (pose) {
      poses_.set_calibration(side_, *pose);
    } else {
      poses_.clear_calibration(side_);
    }
  } catch (const util::Error &e) {
    util::log_warning("{}: the recording's pose calibration at frame {} is not used: {}",
                      description_, pipeline_.frame().index, e.what());
  }
}

std::uint64_t Link::frames_published() const {
  std::lock_guard lock(mutex_);
  return frames_;
}

void Link::calibration_in_use(std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &out,
                              std::array<bool, GK_UNITS_PER_SIDE> &calibrated) const {
  std::lock_guard lock(mutex_);
  out = pipeline_.calibration();
  calibrated = pipeline_.calibrated();
}

void Link::set_recorded_calibrations(std::vector<RecordedCalibration> changes) {
  recorded_ = std::move(changes);
  next_recorded_ = 0;
}

}  // namespace gk::device
