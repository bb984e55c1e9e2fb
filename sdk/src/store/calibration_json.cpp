// SPDX-License-Identifier: Apache-2.0
// The calibration file's reader (decode_calibration_json, calibration_json.hpp): every check of
// untrusted text, with messages naming the file, the key path and the position. The writer is
// calibration_json_write.cpp.
#include "store/calibration_json.hpp"

#include <fmt/format.h>
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "util/json_shape.hpp"

namespace gk::store {

namespace {

using Json = nlohmann::ordered_json;
using skeleton::kSegmentCount;
using skeleton::Segment;

// ---------------------------------------------------------------------------------------------
// Decoding

struct Failure {
  StoreErrorCode code;
  std::string path;
  std::string problem;
};

[[noreturn]] void fail(StoreErrorCode code, std::string path, std::string problem) {
  throw Failure{code, std::move(path), std::move(problem)};
}
[[noreturn]] void corrupt(std::string path, std::string problem) {
  fail(StoreErrorCode::Corrupt, std::move(path), std::move(problem));
}

// Every key of the format: field names and segment names. A key of a file appears in a message
// only when it is one of them; any other key is shown by its position in its object ("<key 3>"),
// so that no message carries bytes of the file (a calibration path may be a symlink to any file).
bool is_format_name(std::string_view key) {
  // clang-format off
  static constexpr std::string_view kNames[] = {
      "schema", "version", "device", "created_utc", "library_version", "units", "pose",
      "serial", "side", "hardware_id", "firmware_version",
      "ranges", "accel", "gyro", "mag", "quality",
      "gyro_full_scale_dps", "accel_full_scale_g", "mag_asa",
      "correction", "bias_m_s2", "bias_rad_s", "bias_uT", "field_norm_uT",
      "accel_residual_rms_fraction", "mag_residual_rms_fraction", "accel_coverage_fraction",
      "mag_coverage_fraction", "gyro_bias_norm_rad_s", "accepted", "reason",
      "q_world_from_body_wxyz", "q_segment_from_imu_wxyz",
      "body_measurements", "hand_length_m", "hand_width_m", "forearm_length_m",
      "upper_arm_length_m", "shoulder_width_m",
      "hand_geometry", "fingers", "thumb", "joint_radius_m", "index", "middle", "ring", "little",
      "metacarpal_base_m", "mcp_m", "proximal_m", "intermediate_m", "distal_m", "cmc_m",
      "metacarpal_m"};
  // clang-format on
  for (std::string_view n : kNames) {
    if (key == n) return true;
  }
  return skeleton::segment_from_name(key).has_value() || skeleton::joint_from_name(key).has_value();
}

// @p path extended by @p name, a name of the format (never a key read from a file).
std::string join(const std::string &path, std::string_view name) {
  return path.empty() ? std::string(name) : fmt::format("{}.{}", path, name);
}

// The path of the key at 1-based @p ordinal of an object of the file.
std::string join_file_key(const std::string &path, std::string_view key, std::size_t ordinal) {
  return is_format_name(key) ? join(path, key) : join(path, fmt::format("<key {}>", ordinal));
}

std::string index(const std::string &path, std::size_t i) { return fmt::format("{}[{}]", path, i); }

std::string found(const Json &j) { return fmt::format("found {}", j.type_name()); }

class Reader {
 public:
  explicit Reader(bool tolerate_unknown) : tolerate_unknown_(tolerate_unknown) {}
  bool tolerates_unknown() const { return tolerate_unknown_; }

  const Json &object(const Json &j, const std::string &path,
                     std::initializer_list<std::string_view> allowed) const {
    if (!j.is_object()) corrupt(path, fmt::format("expected an object, {}", found(j)));
    if (!tolerate_unknown_) {
      std::size_t ordinal = 0;
      for (const auto &[key, value] : j.items()) {
        ++ordinal;
        bool known = false;
        for (std::string_view a : allowed) known = known || key == a;
        if (!known) {
          std::string list;
          for (std::string_view a : allowed)
            list += fmt::format("{}{}", list.empty() ? "" : ", ", a);
          corrupt(join_file_key(path, key, ordinal),
                  fmt::format("unknown field (the fields here are {})", list));
        }
      }
    }
    return j;
  }

