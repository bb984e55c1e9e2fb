// SPDX-License-Identifier: Apache-2.0
// gk_eval_recentre: the heading error a re-centre (skeleton/recentre.hpp) leaves, on the simulated
// gloves with their default sensor errors, both sides, several seeds.
//
//   gk_eval_recentre [--seeds N] [--from DEG] [--to DEG] [--check]
//
// Per seed: (a) each glove's sensors calibrated from the `sensor_calibration` motion through the
// library's SideSensorCalibration (as the wizard, or a factory calibration, would; the
// simulator's error truth is never read); counts -> SI -> online gyro bias (eq. 9) -> one QEKF
// per unit. (b) A pose calibration from the `calibration` motion with the user facing --from
// (35 deg). (c) The same gloves (same seed: same mountings and sensor errors), the user now facing
// --to (80 deg): a re-centre from 1 s of the N-pose hold that opens the motion (2.0-3.0 s, after
// the filters settle), keeping (b)'s mountings. Scored against the simulator's q_world_from_body:
// the heading error (the turn about up between the two) and the whole angle; then every joint
// orientation (body frame) against the truth over the rest of the motion (the moves, the
// forward-pose hold), solved with the re-centred calibration, and, for comparison, with a full
// pose calibration made facing --to (both scored from the end of the forward-pose hold on).
// (d) The re-centre from the relaxed rest pose the motion ends in (arms hanging, but the shoulders
// rotated 7 deg from the N-pose and the elbows bent 14 deg): what a user who does not hold the
// N-pose exactly gets, with both gloves and with the right one alone.
// --check: exit 1 when a seed's heading error exceeds 2 deg.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "calibration/gyro_bias.hpp"
#include "calibration/sensor_model.hpp"
#include "calibration/side_calibration.hpp"
#include "fusion/qekf.hpp"
#include "sim/glove_sim.hpp"
#include "skeleton/pose_calibration.hpp"
#include "skeleton/recentre.hpp"
#include "skeleton/solver.hpp"
#include "support/raw_counts.hpp"

namespace {

using gk::skeleton::kSegmentCount;
using gk::skeleton::Side;
namespace cal = gk::calibration;
namespace sk = gk::skeleton;

constexpr double kRadToDeg = 57.29577951308232;
constexpr std::uint16_t kRateHz = 100;

using SideCalibrations = std::array<cal::UnitCalibration, kSegmentCount>;

using gk::test::to_raw;

gk::sim::SimConfig sim_config(std::uint64_t seed, gk::sim::MotionKind motion, double duration_s,
                              double heading_deg) {
  gk::sim::SimConfig c;  // default sensor, noise and mounting errors
  c.seed = seed;
  c.motion = motion;
  c.motion_duration_s = duration_s;
  c.rate_hz = kRateHz;
  c.realtime = false;
  c.environment.heading_deg = heading_deg;
  return c;
}

cal::SensorRanges ranges_of(const gk::sim::GloveSim &sim) {
  cal::SensorRanges r;
  r.gyro = *cal::gyro_range_from_dps(sim.config().imu.ranges.gyro_range_dps);
  r.accel = *cal::accel_range_from_g(sim.config().imu.ranges.accel_range_g);
  return r;
}

// (a) as gk_eval_pipeline's step (a): the 20 holds of the sensor_calibration motion.
bool calibrate_sensors(std::uint64_t seed, Side side, SideCalibrations &out) {
  const double duration_s = 57.0;
  gk::sim::GloveSim sim(sim_config(seed, gk::sim::MotionKind::SensorCalibration, 70.0, 35.0), side);
  const cal::SensorRanges ranges = ranges_of(sim);
  const cal::UnitConversion nominal = cal::UnitConversion::from(cal::nominal_calibration(ranges));
  cal::SideCalibrationParams params;
  params.sample_rate_hz = kRateHz;
  params.rest_rate_dps = 5.0;  // uncalibrated gyros: the library's uncalibrated rest gate
  params.accel_min_coverage = 0.25;
  params.max_duration_s = duration_s + 1.0;
  cal::SideSensorCalibration calibration(params);
  gk::sim::SideFrame frame;
  std::array<cal::UnitSample, kSegmentCount> si;
  std::uint64_t last_us = 0;
  for (int i = 0; i < static_cast<int>(duration_s * kRateHz); ++i) {
    sim.next_frame(frame);
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      cal::convert_unit(to_raw(frame.raw.units[s]), nominal, si[s]);
    }
    calibration.add_frame(si, i == 0 ? 1.0 / kRateHz : double(frame.raw.t_us - last_us) * 1e-6);
    last_us = frame.raw.t_us;
  }
  const cal::SideCalibrationResult result = calibration.finish(ranges);
  bool ok = true;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    const cal::SideUnitResult &r = result.units[s];
    out[s] = r.calibration;
    if (!r.gyro_gain.ok) out[s].gyro = cal::SensorCorrection{};  // the online estimator's job
    ok = ok && r.session.accel.ok() && r.session.mag.ok();
  }
  return ok;
}

