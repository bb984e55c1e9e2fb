// SPDX-License-Identifier: Apache-2.0
// gk_pose_points: the model's joint positions and segment frames for joint angles given in either
// convention, as JSON, for docs/images/make_joint_angle_figures.py (the pictures of
// docs/joint-angles.md are drawn from the model itself, not from a copy of it).
//
//   gk_pose_points SIDE CONVENTION [NAME=DEG ...]
//
// SIDE is left or right, CONVENTION forward or anatomical; every angle not given is zero in that
// convention (the forward pose or the anatomical neutral). Prints one JSON object:
// {"joints": {"palm": [x, y, z], ...}, "segments": {"hand": {"p": [...], "R": [[...], ...]}, ...}}
// in the body frame, metres; R's columns are the segment's axes.
#include <cstdio>
#include <numbers>
#include <string>
#include <string_view>

#include "skeleton/angles.hpp"
#include "skeleton/model.hpp"

namespace {

using namespace gk::skeleton;

int usage(const char *why) {
  std::fprintf(stderr,
               "gk_pose_points: %s\nusage: gk_pose_points left|right forward|anatomical "
               "[NAME=DEG ...]\n",
               why);
  return 2;
}

void print_vector(const Eigen::Vector3d &v) {
  std::printf("[%.6f, %.6f, %.6f]", v.x(), v.y(), v.z());
}

}  // namespace

int main(int argc, char **argv) {
  if (argc < 3) return usage("too few arguments");
  const std::string_view side_arg = argv[1];
  if (side_arg != "left" && side_arg != "right") return usage("SIDE must be left or right");
  const Side side = side_arg == "left" ? Side::Left : Side::Right;
  const auto convention = convention_from_name(argv[2]);
  if (!convention) return usage("CONVENTION must be forward or anatomical");
  JointAngles angles;  // all zero in the chosen convention
  for (int i = 3; i < argc; ++i) {
    const std::string arg = argv[i];
    const auto eq = arg.find('=');
    if (eq == std::string::npos) return usage("an angle is NAME=DEG");
    const auto dof = dof_from_name(arg.substr(0, eq), *convention);
    if (!dof) return usage("unknown angle name for this convention");
    std::size_t used = 0;
    double deg = 0.0;
    try {
      deg = std::stod(arg.substr(eq + 1), &used);
    } catch (const std::exception &) {
      return usage("DEG is not a number");
    }
    if (used != arg.size() - eq - 1) return usage("DEG is not a number");
    angles[*dof] = deg * std::numbers::pi / 180.0;
  }
  const Model model = Model::build(side);
  Data data;
  forward_kinematics(model, from_convention(angles, *convention), data);
  std::printf("{\"joints\": {");
  for (int j = 0; j < kJointCount; ++j) {
    std::printf("%s\"%s\": ", j ? ", " : "", joint_name(static_cast<Joint>(j)).data());
    print_vector(data.p_body_joint_m[static_cast<std::size_t>(j)]);
  }
  std::printf("}, \"segments\": {");
  for (int s = 0; s < kSegmentCount; ++s) {
    const auto ss = static_cast<std::size_t>(s);
    const Eigen::Matrix3d r = data.q_body_from_segment[ss].toRotationMatrix();
    std::printf("%s\"%s\": {\"p\": ", s ? ", " : "", segment_name(static_cast<Segment>(s)).data());
    print_vector(data.p_body_segment_m[ss]);
    std::printf(", \"R\": [");
    for (int row = 0; row < 3; ++row) {
      std::printf("%s", row ? ", " : "");
      print_vector(r.row(row).transpose());
    }
    std::printf("]}");
  }
  std::printf("}}\n");
  return 0;
}
