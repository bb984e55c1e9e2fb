// SPDX-License-Identifier: Apache-2.0
// What GloveKit stores per glove (issue 6 item 2): one record per device serial number and side,
// holding every unit's sensor calibration (calibration::UnitCalibration, paper eqs. 5-9) with its
// quality figures, and optionally the pose calibration (skeleton::SideCalibration). The JSON form
// is in calibration_json.hpp and docs/formats.md "Calibration file".
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "calibration/sensor_model.hpp"
#include "skeleton/model.hpp"
#include "skeleton/solver.hpp"

namespace gk::store {

/// The "schema" value of every calibration file.
inline constexpr std::string_view kCalibrationSchema = "glovekit-calibration";
/// Schema version written by this library, "major.minor". A file of a newer major version is
/// refused (VersionMismatch); a newer minor version only appends fields, which are then ignored.
inline constexpr int kSchemaVersionMajor = 1;
/// 1.1 (GloveKit 0.9) appended pose.body_measurements and pose.hand_geometry.
inline constexpr int kSchemaVersionMinor = 1;
/// Longest serial number, characters (the DEVICE_INFO packet's GK_PROTO_SERIAL_MAX).
inline constexpr std::size_t kMaxSerialLength = 24;

/// Plausibility limits of validate(). A value beyond them is not a calibration of a working
/// MPU9250/AK8963 but a corrupted or hand-mangled file; the device is better off uncalibrated.
struct PlausibilityLimits {
  /// Singular values of the accel and gyro corrections (scale x misalignment, eq. 6). The paper's
  /// Table 1 errors are a few per cent; a factor of 2 means a wrong range or a broken unit.
  static constexpr double kMinAccelGyroGain = 0.5;
  static constexpr double kMaxAccelGyroGain = 2.0;
  /// Singular values of the mag correction: soft iron near the hand's metal may be strong.
  static constexpr double kMinMagGain = 0.1;
  static constexpr double kMaxMagGain = 10.0;
  /// |bias| per axis: accel 2 g (datasheet zero-g offset: +-80 mg), gyro 1 rad/s (zero-rate
  /// offset: +-5 deg/s = 0.087 rad/s), mag the AK8963 range 4912 uT (hard iron included).
  static constexpr double kMaxAccelBias_m_s2 = 2.0 * calibration::kStandardGravity_m_s2;
  static constexpr double kMaxGyroBias_rad_s = 1.0;
  static constexpr double kMaxMagBias_uT = GK_SU_MAG_RANGE_UT;
  /// Field norm the mag correction maps onto, uT (geomagnetic field: 22-67 uT; 0: unknown).
  static constexpr double kMaxFieldNorm_uT = 500.0;
  /// Largest | |q| - 1 | of a stored quaternion (skeleton::validate's tolerance).
  static constexpr double kQuaternionNormTolerance = 1e-6;
};

/// Quality figures of one unit's sensor calibration (calibration::CalibrationSessionResult).
struct UnitQuality {
  /// RMS of (|C (v - b)| - norm) / norm of the accel fit, a fraction of g (dimensionless, >= 0).
  double accel_residual_rms_fraction = 0.0;
  /// The same for the mag fit, a fraction of the field norm.
  double mag_residual_rms_fraction = 0.0;
  /// Fraction of the sphere's direction cells hit by the fit's samples, in [0, 1].
  double accel_coverage_fraction = 0.0;
  double mag_coverage_fraction = 0.0;
  /// |static gyro bias| at calibration time, rad/s (>= 0).
  double gyro_bias_norm_rad_s = 0.0;
  /// Whether the calibration met the acceptance thresholds.
  bool accepted = false;
  /// Why not (empty when accepted), for the result table.
  std::string reason;
};

/// One unit's stored calibration.
struct UnitRecord {
  /// Every field is stored: ranges (gyro/accel full scale, mag ASA bytes), the three
  /// SensorCorrection matrices and biases, mag_field_norm_uT. Doubles round-trip bit-exactly.
  calibration::UnitCalibration calibration;
  UnitQuality quality;
};

/// The pose calibration of the side (skeleton/pose_calibration.hpp) and when it was made.
struct PoseRecord {
  std::string created_utc;  ///< "YYYY-MM-DDThh:mm:ssZ"
  /// q_world_from_body and, for units with unit_calibrated true, q_segment_from_imu. The
  /// quaternions of uncalibrated units are not stored (they read back as identity).
  skeleton::SideCalibration calibration = skeleton::SideCalibration::identity();
  /// The body measurements in use when it was saved (docs/body-model.md); nullopt: not stored
  /// (a file of schema 1.0, or a damaged block read as absent with a warning).
  std::optional<skeleton::BodyMeasurements> measurements{};
  /// The side's hand geometry (right-hand coordinates, as skeleton::HandGeometry); nullopt: not
  /// stored, as for the measurements.
  std::optional<skeleton::HandGeometry> geometry{};
};

/// The calibration of one glove.
struct CalibrationRecord {
  std::string serial;  ///< device serial number (DEVICE_INFO), 1..24 printable ASCII characters
  skeleton::Side side = skeleton::Side::Left;
  std::string created_utc;        ///< "YYYY-MM-DDThh:mm:ssZ" (UTC, ISO 8601), see utc_iso8601()
  std::string library_version;    ///< "major.minor.patch" of the library that wrote it
  std::string firmware_version;   ///< "major.minor.patch" of the glove's firmware at calibration
  std::uint32_t hardware_id = 0;  ///< DEVICE_INFO hardware_id (board identity/revision)
  /// Indexed by skeleton::Segment; nullopt: the unit is uncalibrated (absent from the file).
  std::array<std::optional<UnitRecord>, skeleton::kSegmentCount> units{};
  std::optional<PoseRecord> pose;  ///< nullopt: no pose calibration stored
  /// Made on the production line (`glovekit factory-calibrate`): the calibration a glove ships
  /// with in its flash. Kept by the calibration blob's header flags (docs/formats.md); the
  /// calibration file, always the user's own, does not carry it.
  bool factory = false;
};

/// The device a caller expects a file to belong to.
struct DeviceIdentity {
  std::string serial;
  skeleton::Side side = skeleton::Side::Left;
};

/// What is wrong with a record: where (a JSON path of the file format, e.g.
/// "units.index_distal.accel.correction") and what.
struct RecordProblem {
  std::string json_path;
  std::string problem;
};

/// nullopt when @p record can be stored and used, else the first problem found: serial (empty,
/// too long, not printable ASCII), dates and versions (format), every number finite, ranges
/// valid, corrections invertible with det > 0 and singular values and biases within
/// PlausibilityLimits, quality fractions in [0, 1], quaternions of unit norm, body measurements
/// and hand geometry (when present) as skeleton::validate() accepts them.
std::optional<RecordProblem> validate(const CalibrationRecord &record);

/// True if the two records are the same down to the bits of every double (so 0.0 and -0.0
/// differ, and a NaN equals itself). Pose quaternions of uncalibrated units are not compared.
bool bit_identical(const CalibrationRecord &a, const CalibrationRecord &b);

/// @p time as "YYYY-MM-DDThh:mm:ssZ" (UTC, whole seconds).
std::string utc_iso8601(std::chrono::system_clock::time_point time);
/// True for a string of exactly that form with a valid calendar date and time of day.
bool is_utc_iso8601(std::string_view text);
/// @p text in double quotes for an error message, with '"', '\\' and every byte outside
/// printable ASCII escaped (\xNN): text from a file cannot forge log lines or break a terminal.
std::string quoted_for_message(std::string_view text);
/// "major.minor.patch" of this library (GK_VERSION_*).
std::string library_version_string();
/// True for "N.N.N" with decimal numbers (no sign, no leading '+', each at most 9 digits).
bool is_version_string(std::string_view text);

}  // namespace gk::store
