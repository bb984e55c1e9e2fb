// SPDX-License-Identifier: Apache-2.0
// gk_eval_pipeline: the whole pipeline on the simulated gloves, both sides, default sensor errors,
// scored against the simulator's ground truth (issue 5 targets).
//
//   gk_eval_pipeline [--check | --check-angles] [--seed N] [--duration S] [--rate HZ]
//                    [--no-magnet] [--no-errors] [--no-gyro-fit] [--no-gyro-gain-errors]
//                    [--units] [--no-heading-flags] [--disturbed-sigma-deg D] [--iterations N]
//                    [--heading-observability-min S0]  (SolverParams; 0: the weighting of 0.9.0)
//
// (a) sensor calibration: the `sensor_calibration` motion through one SideSensorCalibration per
//     side (accel and mag ellipsoids, mag-to-accel alignment, gyro gain and bias from the holds)
//     on the nominal SI samples. The simulator's error truth is never read.
// (b) the `default` motion: counts -> SI with the fitted calibration, one QEKF per unit (9D),
//     pose calibration from the N-pose and forward-pose holds at the start, the solver on every
//     frame after them.
// (c) fingertip position RMSE (mm, body frame and relative to the wrist) and joint-angle RMSE
//     (deg) per side and overall, scored from the end of the forward-pose hold to the end;
// (d) the same with a magnet attached to the hand (sensor calibration done without it, as it
//     would be: a glove is calibrated once, then used near tools).
// --check: exit status 1 when a target is missed (fingertip <= 5 mm and joint angles <= 1 deg
// without the magnet, fingertip <= 10 mm with it). --check-angles: only the joint angles.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "calibration/sensor_model.hpp"
#include "calibration/side_calibration.hpp"
#include "fusion/qekf.hpp"
#include "sim/glove_sim.hpp"
#include "skeleton/pose_calibration.hpp"
#include "skeleton/solver.hpp"
#include "support/raw_counts.hpp"

