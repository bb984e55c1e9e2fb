// SPDX-License-Identifier: Apache-2.0
// Tests of the MPU9250/AK8963 model and the glove simulator's ground truth: gravity and earth
// field at rest, gyro integration against the true orientation, axes of the AK8963, saturation,
// quantisation, the 100 Hz magnetometer, noise levels and determinism.
#include "sim/imu.hpp"
#include "sim/glove_sim.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <stdexcept>

namespace gk::sim {
namespace {

using skeleton::Segment;
using skeleton::Side;

constexpr double kDeg = std::numbers::pi / 180.0;

SimConfig ideal_config() {
  SimConfig c;
  c.imu.sensor_errors = false;
  c.imu.noise_enabled = false;
  c.imu.mounting_errors = false;
  return c;
}

// Counts to SI with the nominal datasheet scales (what the SDK does before calibration).
struct Si {
  Eigen::Vector3d accel_m_s2;
  Eigen::Vector3d gyro_rad_s;
  Eigen::Vector3d mag_uT_mag_axes;
};
Si to_si(const gk_proto_raw_unit &u, const ImuRanges &r) {
  Si s;
  for (int i = 0; i < 3; ++i) {
    s.accel_m_s2(i) = u.accel_lsb[i] / r.accel_lsb_per_g() * kStandardGravity_m_s2;
    s.gyro_rad_s(i) = u.gyro_lsb[i] / r.gyro_lsb_per_dps() * kDeg;
    s.mag_uT_mag_axes(i) = u.mag_lsb[i] * kMagUtPerLsb;
  }
  return s;
}

// Advances @p sim to true time >= t_s and returns that frame.
void run_to(GloveSim &sim, double t_s, SideFrame &f) {
  do {
    sim.next_frame(f);
  } while (f.t_s < t_s);
}

TEST(SimImu, RejectsBadConfigurationWithAMessage) {
  SimConfig c;
  c.rate_hz = 20;
  EXPECT_NE(validate(c)->find("rate"), std::string::npos);
  EXPECT_THROW(GloveSim(c, Side::Right), std::invalid_argument);
  c = {};
  c.imu.ranges.gyro_range_dps = 300;
  EXPECT_NE(validate(c)->find("gyro range"), std::string::npos);
  c = {};
  c.body.hand_length_m = -1.0;
  EXPECT_NE(validate(c)->find("hand_length_m"), std::string::npos);
  c = {};
  c.imu.noise.accel_density_ug_rthz = std::nan("");
  EXPECT_TRUE(validate(c).has_value());
  c = {};
  EXPECT_FALSE(validate(c).has_value());
  GloveSim sim(c, Side::Left);
  EXPECT_THROW(sim.set_rate_hz(1001), std::invalid_argument);
}

TEST(SimImu, AtRestReadsGravityAndTheEarthField) {
  // The N-pose hold of the calibration motion: 1.5 .. 4.0 s, perfectly still.
  SimConfig c = ideal_config();
  c.motion = MotionKind::Calibration;
  for (Side side : {Side::Left, Side::Right}) {
    GloveSim sim(c, side);
    SideFrame f;
    run_to(sim, 2.5, f);
    for (std::size_t s = 0; s < skeleton::kSegmentCount; ++s) {
      const Si si = to_si(f.raw.units[s], c.imu.ranges);
      EXPECT_NEAR(si.accel_m_s2.norm(), 9.81, 0.01) << s;      // 1 LSB = 0.0048 m/s^2
      EXPECT_NEAR(si.mag_uT_mag_axes.norm(), 50.0, 0.3) << s;  // 1 LSB = 0.15 uT
      EXPECT_LT(si.gyro_rad_s.norm(), 0.1 * kDeg);
      EXPECT_NEAR(f.units[s].sample.accel_m_s2.norm(), 9.81, 1e-6);
      EXPECT_LT(f.units[s].sample.gyro_rad_s.norm(), 1e-9);
      // The true sample is gravity and field rotated by the true orientation.
      const Eigen::Quaterniond q_imu_from_world = f.units[s].q_world_from_imu.conjugate();
      EXPECT_LT(
          (f.units[s].sample.accel_m_s2 - q_imu_from_world * Eigen::Vector3d(0, 0, 9.81)).norm(),
          1e-6);
      // Dip: the field points 65 deg below the horizontal.
      const Eigen::Vector3d up_imu = f.units[s].sample.accel_m_s2.normalized();
      const double angle = std::acos(f.units[s].sample.mag_uT.normalized().dot(up_imu));
      EXPECT_NEAR(angle, (90.0 + 65.0) * kDeg, 1e-6);
    }
  }
}

TEST(SimImu, WithErrorsTheTrueErrorsExplainTheCounts) {
  // Default errors and noise: the norm is off by up to the error sizes; undoing the documented
  // error model with the ground-truth errors gives gravity and the field back within the noise.
  SimConfig c;
  c.motion = MotionKind::Calibration;
  GloveSim sim(c, Side::Right);
  SideFrame f;
  run_to(sim, 2.5, f);
  int off = 0;
  for (int s = 0; s < skeleton::kSegmentCount; ++s) {
    const Si si = to_si(f.raw.units[static_cast<std::size_t>(s)], c.imu.ranges);
    const UnitErrors &e = sim.unit(static_cast<Segment>(s)).errors();
    EXPECT_NEAR(si.accel_m_s2.norm(), 9.81, 9.81 * 0.12 + 1.6);
    if (std::abs(si.accel_m_s2.norm() - 9.81) > 0.05) ++off;
    const Eigen::Vector3d accel = e.accel_gain.inverse() * (si.accel_m_s2 - e.accel_bias_m_s2);
    EXPECT_NEAR(accel.norm(), 9.81, 0.08);
    const Eigen::Vector3d mag =
        R_mag_from_imu().transpose() *
        (e.mag_soft_iron.inverse() * (si.mag_uT_mag_axes - e.mag_hard_iron_uT));
    EXPECT_NEAR(mag.norm(), 50.0, 2.0);
    EXPECT_LT((mag - f.units[static_cast<std::size_t>(s)].sample.mag_uT).norm(), 2.5);
    const Eigen::Vector3d gyro =
        e.gyro_gain.inverse() *
        (si.gyro_rad_s - f.units[static_cast<std::size_t>(s)].gyro_bias_rad_s);
    EXPECT_LT(gyro.norm(), 0.6 * kDeg);
  }
  EXPECT_GT(off, 9);  // errors are really there
}

Eigen::Quaterniond exp_q(const Eigen::Vector3d &rv) {
  const double a = rv.norm();
  if (a < 1e-15) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(a, rv / a));
}

TEST(SimImu, GyroIntegratesToTheTrueOrientationChange) {
  SimConfig c = ideal_config();
  c.motion = MotionKind::Default;  // sensor-calibration sweep from 12 s on: fast, large turns
  c.rate_hz = 1000;
  GloveSim sim(c, Side::Left);
  SideFrame f;
  sim.skip_to_device_us(sim.device_us_at(20.0));  // into the sweep, without computing the frames
  sim.next_frame(f);
  std::array<Eigen::Quaterniond, skeleton::kSegmentCount> q_true_start, q_exact, q_counts;
  std::array<Eigen::Vector3d, skeleton::kSegmentCount> w_exact_prev, w_counts_prev;
  for (std::size_t s = 0; s < skeleton::kSegmentCount; ++s) {
    q_true_start[s] = q_exact[s] = q_counts[s] = f.units[s].q_world_from_imu;
    w_exact_prev[s] = f.units[s].sample.gyro_rad_s;
    w_counts_prev[s] = to_si(f.raw.units[s], c.imu.ranges).gyro_rad_s;
  }
  double t_prev = f.t_s;
  double turned = 0.0;
  for (int k = 0; k < 2000; ++k) {
    sim.next_frame(f);
    const double dt = f.t_s - t_prev;
    t_prev = f.t_s;
    for (std::size_t s = 0; s < skeleton::kSegmentCount; ++s) {
      const Eigen::Vector3d w_exact = f.units[s].sample.gyro_rad_s;
      const Eigen::Vector3d w_counts = to_si(f.raw.units[s], c.imu.ranges).gyro_rad_s;
      // Trapezoidal body-rate integration: q <- q exp(dt (w_k + w_k+1) / 2).
      q_exact[s] = (q_exact[s] * exp_q(0.5 * dt * (w_exact_prev[s] + w_exact))).normalized();
      q_counts[s] = (q_counts[s] * exp_q(0.5 * dt * (w_counts_prev[s] + w_counts))).normalized();
      w_exact_prev[s] = w_exact;
      w_counts_prev[s] = w_counts;
    }
  }
  for (std::size_t s = 0; s < skeleton::kSegmentCount; ++s) {
    const Eigen::Quaterniond &q_true = f.units[s].q_world_from_imu;
    turned = std::max(turned, q_true.angularDistance(q_true_start[s]));
    EXPECT_LT(q_exact[s].angularDistance(q_true), 0.02 * kDeg) << s;
    EXPECT_LT(q_counts[s].angularDistance(q_true), 0.3 * kDeg) << s;
  }
  EXPECT_GT(turned, 30.0 * kDeg);  // the test did turn the units
}

TEST(SimImu, MagnetometerUsesTheAk8963AxesAndUpdatesAt100Hz) {
  ImuUnit unit(UnitErrors{}, NoiseParams{}, ImuRanges{}, false, 1);
  ImuSample truth;
  truth.mag_uT = Eigen::Vector3d(30.0, -15.0, 45.0);  // IMU axes
  gk_proto_raw_unit out{};
  unit.measure(truth, 1000.0, true, out);
  EXPECT_EQ(out.mag_lsb[0], -100);  // mag x = accel y = -15 uT / 0.15 uT
  EXPECT_EQ(out.mag_lsb[1], 200);   // mag y = accel x = 30 uT
  EXPECT_EQ(out.mag_lsb[2], -300);  // mag z = -accel z
  EXPECT_EQ(out.status & GK_PROTO_UNIT_MAG_NOT_READY, 0);
  truth.mag_uT = Eigen::Vector3d(1.0, 1.0, 1.0);
  unit.measure(truth, 1000.0, false, out);  // held between updates
  EXPECT_EQ(out.mag_lsb[1], 200);
  EXPECT_NE(out.status & GK_PROTO_UNIT_MAG_NOT_READY, 0);
}

TEST(SimImu, MagnetometerHoldsBetweenItsUpdatesInTheFrameStream) {
  SimConfig c = ideal_config();
  c.rate_hz = 1000;
  GloveSim sim(c, Side::Right);
  SideFrame f;
  int fresh = 0;
  const int frames = 1000;
  for (int k = 0; k < frames; ++k) {
    sim.next_frame(f);
    if ((f.raw.units[0].status & GK_PROTO_UNIT_MAG_NOT_READY) == 0) ++fresh;
  }
  // 1 s of device clock (+20 ppm): 100 magnetometer samples, +-1 at the ends.
  EXPECT_NEAR(fresh, 100, 1);
  c.rate_hz = 50;
  GloveSim slow(c, Side::Right);
  for (int k = 0; k < 50; ++k) {
    slow.next_frame(f);
    EXPECT_EQ(f.raw.units[3].status & GK_PROTO_UNIT_MAG_NOT_READY, 0);
  }
}

TEST(SimImu, QuantisesAndSaturatesWithStatusBits) {
  ImuRanges ranges;  // +-2000 deg/s, +-16 g
  ImuUnit unit(UnitErrors{}, NoiseParams{}, ranges, false, 1);
  ImuSample truth;
  truth.gyro_rad_s = Eigen::Vector3d(1.0 * kDeg, -100.0 * kDeg, 0.01 * kDeg);
  truth.accel_m_s2 = Eigen::Vector3d(kStandardGravity_m_s2, 0.0, -0.5 * kStandardGravity_m_s2);
  gk_proto_raw_unit out{};
  unit.measure(truth, 100.0, true, out);
  EXPECT_EQ(out.gyro_lsb[0], 16);  // 16.4 LSB/(deg/s), rounded
  EXPECT_EQ(out.gyro_lsb[1], -1640);
  EXPECT_EQ(out.gyro_lsb[2], 0);
  EXPECT_EQ(out.accel_lsb[0], 2048);
  EXPECT_EQ(out.accel_lsb[2], -1024);
  EXPECT_EQ(out.status & (GK_PROTO_UNIT_GYRO_SATURATED | GK_PROTO_UNIT_ACCEL_SATURATED), 0);

  truth.gyro_rad_s = Eigen::Vector3d(2500.0 * kDeg, -2500.0 * kDeg, 0.0);
  truth.accel_m_s2 = Eigen::Vector3d(0.0, -20.0 * kStandardGravity_m_s2, 0.0);
  truth.mag_uT = Eigen::Vector3d(0.0, 6000.0, 0.0);
  unit.measure(truth, 100.0, true, out);
  EXPECT_EQ(out.gyro_lsb[0], 32767);
  EXPECT_EQ(out.gyro_lsb[1], -32768);
  EXPECT_EQ(out.accel_lsb[1], -32768);
  EXPECT_NE(out.status & GK_PROTO_UNIT_GYRO_SATURATED, 0);
  EXPECT_NE(out.status & GK_PROTO_UNIT_ACCEL_SATURATED, 0);
  EXPECT_NE(out.status & GK_PROTO_UNIT_MAG_OVERFLOW, 0);
  EXPECT_EQ(out.mag_lsb[0], 32760);  // AK8963 16-bit limit

  // A smaller range saturates sooner: +-250 deg/s at 131 LSB/(deg/s).
  ImuRanges small;
  small.gyro_range_dps = 250;
  small.accel_range_g = 2;
  ImuUnit fine(UnitErrors{}, NoiseParams{}, small, false, 1);
  truth = {};
  truth.gyro_rad_s = Eigen::Vector3d(1.0 * kDeg, 300.0 * kDeg, 0.0);
  truth.accel_m_s2 = Eigen::Vector3d(0.0, 0.0, kStandardGravity_m_s2);
  fine.measure(truth, 100.0, true, out);
  EXPECT_EQ(out.gyro_lsb[0], 131);
  EXPECT_EQ(out.gyro_lsb[1], 32767);
  EXPECT_EQ(out.accel_lsb[2], 16384);
  EXPECT_NE(out.status & GK_PROTO_UNIT_GYRO_SATURATED, 0);
}

TEST(SimImu, NoiseHasTheDatasheetDensity) {
  ImuUnit unit(UnitErrors{}, NoiseParams{}, ImuRanges{}, true, 5);
  NoiseParams walkless;
  walkless.gyro_bias_walk_dps_rts = 0.0;
  ImuUnit still(UnitErrors{}, walkless, ImuRanges{}, true, 5);
  ImuSample truth;
  truth.accel_m_s2 = Eigen::Vector3d(0, 0, 9.81);
  truth.mag_uT = Eigen::Vector3d(20, 0, -45);
  const double rate = 200.0;
  constexpr int n = 20000;
  double sum_g = 0, sum_g2 = 0, sum_a = 0, sum_a2 = 0, sum_m = 0, sum_m2 = 0;
  gk_proto_raw_unit out{};
  for (int k = 0; k < n; ++k) {
    still.measure(truth, rate, true, out);
    const double g = out.gyro_lsb[0] / 16.4;           // deg/s
    const double a = out.accel_lsb[0] / 2048.0 * 1e6;  // micro-g
    const double m = out.mag_lsb[0] * kMagUtPerLsb;    // uT
    sum_g += g, sum_g2 += g * g, sum_a += a, sum_a2 += a * a, sum_m += m, sum_m2 += m * m;
  }
  const auto sd = [](double s, double s2) { return std::sqrt(s2 / n - (s / n) * (s / n)); };
  // sigma = density * sqrt(rate / 2), quantisation adds LSB^2/12.
  const double sigma_g = std::hypot(0.01 * std::sqrt(rate / 2), (1 / 16.4) / std::sqrt(12.0));
  const double sigma_a = std::hypot(300.0 * std::sqrt(rate / 2), (1e6 / 2048) / std::sqrt(12.0));
  const double sigma_m = std::hypot(0.45, 0.15 / std::sqrt(12.0));
  EXPECT_NEAR(sd(sum_g, sum_g2), sigma_g, 0.1 * sigma_g);
  EXPECT_NEAR(sd(sum_a, sum_a2), sigma_a, 0.1 * sigma_a);
  EXPECT_NEAR(sd(sum_m, sum_m2), sigma_m, 0.1 * sigma_m);
  // The bias walks: after 100 s at 0.005 deg/s/sqrt(s) it moved by about 0.05 deg/s per axis.
  for (int k = 0; k < 20000; ++k) unit.measure(truth, rate, true, out);
  const double moved_dps = unit.gyro_bias_rad_s().norm() / kDeg;
  EXPECT_GT(moved_dps, 0.005);
  EXPECT_LT(moved_dps, 0.3);
}

TEST(SimGlove, DeterministicForASeedAndSidesDiffer) {
  SimConfig c;
  c.motion_duration_s = 60.0;
  GloveSim a(c, Side::Right);
  GloveSim b(c, Side::Right);
  GloveSim l(c, Side::Left);
  c.seed = 2;
  GloveSim other(c, Side::Right);
  auto fa = std::make_unique<SideFrame>();
  auto fb = std::make_unique<SideFrame>();
  auto fl = std::make_unique<SideFrame>();
  auto fo = std::make_unique<SideFrame>();
  int differ_l = 0;
  int differ_o = 0;
  for (int k = 0; k < 300; ++k) {
    a.next_frame(*fa);
    b.next_frame(*fb);
    l.next_frame(*fl);
    other.next_frame(*fo);
    ASSERT_EQ(fa->raw.seq, static_cast<std::uint32_t>(k));
    ASSERT_EQ(fa->raw.t_us, fb->raw.t_us);
    for (std::size_t s = 0; s < skeleton::kSegmentCount; ++s) {
      for (int i = 0; i < 3; ++i) {
        ASSERT_EQ(fa->raw.units[s].accel_lsb[i], fb->raw.units[s].accel_lsb[i]);
        ASSERT_EQ(fa->raw.units[s].gyro_lsb[i], fb->raw.units[s].gyro_lsb[i]);
        ASSERT_EQ(fa->raw.units[s].mag_lsb[i], fb->raw.units[s].mag_lsb[i]);
        differ_l += fa->raw.units[s].accel_lsb[i] != fl->raw.units[s].accel_lsb[i];
        differ_o += fa->raw.units[s].accel_lsb[i] != fo->raw.units[s].accel_lsb[i];
      }
      ASSERT_EQ(fa->raw.units[s].status, fb->raw.units[s].status);
    }
  }
  EXPECT_GT(differ_l, 1000);
  EXPECT_GT(differ_o, 1000);
}

TEST(SimGlove, TruthIsConsistentWithTheModelAndTheMounting) {
  SimConfig c;
  GloveSim sim(c, Side::Left);
  SideFrame f;
  sim.skip_to_device_us(sim.device_us_at(20.0));
  sim.next_frame(f);
  EXPECT_NEAR(f.t_s, 20.0, 1e-5);
  for (int s = 0; s < skeleton::kSegmentCount; ++s) {
    const auto ss = static_cast<std::size_t>(s);
    const Mounting &m = sim.mounting(static_cast<Segment>(s));
    const Eigen::Quaterniond q =
        sim.q_world_from_body() * f.pose.q_body_from_segment[ss] * m.q_segment_from_imu;
    EXPECT_LT(q.angularDistance(f.units[ss].q_world_from_imu), 1e-9);
    const Eigen::Vector3d p =
        f.pose.p_body_segment_m[ss] + f.pose.q_body_from_segment[ss] * m.p_segment_imu_m;
    EXPECT_LT((p - f.units[ss].p_body_imu_m).norm(), 1e-12);
    // Mounting: within a few degrees of the nominal one, on the back of the segment.
    const Mounting nominal = nominal_mounting(sim.model(), static_cast<Segment>(s));
    EXPECT_LT(m.q_segment_from_imu.angularDistance(nominal.q_segment_from_imu), 7.0 * kDeg);
    EXPECT_GT(m.q_segment_from_imu.angularDistance(nominal.q_segment_from_imu), 0.0);
  }
  // Frames advance at the rate on the device clock; true time runs slower by the drift.
  SideFrame g;
  sim.next_frame(g);
  EXPECT_EQ(g.raw.t_us - f.raw.t_us, 10000u);
  EXPECT_NEAR(g.t_s - f.t_s, 0.01 / (1.0 - 12e-6), 1e-9);
}

TEST(SimGlove, MagnetNearTheHandDisturbsOnlyTheHandUnits) {
  SimConfig c = ideal_config();
  c.motion = MotionKind::Calibration;
  c.environment.magnet.enabled = true;
  GloveSim sim(c, Side::Right);
  SideFrame f;
  run_to(sim, 2.5, f);
  EXPECT_NEAR(f.units[static_cast<std::size_t>(Segment::UpperArm)].sample.mag_uT.norm(), 50.0,
              1e-9);
  EXPECT_NEAR(f.units[static_cast<std::size_t>(Segment::Forearm)].sample.mag_uT.norm(), 50.0, 1e-9);
  const double hand = f.units[static_cast<std::size_t>(Segment::Hand)].sample.mag_uT.norm();
  EXPECT_GT(std::abs(hand - 50.0), 3.0);
}

TEST(SimGlove, BodySwayMovesTheShouldersAndTheSensorsFeelIt) {
  SimConfig c = ideal_config();
  c.motion = MotionKind::Calibration;
  c.environment.sway.amplitude_rad = 0.03;
  c.environment.sway.amplitude_m = 0.02;
  GloveSim sway(c, Side::Right);
  c.environment.sway = {};
  GloveSim still(c, Side::Right);
  SideFrame a;
  SideFrame b;
  sway.truth_at(0.0, a);  // no sway at calibration time zero
  still.truth_at(0.0, b);
  const auto shoulder = static_cast<std::size_t>(skeleton::Joint::Shoulder);
  EXPECT_LT((a.pose.p_body_joint_m[shoulder] - b.pose.p_body_joint_m[shoulder]).norm(), 1e-12);
  sway.truth_at(2.7, a);  // in the N-pose hold: only the torso moves
  still.truth_at(2.7, b);
  EXPECT_GT((a.pose.p_body_joint_m[shoulder] - b.pose.p_body_joint_m[shoulder]).norm(), 0.003);
  const auto hand = static_cast<std::size_t>(Segment::Hand);
  EXPECT_GT(a.units[hand].sample.gyro_rad_s.norm(), 0.01);
  EXPECT_LT(b.units[hand].sample.gyro_rad_s.norm(), 1e-9);
  // Joint angles are the same: sway is a motion of the whole body, not of a joint.
  EXPECT_EQ(a.q.rad, b.q.rad);
}

TEST(SimGlove, MagnetFixedInTheRoomDisturbsByDistance) {
  SimConfig c = ideal_config();
  c.motion = MotionKind::Calibration;
  c.environment.magnet.enabled = true;
  c.environment.magnet.attached_to_hand = false;
  GloveSim sim(c, Side::Right);
  SideFrame f;
  // Right hand in the N-pose hangs near (0.18, -0.75, 0); put the magnet 5 cm beside it.
  sim.truth_at(2.7, f);
  const auto hand = static_cast<std::size_t>(Segment::Hand);
  const double undisturbed = f.units[hand].sample.mag_uT.norm();
  EXPECT_NEAR(undisturbed, 50.0, 1.0);  // the default magnet position is near the body origin
  c.environment.magnet.p_m = f.units[hand].p_body_imu_m + Eigen::Vector3d(0.05, 0.0, 0.0);
  GloveSim near(c, Side::Right);
  near.truth_at(2.7, f);
  EXPECT_GT(std::abs(f.units[hand].sample.mag_uT.norm() - 50.0), 5.0);
}

}  // namespace
}  // namespace gk::sim