  static const Json &field(const Json &object, const std::string &path, std::string_view key) {
    const auto it = object.find(key);
    if (it == object.end()) corrupt(join(path, key), "missing field");
    return *it;
  }

  static double number(const Json &j, const std::string &path) {
    if (j.is_null()) {
      corrupt(path, "expected a number, found null (a non-finite number has no JSON form)");
    }
    if (!j.is_number()) corrupt(path, fmt::format("expected a number, {}", found(j)));
    const double v = j.get<double>();
    if (!std::isfinite(v)) corrupt(path, "non-finite number (beyond the range of a double)");
    return v;
  }

  static std::int64_t integer(const Json &j, const std::string &path, std::int64_t lo,
                              std::int64_t hi) {
    if (!j.is_number_integer()) corrupt(path, fmt::format("expected an integer, {}", found(j)));
    if (j.is_number_unsigned() && j.get<std::uint64_t>() > static_cast<std::uint64_t>(hi)) {
      corrupt(path, fmt::format("{} is outside [{}, {}]", j.get<std::uint64_t>(), lo, hi));
    }
    const std::int64_t v = j.get<std::int64_t>();
    if (v < lo || v > hi) corrupt(path, fmt::format("{} is outside [{}, {}]", v, lo, hi));
    return v;
  }

  static const std::string &string(const Json &j, const std::string &path) {
    if (!j.is_string()) corrupt(path, fmt::format("expected a string, {}", found(j)));
    return j.get_ref<const std::string &>();
  }

  static bool boolean(const Json &j, const std::string &path) {
    if (!j.is_boolean()) corrupt(path, fmt::format("expected true or false, {}", found(j)));
    return j.get<bool>();
  }

  static const Json &array(const Json &j, const std::string &path, std::size_t size) {
    if (!j.is_array()) corrupt(path, fmt::format("expected an array, {}", found(j)));
    if (j.size() != size) {
      corrupt(path, fmt::format("expected {} elements, found {}", size, j.size()));
    }
    return j;
  }

  static Eigen::Vector3d vector3(const Json &j, const std::string &path) {
    array(j, path, 3);
    Eigen::Vector3d v;
    for (std::size_t i = 0; i < 3; ++i)
      v(static_cast<Eigen::Index>(i)) = number(j[i], index(path, i));
    return v;
  }

  static Eigen::Matrix3d matrix3(const Json &j, const std::string &path) {
    array(j, path, 3);
    Eigen::Matrix3d m;
    for (std::size_t r = 0; r < 3; ++r) {
      const std::string row_path = index(path, r);
      array(j[r], row_path, 3);
      for (std::size_t k = 0; k < 3; ++k) {
        m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(k)) =
            number(j[r][k], index(row_path, k));
      }
    }
    return m;
  }

  static Eigen::Quaterniond quaternion(const Json &j, const std::string &path) {
    array(j, path, 4);
    const double w = number(j[0], index(path, 0));
    const double x = number(j[1], index(path, 1));
    const double y = number(j[2], index(path, 2));
    const double z = number(j[3], index(path, 3));
    return Eigen::Quaterniond(w, x, y, z);
  }

