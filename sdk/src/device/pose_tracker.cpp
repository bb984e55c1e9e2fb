// SPDX-License-Identifier: Apache-2.0
#include "device/pose_tracker.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string_view>

#include "util/error.hpp"
#include "util/log.hpp"

namespace gk::device {
namespace {

using skeleton::kSegmentCount;

skeleton::Side to_skeleton(gk_side side) {
  return side == GK_SIDE_LEFT ? skeleton::Side::Left : skeleton::Side::Right;
}

const char *side_label(gk_side side) { return side == GK_SIDE_LEFT ? "left" : "right"; }

/// The part of @p message about one unit: the line "<side> side, unit <name>: why" -> "why".
std::string_view unit_reason(std::string_view message, std::string_view unit) {
  while (!message.empty()) {
    const std::size_t end = message.find('\n');
    const std::string_view line = message.substr(0, end);
    const std::string key = fmt::format("unit {}: ", unit);
    if (const std::size_t at = line.find(key); at != std::string_view::npos) {
      return line.substr(at + key.size());
    }
    if (end == std::string_view::npos) break;
    message.remove_prefix(end + 1);
  }
  return {};
}

constexpr double kRadToDeg = 57.29577951308232;

std::string_view segment_label(int segment) {
  return skeleton::segment_name(static_cast<skeleton::Segment>(segment));
}

/// A unit's fused orientation from its frame sample, and whether it may be used: valid and not
/// missing (the one test of the calibration run, the re-centre and the solver).
bool unit_orientation(const FrameUnit &unit, Eigen::Quaterniond &q_world_from_imu) {
  q_world_from_imu = unit.q_world_from_imu;
  return (unit.flags & GK_UNIT_FLAG_ORIENTATION_VALID) != 0 &&
         (unit.flags & GK_UNIT_FLAG_MISSING) == 0;
}

}  // namespace

std::string pose_wait_reason(gk_side side, const skeleton::PoseCalibrationStatus &st,
                             const skeleton::PoseCalibrationParams &params) {
  const char *label = side_label(side);
  const double still_dps = params.still_gyro_rad_s * kRadToDeg;
  if (st.stage == skeleton::PoseCalibrationStage::Done) {
    return fmt::format("{}: both poses found", label);
  }
  if (!params.required_sides[side == GK_SIDE_LEFT ? 0 : 1]) {
    return fmt::format("{}: no glove on this side", label);
  }
  if (st.frames == 0) return fmt::format("{}: no frames from this glove yet", label);
  if (st.valid_units == 0) {
    // Nothing can be held: the fusion has no orientation for any unit (all missing or invalid).
    return fmt::format("{}: no unit has a fused orientation yet, nothing to hold", label);
  }
  const char *pose = st.stage == skeleton::PoseCalibrationStage::WaitingForNPose
                         ? "hold the N-pose"
                         : "hold the forward pose";
  if (st.fastest_unit >= 0 && st.fastest_rate_rad_s >= params.still_gyro_rad_s) {
    const std::string more =
        st.moving_units > 1 ? fmt::format(" and {} more units", st.moving_units - 1) : "";
    return fmt::format("{} {}: moving {:.1f} deg/s{}, still below {:.1f} deg/s ({})", label,
                       segment_label(st.fastest_unit), st.fastest_rate_rad_s * kRadToDeg, more,
                       still_dps, pose);
  }
  // A hold counts when it ends (the next move begins): long enough means "move on".
  std::string reason =
      st.still_s >= params.min_hold_s
          ? fmt::format("{}: still {:.1f} s, long enough ({}): {}", label, st.still_s, pose,
                        st.stage == skeleton::PoseCalibrationStage::WaitingForNPose
                            ? "now move to the forward pose"
                            : "it counts when you move on")
          : fmt::format("{}: still {:.1f} s of {:.1f} s ({})", label, st.still_s, params.min_hold_s,
                        pose);
  if (st.spread_unit >= 0 && st.spread_rad > 0.5 * params.max_hold_spread_rad) {
    reason += fmt::format("; {} turned {:.1f} deg of at most {:.1f}", segment_label(st.spread_unit),
                          st.spread_rad * kRadToDeg, params.max_hold_spread_rad * kRadToDeg);
  }
  return reason;
}

std::uint64_t next_report_sequence() {
  static std::atomic<std::uint64_t> sequence{0};
  return ++sequence;
}

PoseTracker::PoseTracker(const skeleton::SolverParams &solver_params) {
  for (int i = 0; i < 2; ++i) {
    Side &s = sides_[static_cast<std::size_t>(i)];
    s.solver = std::make_unique<skeleton::Solver>(
        skeleton::Model::build(i == 0 ? skeleton::Side::Left : skeleton::Side::Right),
        solver_params);
    s.result = std::make_unique<skeleton::SolveResult>();
  }
}

PoseTracker::~PoseTracker() = default;

void PoseTracker::set_present(gk_side side, bool present) {
  Side &s = side_state(side);
  std::lock_guard lock(s.mutex);
  s.present = present;
}

void PoseTracker::set_measurements(const skeleton::BodyMeasurements &measurements) {
  if (auto why = skeleton::validate(measurements)) {
    util::raise(util::Errc::invalid_argument, "{}", *why);
  }
  std::lock_guard m(measurements_mutex_);
  const skeleton::HandGeometry g = skeleton::HandGeometry::from_measurements(measurements);
  rebuild_locked(measurements, {g, g}, limits_, limit_mode_);
}

skeleton::BodyMeasurements PoseTracker::measurements() const {
  std::lock_guard m(measurements_mutex_);
  return measurements_;
}

void PoseTracker::set_hand_geometry(gk_side side, const skeleton::HandGeometry &geometry) {
  if (auto why = skeleton::validate(geometry)) {
    util::raise(util::Errc::invalid_argument, "{}", *why);
  }
  std::lock_guard m(measurements_mutex_);
  std::array<skeleton::HandGeometry, 2> next = geometry_;
  next[static_cast<std::size_t>(side)] = geometry;
  rebuild_locked(measurements_, next, limits_, limit_mode_);
}

skeleton::HandGeometry PoseTracker::hand_geometry(gk_side side) const {
  std::lock_guard m(measurements_mutex_);
  return geometry_[static_cast<std::size_t>(side)];
}

void PoseTracker::restore_body(gk_side side, const skeleton::BodyMeasurements &measurements,
                               const skeleton::HandGeometry &geometry) {
  if (auto why = skeleton::validate(measurements)) {
    util::raise(util::Errc::invalid_argument, "{}", *why);
  }
  if (auto why = skeleton::validate(geometry)) {
    util::raise(util::Errc::invalid_argument, "{}", *why);
  }
  std::lock_guard m(measurements_mutex_);
  std::array<skeleton::HandGeometry, 2> next = geometry_;
  const auto other = static_cast<std::size_t>(side == GK_SIDE_LEFT ? GK_SIDE_RIGHT : GK_SIDE_LEFT);
  // The other glove's file restores its own hand; until then a default hand follows the
  // measurements (a hand someone set stays as it is).
  if (skeleton::bit_identical(next[other],
                              skeleton::HandGeometry::from_measurements(measurements_))) {
    next[other] = skeleton::HandGeometry::from_measurements(measurements);
  }
  next[static_cast<std::size_t>(side)] = geometry;
  rebuild_locked(measurements, next, limits_, limit_mode_);
}

void PoseTracker::rebuild_locked(const skeleton::BodyMeasurements &measurements,
                                 const std::array<skeleton::HandGeometry, 2> &geometry,
                                 const skeleton::JointLimits &limits, skeleton::LimitMode mode) {
  // Under measurements_mutex_. Both models first (Model::build throws on a bad input): then
  // nothing has changed yet. The state (held angles, heading offsets) carries over: the angles do
  // not depend on the lengths, and both limit modes solve the same unclamped chain.
  std::array<std::unique_ptr<skeleton::Solver>, 2> solvers;
  for (int i = 0; i < 2; ++i) {
    const gk_side side = i == 0 ? GK_SIDE_LEFT : GK_SIDE_RIGHT;
    std::optional<skeleton::Model> model;
    try {
      model = skeleton::Model::build(to_skeleton(side), measurements,
                                     geometry[static_cast<std::size_t>(side)], limits);
    } catch (const std::invalid_argument &e) {
      util::raise(util::Errc::invalid_argument, "{} side: {}", side_label(side), e.what());
    }
    skeleton::SolverParams params = side_state(side).solver->params();
    params.limit_mode = mode;
    // Built outside the side's lock: Model::build allocates nothing shared, and the stream thread
    // then waits only for the swap.
    solvers[static_cast<std::size_t>(i)] =
        std::make_unique<skeleton::Solver>(std::move(*model), params);
  }
  for (int i = 0; i < 2; ++i) {
    const gk_side side = i == 0 ? GK_SIDE_LEFT : GK_SIDE_RIGHT;
    auto &solver = solvers[static_cast<std::size_t>(i)];
    Side &s = side_state(side);
    std::lock_guard lock(s.mutex);
    if (s.calibrated) solver->set_calibration(s.solver->calibration());
    solver->set_state(s.solver->state());
    s.solver = std::move(solver);
  }
  measurements_ = measurements;
  geometry_ = geometry;
  limits_ = limits;
  limit_mode_ = mode;
}

void PoseTracker::set_angle_convention(skeleton::AngleConvention convention) {
  angle_convention_.store(convention, std::memory_order_relaxed);
}

skeleton::AngleConvention PoseTracker::angle_convention() const {
  return angle_convention_.load(std::memory_order_relaxed);
}

void PoseTracker::set_joint_limit(skeleton::Dof dof, const skeleton::JointLimit &limit) {
  if (auto why = skeleton::validate(dof, limit)) {
    util::raise(util::Errc::invalid_argument, "{}", *why);
  }
  std::lock_guard m(measurements_mutex_);
  skeleton::JointLimits limits = limits_;
  limits[dof] = limit;
  rebuild_locked(measurements_, geometry_, limits, limit_mode_);
}

skeleton::JointLimit PoseTracker::joint_limit(skeleton::Dof dof) const {
  std::lock_guard m(measurements_mutex_);
  return limits_[dof];
}

void PoseTracker::set_limit_mode(skeleton::LimitMode mode) {
  std::lock_guard m(measurements_mutex_);
  rebuild_locked(measurements_, geometry_, limits_, mode);
}

skeleton::LimitMode PoseTracker::limit_mode() const {
  std::lock_guard m(measurements_mutex_);
  return limit_mode_;
}

void PoseTracker::set_calibration(gk_side side, const skeleton::SideCalibration &calibration) {
  Side &s = side_state(side);
  std::lock_guard lock(s.mutex);
  if (auto why = s.solver->set_calibration(calibration)) {
    util::raise(util::Errc::invalid_argument, "{} side: {}", side_label(side), *why);
  }
  s.solver->reset();
  s.calibrated = true;
  ++s.calibration_epoch;
  // Older poses are in the previous body frame: neither the history (gk_device_get_pose_at) nor
  // latest()/wait() hand them out, until a frame is solved with this calibration.
  s.history.clear();
  s.poses = 0;
}

bool PoseTracker::calibrated(gk_side side) const {
  const Side &s = side_state(side);
  std::lock_guard lock(s.mutex);
  return s.calibrated;
}

std::optional<skeleton::SideCalibration> PoseTracker::calibration(gk_side side) const {
  const Side &s = side_state(side);
  std::lock_guard lock(s.mutex);
  if (!s.calibrated) return std::nullopt;
  return s.solver->calibration();
}

void PoseTracker::clear_calibration(gk_side side) {
  Side &s = side_state(side);
  {
    std::lock_guard lock(s.mutex);
    s.calibrated = false;
    s.poses = 0;
    s.solver->reset();
    ++s.calibration_epoch;
    s.history.clear();
  }
  s.published.notify_all();  // waiters return BAD_STATE at once
}

std::uint64_t PoseTracker::applied_runs(std::chrono::system_clock::time_point *when) const {
  std::lock_guard lock(calibration_mutex_);
  if (when != nullptr) *when = last_applied_;
  return applied_runs_;
}

const HandPose *PoseTracker::on_frame(const Frame &frame, PoseCalibrationChange *change) {
  if (frame.side != GK_SIDE_LEFT && frame.side != GK_SIDE_RIGHT) return nullptr;
  Side &s = side_state(frame.side);
  if (recentring_.load(std::memory_order_acquire)) feed_recentre(s, frame.side, frame);
  if (running_.load(std::memory_order_acquire) && feed_calibration(s, frame.side, frame)) {
    // Once per run (it allocates): the calibration applies from this very frame on.
    CalibrationReport report;
    try {
      calibration_finish(report, true);
    } catch (const util::Error &e) {
      util::log_debug("automatic finish: {}", e.what());  // cancelled meanwhile
    }
  }
  std::unique_lock lock(s.mutex);
  if (s.reported_epoch != s.calibration_epoch) {
    s.reported_epoch = s.calibration_epoch;
    if (change != nullptr) {
      change->changed = true;
      change->calibration.reset();
      if (s.calibrated) change->calibration = s.solver->calibration();
    }
  }
  if (!s.calibrated) return nullptr;
  solve(s, frame.side, frame);
  s.latest = s.work;
  // Under the side's lock, so that no pose solved with a calibration replaced meanwhile enters.
  gyro_joint_rates(frame, s.work, s.solver->model(), s.solver->calibration().q_world_from_body,
                   s.rates);
  s.history.push(s.work, s.rates);
  ++s.poses;
  lock.unlock();
  s.published.notify_all();
  return &s.work;
}

bool PoseTracker::feed_calibration(Side &s, gk_side side, const Frame &frame) {
  std::lock_guard lock(calibration_mutex_);
  if (!run_) return false;
  std::uint32_t uncalibrated = 0;
  for (std::size_t u = 0; u < kSegmentCount; ++u) {
    const FrameUnit &in = frame.units[u];
    if (in.flags & GK_UNIT_FLAG_UNCALIBRATED) uncalibrated |= 1u << u;
    s.valid[u] = unit_orientation(in, s.q_world_from_imu[u]);
    s.gyro_rad_s[u] = in.gyro_rad_s;
    // Zero in compact mode (no samples sent): the run then takes up from the fused tilt.
    s.accel_m_s2[u] = in.accel_m_s2;
  }
  // The holds are timed on the device clock: sensor time, whatever the pace of delivery (a
  // recording solved faster than real time has host timestamps squeezed together).
  run_->add(to_skeleton(side), static_cast<double>(frame.device_time_us) * 1e-6, s.q_world_from_imu,
            s.gyro_rad_s, s.accel_m_s2, s.valid, uncalibrated);
  if (!auto_finish_) return false;
  const auto &required = run_->params().required_sides;
  for (int i = 0; i < 2; ++i) {
    if (required[static_cast<std::size_t>(i)] &&
        run_->status(static_cast<skeleton::Side>(i)).stage !=
            skeleton::PoseCalibrationStage::Done) {
      return false;
    }
  }
  return true;
}

void PoseTracker::feed_recentre(Side &s, gk_side side, const Frame &frame) {
  {
    std::lock_guard lock(calibration_mutex_);
    if (!recentre_) return;
    for (std::size_t u = 0; u < kSegmentCount; ++u) {
      s.valid[u] = unit_orientation(frame.units[u], s.q_world_from_imu[u]);
    }
    // Timed on the device clock, as the pose calibration's holds.
    recentre_->add(to_skeleton(side), static_cast<double>(frame.device_time_us) * 1e-6,
                   s.q_world_from_imu, s.valid);
    if (!recentre_->complete()) return;
  }
  recentre_progress_.notify_all();
}

double PoseTracker::recenter(std::int64_t timeout_ns) {
  std::array<std::optional<skeleton::SideCalibration>, 2> calibrations;
  std::array<bool, 2> streaming{};
  std::unique_ptr<skeleton::Recentre> window;
  {
    // The models are read under the sides' locks (set_measurements swaps the solvers); Recentre
    // keeps only the N-pose orientations it derives from them.
    std::lock_guard left(sides_[0].mutex);
    std::lock_guard right(sides_[1].mutex);
    std::array<const skeleton::Model *, 2> models{};
    for (std::size_t i = 0; i < 2; ++i) {
      const Side &s = sides_[i];
      models[i] = &s.solver->model();
      if (s.present && s.calibrated) calibrations[i] = s.solver->calibration();
      streaming[i] = s.streaming;
    }
    if (!calibrations[0] && !calibrations[1]) {
      util::raise(util::Errc::bad_state,
                  "no pose calibration yet: re-centre turns the body frame of one; run "
                  "gk_calibration_start(GK_CALIBRATION_POSE) first (docs/calibration.md)");
    }
    for (std::size_t i = 0; i < 2; ++i) {
      if (calibrations[i] && !streaming[i]) {
        util::raise(util::Errc::bad_state,
                    "the {} side is not streaming: call gk_device_start first",
                    side_label(i == 0 ? GK_SIDE_LEFT : GK_SIDE_RIGHT));
      }
    }
    window = std::make_unique<skeleton::Recentre>(models, calibrations);
  }
  const double window_s = window->params().duration_s;
  skeleton::RecentreResult result;
  {
    std::unique_lock lock(calibration_mutex_);
    // A pose calibration run may go on meanwhile (stream --pose starts one even over a stored
    // calibration): it reads the same frames and, when it finishes, replaces the whole frame.
    if (recentre_) util::raise(util::Errc::bad_state, "a re-centre is already running");
    recentre_ = std::move(window);
    recentring_.store(true, std::memory_order_release);
    const auto ended = [&] {
      for (std::size_t i = 0; i < 2; ++i) {
        const Side &s = sides_[i];
        std::lock_guard side_lock(s.mutex);
        if (calibrations[i] && !s.streaming) return true;
      }
      return false;
    };
    // Woken by every full window; polled at 50 ms for a stream that ends.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::nanoseconds(timeout_ns);
    while (!recentre_->complete() && !ended() && std::chrono::steady_clock::now() < deadline) {
      recentre_progress_.wait_until(lock, std::min(deadline, std::chrono::steady_clock::now() +
                                                                 std::chrono::milliseconds(50)));
    }
    recentring_.store(false, std::memory_order_release);
    std::unique_ptr<skeleton::Recentre> done = std::move(recentre_);
    if (!done->complete()) {
      if (ended()) util::raise(util::Errc::disconnected, "re-centre: the stream ended");
      util::raise(util::Errc::timeout,
                  "re-centre: fewer than {:.1f} s of frames of every calibrated side within the "
                  "timeout",
                  window_s);
    }
    result = done->finish();
  }
  if (!result.ok) {
    util::raise(util::Errc::calibration_failed, "re-centre refused, nothing changed:\n{}",
                result.message);
  }
  for (std::size_t i = 0; i < 2; ++i) {
    if (result.side_used[i]) {
      set_calibration(i == 0 ? GK_SIDE_LEFT : GK_SIDE_RIGHT, result.calibration[i]);
    }
  }
  {
    // A pose calibration change of this session: the device then reports it as SESSION and
    // unsaved (CalibrationInfo), so a save stores the new heading.
    std::lock_guard lock(calibration_mutex_);
    ++applied_runs_;
    last_applied_ = std::chrono::system_clock::now();
  }
  util::log_info("re-centred: forward turned {:+.1f} deg (clockwise seen from above)",
                 result.heading_change_rad * 57.29577951308232);
  return result.heading_change_rad;
}

void PoseTracker::solve(Side &s, gk_side side, const Frame &frame) {
  skeleton::SolverInput &in = s.input;
  in.t_ns = frame.t_ns;
  bool disturbed = false;
  for (std::size_t u = 0; u < kSegmentCount; ++u) {
    const FrameUnit &unit = frame.units[u];
    in.valid[u] = unit_orientation(unit, in.q_world_from_imu[u]);
    // The fusion's disturbance flag: the solver then takes the unit's heading from the joint
    // constraints (its neighbours) rather than from its magnetometer (skeleton/solver.hpp).
    in.heading_disturbed[u] = (unit.flags & GK_UNIT_FLAG_MAG_DISTURBED) != 0;
    disturbed = disturbed || (in.valid[u] && in.heading_disturbed[u]);
  }
  skeleton::SolveResult &r = *s.result;
  s.solver->solve(in, r);

  HandPose &out = s.work;
  out.side = side;
  out.index = frame.index;
  out.t_ns = frame.t_ns;
  out.device_time_us = frame.device_time_us;
  out.flags = (r.all_valid() ? std::uint32_t{GK_POSE_FLAG_ALL_VALID} : 0u) |
              (disturbed ? std::uint32_t{GK_POSE_FLAG_MAG_DISTURBED} : 0u);
  out.measured_units = 0;
  for (std::size_t u = 0; u < kSegmentCount; ++u) {
    if (r.segment_status[u] == skeleton::SegmentStatus::Measured) out.measured_units |= 1u << u;
  }
  out.dof_valid = 0;
  out.dof_at_limit = 0;
  out.dof_beyond_limit = 0;
  for (std::size_t d = 0; d < skeleton::kDofCount; ++d) {
    if (r.dof_beyond_limit[d]) out.dof_beyond_limit |= 1u << d;
    if (r.dof_valid[d]) out.dof_valid |= 1u << d;
    if (r.dof_at_limit[d]) out.dof_at_limit |= 1u << d;
  }
  for (std::size_t j = 0; j < skeleton::kJointCount; ++j) {
    JointPose &jp = out.joints[j];
    jp.p_body_joint_m = r.pose.p_body_joint_m[j];
    jp.q_body_from_joint = r.pose.q_body_from_joint[j];
    jp.radius_m = r.pose.joint_radius_m[j];
    jp.valid = r.joint_valid[j];
  }
  // The angles in the convention the caller chose (gk_device_set_angle_convention); the solver,
  // its limits and its state stay in forward angles.
  const skeleton::AngleConvention convention = angle_convention_.load(std::memory_order_relaxed);
  out.joint_angles_rad = convention == skeleton::AngleConvention::Forward
                             ? r.q.rad
                             : skeleton::to_convention(r.q, convention).rad;
}

void PoseTracker::set_streaming(gk_side side, bool streaming) {
  Side &s = side_state(side);
  {
    std::lock_guard lock(s.mutex);
    s.streaming = streaming;
  }
  s.published.notify_all();
}

util::Result PoseTracker::latest(gk_side side, HandPose &out) const {
  const Side &s = side_state(side);
  std::lock_guard lock(s.mutex);
  if (!s.calibrated) {
    util::raise(util::Errc::bad_state,
                "the {} side has no pose calibration yet: run gk_calibration_start("
                "GK_CALIBRATION_POSE) (docs/calibration.md)",
                side_label(side));
  }
  if (s.poses == 0) return util::Errc::timeout;
  out = s.latest;
  return {};
}

util::Result PoseTracker::wait(gk_side side, std::uint64_t after_index, std::int64_t timeout_ns,
                               HandPose &out) const {
  const Side &s = side_state(side);
  std::unique_lock lock(s.mutex);
  const auto ready = [&] {
    return !s.calibrated || (s.poses > 0 && s.latest.index > after_index) || !s.streaming;
  };
  if (!ready() && timeout_ns > 0) {
    s.published.wait_for(lock, std::chrono::nanoseconds(timeout_ns), ready);
  }
  if (!s.calibrated) {
    util::raise(util::Errc::bad_state, "the {} side has no pose calibration yet", side_label(side));
  }
  if (s.poses > 0 && s.latest.index > after_index) {
    out = s.latest;
    return {};
  }
  return s.streaming ? util::Errc::timeout : util::Errc::disconnected;
}

skeleton::PoseCalibrationParams PoseTracker::calibration_params() const {
  skeleton::PoseCalibrationParams params;
  for (int i = 0; i < 2; ++i) {
    const Side &s = sides_[static_cast<std::size_t>(i)];
    std::lock_guard lock(s.mutex);
    params.required_sides[static_cast<std::size_t>(i)] = s.present;
  }
  return params;
}

void PoseTracker::calibration_start(bool auto_finish) {
  auto run = std::make_unique<skeleton::PoseCalibration>(calibration_params());
  std::lock_guard lock(calibration_mutex_);
  if (run_) util::raise(util::Errc::bad_state, "a pose calibration is already running");
  run_ = std::move(run);
  auto_finish_ = auto_finish;
  running_.store(true, std::memory_order_release);
  util::log_info("pose calibration started: hold the N-pose, then the forward pose");
}

CalibrationStatus PoseTracker::calibration_status(gk_side side) const {
  CalibrationStatus out;
  out.side = side;
  std::lock_guard lock(calibration_mutex_);
  if (!run_) return out;
  const skeleton::PoseCalibrationStatus st = run_->status(to_skeleton(side));
  const double hold = run_->params().min_hold_s;
  const double held = std::clamp(st.still_s / hold, 0.0, 1.0);
  out.kind = CalibrationKind::pose;
  out.step = static_cast<std::uint32_t>(st.stage);
  out.still_s = st.still_s;
  out.frames = st.frames;
  switch (st.stage) {
    case skeleton::PoseCalibrationStage::WaitingForNPose:
      out.fraction = 0.5 * held;
      break;
    case skeleton::PoseCalibrationStage::WaitingForForwardPose:
      out.fraction = 0.5 + 0.5 * held;
      break;
    case skeleton::PoseCalibrationStage::Done:
      out.fraction = 1.0;
      out.done = true;
      break;
  }
  // The holds are whole-side events: every unit has what it needs when the side has.
  for (UnitProgress &u : out.units) {
    u.fraction = out.fraction;
    u.done = out.done;
  }
  out.reason = pose_wait_reason(side, st, run_->params());
  return out;
}

bool PoseTracker::calibration_finish(CalibrationReport &report, bool automatic) {
  report = CalibrationReport{};
  report.kind = CalibrationKind::pose;
  skeleton::PoseCalibrationResult result;
  {
    std::lock_guard lock(calibration_mutex_);
    if (!run_) util::raise(util::Errc::bad_state, "no pose calibration is running");
    if (automatic) {
      // Both sides' stream threads may see the run complete on the same frame pair: the first
      // finishes it; the other finds it applied (run_ gone) or restarted, and leaves it alone.
      const auto &required = run_->params().required_sides;
      for (int i = 0; i < 2; ++i) {
        if (required[static_cast<std::size_t>(i)] &&
            run_->status(static_cast<skeleton::Side>(i)).stage !=
                skeleton::PoseCalibrationStage::Done) {
          return false;
        }
      }
    }
    result = run_->finish();
    if (!result.ok) run_->reset();  // the user repeats the sequence from the N-pose
  }
  std::array<bool, 2> present{};
  for (std::size_t i = 0; i < 2; ++i) {
    std::lock_guard lock(sides_[i].mutex);
    present[i] = sides_[i].present;
  }
  report.heading_rad = result.heading_rad;
  report.message = result.message;
  for (std::size_t i = 0; i < 2; ++i) {
    report.side_present[i] = present[i];
    const skeleton::SidePoseCalibration &side = result.sides[i];
    for (std::size_t u = 0; u < kSegmentCount; ++u) {
      UnitResult &unit = report.units[i][u];
      unit.accepted = side.ok && side.units[u].calibrated;
      unit.residual = side.units[u].residual_rad;
      if (!present[i] || side.units[u].calibrated) continue;
      if (side.units[u].missing) {
        unit.reason = "no data in either hold (unit missing): its segment is not measured";
        continue;
      }
      std::string_view why =
          unit_reason(side.message, skeleton::segment_name(static_cast<skeleton::Segment>(u)));
      // Both arms as views: mixing a literal and a std::string would make a temporary string
      // that dies at the semicolon, leaving `why` dangling.
      if (why.empty()) {
        why =
            side.found ? std::string_view("refused with its side") : std::string_view(side.message);
      }
      unit.reason = why;
    }
  }
  if (!result.ok) {
    util::log_warning("pose calibration refused:\n{}", result.message);
    std::lock_guard lock(calibration_mutex_);
    last_report_ = report;
    have_report_ = true;
    report_sequence_ = next_report_sequence();
    return false;
  }
  for (std::size_t i = 0; i < 2; ++i) {
    if (present[i])
      set_calibration(i == 0 ? GK_SIDE_LEFT : GK_SIDE_RIGHT, result.sides[i].calibration);
  }
  report.ok = true;
  {
    std::lock_guard lock(calibration_mutex_);
    running_.store(false, std::memory_order_release);
    run_.reset();
    last_report_ = report;
    have_report_ = true;
    report_sequence_ = next_report_sequence();
    ++applied_runs_;
    last_applied_ = std::chrono::system_clock::now();
  }
  util::log_info("pose calibration applied; facing {:.0f} deg from north",
                 result.heading_rad * 57.29577951308232);
  return true;
}

bool PoseTracker::last_report(CalibrationReport &out, std::uint64_t *sequence) const {
  std::lock_guard lock(calibration_mutex_);
  if (!have_report_) return false;
  if (sequence != nullptr) *sequence = report_sequence_;
  out = last_report_;
  return true;
}

void PoseTracker::calibration_cancel() {
  std::lock_guard lock(calibration_mutex_);
  if (!run_) util::raise(util::Errc::bad_state, "no calibration is running");
  running_.store(false, std::memory_order_release);
  run_.reset();
}

}  // namespace gk::device
