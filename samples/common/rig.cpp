// SPDX-License-Identifier: Apache-2.0
// The skeleton fit shared by the BVH and glTF writers (rig.hpp).
#include "common/rig.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "common/side_name.hpp"

namespace gk::rig {
namespace {

using samples::conj;
using samples::mul;
using samples::Quat;

double median(std::vector<double> v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

void depth_first(const Arm &arm, int joint, std::vector<int> &out) {
  out.push_back(joint);
  for (int c : arm.children[static_cast<std::size_t>(joint)]) depth_first(arm, c, out);
}

/// Fills the frames where @p values has nothing with the nearest earlier value (the first later
/// one before the first value); returns how many were filled. At least one value exists.
template <typename T>
std::size_t hold(const std::vector<std::optional<T>> &values, std::vector<T> &out) {
  std::optional<T> first;
  for (std::size_t i = 0; i < values.size() && !first; ++i) first = values[i];
  T held = *first;
  std::size_t filled = 0;
  out.resize(values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (values[i]) {
      held = *values[i];
    } else {
      ++filled;
    }
    out[i] = held;
  }
  return filled;
}

}  // namespace

// v' = q v q*, expanded: v + 2 w (u x v) + 2 u x (u x v) with u the vector part.
Vec3 rotate(const Quat &q, const Vec3 &v) {
  const Vec3 u{q.x, q.y, q.z};
  const Vec3 t{2 * (u[1] * v[2] - u[2] * v[1]), 2 * (u[2] * v[0] - u[0] * v[2]),
               2 * (u[0] * v[1] - u[1] * v[0])};
  return {v[0] + q.w * t[0] + (u[1] * t[2] - u[2] * t[1]),
          v[1] + q.w * t[1] + (u[2] * t[0] - u[0] * t[2]),
          v[2] + q.w * t[2] + (u[0] * t[1] - u[1] * t[0])};
}

double norm(const Vec3 &a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

Arm fit(const std::vector<pose_csv::SidePose> &frames, const std::string &format) {
  Arm arm;
  arm.side = frames.front().side;
  for (int j = 0; j < GK_JOINT_COUNT; ++j) {
    const int p = gk_joint_parent(static_cast<gk_joint>(j));
    arm.parent[static_cast<std::size_t>(j)] = p;
    if (p >= 0) arm.children[static_cast<std::size_t>(p)].push_back(j);
  }
  depth_first(arm, GK_JOINT_SHOULDER, arm.order);
  if (arm.order.size() != GK_JOINT_COUNT) {
    throw std::logic_error("gk_joint_parent does not make one tree from the shoulder");
  }
  const std::size_t count = frames.size();
  arm.local.resize(count);
  arm.frame_offset_m.resize(count);
  std::vector<std::optional<Quat>> local(count);
  std::vector<std::optional<Vec3>> offset(count);
  std::vector<Quat> held_local;
  std::vector<Vec3> held_offset;
  for (int j : arm.order) {
    const auto jj = static_cast<std::size_t>(j);
    const int parent = arm.parent[jj];
    std::array<std::vector<double>, 3> samples;
    for (std::size_t i = 0; i < count; ++i) {
      local[i].reset();
      offset[i].reset();
      const auto &c = frames[i].joints[jj];
      if (!c.present) continue;
      Quat q = quat_of(c.q_body_from_joint);
      Vec3 o = c.p_body_m;
      if (parent >= 0) {
        const auto &p = frames[i].joints[static_cast<std::size_t>(parent)];
        if (!p.present) continue;
        const Quat q_parent_from_body = conj(quat_of(p.q_body_from_joint));
        q = mul(q_parent_from_body, q);
        o = rotate(q_parent_from_body, sub(c.p_body_m, p.p_body_m));
      }
      local[i] = q;
      offset[i] = o;
      for (std::size_t k = 0; k < 3; ++k) samples[k].push_back(o[k]);
    }
    if (samples[0].empty()) {
      throw std::invalid_argument(fmt::format(
          "the {} side has no frame with both {} and its parent{}: the {} needs its offset",
          csv::side_name(arm.side), gk_joint_name(static_cast<gk_joint>(j)),
          parent >= 0 ? std::string(" ") + gk_joint_name(static_cast<gk_joint>(parent)) : "",
          format));
    }
    for (std::size_t k = 0; k < 3; ++k) arm.offset_m[jj][k] = median(samples[k]);
    arm.held_rotations += hold(local, held_local);
    hold(offset, held_offset);
    for (std::size_t i = 0; i < count; ++i) {
      arm.local[i][jj] = held_local[i];
      arm.frame_offset_m[i][jj] = held_offset[i];
    }
  }
  return arm;
}

}  // namespace gk::rig