struct Recording {
  std::vector<double> t_s;
  std::vector<std::array<Eigen::Quaterniond, kSegmentCount>> q_world_from_imu;
  std::vector<std::array<Eigen::Vector3d, kSegmentCount>> gyro_rad_s;
  std::vector<std::array<bool, kSegmentCount>> valid;
  std::vector<std::array<bool, kSegmentCount>> mag_disturbed;
  std::vector<std::array<Eigen::Quaterniond, sk::kJointCount>> q_body_from_joint_true;
  Eigen::Quaterniond q_world_from_body_true = Eigen::Quaterniond::Identity();
  double forward_end_s = 0.0;  // end of the script's forward-pose hold
};

// counts -> SI -> online gyro bias -> QEKF, the `calibration` motion facing @p heading_deg.
void record(std::uint64_t seed, Side side, double heading_deg, const SideCalibrations &sensors,
            Recording &rec) {
  const double duration_s = 16.0;
  gk::sim::GloveSim sim(sim_config(seed, gk::sim::MotionKind::Calibration, duration_s, heading_deg),
                        side);
  rec = Recording{};
  rec.q_world_from_body_true = sim.q_world_from_body();
  for (const gk::sim::MotionPhase &p : sim.motion().phases()) {
    if (p.label == "forward_pose") rec.forward_end_s = p.t_end_s;
  }
  std::array<cal::UnitConversion, kSegmentCount> conversion;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    conversion[s] = cal::UnitConversion::from(sensors[s]);
  }
  gk::fusion::QekfParams qp;
  qp.gyro_range_rad_s = sim.config().imu.ranges.gyro_range_dps * cal::kRadPerDeg;
  qp.accel_range_m_s2 = sim.config().imu.ranges.accel_range_g * cal::kStandardGravity_m_s2;
  qp.mag_range_uT = 4912.0;
  std::vector<gk::fusion::Qekf<double>> filters(kSegmentCount, gk::fusion::Qekf<double>(qp));
  cal::GyroBiasParams bp;
  bp.rest.sample_rate_hz = kRateHz;
  std::vector<cal::GyroBiasEstimator> biases(kSegmentCount, cal::GyroBiasEstimator(bp));
  gk::sim::SideFrame frame;
  std::uint64_t last_us = 0;
  const auto frames = static_cast<std::size_t>(duration_s * kRateHz);
  for (std::size_t i = 0; i < frames; ++i) {
    sim.next_frame(frame);
    const double dt_s = i == 0 ? 1.0 / kRateHz : double(frame.raw.t_us - last_us) * 1e-6;
    last_us = frame.raw.t_us;
    std::array<Eigen::Quaterniond, kSegmentCount> q{};
    std::array<Eigen::Vector3d, kSegmentCount> gyro{};
    std::array<bool, kSegmentCount> valid{};
    std::array<bool, kSegmentCount> disturbed{};
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      const gk_proto_raw_unit &u = frame.raw.units[s];
      cal::UnitSample si;
      cal::convert_unit(to_raw(u), conversion[s], si);
      biases[s].update(si.gyro_rad_s, si.accel_m_s2);
      si.gyro_rad_s = biases[s].corrected(si.gyro_rad_s);
      const bool mag_ok = (u.status & (GK_PROTO_UNIT_MAG_NOT_READY | GK_PROTO_UNIT_MAG_OVERFLOW |
                                       GK_PROTO_UNIT_MAG_MISSING)) == 0;
      const gk::fusion::QekfOutput<double> out =
          mag_ok ? filters[s].update(si.gyro_rad_s, si.accel_m_s2, si.mag_uT, dt_s)
                 : filters[s].update(si.gyro_rad_s, si.accel_m_s2, dt_s);
      q[s] = out.q_enu_from_imu;
      gyro[s] = si.gyro_rad_s - out.gyro_bias_rad_s;
      valid[s] = out.valid;
      disturbed[s] = (out.status & gk::fusion::kStatusMagDisturbed) != 0;
    }
    rec.t_s.push_back(frame.t_s);
    rec.q_world_from_imu.push_back(q);
    rec.gyro_rad_s.push_back(gyro);
    rec.valid.push_back(valid);
    rec.mag_disturbed.push_back(disturbed);
    rec.q_body_from_joint_true.push_back(frame.pose.q_body_from_joint);
  }
}

