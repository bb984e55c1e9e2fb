// SPDX-License-Identifier: Apache-2.0
// One simulated glove (one side): scripted motion on the skeleton's body model, 18 IMU units
// riding on its segments, and the sample frames they produce, with full ground truth.
//
// Frames: WORLD is East-North-Up (fusion's navigation frame, DESIGN.md). BODY is the skeleton's
// body frame at pose calibration, fixed in the world: +Y up, the user facing `heading_deg`
// clockwise from north. With body sway off the torso stays in BODY; with sway on, the shoulders
// move and every pose in the ground truth is still reported in the fixed BODY frame.
//
// Time: the device counts microseconds on its own crystal, which runs `clock_drift_ppm` fast;
// frames are exactly periodic on that clock (as a timer-driven firmware's are), so on true time
// they are spaced 1/rate / (1 + drift). Ground truth is given at the true time t_s since the stream
// began.
#pragma once

#include "protocol/gk_protocol.h"
#include "sim/imu.hpp"
#include "sim/motion.hpp"
#include "skeleton/model.hpp"

#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

namespace gk::sim {

/// An optional magnet near the hand: a point dipole whose field adds to the earth field at the
/// hand and finger units (segments hand .. little_distal).
struct MagnetParams {
  bool enabled = false;
  /// true: the magnet is fixed in the hand segment frame (a tool held in the hand, a watch);
  /// false: fixed in the BODY frame (a magnet on the desk).
  bool attached_to_hand = true;
  Eigen::Vector3d p_m{0.0, -0.04, -0.06};      ///< position, m (hand or BODY frame)
  Eigen::Vector3d moment_Am2{0.0, 0.0, 0.02};  ///< dipole moment, A m^2 (same frame)
};

/// Small sway of the torso about a pivot at the hips (off by default: the paper assumes a still
/// body, section 3.3).
struct SwayParams {
  double amplitude_rad = 0.0;  ///< yaw and pitch amplitude, rad
  double amplitude_m = 0.0;    ///< forward-backward translation amplitude, m
  double freq_hz = 0.25;
};

struct Environment {
  double gravity_m_s2 = 9.81;    ///< local gravity magnitude (paper: 9.81)
  double earth_field_uT = 50.0;  ///< total intensity of the geomagnetic field
  double dip_deg = 65.0;         ///< inclination below the horizontal (northern mid-latitudes)
  double heading_deg = 35.0;     ///< direction the user faces, clockwise from magnetic north
  MagnetParams magnet{};
  SwayParams sway{};
};

struct ImuConfig {
  ImuRanges ranges{};
  NoiseParams noise{};
  ErrorSizes error_sizes{};
  bool sensor_errors = true;    ///< scale, misalignment, biases, soft/hard iron
  bool noise_enabled = true;    ///< white noise and gyro bias walk
  bool mounting_errors = true;  ///< random tilts/offsets around the nominal mounting
};

enum class SideSelection : std::uint8_t { Left, Right, Both };

/// Ground truth of one frame of one glove, written by GloveSim::next_frame().
struct UnitTruth {
  Eigen::Quaterniond q_world_from_imu = Eigen::Quaterniond::Identity();
  Eigen::Quaterniond q_body_from_imu = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p_body_imu_m = Eigen::Vector3d::Zero();
  ImuSample sample{};  ///< error-free SI sample, IMU axes (magnetometer remapped to them)
  Eigen::Vector3d gyro_bias_rad_s = Eigen::Vector3d::Zero();  ///< true bias now, IMU axes
};

struct SideFrame {
  skeleton::Side side = skeleton::Side::Right;
  double t_s = 0.0;  ///< true time since the stream's first frame
  skeleton::JointAngles q{};
  skeleton::Data pose{};  ///< segments and joints in the BODY frame
  std::array<UnitTruth, skeleton::kSegmentCount> units{};
  gk_proto_raw_samples raw{};  ///< what the device sends (seq, device t_us, counts, status)
};

/// Everything the simulator is configured by. Validated by validate(SimConfig).
struct SimConfig {
  std::uint64_t seed = 1;
  MotionKind motion = MotionKind::Default;
  double motion_duration_s = 600.0;  ///< script length (then the last pose is held)
  std::uint16_t rate_hz = 100;       ///< sample frames per second, 50..1000
  SideSelection sides = SideSelection::Both;
  bool realtime = true;   ///< SimStream: pace frames to the device clock (false: as fast as read)
  bool autostart = true;  ///< SimStream: stream from open, without waiting for CMD_START
  /// SimGlove: the frames it sends from the start, until a CMD_SET_MODE (a real glove boots in
  /// raw mode; the engine asks for compact with CMD_SET_MODE after the hello, docs/protocol.md).
  gk_proto_mode mode = GK_PROTO_MODE_RAW;
  /// SimStream: sample frames per glove, then the stream ends (0: no end). A finite session gives
  /// a recording of exactly that many frames per glove, whatever the reader's pace.
  std::uint64_t max_frames = 0;
  skeleton::BodyMeasurements body{};
  skeleton::JointLimits limits = skeleton::JointLimits::defaults();
  ImuConfig imu{};
  Environment environment{};
  /// Units that do not answer (bit s = segment s, both gloves): their counts are 0 with
  /// GK_PROTO_UNIT_MISSING, as when an MPU9250 is off its SPI bus. Ground truth is still given.
  std::uint32_t missing_units_mask = 0;
  double clock_drift_ppm_right = 20.0;  ///< device crystal error of the right glove, ppm
  double clock_drift_ppm_left = -12.0;  ///< and of the left glove
  /// SimStream: called from read() with each frame's ground truth (for --truth / --imu-csv).
  std::function<void(const SideFrame &)> on_frame;
  /// SimGlove: the flash holds the glove's factory calibration (sim/factory_calibration.hpp),
  /// as a glove that left the production line; false: empty, as before the line
  /// (`sim://?factory=0`).
  bool factory_calibration = true;
  /// SimGlove: the wearer does what the glove's calibration cues ask (CMD_CALIB_CUE, still
  /// ACKed either way); false: it keeps to its motion, a user who does not follow the wizard
  /// (`sim://?wearer=0`, for tests of runs that must fail).
  bool wearer_follows_cues = true;
  /// SimGlove: flips the bits of this byte of the factory blob (a flash damaged since the line);
  /// for tests of the engine's refusal. Beyond the blob's end: no effect.
  std::optional<std::size_t> factory_blob_damage_offset;
};

/// Empty when @p config is usable, else a message naming the bad field.
std::optional<std::string> validate(const SimConfig &config);

inline constexpr std::uint16_t kMinRateHz = 50;
inline constexpr std::uint16_t kMaxRateHz = 1000;

/// The simulated glove of one side. Deterministic for (config.seed, side). Not thread-safe.
class GloveSim {
 public:
  /// Throws std::invalid_argument with validate()'s message on a bad configuration.
  GloveSim(const SimConfig &config, skeleton::Side side);

