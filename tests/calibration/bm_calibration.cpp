// SPDX-License-Identifier: Apache-2.0
// Calibration stage benchmarks: the per-unit counts -> SI conversion (36 units per frame at up to
// 1 kHz) and the offline ellipsoid fit.
#include <benchmark/benchmark.h>

#include <vector>

#include "calibration/ellipsoid_fit.hpp"
#include "calibration/gyro_bias.hpp"
#include "calibration/sensor_model.hpp"
#include "calibration/side_calibration.hpp"
#include "calibration/synthetic.hpp"

namespace {

using namespace gk::calibration;

void BM_ConvertUnit(benchmark::State &state) {
  UnitCalibration cal = nominal_calibration({GyroRange::Dps2000, AccelRange::G8, {170, 160, 150}});
  cal.accel.correction << 1.01, -0.02, 0.01, 0, 0.98, 0.03, 0, 0, 1.02;
  cal.mag.bias << 5.7, -39.5, -83.0;
  const UnitConversion conv = UnitConversion::from(cal);
  RawUnitSample raw;
  raw.accel = {120, -4000, 2100};
  raw.gyro = {12, -7, 30};
  raw.mag = {150, -220, 310};
  UnitSample out;
  for (auto _ : state) {
    benchmark::DoNotOptimize(raw);
    convert_unit(raw, conv, out);
    benchmark::DoNotOptimize(out);
    raw.accel[0] = static_cast<std::int16_t>(raw.accel[0] + 1);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ConvertUnit);

void BM_EllipsoidFit(benchmark::State &state) {
  gk::calibration::test::Rng rng(1);
  gk::calibration::test::UnitModel unit;
  unit.rate_hz = 100;
  const auto n = static_cast<std::size_t>(state.range(0));
  const auto data = gk::calibration::test::tumble(unit, 60.0, rng);
  std::vector<Eigen::Vector3d> samples;
  for (std::size_t i = 0; i < n; ++i) samples.push_back(data[i * data.size() / n].nominal_mag_uT);
  const EllipsoidFitOptions options = mag_fit_options();
  for (auto _ : state) {
    const EllipsoidFitResult r = fit_ellipsoid(samples, options);
    if (!r.ok()) state.SkipWithError(r.message.c_str());
    benchmark::DoNotOptimize(r.correction.bias);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<long>(n));
}
BENCHMARK(BM_EllipsoidFit)->Arg(2000)->Unit(benchmark::kMicrosecond);

void BM_GyroBiasUpdate(benchmark::State &state) {
  GyroBiasEstimator est;
  gk::calibration::test::Rng rng(2);
  std::vector<Eigen::Vector3d> g(1024), a(1024);
  for (std::size_t i = 0; i < g.size(); ++i) {
    g[i] = Eigen::Vector3d(0.03, -0.02, 0.05) + rng.gauss3(0.002);
    a[i] = Eigen::Vector3d(0, 0, 9.81) + rng.gauss3(0.03);
  }
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(est.update(g[i], a[i]));
    i = (i + 1) & 1023;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_GyroBiasUpdate);

// One frame of a whole side (18 units) into the guided sensor calibration: the engine's
// per-frame cost while the user calibrates. Samples of a guided run (holds and turns, then a
// tumble), the same for every unit; the session is reset (untimed) when its gyro log is full.
void BM_SideSensorCalibrationAddFrame(benchmark::State &state) {
  gk::calibration::test::Rng rng(3);
  gk::calibration::test::UnitModel unit;
  unit.rate_hz = 100;
  std::vector<Eigen::Quaterniond> poses;
  for (int i = 0; i < 20; ++i) poses.push_back(rng.rotation());
  auto data = gk::calibration::test::poses_and_moves(unit, poses, 1.5, 0.8, rng);
  const auto tumble = gk::calibration::test::tumble(unit, 20.0, rng);
  data.insert(data.end(), tumble.begin(), tumble.end());
  std::vector<UnitSample> samples(data.size());
  for (std::size_t i = 0; i < data.size(); ++i) {
    samples[i].accel_m_s2 = data[i].nominal_accel_m_s2;
    samples[i].gyro_rad_s = data[i].nominal_gyro_rad_s;
    samples[i].mag_uT = data[i].nominal_mag_uT;
  }
  SideCalibrationParams params;
  params.sample_rate_hz = unit.rate_hz;
  SideSensorCalibration cal(params);
  std::array<UnitSample, kUnitsPerSide> frame;
  std::size_t i = 0;
  for (auto _ : state) {
    frame.fill(samples[i]);
    cal.add_frame(frame, 0.01);
    benchmark::DoNotOptimize(frame);
    if (++i == samples.size()) {
      i = 0;
      state.PauseTiming();
      cal.reset();
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SideSensorCalibrationAddFrame)->Unit(benchmark::kMicrosecond);

// finish() of a whole side after the guided run of BM_SideSensorCalibrationAddFrame: 18 accel and
// mag fits, alignments and gyro gain fits (offline, once per calibration).
void BM_SideSensorCalibrationFinish(benchmark::State &state) {
  gk::calibration::test::Rng rng(3);
  gk::calibration::test::UnitModel unit;
  unit.rate_hz = 100;
  std::vector<Eigen::Quaterniond> poses;
  for (int i = 0; i < 20; ++i) poses.push_back(rng.rotation());
  auto data = gk::calibration::test::poses_and_moves(unit, poses, 1.5, 0.8, rng);
  const auto tumble = gk::calibration::test::tumble(unit, 20.0, rng);
  data.insert(data.end(), tumble.begin(), tumble.end());
  SideCalibrationParams params;
  params.sample_rate_hz = unit.rate_hz;
  SideSensorCalibration cal(params);
  std::array<UnitSample, kUnitsPerSide> frame;
  for (const auto &d : data) {
    frame.fill({d.nominal_accel_m_s2, d.nominal_gyro_rad_s, d.nominal_mag_uT, 0});
    cal.add_frame(frame, 0.01);
  }
  for (auto _ : state) {
    const SideCalibrationResult r = cal.finish(unit.ranges);
    if (!r.ok) state.SkipWithError(r.message.c_str());
    benchmark::DoNotOptimize(r.accepted_units);
  }
}
BENCHMARK(BM_SideSensorCalibrationFinish)->Unit(benchmark::kMillisecond);

}  // namespace
