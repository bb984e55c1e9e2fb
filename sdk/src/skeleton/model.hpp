// SPDX-License-Identifier: Apache-2.0
// The constant arm-hand body model of one side (paper section 3.3.2, DESIGN.md "The hand pose") and
// its forward kinematics (paper eqs. 24-25), split Pinocchio-style into a constant Model and a
// per-solve Data so that one Model serves any number of solves without hidden state.
//
// Frames (DESIGN.md "Frames, units, time"):
// - BODY: origin midway between the shoulder joint centres, +X to the user's right, +Y up,
//   -Z forward, metres.
// - Every segment frame sits at the segment's proximal joint centre and follows the OpenXR joint
//   rule: +Z points backward along the bone (away from the fingertip), +Y out of the back of the
//   hand (the nail side), +X completes a right-handed frame. The same rule holds on both sides; the
//   frames are not mirrored.
// - Zero joint angles are the forward pose (arms straight forward, palms down, fingers straight and
//   together, thumb straight beside the index, nail up): every segment and joint frame then equals
//   the body frame.
// The left side is the mirror image of the right through the body's YZ plane: with M =
// diag(-1,1,1), p_left = M p_right and R_left = M R_right M for the same joint-angle vector.
#pragma once

#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace gk::skeleton {

enum class Side : std::uint8_t { Left = 0, Right = 1 };

/// "left" or "right".
std::string_view side_name(Side side);

/// The 18 segments of one side, one IMU each, parents before children. Values equal the wire
/// protocol's unit ids (protocol/gk_protocol.h) and index the per-segment arrays below.
enum class Segment : std::uint8_t {
  UpperArm,
  Forearm,
  Hand,
  ThumbMetacarpal,
  ThumbProximal,
  ThumbDistal,
  IndexProximal,
  IndexIntermediate,
  IndexDistal,
  MiddleProximal,
  MiddleIntermediate,
  MiddleDistal,
  RingProximal,
  RingIntermediate,
  RingDistal,
  LittleProximal,
  LittleIntermediate,
  LittleDistal,
};
inline constexpr int kSegmentCount = 18;

/// Segment name used by every CSV format ("upper_arm", ..., "little_distal").
std::string_view segment_name(Segment segment);
std::optional<Segment> segment_from_name(std::string_view name);

/// Reported joints: the 26 hand joints in XR_EXT_hand_tracking order, then shoulder and elbow.
enum class Joint : std::uint8_t {
  Palm,
  Wrist,
  ThumbMetacarpal,
  ThumbProximal,
  ThumbDistal,
  ThumbTip,
  IndexMetacarpal,
  IndexProximal,
  IndexIntermediate,
  IndexDistal,
  IndexTip,
  MiddleMetacarpal,
  MiddleProximal,
  MiddleIntermediate,
  MiddleDistal,
  MiddleTip,
  RingMetacarpal,
  RingProximal,
  RingIntermediate,
  RingDistal,
  RingTip,
  LittleMetacarpal,
  LittleProximal,
  LittleIntermediate,
  LittleDistal,
  LittleTip,
  Shoulder,
  Elbow,
};
inline constexpr int kHandJointCount = 26;  ///< XR_HAND_JOINT_COUNT_EXT
inline constexpr int kJointCount = 28;

/// Lowercase OpenXR joint name without prefix or suffix ("palm", "thumb_tip", ...), or "shoulder",
/// "elbow": the `joint` column of the pose CSV.
std::string_view joint_name(Joint joint);
std::optional<Joint> joint_from_name(std::string_view name);
/// The joint nearer the body on the chain from the shoulder to @p joint (the wrist for the palm
/// and every metacarpal, the previous joint along each finger), or nullopt for the shoulder, the
/// root. The hierarchy of exported skeletons (BVH) and of engine plugins' bone lists.
std::optional<Joint> joint_parent(Joint joint);