 private:
  bool tolerate_unknown_;
};

skeleton::Side side_from_json(const Json &j, const std::string &path) {
  const std::string &s = Reader::string(j, path);
  if (s == "left") return skeleton::Side::Left;
  if (s == "right") return skeleton::Side::Right;
  corrupt(path, "neither \"left\" nor \"right\"");
}

// The segment of key number @p ordinal (from 1) of the object at @p path.
Segment segment_from_key(const std::string &key, const std::string &path, std::size_t ordinal) {
  const std::optional<Segment> s = skeleton::segment_from_name(key);
  if (!s) {
    corrupt(join_file_key(path, key, ordinal),
            "unknown unit name (expected a segment name such as \"upper_arm\", \"hand\", "
            "\"index_distal\")");
  }
  return *s;
}

UnitRecord unit_from_json(const Reader &rd, const Json &j, const std::string &path) {
  rd.object(j, path, {"ranges", "accel", "gyro", "mag", "quality"});
  UnitRecord u;
  calibration::UnitCalibration &c = u.calibration;

  const std::string rp = join(path, "ranges");
  const Json &ranges = rd.object(Reader::field(j, path, "ranges"), rp,
                                 {"gyro_full_scale_dps", "accel_full_scale_g", "mag_asa"});
  {
    const std::string p = join(rp, "gyro_full_scale_dps");
    const auto dps = Reader::integer(Reader::field(ranges, rp, "gyro_full_scale_dps"), p, 0, 65535);
    const auto r = calibration::gyro_range_from_dps(static_cast<std::uint16_t>(dps));
    if (!r) corrupt(p, fmt::format("{} is not one of 250, 500, 1000, 2000", dps));
    c.ranges.gyro = *r;
  }
  {
    const std::string p = join(rp, "accel_full_scale_g");
    const auto g = Reader::integer(Reader::field(ranges, rp, "accel_full_scale_g"), p, 0, 65535);
    const auto r = calibration::accel_range_from_g(static_cast<std::uint16_t>(g));
    if (!r) corrupt(p, fmt::format("{} is not one of 2, 4, 8, 16", g));
    c.ranges.accel = *r;
  }
  {
    const std::string p = join(rp, "mag_asa");
    const Json &asa = Reader::array(Reader::field(ranges, rp, "mag_asa"), p, 3);
    for (std::size_t i = 0; i < 3; ++i) {
      c.ranges.mag_asa[i] = static_cast<std::uint8_t>(Reader::integer(asa[i], index(p, i), 0, 255));
    }
  }

  const auto correction = [&](std::string_view sensor, std::string_view bias_key,
                              calibration::SensorCorrection &out, bool with_norm) -> const Json & {
    const std::string sp = join(path, sensor);
    const Json &s = with_norm ? rd.object(Reader::field(j, path, sensor), sp,
                                          {"correction", "bias_uT", "field_norm_uT"})
                              : rd.object(Reader::field(j, path, sensor), sp,
                                          {"correction", std::string_view(bias_key)});
    out.correction = Reader::matrix3(Reader::field(s, sp, "correction"), join(sp, "correction"));
    out.bias = Reader::vector3(Reader::field(s, sp, bias_key), join(sp, bias_key));
    return s;
  };
  correction("accel", "bias_m_s2", c.accel, false);
  correction("gyro", "bias_rad_s", c.gyro, false);
  const Json &mag = correction("mag", "bias_uT", c.mag, true);
  c.mag_field_norm_uT = Reader::number(Reader::field(mag, join(path, "mag"), "field_norm_uT"),
                                       join(path, "mag.field_norm_uT"));

  const std::string qp = join(path, "quality");
  const Json &q = rd.object(
      Reader::field(j, path, "quality"), qp,
      {"accel_residual_rms_fraction", "mag_residual_rms_fraction", "accel_coverage_fraction",
       "mag_coverage_fraction", "gyro_bias_norm_rad_s", "accepted", "reason"});
  const auto num = [&](std::string_view key) {
    return Reader::number(Reader::field(q, qp, key), join(qp, key));
  };
  u.quality.accel_residual_rms_fraction = num("accel_residual_rms_fraction");
  u.quality.mag_residual_rms_fraction = num("mag_residual_rms_fraction");
  u.quality.accel_coverage_fraction = num("accel_coverage_fraction");
  u.quality.mag_coverage_fraction = num("mag_coverage_fraction");
  u.quality.gyro_bias_norm_rad_s = num("gyro_bias_norm_rad_s");
  u.quality.accepted = Reader::boolean(Reader::field(q, qp, "accepted"), join(qp, "accepted"));
  u.quality.reason = Reader::string(Reader::field(q, qp, "reason"), join(qp, "reason"));
  return u;
}

skeleton::BodyMeasurements measurements_from_json(const Reader &rd, const Json &j,
                                                  const std::string &path) {
  rd.object(j, path,
            {"hand_length_m", "hand_width_m", "forearm_length_m", "upper_arm_length_m",
             "shoulder_width_m"});
  const auto num = [&](std::string_view key) {
    return Reader::number(Reader::field(j, path, key), join(path, key));
  };
  skeleton::BodyMeasurements m;
  m.hand_length_m = num("hand_length_m");
  m.hand_width_m = num("hand_width_m");
  m.forearm_length_m = num("forearm_length_m");
  m.upper_arm_length_m = num("upper_arm_length_m");
  m.shoulder_width_m = num("shoulder_width_m");
  if (auto why = skeleton::validate(m)) corrupt(path, *why);
  return m;
}

skeleton::HandGeometry geometry_from_json(const Reader &rd, const Json &j,
                                          const std::string &path) {
  rd.object(j, path, {"fingers", "thumb", "joint_radius_m"});
  skeleton::HandGeometry g;
  const std::string fp = join(path, "fingers");
  const Json &fingers =
      rd.object(Reader::field(j, path, "fingers"), fp, {"index", "middle", "ring", "little"});
  for (int f = 0; f < skeleton::kFingerCount; ++f) {
    const std::string_view name = skeleton::finger_name(static_cast<skeleton::Finger>(f));
    const std::string p = join(fp, name);
    const Json &finger =
        rd.object(Reader::field(fingers, fp, name), p,
                  {"metacarpal_base_m", "mcp_m", "proximal_m", "intermediate_m", "distal_m"});
    skeleton::FingerLengths &fl = g.finger[static_cast<std::size_t>(f)];
    const auto num = [&](std::string_view key) {
      return Reader::number(Reader::field(finger, p, key), join(p, key));
    };
    fl.p_hand_metacarpal_m = Reader::vector3(Reader::field(finger, p, "metacarpal_base_m"),
                                             join(p, "metacarpal_base_m"));
    fl.p_hand_mcp_m = Reader::vector3(Reader::field(finger, p, "mcp_m"), join(p, "mcp_m"));
    fl.proximal_m = num("proximal_m");
    fl.intermediate_m = num("intermediate_m");
    fl.distal_m = num("distal_m");
  }
  const std::string tp = join(path, "thumb");
  const Json &thumb = rd.object(Reader::field(j, path, "thumb"), tp,
                                {"cmc_m", "metacarpal_m", "proximal_m", "distal_m"});
  const auto tnum = [&](std::string_view key) {
    return Reader::number(Reader::field(thumb, tp, key), join(tp, key));
  };
  g.thumb.p_hand_cmc_m = Reader::vector3(Reader::field(thumb, tp, "cmc_m"), join(tp, "cmc_m"));
  g.thumb.metacarpal_m = tnum("metacarpal_m");
  g.thumb.proximal_m = tnum("proximal_m");
  g.thumb.distal_m = tnum("distal_m");
  const std::string rp = join(path, "joint_radius_m");
  const Json &radii = Reader::field(j, path, "joint_radius_m");
  if (!radii.is_object()) corrupt(rp, fmt::format("expected an object, {}", found(radii)));
  for (int k = 0; k < skeleton::kHandJointCount; ++k) {
    const std::string_view name = skeleton::joint_name(static_cast<skeleton::Joint>(k));
    g.joint_radius_m[static_cast<std::size_t>(k)] =
        Reader::number(Reader::field(radii, rp, name), join(rp, name));
  }
  std::size_t ordinal = 0;
  for (const auto &[key, value] : radii.items()) {
    ++ordinal;
    const auto joint = skeleton::joint_from_name(key);
    if (!rd.tolerates_unknown() &&
        (!joint || static_cast<int>(*joint) >= skeleton::kHandJointCount)) {
      corrupt(join_file_key(rp, key, ordinal),
              "unknown field (the keys here are the 26 hand joint names, \"palm\" .. "
              "\"little_tip\")");
    }
  }
  if (auto why = skeleton::validate(g)) corrupt(path, *why);
  return g;
}

// A block that may be damaged without costing the rest of the file (docs/formats.md): any problem
// inside it becomes a warning and the block reads as absent.
template <typename T, typename Read>
std::optional<T> optional_block(const Json &parent, const std::string &parent_path,
                                std::string_view key, std::vector<std::string> &warnings,
                                Read read) {
  const auto it = parent.find(key);
  if (it == parent.end()) return std::nullopt;
  const std::string path = join(parent_path, key);
  try {
    return read(*it, path);
  } catch (const Failure &f) {
    warnings.push_back(fmt::format("{}: {}; the block is not used", f.path, f.problem));
    return std::nullopt;
  }
}

PoseRecord pose_from_json(const Reader &rd, const Json &j, std::vector<std::string> &warnings) {
  const std::string path = "pose";
  rd.object(
      j, path,
      {"created_utc", "q_world_from_body_wxyz", "units", "body_measurements", "hand_geometry"});
  PoseRecord p;
  p.calibration = skeleton::SideCalibration::identity();
  p.calibration.unit_calibrated.fill(false);
  p.created_utc = Reader::string(Reader::field(j, path, "created_utc"), join(path, "created_utc"));
  p.calibration.q_world_from_body = Reader::quaternion(
      Reader::field(j, path, "q_world_from_body_wxyz"), join(path, "q_world_from_body_wxyz"));
  const std::string up = join(path, "units");
  const Json &units = Reader::field(j, path, "units");
  if (!units.is_object()) corrupt(up, fmt::format("expected an object, {}", found(units)));
  std::size_t ordinal = 0;
  for (const auto &[key, value] : units.items()) {
    const auto i = static_cast<std::size_t>(segment_from_key(key, up, ++ordinal));
    const std::string unit_path = join(up, key);
    rd.object(value, unit_path, {"q_segment_from_imu_wxyz"});
    p.calibration.q_segment_from_imu[i] =
        Reader::quaternion(Reader::field(value, unit_path, "q_segment_from_imu_wxyz"),
                           join(unit_path, "q_segment_from_imu_wxyz"));
    p.calibration.unit_calibrated[i] = true;
  }
  p.measurements = optional_block<skeleton::BodyMeasurements>(
      j, path, "body_measurements", warnings,
      [&](const Json &b, const std::string &bp) { return measurements_from_json(rd, b, bp); });
  p.geometry = optional_block<skeleton::HandGeometry>(
      j, path, "hand_geometry", warnings,
      [&](const Json &b, const std::string &bp) { return geometry_from_json(rd, b, bp); });
  return p;
}

// "1.0" -> (1, 0); nullopt when malformed. Each part has 1-9 digits, so it fits an int anywhere.
std::optional<std::pair<int, int>> parse_schema_version(std::string_view s) {
  const std::size_t dot = s.find('.');
  if (dot == std::string_view::npos || dot == 0 || dot > 9 || s.size() - dot - 1 == 0 ||
      s.size() - dot - 1 > 9) {
    return std::nullopt;
  }
  int parts[2] = {0, 0};
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (i == dot) continue;
    if (s[i] < '0' || s[i] > '9') return std::nullopt;
    int &part = parts[i < dot ? 0 : 1];
    part = part * 10 + (s[i] - '0');
  }
  return std::pair{parts[0], parts[1]};
}

