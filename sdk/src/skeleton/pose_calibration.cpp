// SPDX-License-Identifier: Apache-2.0
#include "skeleton/pose_calibration.hpp"

#include <fmt/format.h>

#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace gk::skeleton {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

double rotation_angle(const Eigen::Quaterniond &q) {
  return 2.0 * std::atan2(q.vec().norm(), std::fabs(q.w()));
}

// Axis (unit) and angle in [0, pi] of a rotation; the axis is arbitrary for the identity.
void axis_angle(const Eigen::Quaterniond &q_in, Eigen::Vector3d &axis, double &angle) {
  Eigen::Quaterniond q = q_in;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  angle = 2.0 * std::atan2(s, q.w());
  axis = s > 1e-12 ? Eigen::Vector3d(q.vec() / s) : Eigen::Vector3d::UnitX();
}

bool finite_unit(const Eigen::Quaterniond &q) {
  const double n = q.norm();
  return std::isfinite(n) && std::fabs(n - 1.0) < 1e-3;
}

std::string_view side_label(Side side) { return side == Side::Left ? "left side" : "right side"; }

// The arm units sit far from the hand, where a magnet or tool in the hand does not reach: the
// body frame's heading and the order of the holds come from them.
bool is_arm_unit(std::size_t s) {
  return s == static_cast<std::size_t>(Segment::UpperArm) ||
         s == static_cast<std::size_t>(Segment::Forearm);
}

// Rotation b = R a that best maps two unit vectors a1, a2 onto b1, b2 (Wahba, equal weights).
Eigen::Quaterniond wahba_two(const Eigen::Vector3d &a1, const Eigen::Vector3d &b1,
                             const Eigen::Vector3d &a2, const Eigen::Vector3d &b2) {
  const Eigen::Matrix3d B = b1 * a1.transpose() + b2 * a2.transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(B, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return Eigen::Quaterniond(svd.matrixU() * D * svd.matrixV().transpose()).normalized();
}

}  // namespace

std::optional<std::string> validate(const PoseCalibrationParams &p) {
  struct Field {
    const char *name;
    double value;
    double min;
    double max;
  };
  const double pi = std::numbers::pi;
  const std::array<Field, 8> fields = {{
      {"still_gyro_rad_s", p.still_gyro_rad_s, 1e-4, 1.0},
      {"max_hold_spread_rad", p.max_hold_spread_rad, 1e-4, pi / 4.0},
      {"min_hold_s", p.min_hold_s, 0.2, 30.0},
      {"average_s", p.average_s, 0.05, 3.0},
      {"end_margin_s", p.end_margin_s, 0.0, 1.0},
      {"turn_tolerance_rad", p.turn_tolerance_rad, 1e-3, pi / 2.0},
      {"max_residual_rad", p.max_residual_rad, 1e-3, pi / 2.0},
      {"max_residual_uncalibrated_rad", p.max_residual_uncalibrated_rad, 1e-3, pi / 2.0},
  }};
  for (const Field &f : fields) {
    if (!std::isfinite(f.value) || f.value < f.min || f.value > f.max) {
      return fmt::format("pose calibration parameter {} must be within [{}, {}], got {}", f.name,
                         f.min, f.max, f.value);
    }
  }
  if (!p.world_up.allFinite() || p.world_up.norm() < 1e-6) {
    return "pose calibration parameter world_up must be a finite non-zero vector";
  }
  if (!p.required_sides[0] && !p.required_sides[1]) {
    return "pose calibration parameter required_sides must name at least one side";
  }
  return std::nullopt;
}

