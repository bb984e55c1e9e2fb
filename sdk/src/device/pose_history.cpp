// SPDX-License-Identifier: Apache-2.0
#include "device/pose_history.hpp"

#include <cmath>

namespace gk::device {
namespace {

using skeleton::Joint;
using skeleton::kJointCount;

constexpr std::size_t idx(Joint j) { return static_cast<std::size_t>(j); }

/// Every joint after its parent (skeleton::joint_parent): the shoulder (the root), the elbow, the
/// wrist, then the palm and the fingers, each finger's joints in order from the wrist.
constexpr std::array<std::size_t, kJointCount> kChainOrder = [] {
  std::array<std::size_t, kJointCount> order{};
  order[0] = idx(Joint::Shoulder);
  order[1] = idx(Joint::Elbow);
  order[2] = idx(Joint::Wrist);
  order[3] = idx(Joint::Palm);
  for (std::size_t j = idx(Joint::ThumbMetacarpal); j <= idx(Joint::LittleTip); ++j)
    order[j + 2] = j;
  return order;
}();

/// The rotation by @p omega_rad_s (a rotation vector rate) over @p dt_s.
Eigen::Quaterniond rotation_by(const Eigen::Vector3d &omega_rad_s, double dt_s) {
  const Eigen::Vector3d phi = omega_rad_s * dt_s;
  const double angle = phi.norm();
  if (angle < 1e-12) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, phi / angle));
}

/// The body-frame angular rate that turns @p q_from into @p q_to in @p dt_s (the shorter way).
Eigen::Vector3d rate_between(const Eigen::Quaterniond &q_from, const Eigen::Quaterniond &q_to,
                             double dt_s) {
  Eigen::Quaterniond q_delta = q_to * q_from.conjugate();  // body frame: q_to = q_delta q_from
  if (q_delta.w() < 0.0) q_delta.coeffs() = -q_delta.coeffs();
  const double s = q_delta.vec().norm();
  if (s < 1e-15) return Eigen::Vector3d::Zero();
  const double angle = 2.0 * std::atan2(s, q_delta.w());
  return q_delta.vec() / s * (angle / dt_s);
}

std::size_t parent_of(std::size_t j) {
  const std::optional<Joint> parent = skeleton::joint_parent(static_cast<Joint>(j));
  return parent ? idx(*parent) : j;
}

/// The parent of every joint (the shoulder's is itself), looked up once.
const std::array<std::size_t, kJointCount> &parents() {
  static const std::array<std::size_t, kJointCount> table = [] {
    std::array<std::size_t, kJointCount> p{};
    for (std::size_t j = 0; j < kJointCount; ++j) p[j] = parent_of(j);
    return p;
  }();
  return table;
}

/// The linear velocities along the chain: v_j = v_parent + omega_parent x (p_j - p_parent), the
/// root's given. Valid where the joint, its parent's velocity and its own rate are.
void chain_velocities(const HandPose &pose, std::array<JointVelocity, kJointCount> &v) {
  const auto &parent = parents();
  for (std::size_t j : kChainOrder) {
    if (parent[j] == j) continue;  // the root keeps its own velocity
    const JointVelocity &vp = v[parent[j]];
    const Eigen::Vector3d r = pose.joints[j].p_body_joint_m - pose.joints[parent[j]].p_body_joint_m;
    v[j].v_body_m_s = vp.v_body_m_s + vp.omega_body_rad_s.cross(r);
    v[j].valid = v[j].valid && vp.valid && pose.joints[j].valid;
  }
}

void set_frame_times(HandVelocity *velocity, gk_side side, std::int64_t t_ns, std::int64_t older,
                     std::int64_t newer, std::int64_t prediction_ns) {
  if (velocity == nullptr) return;
  velocity->side = side;
  velocity->t_ns = t_ns;
  velocity->frame_t_ns = {older, newer};
  velocity->prediction_ns = prediction_ns;
}

}  // namespace

