// SPDX-License-Identifier: Apache-2.0
#include "skeleton/recentre.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace gk::skeleton {
namespace {

constexpr double kRadToDeg = 57.29577951308232;

/// Rotation angle of @p q, rad, in [0, pi].
double angle_of(const Eigen::Quaterniond &q) {
  return 2.0 * std::atan2(q.vec().norm(), std::fabs(q.w()));
}

bool finite_positive(double x) { return std::isfinite(x) && x > 0.0; }

}  // namespace

std::optional<std::string> validate(const RecentreParams &params) {
  if (!finite_positive(params.duration_s)) return "duration_s must be finite and positive";
  if (!finite_positive(params.max_spread_rad)) return "max_spread_rad must be finite and positive";
  if (!finite_positive(params.max_tilt_rad)) return "max_tilt_rad must be finite and positive";
  if (!finite_positive(params.max_disagreement_rad)) {
    return "max_disagreement_rad must be finite and positive";
  }
  if (!params.world_up.allFinite() || std::fabs(params.world_up.norm() - 1.0) > 1e-6) {
    return "world_up must be a unit vector";
  }
  return std::nullopt;
}

Recentre::Recentre(const std::array<const Model *, 2> &models,
                   const std::array<std::optional<SideCalibration>, 2> &calibrations,
                   const RecentreParams &params)
    : params_(params), calibrations_(calibrations) {
  if (auto why = validate(params_)) throw std::invalid_argument(*why);
  for (std::size_t sd = 0; sd < 2; ++sd) {
    sides_[sd].active = calibrations_[sd].has_value();
    if (models[sd] == nullptr) {
      if (sides_[sd].active) throw std::invalid_argument("a calibrated side needs its model");
      continue;
    }
    Data n_data;
    forward_kinematics(*models[sd], JointAngles::n_pose(), n_data);
    for (std::size_t k = 0; k < kRecentreUnits.size(); ++k) {
      q_body_from_segment_n_[sd][k] =
          n_data.q_body_from_segment[static_cast<std::size_t>(kRecentreUnits[k])];
    }
  }
}

void Recentre::add(Side side, double t_s,
                   const std::array<Eigen::Quaterniond, kSegmentCount> &q_world_from_imu,
                   const std::array<bool, kSegmentCount> &valid) {
  SideWindow &w = sides_[static_cast<std::size_t>(side)];
  if (!w.active || !std::isfinite(t_s)) return;
  if (!w.started) {
    w.started = true;
    w.t_first_s = t_s;
  } else if (t_s - w.t_first_s >= params_.duration_s) {
    return;  // the window is full
  }
  w.t_last_s = t_s;
  for (std::size_t k = 0; k < kRecentreUnits.size(); ++k) {
    const auto u = static_cast<std::size_t>(kRecentreUnits[k]);
    UnitWindow &uw = w.units[k];
    if (!valid[u]) {
      ++uw.invalid;
      continue;
    }
    const Eigen::Quaterniond q = q_world_from_imu[u].normalized();
    if (uw.count == 0) uw.q_first = q;
    Eigen::Vector4d v(q.w(), q.x(), q.y(), q.z());
    const Eigen::Vector4d first(uw.q_first.w(), uw.q_first.x(), uw.q_first.y(), uw.q_first.z());
    if (v.dot(first) < 0.0) v = -v;  // q and -q are one rotation: average on one hemisphere
    uw.q_sum += v;
    ++uw.count;
    uw.spread_rad = std::max(uw.spread_rad, angle_of(uw.q_first.conjugate() * q));
  }
}

bool Recentre::complete() const {
  bool any = false;
  for (const SideWindow &w : sides_) {
    if (!w.active) continue;
    any = true;
    // A frame period short of the full window still counts: frames are sampled, the window is
    // continuous.
    if (!w.started || w.t_last_s - w.t_first_s < 0.95 * params_.duration_s) return false;
  }
  return any;
}