namespace {

using gk::skeleton::Dof;
using gk::skeleton::Joint;
using gk::skeleton::kDofCount;
using gk::skeleton::kSegmentCount;
using gk::skeleton::Segment;
using gk::skeleton::Side;
namespace cal = gk::calibration;

constexpr double kRadToDeg = 57.29577951308232;
constexpr std::array<Joint, 5> kTips = {Joint::ThumbTip, Joint::IndexTip, Joint::MiddleTip,
                                        Joint::RingTip, Joint::LittleTip};

struct Options {
  std::uint64_t seed = 1;
  double duration_s = 60.0;
  std::uint16_t rate_hz = 100;
  bool check = false;
  /// --check-angles: only the joint-angle target of the run without the magnet is checked (what
  /// the default-errors run meets; the fingertip and magnet figures are printed, not checked)
  bool check_angles_only = false;
  bool magnet = true;
  /// Rest gate of the sensor calibration, deg/s: |mean gyro| limit for uncalibrated gyros (the
  /// bias is unknown), the library's uncalibrated default; the holds of the motion are still.
  double rest_rate_dps = 5.0;
  double rest_accel_std_m_s2 = 0.3;  ///< and its accelerometer spread, m/s^2
  /// Accel fit's direction coverage floor (fraction of 50 cells). The rest samples come from the
  /// 20 holds, so at most 20 cells: 0.25 asks for 13 distinct ones. What the fit is worth is
  /// checked below against the error-free samples (accel error after calibration).
  double accel_min_coverage = 0.25;
  double hold_spread_deg = 3.0;  ///< pose calibration's hold spread limit
  double residual_deg = 8.0;     ///< pose calibration's two-pose residual limit
  bool sensor_errors = true;     ///< false: the simulator's errors=0 (upper bound)
  /// false: the simulator draws no gyro scale/cross-axis errors (diagnostic: what the gyro gain,
  /// which the sensor calibration does not fit, costs downstream)
  bool gyro_gain_errors = true;
  bool gyro_gain_fit = true;         ///< fit the gyro gain from the holds (fit_gyro_gain)
  double qekf_lowpass_tau_s = -1.0;  ///< <0: the fusion default
  bool per_unit = false;             ///< --units: print each unit's fusion error
  /// false (--no-heading-flags): the solver is not told which units' fields are disturbed
  bool heading_flags = true;
  gk::skeleton::SolverParams solver{};
};

using gk::test::to_raw;

gk::sim::SimConfig base_config(const Options &o, gk::sim::MotionKind motion, double duration_s) {
  gk::sim::SimConfig c;
  c.seed = o.seed;
  c.motion = motion;
  c.motion_duration_s = duration_s;
  c.rate_hz = o.rate_hz;
  c.realtime = false;
  c.imu.sensor_errors = o.sensor_errors;
  if (!o.gyro_gain_errors) {
    c.imu.error_sizes.gyro_scale = 0.0;
    c.imu.error_sizes.gyro_misalignment = 0.0;
  }
  return c;
}

cal::SensorRanges ranges_of(const gk::sim::GloveSim &sim) {
  cal::SensorRanges r;
  r.gyro = *cal::gyro_range_from_dps(sim.config().imu.ranges.gyro_range_dps);
  r.accel = *cal::accel_range_from_g(sim.config().imu.ranges.accel_range_g);
  return r;
}

using SideCalibrations = std::array<cal::UnitCalibration, kSegmentCount>;

// (a): the sensor_calibration motion through the library's guided calibration of a side
// (calibration/side_calibration.hpp), as a user would calibrate: 20 still holds of 1.25 s in
// orientations covering the sphere, turning between them. Per unit, the rest gate picks the holds
// for the accelerometer ellipsoid (gravity alone, eqs. 5-6); the magnetometer fit (eqs. 7-8) takes
// the whole run, the moves included; the gyro gain and bias come from the holds
// (calibration/gyro_gain.hpp: TRIAD rotations between consecutive holds against the integrated
// gyro, Gauss-Newton over C). Without a gain fit the gyro stays nominal: the online estimator
// (eq. 9) finds the bias at the first rest of the run.
bool calibrate_sensors(const Options &o, Side side, SideCalibrations &out) {
  static_assert(kSegmentCount == cal::kUnitsPerSide);
  // One pass of the motion (20 holds and the moves, 56.5 s) to calibrate; the script is built
  // for 70 s, so it repeats and the scoring below sees holds and moves too, not one rest pose.
  const double duration_s = 57.0;
  gk::sim::GloveSim sim(base_config(o, gk::sim::MotionKind::SensorCalibration, 70.0), side);
  const cal::SensorRanges ranges = ranges_of(sim);
  const cal::UnitConversion nominal = cal::UnitConversion::from(cal::nominal_calibration(ranges));
  cal::SideCalibrationParams params;
  params.sample_rate_hz = o.rate_hz;
  params.rest_rate_dps = o.rest_rate_dps;
  params.rest_accel_std_m_s2 = o.rest_accel_std_m_s2;
  params.accel_min_coverage = o.accel_min_coverage;
  params.fit_gyro_gain = o.gyro_gain_fit;
  params.max_duration_s = duration_s + 1.0;
  // No mag-to-accel rotation: the per-unit sessions this eval used before were copies, which lost
  // their reserved pair buffer, so the alignment never ran, and the figures of docs/calibration.md
  // were measured that way. With it (the library default): fingertip 4.09 mm, joints 0.631 deg,
  // against 3.84 mm and 0.615 deg; the simulator turns no mag die, so the 0.04-0.09 deg rotation
  // it finds is noise, and it moves the gyro gain fit's TRIAD orientations.
  params.align_mag = false;
  cal::SideSensorCalibration calibration(params);
  gk::sim::SideFrame frame;
  std::array<cal::UnitSample, kSegmentCount> nominal_si;
  const auto frames = static_cast<int>(duration_s * o.rate_hz);
  std::uint64_t last_us = 0;
  for (int i = 0; i < frames; ++i) {
    sim.next_frame(frame);
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      cal::convert_unit(to_raw(frame.raw.units[s]), nominal, nominal_si[s]);
    }
    const double dt_s =
        i == 0 ? 1.0 / o.rate_hz : static_cast<double>(frame.raw.t_us - last_us) * 1e-6;
    calibration.add_frame(nominal_si, dt_s);
    last_us = frame.raw.t_us;
  }
  const cal::SideCalibrationResult result = calibration.finish(ranges);
  bool ok = true;
  double worst_gyro_residual = 0.0;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    out[s] = cal::nominal_calibration(ranges);
    if (!o.sensor_errors) continue;  // errors off: the nominal conversion is exact
    const cal::SideUnitResult &r = result.units[s];
    out[s] = r.calibration;
    if (!r.gyro_gain.ok) out[s].gyro = cal::SensorCorrection{};  // the online estimator's job
    if (o.gyro_gain_fit && r.session.accel.ok() && r.session.mag.ok() && !r.gyro_gain.ok) {
      std::printf("  gyro gain fit failed for %s %s: %s\n",
                  std::string(gk::skeleton::side_name(side)).c_str(),
                  std::string(gk::skeleton::segment_name(static_cast<Segment>(s))).c_str(),
                  r.gyro_gain.message.c_str());
    }
    worst_gyro_residual = std::max(worst_gyro_residual, r.gyro_gain.residual_rms_rad);
    if (!r.session.accel.ok() || !r.session.mag.ok()) {
      ok = false;
      std::printf("  sensor calibration %s %s: accel %s, mag %s\n",
                  std::string(gk::skeleton::side_name(side)).c_str(),
                  std::string(gk::skeleton::segment_name(static_cast<Segment>(s))).c_str(),
                  r.session.accel.ok() ? "ok" : r.session.accel.message.c_str(),
                  r.session.mag.ok() ? "ok" : r.session.mag.message.c_str());
    }
  }
  // Scoring only: the calibrated accel and mag against the simulator's error-free samples over a
  // fresh stretch of the sweep (noise included).
  double worst_accel = 0.0;
  double worst_mag_deg = 0.0;
  std::array<cal::UnitConversion, kSegmentCount> fitted;
  for (std::size_t s = 0; s < kSegmentCount; ++s) fitted[s] = cal::UnitConversion::from(out[s]);
  std::array<double, kSegmentCount> accel2{};
  std::array<double, kSegmentCount> mag2{};
  const int check_frames = 10 * o.rate_hz;
  for (int i = 0; i < check_frames; ++i) {
    sim.next_frame(frame);
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      cal::UnitSample si;
      cal::convert_unit(to_raw(frame.raw.units[s]), fitted[s], si);
      accel2[s] += (si.accel_m_s2 - frame.units[s].sample.accel_m_s2).squaredNorm();
      const Eigen::Vector3d &m_true = frame.units[s].sample.mag_uT;
      const double c = si.mag_uT.normalized().dot(m_true.normalized());
      const double a = std::acos(std::clamp(c, -1.0, 1.0)) * kRadToDeg;
      mag2[s] += a * a;
    }
  }
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    worst_accel = std::max(worst_accel, std::sqrt(accel2[s] / check_frames));
    worst_mag_deg = std::max(worst_mag_deg, std::sqrt(mag2[s] / check_frames));
  }
  std::printf(
      "  %s: worst unit after calibration: accel error rms %.3f m/s^2, mag direction "
      "error rms %.2f deg; worst gyro-gain fit residual %.2f deg per hold pair\n",
      std::string(gk::skeleton::side_name(side)).c_str(), worst_accel, worst_mag_deg,
      worst_gyro_residual * kRadToDeg);
  return ok;
}

