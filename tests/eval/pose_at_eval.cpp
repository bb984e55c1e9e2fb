// SPDX-License-Identifier: Apache-2.0
// gk_eval_pose_at: the pose at a requested time (device/pose_history.hpp, gk_device_get_pose_at)
// scored against the simulator's ground truth at that exact time (issue 23 targets).
//
//   gk_eval_pose_at [--check] [--seed N] [--duration S] [--rate HZ] [--motion NAME]
//
// Each side's simulated glove runs its motion (default: `default`) with the default sensor
// errors. Every frame's true pose (the simulator's FK at the frame's sample time: a perfect
// solver) goes into a PoseHistory with the joint rates of the glove's MEASURED gyroscopes,
// converted with the nominal datasheet scale (noise, bias, scale and cross-axis errors left in:
// the engine's online bias estimate would remove part of them). Scored from 6 s (after the
// calibration holds) to the end:
//  (a) interpolation: 4 random times strictly between each pair of frames, against the truth at
//      that time (truth_at), every joint: orientation error (deg) and position error (mm) RMS and
//      max, the fingertips' position separately;
//  (b) prediction at 0, 10, 20 and 50 ms past each frame (only that frame and the ones before it
//      in the history), against the truth then; beside it the error of holding the last pose
//      (no prediction), the baseline the prediction must beat;
//  (c) the fingertips' linear velocity against the truth's central difference (+-0.5 ms).
// The error of the solver itself is the pipeline's (gk_eval_pipeline); this isolates what the
// interpolation and the prediction add. --check: exit 1 when interpolation exceeds 0.5 deg or
// 1 mm RMS, or prediction at 20 ms exceeds 3 deg or 5 mm RMS.
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <string_view>

#include "calibration/sensor_model.hpp"
#include "device/pose_history.hpp"
#include "sim/glove_sim.hpp"
#include "support/raw_counts.hpp"