// Where the structure of @p text first exceeds the limits of a calibration file, found before
// the JSON parser runs: nesting deeper than kMaxCalibrationJsonDepth (nlohmann's dump() and any
// recursive walk of the parsed value would then need a stack frame per level: a 10 KB file of
// brackets overflowed a 256 KiB thread stack) or an object with more than
// kMaxCalibrationJsonObjectKeys keys (nlohmann's ordered_json inserts a key by a linear search
// of the object's keys, so one object of 130000 keys took quadratic time). The scan is
// util::scan_json_shape, shared with every reader of outside JSON.
struct StructureProblem {
  std::size_t offset;
  std::string problem;
};

std::optional<StructureProblem> check_structure(std::string_view text) {
  const util::JsonShape shape =
      util::scan_json_shape(text, kMaxCalibrationJsonDepth, kMaxCalibrationJsonObjectKeys);
  switch (shape.excess) {
    case util::JsonShape::Excess::Depth:
      return StructureProblem{shape.offset,
                              fmt::format("nested deeper than {} levels of objects and arrays (a "
                                          "calibration file has at most {})",
                                          kMaxCalibrationJsonDepth, kCalibrationJsonLegalDepth)};
    case util::JsonShape::Excess::Keys:
      return StructureProblem{
          shape.offset, fmt::format("an object with more than {} keys (a calibration file's "
                                    "objects have at most {})",
                                    kMaxCalibrationJsonObjectKeys, kCalibrationJsonLegalKeys)};
    case util::JsonShape::Excess::None:
      break;
  }
  return std::nullopt;
}

