// SPDX-License-Identifier: Apache-2.0
#include "skeleton/solver.hpp"

#include <fmt/format.h>

#include "skeleton/fast_trig.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace gk::skeleton {
namespace {

constexpr double kPi = std::numbers::pi;

// q * v for a unit quaternion, written out (v + 2w (u x v) + 2 u x (u x v)): inlined, unlike
// Eigen's generic transformVector, and this is most of what the solve does.
[[gnu::always_inline]] inline Eigen::Vector3d rotate(const Eigen::Quaterniond &q,
                                                     const Eigen::Vector3d &v) {
  const Eigen::Vector3d u = q.vec();
  const Eigen::Vector3d t = 2.0 * u.cross(v);
  return v + q.w() * t + u.cross(t);
}

// BODY up (+Y) in the frame of q: R(q)^T e_y, the second row of q's rotation matrix.
[[gnu::always_inline]] inline Eigen::Vector3d up_in(const Eigen::Quaterniond &q) {
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  return Eigen::Vector3d(2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x));
}

// A joint angle theta carried as the cosine and sine of theta / 2, the scalar and axis parts of
// its rotation quaternion R(a, theta) = (c, s a). The solve works on these pairs and takes an
// angle (one atan2) only to report it: no atan2/acos chains per Gauss-Newton step. The atan2 and
// the sin/cos that turn a pair are fast_trig.hpp's polynomials (error <= 1e-15), not libm calls.
struct Half {
  double c = 1.0;
  double s = 0.0;
};

// The pair of the same rotation with c >= 0, i.e. theta in [-pi, pi] (wrap_pi of the angle).
inline Half normalized_half(double c, double s) {
  const double n2 = c * c + s * s;
  if (!(n2 > 1e-300)) return {};
  const double k = (c < 0.0 ? -1.0 : 1.0) / std::sqrt(n2);
  return {c * k, s * k};
}

// Half-angle pair from the (unit) cosine C and sine S of the full angle, theta in (-pi, pi]:
// c = sqrt((1 + C) / 2) and s = S / (2 c) where c is not small (no cancellation near theta = 0),
// else s = sqrt((1 - C) / 2) and c = S / (2 s).
inline Half half_from_full(double C, double S) {
  if (C > -0.5) {
    const double c = std::sqrt(0.5 * (1.0 + C));
    return {c, S / (2.0 * c)};
  }
  const double s = std::copysign(std::sqrt(std::max(0.0, 0.5 * (1.0 - C))), S);
  return {S / (2.0 * s), s};
}

// The same from an unnormalised (x, y) = n (C, S), with one division: (c, s) is (1 + C, S) or,
// where C < -1/2, (|S|, sign(S) (1 - C)) normalised, i.e. (n + x, y) or (|y|, sign(y) (n - x)) over
// sqrt(2 n (n +- x)).
inline Half half_from_full_unnormalized(double x, double y) {
  const double n = std::sqrt(x * x + y * y);
  if (!(n > 1e-300)) return {};
  if (x > -0.5 * n) {
    const double k = 1.0 / std::sqrt(2.0 * n * (n + x));
    return {(n + x) * k, y * k};
  }
  const double k = 1.0 / std::sqrt(2.0 * n * (n - x));
  return {std::fabs(y) * k, std::copysign((n - x) * k, y)};
}

// normalized_half() of a pair whose norm is near 1 (a product of unit pairs, or of a unit pair and
// turn_sincos()'s Taylor pair, within 1e-6): Newton steps for 1 / sqrt(n2) from 1, k = 1.5 - 0.5
// n2, then k (1.5 - 0.5 n2 k^2) if n2 is more than 1e-8 off, leave the norm within 3/8 (n2 - 1)^2
// <= 4e-17, or that of the first step squared, of 1, without a square root or a division. Pairs
// farther off go to normalized_half().
inline Half renormalized_half(double c, double s) {
  const double n2 = c * c + s * s;
  const double e = std::fabs(n2 - 1.0);
  if (!(e <= 1e-4)) return normalized_half(c, s);
  double k = 1.5 - 0.5 * n2;
  if (e > 1e-8) k *= 1.5 - 0.5 * n2 * k * k;
  if (c < 0.0) k = -k;
  return {c * k, s * k};
}

// q.normalize() by the same Newton steps where the norm is within 1e-4 of 1 (a product of unit
// quaternions, or a fused orientation normalised in float).
inline void renormalize(Eigen::Quaterniond &q) {
  const double n2 = q.squaredNorm();
  const double e = std::fabs(n2 - 1.0);
  if (e <= 1e-4) {
    double k = 1.5 - 0.5 * n2;
    if (e > 1e-8) k *= 1.5 - 0.5 * n2 * k * k;
    q.coeffs() *= k;
  } else {
    q.normalize();
  }
}

// The pair of theta (|theta| <= 2 fast_trig::kSinCosMaxArg: every finite angle the solver holds).
inline Half half_of_angle(double theta_rad) {
  const fast_trig::CosSin p = fast_trig::sincos(0.5 * theta_rad);
  return {p.c, p.s};
}

inline double angle_of(const Half &h) { return 2.0 * fast_trig::atan2(h.s, h.c); }