namespace {

using gk::device::HandPose;
using gk::device::HandVelocity;
using gk::device::PoseAtStatus;
using gk::device::PoseHistory;
using gk::skeleton::Joint;
using gk::skeleton::kJointCount;
using gk::skeleton::kSegmentCount;
using gk::skeleton::Side;
namespace cal = gk::calibration;

constexpr double kRadToDeg = 57.29577951308232;
constexpr std::array<Joint, 5> kTips = {Joint::ThumbTip, Joint::IndexTip, Joint::MiddleTip,
                                        Joint::RingTip, Joint::LittleTip};
constexpr std::array<int, 4> kAheadMs = {0, 10, 20, 50};
constexpr double kScoreFromS = 6.0;

struct Options {
  std::uint64_t seed = 1;
  double duration_s = 60.0;
  std::uint16_t rate_hz = 100;
  gk::sim::MotionKind motion = gk::sim::MotionKind::Default;
  bool check = false;
};

/// RMS and max of a set of errors.
struct Stat {
  double sum2 = 0.0;
  double max = 0.0;
  std::size_t n = 0;
  void add(double e) {
    sum2 += e * e;
    max = std::max(max, e);
    ++n;
  }
  void merge(const Stat &o) {
    sum2 += o.sum2;
    max = std::max(max, o.max);
    n += o.n;
  }
  double rms() const { return n ? std::sqrt(sum2 / double(n)) : NAN; }
};

/// Orientation (deg), position (mm) of all joints, fingertip position (mm).
struct PoseError {
  Stat deg, mm, tip_mm;
  void merge(const PoseError &o) {
    deg.merge(o.deg);
    mm.merge(o.mm);
    tip_mm.merge(o.tip_mm);
  }
};

HandPose pose_of(const gk::sim::SideFrame &f, gk_side side) {
  HandPose p;
  p.side = side;
  p.t_ns = static_cast<std::int64_t>(std::llround(f.t_s * 1e9));
  p.flags = GK_POSE_FLAG_ALL_VALID;
  p.measured_units = (1u << kSegmentCount) - 1;
  p.joint_angles_rad = f.q.rad;
  for (std::size_t j = 0; j < kJointCount; ++j) {
    p.joints[j].p_body_joint_m = f.pose.p_body_joint_m[j];
    p.joints[j].q_body_from_joint = f.pose.q_body_from_joint[j];
    p.joints[j].radius_m = f.pose.joint_radius_m[j];
    p.joints[j].valid = true;
  }
  return p;
}

void score(const HandPose &got, const gk::sim::SideFrame &truth, PoseError &e) {
  for (std::size_t j = 0; j < kJointCount; ++j) {
    const Eigen::Quaterniond d =
        truth.pose.q_body_from_joint[j].conjugate() * got.joints[j].q_body_from_joint;
    e.deg.add(2.0 * std::atan2(d.vec().norm(), std::fabs(d.w())) * kRadToDeg);
    e.mm.add((got.joints[j].p_body_joint_m - truth.pose.p_body_joint_m[j]).norm() * 1e3);
  }
  for (Joint tip : kTips) {
    const auto j = static_cast<std::size_t>(tip);
    e.tip_mm.add((got.joints[j].p_body_joint_m - truth.pose.p_body_joint_m[j]).norm() * 1e3);
  }
}

using gk::test::to_raw;

struct SideResult {
  PoseError interp;
  std::array<PoseError, kAheadMs.size()> predicted;
  std::array<PoseError, kAheadMs.size()> held;
  Stat tip_velocity_m_s;
  std::size_t refused = 0;
};

SideResult run_side(const Options &o, Side side) {
  gk::sim::SimConfig config;
  config.seed = o.seed;
  config.motion = o.motion;
  config.motion_duration_s = o.duration_s;
  config.rate_hz = o.rate_hz;
  config.realtime = false;
  gk::sim::GloveSim sim(config, side);
  cal::SensorRanges ranges;
  ranges.gyro = *cal::gyro_range_from_dps(sim.config().imu.ranges.gyro_range_dps);
  ranges.accel = *cal::accel_range_from_g(sim.config().imu.ranges.accel_range_g);
  const cal::UnitConversion nominal = cal::UnitConversion::from(cal::nominal_calibration(ranges));
  const gk_side gside = side == Side::Left ? GK_SIDE_LEFT : GK_SIDE_RIGHT;

  auto history = std::make_unique<PoseHistory>();
  std::mt19937_64 rng(o.seed * 7919 + static_cast<std::uint64_t>(side));
  std::uniform_real_distribution<double> between(0.02, 0.98);
  SideResult r;
  gk::sim::SideFrame frame;
  gk::sim::SideFrame truth;
  gk::sim::SideFrame truth_b;
  gk::device::Frame engine_frame;
  gk::device::JointRates rates;
  HandPose out;
  HandVelocity velocity;
  double prev_t_s = -1.0;
  const auto frames = static_cast<std::size_t>(o.duration_s * o.rate_hz);
  for (std::size_t i = 0; i < frames; ++i) {
    sim.next_frame(frame);
    const HandPose pose = pose_of(frame, gside);
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      cal::UnitSample si;
      cal::convert_unit(to_raw(frame.raw.units[s]), nominal, si);
      gk::device::FrameUnit &u = engine_frame.units[s];
      u.gyro_rad_s = si.gyro_rad_s;
      u.q_world_from_imu = frame.units[s].q_world_from_imu;
      u.flags =
          GK_UNIT_FLAG_ORIENTATION_VALID |
          ((si.saturated & cal::kGyroSaturated) ? std::uint32_t{GK_UNIT_FLAG_GYRO_SATURATED} : 0u);
    }
    gk::device::gyro_joint_rates(engine_frame, pose, sim.model(), sim.q_world_from_body(), rates);
    history->push(pose, rates);
    const bool scored = frame.t_s >= kScoreFromS && prev_t_s >= 0.0;
    if (scored) {
      // (a) between the previous frame and this one.
      for (int k = 0; k < 4; ++k) {
        const double t_s = prev_t_s + between(rng) * (frame.t_s - prev_t_s);
        const auto t_ns = static_cast<std::int64_t>(std::llround(t_s * 1e9));
        if (history->at(t_ns, out, &velocity).status != PoseAtStatus::Ok) {
          ++r.refused;
          continue;
        }
        sim.truth_at(static_cast<double>(t_ns) * 1e-9, truth);
        score(out, truth, r.interp);
        // (c) fingertip velocity against the truth's central difference.
        sim.truth_at(static_cast<double>(t_ns) * 1e-9 - 0.5e-3, truth_b);
        gk::sim::SideFrame truth_c;
        sim.truth_at(static_cast<double>(t_ns) * 1e-9 + 0.5e-3, truth_c);
        for (Joint tip : kTips) {
          const auto j = static_cast<std::size_t>(tip);
          const Eigen::Vector3d v_true =
              (truth_c.pose.p_body_joint_m[j] - truth_b.pose.p_body_joint_m[j]) / 1e-3;
          r.tip_velocity_m_s.add((velocity.joints[j].v_body_m_s - v_true).norm());
        }
      }
      // (b) ahead of this frame, the newest in the history.
      for (std::size_t a = 0; a < kAheadMs.size(); ++a) {
        const std::int64_t t_ns = pose.t_ns + std::int64_t{kAheadMs[a]} * 1'000'000;
        if (history->at(t_ns, out, nullptr).status != PoseAtStatus::Ok) {
          ++r.refused;
          continue;
        }
        sim.truth_at(static_cast<double>(t_ns) * 1e-9, truth);
        score(out, truth, r.predicted[a]);
        score(pose, truth, r.held[a]);
      }
    }
    prev_t_s = frame.t_s;
  }
  return r;
}

