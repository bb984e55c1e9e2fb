// SPDX-License-Identifier: Apache-2.0
// gk_eval_broad: runs the fusion filters causally over every BROAD CSV of a directory and prints
// per-trial and mean total / heading / inclination RMSE with the metric of data/broad/README.md.
//
//   gk_eval_broad [DIR] [--check] [--set NAME=VALUE]... [--trace SUBSTRING OUT.csv]
//   gk_eval_broad [DIR] --cross-validate [--check] [--set NAME=VALUE]... [--only SUBSTRING]...
//   gk_eval_broad [DIR] --gyro-scale [--reference-shift SAMPLES] [--only SUBSTRING]...
//
// --only keeps the trials whose file name contains one of the substrings (all by default).
// DIR defaults to ../shared/data/broad relative to the repository. --check makes the exit status
// non-zero when the targets of docs/fusion.md are missed. --set overrides a QekfParams field (for
// studying the parameters; the defaults are what is reported). One parameter set for all trials:
// the QekfParams defaults plus the magnetometer delay of BROAD's IMU.
//
// --cross-validate: leave-one-out over the trials. For each held-out trial the QEKF parameters
// that fit the data (kSearch below) are tuned on the other trials by the procedure the defaults
// were chosen with (docs/fusion.md, "How they were chosen"): a coordinate search over fixed
// grids, starting at the defaults, minimising the mean 9D total RMSE; then the held-out trial is
// scored with them. Every configuration's per-trial RMSEs are computed once and shared by all
// folds (a fold's objective is the mean of those 14 numbers), so the whole run costs the number
// of distinct configurations visited times one pass over the trials. With --check the exit
// status is 1 when the cross-validated mean is above issue 25's 1.8 deg.
//
// Diagnostics of the benchmark, not of a filter (docs/fusion.md, "Where the error is now"):
// --reference-shift N scores every estimate against the reference N samples later (N < 0:
// earlier), to measure how much of an error is the reference's timing; no filter sees it.
// --gyro-scale fits, per trial, the 3x3 matrix M with theta_ref = M theta_gyro over 20-sample
// windows of the movement phases (theta: the rotation vector of the window's rotation, from the
// integrated gyro and from the reference): its diagonal is the gyro's scale against the
// reference, its off-diagonal the misalignment; also the scale per rate band.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "common/imu_csv.hpp"
#include "fusion/madgwick.hpp"
#include "fusion/qekf.hpp"
#include "util/files.hpp"

namespace {

/// printf into the end of @p out.
[[gnu::format(printf, 2, 3)]] void append_format(std::string &out, const char *format, ...) {
  char line[256];
  va_list args;
  va_start(args, format);
  const int n = std::vsnprintf(line, sizeof line, format, args);
  va_end(args);
  if (n > 0) out.append(line, std::min(static_cast<std::size_t>(n), sizeof line - 1));
}

using gk::fusion::Madgwick;
using gk::fusion::MadgwickParams;
using gk::fusion::Qekf;
using gk::fusion::QekfParams;
using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;

constexpr double kRadToDeg = 57.29577951308232;
constexpr double kBroadMagDelay_s = 0.012;

// Accumulates squared errors with the README's metric.
struct ErrorAccumulator {
  double total2 = 0, heading2 = 0, incl2 = 0;
  std::size_t n = 0;

