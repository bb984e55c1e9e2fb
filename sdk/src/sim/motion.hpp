// SPDX-License-Identifier: Apache-2.0
// Scripted ground-truth motion of both arms and hands in joint space (skeleton::JointAngles).
//
// A script is a list of pieces on one time line. Each piece blends its start pose to its end pose
// with a minimum-jerk profile (zero velocity and acceleration at both ends) and adds sums of
// sinusoids under a quintic envelope that vanishes with its first two derivatives at both ends.
// The trajectory is therefore C2 everywhere, including where pieces meet. A C2 soft limiter
// (identity inside the limits less a small margin, tanh beyond) keeps every angle inside
// the joint limits. Scripts are deterministic for a seed: the seed picks frequencies, phases and
// the order of the mix, per side.
#pragma once

#include "skeleton/model.hpp"

#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

namespace gk::sim {

enum class MotionKind : std::uint8_t {
  Calibration,        ///< N-pose held 2.5 s, forward pose held 2.5 s, smooth moves between
  FingerWaves,        ///< flexion waves running across the fingers
  Fist,               ///< the hands close to fists and open again
  Pinch,              ///< the thumb pinches each finger in turn
  WristCircles,       ///< wrist flexion and deviation in circles
  Pronation,          ///< forearm pronation-supination with the elbow bent
  ArmSwing,           ///< the arms swung up and down, a little sideways
  SensorCalibration,  ///< 20 still holds (1.25 s) in orientations covering the sphere
  Rest,               ///< arms hanging relaxed, tiny drift
  Default,            ///< Calibration, a 30 s non-stop orientation sweep, then a seeded mix
  /// The calibration wizard's steps: the SensorCalibration holds (56.5 s), 4 s perfectly still
  /// ("gyro_bias"), then Default (which starts with the N-pose and forward-pose holds).
  Wizard,
};

std::string_view motion_name(MotionKind kind);
std::optional<MotionKind> motion_from_name(std::string_view name);
/// Every motion name, for help texts and error messages.
std::span<const std::string_view> motion_names();

struct MotionParams {
  MotionKind kind = MotionKind::Default;
  std::uint64_t seed = 1;
  /// Length the script is built for, s; a repeating mix (Default) is extended to cover it. After
  /// the script ends the last pose is held.
  double duration_s = 600.0;
};

/// A labelled interval of the script, e.g. the calibration poses ("n_pose", "forward_pose"), a
/// whole block ("pinch") or, inside the pinch block, each hold in which the thumb tip touches a
/// finger tip (kPinchLabels).
struct MotionPhase {
  double t_begin_s = 0.0;
  double t_end_s = 0.0;
  std::string_view label;
};

/// The labels of the pinch block's holds, thumb tip on the tip of the index, middle, ring and
/// little finger: the ground truth of pinch detection (tests/gestures/pinch_eval.cpp).
inline constexpr std::string_view kPinchLabels[4] = {"pinch_index", "pinch_middle", "pinch_ring",
                                                     "pinch_little"};

class Motion {
 public:
  /// Throws std::invalid_argument for a duration that is not finite and positive.
  static Motion build(const MotionParams &params, const skeleton::JointLimits &limits);

  /// Joint angles of @p side at @p t_s (seconds from the start of the script). No allocation.
  void evaluate(double t_s, skeleton::Side side, skeleton::JointAngles &q) const;

  /// End of the last piece, s.
  double script_duration_s() const;
  /// The labelled intervals, in time order (calibration holds and each block of the mix).
  std::span<const MotionPhase> phases() const { return phases_; }
  const MotionParams &params() const { return params_; }

 private:
  struct Oscillator {
    std::uint8_t dof = 0;
    double amplitude_rad = 0.0;
    double freq_hz = 0.0;
    double phase_rad = 0.0;
  };
  struct Piece {
    double t_begin_s = 0.0;
    double t_end_s = 0.0;
    double ramp_s = 0.0;  // envelope rise/fall time of the oscillators
    skeleton::JointAngles from[2];
    skeleton::JointAngles to[2];
    std::uint32_t osc_begin[2] = {0, 0};
    std::uint32_t osc_end[2] = {0, 0};
  };
  friend class ScriptBuilder;
  friend class Wearer;