// Tracks the JSON path during parsing to find duplicated keys, which nlohmann's DOM would
// silently resolve to the last one (a hand-edited file with two "hand" blocks must not load).
// check_structure() has bounded the depth and the keys per object, so the linear search of an
// object's keys stays cheap.
class DuplicateKeyFinder {
 public:
  bool operator()(int /*depth*/, nlohmann::json::parse_event_t event, Json &parsed) {
    using E = nlohmann::json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start:
        next_element();
        frames_.push_back(Frame{event == E::array_start, -1, {}, {}});
        break;
      case E::object_end:
      case E::array_end:
        if (!frames_.empty()) frames_.pop_back();
        break;
      case E::key: {
        Frame &f = frames_.back();
        const std::string &key = parsed.get_ref<const std::string &>();
        bool seen = false;
        for (const std::string &k : f.keys) seen = seen || k == key;
        f.keys.push_back(key);
        f.key_path = join_file_key("", key, f.keys.size());
        if (seen && !duplicate_) duplicate_ = path();
        break;
      }
      case E::value:
        next_element();
        break;
    }
    return true;
  }
  const std::optional<std::string> &duplicate() const { return duplicate_; }
  /// Path of the value being parsed when the parser stopped (the next element of an array).
  std::string pending_value_path() const {
    std::string p;
    for (std::size_t i = 0; i < frames_.size(); ++i) {
      const Frame &f = frames_[i];
      const long element = f.element + (i + 1 == frames_.size() ? 1 : 0);
      p = f.is_array ? fmt::format("{}[{}]", p, element) : join(p, f.key_path);
    }
    return p;
  }

 private:
  struct Frame {
    bool is_array;
    long element;
    std::string key_path;           // the current key as a path shows it (join_file_key)
    std::vector<std::string> keys;  // every key of the object so far
  };
  void next_element() {
    if (!frames_.empty() && frames_.back().is_array) ++frames_.back().element;
  }
  std::string path() const {
    std::string p;
    for (const Frame &f : frames_) {
      p = f.is_array ? fmt::format("{}[{}]", p, f.element) : join(p, f.key_path);
    }
    return p;
  }
  std::vector<Frame> frames_;
  std::optional<std::string> duplicate_;
};

