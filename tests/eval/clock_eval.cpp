// SPDX-License-Identifier: Apache-2.0
// gk_eval_clock: how well util::ClockMapper maps device microseconds to host nanoseconds.
//
//   gk_eval_clock [--check] [--duration S] [--pty-seconds S] [--seed N] [--no-pty]
//
// (a) Simulated links. A glove samples at 100 Hz; its clock runs at (1 + r) times the host's
//     (r = 0, +-50, +200 ppm: crystals are specified at +-20..50 ppm, a cheap RC-trimmed one is
//     worse). Every frame reaches the host after a transport delay = a constant floor + jitter:
//       usb-1ms   USB full-speed: 125 us floor, the 1 ms poll phase (uniform), host scheduling
//                 gamma(k=2, 50 us);
//       usb-busy  the same on a busy host: 1 % of frames 2-10 ms late (preemption);
//       bt-spp    Bluetooth SPP: frames leave the radio at connection events 5-30 ms apart
//                 (uniform), 2 ms floor, 0.3 % of events stalled 50-200 ms (retransmissions);
//       bt-noisy  the same with 3 % stalls: a congested 2.4 GHz band.
//     The mapped time is compared with the true sample time. A constant delay is not observable
//     from one-way timestamps, so the errors are given net of the link's floor (the floor is
//     what a round-trip time sync, CMD_TIME_SYNC, could recover). Figures over the samples after
//     the first 5 s: error p50/mean/p99/max, the largest jump of the mapped time between two frames
//     beyond the frame period (a window change), the drift estimate's error at the end, and the
//     convergence time (from which on |error| stays below 0.5 ms); over the whole run, the frames
//     whose mapped time is not after the previous frame's (t_ns strictly increases: 0 expected).
// (b) A real pseudo-terminal: the simulated glove's controller on the master at its own pace
//     (tests/transport/serial_peer.hpp), the C API on the slave. The peer's device clock is the
//     host's steady clock (no drift), so the true sample time of each frame is its device time
//     plus one offset, taken as the lower envelope of (written - device time) over the run.
//     Figures: received - true (pty and stream thread latency), t_ns - received (what the
//     mapping takes off the arrival jitter), t_ns - true (the mapping's error), the ClockMapper's
//     jitter figure, and the frames whose t_ns is not after the previous one's.
// --check: exit status 1 when the mapping misses the targets below (kTargets).
#include <glovekit/glovekit.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "transport/serial_peer.hpp"
#include "util/clock.hpp"

namespace {

constexpr double kRateHz = 100.0;
constexpr double kSettleS = 5.0;          // statistics start here
constexpr double kConvergedNs = 0.5e6;    // |error| below this counts as converged
constexpr double kCheckP99Ns = 1.0e6;     // --check: p99 |error| after kSettleS, every case
constexpr double kCheckDriftPpm = 10.0;   // --check: drift error at the end, every case
constexpr double kCheckConvergeS = 10.0;  // --check: convergence, every case
constexpr double kCheckPtyP99Ns = 2.0e6;  // --check: p99 |t_ns - true| through the pty

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::llround(p * static_cast<double>(v.size() - 1)));
  return v[i];
}