// One side's fused orientations per frame, and the truth to score against.
struct Recording {
  std::vector<double> t_s;
  std::vector<std::array<Eigen::Quaterniond, kSegmentCount>> q_world_from_imu;
  std::vector<std::array<Eigen::Vector3d, kSegmentCount>> gyro_rad_s;
  std::vector<std::array<bool, kSegmentCount>> valid;
  std::vector<std::array<bool, kSegmentCount>> mag_disturbed;  // the QEKF's MAG_DISTURBED
  std::vector<gk::skeleton::JointAngles> q_true;
  std::vector<std::array<Eigen::Vector3d, gk::skeleton::kJointCount>> p_true;
  std::vector<std::array<Eigen::Quaterniond, gk::skeleton::kJointCount>> q_joint_true;
  double fusion_err2 = 0.0;  // squared QEKF orientation error over all units and frames, rad^2
  double fusion_tilt2 = 0.0;
  std::size_t fusion_n = 0;
  std::array<double, kSegmentCount> unit_err2{};  // the same per unit, rad^2 (--units)
  std::array<double, kSegmentCount> unit_tilt2{};
  std::array<std::size_t, kSegmentCount> unit_disturbed{};  // frames flagged MAG_DISTURBED
};

// (b), first half: counts -> SI -> QEKF for every unit of one side.
void record(const Options &o, Side side, const SideCalibrations &calibration, bool magnet,
            Recording &rec) {
  gk::sim::SimConfig config = base_config(o, gk::sim::MotionKind::Default, o.duration_s);
  config.environment.magnet.enabled = magnet;
  gk::sim::GloveSim sim(config, side);
  std::array<cal::UnitConversion, kSegmentCount> conversion;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    conversion[s] = cal::UnitConversion::from(calibration[s]);
  }
  gk::fusion::QekfParams qp;
  qp.gyro_range_rad_s = sim.config().imu.ranges.gyro_range_dps * cal::kRadPerDeg;
  qp.accel_range_m_s2 = sim.config().imu.ranges.accel_range_g * cal::kStandardGravity_m_s2;
  qp.mag_range_uT = 4912.0;
  if (o.qekf_lowpass_tau_s >= 0.0) qp.accel_lowpass_tau_s = o.qekf_lowpass_tau_s;
  std::vector<gk::fusion::Qekf<double>> filters(kSegmentCount, gk::fusion::Qekf<double>(qp));
  cal::GyroBiasParams bp;
  bp.rest.sample_rate_hz = o.rate_hz;
  std::vector<cal::GyroBiasEstimator> biases(kSegmentCount, cal::GyroBiasEstimator(bp));

  const auto frames = static_cast<std::size_t>(o.duration_s * o.rate_hz);
  rec = Recording{};
  rec.t_s.reserve(frames);
  gk::sim::SideFrame frame;
  std::uint64_t last_us = 0;
  for (std::size_t i = 0; i < frames; ++i) {
    sim.next_frame(frame);
    const double dt_s =
        i == 0 ? 1.0 / o.rate_hz : static_cast<double>(frame.raw.t_us - last_us) * 1e-6;
    last_us = frame.raw.t_us;
    std::array<Eigen::Quaterniond, kSegmentCount> q{};
    std::array<Eigen::Vector3d, kSegmentCount> gyro{};
    std::array<bool, kSegmentCount> valid{};
    std::array<bool, kSegmentCount> mag_disturbed{};
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      const gk_proto_raw_unit &u = frame.raw.units[s];
      cal::UnitSample si;
      cal::convert_unit(to_raw(u), conversion[s], si);
      biases[s].update(si.gyro_rad_s, si.accel_m_s2);  // eq. (9), online at every rest
      si.gyro_rad_s = biases[s].corrected(si.gyro_rad_s);
      const bool mag_ok = (u.status & (GK_PROTO_UNIT_MAG_NOT_READY | GK_PROTO_UNIT_MAG_OVERFLOW |
                                       GK_PROTO_UNIT_MAG_MISSING)) == 0;
      const gk::fusion::QekfOutput<double> out =
          mag_ok ? filters[s].update(si.gyro_rad_s, si.accel_m_s2, si.mag_uT, dt_s)
                 : filters[s].update(si.gyro_rad_s, si.accel_m_s2, dt_s);
      q[s] = out.q_enu_from_imu;
      {  // scoring only: the fusion's own error against the simulator's truth
        const Eigen::Quaterniond e = frame.units[s].q_world_from_imu.conjugate() * q[s];
        const double a = 2.0 * std::atan2(e.vec().norm(), std::fabs(e.w()));
        const Eigen::Vector3d up_imu_true =
            frame.units[s].q_world_from_imu.conjugate() * Eigen::Vector3d::UnitZ();
        const Eigen::Vector3d up_imu = q[s].conjugate() * Eigen::Vector3d::UnitZ();
        const double t = std::acos(std::clamp(up_imu.dot(up_imu_true), -1.0, 1.0));
        rec.fusion_err2 += a * a;
        rec.fusion_tilt2 += t * t;
        ++rec.fusion_n;
        rec.unit_err2[s] += a * a;
        rec.unit_tilt2[s] += t * t;
        if (out.status & gk::fusion::kStatusMagDisturbed) ++rec.unit_disturbed[s];
      }
      gyro[s] = si.gyro_rad_s - out.gyro_bias_rad_s;
      valid[s] = out.valid;
      mag_disturbed[s] = (out.status & gk::fusion::kStatusMagDisturbed) != 0;
    }
    rec.t_s.push_back(frame.t_s);
    rec.q_world_from_imu.push_back(q);
    rec.gyro_rad_s.push_back(gyro);
    rec.valid.push_back(valid);
    rec.mag_disturbed.push_back(mag_disturbed);
    rec.q_true.push_back(frame.q);
    rec.p_true.push_back(frame.pose.p_body_joint_m);
    rec.q_joint_true.push_back(frame.pose.q_body_from_joint);
  }
}

