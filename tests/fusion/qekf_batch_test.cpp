// SPDX-License-Identifier: Apache-2.0
// The batched QEKF (fusion/qekf_batch.hpp) against one Qekf<float> per unit, fed the same
// samples: on the BROAD recordings (9D and 6D, lanes in different states) and on the simulated
// glove with its sensor errors, a magnet, saturation, non-finite samples, bad steps, missing
// magnetometer samples, units missing from frames, gaps and state changes from outside. And the
// batch's polynomials against double libm (docs/fusion.md, "The batch").
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "calibration/sensor_model.hpp"
#include "common/imu_csv.hpp"
#include "fusion/lane_math.hpp"
#include "fusion/qekf_batch.hpp"
#include "sim/glove_sim.hpp"
#include "support/raw_counts.hpp"

namespace {

using gk::fusion::Qekf;
using gk::fusion::QekfBatch;
using gk::fusion::QekfBatchSample;
using gk::fusion::QekfOutput;
using gk::fusion::QekfParams;
using gk::fusion::QekfState;
using gk::fusion::lanes::F;
using gk::fusion::lanes::kLaneWidth;
using Vec3f = Eigen::Vector3f;

constexpr double kPi = 3.14159265358979323846;

// Bounds the batch is held to, against the single filter fed the same samples. The two round
// differently (polynomials for sin/cos/asin/atan2, another order of the sums), a few 1e-8 rad per
// sample: where the filter corrects (tilt always, heading in 9D) the differences stay near that,
// where it does not (heading in 6D) they add up like the filter's own rounding does. A value
// within rounding of a threshold (the heading gate, the rest test) may fall on the other side of
// it in one of the two, and the two then differ more until the corrections pull them together:
// the status bits agree at all but kMaxStatusMismatch of the unit samples, the orientations
// within kMaxAngleRad at every sample and kMaxRmsAngleRad RMS (0.01 deg, the limit on
// any change of the BROAD figures).
constexpr double kMaxAngleRad = 1e-3;
constexpr double kMaxRmsAngleRad = 0.01 * 3.14159265358979323846 / 180.0;
constexpr double kMaxStatusMismatch = 1e-5;

// The rotation angle between two float quaternions, well conditioned near 0 (acos of w is not:
// a unit norm off by one float ulp would read as 7e-4 rad).
double angle_between(const Eigen::Quaternionf &a, const Eigen::Quaternionf &b) {
  const Eigen::Quaterniond e =
      a.cast<double>().normalized() * b.cast<double>().normalized().conjugate();
  return 2.0 * std::atan2(e.vec().norm(), std::abs(e.w()));
}

// Runs @p units single filters beside one batch over the same samples and records how far apart
// they are. A unit that is not valid in one and valid in the other counts as a status mismatch.
struct Comparison {
  QekfBatch batch;
  std::vector<Qekf<float>> single;
  std::vector<QekfOutput<float>> out;
  double max_angle_rad = 0.0, sum_sq_angle = 0.0;
  std::size_t compared = 0, status_mismatch = 0, angles = 0;

  Comparison(std::size_t units, const QekfParams &p)
      : batch(units, p), single(units, Qekf<float>(p)), out(units) {}