double max_abs(const std::vector<double> &v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

std::vector<double> abs_of(std::vector<double> v) {
  for (double &x : v) x = std::abs(x);
  return v;
}

enum class LinkKind { Usb, UsbBusy, Bt, BtNoisy };

struct LinkModel {
  const char *name;
  LinkKind kind;
  double floor_ns;
};

constexpr LinkModel kLinks[] = {
    {"usb-1ms", LinkKind::Usb, 125e3},
    {"usb-busy", LinkKind::UsbBusy, 125e3},
    {"bt-spp", LinkKind::Bt, 2e6},
    {"bt-noisy", LinkKind::BtNoisy, 2e6},
};

constexpr double kDriftsPpm[] = {0.0, 50.0, -50.0, 200.0};

/// Arrival times (host ns) of frames sampled at @p true_ns, through @p link.
std::vector<double> arrivals(const LinkModel &link, const std::vector<double> &true_ns,
                             std::mt19937_64 &rng) {
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::gamma_distribution<double> sched_ns(2.0, 50e3);
  std::vector<double> out(true_ns.size());
  if (link.kind == LinkKind::Usb || link.kind == LinkKind::UsbBusy) {
    for (std::size_t i = 0; i < true_ns.size(); ++i) {
      double d = link.floor_ns + uniform(rng) * 1e6 + sched_ns(rng);
      if (link.kind == LinkKind::UsbBusy && uniform(rng) < 0.01) d += 2e6 + uniform(rng) * 8e6;
      out[i] = true_ns[i] + d;
    }
    return out;
  }
  // Bluetooth: a frame is ready floor_ns after sampling and leaves at the next connection event.
  const double stall_p = link.kind == LinkKind::BtNoisy ? 0.03 : 0.003;
  double event_ns = true_ns.front();
  std::size_t i = 0;
  while (i < true_ns.size()) {
    double next = event_ns + 5e6 + uniform(rng) * 25e6;
    if (uniform(rng) < stall_p) next += 50e6 + uniform(rng) * 150e6;
    event_ns = next;
    while (i < true_ns.size() && true_ns[i] + link.floor_ns <= event_ns) {
      out[i] = event_ns + sched_ns(rng);
      ++i;
    }
  }
  return out;
}

struct CaseResult {
  double p50_ns, p99_ns, max_ns, max_step_ns, drift_error_ppm, converge_s, jitter_ns;
  double mean_abs_ns;     // mean |error| over t >= kSettleS
  std::size_t not_later;  // frames whose t_ns was not after the previous one's, whole run
};

CaseResult run_case(const LinkModel &link, double drift_ppm, double duration_s,
                    std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const auto n = static_cast<std::size_t>(duration_s * kRateHz);
  const double host0_ns = 1.234e12;  // the host's clock when the glove booted: arbitrary
  const double device0_ns = 7.0e9;   // the glove had been up for 7 s when the link opened
  std::vector<double> true_ns(n);
  for (std::size_t i = 0; i < n; ++i)
    true_ns[i] = host0_ns + static_cast<double>(i) * 1e9 / kRateHz;
  const std::vector<double> arrival_ns = arrivals(link, true_ns, rng);
  gk::util::ClockMapper mapper;  // the window Link uses (the default)
  std::vector<double> errors;
  errors.reserve(n);
  double max_step = 0, last_bad_s = 0, prev_mapped = 0;
  std::size_t not_later = 0;
  for (std::size_t i = 0; i < n; ++i) {
    // The device counts microseconds (RAW_SAMPLES t_us) at (1 + r) times the host's rate.
    const double device_us =
        (device0_ns + (true_ns[i] - host0_ns) * (1.0 + drift_ppm * 1e-6)) / 1e3;
    const auto device_ns = static_cast<std::int64_t>(std::floor(device_us)) * 1000;
    const auto mapped = static_cast<double>(
        mapper.update(device_ns, static_cast<std::int64_t>(std::llround(arrival_ns[i]))));
    const double err = mapped - true_ns[i] - link.floor_ns;
    const double t_s = static_cast<double>(i) / kRateHz;
    if (std::abs(err) >= kConvergedNs) last_bad_s = t_s + 1.0 / kRateHz;
    if (i > 0 && !(mapped > prev_mapped)) ++not_later;
    if (t_s >= kSettleS) {
      errors.push_back(err);
      max_step = std::max(max_step, std::abs(mapped - prev_mapped - 1e9 / kRateHz));
    }
    prev_mapped = mapped;
  }
  // ClockMapper::drift() is host rate / device rate - 1.
  const double true_drift = 1.0 / (1.0 + drift_ppm * 1e-6) - 1.0;
  const auto abs_err = abs_of(errors);
  double abs_sum = 0;
  for (const double e : abs_err) abs_sum += e;
  return {percentile(errors, 0.5),
          percentile(abs_err, 0.99),
          max_abs(errors),
          max_step,
          (mapper.drift() - true_drift) * 1e6,
          last_bad_s >= duration_s ? INFINITY : last_bad_s,
          mapper.jitter_ns(),
          abs_err.empty() ? 0.0 : abs_sum / static_cast<double>(abs_err.size()),
          not_later};
}

// ---- (b) the pty path -------------------------------------------------------------------------

struct Received {
  std::uint32_t seq;
  std::int64_t device_us, t_ns, received_ns;
};

struct Collector {
  std::mutex mutex;
  std::vector<Received> frames;
};

void on_frame(gk_device *, const gk_frame *f, void *payload) {
  auto *c = static_cast<Collector *>(payload);
  std::lock_guard lock(c->mutex);
  if (c->frames.size() < c->frames.capacity()) {
    c->frames.push_back({f->sequence, f->device_time_us, f->t_ns, f->received_ns});
  }
}

struct PtyResult {
  std::size_t frames = 0;
  double recv_p50, recv_p99, recv_max;  // received - true
  double map_p50, map_p99, map_max;     // |t_ns - true| (p50 signed)
  double gap_p50, gap_p1, gap_p99;      // t_ns - received
  double recv_jitter_ns;                // std of received - true
  double converge_s;
  std::size_t not_later = 0;  // frames whose t_ns is not after the previous frame's
  bool ok = false;
};

double stddev(const std::vector<double> &v) {
  double s = 0, s2 = 0;
  for (double x : v) {
    s += x;
    s2 += x * x;
  }
  const double n = static_cast<double>(v.size());
  return n > 1 ? std::sqrt(std::max(0.0, s2 / n - (s / n) * (s / n))) : 0.0;
}

PtyResult run_pty(double seconds) {
  PtyResult out;
  if (gk_init(nullptr) != GK_OK) return out;
  gk::test::Pty pty;
  gk::sim::SimConfig config;
  config.rate_hz = static_cast<int>(kRateHz);
  config.autostart = false;
  config.sides = gk::sim::SideSelection::Right;
  gk::test::SimGlovePeer peer(pty.master(), config);
  peer.start();
  gk_device *d = nullptr;
  const std::string uri = "serial://" + pty.slave_path() + "?baud=921600";
  if (gk_device_open(&d, uri.c_str()) != GK_OK) {
    std::fprintf(stderr, "gk_eval_clock: cannot open %s: %s\n", uri.c_str(),
                 gk_last_error_message());
    gk_shutdown();
    return out;
  }
  Collector collector;
  collector.frames.reserve(static_cast<std::size_t>(seconds * kRateHz * 2 + 100));
  gk_device_set_frame_callback(d, on_frame, &collector);
  gk_device_start(d);
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  gk_device_stop(d);
  gk_device_close(d);
  peer.stop();
  gk_shutdown();

  std::map<std::uint32_t, std::int64_t> written;
  for (const auto &s : peer.sent()) written[s.seq] = s.written_ns;
  // The peer writes each frame at its device time on the host's clock (plus the write's own
  // latency): the lower envelope of (written - device) is the true offset.
  std::int64_t offset = INT64_MAX;
  for (const auto &f : collector.frames) {
    const auto w = written.find(f.seq);
    if (w != written.end()) offset = std::min(offset, w->second - f.device_us * 1000);
  }
  if (offset == INT64_MAX || collector.frames.empty()) return out;
  const std::int64_t first_us = collector.frames.front().device_us;
  std::vector<double> recv, map_err, gap;
  double last_bad_s = 0;
  for (std::size_t i = 1; i < collector.frames.size(); ++i) {
    out.not_later += collector.frames[i].t_ns <= collector.frames[i - 1].t_ns;
  }
  for (const auto &f : collector.frames) {
    const double true_ns = static_cast<double>(f.device_us * 1000 + offset);
    const double t_s = static_cast<double>(f.device_us - first_us) * 1e-6;
    const double err = static_cast<double>(f.t_ns) - true_ns;
    if (std::abs(err) >= kConvergedNs) last_bad_s = t_s;
    if (t_s < kSettleS) continue;
    recv.push_back(static_cast<double>(f.received_ns) - true_ns);
    map_err.push_back(err);
    gap.push_back(static_cast<double>(f.t_ns - f.received_ns));
  }
  if (recv.empty()) return out;
  out.frames = collector.frames.size();
  out.recv_p50 = percentile(recv, 0.5);
  out.recv_p99 = percentile(recv, 0.99);
  out.recv_max = max_abs(recv);
  out.map_p50 = percentile(map_err, 0.5);
  out.map_p99 = percentile(abs_of(map_err), 0.99);
  out.map_max = max_abs(map_err);
  out.gap_p50 = percentile(gap, 0.5);
  out.gap_p1 = percentile(gap, 0.01);
  out.gap_p99 = percentile(gap, 0.99);
  out.recv_jitter_ns = stddev(recv);
  out.converge_s = last_bad_s;
  out.ok = true;
  return out;
}

double parse_number(const char *flag, const char *text) {
  char *end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !(v > 0)) {
    std::fprintf(stderr, "gk_eval_clock: %s needs a positive number, not '%s'\n", flag, text);
    std::exit(2);
  }
  return v;
}

}  // namespace