// The pair turned by d (rad, full angle), renormalised: fast_trig::turn_sincos(d / 2), the Taylor
// series for the small steps (|d| < 0.6) and fast_trig's polynomial beyond, where libm's sincos
// was. Any d: a Gauss-Newton step is mostly small but not always (a first frame, noise), and a
// heading offset is up to pi. Beyond |d| = 2e6 (a degenerate step; fast_trig's NaN) the pair
// resets to zero, as NaN did with libm.
[[gnu::always_inline]] inline Half turned(const Half &h, double d) {
  const fast_trig::CosSin p = fast_trig::turn_sincos(0.5 * d);
  return renormalized_half(h.c * p.c - h.s * p.s, h.s * p.c + h.c * p.s);
}

// q * R(axis, h) = (w c - s v.a, c v + s w a + s v x a), written out in scalars: Eigen's generic
// product shuffles its SSE lanes for every term, and step 4 takes one per DOF.
[[gnu::always_inline]] inline Eigen::Quaterniond times_axis(const Eigen::Quaterniond &q,
                                                            const Eigen::Vector3d &a,
                                                            const Half &h) {
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  const double ax = a.x(), ay = a.y(), az = a.z();
  return Eigen::Quaterniond(
      h.c * w - h.s * (x * ax + y * ay + z * az), h.c * x + h.s * (w * ax + y * az - z * ay),
      h.c * y + h.s * (w * ay + z * ax - x * az), h.c * z + h.s * (w * az + x * ay - y * ax));
}

// R(a0, h0) R(a1, h1) for orthogonal unit axes a0, a1 with n = a0 x a1, written out:
// (c0 c1, c0 s1 a1 + s0 c1 a0 + s0 s1 n).
[[gnu::always_inline]] inline Eigen::Quaterniond two_axis_quat(const Eigen::Vector3d &a0,
                                                               const Eigen::Vector3d &a1,
                                                               const Eigen::Vector3d &n,
                                                               const Half &h0, const Half &h1) {
  const Eigen::Vector3d v = (h0.c * h1.s) * a1 + (h0.s * h1.c) * a0 + (h0.s * h1.s) * n;
  return Eigen::Quaterniond(h0.c * h1.c, v.x(), v.y(), v.z());
}

// 2 * vec(q) on the shorter rotation: the rotation vector Log(q) scaled by sin(phi/2) / (phi/2).
// Gauss-Newton's fixed point B^T W e = 0 does not depend on a positive scale of e, so this
// chordal error converges to the same angles as the exact Log map without its atan2.
inline Eigen::Vector3d chordal_error(const Eigen::Quaterniond &q) {
  return (q.w() < 0.0 ? -2.0 : 2.0) * q.vec();
}

bool usable_quaternion(const Eigen::Quaterniond &q, double tolerance) {
  const double n2 = q.squaredNorm();
  if (!std::isfinite(n2)) return false;
  return std::fabs(std::sqrt(n2) - 1.0) <= tolerance;
}

bool is_finger_distal(Segment s) {
  return s == Segment::IndexDistal || s == Segment::MiddleDistal || s == Segment::RingDistal ||
         s == Segment::LittleDistal;
}

}  // namespace

double SolveResult::constraint_residual_rad(Segment s) const {
  const auto ss = static_cast<std::size_t>(s);
  if (segment_status[ss] != SegmentStatus::Measured) return 0.0;
  const Eigen::Quaterniond e =
      q_body_from_segment_unclamped[ss].conjugate() * q_body_from_segment_measured[ss];
  return 2.0 * std::atan2(e.vec().norm(), std::fabs(e.w()));
}

std::string_view segment_status_name(SegmentStatus status) {
  switch (status) {
    case SegmentStatus::Measured:
      return "measured";
    case SegmentStatus::Held:
      return "held";
    case SegmentStatus::Coupled:
      return "coupled";
    case SegmentStatus::Unavailable:
      return "unavailable";
  }
  return "unknown";
}

std::optional<std::string> validate(const SolverParams &p) {
  struct Field {
    const char *name;
    double value;
  };
  const std::array<Field, 7> positive = {{
      {"unit_norm_tolerance", p.unit_norm_tolerance},
      {"disturbed_observability_min", p.disturbed_observability_min},
      {"disturbed_heading_sigma_rad", p.disturbed_heading_sigma_rad},
      {"tilt_sigma_rad", p.tilt_sigma_rad},
      {"arm_heading_sigma_rad", p.arm_heading_sigma_rad},
      {"hand_heading_sigma_rad", p.hand_heading_sigma_rad},
      {"finger_heading_sigma_rad", p.finger_heading_sigma_rad},
  }};
  for (const Field &f : positive) {
    if (!std::isfinite(f.value) || f.value <= 0.0) {
      return fmt::format("solver parameter {} must be finite and > 0, got {}", f.name, f.value);
    }
  }
  if (p.unit_norm_tolerance >= 0.5) {
    return fmt::format("solver parameter unit_norm_tolerance must be < 0.5, got {}",
                       p.unit_norm_tolerance);
  }
  const std::array<Field, 3> times = {{
      {"disturbed_hold_s", p.disturbed_hold_s},
      {"heading_track_tau_s", p.heading_track_tau_s},
      {"heading_release_tau_s", p.heading_release_tau_s},
  }};
  for (const Field &f : times) {
    if (!std::isfinite(f.value) || f.value < 0.0) {
      return fmt::format("solver parameter {} must be finite and >= 0, got {}", f.name, f.value);
    }
  }
  if (!std::isfinite(p.heading_observability_min) || p.heading_observability_min < 0.0) {
    return fmt::format("solver parameter heading_observability_min must be finite and >= 0, got {}",
                       p.heading_observability_min);
  }
  if (p.iterations < 0 || p.iterations > 20) {
    return fmt::format("solver parameter iterations must be 0..20, got {}", p.iterations);
  }
  if (!std::isfinite(p.dip_from_pip_ratio) || p.dip_from_pip_ratio < 0.0 ||
      p.dip_from_pip_ratio > 2.0) {
    return fmt::format("solver parameter dip_from_pip_ratio must be within [0, 2], got {}",
                       p.dip_from_pip_ratio);
  }
  return std::nullopt;
}