  skeleton::Side side() const { return side_; }
  const skeleton::Model &model() const { return model_; }
  const Motion &motion() const { return wearer_.motion(); }
  /// The wearer: the motion and the calibration tasks the glove was cued with.
  const Wearer &wearer() const { return wearer_; }
  /// The glove was cued (CMD_CALIB_CUE) at true time @p t_s: the wearer does @p task from then
  /// on (Wearer::cue; frames already made are not changed).
  void cue(WearerTask task, double t_s) { wearer_.cue(task, t_s); }
  const SimConfig &config() const { return config_; }
  /// Ground truth of the mounting and the sensor errors of unit @p s (tests and reports only).
  const Mounting &mounting(skeleton::Segment s) const { return mountings_[idx(s)]; }
  const ImuUnit &unit(skeleton::Segment s) const { return units_[idx(s)]; }
  const Eigen::Quaterniond &q_world_from_body() const { return q_world_from_body_; }
  double clock_drift_ppm() const { return drift_ppm_; }

  std::uint16_t rate_hz() const { return rate_hz_; }
  /// Changes the rate for the following frames. Throws std::invalid_argument outside 50..1000.
  void set_rate_hz(std::uint16_t rate_hz);

  /// Device clock (microseconds since its boot) of the next frame.
  std::uint64_t next_frame_device_us() const;
  /// Moves the next frame to device time @p device_us (after a pause in streaming); never back.
  void skip_to_device_us(std::uint64_t device_us);
  /// The next frame is taken at device time @p device_us (at least the boot time): the device's
  /// own schedule says when it samples (SimGlove runs the firmware's).
  void set_next_frame_device_us(std::uint64_t device_us);
  /// Device clock at true time @p t_s, and back.
  std::uint64_t device_us_at(double t_s) const;
  double true_time_at(std::uint64_t device_us) const;

  /// Computes the next frame: ground truth and the counts the device sends. No allocation.
  void next_frame(SideFrame &out);

  /// Ground truth (angles, poses, unit orientations, error-free samples) at true time @p t_s,
  /// without sampling the sensors or advancing. No allocation.
  void truth_at(double t_s, SideFrame &out) const;

  /// The glove's identity (serial, hardware id, side) and nominal sensor description as a
  /// DEVICE_INFO; @p mode a gk_proto_mode, @p flags GK_PROTO_INFO_* bits. What goes on the wire
  /// is the firmware's DEVICE_INFO (SimGlove), which takes the identity from here.
  gk_proto_device_info device_info(std::uint16_t token, std::uint8_t mode,
                                   std::uint8_t flags) const;

 private:
  static std::size_t idx(skeleton::Segment s) { return static_cast<std::size_t>(s); }
  struct Kinematics;
  void kinematics_at(double t_s, Kinematics &k) const;

  SimConfig config_;
  skeleton::Side side_;
  skeleton::Model model_;
  Wearer wearer_;
  std::array<Mounting, skeleton::kSegmentCount> mountings_{};
  std::array<ImuUnit, skeleton::kSegmentCount> units_{};
  Eigen::Quaterniond q_world_from_body_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d earth_field_world_uT_ = Eigen::Vector3d::Zero();
  double drift_ppm_ = 0.0;
  std::uint64_t boot_us_ = 0;   // device clock at the stream's first frame
  double next_frame_us_ = 0.0;  // device clock of the next frame, us since boot_us_
  std::uint16_t rate_hz_ = 100;
  std::uint32_t seq_ = 0;
  std::uint64_t last_mag_slot_ = ~std::uint64_t{0};
};

}  // namespace gk::sim
