// SPDX-License-Identifier: Apache-2.0
// BVH writer (docs/formats.md "BVH"); the layout is described in bvh.hpp.
#include "common/bvh.hpp"
#include "common/quat.hpp"
#include "common/rig.hpp"
#include "common/side_name.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iterator>
#include <numbers>
#include <stdexcept>

namespace gk::bvh {
namespace {

using pose_csv::SidePose;
using rig::add;
using rig::norm;
using rig::rotate;
using rig::sub;
using rig::Vec3;
using samples::mul;
using samples::Quat;

/// Euler angles (z, y, x) in radians with R = Rz(z) Ry(y) Rx(x).
using Euler = std::array<double, 3>;

Euler euler_zyx(const Quat &q) {
  // Rotation matrix entries of a unit quaternion that the decomposition needs.
  const double r00 = 1 - 2 * (q.y * q.y + q.z * q.z);
  const double r10 = 2 * (q.x * q.y + q.w * q.z);
  const double r20 = 2 * (q.x * q.z - q.w * q.y);
  const double r21 = 2 * (q.y * q.z + q.w * q.x);
  const double r22 = 1 - 2 * (q.x * q.x + q.y * q.y);
  const double r11 = 1 - 2 * (q.x * q.x + q.z * q.z);
  const double r12 = 2 * (q.y * q.z - q.w * q.x);
  // R = Rz Ry Rx has r20 = -sin y, (r00, r10) = cos y (cos z, sin z), (r21, r22) = cos y (sin x,
  // cos x).
  const double cos_y = std::hypot(r00, r10);
  const double y = std::atan2(-r20, cos_y);
  if (cos_y > 1e-9) return {std::atan2(r10, r00), y, std::atan2(r21, r22)};
  // Gimbal lock (|y| = 90 deg): only z -/+ x is defined; take z = 0, then r11 = cos x,
  // r12 = -sin x.
  return {0.0, y, std::atan2(-r12, r11)};
}

Quat quat_of_euler_zyx(const Euler &e) {
  const Quat qz{std::cos(e[0] / 2), 0, 0, std::sin(e[0] / 2)};
  const Quat qy{std::cos(e[1] / 2), 0, std::sin(e[1] / 2), 0};
  const Quat qx{std::cos(e[2] / 2), std::sin(e[2] / 2), 0, 0};
  return mul(mul(qz, qy), qx);
}

// Of the two Euler triples of a rotation, (z, y, x) and (z + pi, pi - y, x + pi), each angle
// shifted by whole turns, the one nearest @p previous: keeps the curves continuous.
Euler nearest_euler(const Euler &e, const Euler &previous) {
  constexpr double pi = std::numbers::pi;
  auto unwrap = [](double a, double near) {
    return a + 2 * pi * std::round((near - a) / (2 * pi));
  };
  Euler best{};
  double best_distance = HUGE_VAL;
  for (const Euler &candidate : {e, Euler{e[0] + pi, pi - e[1], e[2] + pi}}) {
    Euler u{};
    double distance = 0;
    for (std::size_t k = 0; k < 3; ++k) {
      u[k] = unwrap(candidate[k], previous[k]);
      distance += std::fabs(u[k] - previous[k]);
    }
    if (distance < best_distance) {
      best_distance = distance;
      best = u;
    }
  }
  return best;
}

constexpr double kDeg = 180.0 / std::numbers::pi;

// One arm: the fitted skeleton (rig.hpp) and its rotations as unwrapped Euler angles.
struct Arm {
  rig::Arm rig;
  // Per frame, per joint, the local rotation q_parent_from_joint as unwrapped Euler angles.
  std::vector<std::array<Euler, GK_JOINT_COUNT>> euler;
};

Arm build_arm(const std::vector<SidePose> &frames, Report &report) {
  Arm arm;
  arm.rig = rig::fit(frames, "BVH");
  const rig::Arm &r = arm.rig;
  report.held_rotations += r.held_rotations;
  const std::size_t count = frames.size();
  arm.euler.resize(count);
  for (int j : r.order) {
    const auto jj = static_cast<std::size_t>(j);
    Euler previous{};
    for (std::size_t i = 0; i < count; ++i) {
      const Euler e = euler_zyx(r.local[i][jj]);
      previous = i == 0 ? e : nearest_euler(e, previous);
      arm.euler[i][jj] = previous;
    }
  }

  // Forward kinematics from what will be written, against the input positions.
  for (std::size_t i = 0; i < count; ++i) {
    std::array<Quat, GK_JOINT_COUNT> q_body_from_joint{};
    std::array<Vec3, GK_JOINT_COUNT> p_body_m{};
    for (int j : r.order) {
      const auto jj = static_cast<std::size_t>(j);
      const int parent = r.parent[jj];
      const Quat q_local = quat_of_euler_zyx(arm.euler[i][jj]);
      if (parent < 0) {
        q_body_from_joint[jj] = q_local;
        p_body_m[jj] = r.offset_m[jj];
      } else {
        const auto pp = static_cast<std::size_t>(parent);
        q_body_from_joint[jj] = mul(q_body_from_joint[pp], q_local);
        p_body_m[jj] = add(p_body_m[pp], rotate(q_body_from_joint[pp], r.offset_m[jj]));
      }
      const auto &c = frames[i].joints[jj];
      if (!c.present) continue;
      const double e = norm(sub(p_body_m[jj], c.p_body_m));
      if (report.max_fk_error_joint.empty() || e > report.max_fk_error_m) {
        report.max_fk_error_m = e;
        report.max_fk_error_joint = joint_name(r.side, j);
      }
    }
  }
  return arm;
}

class Writer {
 public:
  explicit Writer(const Sink &sink) : sink_(sink) {}
  template <typename... Args>
  void line(int depth, fmt::format_string<Args...> format, Args &&...args) {
    buffer_.assign(static_cast<std::size_t>(depth), '\t');
    fmt::format_to(std::back_inserter(buffer_), format, std::forward<Args>(args)...);
    buffer_ += '\n';
    flush();
  }
  std::string &buffer() { return buffer_; }
  void flush() { sink_(buffer_); }