  static void errors(const Quat &q_est, const Quat &q_ref, double &total, double &heading,
                     double &incl) {
    Quat e = q_est * q_ref.conjugate();  // error in the ENU frame
    e.normalize();
    const double w = std::abs(e.w());
    const double z = std::abs(e.z());
    total = 2.0 * std::acos(std::min(1.0, w));
    heading = 2.0 * std::atan(z / w);
    incl = 2.0 * std::acos(std::min(1.0, std::sqrt(w * w + z * z)));
  }
  void add(const Quat &q_est, const Quat &q_ref) {
    double t, h, i;
    errors(q_est, q_ref, t, h, i);
    total2 += t * t;
    heading2 += h * h;
    incl2 += i * i;
    ++n;
  }
  double total_deg() const { return n ? std::sqrt(total2 / double(n)) * kRadToDeg : NAN; }
  double heading_deg() const { return n ? std::sqrt(heading2 / double(n)) * kRadToDeg : NAN; }
  double incl_deg() const { return n ? std::sqrt(incl2 / double(n)) * kRadToDeg : NAN; }
};

struct Sample {
  Vec3 gyro, acc, mag;
  double dt;
  Quat ref;
  bool scored;
};

std::vector<Sample> to_samples(const gk::imu_csv::ImuRecording &rec) {
  std::vector<Sample> out;
  out.reserve(rec.rows.size());
  for (std::size_t i = 0; i < rec.rows.size(); ++i) {
    const gk::imu_csv::ImuRow &r = rec.rows[i];
    Sample s;
    s.gyro = Vec3(r.gyro_rad_s[0], r.gyro_rad_s[1], r.gyro_rad_s[2]);
    s.acc = Vec3(r.accel_m_s2[0], r.accel_m_s2[1], r.accel_m_s2[2]);
    s.mag = Vec3(r.mag_uT[0], r.mag_uT[1], r.mag_uT[2]);
    s.dt = gk::imu_csv::step_s(rec.rows, i);  // as `glovekit fuse`
    const auto &q = r.ref_q_enu_from_imu_wxyz;
    s.ref = Quat(q[0], q[1], q[2], q[3]);
    s.scored = r.movement == 1 && std::isfinite(q[0]) && std::isfinite(q[1]) &&
               std::isfinite(q[2]) && std::isfinite(q[3]);
    out.push_back(s);
  }
  return out;
}

// Pairs each sample with the reference @p shift samples later (earlier for shift < 0); a sample
// whose partner is outside the recording or unscored is not scored.
void shift_reference(std::vector<Sample> &samples, int shift) {
  if (shift == 0) return;
  const std::vector<Sample> orig = samples;
  const long n = static_cast<long>(orig.size());
  for (long k = 0; k < n; ++k) {
    const long j = k + shift;
    const bool inside = j >= 0 && j < n;
    samples[k].ref = inside ? orig[j].ref : Quat::Identity();
    samples[k].scored = orig[k].scored && inside && orig[j].scored;
  }
}

Vec3 rotation_vector(Quat q) {
  if (q.w() < 0) q.coeffs() *= -1.0;
  const double s = q.vec().norm();
  if (s < 1e-12) return 2.0 * q.vec();
  return q.vec() * (2.0 * std::atan2(s, q.w()) / s);
}

// --gyro-scale (see the header): least squares theta_ref = M theta_gyro over windows of
// kWindow samples, every kWindow / 2 samples, where both ends are scored and the window turned
// by more than 0.05 rad.
int gyro_scale(const std::string &name, const std::vector<Sample> &samples) {
  constexpr std::size_t kWindow = 20;
  constexpr double kBandEdges_rad_s[] = {1.0, 2.0, 4.0, 8.0};
  constexpr int kBands = 5;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero(), B = Eigen::Matrix3d::Zero();
  double band_num[kBands] = {}, band_den[kBands] = {};
  std::vector<std::pair<Vec3, Vec3>> pairs;
  for (std::size_t k = 0; k + kWindow < samples.size(); k += kWindow / 2) {
    if (!samples[k].scored || !samples[k + kWindow].scored) continue;
    Quat q_gyro = Quat::Identity();
    double dt = 0;
    for (std::size_t j = k + 1; j <= k + kWindow; ++j) {
      const Vec3 step = samples[j].gyro * samples[j].dt;
      const double a = step.norm();
      q_gyro = q_gyro * (a > 1e-12 ? Quat(Eigen::AngleAxisd(a, step / a)) : Quat::Identity());
      dt += samples[j].dt;
    }
    const Vec3 th_gyro = rotation_vector(q_gyro);
    if (th_gyro.norm() < 0.05) continue;
    const Vec3 th_ref = rotation_vector(samples[k].ref.conjugate() * samples[k + kWindow].ref);
    A += th_ref * th_gyro.transpose();
    B += th_gyro * th_gyro.transpose();
    pairs.emplace_back(th_gyro, th_ref);
    const double rate = th_gyro.norm() / dt;
    int band = 0;
    while (band < kBands - 1 && rate >= kBandEdges_rad_s[band]) ++band;
    band_num[band] += th_ref.dot(th_gyro);
    band_den[band] += th_gyro.squaredNorm();
  }
  if (pairs.size() < 10) {
    std::printf("%-42s | too few windows (%zu)\n", name.c_str(), pairs.size());
    return 0;
  }
  const Eigen::Matrix3d M = A * B.inverse();
  double res2 = 0;
  for (const auto &[g, r] : pairs) res2 += (r - M * g).squaredNorm();
  const Eigen::Matrix3d off = M - Eigen::Matrix3d(M.diagonal().asDiagonal());
  std::printf("%-42s | %5zu | %.4f %.4f %.4f | %7.4f | %6.4f |", name.c_str(), pairs.size(),
              M(0, 0), M(1, 1), M(2, 2), off.cwiseAbs().maxCoeff(),
              std::sqrt(res2 / double(pairs.size())));
  for (int b = 0; b < kBands; ++b) {
    std::printf(" %6.4f", band_den[b] > 0 ? band_num[b] / band_den[b] : NAN);
  }
  std::printf("\n");
  return 0;
}

template <typename Filter, typename Step>
ErrorAccumulator run(const std::vector<Sample> &samples, Filter &filter, Step step,
                     std::string *trace = nullptr) {
  ErrorAccumulator acc;
  for (const Sample &s : samples) {
    const auto out = step(filter, s);
    if (trace) {
      double t, h, i;
      ErrorAccumulator::errors(out.q_enu_from_imu, s.ref, t, h, i);
      {
        Quat e = out.q_enu_from_imu * s.ref.conjugate();
        if (e.w() < 0) e.coeffs() *= -1.0;
        h = 2.0 * std::atan2(e.z(), e.w());  // signed, for the trace
      }
      append_format(*trace, "%d,%.3f,%.3f,%.3f,%u", s.scored ? 1 : 0, t * kRadToDeg, h * kRadToDeg,
                    i * kRadToDeg, out.status);
      if constexpr (requires { out.mag_offset_uT; }) {
        append_format(*trace, ",%.5f,%.5f,%.5f,%.2f,%.2f,%.2f", out.gyro_bias_rad_s.x(),
                      out.gyro_bias_rad_s.y(), out.gyro_bias_rad_s.z(), out.mag_offset_uT.x(),
                      out.mag_offset_uT.y(), out.mag_offset_uT.z());
        const auto &P = filter.state().P;
        append_format(*trace, ",%.3g,%.3g,%.3g", std::sqrt(P(3, 3)), std::sqrt(P(4, 4)),
                      std::sqrt(P(5, 5)));
      }
      trace->push_back('\n');
    }
    if (s.scored) acc.add(out.q_enu_from_imu, s.ref);
  }
  return acc;
}

std::map<std::string, std::function<void(QekfParams &, double)>> param_setters() {
  std::map<std::string, std::function<void(QekfParams &, double)>> m;
#define GK_PARAM(name) m[#name] = [](QekfParams &p, double v) { p.name = v; }
#define GK_PARAM_BOOL(name) m[#name] = [](QekfParams &p, double v) { p.name = v != 0.0; }
  GK_PARAM(gyro_noise_density_rad_s_rthz);
  GK_PARAM(gyro_bias_random_walk_rad_s_rts);
  GK_PARAM(gyro_bias_init_sigma_rad_s);
  GK_PARAM(gyro_bias_clip_rad_s);
  GK_PARAM_BOOL(estimate_gyro_bias);
  GK_PARAM(accel_noise_m_s2);
  GK_PARAM(accel_lowpass_tau_s);
  GK_PARAM(accel_norm_tolerance_m_s2);
  GK_PARAM(accel_gyro_rate_tolerance_rad_s);
  GK_PARAM(accel_reject_m_s2);
  GK_PARAM(accel_vibration_tolerance_m_s2);
  GK_PARAM(accel_vibration_tau_s);
  GK_PARAM(mag_noise_uT);
  GK_PARAM(mag_delay_s);
  GK_PARAM(mag_norm_tolerance);
  GK_PARAM(mag_dip_tolerance_rad);
  GK_PARAM(mag_reference_tau_s);
  GK_PARAM(mag_new_field_time_s);
  GK_PARAM(mag_min_undisturbed_time_s);
  GK_PARAM(mag_gate_sigmas);
  GK_PARAM(mag_gate_min_rad);
  GK_PARAM(mag_gate_max_time_s);
  GK_PARAM_BOOL(mag_updates_bias);
  GK_PARAM(mag_disturbed_heading_noise_rad_rts);
  GK_PARAM(mag_offset_window_s);
  GK_PARAM(mag_offset_min_excitation);
  GK_PARAM(mag_offset_max_residual_uT);
  GK_PARAM(mag_offset_min_uT);
  GK_PARAM(rest_filter_tau_s);
  GK_PARAM(rest_gyro_threshold_rad_s);
  GK_PARAM(rest_accel_threshold_m_s2);
  GK_PARAM(rest_min_time_s);
  GK_PARAM(rest_bias_noise_rad_s);
  GK_PARAM(init_tilt_sigma_rad);
  GK_PARAM(init_heading_sigma_rad);
#undef GK_PARAM
#undef GK_PARAM_BOOL
  return m;
}

struct TrialResult {
  std::string name;
  ErrorAccumulator qekf9, qekf6;
  std::vector<ErrorAccumulator> madg9, madg6;  // one per beta
};

double mean_of(const std::vector<TrialResult> &trials,
               const std::function<double(const TrialResult &)> &f) {
  double s = 0;
  for (const auto &t : trials) s += f(t);
  return trials.empty() ? NAN : s / double(trials.size());
}

struct LoadedTrial {
  std::string name;
  std::vector<Sample> samples;
};

// 9D total RMSE [deg] of the QEKF with @p params on one trial.
double qekf9_total_deg(const std::vector<Sample> &samples, const QekfParams &params) {
  Qekf<double> f(params);
  return run(samples, f,
             [](Qekf<double> &k, const Sample &s) { return k.update(s.gyro, s.acc, s.mag, s.dt); })
      .total_deg();
}

// The parameters that only fit the data (docs/fusion.md, "Parameters"), each with the grid the
// search may visit; the defaults are on every grid. The rest are physical (sensor noise
// densities, the datasheet's bias stability, BROAD's sampling rate, the magnetometer delay) or
// published thresholds (VQF's rest and disturbance limits) and are not tuned.
struct SearchDim {
  const char *name;
  double QekfParams::*field;
  std::vector<double> values;
};

std::vector<SearchDim> search_space() {
  return {
      {"mag_noise_uT", &QekfParams::mag_noise_uT, {1.5, 2.0, 2.5, 3.0, 4.0, 5.0}},
      {"gyro_noise_density_rad_s_rthz",
       &QekfParams::gyro_noise_density_rad_s_rthz,
       {3e-4, 5e-4, 1e-3, 2e-3}},
      {"accel_noise_m_s2", &QekfParams::accel_noise_m_s2, {0.25, 0.35, 0.5, 0.7, 1.0}},
      {"mag_gate_min_rad", &QekfParams::mag_gate_min_rad, {0.2, 0.3, 0.4}},
      {"mag_reference_tau_s", &QekfParams::mag_reference_tau_s, {10.0, 20.0, 40.0, 80.0}},
      {"accel_vibration_tolerance_m_s2",
       &QekfParams::accel_vibration_tolerance_m_s2,
       {0.0, 4.0, 8.0, 16.0}},
  };
}

// Per-trial 9D total RMSE of every configuration visited, keyed by its grid indices: a
// configuration is run over all trials once and reused by every fold.
class ConfigCache {
 public:
  ConfigCache(const std::vector<LoadedTrial> &trials, const QekfParams &base,
              const std::vector<SearchDim> &space)
      : trials_(trials), base_(base), space_(space) {}

