// SPDX-License-Identifier: Apache-2.0
// The engine's skeleton stage: per side one skeleton::Solver fed with every fused frame, the latest
// solved pose for readers and waiters, the body measurements, and the pose calibration run that
// finds the solvers' calibration (skeleton/pose_calibration.hpp, docs/calibration.md).
//
// Threads: on_frame() runs on a side's stream thread, right after that frame's fusion; everything
// else on API threads. Each side's solver, input and result are guarded by that side's mutex (the
// API threads take it only to swap the model or the calibration, so the stream thread does not
// wait in practice); the calibration run has its own mutex, shared by both sides' threads. Per
// frame nothing is allocated.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "device/engine_types.hpp"
#include "device/pose_history.hpp"
#include "skeleton/angles.hpp"
#include "skeleton/model.hpp"
#include "skeleton/pose_calibration.hpp"
#include "skeleton/recentre.hpp"
#include "skeleton/solver.hpp"
#include "util/result.hpp"

namespace gk::device {

/// Why a side's pose calibration waits, for CalibrationStatus::reason: the unit that moves
/// and its rate, how long the hold has lasted, or what keeps the run from starting at all.
std::string pose_wait_reason(gk_side side, const skeleton::PoseCalibrationStatus &status,
                             const skeleton::PoseCalibrationParams &params);

/// Increasing numbers for finished calibration attempts of any kind: the newest report wins.
std::uint64_t next_report_sequence();

/// A side's pose calibration changed since its previous frame (PoseTracker::on_frame): the one
/// used from this frame on, nullopt when it was removed. For the recording's calibration records.
struct PoseCalibrationChange {
  bool changed = false;
  std::optional<skeleton::SideCalibration> calibration;
};

class PoseTracker {
 public:
  /// @p solver_params: both sides' solvers (EngineConfig::solver).
  explicit PoseTracker(const skeleton::SolverParams &solver_params = {});
  ~PoseTracker();
  PoseTracker(const PoseTracker &) = delete;
  PoseTracker &operator=(const PoseTracker &) = delete;

  /// Which sides the device has (pose calibration requires each of them).
  void set_present(gk_side side, bool present);

  /// Rebuilds both sides' models; each side's hand geometry becomes
  /// HandGeometry::from_measurements(). Throws util::Error(Errc::invalid_argument) naming the
  /// field.
  void set_measurements(const skeleton::BodyMeasurements &measurements);
  skeleton::BodyMeasurements measurements() const;
  /// Rebuilds @p side's model with @p geometry (the arm keeps the measurements). Throws
  /// util::Error(Errc::invalid_argument) naming the field; nothing changes then.
  void set_hand_geometry(gk_side side, const skeleton::HandGeometry &geometry);
  skeleton::HandGeometry hand_geometry(gk_side side) const;
  /// A stored calibration's lengths (docs/body-model.md "Saved with the calibration"):
  /// @p measurements for both sides' arms, @p geometry for @p side's hand. The other side's hand
  /// is rescaled to the new measurements when it had the defaults of the old ones, else kept.
  /// Throws util::Error(Errc::invalid_argument) naming the field; nothing changes then.
  void restore_body(gk_side side, const skeleton::BodyMeasurements &measurements,
                    const skeleton::HandGeometry &geometry);

  /// The convention of the angles in the poses handed out (HandPose::joint_angles_rad); the
  /// solver works in forward angles either way. Any thread; the next solved frame uses it.
  void set_angle_convention(skeleton::AngleConvention convention);
  skeleton::AngleConvention angle_convention() const;
  /// Sets one DOF's limit (forward convention, rad) on both sides' models. Throws
  /// util::Error(Errc::invalid_argument) naming the DOF (skeleton::validate), nothing changed.
  void set_joint_limit(skeleton::Dof dof, const skeleton::JointLimit &limit);
  skeleton::JointLimit joint_limit(skeleton::Dof dof) const;
  /// Clamp (the default) or measure, both sides (docs/joint-angles.md "Limits and modes").
  void set_limit_mode(skeleton::LimitMode mode);
  skeleton::LimitMode limit_mode() const;

