// SPDX-License-Identifier: Apache-2.0
// Our Madgwick beside the reference's published form, on the same samples (issue 26: our Madgwick
// is the baseline of the QEKF's cost ratios, so it must cost what the reference does).
//
// BM_MadgwickReferenceForm9D is NOT our filter and NOT x-io's code: it is the MARG update of
// Madgwick's report (S. O. H. Madgwick, "An efficient orientation filter for inertial and
// inertial/magnetic sensor arrays", 2010, eqs. 12, 25-34, 42-46), written here from those
// equations in the form x-io's MadgwickAHRS.c publishes it (float, scalar-first q, each step
// expanded by hand), with 1 / sqrtf for its fast inverse square root. It only times; nothing of
// the SDK uses it.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "fusion/madgwick.hpp"

namespace {

// One second of hand-like motion at 285 Hz, replayed in a loop (the same kind as bm_fusion.cpp's).
struct Samples {
  using V = Eigen::Vector3f;
  std::vector<V> gyro, accel, mag;
  Samples() {
    Eigen::Quaternionf q = Eigen::Quaternionf::Identity();
    for (int i = 0; i < 285; ++i) {
      const float t = static_cast<float>(i) / 285.0f;
      const V w(1.5f * std::sin(6.0f * t), 0.8f * std::cos(4.0f * t), 0.5f);
      gyro.push_back(w);
      accel.push_back(q.conjugate() * V(0.0f, 0.0f, 9.81f) + V(0.3f * std::sin(20.0f * t), 0, 0));
      mag.push_back(q.conjugate() * V(0.0f, 20.0f, -40.0f));
      q = (q * gk::fusion::quat_exp<float>(w * 0.0035f)).normalized();
    }
  }
};

// The report's MARG filter, q = (q1, q2, q3, q4) scalar first.
struct ReportMadgwick {
  float q1 = 1.0f, q2 = 0.0f, q3 = 0.0f, q4 = 0.0f;
  float beta = 0.05f;