  QekfParams params_of(const std::vector<std::size_t> &idx) const {
    QekfParams p = base_;
    for (std::size_t d = 0; d < space_.size(); ++d) p.*(space_[d].field) = space_[d].values[idx[d]];
    return p;
  }
  const std::vector<double> &scores(const std::vector<std::size_t> &idx) {
    auto it = cache_.find(idx);
    if (it != cache_.end()) return it->second;
    const QekfParams p = params_of(idx);
    std::vector<double> per_trial;
    per_trial.reserve(trials_.size());
    for (const LoadedTrial &t : trials_) per_trial.push_back(qekf9_total_deg(t.samples, p));
    return cache_.emplace(idx, std::move(per_trial)).first->second;
  }
  std::size_t size() const { return cache_.size(); }

 private:
  const std::vector<LoadedTrial> &trials_;
  QekfParams base_;
  const std::vector<SearchDim> &space_;
  std::map<std::vector<std::size_t>, std::vector<double>> cache_;
};

// Mean of the per-trial scores over the trials that are not @p held_out (SIZE_MAX: all).
double fold_mean(const std::vector<double> &per_trial, std::size_t held_out) {
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < per_trial.size(); ++i) {
    if (i == held_out) continue;
    sum += per_trial[i];
    ++n;
  }
  return n ? sum / double(n) : NAN;
}

