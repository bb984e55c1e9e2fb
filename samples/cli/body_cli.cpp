// SPDX-License-Identifier: Apache-2.0
#include "cli/body_cli.hpp"

#include <fmt/format.h>

#include <array>
#include <nlohmann/json.hpp>
#include <string_view>

#include "util/files.hpp"
#include "util/json_shape.hpp"

namespace gk::cli {
namespace {

using Json = nlohmann::ordered_json;

/// A body file is a few KiB; anything far larger is not one.
constexpr std::size_t kMaxBodyFileBytes = 64 * 1024;
/// Deepest nesting of a body file: root, hand_geometry, fingers, finger, point.
constexpr std::size_t kMaxBodyJsonDepth = 5;
/// Most keys in one of its objects: the 26 hand joints of hand_geometry.joint_radius_m, with room.
constexpr std::size_t kMaxBodyJsonObjectKeys = 64;

constexpr std::array<std::string_view, GK_FINGER_COUNT> kFingers = {"index", "middle", "ring",
                                                                    "little"};

[[noreturn]] void bad(const std::string &file, const std::string &path, const std::string &what) {
  throw ApiError(GK_ERROR_INVALID_ARGUMENT, path.empty()
                                                ? fmt::format("{}: {}", file, what)
                                                : fmt::format("{}: {}: {}", file, path, what));
}

std::string join(const std::string &path, std::string_view key) {
  return path.empty() ? std::string(key) : fmt::format("{}.{}", path, key);
}

/// Refuses keys of @p j not in @p allowed; a key is named only when it is one of them (the file
/// may be anything: no bytes of it are echoed), otherwise by its position.
void only(const std::string &file, const Json &j, const std::string &path,
          std::initializer_list<std::string_view> allowed) {
  if (!j.is_object()) bad(file, path, fmt::format("expected an object, found {}", j.type_name()));
  std::size_t ordinal = 0;
  for (const auto &[key, value] : j.items()) {
    ++ordinal;
    bool known = false;
    for (std::string_view a : allowed) known = known || key == a;
    if (!known) {
      std::string list;
      for (std::string_view a : allowed) list += fmt::format("{}{}", list.empty() ? "" : ", ", a);
      bad(file, join(path, fmt::format("<key {}>", ordinal)),
          fmt::format("unknown field (the fields here are {})", list));
    }
  }
}

float number(const std::string &file, const Json &j, const std::string &path) {
  if (!j.is_number()) bad(file, path, fmt::format("expected a number, found {}", j.type_name()));
  return j.get<float>();
}

void point(const std::string &file, const Json &j, const std::string &path, float (&out)[3]) {
  if (!j.is_array() || j.size() != 3) bad(file, path, "expected an array of 3 numbers (x, y, z)");
  for (std::size_t i = 0; i < 3; ++i) out[i] = number(file, j[i], fmt::format("{}[{}]", path, i));
}

/// Overlays the fields of a "hand_geometry" block on @p g.
void overlay_geometry(const std::string &file, const Json &j, const std::string &path,
                      gk_hand_geometry &g) {
  only(file, j, path, {"fingers", "thumb", "joint_radius_m"});
  if (const auto fingers = j.find("fingers"); fingers != j.end()) {
    const std::string fp = join(path, "fingers");
    only(file, *fingers, fp, {"index", "middle", "ring", "little"});
    for (std::size_t f = 0; f < kFingers.size(); ++f) {
      const auto finger = fingers->find(kFingers[f]);
      if (finger == fingers->end()) continue;
      const std::string p = join(fp, kFingers[f]);
      only(file, *finger, p,
           {"metacarpal_base_m", "mcp_m", "proximal_m", "intermediate_m", "distal_m"});
      if (auto it = finger->find("metacarpal_base_m"); it != finger->end()) {
        point(file, *it, join(p, "metacarpal_base_m"), g.finger_metacarpal_base_m[f]);
      }
      if (auto it = finger->find("mcp_m"); it != finger->end()) {
        point(file, *it, join(p, "mcp_m"), g.finger_mcp_m[f]);
      }
      const std::string_view lengths[3] = {"proximal_m", "intermediate_m", "distal_m"};
      for (std::size_t k = 0; k < 3; ++k) {
        if (auto it = finger->find(lengths[k]); it != finger->end()) {
          g.finger_phalanx_length_m[f][k] = number(file, *it, join(p, lengths[k]));
        }
      }
    }
  }
  if (const auto thumb = j.find("thumb"); thumb != j.end()) {
    const std::string tp = join(path, "thumb");
    only(file, *thumb, tp, {"cmc_m", "metacarpal_m", "proximal_m", "distal_m"});
    if (auto it = thumb->find("cmc_m"); it != thumb->end()) {
      point(file, *it, join(tp, "cmc_m"), g.thumb_cmc_m);
    }
    const std::string_view lengths[3] = {"metacarpal_m", "proximal_m", "distal_m"};
    for (std::size_t k = 0; k < 3; ++k) {
      if (auto it = thumb->find(lengths[k]); it != thumb->end()) {
        g.thumb_length_m[k] = number(file, *it, join(tp, lengths[k]));
      }
    }
  }
  if (const auto radii = j.find("joint_radius_m"); radii != j.end()) {
    const std::string rp = join(path, "joint_radius_m");
    if (!radii->is_object()) bad(file, rp, "expected an object keyed by hand joint name");
    std::size_t ordinal = 0;
    for (const auto &[key, value] : radii->items()) {
      ++ordinal;
      int joint = -1;
      for (int k = 0; k < GK_HAND_JOINT_COUNT; ++k) {
        if (key == gk_joint_name(static_cast<gk_joint>(k))) joint = k;
      }
      if (joint < 0) {
        bad(file, join(rp, fmt::format("<key {}>", ordinal)),
            "not a hand joint name (\"palm\", \"wrist\", \"thumb_metacarpal\", ..., "
            "\"little_tip\")");
      }
      g.joint_radius_m[joint] = number(file, value, join(rp, key));
    }
  }
}

Json read_body_file(const std::string &path) {
  files::ReadResult r = files::read_file(path, kMaxBodyFileBytes, "body file");
  if (!r.contents) {
    throw ApiError(
        r.error->kind == files::FileErrorKind::NotFound ? GK_ERROR_NOT_FOUND : GK_ERROR_IO,
        r.error->message);
  }
  // Bounded before parsing (util/json_shape.hpp): nothing recursive sees a hostile depth.
  const util::JsonShape shape =
      util::scan_json_shape(*r.contents, kMaxBodyJsonDepth, kMaxBodyJsonObjectKeys);
  if (shape.excess == util::JsonShape::Excess::Depth) {
    bad(path, "", fmt::format("nested deeper than a body file ({} levels)", kMaxBodyJsonDepth));
  }
  if (shape.excess == util::JsonShape::Excess::Keys) {
    bad(path, "",
        fmt::format("an object with more than {} keys (at byte {}; a body file's objects have at "
                    "most 26)",
                    kMaxBodyJsonObjectKeys, shape.offset));
  }
  try {
    return Json::parse(*r.contents);
  } catch (const nlohmann::json::parse_error &e) {
    // Its what() quotes the bytes it read last: only the offset is given.
    bad(path, "", fmt::format("not JSON (at byte {})", e.byte));
  } catch (const nlohmann::json::exception &e) {
    bad(path, "", fmt::format("not a usable JSON file (JSON library error {})", e.id));
  }
}

}  // namespace

bool BodyOptions::any() const {
  return !file.empty() || hand_length_m || hand_width_m || forearm_length_m || upper_arm_length_m ||
         shoulder_width_m;
}

void add_body_options(CLI::App *cmd, BodyOptions &o) {
  cmd->add_option("--body", o.file,
                  "Body measurements and hand lengths, JSON (docs/cli.md \"Body measurements "
                  "and hand lengths\"); saved with the pose calibration");
  cmd->add_option("--hand-length", o.hand_length_m, "Wrist crease to middle fingertip, m");
  cmd->add_option("--hand-width", o.hand_width_m, "Breadth across the knuckles, m");
  cmd->add_option("--forearm-length", o.forearm_length_m, "Elbow to wrist joint centre, m");
  cmd->add_option("--upper-arm-length", o.upper_arm_length_m, "Shoulder to elbow joint centre, m");
  cmd->add_option("--shoulder-width", o.shoulder_width_m,
                  "Between the two shoulder joint centres, m");
}

void apply_body_options(gk_device *device, const BodyOptions &o) {
  if (!o.any()) return;
  Json body = Json::object();
  if (!o.file.empty()) {
    body = read_body_file(o.file);
    only(o.file, body, "",
         {"body_measurements", "hand_geometry", "left_hand_geometry", "right_hand_geometry"});
  }
  gk_body_measurements m{};
  m.struct_size = sizeof m;
  check(gk_device_get_body_measurements(device, &m), "body measurements");
  if (const auto b = body.find("body_measurements"); b != body.end()) {
    only(o.file, *b, "body_measurements",
         {"hand_length_m", "hand_width_m", "forearm_length_m", "upper_arm_length_m",
          "shoulder_width_m"});
    const std::pair<std::string_view, float *> fields[] = {
        {"hand_length_m", &m.hand_length_m},
        {"hand_width_m", &m.hand_width_m},
        {"forearm_length_m", &m.forearm_length_m},
        {"upper_arm_length_m", &m.upper_arm_length_m},
        {"shoulder_width_m", &m.shoulder_width_m}};
    for (const auto &[key, out] : fields) {
      if (auto it = b->find(key); it != b->end()) {
        *out = number(o.file, *it, join("body_measurements", key));
      }
    }
  }
  const std::pair<const std::optional<double> *, float *> flags[] = {
      {&o.hand_length_m, &m.hand_length_m},
      {&o.hand_width_m, &m.hand_width_m},
      {&o.forearm_length_m, &m.forearm_length_m},
      {&o.upper_arm_length_m, &m.upper_arm_length_m},
      {&o.shoulder_width_m, &m.shoulder_width_m}};
  for (const auto &[flag, out] : flags) {
    if (*flag) *out = static_cast<float>(**flag);
  }
  check(gk_device_set_body_measurements(device, &m), "body measurements");

  const auto both = body.find("hand_geometry");
  for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    const std::string own_key = fmt::format("{}_hand_geometry", side_name(side));
    const auto own = body.find(own_key);
    if (both == body.end() && own == body.end()) continue;
    gk_hand_geometry g{};
    g.struct_size = sizeof g;
    check(gk_device_get_hand_geometry(device, side, &g), "hand geometry");
    if (both != body.end()) overlay_geometry(o.file, *both, "hand_geometry", g);
    if (own != body.end()) overlay_geometry(o.file, *own, own_key, g);
    if (gk_device_set_hand_geometry(device, side, &g) != GK_OK) {
      throw ApiError(
          GK_ERROR_INVALID_ARGUMENT,
          fmt::format("{}: {} hand: {}", o.file, side_name(side), gk_last_error_message()));
    }
  }
}

}  // namespace gk::cli