SideCalibration SideCalibration::identity() {
  SideCalibration c;
  c.q_world_from_body = Eigen::Quaterniond::Identity();
  c.q_segment_from_imu.fill(Eigen::Quaterniond::Identity());
  c.unit_calibrated.fill(true);
  return c;
}

std::optional<std::string> validate(const SideCalibration &c) {
  if (!usable_quaternion(c.q_world_from_body, 1e-6)) {
    return fmt::format("calibration: q_world_from_body ({}, {}, {}, {}) is not a unit quaternion",
                       c.q_world_from_body.w(), c.q_world_from_body.x(), c.q_world_from_body.y(),
                       c.q_world_from_body.z());
  }
  for (int s = 0; s < kSegmentCount; ++s) {
    const auto ss = static_cast<std::size_t>(s);
    if (!c.unit_calibrated[ss]) continue;
    const Eigen::Quaterniond &q = c.q_segment_from_imu[ss];
    if (!usable_quaternion(q, 1e-6)) {
      return fmt::format(
          "calibration: q_segment_from_imu of unit {} ({}, {}, {}, {}) is not a unit quaternion",
          segment_name(static_cast<Segment>(s)), q.w(), q.x(), q.y(), q.z());
    }
  }
  return std::nullopt;
}

namespace {

// Closed-form start of the projection (step 3), on half-angle pairs. A hinge takes the twist
// about its axis (swing-twist: the closest hinge rotation). Two and three axes: with the
// orthonormal basis B whose first columns are the joint axes, R(a_k) = B R(e_k) B^T, so the joint
// rotation in B's coordinates, M = B^T R B, is Rx(t0) Ry(t1) Rz(t2): Tait-Bryan angles, read off
// M as cosine-sine pairs (no asin/atan2). M is the rotation matrix of m = q_basis^-1 q q_basis;
// only the five entries used are formed. Conjugation by the unit q_basis keeps q's scalar part and
// turns its vector part by R(q_basis)^T: m = (q.w, R^T q.vec), one 3x3 product (the joint's
// r_basis_from_joint) instead of two quaternion products.
[[gnu::always_inline]] inline void project_halves(const Eigen::Quaterniond &q_parent_from_child,
                                                  const SegmentInfo &joint,
                                                  const Eigen::Matrix3d &r_basis_from_joint,
                                                  double third_sign,
                                                  std::array<Half, kMaxJointDofs> &h) {
  h = {};
  if (joint.dof_count == 1) {
    h[0] = normalized_half(q_parent_from_child.w(), q_parent_from_child.vec().dot(joint.axis[0]));
    return;
  }
  const Eigen::Vector3d v = r_basis_from_joint * q_parent_from_child.vec();
  const double w = q_parent_from_child.w();
  const double x = v.x();
  const double y = v.y();
  const double z = v.z();
  const double m02 = std::clamp(2.0 * (x * z + w * y), -1.0, 1.0);
  if (std::fabs(m02) < 1.0 - 1e-12) {
    // alpha = atan2(-M12, M22), beta = asin(M02), gamma = atan2(-M01, M00).
    h[0] = half_from_full_unnormalized(1.0 - 2.0 * (x * x + y * y), -2.0 * (y * z - w * x));
    h[1] = half_from_full(std::sqrt(std::max(0.0, 1.0 - m02 * m02)), m02);
    if (joint.dof_count == 3) {
      const Half g =
          half_from_full_unnormalized(1.0 - 2.0 * (y * y + z * z), -2.0 * (x * y - w * z));
      h[2] = {g.c, third_sign * g.s};
    }
  } else {  // gimbal lock: only alpha + gamma (or alpha - gamma) is defined; put it in alpha
    h[0] = half_from_full_unnormalized(1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + w * x));
    h[1] = half_from_full(0.0, m02);
  }
}

Eigen::Quaterniond basis_of(const SegmentInfo &joint, double &third_sign) {
  third_sign = 1.0;
  if (joint.dof_count < 2) return Eigen::Quaterniond::Identity();
  // R(-a, -t) = R(a, t): a left-handed axis triple is made right-handed by negating a2.
  Eigen::Matrix3d B;
  B.col(0) = joint.axis[0];
  B.col(1) = joint.axis[1];
  if (joint.dof_count == 3) {
    B.col(2) = joint.axis[2];
    if (B.determinant() < 0.0) {
      B.col(2) = -joint.axis[2];
      third_sign = -1.0;
    }
  } else {
    B.col(2) = joint.axis[0].cross(joint.axis[1]);  // the constrained direction
  }
  return Eigen::Quaterniond(B).normalized();
}

}  // namespace

void project_onto_axes(const Eigen::Quaterniond &q_parent_from_child, const SegmentInfo &joint,
                       std::array<double, kMaxJointDofs> &theta_rad) {
  double third_sign = 1.0;
  const Eigen::Quaterniond q_basis = basis_of(joint, third_sign);
  std::array<Half, kMaxJointDofs> h{};
  project_halves(q_parent_from_child, joint, q_basis.toRotationMatrix().transpose(), third_sign, h);
  theta_rad = {0.0, 0.0, 0.0};
  for (int k = 0; k < joint.dof_count; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    theta_rad[kk] = angle_of(h[kk]);
  }
}