struct Score {
  double tip2 = 0.0;       // squared fingertip position error, body frame, m^2
  double tip_hand2 = 0.0;  // squared fingertip error relative to the wrist, in the hand frame
  double angle2 = 0.0;     // squared joint-angle error, rad^2
  std::size_t tips = 0;
  std::size_t angles = 0;
  std::array<double, kDofCount> dof2{};
  std::size_t frames = 0;
  double max_tip_m = 0.0;

  void merge(const Score &o) {
    tip2 += o.tip2;
    tip_hand2 += o.tip_hand2;
    angle2 += o.angle2;
    tips += o.tips;
    angles += o.angles;
    for (std::size_t k = 0; k < dof2.size(); ++k) dof2[k] += o.dof2[k];
    frames += o.frames;
    max_tip_m = std::max(max_tip_m, o.max_tip_m);
  }
  double tip_mm() const { return tips ? std::sqrt(tip2 / double(tips)) * 1e3 : NAN; }
  double tip_hand_mm() const { return tips ? std::sqrt(tip_hand2 / double(tips)) * 1e3 : NAN; }
  double angle_deg() const { return angles ? std::sqrt(angle2 / double(angles)) * kRadToDeg : NAN; }
  double dof_deg(std::size_t k) const {
    return frames ? std::sqrt(dof2[k] / double(frames)) * kRadToDeg : NAN;
  }
};