void gyro_joint_rates(const Frame &frame, const HandPose &pose, const skeleton::Model &model,
                      const Eigen::Quaterniond &q_world_from_body, JointRates &out) {
  constexpr std::uint32_t kUnusable =
      GK_UNIT_FLAG_MISSING | GK_UNIT_FLAG_NO_SENSOR_DATA | GK_UNIT_FLAG_GYRO_SATURATED;
  const Eigen::Quaterniond q_body_from_world = q_world_from_body.conjugate();
  for (std::size_t j = 0; j < kJointCount; ++j) {
    const auto segment = static_cast<std::size_t>(model.joint(static_cast<Joint>(j)).segment);
    const FrameUnit &unit = frame.units[segment];
    const bool usable = (unit.flags & GK_UNIT_FLAG_ORIENTATION_VALID) != 0 &&
                        (unit.flags & kUnusable) == 0 &&
                        ((pose.measured_units >> segment) & 1u) != 0;
    out.measured[j] = usable;
    // The gyroscope measures the unit's rate in its own axes; the segment (and every joint frame
    // fixed in it) turns at the same rate.
    out.omega_body_rad_s[j] =
        usable ? Eigen::Vector3d(q_body_from_world * (unit.q_world_from_imu * unit.gyro_rad_s))
               : Eigen::Vector3d::Zero();
  }
}

PoseHistory::PoseHistory() : ring_(kCapacity) {}

void PoseHistory::clear() {
  std::lock_guard lock(mutex_);
  head_ = 0;
  count_ = 0;
}

std::size_t PoseHistory::size() const {
  std::lock_guard lock(mutex_);
  return count_;
}

void PoseHistory::push(const HandPose &pose, const JointRates &rates) {
  std::lock_guard lock(mutex_);
  if (count_ > 0 && pose.t_ns <= entry(count_ - 1).pose.t_ns) {
    head_ = 0;  // time went back: a new stream (a replay from its start), not this one's past
    count_ = 0;
  }
  const Entry *prev = count_ > 0 ? &entry(count_ - 1) : nullptr;
  // Finite differences only across a gap short enough to interpolate over.
  if (prev != nullptr && pose.t_ns - prev->pose.t_ns > kMaxGapNs) prev = nullptr;
  const double dt_s = prev != nullptr ? static_cast<double>(pose.t_ns - prev->pose.t_ns) * 1e-9 : 0;

  Entry *slot = nullptr;
  if (count_ < kCapacity) {
    slot = &ring_[(head_ + count_) % kCapacity];
    ++count_;
  } else {
    slot = &ring_[head_];  // the oldest goes (prev is the newest, another slot)
    head_ = (head_ + 1) % kCapacity;
  }
  Entry &e = *slot;
  e.pose = pose;
  for (std::size_t j = 0; j < kJointCount; ++j) {
    JointVelocity &v = e.velocity[j];
    const JointPose &joint = pose.joints[j];
    v.v_body_m_s.setZero();
    if (rates.measured[j]) {
      v.omega_body_rad_s = rates.omega_body_rad_s[j];
      v.valid = joint.valid;
    } else if (prev != nullptr && prev->pose.joints[j].valid && joint.valid) {
      v.omega_body_rad_s =
          rate_between(prev->pose.joints[j].q_body_from_joint, joint.q_body_from_joint, dt_s);
      v.valid = true;
    } else {
      v.omega_body_rad_s.setZero();
      v.valid = false;
    }
  }
  // The root (the shoulder, fixed on the torso in the model) by its change since the last frame.
  const std::size_t root = kChainOrder[0];
  JointVelocity &vr = e.velocity[root];
  if (prev != nullptr && prev->pose.joints[root].valid) {
    vr.v_body_m_s =
        (pose.joints[root].p_body_joint_m - prev->pose.joints[root].p_body_joint_m) / dt_s;
  } else {
    vr.valid = false;
  }
  chain_velocities(pose, e.velocity);
  for (std::size_t d = 0; d < e.angle_rate_rad_s.size(); ++d) {
    e.angle_rate_rad_s[d] =
        prev != nullptr ? (pose.joint_angles_rad[d] - prev->pose.joint_angles_rad[d]) / dt_s : 0.0;
  }
}

