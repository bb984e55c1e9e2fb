// SPDX-License-Identifier: Apache-2.0
// The calibration file's writer (encode_calibration_json, calibration_json.hpp); the reader, with
// its checks of untrusted text, is calibration_json.cpp.
#include <fmt/format.h>

#include <nlohmann/json.hpp>
#include <string>
#include <utility>

#include "store/calibration_json.hpp"

namespace gk::store {

namespace {

using Json = nlohmann::ordered_json;
using skeleton::kSegmentCount;
using skeleton::Segment;

// ---------------------------------------------------------------------------------------------
// Encoding

Json matrix_json(const Eigen::Matrix3d &m) {
  Json rows = Json::array();
  for (int r = 0; r < 3; ++r) rows.push_back(Json::array({m(r, 0), m(r, 1), m(r, 2)}));
  return rows;
}

Json vector_json(const Eigen::Vector3d &v) { return Json::array({v(0), v(1), v(2)}); }

Json quaternion_json(const Eigen::Quaterniond &q) {
  return Json::array({q.w(), q.x(), q.y(), q.z()});
}

Json unit_json(const UnitRecord &u) {
  const calibration::UnitCalibration &c = u.calibration;
  Json j;
  j["ranges"] = {
      {"gyro_full_scale_dps", static_cast<int>(calibration::gyro_full_scale_dps(c.ranges.gyro))},
      {"accel_full_scale_g", static_cast<int>(calibration::accel_full_scale_g(c.ranges.accel))},
      {"mag_asa", Json::array({c.ranges.mag_asa[0], c.ranges.mag_asa[1], c.ranges.mag_asa[2]})}};
  j["accel"] = {{"correction", matrix_json(c.accel.correction)},
                {"bias_m_s2", vector_json(c.accel.bias)}};
  j["gyro"] = {{"correction", matrix_json(c.gyro.correction)},
               {"bias_rad_s", vector_json(c.gyro.bias)}};
  j["mag"] = {{"correction", matrix_json(c.mag.correction)},
              {"bias_uT", vector_json(c.mag.bias)},
              {"field_norm_uT", c.mag_field_norm_uT}};
  const UnitQuality &q = u.quality;
  j["quality"] = {{"accel_residual_rms_fraction", q.accel_residual_rms_fraction},
                  {"mag_residual_rms_fraction", q.mag_residual_rms_fraction},
                  {"accel_coverage_fraction", q.accel_coverage_fraction},
                  {"mag_coverage_fraction", q.mag_coverage_fraction},
                  {"gyro_bias_norm_rad_s", q.gyro_bias_norm_rad_s},
                  {"accepted", q.accepted},
                  {"reason", q.reason}};
  return j;
}

Json measurements_json(const skeleton::BodyMeasurements &m) {
  return {{"hand_length_m", m.hand_length_m},
          {"hand_width_m", m.hand_width_m},
          {"forearm_length_m", m.forearm_length_m},
          {"upper_arm_length_m", m.upper_arm_length_m},
          {"shoulder_width_m", m.shoulder_width_m}};
}

Json geometry_json(const skeleton::HandGeometry &g) {
  Json fingers = Json::object();
  for (int f = 0; f < skeleton::kFingerCount; ++f) {
    const skeleton::FingerLengths &fl = g.finger[static_cast<std::size_t>(f)];
    fingers[std::string(skeleton::finger_name(static_cast<skeleton::Finger>(f)))] = {
        {"metacarpal_base_m", vector_json(fl.p_hand_metacarpal_m)},
        {"mcp_m", vector_json(fl.p_hand_mcp_m)},
        {"proximal_m", fl.proximal_m},
        {"intermediate_m", fl.intermediate_m},
        {"distal_m", fl.distal_m}};
  }
  Json radii = Json::object();
  for (int j = 0; j < skeleton::kHandJointCount; ++j) {
    radii[std::string(skeleton::joint_name(static_cast<skeleton::Joint>(j)))] =
        g.joint_radius_m[static_cast<std::size_t>(j)];
  }
  return {{"fingers", std::move(fingers)},
          {"thumb",
           {{"cmc_m", vector_json(g.thumb.p_hand_cmc_m)},
            {"metacarpal_m", g.thumb.metacarpal_m},
            {"proximal_m", g.thumb.proximal_m},
            {"distal_m", g.thumb.distal_m}}},
          {"joint_radius_m", std::move(radii)}};
}

bool is_scalar(const Json &j) { return !j.is_object() && !j.is_array(); }

// nlohmann's dump(2) puts every number of a matrix on its own line; this printer keeps arrays of
// scalars on one line, so a correction matrix reads as three rows. Scalars are printed by
// nlohmann (string escaping, shortest round-trip doubles).
void write_pretty(const Json &j, int indent, std::string &out) {
  const std::string pad(static_cast<std::size_t>(indent) + 2, ' ');
  if (j.is_object()) {
    if (j.empty()) {
      out += "{}";
      return;
    }
    out += "{\n";
    bool first = true;
    for (const auto &[key, value] : j.items()) {
      if (!first) out += ",\n";
      first = false;
      out += pad;
      out += Json(key).dump();
      out += ": ";
      write_pretty(value, indent + 2, out);
    }
    out += '\n';
    out.append(static_cast<std::size_t>(indent), ' ');
    out += '}';
  } else if (j.is_array()) {
    bool flat = true;
    for (const Json &e : j) flat = flat && is_scalar(e);
    if (flat) {
      out += '[';
      for (std::size_t i = 0; i < j.size(); ++i) {
        if (i > 0) out += ", ";
        out += j[i].dump();
      }
      out += ']';
      return;
    }
    out += "[\n";
    for (std::size_t i = 0; i < j.size(); ++i) {
      if (i > 0) out += ",\n";
      out += pad;
      write_pretty(j[i], indent + 2, out);
    }
    out += '\n';
    out.append(static_cast<std::size_t>(indent), ' ');
    out += ']';
  } else {
    out += j.dump();
  }
}

}  // namespace

std::string encode_calibration_json(const CalibrationRecord &record) {
  Json root;
  root["schema"] = kCalibrationSchema;
  root["version"] = fmt::format("{}.{}", kSchemaVersionMajor, kSchemaVersionMinor);
  root["device"] = {{"serial", record.serial},
                    {"side", skeleton::side_name(record.side)},
                    {"hardware_id", record.hardware_id},
                    {"firmware_version", record.firmware_version}};
  root["created_utc"] = record.created_utc;
  root["library_version"] = record.library_version;
  Json units = Json::object();
  for (int i = 0; i < kSegmentCount; ++i) {
    if (record.units[i]) {
      units[std::string(skeleton::segment_name(static_cast<Segment>(i)))] =
          unit_json(*record.units[i]);
    }
  }
  root["units"] = std::move(units);
  if (record.pose) {
    const skeleton::SideCalibration &sc = record.pose->calibration;
    Json pose_units = Json::object();
    for (int i = 0; i < kSegmentCount; ++i) {
      if (sc.unit_calibrated[i]) {
        pose_units[std::string(skeleton::segment_name(static_cast<Segment>(i)))] = {
            {"q_segment_from_imu_wxyz", quaternion_json(sc.q_segment_from_imu[i])}};
      }
    }
    root["pose"] = {{"created_utc", record.pose->created_utc},
                    {"q_world_from_body_wxyz", quaternion_json(sc.q_world_from_body)},
                    {"units", std::move(pose_units)}};
    if (record.pose->measurements) {
      root["pose"]["body_measurements"] = measurements_json(*record.pose->measurements);
    }
    if (record.pose->geometry) {
      root["pose"]["hand_geometry"] = geometry_json(*record.pose->geometry);
    }
  }
  std::string out;
  write_pretty(root, 0, out);
  out += '\n';
  return out;
}

}  // namespace gk::store