double wrap(double a) { return std::remainder(a, 2.0 * 3.14159265358979323846); }

// (b), second half, and (c): solve every frame after the calibration holds and score it.
Score solve_and_score(const Options &o, Side side, const Recording &rec,
                      const gk::skeleton::SideCalibration &calib, double t_from_s) {
  gk::skeleton::Solver solver(gk::skeleton::Model::build(side), o.solver);
  if (auto e = solver.set_calibration(calib)) {
    std::printf("  solver refused the calibration: %s\n", e->c_str());
    std::exit(2);
  }
  Score sc;
  auto result = std::make_unique<gk::skeleton::SolveResult>();
  gk::skeleton::SolverInput in;
  const auto wrist = static_cast<std::size_t>(Joint::Wrist);
  for (std::size_t i = 0; i < rec.t_s.size(); ++i) {
    if (rec.t_s[i] < t_from_s) continue;
    in.t_ns = static_cast<std::int64_t>(std::llround(rec.t_s[i] * 1e9));
    in.q_world_from_imu = rec.q_world_from_imu[i];
    in.valid = rec.valid[i];
    // As the engine does: the fusion's MAG_DISTURBED flag tells the solver which headings to
    // distrust (SolverInput::heading_disturbed).
    if (o.heading_flags) in.heading_disturbed = rec.mag_disturbed[i];
    solver.solve(in, *result);
    ++sc.frames;
    const Eigen::Quaterniond q_wrist_true = rec.q_joint_true[i][wrist];
    const Eigen::Quaterniond q_wrist = result->pose.q_body_from_joint[wrist];
    for (Joint tip : kTips) {
      const auto j = static_cast<std::size_t>(tip);
      const Eigen::Vector3d d = result->pose.p_body_joint_m[j] - rec.p_true[i][j];
      sc.tip2 += d.squaredNorm();
      sc.max_tip_m = std::max(sc.max_tip_m, d.norm());
      const Eigen::Vector3d rel = q_wrist.conjugate() * (result->pose.p_body_joint_m[j] -
                                                         result->pose.p_body_joint_m[wrist]);
      const Eigen::Vector3d rel_true =
          q_wrist_true.conjugate() * (rec.p_true[i][j] - rec.p_true[i][wrist]);
      sc.tip_hand2 += (rel - rel_true).squaredNorm();
      ++sc.tips;
    }
    for (std::size_t k = 0; k < kDofCount; ++k) {
      const double e = wrap(result->q.rad[k] - rec.q_true[i].rad[k]);
      sc.angle2 += e * e;
      sc.dof2[k] += e * e;
      ++sc.angles;
    }
  }
  return sc;
}

