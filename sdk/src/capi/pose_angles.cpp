// SPDX-License-Identifier: Apache-2.0
// gk_joint_angles_from_joints: the joint angles of one side from its joint orientations (a pose
// CSV's rows, a pose of another tool), by projecting each segment's orientation relative to its
// parent onto the joint's axes (skeleton/solver.hpp, project_onto_axes) and converting to the
// chosen convention (skeleton/angles.hpp). Exact for poses the model made.
#include <glovekit/glovekit.h>

#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <cstdint>

#include "capi/error.hpp"
#include "skeleton/angles.hpp"
#include "skeleton/model.hpp"
#include "skeleton/solver.hpp"

namespace {

namespace sk = gk::skeleton;

/// The model of one side, built once (the axes do not depend on the body measurements; only the
/// orientations are read, never a position).
const sk::Model &model_of(sk::Side side) {
  static const sk::Model left = sk::Model::build(sk::Side::Left);
  static const sk::Model right = sk::Model::build(sk::Side::Right);
  return side == sk::Side::Left ? left : right;
}

/// Per segment, the reported joints that carry its orientation (every joint site has its
/// segment's orientation, model.hpp JointSite), in gk_joint order: the first valid one is read.
struct SegmentJoints {
  std::array<int, 8> joint{};
  int count = 0;
};

std::array<SegmentJoints, sk::kSegmentCount> joints_of_segments(const sk::Model &model) {
  std::array<SegmentJoints, sk::kSegmentCount> out{};
  for (int j = 0; j < sk::kJointCount; ++j) {
    auto &s = out[static_cast<std::size_t>(model.joint(static_cast<sk::Joint>(j)).segment)];
    if (s.count < static_cast<int>(s.joint.size()))
      s.joint[static_cast<std::size_t>(s.count++)] = j;
  }
  return out;
}

}  // namespace

