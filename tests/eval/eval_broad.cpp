// SPDX-License-Identifier: Apache-2.0
// gk_eval_broad: runs the fusion filters causally over every BROAD CSV of a directory and prints
// per-trial and mean total / heading / inclination RMSE with the metric of data/broad/README.md.
//
//   gk_eval_broad [DIR] [--check] [--set NAME=VALUE]... [--trace SUBSTRING OUT.csv]
//
// DIR defaults to ../shared/data/broad relative to the repository. --check makes the exit status
// non-zero when the targets of docs/fusion.md are missed. --set overrides a QekfParams field (for
// studying the parameters; the defaults are what is reported). One parameter set for all trials:
// the QekfParams defaults plus the magnetometer delay of BROAD's IMU.
#include <algorithm>
#include <chrono>
#include <cmath>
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

namespace {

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
  double t_prev = rec.rows.empty() ? 0.0 : rec.rows.front().t_s;
  bool first = true;
  for (const auto &r : rec.rows) {
    Sample s;
    s.gyro = Vec3(r.gyro_rad_s[0], r.gyro_rad_s[1], r.gyro_rad_s[2]);
    s.acc = Vec3(r.accel_m_s2[0], r.accel_m_s2[1], r.accel_m_s2[2]);
    s.mag = Vec3(r.mag_uT[0], r.mag_uT[1], r.mag_uT[2]);
    // The first sample has no predecessor: use the nominal rate so that it counts as a sample.
    s.dt = first ? 1.0 / 285.714 : r.t_s - t_prev;
    first = false;
    t_prev = r.t_s;
    const auto &q = r.ref_q_enu_from_imu_wxyz;
    s.ref = Quat(q[0], q[1], q[2], q[3]);
    s.scored = r.movement == 1 && std::isfinite(q[0]) && std::isfinite(q[1]) &&
               std::isfinite(q[2]) && std::isfinite(q[3]);
    out.push_back(s);
  }
  return out;
}

template <typename Filter, typename Step>
ErrorAccumulator run(const std::vector<Sample> &samples, Filter &filter, Step step,
                     std::FILE *trace = nullptr) {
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
      std::fprintf(trace, "%d,%.3f,%.3f,%.3f,%u", s.scored ? 1 : 0, t * kRadToDeg, h * kRadToDeg,
                   i * kRadToDeg, out.status);
      if constexpr (requires { out.mag_offset_uT; }) {
        std::fprintf(trace, ",%.5f,%.5f,%.5f,%.2f,%.2f,%.2f", out.gyro_bias_rad_s.x(),
                     out.gyro_bias_rad_s.y(), out.gyro_bias_rad_s.z(), out.mag_offset_uT.x(),
                     out.mag_offset_uT.y(), out.mag_offset_uT.z());
        const auto &P = filter.state().P;
        std::fprintf(trace, ",%.3g,%.3g,%.3g", std::sqrt(P(3, 3)), std::sqrt(P(4, 4)),
                     std::sqrt(P(5, 5)));
      }
      std::fputc('\n', trace);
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

int usage(const char *msg) {
  std::fprintf(stderr,
               "gk_eval_broad: %s\nusage: gk_eval_broad [DIR] [--check] [--set NAME=VALUE]... "
               "[--trace SUBSTRING OUT.csv]\n",
               msg);
  return 2;
}

}  // namespace

int main(int argc, char **argv) {
  std::filesystem::path dir =
      std::filesystem::path(GK_SOURCE_DIR) / ".." / "shared" / "data" / "broad";
  bool check = false;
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
    if (e.path().extension() == ".csv") files.push_back(e.path());
  }
  if (ec || files.empty()) {
    std::fprintf(stderr, "gk_eval_broad: no CSV files in %s\n", dir.string().c_str());
    return 2;
  }
  std::sort(files.begin(), files.end());

  const std::vector<double> betas = {0.005, 0.01, 0.02, 0.03, 0.04, 0.06, 0.08, 0.1, 0.15, 0.2};
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<TrialResult> trials;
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
    const std::vector<Sample> samples = to_samples(rec);
    TrialResult tr;
    tr.name = path.stem().string();

    std::FILE *trace = nullptr;
    if (!trace_match.empty() && tr.name.find(trace_match) != std::string::npos) {
      trace = std::fopen(trace_path.c_str(), "w");
    }
    {
      Qekf<double> f(params);
      tr.qekf9 = run(
          samples, f,
          [](Qekf<double> &k, const Sample &s) { return k.update(s.gyro, s.acc, s.mag, s.dt); },
          trace);
    }
    if (trace) std::fclose(trace);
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