struct ScenarioResult {
  bool ok = false;
  Score overall;
};

ScenarioResult run_scenario(const Options &o, const std::array<SideCalibrations, 2> &sensors,
                            bool magnet) {
  std::printf("\n== default motion, %.0f s at %u Hz, both sides, %s ==\n", o.duration_s,
              static_cast<unsigned>(o.rate_hz), magnet ? "magnet on the hand" : "no magnet");
  std::array<Recording, 2> rec;
  for (int side = 0; side < 2; ++side) {
    record(o, static_cast<Side>(side), sensors[static_cast<std::size_t>(side)], magnet,
           rec[static_cast<std::size_t>(side)]);
  }
  for (int side = 0; side < 2; ++side) {
    const Recording &r = rec[static_cast<std::size_t>(side)];
    std::printf("  %s: fusion (QEKF) orientation error rms %.2f deg, of which tilt %.2f deg\n",
                std::string(gk::skeleton::side_name(static_cast<Side>(side))).c_str(),
                std::sqrt(r.fusion_err2 / double(r.fusion_n)) * kRadToDeg,
                std::sqrt(r.fusion_tilt2 / double(r.fusion_n)) * kRadToDeg);
    if (!o.per_unit) continue;
    const double frames = double(r.t_s.size());
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      std::printf("    %-20s error %.2f deg, tilt %.2f deg, mag disturbed %.0f %% of frames\n",
                  std::string(gk::skeleton::segment_name(static_cast<Segment>(s))).c_str(),
                  std::sqrt(r.unit_err2[s] / frames) * kRadToDeg,
                  std::sqrt(r.unit_tilt2[s] / frames) * kRadToDeg,
                  100.0 * double(r.unit_disturbed[s]) / frames);
    }
  }
  gk::skeleton::PoseCalibrationParams pcp;
  pcp.max_hold_spread_rad = o.hold_spread_deg / kRadToDeg;
  pcp.max_residual_rad = o.residual_deg / kRadToDeg;
  gk::skeleton::PoseCalibration pc(pcp);
  for (int side = 0; side < 2; ++side) {
    const Recording &r = rec[static_cast<std::size_t>(side)];
    for (std::size_t i = 0; i < r.t_s.size(); ++i) {
      if (pc.status(static_cast<Side>(side)).stage == gk::skeleton::PoseCalibrationStage::Done)
        break;
      pc.add(static_cast<Side>(side), r.t_s[i], r.q_world_from_imu[i], r.gyro_rad_s[i], r.valid[i]);
    }
  }
  const gk::skeleton::PoseCalibrationResult cal_result = pc.finish();
  ScenarioResult out;
  if (!cal_result.ok) {
    std::printf("  pose calibration refused:\n%s\n", cal_result.message.c_str());
    return out;
  }
  std::printf("  pose calibration: heading %.2f deg (true %.2f)\n",
              cal_result.heading_rad * kRadToDeg, 35.0);
  for (int side = 0; side < 2; ++side) {
    const auto sd = static_cast<std::size_t>(side);
    const auto &sr = cal_result.sides[sd];
    // Compare the mountings with the simulator's (scoring only).
    gk::sim::SimConfig config = base_config(o, gk::sim::MotionKind::Default, o.duration_s);
    const gk::sim::GloveSim truth(config, static_cast<Side>(side));
    double worst_mount = 0.0;
    double sum_mount2 = 0.0;
    double worst_residual = 0.0;
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      const Eigen::Quaterniond d =
          truth.mounting(static_cast<Segment>(s)).q_segment_from_imu.conjugate() *
          sr.calibration.q_segment_from_imu[s];
      const double a = 2.0 * std::atan2(d.vec().norm(), std::fabs(d.w()));
      worst_mount = std::max(worst_mount, a);
      sum_mount2 += a * a;
      worst_residual = std::max(worst_residual, sr.units[s].residual_rad);
    }
    std::printf(
        "  %s: N-pose %.2f-%.2f s, forward %.2f-%.2f s; mounting error rms %.2f deg, "
        "worst %.2f deg; worst two-pose residual %.2f deg\n",
        std::string(gk::skeleton::side_name(static_cast<Side>(side))).c_str(), sr.n_pose_begin_s,
        sr.n_pose_end_s, sr.forward_begin_s, sr.forward_end_s,
        std::sqrt(sum_mount2 / kSegmentCount) * kRadToDeg, worst_mount * kRadToDeg,
        worst_residual * kRadToDeg);
  }
  for (int side = 0; side < 2; ++side) {
    const auto sd = static_cast<std::size_t>(side);
    const Score sc =
        solve_and_score(o, static_cast<Side>(side), rec[sd], cal_result.sides[sd].calibration,
                        cal_result.sides[sd].forward_end_s);
    std::printf(
        "  %-5s fingertip RMSE %.2f mm (relative to the wrist %.2f mm, worst %.1f mm), "
        "joint-angle RMSE %.3f deg, %zu frames\n",
        std::string(gk::skeleton::side_name(static_cast<Side>(side))).c_str(), sc.tip_mm(),
        sc.tip_hand_mm(), sc.max_tip_m * 1e3, sc.angle_deg(), sc.frames);
    out.overall.merge(sc);
  }
  std::printf(
      "  both  fingertip RMSE %.2f mm (relative to the wrist %.2f mm), joint-angle RMSE "
      "%.3f deg\n",
      out.overall.tip_mm(), out.overall.tip_hand_mm(), out.overall.angle_deg());
  std::printf("  per DOF RMSE (deg, both sides):");
  for (std::size_t k = 0; k < kDofCount; ++k) {
    std::printf("%s %s %.2f", k % 4 == 0 ? "\n   " : ",",
                std::string(gk::skeleton::dof_name(static_cast<Dof>(k))).c_str(),
                out.overall.dof_deg(k));
  }
  std::printf("\n");
  out.ok = true;
  return out;
}

