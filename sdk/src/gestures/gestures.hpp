// SPDX-License-Identifier: Apache-2.0
// Hand gestures from one solved pose (docs/gestures.md): pinch strength per finger (thumb tip to
// finger tip), grab strength, normalised curl and splay per digit (0..1, as OpenGloves and Unity
// XR Hands present them) and an aim pose with the semantics of XR_FB_hand_tracking_aim. Pure
// computation on the 26 OpenXR hand joints plus the shoulder, in the body frame: no I/O, no
// threads, no allocation. Params (thresholds, constant) are apart from the Tracker's State (the
// pinch and grab hysteresis per side).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "skeleton/model.hpp"

namespace gk::gestures {

/// Digits in curl and splay arrays: thumb = 0, index, middle, ring, little = 4.
inline constexpr int kDigitCount = 5;
/// Pinches: the thumb with index = 0, middle, ring, little = 3.
inline constexpr int kPinchCount = 4;

/// Thresholds and ranges; every default is documented in docs/gestures.md, which gives the why.
struct Params {
  /// Gap between the surfaces of the thumb tip and the finger tip (centre distance less both
  /// OpenXR tip radii) at which the pinch strength reaches 1, m.
  double pinch_closed_gap_m = 0.010;
  /// Gap at and beyond which the pinch strength is 0, m; strength is linear in between.
  double pinch_open_gap_m = 0.045;
  /// A pinch begins when the strength rises to this value or above ...
  double pinch_begin_strength = 0.85;
  /// ... and ends when it falls to this value or below (hysteresis: begin > end).
  double pinch_end_strength = 0.60;
  /// Mean curl of the four long fingers at which the grab strength is 0 ...
  double grab_open_curl = 0.30;
  /// ... and at which it reaches 1; linear in between.
  double grab_closed_curl = 0.70;
  /// A grab begins at this grab strength or above and ends at grab_end_strength or below.
  double grab_begin_strength = 0.85;
  double grab_end_strength = 0.50;
  /// Flexion of each long finger's MCP, PIP and DIP (index .. little) that counts as fully
  /// curled, rad; curl = sum of the three flexions (negative ones count 0) over their sum.
  std::array<std::array<double, 3>, 4> finger_curl_full_rad = {
      {{1.57, 1.75, 1.22}, {1.57, 1.75, 1.22}, {1.57, 1.75, 1.22}, {1.57, 1.75, 1.22}}};
  /// Flexion of the thumb's MCP and IP that counts as fully curled, rad.
  std::array<double, 2> thumb_curl_full_rad = {1.0, 1.3};
  /// Angle in the palm plane between a finger's proximal bone and its neighbour's (index with
  /// middle, middle with ring, ring with little, little with ring) at which splay reaches 1, rad;
  /// 0 with the fingers together (parallel).
  double finger_splay_full_rad = 0.35;
  /// Angle in the palm plane between the thumb's metacarpal and the index metacarpal at which the
  /// thumb's splay is 0 (thumb against the hand) and 1 (thumb spread), rad.
  double thumb_splay_zero_rad = 0.20;
  double thumb_splay_full_rad = 0.90;
};

/// Empty if @p params is usable, else a message naming the first bad field (not finite, out of
/// range, a begin threshold not above its end threshold, a closed value not below its open one).
std::optional<std::string> validate(const Params &params);

/// What compute() reads: the joint poses of one side in the body frame, as the solver gives them
/// (indexed by skeleton::Joint, in OpenXR's order), with validity per joint.
struct HandJoints {
  skeleton::Side side = skeleton::Side::Right;
  std::array<Eigen::Vector3d, skeleton::kJointCount> p_body_joint_m{};
  std::array<Eigen::Quaterniond, skeleton::kJointCount> q_body_from_joint{};
  std::array<double, skeleton::kJointCount> radius_m{};
  std::uint32_t valid_joints = 0;  ///< bit j: joint j (a skeleton::Joint) is valid
};

/// The pose of the aim ray (XR_FB_hand_tracking_aim's aimPose) in the body frame: -Z along the
/// ray, +Y as near the body's up as the ray allows, origin between the thumb and index knuckles.
struct AimPose {
  Eigen::Vector3d p_body_aim_m = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_body_from_aim = Eigen::Quaterniond::Identity();
  bool valid = false;
};

/// The gestures of one pose. Strengths, curls and splays are 0 where their joints are invalid.
struct HandGestures {
  std::array<double, kPinchCount> pinch_strength{};  ///< 0..1 per finger (index .. little)
  std::array<double, kPinchCount> pinch_gap_m{};     ///< surface gap, m (may be < 0: overlap)
  std::uint32_t pinch_valid = 0;                     ///< bit f: both tips valid
  double grab_strength = 0.0;                        ///< 0..1
  bool grab_valid = false;
  std::array<double, kDigitCount> curl{};   ///< 0 straight .. 1 fully curled, per digit
  std::array<double, kDigitCount> splay{};  ///< 0 together .. 1 spread, per digit
  std::uint32_t digit_valid = 0;            ///< bit d: curl and splay of digit d are valid
  AimPose aim;
  /// Hysteresis states after this pose (set by Tracker::update; compute() leaves them 0).
  std::uint32_t pinching = 0;  ///< bit f: finger f pinches
  bool grabbing = false;
};

/// The stateless part: every strength, curl, splay and the aim pose of @p joints. No allocation.
void compute(const Params &params, const HandJoints &joints, HandGestures &out);

/// A change of a hysteresis state, reported by Tracker::update.
struct Event {
  enum class Kind : std::uint8_t { PinchBegin, PinchEnd, GrabBegin, GrabEnd };
  Kind kind = Kind::PinchBegin;
  int finger = 0;         ///< 0 index .. 3 little for pinches; 0 for grabs
  double strength = 0.0;  ///< the strength that crossed the threshold
};

/// The events of one update: at most one per pinch finger and one for the grab.
struct Events {
  std::array<Event, kPinchCount + 1> items{};
  int count = 0;
};

/// compute() plus the pinch and grab hysteresis of both sides. A side's states change only on a
/// valid measurement: an invalid one (a tip not valid) holds them, so one bad frame neither ends
/// a pinch nor starts a new one. Not thread-safe; no allocation.
class Tracker {
 public:
  /// Throws std::invalid_argument with validate()'s message for bad @p params.
  explicit Tracker(const Params &params = {});

  const Params &params() const { return params_; }
  /// Throws std::invalid_argument as the constructor; the states are kept (the new thresholds
  /// apply from the next update).
  void set_params(const Params &params);
  /// Forgets both sides' states (no events are reported for what was pinching).
  void reset();

  /// The gestures of @p joints into @p out, their hysteresis states updated; @p events receives
  /// the state changes of this update.
  void update(const HandJoints &joints, HandGestures &out, Events &events);

 private:
  struct SideState {
    std::uint32_t pinching = 0;
    bool grabbing = false;
  };
  Params params_;
  std::array<SideState, 2> state_{};
};

/// HandJoints from forward kinematics' output (every joint valid).
HandJoints joints_from(skeleton::Side side, const skeleton::Data &data);

}  // namespace gk::gestures