Solver::Solver(const Model &model, const SolverParams &params)
    : model_(model), params_(params), calibration_(SideCalibration::identity()) {
  if (auto error = validate(params)) throw std::invalid_argument(*error);
  const double r_disturbed = params.tilt_sigma_rad / params.disturbed_heading_sigma_rad;
  for (int s = 0; s < kSegmentCount; ++s) {
    const auto seg = static_cast<Segment>(s);
    const SegmentInfo &joint = model_.segment(seg);
    JointCoefficients &c = coeffs_[static_cast<std::size_t>(s)];
    double heading_sigma = params.finger_heading_sigma_rad;
    if (seg == Segment::UpperArm || seg == Segment::Forearm) {
      heading_sigma = params.arm_heading_sigma_rad;
    } else if (seg == Segment::Hand) {
      heading_sigma = params.hand_heading_sigma_rad;
    }
    const double r = params.tilt_sigma_rad / heading_sigma;
    c.heading_weight = r * r;
    c.disturbed_heading_weight = std::min(c.heading_weight, r_disturbed * r_disturbed);
    c.r_basis_from_joint = basis_of(joint, c.third_sign).toRotationMatrix().transpose();
    if (joint.dof_count >= 2) c.axis_cross = joint.axis[0].cross(joint.axis[1]);
    for (int k = 0; k < joint.dof_count; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      const JointLimit &l = model_.limits()[joint.dof[kk]];
      const Half lo = half_of_angle(l.lower_rad);
      const Half hi = half_of_angle(l.upper_rad);
      c.lower_half_cos[kk] = lo.c;
      c.lower_half_sin[kk] = lo.s;
      c.upper_half_cos[kk] = hi.c;
      c.upper_half_sin[kk] = hi.s;
      constexpr double inf = std::numeric_limits<double>::infinity();
      c.below_if_half_sin_under[kk] = l.lower_rad <= -kPi ? -inf : lo.s;
      c.above_if_half_sin_over[kk] = l.upper_rad >= kPi ? inf : hi.s;
    }
  }
  for (int j = 0; j < kJointCount; ++j) {
    site_at_origin_[static_cast<std::size_t>(j)] =
        model_.joint(static_cast<Joint>(j)).p_segment_joint_m.isZero(0.0);
  }
  // Depth of each segment (its parent comes first in Segment order, as the model's table has
  // it), then the segments sorted by depth, stably.
  std::array<int, kSegmentCount> depth{};
  for (int s = 0; s < kSegmentCount; ++s) {
    const int parent = model_.segment(static_cast<Segment>(s)).parent;
    depth[static_cast<std::size_t>(s)] =
        parent < 0 ? 0 : depth[static_cast<std::size_t>(parent)] + 1;
  }
  std::size_t next = 0;
  for (int d = 0; d < kSegmentCount; ++d) {
    for (int s = 0; s < kSegmentCount; ++s) {
      if (depth[static_cast<std::size_t>(s)] == d) order_[next++] = static_cast<std::uint8_t>(s);
    }
  }
  reset();
}

std::optional<std::string> Solver::set_calibration(const SideCalibration &calibration) {
  if (auto error = validate(calibration)) return error;
  calibration_ = calibration;
  return std::nullopt;
}

void Solver::reset() {
  state_ = SolverState{};
  state_.q_last = model_.clamp(JointAngles::forward_pose());
  state_.disturbed_age_s.fill(1e9);
}