RecentreResult Recentre::finish() const {
  RecentreResult result;
  const Eigen::Vector3d &up = params_.world_up;
  std::string problems;
  const auto problem = [&](std::string line) {
    if (!problems.empty()) problems += '\n';
    problems += line;
  };
  if (!sides_[0].active && !sides_[1].active) {
    result.message =
        "no pose calibration yet: re-centre turns the body frame of one, run "
        "gk_calibration_start(GK_CALIBRATION_POSE) first (docs/calibration.md)";
    return result;
  }
  // Per unit: D_i and its own angle; the sums of the closed form.
  struct Estimate {
    std::size_t side = 0;
    std::size_t k = 0;
    double angle_rad = 0.0;
  };
  std::array<Estimate, 2 * kRecentreUnits.size()> estimates{};
  std::size_t n_estimates = 0;
  double sum_sin = 0.0;
  double sum_cos = 0.0;
  for (std::size_t sd = 0; sd < 2; ++sd) {
    const SideWindow &w = sides_[sd];
    if (!w.active) continue;
    const auto side_label = side_name(static_cast<Side>(sd));
    if (!w.started) {
      problem(fmt::format("{} side: no frames", side_label));
      continue;
    }
    const SideCalibration &cal = *calibrations_[sd];
    const Eigen::Quaterniond q_world_from_body_old = cal.q_world_from_body.normalized();
    int used = 0;
    for (std::size_t k = 0; k < kRecentreUnits.size(); ++k) {
      const auto u = static_cast<std::size_t>(kRecentreUnits[k]);
      const auto unit_label = segment_name(kRecentreUnits[k]);
      const UnitWindow &uw = w.units[k];
      RecentreUnit &out = result.units[sd][k];
      out.spread_rad = uw.spread_rad;
      if (!cal.unit_calibrated[u] || uw.count == 0 || uw.invalid > 0) continue;  // not usable
      if (uw.spread_rad > params_.max_spread_rad) {
        problem(fmt::format(
            "{} side, unit {}: moved {:.1f} deg within the {:.1f} s (limit {:.1f} deg): stand "
            "still, facing forward, arms hanging",
            side_label, unit_label, uw.spread_rad * kRadToDeg, params_.duration_s,
            params_.max_spread_rad * kRadToDeg));
        continue;
      }
      const Eigen::Quaterniond q_world_from_imu =
          Eigen::Quaterniond(uw.q_sum[0], uw.q_sum[1], uw.q_sum[2], uw.q_sum[3]).normalized();
      const Eigen::Quaterniond q_world_from_segment =
          q_world_from_imu * cal.q_segment_from_imu[u].conjugate();
      const Eigen::Quaterniond &q_body_from_segment_n = q_body_from_segment_n_[sd][k];
      // The arm hangs: the segment's up (world up in segment axes) against the N-pose's (body +Y
      // in segment axes). Heading-free, so a wrong heading cannot fail it.
      const Eigen::Vector3d up_measured = q_world_from_segment.conjugate() * up;
      const Eigen::Vector3d up_model = q_body_from_segment_n.conjugate() * Eigen::Vector3d::UnitY();
      out.tilt_rad = std::acos(std::clamp(up_measured.dot(up_model), -1.0, 1.0));
      if (out.tilt_rad > params_.max_tilt_rad) {
        problem(fmt::format(
            "{} side, unit {}: {:.0f} deg from hanging (limit {:.0f} deg): let the arms hang at "
            "the sides, palms facing the thighs",
            side_label, unit_label, out.tilt_rad * kRadToDeg, params_.max_tilt_rad * kRadToDeg));
        continue;
      }
      const Eigen::Matrix3d D = (q_world_from_segment * q_body_from_segment_n.conjugate() *
                                 q_world_from_body_old.conjugate())
                                    .toRotationMatrix();
      const Eigen::Vector3d vee(D(2, 1) - D(1, 2), D(0, 2) - D(2, 0), D(1, 0) - D(0, 1));
      const double s = up.dot(vee);
      const double c = D.trace() - up.dot(D * up);
      out.heading_rad = std::atan2(s, c);
      out.used = true;
      sum_sin += s;
      sum_cos += c;
      estimates[n_estimates++] = Estimate{sd, k, out.heading_rad};
      ++used;
    }
    if (used == 0 && problems.empty()) {
      problem(fmt::format(
          "{} side: no calibrated upper arm or forearm unit with a valid orientation in the window",
          side_label));
    }
  }
  if (problems.empty() && n_estimates == 0) problem("no unit to take the heading from");
  if (!problems.empty()) {
    result.message = problems;
    return result;
  }
  const double d = std::atan2(sum_sin, sum_cos);
  for (std::size_t i = 0; i < n_estimates; ++i) {
    const double off = std::remainder(estimates[i].angle_rad - d, 2.0 * 3.14159265358979323846);
    if (std::fabs(off) > params_.max_disagreement_rad) {
      problem(fmt::format(
          "{} side, unit {}: its heading differs by {:.0f} deg from the others' (limit {:.0f} "
          "deg): a magnetic disturbance near it, or the pose is not the N-pose",
          side_name(static_cast<Side>(estimates[i].side)),
          segment_name(kRecentreUnits[estimates[i].k]), off * kRadToDeg,
          params_.max_disagreement_rad * kRadToDeg));
    }
  }
  if (!problems.empty()) {
    result.message = problems;
    return result;
  }
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(d, up));
  for (std::size_t sd = 0; sd < 2; ++sd) {
    if (!sides_[sd].active) continue;
    result.side_used[sd] = true;
    result.calibration[sd] = *calibrations_[sd];
    result.calibration[sd].q_world_from_body =
        (turn * calibrations_[sd]->q_world_from_body).normalized();
  }
  result.ok = true;
  result.correction_rad = d;
  // Facing clockwise from north: a counter-clockwise turn about up lowers it.
  result.heading_change_rad = -d;
  return result;
}

}  // namespace gk::skeleton