PoseCalibration::PoseCalibration(const PoseCalibrationParams &params) : params_(params) {
  if (auto error = validate(params)) throw std::invalid_argument(*error);
  params_.world_up.normalize();
  // Chunks of the averaging ring: the averaging window plus its margin must fit in the ring.
  chunk_s_ = std::max(0.05, (params_.average_s + params_.end_margin_s) / (kMaxChunks - 4));
  for (int side = 0; side < 2; ++side) {
    const auto sd = static_cast<std::size_t>(side);
    models_[sd] = Model::build(static_cast<Side>(side));
    Data n_data;
    Data f_data;
    forward_kinematics(models_[sd], JointAngles::n_pose(), n_data);
    forward_kinematics(models_[sd], JointAngles::forward_pose(), f_data);
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      q_body_from_segment_n_[sd][s] = n_data.q_body_from_segment[s];
      q_body_from_segment_f_[sd][s] = f_data.q_body_from_segment[s];
      axis_angle(n_data.q_body_from_segment[s] * f_data.q_body_from_segment[s].conjugate(),
                 turn_axis_body_[sd][s], turn_angle_rad_[sd][s]);
      const Eigen::Vector3d up_n =
          n_data.q_body_from_segment[s].conjugate() * Eigen::Vector3d::UnitY();
      const Eigen::Vector3d up_f =
          f_data.q_body_from_segment[s].conjugate() * Eigen::Vector3d::UnitY();
      up_angle_rad_[sd][s] = std::acos(std::clamp(up_n.dot(up_f), -1.0, 1.0));
    }
  }
  reset();
}

void PoseCalibration::reset() {
  for (SideState &st : sides_) {
    st.stage = PoseCalibrationStage::WaitingForNPose;
    st.frames = 0;
    st.run.active = false;
    st.have_candidate = false;
    st.longest_break = Break{};
    st.stillest = Break{};
    st.last = PoseCalibrationStatus{};
    st.holds = 0;
    st.last_rejection = {};
  }
}

PoseCalibrationStatus PoseCalibration::status(Side side) const {
  const SideState &st = sides_[static_cast<std::size_t>(side)];
  PoseCalibrationStatus s = st.last;
  s.stage = st.stage;
  s.frames = st.frames;
  s.still_s = st.run.active ? st.run.t_last_s - st.run.t_begin_s : 0.0;
  if (!st.run.active) {
    s.spread_unit = -1;
    s.spread_rad = 0.0;
  }
  return s;
}