/// The degrees of freedom of one side, in radians. Signs are the same on both sides (the left
/// model mirrors the axes, DESIGN.md), each documented for the right arm in the forward pose.
/// Anatomically the forward pose has the shoulder flexed 90 deg and the humerus internally rotated
/// 90 deg with the forearm in neutral (palm down, elbow pointing outwards): only then can the whole
/// arm keep one frame in both calibration poses, as DESIGN.md requires of the shoulder and elbow
/// frames. The N-pose is shoulder elevation -pi/2 and rotation -pi/2, the anatomical neutral.
enum class Dof : std::uint8_t {
  ShoulderElevation,  ///< about +X: + raises the arm (-pi/2: arm hanging down)
  ShoulderAbduction,  ///< about -Y: + swings the arm outwards (to +X on the right)
  ShoulderRotation,   ///< about the upper arm's +Z: + is internal rotation (-pi/2: neutral)
  ElbowFlexion,       ///< about +Y: + bends the forearm (forwards in the N-pose)
  ElbowSupination,    ///< about the forearm's -Z: + turns the palm up (0: neutral)
  WristFlexion,       ///< about -X: + bends the hand towards the palm
  WristDeviation,     ///< about +Y: + radial deviation (towards the thumb)
  ThumbCmcFlexion,    ///< about -Y: + moves the thumb across the palm, towards the little finger
  ThumbCmcAbduction,  ///< about -X: + moves the thumb away from the palm plane, palm side
  ThumbMcpFlexion,    ///< about (-1,-1,0)/sqrt2: + curls the thumb towards the palm centre
  ThumbIpFlexion,     ///< same axis as the MCP
  IndexMcpFlexion,    ///< about -X: + curls the finger towards the palm
  IndexMcpAbduction,  ///< about +Y: + moves the finger towards the thumb (radial)
  IndexPipFlexion,    ///< about -X
  IndexDipFlexion,    ///< about -X
  MiddleMcpFlexion,
  MiddleMcpAbduction,
  MiddlePipFlexion,
  MiddleDipFlexion,
  RingMcpFlexion,
  RingMcpAbduction,
  RingPipFlexion,
  RingDipFlexion,
  LittleMcpFlexion,
  LittleMcpAbduction,
  LittlePipFlexion,
  LittleDipFlexion,
};
inline constexpr int kDofCount = 27;

/// "shoulder_elevation", ..., "little_dip_flexion".
std::string_view dof_name(Dof dof);
std::optional<Dof> dof_from_name(std::string_view name);

/// One joint-angle vector, radians, indexed by Dof. All zeros is the forward pose.
struct JointAngles {
  std::array<double, kDofCount> rad{};

  double &operator[](Dof dof) { return rad[static_cast<std::size_t>(dof)]; }
  double operator[](Dof dof) const { return rad[static_cast<std::size_t>(dof)]; }

  /// Arms straight forward, palms down, fingers straight and together (all zeros).
  static JointAngles forward_pose() { return {}; }
  /// Arms hanging, palms facing the thighs, fingers straight and together.
  static JointAngles n_pose();
};

struct JointLimit {
  double lower_rad = 0.0;
  double upper_rad = 0.0;
};

/// What the joint limits do to the solved angles (docs/joint-angles.md "Limits and modes").
enum class LimitMode : std::uint8_t {
  Clamp = 0,    ///< animation: every reported angle within its limit (the default)
  Measure = 1,  ///< measurement: angles as solved, those beyond their limit only flagged
};
/// "clamp" or "measure".
std::string_view limit_mode_name(LimitMode mode);
std::optional<LimitMode> limit_mode_from_name(std::string_view name);

/// Range of motion per Dof, radians, inclusive. Both the forward pose and the N-pose lie inside.
struct JointLimits {
  std::array<JointLimit, kDofCount> dof{};

  JointLimit &operator[](Dof d) { return dof[static_cast<std::size_t>(d)]; }
  const JointLimit &operator[](Dof d) const { return dof[static_cast<std::size_t>(d)]; }

  /// Ranges that contain the adult active ranges of motion of the AAOS table (Greene & Heckman
  /// 1994) in the forward DOFs; the shoulder is not limited (its angles carry the trunk's turns:
  /// model.cpp, docs/joint-angles.md "Limits and modes").
  static JointLimits defaults();
};