int main(int argc, char **argv) {
  bool check = false, pty = true;
  double duration_s = 120, pty_seconds = 15;
  std::uint64_t seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--check") {
      check = true;
    } else if (a == "--no-pty") {
      pty = false;
    } else if (a == "--duration" && has_value) {
      duration_s = parse_number("--duration", argv[++i]);
    } else if (a == "--pty-seconds" && has_value) {
      pty_seconds = parse_number("--pty-seconds", argv[++i]);
    } else if (a == "--seed" && has_value) {
      seed = static_cast<std::uint64_t>(parse_number("--seed", argv[++i]));
    } else {
      std::fprintf(stderr,
                   "usage: gk_eval_clock [--check] [--duration S] [--pty-seconds S] [--seed N] "
                   "[--no-pty]\n");
      return 2;
    }
  }
  if (duration_s <= kSettleS + 1) {
    std::fprintf(stderr, "gk_eval_clock: --duration must exceed %.0f s\n", kSettleS + 1);
    return 2;
  }
  bool pass = true;
  std::printf(
      "ClockMapper on simulated links: %.0f Hz, %.0f s per case, seed %llu; errors net of\n"
      "the link's constant floor, over t >= %.0f s; converged = |error| < %.1f ms from then on\n\n",
      kRateHz, duration_s, static_cast<unsigned long long>(seed), kSettleS, kConvergedNs / 1e6);
  std::printf(
      "| link | drift ppm | floor ms | err p50 us | abs err mean us | abs err p99 us | abs err max "
      "us | max step us | t_ns not later | drift err ppm | converged s | jitter ms |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::uint64_t case_seed = seed;
  for (const LinkModel &link : kLinks) {
    for (const double ppm : kDriftsPpm) {
      const CaseResult r = run_case(link, ppm, duration_s, case_seed++);
      std::printf(
          "| %s | %+.0f | %.3f | %.1f | %.1f | %.1f | %.1f | %.1f | %zu | %+.2f | %.2f | %.2f |\n",
          link.name, ppm, link.floor_ns / 1e6, r.p50_ns / 1e3, r.mean_abs_ns / 1e3, r.p99_ns / 1e3,
          r.max_ns / 1e3, r.max_step_ns / 1e3, r.not_later, r.drift_error_ppm, r.converge_s,
          r.jitter_ns / 1e6);
      // t_ns strictly increases per glove (docs/transports.md): one frame not later fails.
      if (r.p99_ns > kCheckP99Ns || std::abs(r.drift_error_ppm) > kCheckDriftPpm ||
          !(r.converge_s <= kCheckConvergeS) || r.not_later != 0) {
        pass = false;
      }
    }
  }
  if (pty) {
    const PtyResult r = run_pty(pty_seconds);
    std::printf(
        "\nThrough a pty, the simulated glove at its own pace (%.0f Hz), %.0f s, "
        "statistics over t >= %.0f s:\n\n",
        kRateHz, pty_seconds, kSettleS);
    if (!r.ok) {
      std::printf("the pty run failed (see above)\n");
      pass = false;
    } else {
      std::printf("| figure | p50 us | p99 us | max us |\n|---|---|---|---|\n");
      std::printf("| received_ns - true | %.1f | %.1f | %.1f |\n", r.recv_p50 / 1e3,
                  r.recv_p99 / 1e3, r.recv_max / 1e3);
      std::printf("| t_ns - received_ns | %.1f | %.1f (p1 %.1f) | |\n", r.gap_p50 / 1e3,
                  r.gap_p99 / 1e3, r.gap_p1 / 1e3);
      std::printf("| t_ns - true (p50 signed, p99/max of abs) | %.1f | %.1f | %.1f |\n",
                  r.map_p50 / 1e3, r.map_p99 / 1e3, r.map_max / 1e3);
      std::printf(
          "\nframes %zu, %zu of them with t_ns not after the previous frame's; arrival jitter "
          "(std of received - true) %.1f us; converged (|t_ns - true| < %.1f ms) after %.2f s\n",
          r.frames, r.not_later, r.recv_jitter_ns / 1e3, kConvergedNs / 1e6, r.converge_s);
      if (r.map_p99 > kCheckPtyP99Ns || r.not_later != 0) pass = false;
    }
  }
  if (check) {
    std::printf(
        "\n%s: p99 <= %.1f ms, drift error <= %.0f ppm, converged <= %.0f s on every "
        "simulated link; pty p99 <= %.1f ms; t_ns strictly increasing everywhere\n",
        pass ? "PASS" : "FAIL", kCheckP99Ns / 1e6, kCheckDriftPpm, kCheckConvergeS,
        kCheckPtyP99Ns / 1e6);
    return pass ? 0 : 1;
  }
  return 0;
}
