// The link's frame path, run by its stream thread (or a feed's push): the hello's conversions,
// each frame's counts to SI units, the orientation filters, the published frame and its statistics.
#include "device/link.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "device/link_detail.hpp"
#include "fusion/status.hpp"
#include "util/error.hpp"
#include "util/log.hpp"

namespace gk::device {
using namespace detail;  // device/link_detail.hpp

namespace {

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

}  // namespace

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
  if (!same_glove || info.sample_rate_hz != filters_.gyro_bias_rate_hz()) {
    restart_gyro_bias(info.sample_rate_hz);
  }
  util::log_info("{}: {} glove {} firmware {}.{}.{}, {} units at {} Hz", description_,
                 side_ == GK_SIDE_LEFT ? "left" : "right", info.serial, info.firmware_major,
                 info.firmware_minor, info.firmware_patch, info.unit_count, info.sample_rate_hz);
}

calibration::UnitCalibration Link::nominal_calibration(std::size_t segment) const {
  calibration::SensorRanges r = ranges_;
  {
    std::lock_guard lock(info_mutex_);
    if (segment < GK_UNITS_PER_SIDE) r.mag_asa = mag_asa_[segment];
  }
  return calibration::nominal_calibration(r);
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
    events_.link_calibration_changed(*this, f.index, received_ns, RecordedCalibration::kSensor,
                                     nullptr);
  return filters_.step(device_time_us);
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
    filters_.fuse(static_cast<std::size_t>(u), si, out, dt_s);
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
  filters_.reset_filters();
  for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
    const int u = unit_of_segment_[seg];
    if (u >= 0)
      conversion_[static_cast<std::size_t>(u)] =
          calibration::UnitConversion::from(calibration_[seg]);
  }
  // The samples now have the new calibration's bias removed: the estimators start from it.
  restart_gyro_bias(filters_.gyro_bias_rate_hz());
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
  const gk_hand_pose *pose = poses_.on_frame(f, &change);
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
    gk_calibration_status st{};
    st.struct_size = sizeof st;
    poses_.calibration_status(side_, st);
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
  std::array<bool, GK_UNITS_PER_SIDE> known{};
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    // By wire unit, as the filters; its segment says whether a calibration is in use. A feed's
    // samples come "calibrated" from the caller, but nothing says their gyro has no offset (a
    // raw IMU CSV from another tool): a feed learns every bias at its first hold.
    for (std::size_t seg = 0; seg < GK_UNITS_PER_SIDE; ++seg) {
      if (unit_of_segment_[seg] == static_cast<int>(u)) known[u] = calibrated_[seg] && !feed_;
    }
  }
  filters_.restart_gyro_bias(rate_hz, known);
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
          description_, work_.index);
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

}  // namespace gk::device