  MotionParams params_{};
  skeleton::JointLimits limits_{};
  std::vector<Piece> pieces_;
  std::vector<Oscillator> oscillators_;
  std::vector<MotionPhase> phases_;
};

/// What the simulated wearer does: follow its Motion, or what a calibration step asks of the
/// user. The glove learns the step from the host's CMD_CALIB_CUE (docs/protocol.md), the values of
/// gk_proto_calib_cue.
enum class WearerTask : std::uint8_t {
  FollowMotion = 0,  ///< the configured Motion, at its own time (it ran on meanwhile)
  /// The SensorCalibration holds (56.5 s) from the cue on, again and again (a refused run
  /// restarts and wants them again).
  SensorSweep = 1,
  KeepStill = 2,  ///< the arms hanging relaxed (the rest pose), perfectly still
  /// The pose calibration as the wizard explains it: the N-pose held 2.5 s, the forward pose held
  /// 2.5 s, the arms down to rest for 3 s, and again. The holds are found only once the wearer
  /// moves on (the engine's hold detector closes a hold when the motion resumes), so the wearer
  /// does not wait for the next cue to move on.
  NPose = 3,
  /// The same sequence from the move into the forward pose on. A cue from one of these two to
  /// the other is ignored: the wearer is already doing both.
  ForwardPose = 4,
};

/// "follow_motion", "sensor_sweep", "keep_still", "n_pose", "forward_pose".
std::string_view wearer_task_name(WearerTask task);

/// Length of the minimum-jerk blend from one task to the next, s: about the time a person takes
/// to move into a pose asked for (the scripts' moves take 1.5-2 s).
inline constexpr double kWearerBlend_s = 1.5;

/// The simulated wearer: a Motion, and the calibration tasks the glove is cued with on top of it.
/// Each cue starts a blend, at the time it arrived, from what the wearer did to the new task,
/// weighted by the minimum-jerk profile (zero first and second derivatives at both ends); every
/// task is C2 in time, so the wearer's trajectory stays C2 through any sequence of cues, however
/// close together, and inside the joint limits (a convex blend of poses inside them). After
/// FollowMotion the wearer is back on the Motion at its present time. A motion that does the
/// step itself when it is cued (the default motion's N-pose and forward-pose holds at its start,
/// the wizard's sweep and still hold) is left as it is: the task's script is aligned with the
/// motion's own, so the blend changes nothing, and it repeats the step should the run want more.
/// Not thread-safe.
class Wearer {
 public:
  /// Throws std::invalid_argument as Motion::build does.
  Wearer(const MotionParams &params, const skeleton::JointLimits &limits);

  const Motion &motion() const { return motion_; }
  /// The task of the last cue (FollowMotion before any).
  WearerTask task() const { return cues_.empty() ? WearerTask::FollowMotion : cues_.back().task; }
  /// From true time @p t_s on, do @p task (a cue earlier than the last one is taken at the last
  /// one's time: the past is not rewritten). A cue of the task already being done is ignored.
  /// Allocates (once per cue, never per frame).
  void cue(WearerTask task, double t_s);
  /// Joint angles of @p side at @p t_s. No allocation.
  void evaluate(double t_s, skeleton::Side side, skeleton::JointAngles &q) const;

 private:
  struct Cue {
    WearerTask task;
    double t_begin_s;  // the blend into the task starts here
    double origin_s;   // the task's script runs on t - origin_s
  };
  /// Where the task's script starts when the motion itself does that step at @p t_s (the
  /// default motion's pose holds, the wizard's sweep): aligned with the motion's own, so that
  /// the wearer changes nothing of a motion that already does what is asked.
  std::optional<double> aligned_origin(WearerTask task, double t_s) const;
  void evaluate_task(const Cue &cue, double t_s, skeleton::Side side,
                     skeleton::JointAngles &q) const;

  Motion motion_;
  Motion sweep_;  // the SensorCalibration holds, repeated, on the time since their cue
  Motion poses_;  // N-pose, forward pose, rest, repeated, on the time since their cue
  double forward_offset_s_ = 0.0;  // where poses_ starts moving into the forward pose
  double n_pose_begin_s_ = 0.0;    // where poses_ first holds the N-pose
  skeleton::JointLimits limits_;
  std::vector<Cue> cues_;
};

/// The C2 soft limiter used by Motion: identity on [lower + margin, upper - margin], tanh beyond,
/// approaching the limits asymptotically (never beyond them). Exposed for tests.
double soft_limit(double x_rad, const skeleton::JointLimit &limit, double margin_rad);

/// Margin of soft_limit() used by the scripts, rad.
inline constexpr double kSoftLimitMarginRad = 0.03;

}  // namespace gk::sim