void Solver::solve(const SolverInput &input, SolveResult &out) {
  out.t_ns = input.t_ns;
  out.measured_segments = 0;
  const Eigen::Quaterniond q_body_from_world = calibration_.q_world_from_body.conjugate();
  const Eigen::Vector3d up_body = Eigen::Vector3d::UnitY();

  std::array<bool, kSegmentCount> measured{};
  std::array<bool, kSegmentCount> chain_measured{};
  // The unclamped solved orientations (step 4): what the children are solved against and what the
  // heading-offset filters compare with. pose.q_body_from_segment is the reported, clamped chain;
  // moved[s]: it differs from the unclamped one (a joint on the chain down to s was clamped).
  std::array<Eigen::Quaterniond, kSegmentCount> &q_body_from_segment_free =
      out.q_body_from_segment_unclamped;
  std::array<bool, kSegmentCount> moved{};
  std::array<double, kSegmentCount> distrusted_observability{};
  std::array<Half, kDofCount> solved_half{};  // step 3's pair of each measured DOF
  const bool clamp = params_.limit_mode == LimitMode::Clamp;
  const double n2_min = (1.0 - params_.unit_norm_tolerance) * (1.0 - params_.unit_norm_tolerance);
  const double n2_max = (1.0 + params_.unit_norm_tolerance) * (1.0 + params_.unit_norm_tolerance);
  Data &pose = out.pose;
  // Frame interval for the heading-offset filters; 0 on the first frame, a gap counts as 0.1 s.
  double dt_s = 0.0;
  if (state_.has_last_t) {
    dt_s = std::clamp(static_cast<double>(input.t_ns - state_.last_t_ns) * 1e-9, 0.0, 0.1);
  }
  state_.last_t_ns = input.t_ns;
  state_.has_last_t = true;
  const double track_gain =
      params_.heading_track_tau_s > 0.0 ? std::min(1.0, dt_s / params_.heading_track_tau_s) : 1.0;
  const double release_gain = params_.heading_release_tau_s > 0.0
                                  ? std::min(1.0, dt_s / params_.heading_release_tau_s)
                                  : 1.0;

  // Step 1 for every unit at once: nothing here waits for another segment's solve, so these
  // independent products run side by side ahead of the chain of steps 2-4.
  std::array<bool, kSegmentCount> usable{};
  std::array<bool, kSegmentCount> distrusted_now{};
  std::array<Eigen::Quaterniond, kSegmentCount> corrected;  // q_body_from_segment with the offset
  std::array<Eigen::Vector3d, kSegmentCount> up_child;      // g: up in the measured child frame
  for (int s = 0; s < kSegmentCount; ++s) {
    const auto ss = static_cast<std::size_t>(s);
    const Eigen::Quaterniond &q_in = input.q_world_from_imu[ss];
    const double n2 = q_in.squaredNorm();
    const bool ok = input.valid[ss] && calibration_.unit_calibrated[ss] && n2 >= n2_min &&
                    n2 <= n2_max;  // |q| - 1 within the tolerance (NaN fails both)
    usable[ss] = ok;
    Eigen::Quaterniond &q_body_from_segment_measured = out.q_body_from_segment_measured[ss];
    q_body_from_segment_measured = Eigen::Quaterniond::Identity();
    Eigen::Quaterniond &q_body_from_segment_corrected = corrected[ss];
    q_body_from_segment_corrected = Eigen::Quaterniond::Identity();
    up_child[ss] = up_body;
    if (!ok) continue;
    // The measured segment orientation in BODY.
    Eigen::Quaterniond q_unit = q_in;
    renormalize(q_unit);
    q_body_from_segment_measured =
        q_body_from_world * q_unit * calibration_.q_segment_from_imu[ss].conjugate();
    // The heading offset of a distrusted unit (SolverState::heading_offset_rad), about up.
    if (input.heading_disturbed[ss]) state_.disturbed_age_s[ss] = 0.0;
    distrusted_now[ss] = state_.disturbed_age_s[ss] < params_.disturbed_hold_s;
    state_.disturbed_age_s[ss] += dt_s;
    q_body_from_segment_corrected = q_body_from_segment_measured;
    const double offset = state_.heading_offset_rad[ss];
    if (offset != 0.0) {
      const Half ho = turned(Half{}, offset);
      // (c, 0, s, 0) * m, written out: the rotation about up has two non-zero components.
      const Eigen::Quaterniond &m = q_body_from_segment_measured;
      q_body_from_segment_corrected =
          Eigen::Quaterniond(ho.c * m.w() - ho.s * m.y(), ho.c * m.x() + ho.s * m.z(),
                             ho.c * m.y() + ho.s * m.w(), ho.c * m.z() - ho.s * m.x());
    }
    up_child[ss] = up_in(q_body_from_segment_corrected);
  }

  // Steps 2-4 down the chain, a level of the tree at a time (order_): the segments of one level
  // (the five finger bases, then the five middle phalanges, ...) do not wait for each other, so
  // the processor overlaps their divisions and square roots instead of waiting for each in turn.
  for (const std::uint8_t s : order_) {
    const auto ss = static_cast<std::size_t>(s);
    const auto seg = static_cast<Segment>(s);
    const SegmentInfo &joint = model_.segment(seg);
    const JointCoefficients &jc = coeffs_[ss];
    const bool has_parent = joint.parent >= 0;
    const auto ps = static_cast<std::size_t>(has_parent ? joint.parent : 0);
    const Eigen::Quaterniond q_body_from_parent_free =
        has_parent ? q_body_from_segment_free[ps] : Eigen::Quaterniond::Identity();

    std::array<Half, kMaxJointDofs> h{};
    std::array<double, kMaxJointDofs> theta = {0.0, 0.0, 0.0};
    const Eigen::Quaterniond &q_body_from_segment_corrected = corrected[ss];
    const bool distrusted = distrusted_now[ss];
    if (usable[ss]) {
      // Step 2, eq. (23): relative orientation to the solved parent.
      const Eigen::Quaterniond q_parent_from_child =
          q_body_from_parent_free.conjugate() * q_body_from_segment_corrected;
      // Step 3: closed-form projection onto the joint's DOFs, then Gauss-Newton on the weighted
      // error e = Log(J(theta)^-1 Q) in the child frame, with W = (I - g g^T) + lambda g g^T
      // (g: up in the measured child frame, lambda = (sigma_tilt / sigma_heading)^2). With the
      // right perturbation J(theta + d) = J(theta) Exp(B d), b_k = (R_{k+1} ... R_n)^-1 a_k, the
      // step is d = (B^T W B)^-1 B^T W e. W = I + (lambda - 1) g g^T makes every entry a dot
      // product: (B^T W B)_ij = b_i.b_j + (lambda - 1)(g.b_i)(g.b_j), (B^T W e)_i likewise. A
      // 3-DOF joint matches exactly and needs none.
      project_halves(q_parent_from_child, joint, jc.r_basis_from_joint, jc.third_sign, h);
      // How much of the unit's heading the joint constraint sees: s2 = |P g|^2, the heading's
      // share in the directions the joint cannot turn about (P: the projection off the DOF
      // directions; 0 for a hinge or elbow flexion axis held vertical, 1 for a horizontal hinge;
      // a 3-DOF joint explains every heading).
      const bool own_by_observability =
          !distrusted && params_.heading_observability_min > 0.0 && joint.dof_count < 3;
      // g: up in the measured child frame, used by both and by the Gauss-Newton steps.
      const Eigen::Vector3d &g = up_child[ss];
      double s2 = 0.0;
      if (distrusted || own_by_observability) {
        if (joint.dof_count == 1) {
          const double ga = g.dot(joint.axis[0]);
          s2 = std::max(0.0, 1.0 - ga * ga);
        } else if (joint.dof_count == 2) {
          // g . R(a1, -t1) n with n = a0 x a1, a0 . a1 = 0: R(a1, -t1) n = cos t1 n - sin t1 a0.
          const double gn = (h[1].c * h[1].c - h[1].s * h[1].s) * g.dot(jc.axis_cross) -
                            (2.0 * h[1].c * h[1].s) * g.dot(joint.axis[0]);
          s2 = gn * gn;
        }
      }
      double observability = 0.0;  // w below; also scales the heading-offset update
      if (distrusted) {
        const double s0 = params_.disturbed_observability_min;
        observability = s2 / (s2 + s0 * s0);
      }
      distrusted_observability[ss] = observability;
      if (joint.dof_count < 3 && params_.iterations > 0) {
        const Eigen::Vector3d &a0 = joint.axis[0];
        // A distrusted heading is given up only as far as the joint constraint sees it: the
        // constraint tells the heading error as r / s from its residual r about the constrained
        // direction. Where s is small (the elbow's flexion axis near vertical) that is mostly the
        // joint's model error: with the distrusted weight the step
        // turned the elbow's ~1 deg residual about n into heading by r s / (lambda + s^2), up to
        // r / (2 sqrt(lambda)) = 30 r (6.5 deg of forearm heading in the first distrusted frame
        // of the independent check's case (d), whose fused heading was good to 0.54 deg). The
        // weight goes from the unit's own to the distrusted one as w = s2 / (s2 + s0^2).
        double k = jc.heading_weight - 1.0;
        if (distrusted) {
          k = jc.heading_weight +
              (jc.disturbed_heading_weight - jc.heading_weight) * observability - 1.0;
        } else if (own_by_observability) {
          // The same rule for a trusted unit's own weight (SolverParams::
          // heading_observability_min): the step moves the angles by
          // r s sqrt(1 - s2) (1 - lambda) / (lambda (1 - s2) + s2), up to r / (2 sqrt(lambda)) at
          // s = sqrt(lambda): 5x for the hand's 5 deg (its deviation axis near vertical, the
          // hand's long axis through the horizontal), 3x for a finger's 3 deg. There r is the
          // joint's tilt and model error (about 1 deg), not a heading error the fusion does not
          // flag: the independent check's hand, fused within 1.0-1.2 deg of the truth, was solved
          // 3.0-4.6 deg off at s = 0.07-0.09. Scaling 1 - lambda by s2 / (s2 + s0^2) bounds the
          // gain (about 2 at s0 = 0.05) and leaves the weight alone where the joint sees the
          // heading well.
          k = -(1.0 - jc.heading_weight) *
              (s2 / (s2 + params_.heading_observability_min * params_.heading_observability_min));
        }
        for (int it = 0; it < params_.iterations; ++it) {
          if (joint.dof_count == 1) {
            // e = 2 vec(R(a0, t0)^-1 Q) (shorter rotation), only as a0 . e and g . e: with
            // R^-1 = (c, -s a0), vec = c v - s w a0 - s a0 x v for Q = (w, v), so
            // a0 . vec = c a0 . v - s w and g . vec = c g . v - s w g . a0 - s v . (g x a0).
            const Half &h0 = h[0];
            const Eigen::Vector3d &v = q_parent_from_child.vec();
            const double qw = q_parent_from_child.w();
            const double av = a0.dot(v);
            const double ga = g.dot(a0);
            const double sign = h0.c * qw + h0.s * av < 0.0 ? -2.0 : 2.0;
            const double ae = sign * (h0.c * av - h0.s * qw);
            const double ge = sign * (h0.c * g.dot(v) - h0.s * qw * ga - h0.s * v.dot(g.cross(a0)));
            const double hess = 1.0 + k * ga * ga;
            if (!(hess > 1e-12)) break;
            const double d = (ae + k * ga * ge) / hess;
            h[0] = turned(h[0], d);
            if (std::fabs(d) < 1e-12) break;
          } else {
            // J = R(a0, t0) R(a1, t1) with a0 . a1 = 0: (c0 c1, c0 s1 a1 + s0 c1 a0 + s0 s1 n),
            // n = a0 x a1; b1 = a1, b0 = R(a1, -t1) a0 = cos t1 a0 + sin t1 n.
            const Eigen::Vector3d &a1 = joint.axis[1];
            const Eigen::Vector3d &n = jc.axis_cross;
            const Half &h0 = h[0];
            const Half &h1 = h[1];
            const Eigen::Quaterniond J = two_axis_quat(a0, a1, n, h0, h1);
            const Eigen::Vector3d e = chordal_error(J.conjugate() * q_parent_from_child);
            const Eigen::Vector3d b0 = (h1.c * h1.c - h1.s * h1.s) * a0 + (2.0 * h1.c * h1.s) * n;
            const double gb0 = g.dot(b0);
            const double gb1 = g.dot(a1);
            const double ge = g.dot(e);
            const double h00 = 1.0 + k * gb0 * gb0;
            const double h11 = 1.0 + k * gb1 * gb1;
            const double h01 = k * gb0 * gb1;
            const double det = h00 * h11 - h01 * h01;
            if (!(det > 1e-12 * (h00 * h11 + 1e-30))) break;
            const double r0 = b0.dot(e) + k * gb0 * ge;
            const double r1 = a1.dot(e) + k * gb1 * ge;
            const double inv_det = 1.0 / det;
            const double d0 = (h11 * r0 - h01 * r1) * inv_det;
            const double d1 = (h00 * r1 - h01 * r0) * inv_det;
            h[0] = turned(h[0], d0);
            h[1] = turned(h[1], d1);
            if (std::fabs(d0) + std::fabs(d1) < 1e-12) break;
          }
        }
      }
      // The angles themselves are taken after the loop, all at once (angle_of() is a division
      // and a polynomial the chain of segments need not wait for).
      for (int kk = 0; kk < joint.dof_count; ++kk) {
        solved_half[static_cast<std::size_t>(joint.dof[static_cast<std::size_t>(kk)])] =
            h[static_cast<std::size_t>(kk)];
      }
      measured[ss] = true;
      state_.seen[ss] = true;
      out.segment_status[ss] = SegmentStatus::Measured;
      ++out.measured_segments;
    } else {
      out.segment_status[ss] = state_.seen[ss] ? SegmentStatus::Held : SegmentStatus::Unavailable;
      for (int k = 0; k < joint.dof_count; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        theta[kk] = state_.q_last[joint.dof[kk]];
      }
      if (is_finger_distal(seg)) {
        // DIP from PIP (the intermediate's joint, solved just before): the flexor coupling.
        const SegmentInfo &inter = model_.segment(static_cast<Segment>(joint.parent));
        const auto inter_s = static_cast<std::size_t>(joint.parent);
        const double pip = measured[inter_s]
                               ? angle_of(solved_half[static_cast<std::size_t>(inter.dof[0])])
                               : state_.q_last[inter.dof[0]];
        theta[0] = params_.dip_from_pip_ratio * pip;
        out.segment_status[ss] = SegmentStatus::Coupled;
      }
      for (int k = 0; k < joint.dof_count; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        h[kk] = half_of_angle(theta[kk]);
      }
    }

    // Step 4: the unclamped solved orientation for the children (eq. 24's rotation part:
    // F_s = F_parent R(a0, t0) R(a1, t1) ..., as forward_kinematics() does); then the limits,
    // and with LimitMode::Clamp the reported orientation R_s = R_parent J_s(clamp(theta)). Both
    // chains are one until the first clamp at or above the segment (moved): only from there is
    // the reported one formed on its own. The DOF axes and the positions are taken after the
    // chain, from the reported orientations.
    const bool parent_moved = has_parent && moved[ps];
    const Eigen::Quaterniond q_body_from_parent =
        parent_moved ? pose.q_body_from_segment[ps] : q_body_from_parent_free;
    std::array<Half, kMaxJointDofs> h_out = h;  // the reported pairs: clamped or as solved
    bool diverged = parent_moved;
    for (int k = 0; k < joint.dof_count; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      const Dof dof = joint.dof[kk];
      const auto dd = static_cast<std::size_t>(dof);
      const JointLimit &l = model_.limits()[dof];
      // A measured angle is compared with its limits on its half-angle sine (monotonic in the
      // angle on [-pi, pi]), and taken after the loop; a held one is at hand.
      const double v = theta[kk];
      const bool below = measured[ss] ? h[kk].s < jc.below_if_half_sin_under[kk] : v < l.lower_rad;
      const bool beyond =
          below || (measured[ss] ? h[kk].s > jc.above_if_half_sin_over[kk] : v > l.upper_rad);
      out.dof_beyond_limit[dd] = beyond;
      out.dof_at_limit[dd] = clamp && beyond;
      out.dof_valid[dd] = measured[ss] && (!has_parent || measured[ps]);
      if (clamp && beyond) {
        out.q[dof] = below ? l.lower_rad : l.upper_rad;
        diverged = true;
        h_out[kk] = below ? Half{jc.lower_half_cos[kk], jc.lower_half_sin[kk]}
                          : Half{jc.upper_half_cos[kk], jc.upper_half_sin[kk]};
      } else {
        out.q[dof] = v;
      }
    }
    // J_s(theta) of the pairs (a hinge's R(a, t), the two axes' product written out, the
    // shoulder's three in turn), composed with the parent: the unclamped chain, and the reported
    // one where it diverged.
    Eigen::Quaterniond q_acc;
    Eigen::Quaterniond q_out;
    if (joint.dof_count == 1) {
      q_acc = times_axis(q_body_from_parent_free, joint.axis[0], h[0]);
      if (diverged) q_out = times_axis(q_body_from_parent, joint.axis[0], h_out[0]);
    } else if (joint.dof_count == 2) {
      q_acc = q_body_from_parent_free *
              two_axis_quat(joint.axis[0], joint.axis[1], jc.axis_cross, h[0], h[1]);
      if (diverged) {
        q_out = q_body_from_parent *
                two_axis_quat(joint.axis[0], joint.axis[1], jc.axis_cross, h_out[0], h_out[1]);
      }
    } else {
      q_acc = q_body_from_parent_free;
      q_out = q_body_from_parent;
      for (int k = 0; k < joint.dof_count; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        q_acc = times_axis(q_acc, joint.axis[kk], h[kk]);
        if (diverged) q_out = times_axis(q_out, joint.axis[kk], h_out[kk]);
      }
      // The middle axis of the shoulder, after its first turn (the first and the last are
      // taken after the chain).
      const Eigen::Quaterniond q_first = times_axis(q_body_from_parent, joint.axis[0], h_out[0]);
      pose.dof_axis_body[static_cast<std::size_t>(joint.dof[1])] = rotate(q_first, joint.axis[1]);
    }
    renormalize(q_acc);
    q_body_from_segment_free[ss] = q_acc;
    moved[ss] = diverged;
    if (diverged) {
      renormalize(q_out);
      pose.q_body_from_segment[ss] = q_out;
    } else {
      pose.q_body_from_segment[ss] = q_acc;
    }
    chain_measured[ss] = measured[ss] && (!has_parent || chain_measured[ps]);
    if (measured[ss]) {
      double &offset = state_.heading_offset_rad[ss];
      if (distrusted) {
        // The heading part of what the constraints removed: the vertical component of the
        // rotation vector from the corrected measured to the unclamped solved orientation, in
        // BODY. Never the clamped one: a clamp's residual cannot be removed by any heading, and
        // this integrator would wind up on it (tests/skeleton/limits_test.cpp).
        // Scaled by the observability w: a heading the joint could have turned into its angles
        // (the elbow's flexion about a vertical axis) says little about the unit's heading error;
        // integrating it in full let the offset walk 5 deg in 0.5 s from a good forearm heading
        // (independent check, case (d)).
        // Only w and y of e = q_acc * corrected^-1 are needed.
        const Eigen::Quaterniond &a = q_acc;
        const Eigen::Quaterniond &b = q_body_from_segment_corrected;
        const double e_w = a.w() * b.w() + a.vec().dot(b.vec());
        const double e_y = -a.w() * b.y() + a.y() * b.w() - (a.z() * b.x() - a.x() * b.z());
        const double heading_error = distrusted_observability[ss] * (e_w < 0.0 ? -2.0 : 2.0) * e_y;
        offset += track_gain * heading_error;
        if (offset > kPi) offset -= 2.0 * kPi;
        if (offset < -kPi) offset += 2.0 * kPi;
      } else if (offset != 0.0) {
        offset *= 1.0 - release_gain;
        if (std::fabs(offset) < 1e-9) offset = 0.0;
      }
    }
  }

  // The measured angles (step 3's pairs), now that nothing waits for them: the unclamped ones carry
  // to the next frame, the reported ones are those within the limits (the clamped ones are set).
  for (int s = 0; s < kSegmentCount; ++s) {
    const auto ss = static_cast<std::size_t>(s);
    if (!measured[ss]) continue;
    const SegmentInfo &joint = model_.segment(static_cast<Segment>(s));
    for (int k = 0; k < joint.dof_count; ++k) {
      const Dof dof = joint.dof[static_cast<std::size_t>(k)];
      const auto dd = static_cast<std::size_t>(dof);
      const double v = angle_of(solved_half[dd]);
      state_.q_last[dof] = v;
      if (out.dof_at_limit[dd]) continue;
      const JointLimit &l = model_.limits()[dof];
      // Within its limit by the half-angle test; clamp()'s rounding guard keeps it so exactly.
      out.q[dof] = clamp ? std::clamp(v, l.lower_rad, l.upper_rad) : v;
    }
  }

  // Eq. (24)'s translation part and eq. (25), from the reported orientations as rotation
  // matrices (one per segment, nine products per vector after it, where a quaternion rotation
  // takes two cross products): each joint centre in BODY, each DOF's axis (the first of a joint
  // turned by the parent, the last by the segment itself, which turns about it), and every
  // reported joint (what forward_kinematics(out.q) gives).
  std::array<Eigen::Matrix3d, kSegmentCount> r_body_from_segment;
  for (int s = 0; s < kSegmentCount; ++s) {
    const auto ss = static_cast<std::size_t>(s);
    const SegmentInfo &joint = model_.segment(static_cast<Segment>(s));
    r_body_from_segment[ss] = pose.q_body_from_segment[ss].toRotationMatrix();
    const auto first = static_cast<std::size_t>(joint.dof[0]);
    const auto last =
        static_cast<std::size_t>(joint.dof[static_cast<std::size_t>(joint.dof_count - 1)]);
    if (joint.parent >= 0) {
      const auto ps = static_cast<std::size_t>(joint.parent);
      pose.p_body_segment_m[ss] =
          pose.p_body_segment_m[ps] + r_body_from_segment[ps] * joint.p_parent_joint_m;
      pose.dof_axis_body[first] = r_body_from_segment[ps] * joint.axis[0];
    } else {
      pose.p_body_segment_m[ss] = joint.p_parent_joint_m;
      pose.dof_axis_body[first] = joint.axis[0];
    }
    if (joint.dof_count > 1) {
      pose.dof_axis_body[last] =
          r_body_from_segment[ss] * joint.axis[static_cast<std::size_t>(joint.dof_count - 1)];
    }
  }
  for (int j = 0; j < kJointCount; ++j) {
    const auto jj = static_cast<std::size_t>(j);
    const JointSite &site = model_.joint(static_cast<Joint>(j));
    const auto s = static_cast<std::size_t>(site.segment);
    pose.q_body_from_joint[jj] = pose.q_body_from_segment[s];
    pose.p_body_joint_m[jj] =
        site_at_origin_[jj] ? pose.p_body_segment_m[s]
                            : Eigen::Vector3d(pose.p_body_segment_m[s] +
                                              r_body_from_segment[s] * site.p_segment_joint_m);
    pose.joint_radius_m[jj] = site.radius_m;
    out.joint_valid[jj] = chain_measured[s];
  }
}

}  // namespace gk::skeleton