/// The few measurements the body model is scaled from, metres. Defaults: an average adult.
struct BodyMeasurements {
  double hand_length_m = 0.185;       ///< wrist crease to the middle fingertip
  double hand_width_m = 0.085;        ///< breadth across the knuckles (MCP joints)
  double forearm_length_m = 0.265;    ///< elbow joint centre to wrist joint centre
  double upper_arm_length_m = 0.300;  ///< shoulder joint centre to elbow joint centre
  double shoulder_width_m = 0.360;    ///< between the two shoulder joint centres
};

/// Empty when @p m is usable, else a message naming the bad field (<= 0, NaN, or outside
/// human range).
std::optional<std::string> validate(const BodyMeasurements &m);

/// The fingers of HandGeometry, in this order.
enum class Finger : std::uint8_t { Index, Middle, Ring, Little };
inline constexpr int kFingerCount = 4;
/// "index", "middle", "ring", "little".
std::string_view finger_name(Finger finger);

/// One long finger's lengths (docs/body-model.md). Points are in the hand (palm) frame of the
/// RIGHT hand, metres: origin the wrist joint centre, -Z towards the middle fingertip, +Y out of
/// the back of the hand, +X towards the little finger (the thumb is on the -X side); the left
/// model mirrors them (x -> -x).
struct FingerLengths {
  Eigen::Vector3d p_hand_metacarpal_m{};  ///< base of the metacarpal (OpenXR *_metacarpal joint)
  Eigen::Vector3d p_hand_mcp_m{};         ///< MCP joint centre (the knuckle)
  double proximal_m = 0.0;                ///< MCP to PIP joint centre
  double intermediate_m = 0.0;            ///< PIP to DIP joint centre
  double distal_m = 0.0;                  ///< DIP joint centre to the fingertip
};

/// The thumb's lengths, in the same right-hand hand frame.
struct ThumbLengths {
  Eigen::Vector3d p_hand_cmc_m{};  ///< CMC (trapeziometacarpal) joint centre
  double metacarpal_m = 0.0;       ///< CMC to MCP joint centre
  double proximal_m = 0.0;         ///< MCP to IP joint centre
  double distal_m = 0.0;           ///< IP joint centre to the thumb tip
};

/// Every length of the hand model: knuckle positions, phalanx lengths, the thumb, and the OpenXR
/// joint radii of the 26 hand joints. from_measurements() gives the model's defaults; a clinic
/// that measured the hand sets its own. The arm (upper arm, forearm, shoulder width) stays in
/// BodyMeasurements.
struct HandGeometry {
  std::array<FingerLengths, kFingerCount> finger{};  ///< indexed by Finger
  ThumbLengths thumb{};
  /// OpenXR joint radius of each hand joint (indexed by Joint, palm .. little_tip), metres.
  std::array<double, kHandJointCount> joint_radius_m{};

  FingerLengths &operator[](Finger f) { return finger[static_cast<std::size_t>(f)]; }
  const FingerLengths &operator[](Finger f) const { return finger[static_cast<std::size_t>(f)]; }

  /// The default geometry of a hand of @p m's hand length and width: the ratios of Buchholz,
  /// Armstrong & Goldstein (1992) (docs/body-model.md lists every one). Model::build(side, m)
  /// uses exactly this.
  static HandGeometry from_measurements(const BodyMeasurements &m);
};

/// Empty when @p g is usable, else a message naming the bad field by its path in the calibration
/// file and docs/body-model.md ("fingers.index.proximal_m", "thumb.cmc_m[0]",
/// "joint_radius_m.palm"): NaN, <= 0, outside human range, or a point outside the hand.
std::optional<std::string> validate(const HandGeometry &g);
/// True if the two are the same down to the bits of every double.
bool bit_identical(const HandGeometry &a, const HandGeometry &b);
/// Empty when @p limit is usable for @p dof: both ends finite, within [-pi, pi] (the range the
/// solver reports angles in) and lower < upper; else a message naming the Dof.
std::optional<std::string> validate(Dof dof, const JointLimit &limit);
/// Empty when every limit passes validate(Dof, JointLimit), else the first one's message.
std::optional<std::string> validate(const JointLimits &limits);

inline constexpr int kMaxJointDofs = 3;

