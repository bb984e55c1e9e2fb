// SPDX-License-Identifier: Apache-2.0
// Cost of one filter update (docs/fusion.md, "Cost"): the QEKF against the Madgwick baseline.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "fusion/madgwick.hpp"
#include "fusion/qekf.hpp"

namespace {

// A second of hand-like motion at 285 Hz, replayed in a loop so that every branch of a real run
// (rest detection, field checks) is exercised, not one repeated sample.
template <typename T>
struct Motion {
  using V = Eigen::Matrix<T, 3, 1>;
  std::vector<V> gyro, accel, mag;
  Motion() {
    Eigen::Quaternion<T> q = Eigen::Quaternion<T>::Identity();
    for (int i = 0; i < 285; ++i) {
      const T t = static_cast<T>(i) / T(285);
      const V w(T(1.5) * std::sin(T(6) * t), T(0.8) * std::cos(T(4) * t), T(0.5));
      gyro.push_back(w);
      accel.push_back(q.conjugate() * V(T(0), T(0), T(9.81)) +
                      V(T(0.3) * std::sin(T(20) * t), 0, 0));
      mag.push_back(q.conjugate() * V(T(0), T(20), T(-40)));
      q = (q * gk::fusion::quat_exp<T>(w * T(0.0035))).normalized();
    }
  }
};

template <typename T, bool kNineD>
void BM_QekfUpdate(benchmark::State &state) {
  const Motion<T> m;
  gk::fusion::QekfParams p;
  p.use_magnetometer = kNineD;
  gk::fusion::Qekf<T> f(p);
  std::size_t i = 0;
  for (auto _ : state) {
    auto out = f.update(m.gyro[i], m.accel[i], m.mag[i], T(0.0035));
    benchmark::DoNotOptimize(out);
    if (++i == m.gyro.size()) i = 0;
  }
}

template <typename T, bool kNineD>
void BM_MadgwickUpdate(benchmark::State &state) {
  const Motion<T> m;
  gk::fusion::MadgwickParams p;
  p.use_magnetometer = kNineD;
  gk::fusion::Madgwick<T> f(p);
  std::size_t i = 0;
  for (auto _ : state) {
    auto out = f.update(m.gyro[i], m.accel[i], m.mag[i], T(0.0035));
    benchmark::DoNotOptimize(out);
    if (++i == m.gyro.size()) i = 0;
  }
}

template <typename T>
void BM_QekfUpdate9D(benchmark::State &s) {
  BM_QekfUpdate<T, true>(s);
}
template <typename T>
void BM_QekfUpdate6D(benchmark::State &s) {
  BM_QekfUpdate<T, false>(s);
}
template <typename T>
void BM_MadgwickUpdate9D(benchmark::State &s) {
  BM_MadgwickUpdate<T, true>(s);
}
template <typename T>
void BM_MadgwickUpdate6D(benchmark::State &s) {
  BM_MadgwickUpdate<T, false>(s);
}

// BM_QekfUpdate<T> and BM_MadgwickUpdate<T> are the 9D (MARG) cases.
template <typename T>
void BM_QekfUpdate(benchmark::State &s) {
  BM_QekfUpdate<T, true>(s);
}
template <typename T>
void BM_MadgwickUpdate(benchmark::State &s) {
  BM_MadgwickUpdate<T, true>(s);
}

BENCHMARK_TEMPLATE(BM_QekfUpdate, float);
BENCHMARK_TEMPLATE(BM_QekfUpdate, double);
BENCHMARK_TEMPLATE(BM_QekfUpdate6D, float);
BENCHMARK_TEMPLATE(BM_QekfUpdate6D, double);
BENCHMARK_TEMPLATE(BM_MadgwickUpdate, float);
BENCHMARK_TEMPLATE(BM_MadgwickUpdate, double);
BENCHMARK_TEMPLATE(BM_MadgwickUpdate6D, float);
BENCHMARK_TEMPLATE(BM_MadgwickUpdate6D, double);

}  // namespace