  void update(float gx, float gy, float gz, float ax, float ay, float az, float mx, float my,
              float mz, float dt) {
    // Eq. 12: q_dot = 1/2 q (x) (0, omega).
    float qd1 = 0.5f * (-q2 * gx - q3 * gy - q4 * gz);
    float qd2 = 0.5f * (q1 * gx + q3 * gz - q4 * gy);
    float qd3 = 0.5f * (q1 * gy - q2 * gz + q4 * gx);
    float qd4 = 0.5f * (q1 * gz + q2 * gy - q3 * gx);
    if (!(ax == 0.0f && ay == 0.0f && az == 0.0f)) {
      float r = 1.0f / std::sqrt(ax * ax + ay * ay + az * az);
      ax *= r;
      ay *= r;
      az *= r;
      r = 1.0f / std::sqrt(mx * mx + my * my + mz * mz);
      mx *= r;
      my *= r;
      mz *= r;
      // Products used more than once, as the published code keeps them.
      const float q1q1 = q1 * q1, q2q2 = q2 * q2, q3q3 = q3 * q3, q4q4 = q4 * q4;
      const float q1q2 = q1 * q2, q1q3 = q1 * q3, q1q4 = q1 * q4;
      const float q2q3 = q2 * q3, q2q4 = q2 * q4, q3q4 = q3 * q4;
      // Eqs. 45-46: the field in the earth frame, h = q (x) m (x) q*, and b = (|h_xy|, 0, h_z).
      const float hx =
          mx * (q1q1 + q2q2 - q3q3 - q4q4) + 2.0f * my * (q2q3 - q1q4) + 2.0f * mz * (q2q4 + q1q3);
      const float hy =
          2.0f * mx * (q2q3 + q1q4) + my * (q1q1 - q2q2 + q3q3 - q4q4) + 2.0f * mz * (q3q4 - q1q2);
      const float bx = std::sqrt(hx * hx + hy * hy);
      const float bz =
          2.0f * mx * (q2q4 - q1q3) + 2.0f * my * (q3q4 + q1q2) + mz * (q1q1 - q2q2 - q3q3 + q4q4);
      // Eqs. 25 and 29: the objective functions.
      const float fg1 = 2.0f * (q2q4 - q1q3) - ax;
      const float fg2 = 2.0f * (q1q2 + q3q4) - ay;
      const float fg3 = 2.0f * (0.5f - q2q2 - q3q3) - az;
      const float fb1 = 2.0f * bx * (0.5f - q3q3 - q4q4) + 2.0f * bz * (q2q4 - q1q3) - mx;
      const float fb2 = 2.0f * bx * (q2q3 - q1q4) + 2.0f * bz * (q1q2 + q3q4) - my;
      const float fb3 = 2.0f * bx * (q1q3 + q2q4) + 2.0f * bz * (0.5f - q2q2 - q3q3) - mz;
      // Eqs. 26, 30, 34: the gradient J_g^T f_g + J_b^T f_b.
      const float bx2 = 2.0f * bx, bz2 = 2.0f * bz, bx4 = 4.0f * bx, bz4 = 4.0f * bz;
      float s1 = -2.0f * q3 * fg1 + 2.0f * q2 * fg2 - bz2 * q3 * fb1 +
                 (-bx2 * q4 + bz2 * q2) * fb2 + bx2 * q3 * fb3;
      float s2 = 2.0f * q4 * fg1 + 2.0f * q1 * fg2 - 4.0f * q2 * fg3 + bz2 * q4 * fb1 +
                 (bx2 * q3 + bz2 * q1) * fb2 + (bx2 * q4 - bz4 * q2) * fb3;
      float s3 = -2.0f * q1 * fg1 + 2.0f * q4 * fg2 - 4.0f * q3 * fg3 +
                 (-bx4 * q3 - bz2 * q1) * fb1 + (bx2 * q2 + bz2 * q4) * fb2 +
                 (bx2 * q1 - bz4 * q3) * fb3;
      float s4 = 2.0f * q2 * fg1 + 2.0f * q3 * fg2 + (-bx4 * q4 + bz2 * q2) * fb1 +
                 (-bx2 * q1 + bz2 * q3) * fb2 + bx2 * q2 * fb3;
      // Eqs. 42-44: a step of beta along the normalised gradient.
      r = 1.0f / std::sqrt(s1 * s1 + s2 * s2 + s3 * s3 + s4 * s4);
      qd1 -= beta * s1 * r;
      qd2 -= beta * s2 * r;
      qd3 -= beta * s3 * r;
      qd4 -= beta * s4 * r;
    }
    q1 += qd1 * dt;
    q2 += qd2 * dt;
    q3 += qd3 * dt;
    q4 += qd4 * dt;
    const float r = 1.0f / std::sqrt(q1 * q1 + q2 * q2 + q3 * q3 + q4 * q4);
    q1 *= r;
    q2 *= r;
    q3 *= r;
    q4 *= r;
  }
};

void BM_MadgwickReferenceForm9D(benchmark::State &state) {
  const Samples m;
  ReportMadgwick f;
  std::size_t i = 0;
  for (auto _ : state) {
    const Eigen::Vector3f &g = m.gyro[i], &a = m.accel[i], &b = m.mag[i];
    f.update(g.x(), g.y(), g.z(), a.x(), a.y(), a.z(), b.x(), b.y(), b.z(), 0.0035f);
    benchmark::DoNotOptimize(f);
    if (++i == m.gyro.size()) i = 0;
  }
}
BENCHMARK(BM_MadgwickReferenceForm9D);

// Ours (gk::fusion::Madgwick<float>, 9D) on the same samples.
void BM_MadgwickOurs9D(benchmark::State &state) {
  const Samples m;
  gk::fusion::Madgwick<float> f;
  std::size_t i = 0;
  for (auto _ : state) {
    auto out = f.update(m.gyro[i], m.accel[i], m.mag[i], 0.0035f);
    benchmark::DoNotOptimize(out);
    if (++i == m.gyro.size()) i = 0;
  }
}
BENCHMARK(BM_MadgwickOurs9D);

}  // namespace