  /// Installs a side's calibration (from a finished run or a stored one). Throws util::Error
  /// (Errc::invalid_argument) when it is malformed.
  void set_calibration(gk_side side, const skeleton::SideCalibration &calibration);
  bool calibrated(gk_side side) const;
  /// The side's pose calibration in use, nullopt when it has none.
  std::optional<skeleton::SideCalibration> calibration(gk_side side) const;
  /// Removes the side's pose calibration (reset to factory): no poses until the next one, and
  /// latest()/wait() refuse again.
  void clear_calibration(gk_side side);
  /// How many pose calibration runs (and re-centres) were applied since construction and, through
  /// @p when, when the last one was: the device compares the count to tell a calibration of this
  /// session from a stored one it installed.
  std::uint64_t applied_runs(std::chrono::system_clock::time_point *when = nullptr) const;

  /// Stream thread: feeds the calibration run and, once calibrated, solves @p frame. Returns the
  /// pose to hand to the pose callback, or nullptr (not calibrated). The pointer stays valid until
  /// the next on_frame() of the side. @p change (optional) says whether the side's pose
  /// calibration changed (set_calibration, clear_calibration, a finished run) since its previous
  /// frame, and which one this frame is solved with: decided under the side's lock, with the solve.
  const HandPose *on_frame(const Frame &frame, PoseCalibrationChange *change = nullptr);
  /// The side's stream started (true) or ended (false): waiters return on the end.
  void set_streaming(gk_side side, bool streaming);

  /// The side's latest pose into @p out; Errc::timeout while none was solved since its pose
  /// calibration. Throws util::Error (Errc::bad_state) when the side has no pose calibration.
  util::Result latest(gk_side side, HandPose &out) const;
  /// Waits up to @p timeout_ns for a pose with an index above @p after_index: Errc::timeout when
  /// none came in time, Errc::disconnected when the side's stream ended. Throws util::Error
  /// (Errc::bad_state) when the side has (or is left with) no pose calibration.
  util::Result wait(gk_side side, std::uint64_t after_index, std::int64_t timeout_ns,
                    HandPose &out) const;

  /// The side's recent solved poses (gk_device_get_pose_at): fed by on_frame(), emptied when the
  /// side's pose calibration changes. Any thread.
  const PoseHistory &history(gk_side side) const { return side_state(side).history; }

  // The pose calibration run. Throws util::Error(Errc::bad_state) when the run's state does
  // not allow the call.
  /// @p auto_finish: finish on the stream thread once every present side is done.
  void calibration_start(bool auto_finish);
  CalibrationStatus calibration_status(gk_side side) const;
  /// Solves the run; applies it and ends the run when good (true), else restarts it (false).
  /// @p automatic (the stream thread's auto-finish): only when every required side is still
  /// done, else nothing happens (the other side's thread finished it first).
  bool calibration_finish(CalibrationReport &report, bool automatic = false);
  void calibration_cancel();
  /// The report of the last finished attempt and its sequence number (next_report_sequence());
  /// false if there was none.
  bool last_report(CalibrationReport &out, std::uint64_t *sequence = nullptr) const;
  bool calibration_running() const { return running_.load(std::memory_order_acquire); }

  /// Re-centre (skeleton/recentre.hpp, docs/calibration.md): takes the next
  /// RecentreParams::duration_s of frames of every side with a pose calibration, then turns those
  /// sides' body frame about world up, mountings unchanged. Blocks the calling thread until then,
  /// at most @p timeout_ns. Returns the change of the direction the user faces (clockwise from
  /// north), rad. Throws util::Error: Errc::bad_state (no pose calibration, another re-centre
  /// running, not streaming), Errc::timeout (the window did not fill),
  /// Errc::disconnected (the stream ended), Errc::calibration_failed (the user moved or was
  /// not in the pose: the message names the unit); nothing changes then.
  double recenter(std::int64_t timeout_ns);

