// SPDX-License-Identifier: Apache-2.0
// Online gyro bias (eq. 9): rest detected automatically mid-stream, bias within 0.05 deg/s after
// 2 s at rest, and a changed bias followed at the next rest.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "calibration/gyro_bias.hpp"
#include "calibration/synthetic.hpp"

namespace gk::calibration {
namespace {

using test::kDeg;
using test::Rng;

// Calibrated gyro and accel of a unit (scale errors already removed) with datasheet noise and a
// bias. Motion: smooth random rotation of tens of deg/s, gravity turning with it.
struct GyroStream {
  double rate_hz = 200;
  Eigen::Vector3d bias_rad_s;
  Eigen::Quaterniond q_world_from_imu = Eigen::Quaterniond::Identity();
  /// Rate while not "moving": zero (still) or a slow turn below the rest detector's 2 deg/s gate.
  Eigen::Vector3d slow_rad_s = Eigen::Vector3d::Zero();
  Rng rng;
  double t = 0;
  explicit GyroStream(unsigned seed) : rng(seed) {
    bias_rad_s = Eigen::Vector3d(rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-3, 3)) * kDeg;
  }
  void sample(bool moving, Eigen::Vector3d &gyro, Eigen::Vector3d &accel) {
    const double dt = 1.0 / rate_hz;
    Eigen::Vector3d w = slow_rad_s;
    if (moving) {
      w = Eigen::Vector3d(60 * std::sin(2.1 * t), 45 * std::sin(1.7 * t + 1),
                          50 * std::cos(1.3 * t)) *
          kDeg;
    }
    if (w.norm() > 0.0) {
      q_world_from_imu =
          (q_world_from_imu * Eigen::Quaterniond(Eigen::AngleAxisd(w.norm() * dt, w.normalized())))
              .normalized();
    }
    t += dt;
    const double sg = test::white_sigma(test::kGyroNoiseDensity_dps_rtHz * kDeg, rate_hz);
    const double sa =
        test::white_sigma(test::kAccelNoiseDensity_g_rtHz * kStandardGravity_m_s2, rate_hz);
    gyro = w + bias_rad_s + rng.gauss3(sg);
    accel = q_world_from_imu.conjugate() * test::rest_specific_force_enu() + rng.gauss3(sa);
  }
};

GyroBiasParams params_at(double rate_hz) {
  GyroBiasParams p;
  p.rest.sample_rate_hz = rate_hz;
  return p;
}

TEST(GyroBias, ConvergesWithin005DegPerSecondAfter2sAtRest) {
  for (unsigned seed = 1; seed <= 10; ++seed) {
    GyroStream stream(seed);
    GyroBiasEstimator est(params_at(stream.rate_hz));
    Eigen::Vector3d g, a;
    for (int i = 0; i < 400; ++i) {  // 2 s at 200 Hz
      stream.sample(false, g, a);
      est.update(g, a);
    }
    const double err_dps = (est.bias_rad_s() - stream.bias_rad_s).norm() / kDeg;
    std::printf("[figure] gyro bias seed %u: true |b| %.2f deg/s, error after 2 s %.4f deg/s\n",
                seed, stream.bias_rad_s.norm() / kDeg, err_dps);
    EXPECT_TRUE(est.at_rest());
    EXPECT_LT(err_dps, 0.05);
  }
}

TEST(GyroBias, RestDetectedMidStreamAndChangedBiasFollowed) {
  GyroStream stream(42);
  GyroBiasEstimator est(params_at(stream.rate_hz));
  Eigen::Vector3d g, a;
  const int n = static_cast<int>(stream.rate_hz);
  struct Phase {
    bool moving;
    double seconds;
  };
  const Phase phases[] = {{true, 3}, {false, 3}, {true, 3}, {false, 3}, {true, 2}};
  std::vector<double> errors_dps;
  for (std::size_t p = 0; p < std::size(phases); ++p) {
    if (p == 3) stream.bias_rad_s += Eigen::Vector3d(1.5, -0.8, 0.6) * kDeg;  // warmed up
    const int len = static_cast<int>(phases[p].seconds * n);
    int rest_count = 0, first_rest = -1;
    for (int i = 0; i < len; ++i) {
      stream.sample(phases[p].moving, g, a);
      if (est.update(g, a)) {
        ++rest_count;
        if (first_rest < 0) first_rest = i;
      }
      if (!phases[p].moving && i == 2 * n - 1) {
        errors_dps.push_back((est.bias_rad_s() - stream.bias_rad_s).norm() / kDeg);
      }
    }
    if (phases[p].moving) {
      // Rest is never declared in motion except during the window that still holds the rest.
      EXPECT_LT(rest_count, n / 10) << "phase " << p;
    } else {
      ASSERT_GE(first_rest, 0) << "no rest detected in phase " << p;
      std::printf("[figure] rest phase %zu detected after %.3f s\n", p,
                  first_rest / stream.rate_hz);
      EXPECT_LT(first_rest, n * 6 / 10);  // within 0.6 s (window 0.25 s + hold 0.25 s)
      EXPECT_GT(rest_count, len - n * 6 / 10);
    }
  }
  ASSERT_EQ(errors_dps.size(), 2u);
  std::printf(
      "[figure] bias error 2 s into rest 1: %.4f deg/s, into rest 2 (bias changed by "
      "1.8 deg/s): %.4f deg/s\n",
      errors_dps[0], errors_dps[1]);
  EXPECT_LT(errors_dps[0], 0.05);
  EXPECT_LT(errors_dps[1], 0.05);
  EXPECT_EQ(est.state().rest_periods, 2u);
}

TEST(GyroBias, SmallDriftBlendsInsteadOfRestarting) {
  // A drift below the jump threshold keeps the long memory: the estimate after a second rest is
  // the average of both, not only the second.
  GyroStream stream(7);
  GyroBiasEstimator est(params_at(stream.rate_hz));
  Eigen::Vector3d g, a;
  for (int i = 0; i < 600; ++i) {
    stream.sample(false, g, a);
    est.update(g, a);
  }
  const double weight_before = est.state().weight;
  for (int i = 0; i < 200; ++i) {
    stream.sample(true, g, a);
    est.update(g, a);
  }
  stream.bias_rad_s += Eigen::Vector3d(0.02, 0, 0) * kDeg;
  for (int i = 0; i < 120; ++i) {
    stream.sample(false, g, a);
    est.update(g, a);
  }
  EXPECT_GT(est.state().weight, weight_before);
  EXPECT_LT((est.bias_rad_s() - stream.bias_rad_s).norm() / kDeg, 0.05);
}

// Unit axis horizontal in the IMU frame of the stream's current orientation.
Eigen::Vector3d horizontal_imu_axis(const GyroStream &stream) {
  const Eigen::Vector3d up_imu = stream.q_world_from_imu.conjugate() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d any =
      std::fabs(up_imu.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return up_imu.cross(any).normalized();
}

TEST(GyroBias, SlowTurnBelowTheRestGateIsNotTakenForABiasChange) {
  // A resting arm sways at 1-3 deg/s (the simulator's `rest` block), and a smooth move ends with
  // seconds below 2 deg/s: the rest gates pass both. Such a window mean must not replace a known
  // bias (it did: the pipeline evaluation's seeds 3 and 4 learned 2 deg/s "biases" and lost
  // 5-8 deg of tilt). Two cases: a steady 1.5 deg/s turn and a 0.15 Hz sway of 1.6 deg/s peak
  // rate, both about an axis that is horizontal at the start.
  for (int sway = 0; sway < 2; ++sway) {
    GyroStream stream(11);
    stream.rate_hz = 100;
    GyroBiasEstimator est(params_at(stream.rate_hz));
    Eigen::Vector3d g, a;
    for (int i = 0; i < 300; ++i) {  // 3 s still: the bias is learned
      stream.sample(false, g, a);
      est.update(g, a);
    }
    for (int i = 0; i < 100; ++i) {  // 1 s of motion
      stream.sample(true, g, a);
      est.update(g, a);
    }
    const Eigen::Vector3d axis = horizontal_imu_axis(stream);
    int rest_samples = 0;
    double worst_dps = 0.0;
    for (int i = 0; i < 1000; ++i) {  // 10 s of slow turning
      const double t_s = i / stream.rate_hz;
      const double rate_dps =
          sway ? 1.6 * std::cos(2.0 * 3.14159265358979323846 * 0.15 * t_s) : 1.5;
      stream.slow_rad_s = axis * rate_dps * kDeg;
      stream.sample(false, g, a);
      rest_samples += est.update(g, a) ? 1 : 0;
      worst_dps = std::max(worst_dps, (est.bias_rad_s() - stream.bias_rad_s).norm() / kDeg);
    }
    std::printf(
        "[figure] %s: %d of 1000 samples passed the rest gates, worst bias error "
        "%.4f deg/s\n",
        sway ? "0.15 Hz sway" : "steady 1.5 deg/s turn", rest_samples, worst_dps);
    EXPECT_GT(rest_samples, 100) << "the case must pass the rest gates to test anything";
    EXPECT_LT(worst_dps, 0.05);
  }
}

TEST(GyroBias, ChangeAboutTheVerticalIsKeptOut) {
  // A bias change along the vertical turns no gravity: at rest it looks exactly like a slow turn
  // about the vertical, so the old estimate is kept (it is followed at a rest in another
  // orientation, see RestDetectedMidStreamAndChangedBiasFollowed).
  GyroStream stream(12);
  stream.rate_hz = 100;
  GyroBiasEstimator est(params_at(stream.rate_hz));
  Eigen::Vector3d g, a;
  for (int i = 0; i < 300; ++i) {
    stream.sample(false, g, a);
    est.update(g, a);
  }
  const Eigen::Vector3d before = est.bias_rad_s();
  const Eigen::Vector3d up_imu = stream.q_world_from_imu.conjugate() * Eigen::Vector3d::UnitZ();
  stream.bias_rad_s += up_imu * (1.0 * kDeg);
  for (int i = 0; i < 300; ++i) {
    stream.sample(false, g, a);
    EXPECT_TRUE(est.update(g, a) || i < 60) << i;  // still at rest, within 2 deg/s of the bias
  }
  EXPECT_LT((est.bias_rad_s() - before).norm() / kDeg, 0.02);
}

TEST(GyroBias, AnUncalibratedOffsetOfFiveDegPerSecondPerAxisIsLearntAtTheFirstHold) {
  // A factory-fresh MPU9250 (zero-rate offset tolerance +-5 deg/s per axis, 8.7 deg/s in norm):
  // the hold is found from what the offset cannot fake (the spreads, |accel|, gravity's
  // direction), never from the mean rate, and the offset is learnt from it (issue 19).
  for (const double sign : {1.0, -1.0}) {
    GyroStream stream(21);
    stream.rate_hz = 100;
    stream.bias_rad_s = Eigen::Vector3d(5.0, -5.0, 5.0) * (sign * kDeg);
    GyroBiasEstimator est(params_at(stream.rate_hz));
    Eigen::Vector3d g, a;
    for (int i = 0; i < 200; ++i) {  // 2 s of motion: no rest
      stream.sample(true, g, a);
      EXPECT_FALSE(est.update(g, a) && i > 30) << i;
    }
    int first_rest = -1;
    for (int i = 0; i < 200; ++i) {  // 2 s still
      stream.sample(false, g, a);
      if (est.update(g, a) && first_rest < 0) first_rest = i;
    }
    ASSERT_GE(first_rest, 0) << "an 8.7 deg/s offset kept the hold from being seen";
    EXPECT_LT(first_rest, 60);  // window 0.25 s + 0.25 s
    const double error_dps = (est.bias_rad_s() - stream.bias_rad_s).norm() / kDeg;
    std::printf("[figure] 8.7 deg/s offset: rest after %.2f s, bias error after 2 s %.4f deg/s\n",
                first_rest / stream.rate_hz, error_dps);
    EXPECT_LT(error_dps, 0.05);
    EXPECT_EQ(est.state().adoptions, 1u);
  }
}

TEST(GyroBias, ASteadyTurnAboutAHorizontalAxisIsNoHold) {
  // A 3 deg/s turn about an axis horizontal at the start has the gyro and accelerometer spreads
  // of a hold; gravity's direction turning in the IMU frame gives it away, so the turn is never
  // taken for the first estimate of an unknown bias.
  GyroStream stream(22);
  stream.rate_hz = 100;
  GyroBiasEstimator est(params_at(stream.rate_hz));
  const Eigen::Vector3d axis = horizontal_imu_axis(stream);
  stream.slow_rad_s = axis * (3.0 * kDeg);
  Eigen::Vector3d g, a;
  int rest = 0;
  int tilt_failures = 0;
  for (int i = 0; i < 500; ++i) {
    stream.sample(false, g, a);
    rest += est.update(g, a) ? 1 : 0;
    tilt_failures += est.detector().statistics().failure == RestStatistics::Failure::Tilt;
  }
  EXPECT_EQ(rest, 0);
  EXPECT_FALSE(est.state().known);
  EXPECT_GT(tilt_failures, 400) << "refused for the turn of gravity, not by chance";
  std::printf("[figure] 3 deg/s horizontal turn: gravity turns at %.2f deg/s in the window\n",
              est.detector().statistics().tilt_rate_rad_s / kDeg);
}

TEST(GyroBias, ASlowTurnTakenForTheFirstEstimateIsCorrectedAtTheNextHold) {
  // The worst case the stillness tests let through: a steady 1.5 deg/s turn about the vertical
  // (gravity does not move) at the very start is taken for the unknown bias. The next real hold
  // deviates by 1.5 deg/s; it is adopted after jump_confirm_s once it is held in an orientation
  // where that deviation would have turned gravity (a bias is fixed in the IMU frame).
  GyroStream stream(23);
  stream.rate_hz = 100;
  GyroBiasEstimator est(params_at(stream.rate_hz));
  const Eigen::Vector3d up_imu = stream.q_world_from_imu.conjugate() * Eigen::Vector3d::UnitZ();
  stream.slow_rad_s = up_imu * (1.5 * kDeg);
  Eigen::Vector3d g, a;
  for (int i = 0; i < 150; ++i) {
    stream.sample(false, g, a);
    est.update(g, a);
  }
  ASSERT_TRUE(est.state().known);
  const double poisoned_dps = (est.bias_rad_s() - stream.bias_rad_s).norm() / kDeg;
  EXPECT_GT(poisoned_dps, 1.0) << "the case must poison the estimate to test anything";
  stream.slow_rad_s.setZero();
  for (int i = 0; i < 100; ++i) {  // a move to another orientation
    stream.sample(true, g, a);
    est.update(g, a);
  }
  for (int i = 0; i < 300; ++i) {  // a real hold, 3 s
    stream.sample(false, g, a);
    est.update(g, a);
  }
  const double after_dps = (est.bias_rad_s() - stream.bias_rad_s).norm() / kDeg;
  std::printf("[figure] poisoned first estimate off by %.2f deg/s, %.3f deg/s after a 3 s hold\n",
              poisoned_dps, after_dps);
  EXPECT_LT(after_dps, 0.1);
  EXPECT_EQ(est.state().adoptions, 2u);
}

TEST(GyroBias, WorksAt1kHz) {
  GyroStream stream(3);
  stream.rate_hz = 1000;
  GyroBiasEstimator est(params_at(stream.rate_hz));
  Eigen::Vector3d g, a;
  for (int i = 0; i < 2000; ++i) {
    stream.sample(i < 1000 ? true : false, g, a);
    est.update(g, a);
  }
  // 1 s in motion, then 1 s at rest.
  EXPECT_TRUE(est.at_rest());
  EXPECT_LT((est.bias_rad_s() - stream.bias_rad_s).norm() / kDeg, 0.05);
}

TEST(GyroBias, NonFiniteSamplesAreNotRest) {
  GyroStream stream(5);
  GyroBiasEstimator est(params_at(stream.rate_hz));
  Eigen::Vector3d g, a;
  for (int i = 0; i < 300; ++i) {
    stream.sample(false, g, a);
    est.update(g, a);
  }
  const Eigen::Vector3d before = est.bias_rad_s();
  g.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(est.update(g, a));
  EXPECT_TRUE(est.bias_rad_s().allFinite());
  EXPECT_TRUE(est.bias_rad_s().isApprox(before));
}

TEST(GyroBias, RejectsBadParams) {
  GyroBiasParams p;
  p.tau_s = 0;
  EXPECT_THROW(GyroBiasEstimator{p}, std::invalid_argument);
  p = {};
  p.rest.window_s = -1;
  EXPECT_THROW(GyroBiasEstimator{p}, std::invalid_argument);
  p = {};
  p.jump_confirm_s = 0;
  EXPECT_THROW(GyroBiasEstimator{p}, std::invalid_argument);
}

TEST(RestSelector, RejectsMismatchedLengths) {
  std::vector<Eigen::Vector3d> g(10), a(9);
  std::vector<std::size_t> idx;
  EXPECT_THROW(select_rest_samples(g, a, {}, idx), std::invalid_argument);
}

}  // namespace
}  // namespace gk::calibration