// The tuning procedure: coordinate search from the defaults. Each pass tries every grid value of
// each dimension in turn with the others fixed and moves to the best one only if it lowers the
// objective by more than 0.005 deg (ties keep the current value, so the result does not depend
// on noise in the third decimal); passes repeat until one changes nothing (at most 4).
// Deterministic: fixed grids, fixed order.
std::vector<std::size_t> tune(ConfigCache &cache, const std::vector<SearchDim> &space,
                              const std::vector<std::size_t> &start, std::size_t held_out) {
  std::vector<std::size_t> cur = start;
  double cur_score = fold_mean(cache.scores(cur), held_out);
  for (int pass = 0; pass < 4; ++pass) {
    bool changed = false;
    for (std::size_t d = 0; d < space.size(); ++d) {
      std::vector<std::size_t> best = cur;
      double best_score = cur_score;
      for (std::size_t v = 0; v < space[d].values.size(); ++v) {
        if (v == cur[d]) continue;
        std::vector<std::size_t> cand = cur;
        cand[d] = v;
        const double sc = fold_mean(cache.scores(cand), held_out);
        if (sc < best_score - 0.005) {
          best = cand;
          best_score = sc;
        }
      }
      if (best != cur) {
        cur = best;
        cur_score = best_score;
        changed = true;
      }
    }
    if (!changed) break;
  }
  return cur;
}