 private:
  struct Side {
    mutable std::mutex mutex;
    mutable std::condition_variable published;
    std::unique_ptr<skeleton::Solver> solver;
    bool present = false;
    bool calibrated = false;
    bool streaming = false;
    // Every change of the calibration counts one; on_frame reports the frames where it moved.
    std::uint64_t calibration_epoch = 0;
    std::uint64_t reported_epoch = 0;
    skeleton::SolverInput input{};
    std::unique_ptr<skeleton::SolveResult> result;
    HandPose work{};    // built by the stream thread
    HandPose latest{};  // published copy
    std::uint64_t poses = 0;

    // Every published pose with its joint rates (own mutex), and the stream thread's scratch.
    PoseHistory history;
    JointRates rates{};

    // Calibration feed, converted on the stream thread (under calibration_mutex_).
    std::array<Eigen::Quaterniond, skeleton::kSegmentCount> q_world_from_imu{};
    std::array<Eigen::Vector3d, skeleton::kSegmentCount> gyro_rad_s{};
    std::array<Eigen::Vector3d, skeleton::kSegmentCount> accel_m_s2{};
    std::array<bool, skeleton::kSegmentCount> valid{};
  };

  Side &side_state(gk_side side) { return sides_[static_cast<std::size_t>(side)]; }
  const Side &side_state(gk_side side) const { return sides_[static_cast<std::size_t>(side)]; }
  /// Returns true when an auto-finishing run has everything it needs.
  bool feed_calibration(Side &s, gk_side side, const Frame &frame);
  void feed_recentre(Side &s, gk_side side, const Frame &frame);
  void solve(Side &s, gk_side side, const Frame &frame);
  skeleton::PoseCalibrationParams calibration_params() const;

  std::array<Side, 2> sides_;
  /// Builds both sides' solvers for @p measurements, @p geometry (by gk_side), @p limits and
  /// @p mode and swaps them in, calibrations and solver state kept; throws before anything
  /// changes. Under measurements_mutex_.
  void rebuild_locked(const skeleton::BodyMeasurements &measurements,
                      const std::array<skeleton::HandGeometry, 2> &geometry,
                      const skeleton::JointLimits &limits, skeleton::LimitMode mode);

  mutable std::mutex measurements_mutex_;
  skeleton::BodyMeasurements measurements_{};
  // The limits and their mode (under measurements_mutex_, which also guards rebuilding the models).
  skeleton::JointLimits limits_ = skeleton::JointLimits::defaults();
  skeleton::LimitMode limit_mode_ = skeleton::LimitMode::Clamp;
  /// Each side's hand lengths (by gk_side), under measurements_mutex_.
  std::array<skeleton::HandGeometry, 2> geometry_{
      skeleton::HandGeometry::from_measurements(skeleton::BodyMeasurements{}),
      skeleton::HandGeometry::from_measurements(skeleton::BodyMeasurements{})};

  mutable std::mutex calibration_mutex_;
  std::atomic<bool> running_{false};
  bool auto_finish_ = false;
  bool have_report_ = false;
  std::uint64_t report_sequence_ = 0;
  CalibrationReport last_report_;   // under calibration_mutex_
  std::uint64_t applied_runs_ = 0;  // under calibration_mutex_
  std::chrono::system_clock::time_point last_applied_{};
  std::unique_ptr<skeleton::PoseCalibration> run_;
  // The re-centre window (under calibration_mutex_; a pose calibration run may go on beside it).
  std::atomic<bool> recentring_{false};
  std::condition_variable recentre_progress_;
  std::unique_ptr<skeleton::Recentre> recentre_;
  // gk_device_set_angle_convention(): read by the stream threads at every solve.
  std::atomic<skeleton::AngleConvention> angle_convention_{skeleton::AngleConvention::Forward};
};

}  // namespace gk::device