  void step(const std::vector<QekfBatchSample> &samples, float dt_s) {
    batch.update(samples.data(), dt_s, out.data());
    for (std::size_t u = 0; u < single.size(); ++u) {
      const QekfBatchSample &s = samples[u];
      if (s.skip) continue;  // no sample for the unit: its single filter is not called either
      const QekfOutput<float> o = s.has_mag
                                      ? single[u].update(s.gyro_rad_s, s.accel_m_s2, s.mag_uT, dt_s)
                                      : single[u].update(s.gyro_rad_s, s.accel_m_s2, dt_s);
      ++compared;
      if (o.status != out[u].status || o.valid != out[u].valid) {
        ++status_mismatch;
        if (std::getenv("GK_BATCH_TRACE") != nullptr) {
          std::printf("unit %zu sample %zu: single %#x batch %#x\n", u, compared / single.size(),
                      o.status, out[u].status);
        }
      }
      if (o.valid && out[u].valid) {
        const double e = angle_between(o.q_enu_from_imu, out[u].q_enu_from_imu);
        max_angle_rad = std::max(max_angle_rad, e);
        sum_sq_angle += e * e;
        ++angles;
      }
    }
  }
  double rms_angle_rad() const {
    return angles ? std::sqrt(sum_sq_angle / static_cast<double>(angles)) : 0.0;
  }
  double mismatch_fraction() const {
    return compared ? static_cast<double>(status_mismatch) / static_cast<double>(compared) : 0.0;
  }
};

// ---------------------------------------------------------------------------------------------
// Polynomials

TEST(LaneMath, PolynomialErrorsWithinTheirStatedBounds) {
  // Dense grids over each stated range, against double libm.
  double sinc_err = 0, cos_err = 0, asin_err = 0, atan2_err = 0;
  const int n = 200000;
  for (int i = 0; i <= n; i += kLaneWidth) {
    F z, h_l;
    double h[kLaneWidth];
    for (int l = 0; l < kLaneWidth; ++l) {
      h[l] = std::min(1.0, static_cast<double>(i + l) / n) * gk::fusion::lanes::kHalfAnglePolyMax;
      const float hf = static_cast<float>(h[l]);
      z.set_lane(l, hf * hf);
      h_l.set_lane(l, hf);
    }
    const F s = gk::fusion::lanes::sinc_of_sq(z);
    const F c = gk::fusion::lanes::cos_of_sq(z);
    for (int l = 0; l < kLaneWidth; ++l) {
      const double hd = static_cast<double>(h_l.lane(l));
      const double sinc = hd > 0 ? std::sin(hd) / hd : 1.0;
      sinc_err = std::max(sinc_err, std::abs(s.lane(l) - sinc) / sinc);
      cos_err = std::max(cos_err, std::abs(c.lane(l) - std::cos(hd)));
    }
  }
  for (int i = -n; i <= n; i += kLaneWidth) {
    F x;
    for (int l = 0; l < kLaneWidth; ++l) {
      x.set_lane(l, static_cast<float>(std::clamp(static_cast<double>(i + l) / n, -1.0, 1.0)));
    }
    const F r = gk::fusion::lanes::asin(x);
    for (int l = 0; l < kLaneWidth; ++l) {
      asin_err =
          std::max(asin_err, std::abs(r.lane(l) - std::asin(static_cast<double>(x.lane(l)))));
    }
  }
  // atan2 all around the circle, at radii from 1e-3 to 1e3.
  for (int i = 0; i < 4 * n; i += kLaneWidth) {
    F y, x;
    for (int l = 0; l < kLaneWidth; ++l) {
      const double a = -kPi + 2.0 * kPi * static_cast<double>(i + l) / (4.0 * n);
      const double radius = std::pow(10.0, -3.0 + 6.0 * std::fmod(0.618034 * (i + l), 1.0));
      y.set_lane(l, static_cast<float>(radius * std::sin(a)));
      x.set_lane(l, static_cast<float>(radius * std::cos(a)));
    }
    const F r = gk::fusion::lanes::atan2(y, x);
    for (int l = 0; l < kLaneWidth; ++l) {
      const double ref = std::atan2(static_cast<double>(y.lane(l)), static_cast<double>(x.lane(l)));
      double d = std::abs(r.lane(l) - ref);
      d = std::min(d, 2.0 * kPi - d);  // -pi and pi are one angle
      atan2_err = std::max(atan2_err, d);
    }
  }
  std::printf("max errors: sinc %.3g (rel), cos %.3g, asin %.3g rad, atan2 %.3g rad\n", sinc_err,
              cos_err, asin_err, atan2_err);
  // The bounds stated in fusion/lane_math.hpp.
  EXPECT_LE(sinc_err, 1e-7);
  EXPECT_LE(cos_err, 1e-7);
  EXPECT_LE(asin_err, 2e-7);
  EXPECT_LE(atan2_err, 3e-7);
  // Exact where the filter relies on it.
  F zero_lane(0.0f);
  EXPECT_EQ(gk::fusion::lanes::atan2(zero_lane, zero_lane).lane(0), 0.0f);
  EXPECT_EQ(gk::fusion::lanes::asin(zero_lane).lane(0), 0.0f);
  EXPECT_EQ(gk::fusion::lanes::cos_of_sq(zero_lane).lane(0), 1.0f);
}

TEST(LaneMath, MasksSelectAndFiniteness) {
  F a, b;
  for (int l = 0; l < kLaneWidth; ++l) {
    a.set_lane(l, static_cast<float>(l));
    b.set_lane(l, 10.0f + static_cast<float>(l));
  }
  a.set_lane(1, std::numeric_limits<float>::quiet_NaN());
  a.set_lane(2, std::numeric_limits<float>::infinity());
  const auto finite = gk::fusion::lanes::isfinite(a);
  EXPECT_TRUE(finite.lane(0));
  EXPECT_FALSE(finite.lane(1));
  EXPECT_FALSE(finite.lane(2));
  const F s = gk::fusion::lanes::select(finite, a, b);
  EXPECT_EQ(s.lane(0), 0.0f);
  EXPECT_EQ(s.lane(1), 11.0f);
  EXPECT_EQ(s.lane(2), 12.0f);
  EXPECT_EQ(gk::fusion::lanes::abs(F(-2.5f)).lane(3), 2.5f);
  EXPECT_EQ(gk::fusion::lanes::sqrt(F(2.25f)).lane(0), 1.5f);
  EXPECT_FALSE((F(1.0f) < F(0.0f)).any());
  EXPECT_TRUE((a == a).any());
}

// ---------------------------------------------------------------------------------------------
// BROAD

struct BroadSample {
  Vec3f gyro, accel, mag;
  float dt;
};

std::vector<std::vector<BroadSample>> load_broad() {
  std::vector<std::vector<BroadSample>> trials;
  const std::filesystem::path dir(GK_BROAD_DIR);
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return trials;
  std::vector<std::filesystem::path> files;
  for (const auto &e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.path().extension() == ".csv") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  for (const auto &f : files) {
    const gk::imu_csv::ImuRecording rec = gk::imu_csv::read_imu_csv(f.string());
    std::vector<BroadSample> t;
    t.reserve(rec.rows.size());
    for (std::size_t i = 0; i < rec.rows.size(); ++i) {
      const gk::imu_csv::ImuRow &r = rec.rows[i];
      BroadSample s;
      for (int k = 0; k < 3; ++k) {
        s.gyro(k) = static_cast<float>(r.gyro_rad_s[k]);
        s.accel(k) = static_cast<float>(r.accel_m_s2[k]);
        s.mag(k) = static_cast<float>(r.mag_uT[k]);
      }
      s.dt = static_cast<float>(gk::imu_csv::step_s(rec.rows, i));  // as gk_eval_broad
      t.push_back(s);
    }
    trials.push_back(std::move(t));
  }
  return trials;
}

const std::vector<std::vector<BroadSample>> &broad() {
  static const std::vector<std::vector<BroadSample>> trials = load_broad();
  return trials;
}

// Five units per trial, so that lanes differ and one block is partly padding: unit 0 the trial
// as recorded, unit 1 without magnetometer, unit 2 with every third field sample missing, unit 3
// with an unusable accelerometer for its first 2 s (it initialises late), unit 4 with the
// trial's gyro 1 % off (another state everywhere).
void run_broad(const QekfParams &p, const char *label) {
  if (broad().empty()) GTEST_SKIP() << "no BROAD recordings in " << GK_BROAD_DIR;
  constexpr std::size_t kUnits = 5;
  double worst = 0.0, worst_rms = 0.0;
  std::size_t samples = 0, mismatches = 0;
  for (std::size_t t = 0; t < broad().size(); ++t) {
    Comparison cmp(kUnits, p);
    // For scale: how far rounding alone moves the filter, Qekf<float> against Qekf<double>.
    Qekf<double> reference(p);
    double float_double_max = 0.0;
    std::vector<QekfBatchSample> in(kUnits);
    std::size_t k = 0;
    for (const BroadSample &s : broad()[t]) {
      for (std::size_t u = 0; u < kUnits; ++u) {
        in[u].gyro_rad_s = u == 4 ? Vec3f(s.gyro * 1.01f) : s.gyro;
        in[u].accel_m_s2 = s.accel;
        in[u].mag_uT = s.mag;
        in[u].has_mag = p.use_magnetometer;
      }
      in[1].has_mag = false;
      in[2].has_mag = p.use_magnetometer && k % 3 != 0;
      if (k < 570) in[3].accel_m_s2 = Vec3f::Constant(std::numeric_limits<float>::quiet_NaN());
      cmp.step(in, s.dt);
      const auto r = p.use_magnetometer
                         ? reference.update(s.gyro.cast<double>(), s.accel.cast<double>(),
                                            s.mag.cast<double>(), static_cast<double>(s.dt))
                         : reference.update(s.gyro.cast<double>(), s.accel.cast<double>(),
                                            static_cast<double>(s.dt));
      if (r.valid && cmp.out[0].valid) {
        float_double_max =
            std::max(float_double_max,
                     angle_between(r.q_enu_from_imu.cast<float>(), cmp.single[0].q_enu_from_imu()));
      }
      ++k;
    }
    std::printf(
        "%s trial %2zu: %6zu samples, batch-single max %.2g rad rms %.2g rad, status "
        "mismatches %zu; single float-double max %.2g rad\n",
        label, t, k, cmp.max_angle_rad, cmp.rms_angle_rad(), cmp.status_mismatch, float_double_max);
    worst = std::max(worst, cmp.max_angle_rad);
    worst_rms = std::max(worst_rms, cmp.rms_angle_rad());
    samples += cmp.compared;
    mismatches += cmp.status_mismatch;
    EXPECT_LE(cmp.max_angle_rad, kMaxAngleRad) << "trial " << t;
    EXPECT_LE(cmp.rms_angle_rad(), kMaxRmsAngleRad) << "trial " << t;
  }
  std::printf(
      "%s all trials: %zu unit samples, batch-single max %.2g rad, worst trial rms %.2g "
      "rad, status mismatches %zu\n",
      label, samples, worst, worst_rms, mismatches);
  EXPECT_LE(static_cast<double>(mismatches), kMaxStatusMismatch * static_cast<double>(samples));
}

TEST(QekfBatchBroad, NineDAgreesWithTheSingleFilter) {
  QekfParams p;
  p.mag_delay_s = 0.012;  // BROAD's magnetometer delay, as gk_eval_broad
  run_broad(p, "9D");
}

TEST(QekfBatchBroad, SixDAgreesWithTheSingleFilter) {
  QekfParams p;
  p.use_magnetometer = false;
  run_broad(p, "6D");
}

// ---------------------------------------------------------------------------------------------
// Simulator

// Both gloves' 18 units each (36, as the engine's frame), 100 Hz, converted with the nominal
// calibration; @p realistic: the default sensor errors (uncalibrated: offsets, hard iron) and a
// magnet on the hand, so that the field is mostly refused; otherwise error-free sensors and no
// magnet, so that the heading updates run. Faults injected per unit; every unit compared with
// its own Qekf<float>.
void run_sim(bool realistic, const char *label, void (*tune)(QekfParams &) = nullptr) {
  gk::sim::SimConfig config;
  config.motion_duration_s = 40.0;
  config.environment.magnet.enabled = realistic;
  config.imu.sensor_errors = realistic;
  std::vector<std::unique_ptr<gk::sim::GloveSim>> gloves;
  gloves.push_back(std::make_unique<gk::sim::GloveSim>(config, gk::skeleton::Side::Left));
  gloves.push_back(std::make_unique<gk::sim::GloveSim>(config, gk::skeleton::Side::Right));
  const gk::calibration::UnitConversion conv = gk::calibration::UnitConversion::from(
      gk::calibration::nominal_calibration(gk::calibration::SensorRanges{}));
  constexpr std::size_t kPerSide = gk::skeleton::kSegmentCount;
  constexpr std::size_t kUnits = 2 * kPerSide;

  QekfParams p;
  p.gyro_range_rad_s = 34.9;
  p.accel_range_m_s2 = 16.0 * 9.81;
  p.mag_range_uT = 4900.0;
  if (tune != nullptr) tune(p);
  Comparison cmp(kUnits, p);
  std::vector<QekfBatchSample> in(kUnits);
  auto frame = std::make_unique<gk::sim::SideFrame>();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const int frames = 4000;
  std::size_t saw_disturbed = 0, saw_recovered = 0, saw_offset = 0, saw_rest = 0, saw_field = 0;
  for (int f = 0; f < frames; ++f) {
    for (std::size_t side = 0; side < 2; ++side) {
      gloves[side]->next_frame(*frame);
      for (std::size_t s = 0; s < kPerSide; ++s) {
        gk::calibration::UnitSample si;
        gk::calibration::convert_unit(gk::test::to_raw(frame->raw.units[s]), conv, si);
        QekfBatchSample &b = in[side * kPerSide + s];
        b.gyro_rad_s = si.gyro_rad_s.cast<float>();
        b.accel_m_s2 = si.accel_m_s2.cast<float>();
        b.mag_uT = si.mag_uT.cast<float>();
        b.has_mag = true;
        b.skip = false;
      }
    }
    // Faults, unit by unit.
    if (f < 300) in[1].accel_m_s2 = Vec3f(nan, 0, 0);               // initialises late
    if (f % 50 == 7) in[2].gyro_rad_s.y() = nan;                    // gyro invalid now and then
    if (f % 70 < 5) in[3].gyro_rad_s.x() = 40.0f;                   // gyro saturated
    if (f % 90 < 3) in[4].accel_m_s2.z() = 200.0f;                  // accelerometer saturated
    if (f % 3 == 0) in[5].has_mag = false;                          // mag every third frame missing
    if (f > 100 && f < 400) in[6].has_mag = false;                  // mag absent for 3 s
    if (f % 40 == 11) in[7].mag_uT = Vec3f(0, nan, 0);              // mag invalid
    if (f % 60 < 2) in[8].mag_uT.x() = 6000.0f;                     // mag saturated
    if (f > 1000 && f < 1400) in[9].mag_uT += Vec3f(60, -30, 20);   // a strong nearby field
    if (f % 25 == 3) in[10].accel_m_s2 = Vec3f::Zero();             // accel ~zero
    if (f % 13 == 0 || (f > 2000 && f < 2100)) in[14].skip = true;  // missing from the frame
    if (f < 50) in[35].skip = true;  // the last unit, its block's other lanes busy
    float dt = 0.01f;
    if (f == 500) dt = 0.0f;  // a repeated frame: every unit skips it
    if (f == 501) dt = std::numeric_limits<float>::infinity();
    if (f == 502) dt = 2.0f;  // beyond max_dt_s
    cmp.step(in, dt);
    // State changes from outside, on both.
    if (f == 800) {
      for (std::size_t u : {11u, 29u}) {
        cmp.batch.bridge_gap(u, 0.3f);
        cmp.single[u].bridge_gap(0.3f);
      }
    }
    if (f == 900) {
      cmp.batch.restart_gyro_bias(12);
      cmp.single[12].restart_gyro_bias();
      cmp.batch.reset(30);
      cmp.single[30].reset();
    }
    if (f == 1200) {
      // A non-finite covariance set from outside: the next update recovers (kStatusRecovered).
      QekfState<float> s = cmp.single[13].state();
      s.P(4, 4) = nan;
      cmp.batch.set_state(13, s);
      cmp.single[13].set_state(s);
    }
    for (std::size_t u = 0; u < kUnits; ++u) {
      const std::uint32_t st = cmp.out[u].status;
      saw_disturbed += (st & gk::fusion::kStatusMagDisturbed) != 0;
      saw_recovered += (st & gk::fusion::kStatusRecovered) != 0;
      saw_offset += (st & gk::fusion::kStatusMagOffsetUpdated) != 0;
      saw_rest += (st & gk::fusion::kStatusAtRest) != 0;
      saw_field += (st & gk::fusion::kStatusHeadingInitialized) != 0 &&
                   (st & (gk::fusion::kStatusMagDisturbed | gk::fusion::kStatusMagInvalid |
                          gk::fusion::kStatusMagSaturated)) == 0 &&
                   in[u].has_mag && !in[u].skip;
    }
  }
  std::printf(
      "sim %s (%s): %zu unit samples, batch-single max %.2g rad rms %.2g rad, status mismatches "
      "%zu (field used %zu, disturbed %zu, at rest %zu, offset updates %zu, recovered %zu)\n",
      label, realistic ? "sensor errors, magnet" : "clean field", cmp.compared, cmp.max_angle_rad,
      cmp.rms_angle_rad(), cmp.status_mismatch, saw_field, saw_disturbed, saw_rest, saw_offset,
      saw_recovered);
  EXPECT_LE(cmp.max_angle_rad, kMaxAngleRad);
  EXPECT_LE(cmp.rms_angle_rad(), kMaxRmsAngleRad);
  EXPECT_LE(cmp.mismatch_fraction(), kMaxStatusMismatch);
  // The faults reached the paths they are meant for.
  if (p.use_magnetometer) {
    EXPECT_GT(saw_disturbed, 0u);
  }
  EXPECT_EQ(saw_recovered, 1u);
  if (!realistic && p.use_magnetometer) {
    EXPECT_GT(saw_field, cmp.compared / 2);  // the heading updates ran
  }
  // The batch's state is the single filter's, field by field, to rounding.
  for (std::size_t u = 0; u < kUnits; ++u) {
    const QekfState<float> a = cmp.batch.state(u), b = cmp.single[u].state();
    EXPECT_EQ(a.initialized, b.initialized) << u;
    EXPECT_EQ(a.heading_initialized, b.heading_initialized) << u;
    EXPECT_EQ(a.mag_ref_valid, b.mag_ref_valid) << u;
    EXPECT_LE((a.gyro_bias_rad_s - b.gyro_bias_rad_s).norm(), 1e-5f) << u;
    EXPECT_LE((a.mag_offset_uT - b.mag_offset_uT).norm(), 1e-2f) << u;
    EXPECT_LE((a.P.dense() - b.P.dense()).norm(), 1e-4f * (1.0f + b.P.dense().norm())) << u;
  }
}

TEST(QekfBatchSim, AgreesWithSingleFiltersUnderFaults) { run_sim(true, "defaults"); }

TEST(QekfBatchSim, AgreesWithSingleFiltersInACleanField) { run_sim(false, "defaults"); }

// Every switch of QekfParams the hot path branches on, off or on against its default, both
// ways of the field.
TEST(QekfBatchSim, AgreesAcrossTheParameterSwitches) {
  struct Variant {
    const char *name;
    void (*tune)(QekfParams &);
  };
  const Variant variants[] = {
      {"mag_updates_bias", [](QekfParams &p) { p.mag_updates_bias = true; }},
      {"accel trust and rejection",
       [](QekfParams &p) {
         p.accel_reject_m_s2 = 3.0;
         p.accel_norm_tolerance_m_s2 = 1.0;
         p.accel_gyro_rate_tolerance_rad_s = 3.0;
       }},
      {"no low-pass, no vibration",
       [](QekfParams &p) {
         p.accel_lowpass_tau_s = 0.0;
         p.accel_vibration_tolerance_m_s2 = 0.0;
       }},
      {"mag delay", [](QekfParams &p) { p.mag_delay_s = 0.012; }},
      {"no gate, fast new field, no offset fit",
       [](QekfParams &p) {
         p.mag_gate_sigmas = 0.0;
         p.mag_new_field_time_s = 2.0;
         p.mag_offset_window_s = 0.0;
       }},
      {"no new field", [](QekfParams &p) { p.mag_new_field_time_s = 0.0; }},
      {"no bias estimate", [](QekfParams &p) { p.estimate_gyro_bias = false; }},
      {"6D", [](QekfParams &p) { p.use_magnetometer = false; }},
  };
  for (const Variant &v : variants) {
    for (const bool realistic : {true, false}) {
      SCOPED_TRACE(std::string(v.name) + (realistic ? ", sensor errors" : ", clean field"));
      run_sim(realistic, v.name, v.tune);
    }
  }
}

TEST(QekfBatch, StateRoundTripsAndChecksItsUnit) {
  QekfBatch batch(7);
  EXPECT_EQ(batch.size(), 7u);
  Qekf<float> single;
  const Vec3f accel(0.3f, -0.2f, 9.7f), mag(5.0f, 20.0f, -40.0f);
  for (int i = 0; i < 50; ++i) single.update(Vec3f(0.01f, 0.02f, -0.03f), accel, mag, 0.01f);
  QekfState<float> s = single.state();
  s.mag_offset_info(1, 2) = 3.0f;  // a field the hot path never reads
  batch.set_state(6, s);
  const QekfState<float> back = batch.state(6);
  EXPECT_EQ(back.P, s.P);
  EXPECT_EQ(back.q_enu_from_imu.coeffs(), s.q_enu_from_imu.coeffs());
  EXPECT_EQ(back.mag_offset_info, s.mag_offset_info);
  EXPECT_EQ(back.vib_history, s.vib_history);
  EXPECT_EQ(back.last_status, s.last_status);
  EXPECT_FALSE(batch.state(5).initialized);
  EXPECT_THROW(batch.state(7), std::out_of_range);
  EXPECT_THROW(batch.reset(7), std::out_of_range);
  EXPECT_THROW(QekfBatch(0), std::invalid_argument);
}

}  // namespace
