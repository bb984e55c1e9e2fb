// SPDX-License-Identifier: Apache-2.0
#include "cli/pose_cli.hpp"

#include <optional>

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <optional>
#include <system_error>

#include "cli/cli.hpp"

namespace gk::cli {
namespace {}

std::string pose_calibration_prompt(const gk_device *device) {
  gk_side sides[2];
  const int n = sides_of(device, sides);
  std::string out;
  for (int i = 0; i < n; ++i) {
    gk_calibration_status st{};
    st.struct_size = sizeof st;
    check(gk_calibration_get_status(device, sides[i], &st), "gk_calibration_get_status");
    if (st.kind != GK_CALIBRATION_POSE) continue;
    const char *what = st.step == 0   ? "hold the N-pose (arms hanging, palms in)"
                       : st.step == 1 ? "hold the forward pose (arms forward, palms down)"
                                      : "done";
    // The engine's reason says why the side waits (the unit that moves and how fast, or how
    // long the hold has lasted); older text where it says nothing.
    if (st.reason[0] != '\0') {
      out += fmt::format("{}{} [{:3.0f} %]", out.empty() ? "" : "  |  ", st.reason,
                         st.progress * 100.0);
    } else {
      out += fmt::format("{}{}: {} [{:3.0f} %, still {:.1f} s]", out.empty() ? "" : "  |  ",
                         side_name(sides[i]), what, st.progress * 100.0, st.still_s);
    }
  }
  return out;
}

namespace {

// One --limit NAME=LO:HI, degrees, checked for its form (the C API checks the numbers).
struct ParsedLimit {
  gk_angle_convention convention = GK_ANGLE_CONVENTION_FORWARD;  // the one NAME belongs to
  uint32_t dof = 0;
  double lower_deg = 0.0;
  double upper_deg = 0.0;
};

std::optional<double> parse_degrees(std::string_view text) {
  double v = 0.0;
  const char *end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (ec != std::errc() || ptr != end || !std::isfinite(v)) return std::nullopt;
  return v;
}

// The DOF names come from the library (gk_dof_name_in): one truth for the joint list. A name of
// either convention; the forward one first (the slots whose names are the same in both are
// forward then, which gives the same limit).
std::optional<uint32_t> dof_from_name(std::string_view name, gk_angle_convention &convention) {
  for (const gk_angle_convention c :
       {GK_ANGLE_CONVENTION_FORWARD, GK_ANGLE_CONVENTION_ANATOMICAL}) {
    for (uint32_t d = 0; d < GK_DOF_COUNT; ++d) {
      if (name == gk_dof_name_in(c, d)) {
        convention = c;
        return d;
      }
    }
  }
  return std::nullopt;
}

// Empty when @p text is NAME=LO:HI, else why not (for the usage error).
std::string parse_limit(const std::string &text, ParsedLimit &out) {
  const std::size_t eq = text.find('=');
  const std::size_t colon = text.find(':', eq == std::string::npos ? 0 : eq);
  if (eq == std::string::npos || colon == std::string::npos) {
    return fmt::format("{}: expected NAME=LO:HI in degrees, e.g. index_pip_flexion=0:100", text);
  }
  const std::string name = text.substr(0, eq);
  gk_angle_convention convention = GK_ANGLE_CONVENTION_FORWARD;
  const std::optional<uint32_t> dof = dof_from_name(name, convention);
  if (!dof) {
    std::string names;
    for (uint32_t d = 0; d < GK_DOF_COUNT; ++d) names += fmt::format(" {}", gk_dof_name(d));
    return fmt::format(
        "{}: {} is not a joint angle name; the forward names are:{} (or an anatomical one, "
        "docs/joint-angles.md)",
        text, name.empty() ? "\"\"" : name, names);
  }
  const auto lo = parse_degrees(std::string_view(text).substr(eq + 1, colon - eq - 1));
  const auto hi = parse_degrees(std::string_view(text).substr(colon + 1));
  if (!lo || !hi) {
    return fmt::format("{}: LO and HI of {} must be finite numbers of degrees", text, name);
  }
  out = {convention, *dof, *lo, *hi};
  return {};
}

}  // namespace

void add_limit_options(CLI::App *cmd, LimitOptions &options) {
  cmd->add_option("--limits", options.mode,
                  "What the joint limits do: clamp (animation, the default: angles kept within "
                  "their limits) or measure (never clamped; angles beyond their limit flagged)")
      ->check(CLI::IsMember({"clamp", "measure"}));
  cmd->add_option("--limit", options.limits,
                  "NAME=LO:HI: the limit of one joint angle, degrees, NAME in either convention "
                  "(e.g. index_pip_flexion=-5:100, forearm_pronation=-80:90; the anatomical "
                  "shoulder is refused: give it in forward angles); repeat for more")
      ->expected(1)
      ->take_all()
      ->allow_extra_args(false)
      ->check([](const std::string &text) {
        ParsedLimit parsed;
        return parse_limit(text, parsed);
      });
}

void apply_limit_options(gk_device *device, const LimitOptions &options) {
  // Every value is checked before any is set: a bad one changes nothing.
  std::vector<ParsedLimit> parsed(options.limits.size());
  for (std::size_t i = 0; i < options.limits.size(); ++i) {
    if (std::string why = parse_limit(options.limits[i], parsed[i]); !why.empty()) {
      throw ApiError(GK_ERROR_INVALID_ARGUMENT, "--limit " + why);
    }
    const ParsedLimit &p = parsed[i];
    if (!(p.lower_deg < p.upper_deg) || p.lower_deg < -180.0 || p.upper_deg > 180.0) {
      throw ApiError(GK_ERROR_INVALID_ARGUMENT,
                     fmt::format("--limit {}: {} needs LO < HI within [-180, 180] degrees",
                                 options.limits[i], gk_dof_name_in(p.convention, p.dof)));
    }
  }
  constexpr double kDegToRad = 0.017453292519943295;
  for (std::size_t i = 0; i < parsed.size(); ++i) {
    const ParsedLimit &p = parsed[i];
    const gk_result r = gk_device_set_joint_limit(device, p.convention, p.dof,
                                                  static_cast<float>(p.lower_deg * kDegToRad),
                                                  static_cast<float>(p.upper_deg * kDegToRad));
    if (r != GK_OK) {
      throw ApiError(r, fmt::format("--limit {}: {}", options.limits[i], gk_last_error_message()));
    }
  }
  if (!options.mode.empty()) {
    check(gk_device_set_limit_mode(
              device, options.mode == "measure" ? GK_LIMIT_MODE_MEASURE : GK_LIMIT_MODE_CLAMP),
          "gk_device_set_limit_mode");
  }
}

bool last_calibration_report(const gk_device *device, gk_calibration_report &out) {
  out = gk_calibration_report{};
  out.struct_size = sizeof out;
  const gk_result r = gk_calibration_get_report(device, &out);
  if (r == GK_ERROR_NOT_FOUND) return false;
  check(r, "gk_calibration_get_report");
  return true;
}

std::string pose_table(const gk_hand_pose &pose, gk_angle_convention convention) {
  static constexpr gk_joint kShown[] = {GK_JOINT_SHOULDER,  GK_JOINT_ELBOW,     GK_JOINT_WRIST,
                                        GK_JOINT_THUMB_TIP, GK_JOINT_INDEX_TIP, GK_JOINT_MIDDLE_TIP,
                                        GK_JOINT_RING_TIP,  GK_JOINT_LITTLE_TIP};
  std::string out =
      fmt::format("  {} pose of frame {}{}{}\n", side_name(pose.side), pose.index,
                  pose.flags & GK_POSE_FLAG_ALL_VALID ? "" : "  (some units held)",
                  pose.flags & GK_POSE_FLAG_MAG_DISTURBED ? "  (field disturbed)" : "");
  out += fmt::format("  {:<14} {:>8} {:>8} {:>8}\n", "joint", "x m", "y m", "z m");
  for (gk_joint j : kShown) {
    const gk_joint_pose &p = pose.joints[j];
    out += fmt::format("  {:<14} {:>+8.3f} {:>+8.3f} {:>+8.3f}{}\n", gk_joint_name(j),
                       p.position_m[0], p.position_m[1], p.position_m[2], p.valid ? "" : " held");
  }
  out += "  angles, deg:";
  for (uint32_t d = 0; d < GK_DOF_COUNT; ++d) {
    if (d % 6 == 0) out += "\n   ";
    out += fmt::format(" {}={:+.0f}", gk_dof_name_in(convention, d),
                       pose.joint_angles_rad[d] * kRadToDeg);
  }
  out += '\n';
  return out;
}

const char *angle_convention_name(gk_angle_convention convention) {
  return convention == GK_ANGLE_CONVENTION_ANATOMICAL ? "anatomical" : "forward";
}

CLI::Option *add_convention_option(CLI::App *cmd, gk_angle_convention &convention) {
  const auto parse = [](const std::string &value) -> std::optional<gk_angle_convention> {
    for (const gk_angle_convention c :
         {GK_ANGLE_CONVENTION_FORWARD, GK_ANGLE_CONVENTION_ANATOMICAL}) {
      if (value == angle_convention_name(c)) return c;
    }
    return std::nullopt;
  };
  return cmd
      ->add_option_function<std::string>(
          "--convention",
          [&convention, parse](const std::string &value) { convention = *parse(value); },
          "Joint angles in the forward convention (zero with the arms straight forward, the "
          "model's own) or the anatomical one (zero with the arms hanging, ISB shoulder, elbow "
          "and wrist angles): docs/joint-angles.md")
      ->check(
          [parse](const std::string &value) -> std::string {
            if (parse(value)) return {};
            return "must be forward or anatomical (docs/joint-angles.md), got '" + value + "'";
          },
          "forward|anatomical")
      ->default_str("forward");
}

}  // namespace gk::cli