namespace {

/// @p a's pose carried @p dt_s ahead at constant joint rates (joint orientations turned by their
/// rates, positions along the turned bones, angles by their rates). A joint without a valid rate
/// is held and marked invalid: a guess is never reported as measured.
void predict(const HandPose &a_pose, const std::array<JointVelocity, kJointCount> &a_vel,
             const std::array<double, skeleton::kDofCount> &angle_rate, std::int64_t t_ns,
             HandPose &out, std::array<JointVelocity, kJointCount> &vel) {
  const double dt_s = static_cast<double>(t_ns - a_pose.t_ns) * 1e-9;
  const auto &parent = parents();
  out = a_pose;
  out.t_ns = t_ns;
  vel = a_vel;
  bool all_valid = (a_pose.flags & GK_POSE_FLAG_ALL_VALID) != 0;
  for (std::size_t j : kChainOrder) {
    const JointPose &in = a_pose.joints[j];
    JointPose &o = out.joints[j];
    if (a_vel[j].valid) {
      o.q_body_from_joint =
          (rotation_by(a_vel[j].omega_body_rad_s, dt_s) * in.q_body_from_joint).normalized();
    }
    o.valid = in.valid && a_vel[j].valid;
    all_valid = all_valid && o.valid;
    if (parent[j] == j) {
      o.p_body_joint_m = in.p_body_joint_m + a_vel[j].v_body_m_s * dt_s;
      continue;
    }
    // The offset from the parent is fixed in the parent joint's frame; it turns with it.
    const JointPose &in_parent = a_pose.joints[parent[j]];
    const JointPose &o_parent = out.joints[parent[j]];
    const Eigen::Vector3d offset_in_parent =
        in_parent.q_body_from_joint.conjugate() * (in.p_body_joint_m - in_parent.p_body_joint_m);
    o.p_body_joint_m = o_parent.p_body_joint_m + o_parent.q_body_from_joint * offset_in_parent;
  }
  for (std::size_t d = 0; d < out.joint_angles_rad.size(); ++d) {
    out.joint_angles_rad[d] += angle_rate[d] * dt_s;
  }
  chain_velocities(out, vel);
  out.flags = (a_pose.flags & GK_POSE_FLAG_MAG_DISTURBED) | GK_POSE_FLAG_PREDICTED |
              (all_valid ? std::uint32_t{GK_POSE_FLAG_ALL_VALID} : 0u);
}

/// The pose between @p a and @p b at @p t_ns: orientations slerped, positions along the slerped
/// bones, angles, radii and rates linear; the bits of the newer frame.
void interpolate(const HandPose &a, const std::array<JointVelocity, kJointCount> &va,
                 const HandPose &b, const std::array<JointVelocity, kJointCount> &vb,
                 std::int64_t t_ns, HandPose &out, std::array<JointVelocity, kJointCount> &vel) {
  const double s = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  const auto &parent = parents();
  out = b;
  out.t_ns = t_ns;
  for (std::size_t j : kChainOrder) {
    const JointPose &ja = a.joints[j];
    const JointPose &jb = b.joints[j];
    JointPose &o = out.joints[j];
    o.q_body_from_joint = ja.q_body_from_joint.slerp(s, jb.q_body_from_joint).normalized();
    o.radius_m = ja.radius_m + s * (jb.radius_m - ja.radius_m);
    o.valid = ja.valid && jb.valid;
    vel[j].omega_body_rad_s =
        va[j].omega_body_rad_s + s * (vb[j].omega_body_rad_s - va[j].omega_body_rad_s);
    vel[j].v_body_m_s = va[j].v_body_m_s + s * (vb[j].v_body_m_s - va[j].v_body_m_s);
    vel[j].valid = va[j].valid && vb[j].valid;
    if (parent[j] == j) {
      o.p_body_joint_m = ja.p_body_joint_m + s * (jb.p_body_joint_m - ja.p_body_joint_m);
      continue;
    }
    const std::size_t p = parent[j];
    const Eigen::Vector3d offset_a = a.joints[p].q_body_from_joint.conjugate() *
                                     (ja.p_body_joint_m - a.joints[p].p_body_joint_m);
    const Eigen::Vector3d offset_b = b.joints[p].q_body_from_joint.conjugate() *
                                     (jb.p_body_joint_m - b.joints[p].p_body_joint_m);
    o.p_body_joint_m = out.joints[p].p_body_joint_m +
                       out.joints[p].q_body_from_joint * (offset_a + s * (offset_b - offset_a));
  }
  for (std::size_t d = 0; d < out.joint_angles_rad.size(); ++d) {
    out.joint_angles_rad[d] =
        a.joint_angles_rad[d] + s * (b.joint_angles_rad[d] - a.joint_angles_rad[d]);
  }
  chain_velocities(out, vel);
  const bool all_valid = (a.flags & b.flags & GK_POSE_FLAG_ALL_VALID) != 0;
  out.flags = ((a.flags | b.flags) & GK_POSE_FLAG_MAG_DISTURBED) | GK_POSE_FLAG_INTERPOLATED |
              (all_valid ? std::uint32_t{GK_POSE_FLAG_ALL_VALID} : 0u);
}

}  // namespace