void print(const char *what, const PoseError &e) {
  std::printf(
      "  %-26s joints %6.3f deg rms (max %6.2f), %6.3f mm rms (max %6.2f); fingertips "
      "%6.3f mm rms\n",
      what, e.deg.rms(), e.deg.max, e.mm.rms(), e.mm.max, e.tip_mm.rms());
}

bool parse(int argc, char **argv, Options &o) {
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--check") {
      o.check = true;
    } else if (a == "--seed" && has_value) {
      o.seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--duration" && has_value) {
      o.duration_s = std::strtod(argv[++i], nullptr);
    } else if (a == "--rate" && has_value) {
      o.rate_hz = static_cast<std::uint16_t>(std::strtoul(argv[++i], nullptr, 10));
    } else if (a == "--motion" && has_value) {
      const auto m = gk::sim::motion_from_name(argv[++i]);
      if (!m) {
        std::fprintf(stderr, "gk_eval_pose_at: unknown motion '%s'\n", argv[i]);
        return false;
      }
      o.motion = *m;
    } else {
      std::fprintf(stderr,
                   "usage: gk_eval_pose_at [--check] [--seed N] [--duration S] [--rate HZ] "
                   "[--motion NAME]\n");
      return false;
    }
  }
  if (!(o.duration_s > kScoreFromS + 1.0) || o.rate_hz < gk::sim::kMinRateHz ||
      o.rate_hz > gk::sim::kMaxRateHz) {
    std::fprintf(stderr, "gk_eval_pose_at: --duration must exceed %.0f s, --rate be %u..%u\n",
                 kScoreFromS + 1.0, unsigned{gk::sim::kMinRateHz}, unsigned{gk::sim::kMaxRateHz});
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char **argv) {
  Options o;
  if (!parse(argc, argv, o)) return 2;
  std::printf(
      "gk_eval_pose_at: motion %s, %.0f s at %u Hz, seed %llu, both sides, default sensor "
      "errors; scored from %.0f s\n",
      std::string(gk::sim::motion_name(o.motion)).c_str(), o.duration_s, unsigned{o.rate_hz},
      static_cast<unsigned long long>(o.seed), kScoreFromS);
  SideResult all;
  for (Side side : {Side::Left, Side::Right}) {
    const SideResult r = run_side(o, side);
    all.interp.merge(r.interp);
    for (std::size_t a = 0; a < kAheadMs.size(); ++a) {
      all.predicted[a].merge(r.predicted[a]);
      all.held[a].merge(r.held[a]);
    }
    all.tip_velocity_m_s.merge(r.tip_velocity_m_s);
    all.refused += r.refused;
  }
  std::printf("(a) interpolation between frames (%zu random times):\n",
              all.interp.deg.n / kJointCount);
  print("interpolated", all.interp);
  std::printf("(b) prediction past the newest frame (hold = the newest pose unchanged):\n");
  for (std::size_t a = 0; a < kAheadMs.size(); ++a) {
    char label[64];
    std::snprintf(label, sizeof label, "%2d ms predicted", kAheadMs[a]);
    print(label, all.predicted[a]);
    std::snprintf(label, sizeof label, "%2d ms hold", kAheadMs[a]);
    print(label, all.held[a]);
  }
  std::printf("(c) fingertip linear velocity at interpolated times: %.4f m/s rms (max %.3f)\n",
              all.tip_velocity_m_s.rms(), all.tip_velocity_m_s.max);
  std::printf("refused requests: %zu (expected 0)\n", all.refused);
  if (!o.check) return 0;
  bool ok = all.refused == 0;
  const PoseError &p20 = all.predicted[2];
  const auto verdict = [&](const char *what, double value, double limit, const char *unit) {
    const bool pass = value <= limit;
    std::printf("check %-28s %.3f %s <= %.1f %s: %s\n", what, value, unit, limit, unit,
                pass ? "ok" : "MISSED");
    ok = ok && pass;
  };
  verdict("interpolation orientation", all.interp.deg.rms(), 0.5, "deg");
  verdict("interpolation position", all.interp.mm.rms(), 1.0, "mm");
  verdict("prediction 20 ms orientation", p20.deg.rms(), 3.0, "deg");
  verdict("prediction 20 ms position", p20.mm.rms(), 5.0, "mm");
  return ok ? 0 : 1;
}