/// A segment and the joint at its proximal end. Offsets and axes are in the parent segment's frame
/// (the body frame for the upper arm); the joint's rotation is the ordered product
/// R(axis[0], q[dof[0]]) * R(axis[1], q[dof[1]]) * ... (eq. 24's T^{parent,child}); the order is
/// anatomical (e.g. MCP abduction about the metacarpal acts before flexion).
struct SegmentInfo {
  int parent = -1;                     ///< Segment index, or -1: the torso (body frame)
  Eigen::Vector3d p_parent_joint_m{};  ///< joint centre in the parent frame
  int dof_count = 0;
  std::array<Dof, kMaxJointDofs> dof{};               ///< which Dof each axis turns by
  std::array<Eigen::Vector3d, kMaxJointDofs> axis{};  ///< unit axes, in application order
  double length_m = 0.0;  ///< joint centre to the next joint (or the tip) along -Z
  double radius_m = 0.0;  ///< half thickness: the back of the segment is at +Y radius_m
};

/// Where a reported joint sits: a point fixed in a segment, with that segment's orientation.
struct JointSite {
  Segment segment = Segment::Hand;
  Eigen::Vector3d p_segment_joint_m{};
  double radius_m = 0.0;  ///< OpenXR joint radius
};

/// The constant model of one side. Built once; shared read-only by any number of Data.
class Model {
 public:
  /// Throws std::invalid_argument with the message of validate() on bad measurements or limits.
  /// The hand's lengths are HandGeometry::from_measurements(measurements).
  static Model build(Side side, const BodyMeasurements &measurements = {},
                     const JointLimits &limits = JointLimits::defaults());
  /// The same with the hand's lengths given: @p measurements then sets only the arm (upper arm,
  /// forearm, shoulder width) and the segment thicknesses. Throws std::invalid_argument with the
  /// message of validate() on a bad geometry too.
  static Model build(Side side, const BodyMeasurements &measurements, const HandGeometry &geometry,
                     const JointLimits &limits = JointLimits::defaults());

  Side side() const { return side_; }
  const BodyMeasurements &measurements() const { return measurements_; }
  /// The hand's lengths, right-hand coordinates (the left model mirrors them).
  const HandGeometry &geometry() const { return geometry_; }
  const JointLimits &limits() const { return limits_; }
  const SegmentInfo &segment(Segment s) const { return segments_[static_cast<std::size_t>(s)]; }
  const JointSite &joint(Joint j) const { return joints_[static_cast<std::size_t>(j)]; }
  /// Which segment's joint a Dof belongs to.
  Segment dof_segment(Dof d) const { return dof_segment_[static_cast<std::size_t>(d)]; }

  /// True when every angle is within its limit widened by @p tolerance_rad.
  bool within_limits(const JointAngles &q, double tolerance_rad = 0.0) const;
  /// The nearest angles within the limits.
  JointAngles clamp(const JointAngles &q) const;

 private:
  Side side_ = Side::Right;
  BodyMeasurements measurements_{};
  HandGeometry geometry_{};
  JointLimits limits_{};
  std::array<SegmentInfo, kSegmentCount> segments_{};
  std::array<JointSite, kJointCount> joints_{};
  std::array<Segment, kDofCount> dof_segment_{};
};

/// Everything forward_kinematics() writes, all in the BODY frame. Fixed size: FK never allocates.
struct Data {
  std::array<Eigen::Quaterniond, kSegmentCount> q_body_from_segment{};
  std::array<Eigen::Vector3d, kSegmentCount> p_body_segment_m{};  ///< proximal joint centre
  std::array<Eigen::Quaterniond, kJointCount> q_body_from_joint{};
  std::array<Eigen::Vector3d, kJointCount> p_body_joint_m{};
  std::array<double, kJointCount> joint_radius_m{};
  /// Each Dof's rotation axis in the body frame at the current angles (a column of the geometric
  /// Jacobian: d p / d q_k = axis_k x (p - p_body_segment_m[dof_segment(k)])).
  std::array<Eigen::Vector3d, kDofCount> dof_axis_body{};
};

/// Forward kinematics (eqs. 24-25): segment and joint poses in the body frame from joint angles.
/// Angles outside the limits are used as given (clamp first if that matters).
void forward_kinematics(const Model &model, const JointAngles &q, Data &data);

}  // namespace gk::skeleton
