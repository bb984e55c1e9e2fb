// SPDX-License-Identifier: Apache-2.0
// Cost of one filter update (docs/fusion.md, "Cost"): the QEKF against the Madgwick baseline.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "fusion/madgwick.hpp"
#include "fusion/qekf.hpp"
#include "fusion/qekf_batch.hpp"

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

// The batch (fusion/qekf_batch.hpp) of state.range(0) units (18: one glove, 36: both), each unit
// on the motion at its own offset so that the lanes differ. time_per_unit is the time of one
// batch update divided by the units (printed with its unit, e.g. 75ns): the figure to set beside
// BM_QekfUpdate and BM_MadgwickReferenceForm9D (issue 26: at most 2x the latter).
template <bool kNineD>
void BM_QekfBatch(benchmark::State &state) {
  const Motion<float> m;
  const auto units = static_cast<std::size_t>(state.range(0));
  gk::fusion::QekfParams p;
  p.use_magnetometer = kNineD;
  gk::fusion::QekfBatch batch(units, p);
  std::vector<gk::fusion::QekfBatchSample> in(units);
  std::vector<gk::fusion::QekfOutput<float>> out(units);
  std::size_t i = 0;
  for (auto _ : state) {
    for (std::size_t u = 0; u < units; ++u) {
      const std::size_t k = (i + 7 * u) % m.gyro.size();
      in[u].gyro_rad_s = m.gyro[k];
      in[u].accel_m_s2 = m.accel[k];
      in[u].mag_uT = m.mag[k];
      in[u].has_mag = kNineD;
    }
    batch.update(in.data(), 0.0035f, out.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
    if (++i == m.gyro.size()) i = 0;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(units));
  state.counters["time_per_unit"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * static_cast<double>(units),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
void BM_QekfBatch9D(benchmark::State &s) { BM_QekfBatch<true>(s); }
void BM_QekfBatch6D(benchmark::State &s) { BM_QekfBatch<false>(s); }
BENCHMARK(BM_QekfBatch9D)->Arg(18)->Arg(36);
BENCHMARK(BM_QekfBatch6D)->Arg(18)->Arg(36);

BENCHMARK_TEMPLATE(BM_QekfUpdate, float);
BENCHMARK_TEMPLATE(BM_QekfUpdate, double);
BENCHMARK_TEMPLATE(BM_QekfUpdate6D, float);
BENCHMARK_TEMPLATE(BM_QekfUpdate6D, double);
BENCHMARK_TEMPLATE(BM_MadgwickUpdate, float);
BENCHMARK_TEMPLATE(BM_MadgwickUpdate, double);
BENCHMARK_TEMPLATE(BM_MadgwickUpdate6D, float);
BENCHMARK_TEMPLATE(BM_MadgwickUpdate6D, double);

}  // namespace