std::string describe(const std::vector<SearchDim> &space, const std::vector<std::size_t> &idx) {
  std::string out;
  for (std::size_t d = 0; d < space.size(); ++d) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%s%s=%g", d ? " " : "", space[d].name, space[d].values[idx[d]]);
    out += buf;
  }
  return out;
}

// Leave-one-out: prints per trial the in-sample RMSE (parameters tuned on all trials) and the
// held-out one (tuned without it), their means and spreads. Returns 0; with @p check 1 when the
// cross-validated mean is above issue 25's 1.8 deg; 2 if a start value is not on its grid or
// there are fewer than two trials.
int cross_validate(const std::vector<LoadedTrial> &trials, const QekfParams &base, bool check) {
  const std::vector<SearchDim> space = search_space();
  // The start point: the given parameters (the defaults, or --set values), which must be on
  // the grids.
  std::vector<std::size_t> start(space.size());
  for (std::size_t d = 0; d < space.size(); ++d) {
    const auto &vals = space[d].values;
    const auto it = std::find(vals.begin(), vals.end(), base.*(space[d].field));
    start[d] = static_cast<std::size_t>(it - vals.begin());
    if (it == vals.end()) {
      std::fprintf(stderr, "gk_eval_broad: the start value of %s is not on its grid\n",
                   space[d].name);
      return 2;
    }
  }
  if (trials.size() < 2) {
    std::fprintf(stderr, "gk_eval_broad: --cross-validate needs at least two trials\n");
    return 2;
  }
  const auto t0 = std::chrono::steady_clock::now();
  ConfigCache cache(trials, base, space);
  const std::size_t n = trials.size();
  const std::vector<double> &defaults = cache.scores(start);
  const std::vector<std::size_t> all = tune(cache, space, start, SIZE_MAX);
  const std::vector<double> in_sample = cache.scores(all);
  std::vector<double> held(n);
  std::vector<std::vector<std::size_t>> chosen(n);
  for (std::size_t i = 0; i < n; ++i) {
    chosen[i] = tune(cache, space, start, i);
    held[i] = cache.scores(chosen[i])[i];
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::printf(
      "BROAD leave-one-out, QEKF 9D total RMSE [deg], movement phases. in-sample: tuned on all "
      "%zu trials; held-out: tuned on the other %zu\n",
      n, n - 1);
  std::printf("tuned on all: %s\n", describe(space, all).c_str());
  std::printf("%-42s | %8s %9s %8s | %s\n", "trial", "defaults", "in-sample", "held-out",
              "parameters tuned without it");
  for (std::size_t i = 0; i < n; ++i) {
    std::printf("%-42s | %8.2f %9.2f %8.2f | %s\n", trials[i].name.c_str(), defaults[i],
                in_sample[i], held[i],
                chosen[i] == all ? "(same as tuned on all)" : describe(space, chosen[i]).c_str());
  }
  const auto stats = [](const std::vector<double> &v, double &mean, double &sd, double &mn,
                        double &mx) {
    mean = fold_mean(v, SIZE_MAX);
    double ss = 0;
    for (double x : v) ss += (x - mean) * (x - mean);
    sd = v.size() > 1 ? std::sqrt(ss / double(v.size() - 1)) : 0.0;
    mn = *std::min_element(v.begin(), v.end());
    mx = *std::max_element(v.begin(), v.end());
  };
  std::vector<double> gap(n);
  for (std::size_t i = 0; i < n; ++i) gap[i] = held[i] - in_sample[i];
  double m, sd, mn, mx;
  stats(defaults, m, sd, mn, mx);
  std::printf("%-42s | mean %.2f, sd over trials %.2f, min %.2f, max %.2f\n", "defaults", m, sd, mn,
              mx);
  stats(in_sample, m, sd, mn, mx);
  std::printf("%-42s | mean %.2f, sd over trials %.2f, min %.2f, max %.2f\n", "in-sample", m, sd,
              mn, mx);
  stats(held, m, sd, mn, mx);
  std::printf("%-42s | mean %.2f, sd over trials %.2f, min %.2f, max %.2f\n",
              "held-out (cross-validated)", m, sd, mn, mx);
  stats(gap, m, sd, mn, mx);
  std::printf("%-42s | mean %+.2f, sd %.2f, min %+.2f, max %+.2f\n", "held-out - in-sample", m, sd,
              mn, mx);
  std::printf("%zu configurations run (%zu trials each) in %.1f s\n", cache.size(), n, seconds);
  if (check) {
    const double held_mean = fold_mean(held, SIZE_MAX);
    const bool ok = held_mean <= 1.8;
    std::printf("%s: cross-validated mean %.2f %s 1.8 deg\n", ok ? "target met" : "FAIL", held_mean,
                ok ? "<=" : ">");
    return ok ? 0 : 1;
  }
  return 0;
}

int usage(const char *msg) {
  std::fprintf(stderr,
               "gk_eval_broad: %s\nusage: gk_eval_broad [DIR] [--check] [--set NAME=VALUE]... "
               "[--trace SUBSTRING OUT.csv] [--cross-validate] [--only SUBSTRING]... "
               "[--reference-shift SAMPLES] [--gyro-scale]\n",
               msg);
  return 2;
}

}  // namespace