// Line and column (both from 1) of byte @p offset, for messages a person can act on.
std::pair<std::size_t, std::size_t> line_column(std::string_view text, std::size_t offset) {
  std::size_t line = 1, column = 1;
  for (std::size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return {line, column};
}

std::string position(std::string_view text, std::size_t offset) {
  const auto [line, column] = line_column(text, offset);
  return fmt::format("byte {} (line {}, column {})", offset, line, column);
}

// nlohmann's kind of syntax error, e.g. "syntax error while parsing value - invalid literal",
// without its "[json.exception.parse_error.101] parse error at line 1, column 2: " prefix (we
// give our own position) and without its "; last read: '...'", which quotes the bytes of the
// file it read last (of any file, through a symlink). What may follow that quote is kept only
// when it is one of nlohmann's own "; expected <token>" texts.
std::string parse_reason(const std::string &what) {
  std::string reason = what;
  const std::size_t last_read = reason.find("; last read:");
  if (last_read != std::string::npos) {
    static constexpr std::string_view kExpected[] = {"; expected string literal",
                                                     "; expected number literal",
                                                     "; expected '['",
                                                     "; expected '{'",
                                                     "; expected ']'",
                                                     "; expected '}'",
                                                     "; expected ':'",
                                                     "; expected ','",
                                                     "; expected end of input",
                                                     "; expected '[', '{', or a literal"};
    std::string_view kept;
    for (std::string_view e : kExpected) {
      if (reason.size() >= e.size() && reason.compare(reason.size() - e.size(), e.size(), e) == 0 &&
          reason.size() - e.size() > last_read) {
        kept = e;
      }
    }
    reason.erase(last_read);
    reason += kept;
  }
  if (!reason.empty() && reason[0] == '[') {
    const std::size_t close = reason.find("] ");
    if (close != std::string::npos) reason.erase(0, close + 2);
  }
  const std::size_t column = reason.find("column ");
  if (column != std::string::npos) {
    const std::size_t colon = reason.find(": ", column);
    if (colon != std::string::npos) reason.erase(0, colon + 2);
  }
  return reason;
}

CalibrationRecord decode(std::string_view text, const std::optional<DeviceIdentity> &expected,
                         std::vector<std::string> &warnings) {
  if (text.size() > kMaxCalibrationFileBytes) {
    corrupt("", fmt::format("file of {} bytes is larger than any calibration file ({} bytes)",
                            text.size(), kMaxCalibrationFileBytes));
  }
  if (text.find_first_not_of(" \t\r\n") == std::string_view::npos) {
    corrupt("",
            fmt::format("truncated: the file is empty ({} bytes, no JSON document)", text.size()));
  }
  if (const auto p = check_structure(text)) {
    corrupt("", fmt::format("at {}: {}", position(text, p->offset), p->problem));
  }
  DuplicateKeyFinder duplicates;
  Json root;
  try {
    root = Json::parse(text.begin(), text.end(), std::ref(duplicates), true, false);
  } catch (const nlohmann::json::parse_error &e) {
    // nlohmann reports the offset just past the last byte read; at the end of the text the
    // document was cut short (a crash while writing, a partial copy), anything else is garbage.
    if (e.byte >= text.size()) {
      corrupt("", fmt::format("truncated JSON: the text ends at byte {} inside the document ({})",
                              text.size(), parse_reason(e.what())));
    }
    const std::size_t offset = e.byte > 0 ? e.byte - 1 : 0;
    corrupt("",
            fmt::format("corrupt JSON at {}: {}", position(text, offset), parse_reason(e.what())));
  } catch (const nlohmann::json::out_of_range &) {
    // The lexer refuses a number beyond the range of a double (e.g. 1e999) with error 406 (its
    // message quotes the number). One below the smallest double (1e-400) reads as 0.
    corrupt(duplicates.pending_value_path(),
            "non-finite number (beyond the range of a double, about 1.8e308)");
  }
  if (duplicates.duplicate()) corrupt(*duplicates.duplicate(), "duplicated key");
  if (!root.is_object()) corrupt("", fmt::format("expected a JSON object, {}", found(root)));

  const auto schema = root.find("schema");
  if (schema == root.end()) {
    fail(StoreErrorCode::VersionMismatch, "schema",
         fmt::format("no \"schema\" field: not a GloveKit calibration file (expected \"schema\": "
                     "\"{}\")",
                     kCalibrationSchema));
  }
  if (!schema->is_string() || schema->get_ref<const std::string &>() != kCalibrationSchema) {
    // The value is not quoted: the file may be anything (a symlink to a private file).
    fail(StoreErrorCode::VersionMismatch, "schema",
         fmt::format("foreign schema: {} (expected the string \"{}\")",
                     schema->is_string() ? "another string" : found(*schema), kCalibrationSchema));
  }
  const std::string &version_text = Reader::string(Reader::field(root, "", "version"), "version");
  const auto version = parse_schema_version(version_text);
  if (!version) {
    corrupt("version", "not of the form major.minor (two decimal numbers of 1-9 digits)");
  }
  if (version->first != kSchemaVersionMajor) {
    fail(StoreErrorCode::VersionMismatch, "version",
         fmt::format(
             "schema version {}.{} is not readable by GloveKit {} (it reads {}.x{})",
             version->first, version->second, library_version_string(), kSchemaVersionMajor,
             version->first > kSchemaVersionMajor ? "; the file is from a newer GloveKit" : ""));
  }
  const Reader rd(version->second > kSchemaVersionMinor);
  rd.object(root, "",
            {"schema", "version", "device", "created_utc", "library_version", "units", "pose"});

  CalibrationRecord record;
  const Json &device = rd.object(Reader::field(root, "", "device"), "device",
                                 {"serial", "side", "hardware_id", "firmware_version"});
  record.serial = Reader::string(Reader::field(device, "device", "serial"), "device.serial");
  record.side = side_from_json(Reader::field(device, "device", "side"), "device.side");
  if (expected && expected->serial != record.serial) {
    // The expected serial is the glove's (the caller's); the file's own is not quoted.
    fail(StoreErrorCode::OtherDevice, "device.serial",
         fmt::format("the file is another glove's: its serial number is not {}",
                     quoted_for_message(expected->serial)));
  }
  if (expected && expected->side != record.side) {
    fail(StoreErrorCode::OtherDevice, "device.side",
         fmt::format("the file belongs to the {} glove, not to the {} glove",
                     skeleton::side_name(record.side), skeleton::side_name(expected->side)));
  }
  record.hardware_id = static_cast<std::uint32_t>(Reader::integer(
      Reader::field(device, "device", "hardware_id"), "device.hardware_id", 0, 0xFFFFFFFF));
  record.firmware_version = Reader::string(Reader::field(device, "device", "firmware_version"),
                                           "device.firmware_version");
  record.created_utc = Reader::string(Reader::field(root, "", "created_utc"), "created_utc");
  record.library_version =
      Reader::string(Reader::field(root, "", "library_version"), "library_version");

  const Json &units = Reader::field(root, "", "units");
  if (!units.is_object()) corrupt("units", fmt::format("expected an object, {}", found(units)));
  std::size_t ordinal = 0;
  for (const auto &[key, value] : units.items()) {
    const auto i = static_cast<std::size_t>(segment_from_key(key, "units", ++ordinal));
    const std::string path = join("units", key);
    record.units[i] = unit_from_json(rd, value, path);
  }
  if (const auto pose = root.find("pose"); pose != root.end()) {
    record.pose = pose_from_json(rd, *pose, warnings);
  }
  if (auto p = validate(record)) corrupt(p->json_path, p->problem);
  return record;
}

}  // namespace

DecodeResult decode_calibration_json(std::string_view text, std::string_view file_name,
                                     const std::optional<DeviceIdentity> &expected) {
  DecodeResult result;
  try {
    result.record = decode(text, expected, result.warnings);
    for (std::string &w : result.warnings) w = fmt::format("{}: {}", file_name, w);
  } catch (const Failure &f) {
    result.warnings.clear();
    result.error = StoreError{
        f.code, f.path.empty() ? fmt::format("{}: {}", file_name, f.problem)
                               : fmt::format("{}: {}: {}", file_name, f.path, f.problem)};
  } catch (const nlohmann::json::exception &e) {
    // Every access above is type-checked first; this is a safety net for a nlohmann corner case.
    // Its what() may quote the file, so only the error's number is given.
    result.error =
        StoreError{StoreErrorCode::Corrupt,
                   fmt::format("{}: unreadable (JSON library error {})", file_name, e.id)};
  }
  return result;
}

}  // namespace gk::store