void PoseCalibration::add_frame(
    Side side, double t_s, const std::array<Eigen::Quaterniond, kSegmentCount> &q_world_from_imu,
    const std::array<Eigen::Vector3d, kSegmentCount> &gyro_rad_s,
    const std::array<Eigen::Vector3d, kSegmentCount> *accel_m_s2,
    const std::array<bool, kSegmentCount> &valid, std::uint32_t uncalibrated_mask) {
  SideState &st = sides_[static_cast<std::size_t>(side)];
  if (st.stage == PoseCalibrationStage::Done || !std::isfinite(t_s)) return;
  ++st.frames;
  Run &r = st.run;

  std::array<bool, kSegmentCount> use{};
  double max_rate = 0.0;
  int max_unit = -1;
  int valid_units = 0;
  int moving_units = 0;
  for (int s = 0; s < kSegmentCount; ++s) {
    const auto ss = static_cast<std::size_t>(s);
    use[ss] = valid[ss] && finite_unit(q_world_from_imu[ss]) && gyro_rad_s[ss].allFinite();
    if (!use[ss]) continue;
    ++valid_units;
    const double rate = gyro_rad_s[ss].norm();
    if (rate >= params_.still_gyro_rad_s) ++moving_units;
    if (rate > max_rate || max_unit < 0) {
      max_rate = rate;
      max_unit = s;
    }
  }
  const bool any = valid_units > 0;
  const bool still = any && max_rate < params_.still_gyro_rad_s;
  st.last.valid_units = valid_units;
  st.last.fastest_unit = max_unit;
  st.last.fastest_rate_rad_s = max_rate;
  st.last.moving_units = moving_units;
  if (any && (!st.stillest.any || max_rate < st.stillest.rate_rad_s)) {
    st.stillest.any = true;
    st.stillest.t_s = t_s;
    st.stillest.unit = max_unit;
    st.stillest.rate_rad_s = max_rate;
  }
  if (!still) {
    if (r.active) {
      Break b;
      b.any = true;
      b.t_s = t_s;
      b.unit = max_unit;
      b.rate_rad_s = max_rate;
      b.still_s = r.t_last_s - r.t_begin_s;
      if (b.still_s < params_.min_hold_s && b.still_s > st.longest_break.still_s) {
        st.longest_break = b;
      }
      end_run(st, side);
    }
    return;
  }

  // A slow drift ends the hold too: every unit's own turn since the hold began (its gyro
  // integrated, eq. 13) must stay small. Not the fused orientation's change: that includes the
  // filter's settling after a move, which is no motion of the unit (but is all there is for
  // frames without samples).
  if (r.active) {
    const double dt_s = std::clamp(t_s - r.t_last_s, 0.0, 0.1);
    double worst = 0.0;
    int worst_unit = -1;
    for (int s = 0; s < kSegmentCount; ++s) {
      const auto ss = static_cast<std::size_t>(s);
      if (!use[ss] || !r.have_ref[ss]) continue;
      // Without samples (no accelerometer given, or compact mode's zeros) the rates are not
      // measured either: the fused orientation's change is then all there is.
      const bool sampled =
          accel_m_s2 != nullptr && (*accel_m_s2)[ss].allFinite() && (*accel_m_s2)[ss].norm() > 1.0;
      double a = 0.0;
      if (sampled) {
        const Eigen::Vector3d half = 0.5 * dt_s * gyro_rad_s[ss];
        r.q_turn[ss] =
            (r.q_turn[ss] * Eigen::Quaterniond(1.0, half.x(), half.y(), half.z())).normalized();
        a = rotation_angle(r.q_turn[ss]);
      } else {
        a = rotation_angle(r.q_ref[ss].conjugate() * q_world_from_imu[ss]);
      }
      if (a > worst) {
        worst = a;
        worst_unit = s;
      }
      if (a > params_.max_hold_spread_rad) {
        Break b;
        b.any = true;
        b.t_s = t_s;
        b.unit = s;
        b.spread_rad = a;
        b.still_s = r.t_last_s - r.t_begin_s;
        if (b.still_s < params_.min_hold_s && b.still_s > st.longest_break.still_s) {
          st.longest_break = b;
        }
        end_run(st, side);
        if (st.stage == PoseCalibrationStage::Done) return;
        worst_unit = -1;
        worst = 0.0;
        break;
      }
      r.spread_rad[ss] = std::max(r.spread_rad[ss], a);
    }
    st.last.spread_unit = worst_unit;
    st.last.spread_rad = worst;
  }
  if (!r.active) {
    r.active = true;
    r.t_begin_s = t_s;
    r.have_ref.fill(false);
    r.spread_rad.fill(0.0);
    r.chunk_head = 0;
    r.chunk_count = 0;
    r.current = Chunk{};
    r.current.t_begin_s = t_s;
  }
  r.t_last_s = t_s;
  Chunk &c = r.current;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    if (!use[s]) continue;
    if (!r.have_ref[s]) {
      r.q_ref[s] = q_world_from_imu[s];
      r.q_turn[s] = Eigen::Quaterniond::Identity();
      r.have_ref[s] = true;
    }
    Eigen::Vector4d q(q_world_from_imu[s].w(), q_world_from_imu[s].x(), q_world_from_imu[s].y(),
                      q_world_from_imu[s].z());
    if (q_world_from_imu[s].dot(r.q_ref[s]) < 0.0) q = -q;  // one hemisphere for the mean
    if (c.count[s] == 0) c.q_sum[s].setZero();
    c.q_sum[s] += q;
    ++c.count[s];
    if (accel_m_s2 != nullptr && params_.up_from_accelerometer) {
      const Eigen::Vector3d &a = (*accel_m_s2)[s];
      if (a.allFinite() && a.norm() > 1.0) {
        if (c.accel_count[s] == 0) c.accel_sum[s].setZero();
        c.accel_sum[s] += a;
        ++c.accel_count[s];
      }
    }
  }
  c.uncalibrated |= uncalibrated_mask;
  if (t_s - c.t_begin_s >= chunk_s_) {
    c.t_end_s = t_s;
    r.chunks[static_cast<std::size_t>(r.chunk_head)] = c;
    r.chunk_head = (r.chunk_head + 1) % kMaxChunks;
    r.chunk_count = std::min(r.chunk_count + 1, kMaxChunks);
    c = Chunk{};
    c.t_begin_s = t_s;  // the next frame's time is unknown; the chunk ends by its own frames
  }
}

