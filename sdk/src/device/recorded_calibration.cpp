// SPDX-License-Identifier: Apache-2.0
#include "device/recorded_calibration.hpp"

#include <fmt/format.h>

#include <chrono>

#include "device/stored_calibration.hpp"
#include "store/atomic_file.hpp"
#include "store/calibration_json.hpp"
#include "util/log.hpp"

namespace gk::device {
namespace {

void put_u32(std::uint8_t *out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_u64(std::uint8_t *out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint32_t get_u32(const std::uint8_t *p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
std::uint64_t get_u64(const std::uint8_t *p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

}  // namespace

std::vector<std::uint8_t> encode_recorded_calibration(const RecordedCalibration &calibration,
                                                      const RecordedGlove &glove,
                                                      std::string &error) {
  store::CalibrationRecord record;
  record.serial = glove.serial;
  record.side = to_skeleton_side(glove.side);
  record.created_utc = store::utc_iso8601(std::chrono::system_clock::now());
  record.library_version = store::library_version_string();
  record.firmware_version = glove.firmware_version;
  record.hardware_id = glove.hardware_id;
  // Every unit, calibrated or not: a gyro-bias run changes the biases of units it does not mark
  // calibrated, and the replay must convert with exactly what the live run used.
  std::uint32_t mask = 0;
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    store::UnitRecord unit;
    unit.calibration = calibration.units[u];
    unit.quality.accepted = calibration.calibrated[u];
    unit.quality.reason = calibration.calibrated[u] ? "" : "not calibrated";
    record.units[u] = std::move(unit);
    if (calibration.calibrated[u]) mask |= 1u << u;
  }
  if (calibration.pose) record.pose = store::PoseRecord{record.created_utc, *calibration.pose};
  if (auto problem = store::validate(record)) {
    error = fmt::format("{}: {}", problem->json_path, problem->problem);
    return {};
  }
  const std::string json = store::encode_calibration_json(record);
  std::vector<std::uint8_t> out(kRecordedCalibrationPrefixBytes + json.size());
  out[0] = kRecordedCalibrationVersion;
  out[1] = calibration.changed;
  out[2] = static_cast<std::uint8_t>(calibration.sensor_source);
  out[3] = static_cast<std::uint8_t>(calibration.pose_source);
  put_u32(out.data() + 4, mask);
  put_u64(out.data() + 8, calibration.first_frame);
  put_u64(out.data() + 16, calibration.frames_before);
  std::copy(json.begin(), json.end(), out.begin() + kRecordedCalibrationPrefixBytes);
  if (out.size() > 0xFFFF) {
    error = fmt::format("{} bytes, more than a record holds (65535)", out.size());
    return {};
  }
  return out;
}

std::optional<RecordedCalibration> decode_recorded_calibration(std::span<const std::uint8_t> bytes,
                                                               const RecordedGlove &glove,
                                                               std::string &error) {
  if (bytes.size() < kRecordedCalibrationPrefixBytes + 2) {
    error = fmt::format("{} bytes, too short for a calibration record ({} at least)", bytes.size(),
                        kRecordedCalibrationPrefixBytes + 2);
    return std::nullopt;
  }
  if (bytes[0] != kRecordedCalibrationVersion) {
    error = fmt::format("calibration record version {} (this library reads {})", bytes[0],
                        kRecordedCalibrationVersion);
    return std::nullopt;
  }
  RecordedCalibration out;
  out.changed = bytes[1];
  if (out.changed == 0 ||
      (out.changed & ~(RecordedCalibration::kSensor | RecordedCalibration::kPose))) {
    error = fmt::format("byte 1 (what changed) is {}, not 1, 2 or 3", out.changed);
    return std::nullopt;
  }
  // The sources are what the live device reported: a value of a newer library (a source added
  // since) is kept as it is, not refused.
  out.sensor_source = static_cast<CalibrationSource>(bytes[2]);
  out.pose_source = static_cast<CalibrationSource>(bytes[3]);
  const std::uint32_t mask = get_u32(bytes.data() + 4);
  if (mask >> GK_UNITS_PER_SIDE) {
    error = fmt::format("bytes 4-7 (calibrated units) name units past {}", GK_UNITS_PER_SIDE - 1);
    return std::nullopt;
  }
  out.first_frame = get_u64(bytes.data() + 8);
  out.frames_before = get_u64(bytes.data() + 16);
  if (out.first_frame == 0) {
    error = "bytes 8-15 (first frame) are 0; frames count from 1";
    return std::nullopt;
  }
  const std::string_view json(
      reinterpret_cast<const char *>(bytes.data()) + kRecordedCalibrationPrefixBytes,
      bytes.size() - kRecordedCalibrationPrefixBytes);
  // The store's strict reader: its messages name a JSON path and the problem, never the text.
  store::DecodeResult decoded = store::decode_calibration_json(
      json, "its calibration JSON",
      store::DeviceIdentity{glove.serial, to_skeleton_side(glove.side)});
  if (!decoded.ok()) {
    error = decoded.error->message;
    return std::nullopt;
  }
  const store::CalibrationRecord &record = *decoded.record;
  if (auto why = mismatch_with_glove(record, glove.ranges)) {
    error = *why;
    return std::nullopt;
  }
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    if (!record.units[u]) {
      error =
          fmt::format("unit {} is missing (a record holds all {})",
                      skeleton::segment_name(static_cast<skeleton::Segment>(u)), GK_UNITS_PER_SIDE);
      return std::nullopt;
    }
    out.units[u] = record.units[u]->calibration;
    out.calibrated[u] = (mask >> u) & 1u;
  }
  if (record.pose) out.pose = record.pose->calibration;
  return out;
}

std::optional<RecordedCalibration> calibration_from_file(
    const std::string &path, const RecordedGlove &glove,
    const std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> &nominal,
    std::string &error) {
  store::ReadFileResult file = store::read_file(path, store::kMaxCalibrationFileBytes);
  if (!file.contents) {
    error = file.error->message;
    return std::nullopt;
  }
  store::DecodeResult decoded = store::decode_calibration_json(
      *file.contents, path, store::DeviceIdentity{glove.serial, to_skeleton_side(glove.side)});
  if (!decoded.ok()) {
    error = decoded.error->message;
    return std::nullopt;
  }
  const store::CalibrationRecord &record = *decoded.record;
  if (auto why = mismatch_with_glove(record, glove.ranges)) {
    error = fmt::format("{}: {}", path, *why);
    return std::nullopt;
  }
  RecordedCalibration out;
  out.sensor_source = CalibrationSource::host_file;
  out.pose_source = record.pose ? CalibrationSource::host_file : CalibrationSource::factory;
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    out.units[u] = record.units[u] ? record.units[u]->calibration : nominal[u];
    out.calibrated[u] = record.units[u].has_value();
  }
  if (record.pose) {
    out.pose = record.pose->calibration;
    out.measurements = record.pose->measurements;
    out.geometry = record.pose->geometry;
  }
  for (const std::string &w : decoded.warnings) util::log_warning("{}", w);
  return out;
}

}  // namespace gk::device
