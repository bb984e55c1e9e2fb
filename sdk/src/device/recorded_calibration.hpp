// SPDX-License-Identifier: Apache-2.0
// The calibration records of a .gkrec recording (docs/recording.md, "Calibration records"): the
// calibration of one link (its glove's sensor calibration of every unit and its side's pose
// calibration, with where each came from) from one of the link's frames on. The device writes one
// when a link's recording begins (what is in force) and one whenever the calibration in use
// changes (Device::record_calibration); a replay applies each at the frame it names, so that the
// engine converts, fuses and solves every frame as the live run did.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "calibration/sensor_model.hpp"
#include "device/engine_types.hpp"
#include "protocol/gk_protocol.h"
#include "skeleton/solver.hpp"

namespace gk::device {

/// The payload's own version (its first byte); a newer one is not read (the link replays on its
/// nominal calibration, with a warning).
inline constexpr std::uint8_t kRecordedCalibrationVersion = 1;
/// Bytes before the JSON text: version, changed, sources, calibrated mask, frames.
inline constexpr std::size_t kRecordedCalibrationPrefixBytes = 24;
/// Calibration records read from one recording at most (all links); later ones are not applied
/// and the replay says so. A live session changes its calibration a few times.
inline constexpr std::size_t kMaxRecordedCalibrations = 4096;

struct RecordedCalibration {
  /// Which parts changed at first_frame: the sensor calibration (the filters restart, as live)
  /// and/or the pose calibration (the solver restarts). A link's first record has both.
  static constexpr std::uint8_t kSensor = 1;
  static constexpr std::uint8_t kPose = 2;
  std::uint8_t changed = kSensor | kPose;
  CalibrationSource sensor_source = CalibrationSource::factory;
  CalibrationSource pose_source = CalibrationSource::factory;
  /// The first frame of the link that uses it, counted from 1 at the link's first frame in the
  /// recording.
  std::uint64_t first_frame = 1;
  /// The link's frames before its recording began (a recording started while streaming); only
  /// in a link's first record.
  std::uint64_t frames_before = 0;
  /// Every unit's calibration in use, by segment, and which of them came from a calibration.
  std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> units{};
  std::array<bool, GK_UNITS_PER_SIDE> calibrated{};
  /// The side's pose calibration; nullopt: none.
  std::optional<skeleton::SideCalibration> pose;
  /// The lengths saved with that pose calibration (docs/body-model.md): only from a calibration
  /// file (calibration_from_file); a recording's own records carry none.
  std::optional<skeleton::BodyMeasurements> measurements{};
  std::optional<skeleton::HandGeometry> geometry{};
};

/// The glove a record belongs to, from the link's DEVICE_INFO.
struct RecordedGlove {
  std::string serial;
  gk_side side = GK_SIDE_RIGHT;
  std::string firmware_version;
  std::uint32_t hardware_id = 0;
  calibration::SensorRanges ranges;
};

/// The record's bytes: the prefix, then the calibration as the store's JSON
/// (store/calibration_json.hpp) with every unit present. Empty, with @p error set, when the
/// calibration cannot be written (store::validate refuses it).
std::vector<std::uint8_t> encode_recorded_calibration(const RecordedCalibration &calibration,
                                                      const RecordedGlove &glove,
                                                      std::string &error);

/// Reads a record of @p glove. nullopt with @p error saying what is wrong (no byte of @p bytes is
/// quoted): too short, a newer payload version, bad fields, a JSON the store's reader refuses,
/// another glove's serial number or side, another full-scale range.
std::optional<RecordedCalibration> decode_recorded_calibration(std::span<const std::uint8_t> bytes,
                                                               const RecordedGlove &glove,
                                                               std::string &error);

/// The calibration a file written by the store (a calibration JSON) holds, as a record for
/// @p glove from its first frame: units it lacks are @p nominal. nullopt with @p error.
std::optional<RecordedCalibration> calibration_from_file(
    const std::string &path, const RecordedGlove &glove,
    const std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &nominal, std::string &error);

}  // namespace gk::device