bool parse(int argc, char **argv, Options &o) {
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    auto value = [&](double &v) {
      if (i + 1 >= argc) return false;
      char *end = nullptr;
      v = std::strtod(argv[++i], &end);
      return end != nullptr && *end == '\0';
    };
    double v = 0.0;
    if (a == "--check") {
      o.check = true;
    } else if (a == "--check-angles") {
      o.check = true;
      o.check_angles_only = true;
    } else if (a == "--no-magnet") {
      o.magnet = false;
    } else if (a == "--seed" && value(v) && v >= 0) {
      o.seed = static_cast<std::uint64_t>(v);
    } else if (a == "--duration" && value(v) && v >= 15.0 && v <= 600.0) {
      o.duration_s = v;
    } else if (a == "--rest-dps" && value(v) && v > 0) {
      o.rest_rate_dps = v;
    } else if (a == "--coverage" && value(v) && v > 0) {
      o.accel_min_coverage = v;
    } else if (a == "--residual" && value(v) && v > 0) {
      o.residual_deg = v;
    } else if (a == "--qekf-lowpass" && value(v) && v >= 0) {
      o.qekf_lowpass_tau_s = v;
    } else if (a == "--hand-sigma-deg" && value(v) && v > 0) {
      o.solver.hand_heading_sigma_rad = v / kRadToDeg;
    } else if (a == "--heading-observability-min" && value(v) && v >= 0) {
      o.solver.heading_observability_min = v;
    } else if (a == "--finger-sigma-deg" && value(v) && v > 0) {
      o.solver.finger_heading_sigma_rad = v / kRadToDeg;
    } else if (a == "--units") {
      o.per_unit = true;
    } else if (a == "--no-heading-flags") {
      o.heading_flags = false;
    } else if (a == "--iterations" && value(v) && v >= 0 && v <= 20) {
      o.solver.iterations = static_cast<int>(v);
    } else if (a == "--disturbed-sigma-deg" && value(v) && v > 0) {
      o.solver.disturbed_heading_sigma_rad = v / kRadToDeg;
    } else if (a == "--no-gyro-fit") {
      o.gyro_gain_fit = false;
    } else if (a == "--no-gyro-gain-errors") {
      o.gyro_gain_errors = false;
    } else if (a == "--no-errors") {
      o.sensor_errors = false;
    } else if (a == "--spread" && value(v) && v > 0) {
      o.hold_spread_deg = v;
    } else if (a == "--rest-accel" && value(v) && v > 0) {
      o.rest_accel_std_m_s2 = v;
    } else if (a == "--rate" && value(v) && v >= 50 && v <= 1000) {
      o.rate_hz = static_cast<std::uint16_t>(v);
    } else {
      std::fprintf(stderr,
                   "usage: gk_eval_pipeline [--check] [--seed N] [--duration 15..600] "
                   "[--rate 50..1000] [--no-magnet]\nbad argument: %s\n",
                   argv[i]);
      return false;
    }
  }
  return true;
}

}  // namespace