double angle_of(const Eigen::Quaterniond &q) {
  return 2.0 * std::atan2(q.vec().norm(), std::fabs(q.w()));
}

/// The turn about world up (ENU +Z) of @p q, rad: its twist.
double yaw_of(const Eigen::Quaterniond &q) { return 2.0 * std::atan2(q.z(), q.w()); }

double wrap(double a) { return std::remainder(a, 2.0 * 3.14159265358979323846); }

sk::PoseCalibrationResult pose_calibrate(const std::array<Recording, 2> &rec) {
  sk::PoseCalibration pc;
  for (int side = 0; side < 2; ++side) {
    const Recording &r = rec[static_cast<std::size_t>(side)];
    for (std::size_t i = 0; i < r.t_s.size(); ++i) {
      pc.add(static_cast<Side>(side), r.t_s[i], r.q_world_from_imu[i], r.gyro_rad_s[i], r.valid[i]);
    }
  }
  return pc.finish();
}

/// RMS angle of every joint orientation (body frame) against the truth from @p t_from_s on, rad.
double joint_rms_rad(Side side, const Recording &rec, const sk::SideCalibration &calibration,
                     double t_from_s) {
  sk::Solver solver(sk::Model::build(side));
  if (auto e = solver.set_calibration(calibration)) {
    std::printf("  the solver refused the calibration: %s\n", e->c_str());
    std::exit(2);
  }
  auto result = std::make_unique<sk::SolveResult>();
  sk::SolverInput in;
  double sum2 = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < rec.t_s.size(); ++i) {
    in.t_ns = static_cast<std::int64_t>(std::llround(rec.t_s[i] * 1e9));
    in.q_world_from_imu = rec.q_world_from_imu[i];
    in.valid = rec.valid[i];
    in.heading_disturbed = rec.mag_disturbed[i];
    solver.solve(in, *result);
    if (rec.t_s[i] < t_from_s) continue;
    for (std::size_t j = 0; j < sk::kJointCount; ++j) {
      const double a = angle_of(rec.q_body_from_joint_true[i][j].conjugate() *
                                result->pose.q_body_from_joint[j]);
      sum2 += a * a;
      ++n;
    }
  }
  return n ? std::sqrt(sum2 / double(n)) : NAN;
}

}  // namespace