extern "C" {

GK_API gk_result gk_joint_angles_from_joints(gk_side side, gk_angle_convention convention,
                                             const gk_joint_pose *joints,
                                             float *out_joint_angles_rad, uint32_t *out_dof_valid) {
  return gk::capi::guard("gk_joint_angles_from_joints", [&]() -> gk_result {
    const char *fn = "gk_joint_angles_from_joints";
    const std::int32_t side_bits = gk::capi::enum_bits(side);
    if (side_bits != GK_SIDE_LEFT && side_bits != GK_SIDE_RIGHT) {
      return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT, "{}: side {} is neither left nor right", fn,
                             side_bits);
    }
    const std::int32_t conv_bits = gk::capi::enum_bits(convention);
    if (conv_bits != GK_ANGLE_CONVENTION_FORWARD && conv_bits != GK_ANGLE_CONVENTION_ANATOMICAL) {
      return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT, "{}: unknown angle convention {}", fn,
                             conv_bits);
    }
    if (joints == nullptr || out_joint_angles_rad == nullptr) {
      return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT,
                             "{}: joints and out_joint_angles_rad "
                             "must not be NULL",
                             fn);
    }
    const sk::Model &model = model_of(side_bits == GK_SIDE_LEFT ? sk::Side::Left : sk::Side::Right);
    static const std::array<SegmentJoints, sk::kSegmentCount> kJointsOfSegment[2] = {
        joints_of_segments(model_of(sk::Side::Left)),
        joints_of_segments(model_of(sk::Side::Right))};
    const auto &joints_of = kJointsOfSegment[side_bits == GK_SIDE_LEFT ? 0 : 1];
    // Every orientation given must be a unit quaternion (within the pose CSV's 7 decimals and
    // float rounding), valid or not; nothing is written otherwise.
    for (int j = 0; j < GK_JOINT_COUNT; ++j) {
      const float *q = joints[j].orientation;
      const double n = std::sqrt(double(q[0]) * q[0] + double(q[1]) * q[1] + double(q[2]) * q[2] +
                                 double(q[3]) * q[3]);
      if (!(std::fabs(n - 1.0) <= 1e-3)) {
        return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT,
                               "{}: joint {} ({}): orientation is not a unit quaternion", fn, j,
                               gk_joint_name(static_cast<gk_joint>(j)));
      }
    }
    // Per segment, the orientation of the first valid joint on it (the first joint when none is:
    // the angles on it are then not valid).
    std::array<Eigen::Quaterniond, sk::kSegmentCount> q_body_from_segment{};
    std::array<bool, sk::kSegmentCount> valid{};
    for (int s = 0; s < sk::kSegmentCount; ++s) {
      const SegmentJoints &on = joints_of[static_cast<std::size_t>(s)];
      int j = on.joint[0];
      for (int k = 0; k < on.count; ++k) {
        if (joints[on.joint[static_cast<std::size_t>(k)]].valid != 0) {
          j = on.joint[static_cast<std::size_t>(k)];
          valid[static_cast<std::size_t>(s)] = true;
          break;
        }
      }
      const float *q = joints[j].orientation;
      const double n = std::sqrt(double(q[0]) * q[0] + double(q[1]) * q[1] + double(q[2]) * q[2] +
                                 double(q[3]) * q[3]);
      q_body_from_segment[static_cast<std::size_t>(s)] =
          Eigen::Quaterniond(q[0] / n, q[1] / n, q[2] / n, q[3] / n);
    }
    sk::JointAngles q_forward;
    std::uint32_t dof_valid = 0;
    for (int s = 0; s < sk::kSegmentCount; ++s) {
      const sk::SegmentInfo &info = model.segment(static_cast<sk::Segment>(s));
      if (info.dof_count == 0) continue;
      const Eigen::Quaterniond q_body_from_parent =
          info.parent < 0 ? Eigen::Quaterniond::Identity()
                          : q_body_from_segment[static_cast<std::size_t>(info.parent)];
      const Eigen::Quaterniond q_parent_from_child =
          q_body_from_parent.conjugate() * q_body_from_segment[static_cast<std::size_t>(s)];
      std::array<double, sk::kMaxJointDofs> theta_rad{};
      sk::project_onto_axes(q_parent_from_child, info, theta_rad);
      const bool both = valid[static_cast<std::size_t>(s)] &&
                        (info.parent < 0 || valid[static_cast<std::size_t>(info.parent)]);
      for (int k = 0; k < info.dof_count; ++k) {
        const sk::Dof d = info.dof[static_cast<std::size_t>(k)];
        q_forward[d] = theta_rad[static_cast<std::size_t>(k)];
        if (both) dof_valid |= 1u << static_cast<unsigned>(d);
      }
    }
    const sk::JointAngles out =
        sk::to_convention(q_forward, static_cast<sk::AngleConvention>(conv_bits));
    for (int d = 0; d < GK_DOF_COUNT; ++d) {
      out_joint_angles_rad[d] = static_cast<float>(out.rad[static_cast<std::size_t>(d)]);
    }
    if (out_dof_valid != nullptr) *out_dof_valid = dof_valid;
    return GK_OK;
  });
}

GK_API gk_result gk_typical_range(gk_angle_convention convention, uint32_t dof,
                                  float *out_lower_rad, float *out_upper_rad) {
  return gk::capi::guard("gk_typical_range", [&] {
    const char *fn = "gk_typical_range";
    const std::int32_t bits = gk::capi::enum_bits(convention);
    if (bits < 0 || bits >= gk::skeleton::kAngleConventionCount) {
      return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT,
                             "{}: convention {} is not a gk_angle_convention (0 forward, 1 "
                             "anatomical)",
                             fn, bits);
    }
    if (dof >= GK_DOF_COUNT) {
      return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT, "{}: dof {} is not 0..{}", fn, dof,
                             GK_DOF_COUNT - 1);
    }
    if (out_lower_rad == nullptr || out_upper_rad == nullptr) {
      return gk::capi::failf(GK_ERROR_INVALID_ARGUMENT, "{}: {} is NULL", fn,
                             out_lower_rad == nullptr ? "out_lower_rad" : "out_upper_rad");
    }
    const gk::skeleton::JointLimit r = gk::skeleton::typical_range(
        static_cast<gk::skeleton::Dof>(dof), static_cast<gk::skeleton::AngleConvention>(bits));
    *out_lower_rad = static_cast<float>(r.lower_rad);
    *out_upper_rad = static_cast<float>(r.upper_rad);
    return GK_OK;
  });
}

}  // extern "C"
