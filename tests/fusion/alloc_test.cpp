// SPDX-License-Identifier: Apache-2.0
// Proves that update() of both filters (and of the QEKF batch) never allocates (STYLE.md practice
// 8): this program replaces the global operator new (support/alloc_counter.cpp) and counts calls
// while 1000 updates run.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <new>
#include <vector>

#include "fusion/madgwick.hpp"
#include "fusion/qekf.hpp"
#include "fusion/qekf_batch.hpp"
#include "support/alloc_counter.hpp"

namespace {

volatile double g_sink = 0;  // keeps the outputs observable

template <typename Out>
void sink(const Out &out) {
  g_sink = g_sink + static_cast<double>(out.q_enu_from_imu.w());
}

template <typename T, typename Filter>
long allocations_during_updates(Filter &f, bool nine_d) {
  using V = Eigen::Matrix<T, 3, 1>;
  const long before = gk::test::allocations_total();
  for (int i = 0; i < 1000; ++i) {
    const T phase = static_cast<T>(i) * T(0.01);
    const V gyro(std::sin(phase), T(0.5) * std::cos(phase), T(0.1));
    const V accel(T(0.3), T(-0.2), T(9.8));
    // Every tenth sample is bad, so the error paths run too.
    const V mag =
        (i % 10 == 0) ? V::Constant(std::numeric_limits<T>::quiet_NaN()) : V(T(5), T(20), T(-40));
    if (nine_d) {
      sink(f.update(gyro, accel, mag, T(0.0035)));
    } else {
      sink(f.update(gyro, accel, T(0.0035)));
    }
  }
  return gk::test::allocations_total() - before;
}

}  // namespace

TEST(FusionAllocations, CounterSeesAllocations) {
  const long before = gk::test::allocations_total();
  auto *p = new int(3);
  EXPECT_EQ(gk::test::allocations_total() - before, 1);
  delete p;
}

TEST(FusionAllocations, QekfUpdateDoesNotAllocate) {
  gk::fusion::Qekf<float> f32;
  gk::fusion::Qekf<double> f64;
  EXPECT_EQ(allocations_during_updates<float>(f32, true), 0);
  EXPECT_EQ(allocations_during_updates<double>(f64, true), 0);
  EXPECT_EQ(allocations_during_updates<float>(f32, false), 0);
  EXPECT_EQ(allocations_during_updates<double>(f64, false), 0);
}

TEST(FusionAllocations, MadgwickUpdateDoesNotAllocate) {
  gk::fusion::Madgwick<float> f32;
  gk::fusion::Madgwick<double> f64;
  EXPECT_EQ(allocations_during_updates<float>(f32, true), 0);
  EXPECT_EQ(allocations_during_updates<double>(f64, true), 0);
  EXPECT_EQ(allocations_during_updates<float>(f32, false), 0);
}

TEST(FusionAllocations, QekfBatchUpdateDoesNotAllocate) {
  // 18 units (one glove), every tenth field sample NaN and every seventh unit without one, past
  // several hard-iron blocks (4 s each) and with the rare paths (initialisation, bridge_gap).
  gk::fusion::QekfBatch batch(18);
  std::vector<gk::fusion::QekfBatchSample> in(batch.size());
  std::vector<gk::fusion::QekfOutput<float>> out(batch.size());
  const long before = gk::test::allocations_total();
  for (int i = 0; i < 3000; ++i) {
    const float phase = static_cast<float>(i) * 0.01f;
    for (std::size_t u = 0; u < in.size(); ++u) {
      in[u].gyro_rad_s = Eigen::Vector3f(std::sin(phase), 0.5f * std::cos(phase), 0.1f);
      in[u].accel_m_s2 = Eigen::Vector3f(0.3f, -0.2f, 9.8f);
      in[u].mag_uT = (i % 10 == 0)
                         ? Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN())
                         : Eigen::Vector3f(5.0f, 20.0f, -40.0f);
      in[u].has_mag = u % 7 != 0;
    }
    batch.update(in.data(), 0.0035f, out.data());
    if (i == 1500) batch.bridge_gap(3, 0.2f);
    sink(out[5]);
  }
  EXPECT_EQ(gk::test::allocations_total() - before, 0);
}