int main(int argc, char **argv) {
  int seeds = 5;
  double from_deg = 35.0;
  double to_deg = 80.0;
  bool check = false;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "--check") {
      check = true;
    } else if (a == "--seeds" && i + 1 < argc) {
      seeds = std::atoi(argv[++i]);
    } else if (a == "--from" && i + 1 < argc) {
      from_deg = std::atof(argv[++i]);
    } else if (a == "--to" && i + 1 < argc) {
      to_deg = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr,
                   "usage: gk_eval_recentre [--seeds N] [--from DEG] [--to DEG] [--check]\n"
                   "bad argument: %s\n",
                   argv[i]);
      return 2;
    }
  }
  if (seeds < 1 || seeds > 50) {
    std::fprintf(stderr, "--seeds must be 1..50\n");
    return 2;
  }
  std::printf(
      "gk_eval_recentre: default sensor errors, both sides; pose calibration facing %.0f deg, "
      "re-centre facing %.0f deg (1 s of the N-pose hold)\n",
      from_deg, to_deg);
  std::printf(
      "seed | heading error: before, after re-centre, full pose calibration (deg) | whole angle "
      "(deg) | joint orientation RMSE: re-centred, full (deg) | heading error re-centred in the "
      "relaxed rest pose: both sides, right only (deg)\n");
  bool pass = true;
  double sum2_after = 0.0;
  double worst_after = 0.0;
  for (int seed = 1; seed <= seeds; ++seed) {
    const auto sd = static_cast<std::uint64_t>(seed);
    std::array<SideCalibrations, 2> sensors;
    bool sensors_ok = true;
    for (int side = 0; side < 2; ++side) {
      sensors_ok &= calibrate_sensors(sd, static_cast<Side>(side), sensors[std::size_t(side)]);
    }
    std::array<Recording, 2> at_from;
    std::array<Recording, 2> at_to;
    for (int side = 0; side < 2; ++side) {
      record(sd, static_cast<Side>(side), from_deg, sensors[std::size_t(side)],
             at_from[std::size_t(side)]);
      record(sd, static_cast<Side>(side), to_deg, sensors[std::size_t(side)],
             at_to[std::size_t(side)]);
    }
    const sk::PoseCalibrationResult stored = pose_calibrate(at_from);
    const sk::PoseCalibrationResult full = pose_calibrate(at_to);
    if (!stored.ok || !full.ok) {
      std::printf("%4d | pose calibration refused:\n%s\n", seed,
                  (stored.ok ? full : stored).message.c_str());
      pass = false;
      continue;
    }
    const sk::Model left = sk::Model::build(Side::Left);
    const sk::Model right = sk::Model::build(Side::Right);
    sk::Recentre recentre({&left, &right},
                          {stored.sides[0].calibration, stored.sides[1].calibration});
    for (int side = 0; side < 2; ++side) {
      const Recording &r = at_to[std::size_t(side)];
      for (std::size_t i = 0; i < r.t_s.size(); ++i) {
        if (r.t_s[i] >= 2.0 && r.t_s[i] < 3.0) {
          recentre.add(static_cast<Side>(side), r.t_s[i], r.q_world_from_imu[i], r.valid[i]);
        }
      }
    }
    const sk::RecentreResult rr = recentre.finish();
    // The same from the relaxed rest pose the motion ends in (arms hanging but the shoulders
    // rotated 7 deg off the N-pose, elbows bent 14 deg): both sides, then the right alone.
    sk::Recentre relaxed({&left, &right},
                         {stored.sides[0].calibration, stored.sides[1].calibration});
    sk::Recentre relaxed_right({&left, &right}, {std::nullopt, stored.sides[1].calibration});
    for (int side = 0; side < 2; ++side) {
      const Recording &r = at_to[std::size_t(side)];
      for (std::size_t i = 0; i < r.t_s.size(); ++i) {
        if (r.t_s[i] >= 14.0 && r.t_s[i] < 15.0) {
          relaxed.add(static_cast<Side>(side), r.t_s[i], r.q_world_from_imu[i], r.valid[i]);
          relaxed_right.add(static_cast<Side>(side), r.t_s[i], r.q_world_from_imu[i], r.valid[i]);
        }
      }
    }
    const sk::RecentreResult rr_relaxed = relaxed.finish();
    const sk::RecentreResult rr_relaxed_right = relaxed_right.finish();
    if (!rr.ok) {
      std::printf("%4d | re-centre refused:\n%s\n", seed, rr.message.c_str());
      pass = false;
      continue;
    }
    const Eigen::Quaterniond &truth = at_to[0].q_world_from_body_true;
    // Twist about world up of the difference, measured in WORLD: q * truth^-1.
    const auto world_heading_error = [&](const Eigen::Quaterniond &q) {
      return wrap(yaw_of(q * truth.conjugate())) * kRadToDeg;
    };
    const double before = world_heading_error(stored.q_world_from_body);
    const double after = world_heading_error(rr.calibration[0].q_world_from_body);
    const double after_right = world_heading_error(rr.calibration[1].q_world_from_body);
    const double whole = angle_of(truth.conjugate() * rr.calibration[0].q_world_from_body);
    const double full_error = world_heading_error(full.q_world_from_body);
    double joints_recentred = 0.0;
    double joints_full = 0.0;
    for (int side = 0; side < 2; ++side) {
      const auto s = std::size_t(side);
      const Recording &r = at_to[s];
      // Both from the end of the forward-pose hold, where the full calibration's run ends.
      const double t_from_s = full.sides[s].forward_end_s;
      joints_recentred +=
          0.5 * joint_rms_rad(static_cast<Side>(side), r, rr.calibration[s], t_from_s);
      joints_full +=
          0.5 * joint_rms_rad(static_cast<Side>(side), r, full.sides[s].calibration, t_from_s);
    }
    const double relaxed_error =
        rr_relaxed.ok ? world_heading_error(rr_relaxed.calibration[0].q_world_from_body) : NAN;
    const double relaxed_right_error =
        rr_relaxed_right.ok ? world_heading_error(rr_relaxed_right.calibration[1].q_world_from_body)
                            : NAN;
    std::printf("%4d | %+7.2f %+6.2f %+6.2f | %5.2f | %5.2f %5.2f | %+6.2f %+6.2f%s\n", seed,
                before, after, full_error, whole * kRadToDeg, joints_recentred * kRadToDeg,
                joints_full * kRadToDeg, relaxed_error, relaxed_right_error,
                sensors_ok ? "" : "  (some units kept nominal sensors)");
    if (std::fabs(after_right - after) > 1e-9) {
      std::printf("       (the sides' body frames differ after the re-centre: right %+.2f)\n",
                  after_right);
    }
    sum2_after += after * after;
    worst_after = std::max(worst_after, std::fabs(after));
    pass = pass && std::fabs(after) <= 2.0;
  }
  std::printf("heading error after re-centre: RMS %.2f deg, worst %.2f deg over %d seeds\n",
              std::sqrt(sum2_after / seeds), worst_after, seeds);
  return check && !pass ? 1 : 0;
}