int main(int argc, char **argv) {
  std::filesystem::path dir =
      std::filesystem::path(GK_SOURCE_DIR) / ".." / "shared" / "data" / "broad";
  bool check = false;
  bool cross = false;
  bool gyro_check = false;
  int reference_shift = 0;
  std::vector<std::string> only;
  QekfParams params;
  // The one BROAD-specific value, a property of its IMU (myon aktos-t), not a tuning: its
  // magnetometer samples lag its gyro by 3.5 samples (docs/fusion.md, "Magnetometer delay").
  params.mag_delay_s = kBroadMagDelay_s;
  const auto setters = param_setters();
  std::string trace_match, trace_path;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--check") {
      check = true;
    } else if (arg == "--cross-validate") {
      cross = true;
    } else if (arg == "--gyro-scale") {
      gyro_check = true;
    } else if (arg == "--reference-shift") {
      if (i + 1 >= argc) return usage("--reference-shift needs SAMPLES");
      char *end = nullptr;
      const long v = std::strtol(argv[++i], &end, 10);
      if (end == argv[i] || *end != '\0' || v < -100 || v > 100) {
        return usage("--reference-shift needs an integer in -100..100");
      }
      reference_shift = static_cast<int>(v);
    } else if (arg == "--set") {
      if (i + 1 >= argc) return usage("--set needs NAME=VALUE");
      const std::string kv = argv[++i];
      const auto eq = kv.find('=');
      if (eq == std::string::npos) return usage("--set needs NAME=VALUE");
      const auto it = setters.find(kv.substr(0, eq));
      if (it == setters.end()) return usage(("unknown parameter " + kv.substr(0, eq)).c_str());
      char *end = nullptr;
      const double v = std::strtod(kv.c_str() + eq + 1, &end);
      if (end == kv.c_str() + eq + 1 || *end != '\0') return usage("bad value");
      it->second(params, v);
    } else if (arg == "--only") {
      if (i + 1 >= argc) return usage("--only needs SUBSTRING");
      only.emplace_back(argv[++i]);
    } else if (arg == "--trace") {
      if (i + 2 >= argc) return usage("--trace needs SUBSTRING OUT.csv");
      trace_match = argv[++i];
      trace_path = argv[++i];
    } else if (!arg.empty() && arg[0] == '-') {
      return usage(("unknown option " + arg).c_str());
    } else {
      dir = arg;
    }
  }
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (const auto &e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.path().extension() != ".csv") continue;
    const std::string stem = e.path().stem().string();
    const bool wanted = only.empty() || std::any_of(only.begin(), only.end(), [&](const auto &o) {
                          return stem.find(o) != std::string::npos;
                        });
    if (wanted) files.push_back(e.path());
  }
  if (ec || files.empty()) {
    std::fprintf(stderr, "gk_eval_broad: no CSV files in %s\n", dir.string().c_str());
    return 2;
  }
  std::sort(files.begin(), files.end());

  std::vector<LoadedTrial> loaded;
  for (const auto &path : files) {
    gk::imu_csv::ImuRecording rec;
    try {
      rec = gk::imu_csv::read_imu_csv(path.string());
    } catch (const gk::imu_csv::ImuCsvError &e) {
      std::fprintf(stderr, "gk_eval_broad: %s\n", e.what());
      return 2;
    }
    if (!rec.has_mag || !rec.has_ref || !rec.has_movement) {
      std::fprintf(stderr, "gk_eval_broad: %s lacks mag, ref or movement columns\n",
                   path.string().c_str());
      return 2;
    }
    loaded.push_back({path.stem().string(), to_samples(rec)});
    shift_reference(loaded.back().samples, reference_shift);
  }
  if (gyro_check) {
    std::printf("gyro against the reference over %d-sample windows (reference shift %d):\n", 20,
                reference_shift);
    std::printf("%-42s | %5s | %-20s | %7s | %6s | scale by rate <1 / 1-2 / 2-4 / 4-8 / >8 rad/s\n",
                "trial", "n", "scale x y z", "misal.", "res rad");
    for (const LoadedTrial &lt : loaded) gyro_scale(lt.name, lt.samples);
    return 0;
  }
  if (cross) return cross_validate(loaded, params, check);

  const std::vector<double> betas = {0.005, 0.01, 0.02, 0.03, 0.04, 0.06, 0.08, 0.1, 0.15, 0.2};
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<TrialResult> trials;
  for (const LoadedTrial &lt : loaded) {
    const std::vector<Sample> &samples = lt.samples;
    TrialResult tr;
    tr.name = lt.name;

    // The trace of the (last) matching trial, written through gk_files like every file the
    // project writes: in place only when complete, an unwritable path a clear error.
    std::string trace;
    const bool traced = !trace_match.empty() && tr.name.find(trace_match) != std::string::npos;
    {
      Qekf<double> f(params);
      tr.qekf9 = run(
          samples, f,
          [](Qekf<double> &k, const Sample &s) { return k.update(s.gyro, s.acc, s.mag, s.dt); },
          traced ? &trace : nullptr);
    }
    if (traced) {
      if (auto e = gk::files::write_file(trace_path, trace, gk::files::FileMode::Shared)) {
        std::fprintf(stderr, "gk_eval_broad: --trace: %s\n", e->message.c_str());
        return 1;
      }
    }
    {
      QekfParams p6 = params;
      p6.use_magnetometer = false;
      Qekf<double> f(p6);
      tr.qekf6 = run(samples, f, [](Qekf<double> &k, const Sample &s) {
        return k.update(s.gyro, s.acc, s.dt);
      });
    }
    for (const double beta : betas) {
      MadgwickParams mp;
      mp.beta_rad_s = beta;
      Madgwick<double> m9(mp);
      tr.madg9.push_back(run(samples, m9, [](Madgwick<double> &k, const Sample &s) {
        return k.update(s.gyro, s.acc, s.mag, s.dt);
      }));
      Madgwick<double> m6(mp);
      tr.madg6.push_back(run(samples, m6, [](Madgwick<double> &k, const Sample &s) {
        return k.update(s.gyro, s.acc, s.dt);
      }));
    }
    trials.push_back(std::move(tr));
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  // Madgwick at its best single gain over all trials (9D by total, 6D by inclination).
  std::size_t best9 = 0, best6 = 0;
  for (std::size_t b = 0; b < betas.size(); ++b) {
    if (mean_of(trials, [&](const TrialResult &t) { return t.madg9[b].total_deg(); }) <
        mean_of(trials, [&](const TrialResult &t) { return t.madg9[best9].total_deg(); })) {
      best9 = b;
    }
    if (mean_of(trials, [&](const TrialResult &t) { return t.madg6[b].incl_deg(); }) <
        mean_of(trials, [&](const TrialResult &t) { return t.madg6[best6].incl_deg(); })) {
      best6 = b;
    }
  }

  std::printf(
      "BROAD RMSE [deg], movement phases; QEKF defaults unless --set; Madgwick 9D beta=%g, "
      "6D beta=%g\n",
      betas[best9], betas[best6]);
  std::printf("%-40s | %6s %6s %6s | %6s | %6s %6s %6s | %6s\n", "trial", "Q9tot", "Q9head",
              "Q9inc", "Q6inc", "M9tot", "M9head", "M9inc", "M6inc");
  double max_total = 0;
  for (const auto &t : trials) {
    std::printf("%-40s | %6.2f %6.2f %6.2f | %6.2f | %6.2f %6.2f %6.2f | %6.2f\n", t.name.c_str(),
                t.qekf9.total_deg(), t.qekf9.heading_deg(), t.qekf9.incl_deg(), t.qekf6.incl_deg(),
                t.madg9[best9].total_deg(), t.madg9[best9].heading_deg(), t.madg9[best9].incl_deg(),
                t.madg6[best6].incl_deg());
    max_total = std::max(max_total, t.qekf9.total_deg());
  }
  const double q9t = mean_of(trials, [](const TrialResult &t) { return t.qekf9.total_deg(); });
  const double q6i = mean_of(trials, [](const TrialResult &t) { return t.qekf6.incl_deg(); });
  std::printf("%-40s | %6.2f %6.2f %6.2f | %6.2f | %6.2f %6.2f %6.2f | %6.2f\n", "MEAN", q9t,
              mean_of(trials, [](const TrialResult &t) { return t.qekf9.heading_deg(); }),
              mean_of(trials, [](const TrialResult &t) { return t.qekf9.incl_deg(); }), q6i,
              mean_of(trials, [&](const TrialResult &t) { return t.madg9[best9].total_deg(); }),
              mean_of(trials, [&](const TrialResult &t) { return t.madg9[best9].heading_deg(); }),
              mean_of(trials, [&](const TrialResult &t) { return t.madg9[best9].incl_deg(); }),
              mean_of(trials, [&](const TrialResult &t) { return t.madg6[best6].incl_deg(); }));
  std::printf("Madgwick sweep (beta: mean 9D total / mean 6D incl):");
  for (std::size_t b = 0; b < betas.size(); ++b) {
    std::printf(" %g: %.2f/%.2f", betas[b],
                mean_of(trials, [&](const TrialResult &t) { return t.madg9[b].total_deg(); }),
                mean_of(trials, [&](const TrialResult &t) { return t.madg6[b].incl_deg(); }));
  }
  std::printf("\n%zu trials in %.1f s\n", trials.size(), seconds);

  if (check) {
    bool ok = true;
    if (!(q9t <= 2.0)) {
      std::printf("FAIL: QEKF 9D mean total RMSE %.2f > 2.0 deg\n", q9t);
      ok = false;
    }
    if (!(max_total <= 8.0)) {
      std::printf("FAIL: a trial has QEKF 9D total RMSE %.2f > 8.0 deg\n", max_total);
      ok = false;
    }
    if (!(q6i <= 0.8)) {
      std::printf("FAIL: QEKF 6D mean inclination RMSE %.2f > 0.8 deg\n", q6i);
      ok = false;
    }
    std::printf("%s\n", ok ? "targets met" : "targets missed");
    return ok ? 0 : 1;
  }
  return 0;
}