PoseAtAnswer PoseHistory::at(std::int64_t t_ns, HandPose &out, HandVelocity *velocity) const {
  std::lock_guard lock(mutex_);
  PoseAtAnswer answer;
  if (count_ == 0) return answer;  // Empty
  const Entry &oldest = entry(0);
  const Entry &newest = entry(count_ - 1);
  answer.oldest_t_ns = oldest.pose.t_ns;
  answer.newest_t_ns = newest.pose.t_ns;
  std::array<JointVelocity, kJointCount> scratch{};
  std::array<JointVelocity, kJointCount> &vel = velocity != nullptr ? velocity->joints : scratch;
  const gk_side side = newest.pose.side;

  const auto exact = [&](const Entry &e) {
    out = e.pose;
    vel = e.velocity;
    set_frame_times(velocity, side, t_ns, e.pose.t_ns, e.pose.t_ns, 0);
  };
  const auto ahead = [&](const Entry &e) {
    predict(e.pose, e.velocity, e.angle_rate_rad_s, t_ns, out, vel);
    set_frame_times(velocity, side, t_ns, e.pose.t_ns, e.pose.t_ns, t_ns - e.pose.t_ns);
  };

  if (t_ns < oldest.pose.t_ns) {
    answer.status = PoseAtStatus::TooOld;
    return answer;
  }
  if (t_ns >= newest.pose.t_ns) {
    if (t_ns - newest.pose.t_ns > kPredictionLimitNs) {
      answer.status = PoseAtStatus::TooFarAhead;
      return answer;
    }
    if (t_ns == newest.pose.t_ns) {
      exact(newest);
    } else {
      ahead(newest);
    }
    answer.status = PoseAtStatus::Ok;
    return answer;
  }
  // oldest <= t < newest: the pair around it, searched from the newest (XR asks near it).
  std::size_t i = count_ - 1;
  while (entry(i).pose.t_ns > t_ns) --i;
  const Entry &a = entry(i);
  const Entry &b = entry(i + 1);
  if (t_ns == a.pose.t_ns) {
    exact(a);
  } else if (b.pose.t_ns - a.pose.t_ns <= kMaxGapNs) {
    interpolate(a.pose, a.velocity, b.pose, b.velocity, t_ns, out, vel);
    set_frame_times(velocity, side, t_ns, a.pose.t_ns, b.pose.t_ns, 0);
  } else if (t_ns - a.pose.t_ns <= kPredictionLimitNs) {
    ahead(a);  // early in a gap: as if a were the newest frame
  } else {
    answer.status = PoseAtStatus::InGap;
    return answer;
  }
  answer.status = PoseAtStatus::Ok;
  return answer;
}

}  // namespace gk::device