bool PoseCalibration::close_hold(const Run &r, Hold &hold) const {
  hold.t_begin_s = r.t_begin_s;
  hold.t_end_s = r.t_last_s;
  hold.spread_rad = r.spread_rad;
  hold.uncalibrated = 0;
  const double window_end = r.t_last_s - params_.end_margin_s;
  const double window_begin = std::max(window_end - params_.average_s, r.t_begin_s);
  std::array<Eigen::Vector4d, kSegmentCount> sum{};
  std::array<int, kSegmentCount> count{};
  std::array<Eigen::Vector3d, kSegmentCount> accel_sum{};
  std::array<int, kSegmentCount> accel_count{};
  for (auto &v : sum) v.setZero();
  for (auto &v : accel_sum) v.setZero();
  int used = 0;
  for (int pass = 0; pass < 2 && used == 0; ++pass) {
    for (int k = 0; k < r.chunk_count; ++k) {
      const auto idx =
          static_cast<std::size_t>((r.chunk_head - 1 - k + 2 * kMaxChunks) % kMaxChunks);
      const Chunk &c = r.chunks[idx];
      // First pass: the averaging window only; second (a hold shorter than the ring's margin):
      // every chunk.
      if (pass == 0 && (c.t_end_s > window_end || c.t_begin_s < window_begin)) continue;
      ++used;
      hold.uncalibrated |= c.uncalibrated;
      for (std::size_t s = 0; s < kSegmentCount; ++s) {
        if (c.accel_count[s] > 0) {
          accel_sum[s] += c.accel_sum[s];
          accel_count[s] += c.accel_count[s];
        }
        if (c.count[s] == 0) continue;
        sum[s] += c.q_sum[s];
        count[s] += c.count[s];
      }
    }
  }
  const int most = *std::max_element(count.begin(), count.end());
  bool any = false;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    hold.valid[s] = most > 0 && 2 * count[s] >= most && sum[s].norm() > 1e-9;
    hold.have_up[s] = hold.valid[s] && 2 * accel_count[s] >= count[s] && accel_sum[s].norm() > 1e-9;
    hold.up_imu[s] =
        hold.have_up[s] ? Eigen::Vector3d(accel_sum[s].normalized()) : Eigen::Vector3d::UnitZ();
    if (hold.valid[s]) {
      const Eigen::Vector4d m = sum[s].normalized();
      hold.q_world_from_imu[s] = Eigen::Quaterniond(m[0], m[1], m[2], m[3]);
      any = true;
    } else {
      hold.q_world_from_imu[s] = Eigen::Quaterniond::Identity();
    }
  }
  return any;
}

bool PoseCalibration::is_n_to_forward(const Hold &n, const Hold &f, Side side,
                                      std::string_view &why) const {
  const auto sd = static_cast<std::size_t>(side);
  int units = 0;
  int turned_right = 0;
  double up_agreement = 0.0;
  double up_agreement_all = 0.0;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    if (!n.valid[s] || !f.valid[s]) continue;
    ++units;
    // Magnetometer-free check: the angle between the unit's up directions in the two holds must
    // be the angle between the segment's up directions in the two poses.
    const Eigen::Vector3d up_n = n.up(s, params_.world_up);
    const Eigen::Vector3d up_f = f.up(s, params_.world_up);
    const double measured = std::acos(std::clamp(up_n.dot(up_f), -1.0, 1.0));
    if (std::fabs(measured - up_angle_rad_[sd][s]) < params_.turn_tolerance_rad) ++turned_right;
    // Order: q_world_from_body maps body +Y onto up, so the turn axis keeps its up component.
    Eigen::Vector3d axis;
    double angle = 0.0;
    axis_angle(n.q_world_from_imu[s] * f.q_world_from_imu[s].conjugate(), axis, angle);
    const double agreement = params_.world_up.dot(axis) * turn_axis_body_[sd][s].y();
    up_agreement_all += agreement;
    if (is_arm_unit(s)) up_agreement += agreement;
  }
  if (units == 0) {
    why = "no unit was valid in both holds";
    return false;
  }
  if (2 * turned_right < units) {
    why = "the turn between the two holds is not the one from the N-pose to the forward pose";
    return false;
  }
  if ((up_agreement != 0.0 ? up_agreement : up_agreement_all) <= 0.0) {
    why = "the holds came in the wrong order (forward pose first)";
    return false;
  }
  return true;
}