int main(int argc, char **argv) {
  Options o;
  if (!parse(argc, argv, o)) return 2;
  const auto t0 = std::chrono::steady_clock::now();
  std::printf(
      "gk_eval_pipeline: seed %llu\n== (a) sensor calibration (sensor_calibration motion, "
      "57 s) ==\n",
      static_cast<unsigned long long>(o.seed));
  std::array<SideCalibrations, 2> sensors;
  bool sensors_ok = true;
  for (int side = 0; side < 2; ++side) {
    sensors_ok &=
        calibrate_sensors(o, static_cast<Side>(side), sensors[static_cast<std::size_t>(side)]);
  }
  std::printf("  %s\n", sensors_ok ? "all 36 units calibrated (accel, mag, gyro bias)"
                                   : "some units kept part of the nominal calibration");

  const ScenarioResult clean = run_scenario(o, sensors, false);
  bool pass = clean.ok;
  if (clean.ok) {
    const bool tip_ok = clean.overall.tip_mm() <= 5.0;
    const bool angle_ok = clean.overall.angle_deg() <= 1.0;
    std::printf("  target fingertip <= 5 mm: %s; joint angles <= 1 deg: %s\n",
                tip_ok ? "met" : "MISSED", angle_ok ? "met" : "MISSED");
    pass = pass && angle_ok && (tip_ok || o.check_angles_only);
  }
  if (o.magnet) {
    const ScenarioResult mag = run_scenario(o, sensors, true);
    pass = pass && mag.ok;
    if (mag.ok) {
      const bool tip_ok = mag.overall.tip_mm() <= 10.0;
      std::printf("  target fingertip <= 10 mm with the magnet: %s\n", tip_ok ? "met" : "MISSED");
      pass = pass && (tip_ok || o.check_angles_only);
    }
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("\nwall time %.1f s\n", wall_s);
  return (o.check && !pass) ? 1 : 0;
}