 private:
  const Sink &sink_;
  std::string buffer_;
};

void write_joint(Writer &w, const Arm &arm, int joint, int depth, double scale) {
  const rig::Arm &r = arm.rig;
  const auto jj = static_cast<std::size_t>(joint);
  w.line(depth, "JOINT {}", joint_name(r.side, joint));
  w.line(depth, "{{");
  w.line(depth + 1, "OFFSET {:.7f} {:.7f} {:.7f}", scale * r.offset_m[jj][0],
         scale * r.offset_m[jj][1], scale * r.offset_m[jj][2]);
  w.line(depth + 1, "CHANNELS 3 Zrotation Yrotation Xrotation");
  for (int c : r.children[jj]) write_joint(w, arm, c, depth + 1, scale);
  if (r.children[jj].empty()) {
    // Leaves (palm, tips): a stub along the joint's bone direction (-Z), half the last bone, so
    // that importers draw a bone of sensible length.
    w.line(depth + 1, "End Site");
    w.line(depth + 1, "{{");
    w.line(depth + 2, "OFFSET 0.0000000 0.0000000 {:.7f}", -0.5 * scale * norm(r.offset_m[jj]));
    w.line(depth + 1, "}}");
  }
  w.line(depth, "}}");
}

}  // namespace

std::string joint_name(gk_side side, int joint) {
  return std::string(csv::side_name(side)) + "_" + gk_joint_name(static_cast<gk_joint>(joint));
}

Report write(const Sink &out, const std::vector<std::vector<SidePose>> &arms,
             const Options &options) {
  if (arms.empty() || arms.front().empty()) throw std::invalid_argument("no poses to write");
  if (!(options.frame_time_s > 0) || !(options.units_per_m > 0)) {
    throw std::invalid_argument("BVH frame time and units must be positive");
  }
  Report report;
  report.frames = arms.front().size();
  std::vector<Arm> built;
  for (const auto &frames : arms) {
    if (frames.size() != report.frames) {
      throw std::invalid_argument("every side needs the same number of BVH frames");
    }
    built.push_back(build_arm(frames, report));
  }
  report.joints = 1 + GK_JOINT_COUNT * static_cast<int>(built.size());

  const double scale = options.units_per_m;
  Writer w(out);
  w.line(0, "HIERARCHY");
  w.line(0, "ROOT body");
  w.line(0, "{{");
  w.line(1, "OFFSET 0.0000000 0.0000000 0.0000000");
  w.line(1, "CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation");
  for (const Arm &arm : built) write_joint(w, arm, GK_JOINT_SHOULDER, 1, scale);
  w.line(0, "}}");
  w.line(0, "MOTION");
  w.line(0, "Frames: {}", report.frames);
  w.line(0, "Frame Time: {:.9f}", options.frame_time_s);
  std::string &b = w.buffer();
  for (std::size_t i = 0; i < report.frames; ++i) {
    b.assign("0 0 0 0 0 0");  // the body root stays at the origin, unrotated
    for (const Arm &arm : built) {
      for (int j : arm.rig.order) {
        const Euler &e = arm.euler[i][static_cast<std::size_t>(j)];
        fmt::format_to(std::back_inserter(b), " {:.6f} {:.6f} {:.6f}", e[0] * kDeg, e[1] * kDeg,
                       e[2] * kDeg);
      }
    }
    b += '\n';
    w.flush();
  }
  return report;
}

}  // namespace gk::bvh