void PoseCalibration::end_run(SideState &st, Side side) const {
  Run &r = st.run;
  r.active = false;
  if (r.t_last_s - r.t_begin_s < params_.min_hold_s) return;
  Hold h;
  if (!close_hold(r, h)) return;
  ++st.holds;
  std::string_view why;
  if (st.have_candidate && is_n_to_forward(st.candidate, h, side, why)) {
    st.n_pose = st.candidate;
    st.forward = h;
    st.stage = PoseCalibrationStage::Done;
    return;
  }
  if (st.have_candidate) st.last_rejection = why;
  st.candidate = h;
  st.have_candidate = true;
  st.stage = PoseCalibrationStage::WaitingForForwardPose;
}

PoseCalibrationResult PoseCalibration::finish() const {
  PoseCalibrationResult result;
  std::array<SideState, 2> sides = sides_;
  // A hold still running when the data ends counts (the user may still be in the forward pose).
  for (int side = 0; side < 2; ++side) {
    SideState &st = sides[static_cast<std::size_t>(side)];
    if (st.stage != PoseCalibrationStage::Done && st.run.active)
      end_run(st, static_cast<Side>(side));
  }

  std::vector<std::string> problems;
  // Body frame: +Y = up, heading from the turn axes of every unit of both sides.
  const Eigen::Vector3d &up = params_.world_up;
  const Eigen::Quaterniond q0 =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitY(), up).normalized();
  double sum_cross = 0.0;
  double sum_dot = 0.0;
  bool any_side = false;
  for (int pass = 0; pass < 2 && std::hypot(sum_cross, sum_dot) <= 1e-9; ++pass)
    for (int side = 0; side < 2; ++side) {
      const auto sd = static_cast<std::size_t>(side);
      const SideState &st = sides[sd];
      if (st.stage != PoseCalibrationStage::Done) continue;
      any_side = true;
      for (std::size_t s = 0; s < kSegmentCount; ++s) {
        if (!st.n_pose.valid[s] || !st.forward.valid[s]) continue;
        if (pass == 0 && !is_arm_unit(s)) continue;  // pass 1: no arm unit, use every unit
        Eigen::Vector3d axis_world;
        double angle = 0.0;
        axis_angle(st.n_pose.q_world_from_imu[s] * st.forward.q_world_from_imu[s].conjugate(),
                   axis_world, angle);
        if (std::fabs(angle - turn_angle_rad_[sd][s]) >= params_.turn_tolerance_rad) continue;
        const Eigen::Vector3d model_axis = q0 * turn_axis_body_[sd][s];
        const Eigen::Vector3d v = axis_world - up * up.dot(axis_world);
        const Eigen::Vector3d w = model_axis - up * up.dot(model_axis);
        sum_cross += up.dot(w.cross(v));
        sum_dot += w.dot(v);
      }
    }
  if (any_side && std::hypot(sum_cross, sum_dot) > 1e-9) {
    const double psi = std::atan2(sum_cross, sum_dot);
    result.q_world_from_body = (Eigen::Quaterniond(Eigen::AngleAxisd(psi, up)) * q0).normalized();
    const Eigen::Vector3d forward = result.q_world_from_body * Eigen::Vector3d(0.0, 0.0, -1.0);
    result.heading_rad = std::atan2(forward.x(), forward.y());
  } else {
    any_side = false;
  }

  for (int side = 0; side < 2; ++side) {
    const auto sd = static_cast<std::size_t>(side);
    const Side sid = static_cast<Side>(side);
    const SideState &st = sides[sd];
    SidePoseCalibration &out = result.sides[sd];
    out.calibration.q_world_from_body = result.q_world_from_body;
    out.calibration.q_segment_from_imu.fill(Eigen::Quaterniond::Identity());
    out.calibration.unit_calibrated.fill(false);
    std::vector<std::string> side_problems;
    if (st.stage != PoseCalibrationStage::Done || !any_side) {
      out.found = false;
      if (st.frames == 0) {
        out.message = fmt::format("{}: no frames were received", side_label(sid));
      } else if (st.stage == PoseCalibrationStage::WaitingForNPose) {
        std::string detail = "no still interval at all";
        if (st.stillest.any && st.stillest.unit >= 0) {
          detail = fmt::format(
              "never still: at the stillest moment (t = {:.2f} s) unit {} turned at {:.1f} deg/s, "
              "still is below {:.1f} deg/s",
              st.stillest.t_s, segment_name(static_cast<Segment>(st.stillest.unit)),
              st.stillest.rate_rad_s * kRadToDeg, params_.still_gyro_rad_s * kRadToDeg);
        } else if (!st.stillest.any) {
          detail = "no unit ever had a fused orientation";
        }
        const Break &b = st.longest_break;
        if (b.any && b.unit >= 0) {
          const auto unit = segment_name(static_cast<Segment>(b.unit));
          detail = b.spread_rad > 0.0
                       ? fmt::format(
                             "the longest ({:.2f} s) ended at t = {:.2f} s when unit {} "
                             "had turned {:.1f} deg since the hold began",
                             b.still_s, b.t_s, unit, b.spread_rad * kRadToDeg)
                       : fmt::format(
                             "the longest ({:.2f} s) ended at t = {:.2f} s when unit {} "
                             "moved at {:.1f} deg/s",
                             b.still_s, b.t_s, unit, b.rate_rad_s * kRadToDeg);
        }
        out.message =
            fmt::format("{}: no N-pose found: no still hold of at least {:.1f} s ({} frames; {})",
                        side_label(sid), params_.min_hold_s, st.frames, detail);
      } else {
        out.message = fmt::format(
            "{}: a hold was found (t = {:.2f}-{:.2f} s) but no forward pose after it{}{}",
            side_label(sid), st.candidate.t_begin_s, st.candidate.t_end_s,
            st.last_rejection.empty() ? "" : ": ", st.last_rejection);
        const Break &b = st.longest_break;
        if (b.any && b.unit >= 0 && b.t_s > st.candidate.t_end_s) {
          out.message += b.spread_rad > 0.0
                             ? fmt::format(
                                   "; the longest later still interval ({:.2f} s) ended at "
                                   "t = {:.2f} s when unit {} had turned {:.1f} deg",
                                   b.still_s, b.t_s, segment_name(static_cast<Segment>(b.unit)),
                                   b.spread_rad * kRadToDeg)
                             : fmt::format(
                                   "; the longest later still interval ({:.2f} s) ended at "
                                   "t = {:.2f} s when unit {} moved at {:.1f} deg/s",
                                   b.still_s, b.t_s, segment_name(static_cast<Segment>(b.unit)),
                                   b.rate_rad_s * kRadToDeg);
        }
      }
      if (params_.required_sides[sd]) problems.push_back(out.message);
      continue;
    }
    out.found = true;
    out.n_pose_begin_s = st.n_pose.t_begin_s;
    out.n_pose_end_s = st.n_pose.t_end_s;
    out.forward_begin_s = st.forward.t_begin_s;
    out.forward_end_s = st.forward.t_end_s;
    for (int s = 0; s < kSegmentCount; ++s) {
      const auto ss = static_cast<std::size_t>(s);
      const auto unit = segment_name(static_cast<Segment>(s));
      UnitPoseQuality &qual = out.units[ss];
      qual.n_pose_spread_rad = st.n_pose.spread_rad[ss];
      qual.forward_spread_rad = st.forward.spread_rad[ss];
      if (!st.n_pose.valid[ss] && !st.forward.valid[ss]) {
        // Silent through both holds (unplugged, broken): the unit stays uncalibrated and its
        // segment is never measured (the solver holds or couples its angles); the rest of the
        // side is calibrated. Refusing here would leave a user with one dead unit no hand at all.
        qual.missing = true;
        continue;
      }
      if (!st.n_pose.valid[ss] || !st.forward.valid[ss]) {
        side_problems.push_back(fmt::format("{}, unit {}: no valid orientation during the {} hold",
                                            side_label(sid), unit,
                                            st.n_pose.valid[ss] ? "forward-pose" : "N-pose"));
        continue;
      }
      // Mounting from the two up directions alone (the accelerometer's mean in each hold, or the
      // fused tilt; no magnetometer): up in the unit's frame in each hold maps onto up in the
      // segment frame in that pose. Two vector pairs, 90 deg apart, fix the whole rotation
      // (Wahba).
      const Eigen::Vector3d up_imu_n = st.n_pose.up(ss, up).normalized();
      const Eigen::Vector3d up_imu_f = st.forward.up(ss, up).normalized();
      const Eigen::Vector3d up_seg_n =
          q_body_from_segment_n_[sd][ss].conjugate() * Eigen::Vector3d::UnitY();
      const Eigen::Vector3d up_seg_f =
          q_body_from_segment_f_[sd][ss].conjugate() * Eigen::Vector3d::UnitY();
      const double up_angle = std::acos(std::clamp(up_imu_n.dot(up_imu_f), -1.0, 1.0));
      qual.turn_error_rad = std::fabs(up_angle - up_angle_rad_[sd][ss]);
      if (qual.turn_error_rad > params_.turn_tolerance_rad) {
        side_problems.push_back(fmt::format(
            "{}, unit {}: tilted {:.1f} deg between the N-pose and the forward pose, expected "
            "{:.1f} deg (pose not as documented, or the unit is loose)",
            side_label(sid), unit, up_angle * kRadToDeg, up_angle_rad_[sd][ss] * kRadToDeg));
        continue;
      }
      const Eigen::Quaterniond m_up = wahba_two(up_imu_n, up_seg_n, up_imu_f, up_seg_f);
      // The full orientations give the mounting too (through the heading): their disagreement
      // with the gravity solution is the quality figure; it grows with magnetic disturbance.
      const Eigen::Quaterniond m_n =
          (result.q_world_from_body * q_body_from_segment_n_[sd][ss]).conjugate() *
          st.n_pose.q_world_from_imu[ss];
      const Eigen::Quaterniond m_f =
          (result.q_world_from_body * q_body_from_segment_f_[sd][ss]).conjugate() *
          st.forward.q_world_from_imu[ss];
      qual.residual_rad =
          std::max(rotation_angle(m_up.conjugate() * m_n), rotation_angle(m_up.conjugate() * m_f));
      qual.heading_residual_rad = qual.residual_rad;
      qual.residual_rad = qual.turn_error_rad;
      const bool uncalibrated =
          (((st.n_pose.uncalibrated | st.forward.uncalibrated) >> s) & 1u) != 0;
      const double max_residual =
          uncalibrated ? params_.max_residual_uncalibrated_rad : params_.max_residual_rad;
      if (qual.residual_rad > max_residual) {
        side_problems.push_back(fmt::format(
            "{}, unit {}: the two poses disagree by {:.1f} deg (at most {:.1f}{}): the segment "
            "was not in the documented pose, or the unit slipped",
            side_label(sid), unit, qual.residual_rad * kRadToDeg, max_residual * kRadToDeg,
            uncalibrated ? " on datasheet scales" : ""));
        continue;
      }
      qual.calibrated = true;
      out.calibration.unit_calibrated[ss] = true;
      out.calibration.q_segment_from_imu[ss] = m_up;
    }
    out.ok = side_problems.empty();
    for (std::size_t i = 0; i < side_problems.size(); ++i) {
      if (i > 0) out.message += '\n';
      out.message += side_problems[i];
    }
    if (!out.ok && params_.required_sides[sd]) problems.push_back(out.message);
  }

  result.ok = problems.empty();
  for (std::size_t i = 0; i < problems.size(); ++i) {
    if (i > 0) result.message += '\n';
    result.message += problems[i];
  }
  return result;
}

}  // namespace gk::skeleton
