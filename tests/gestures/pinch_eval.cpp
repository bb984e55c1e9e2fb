// SPDX-License-Identifier: Apache-2.0
// Pinch detection on the simulator (issue 23's target): the default motion with default sensor
// errors (realtime=0, both sides), solved by the engine after its automatic pose calibration, each
// pose fed to a gesture tracker (the public C API, its callback collecting the events). The
// truth: the holds of the script's pinch block labelled pinch_index .. pinch_little
// (sim/motion.hpp kPinchLabels), and the onset of each in the ground-truth poses (the same
// tracker fed the simulator's true joints). A pinch is found when the engine's tracker begins that
// finger's pinch on that side between the start of the move into the hold and 0.8 s after it;
// every other pinch begin is false, and is charged to the script block it fell in. Prints recall,
// precision, the onset latency (engine begin minus truth begin, truth time of the frames), the
// seconds of other motions seen, and the false pinches per block.
//
// gk_eval_pinch [--seed N] [--duration S] [--closed-gap-mm X] [--open-gap-mm X] [--begin X]
//               [--end X] [--check] [--check-geometric]
// --check exits 1 unless every pinch is found, no pinch is false, at least 600 s of the other
// motions were seen (unless --duration is shorter) and the largest onset latency is <= 30 ms.
// --check-geometric exits 1 unless the engine's pinch begins match the tracker's on the true
// poses one to one (within 0.3 s, same side and finger) with onsets within +-30 ms of them.
#include <glovekit/glovekit.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "sim/motion.hpp"
#include "skeleton/model.hpp"

namespace {

constexpr int kRate_hz = 100;
constexpr double kMoveBefore_s = 1.0;  // the script's move into a pinch hold takes 1.0 s
constexpr double kAfter_s = 0.8;       // and the move out of it 0.8 s

struct Begin {
  std::uint64_t index = 0;
  std::uint32_t finger = 0;
};

// One side's tracker, used only on that side's stream thread (the pose callback).
struct SideRun {
  gk_gesture_tracker *tracker = nullptr;
  std::vector<Begin> begins;
  std::uint64_t first_index = 0;  // first pose after the pose calibration
  std::uint64_t last_index = 0;
};

struct Run {
  SideRun side[2];
};

void on_event(gk_gesture_tracker *, const gk_gesture_event *event, void *payload) {
  if (event->kind != GK_GESTURE_EVENT_PINCH_BEGIN) return;
  static_cast<SideRun *>(payload)->begins.push_back({event->index, event->finger});
}

void on_pose(gk_device *device, const gk_hand_pose *pose, void *payload) {
  gk_calibration_status st{};
  st.struct_size = sizeof st;
  if (gk_calibration_get_status(device, pose->side, &st) != GK_OK ||
      st.kind != GK_CALIBRATION_NONE) {
    return;  // still calibrating: the poses are not yet the wearer's
  }
  SideRun &s = static_cast<Run *>(payload)->side[pose->side == GK_SIDE_LEFT ? 0 : 1];
  if (s.first_index == 0) s.first_index = pose->index;
  s.last_index = pose->index;
  gk_gesture_tracker_update(s.tracker, nullptr, pose);
}

struct Options {
  std::uint64_t seed = 1;
  double duration_s = 780.0;
  gk_gesture_params params = GK_GESTURE_PARAMS_INIT;
  bool check = false;
  bool check_geometric = false;
};

bool parse(int argc, char **argv, Options &o) {
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--check") {
      o.check = true;
    } else if (a == "--check-geometric") {
      o.check_geometric = true;
    } else if (a == "--seed" && has_value) {
      o.seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--duration" && has_value) {
      o.duration_s = std::atof(argv[++i]);
    } else if (a == "--closed-gap-mm" && has_value) {
      o.params.pinch_closed_gap_m = static_cast<float>(std::atof(argv[++i]) / 1000.0);
    } else if (a == "--open-gap-mm" && has_value) {
      o.params.pinch_open_gap_m = static_cast<float>(std::atof(argv[++i]) / 1000.0);
    } else if (a == "--begin" && has_value) {
      o.params.pinch_begin_strength = static_cast<float>(std::atof(argv[++i]));
    } else if (a == "--end" && has_value) {
      o.params.pinch_end_strength = static_cast<float>(std::atof(argv[++i]));
    } else {
      std::fprintf(stderr, "gk_eval_pinch: unknown or incomplete argument '%s'\n", argv[i]);
      return false;
    }
  }
  if (!(o.duration_s >= 60.0 && o.duration_s <= 7200.0)) {
    std::fprintf(stderr, "gk_eval_pinch: --duration must be within 60..7200 s\n");
    return false;
  }
  return true;
}

struct Hold {
  int side = 0;
  std::uint32_t finger = 0;
  double begin_s = 0.0;
  double end_s = 0.0;
  bool found = false;
  double truth_onset_s = NAN;
  double onset_s = NAN;
};

}  // namespace

int main(int argc, char **argv) {
  Options o;
  if (!parse(argc, argv, o)) return 2;
  gk_init_options init{};
  init.struct_size = sizeof init;
  init.log_level = GK_LOG_LEVEL_ERROR;
  if (gk_init(&init) != GK_OK) {
    std::fprintf(stderr, "gk_init: %s\n", gk_last_error_message());
    return 1;
  }
  const auto frames = static_cast<std::uint64_t>(o.duration_s * kRate_hz);
  const std::string uri = "sim://?seed=" + std::to_string(o.seed) +
                          "&motion=default&rate=" + std::to_string(kRate_hz) +
                          "&side=both&realtime=0&duration=" + std::to_string(o.duration_s) +
                          "&frames=" + std::to_string(frames);

  // The engine's poses through the gesture tracker, live in the pose callback.
  auto run = std::make_unique<Run>();
  for (SideRun &s : run->side) {
    if (gk_gesture_tracker_create(&s.tracker, &o.params) != GK_OK) {
      std::fprintf(stderr, "gk_eval_pinch: %s\n", gk_last_error_message());
      return 2;
    }
    gk_gesture_tracker_set_callback(s.tracker, on_event, &s);
  }
  gk_device *device = nullptr;
  if (gk_device_open(&device, uri.c_str()) != GK_OK) {
    std::fprintf(stderr, "gk_eval_pinch: %s: %s\n", uri.c_str(), gk_last_error_message());
    return 1;
  }
  gk_device_set_pose_callback(device, on_pose, run.get());
  gk_calibration_start(device, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH);
  gk_device_start(device);
  gk_frame frame{};
  frame.struct_size = sizeof frame;
  for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    std::uint64_t after = 0;
    while (gk_device_wait_frame(device, side, after, 10'000'000'000LL, &frame) == GK_OK) {
      after = frame.index;
    }
  }
  gk_device_stop(device);
  gk_device_set_pose_callback(device, nullptr, nullptr);
  gk_device_close(device);

  // The truth: each frame's true time, and the tracker on the true joints.
  gk_sim *sim = nullptr;
  if (gk_sim_open(&sim, uri.c_str()) != GK_OK) {
    std::fprintf(stderr, "gk_eval_pinch: %s\n", gk_last_error_message());
    return 1;
  }
  std::vector<double> t_of_index[2];
  std::vector<std::array<float, 4>> truth_gap_m[2];  // by frame index
  Run truth_run;
  std::vector<std::uint8_t> buffer(4096);
  auto truth = std::make_unique<gk_sim_truth>();
  auto pose = std::make_unique<gk_hand_pose>();
  for (int s = 0; s < 2; ++s) {
    const auto side = static_cast<gk_side>(s);
    SideRun &tr = truth_run.side[s];
    gk_gesture_tracker_create(&tr.tracker, &o.params);
    gk_gesture_tracker_set_callback(tr.tracker, on_event, &tr);
    std::uint32_t len = 0;
    if (gk_sim_hello(sim, side, buffer.data(), 4096, &len) != GK_OK) {
      std::fprintf(stderr, "gk_eval_pinch: %s\n", gk_last_error_message());
      return 1;
    }
    t_of_index[s].push_back(0.0);  // index 0 is no frame
    truth_gap_m[s].push_back({});
    for (std::uint64_t index = 1; index <= run->side[s].last_index; ++index) {
      truth->struct_size = sizeof(gk_sim_truth);
      if (gk_sim_next_frame(sim, side, buffer.data(), 4096, &len, truth.get()) != GK_OK) {
        std::fprintf(stderr, "gk_eval_pinch: %s\n", gk_last_error_message());
        return 1;
      }
      t_of_index[s].push_back(truth->t_s);
      *pose = gk_hand_pose GK_HAND_POSE_INIT;
      pose->side = side;
      pose->index = index;
      std::memcpy(pose->joints, truth->joints, sizeof pose->joints);
      gk_hand_gestures g = GK_HAND_GESTURES_INIT;
      gk_gesture_tracker_update(tr.tracker, &g, pose.get());
      truth_gap_m[s].push_back(
          {g.pinch_gap_m[0], g.pinch_gap_m[1], g.pinch_gap_m[2], g.pinch_gap_m[3]});
    }
  }
  gk_sim_close(sim);

  // The labelled holds inside the scored part of the run (after the pose calibration).
  const gk::sim::Motion motion = gk::sim::Motion::build(
      {gk::sim::MotionKind::Default, o.seed, o.duration_s}, gk::skeleton::JointLimits::defaults());
  std::vector<Hold> holds;
  double first_s[2];
  double last_s[2];
  for (int s = 0; s < 2; ++s) {
    if (run->side[s].first_index == 0) {
      std::fprintf(stderr, "gk_eval_pinch: side %d was never pose-calibrated\n", s);
      return 1;
    }
    first_s[s] = t_of_index[s][run->side[s].first_index];
    last_s[s] = t_of_index[s][run->side[s].last_index];
  }
  for (const gk::sim::MotionPhase &ph : motion.phases()) {
    for (std::uint32_t f = 0; f < 4; ++f) {
      if (ph.label != gk::sim::kPinchLabels[f]) continue;
      for (int s = 0; s < 2; ++s) {
        if (ph.t_begin_s - kMoveBefore_s < first_s[s] || ph.t_end_s + kAfter_s > last_s[s]) {
          continue;
        }
        holds.push_back({s, f, ph.t_begin_s, ph.t_end_s});
      }
    }
  }
  const auto window_of = [](const Hold &h, int side, std::uint32_t finger, double t) {
    return h.side == side && h.finger == finger && t >= h.begin_s - kMoveBefore_s &&
           t <= h.end_s + kAfter_s;
  };
  for (int s = 0; s < 2; ++s) {
    for (const Begin &b : truth_run.side[s].begins) {
      const double t = t_of_index[s][b.index];
      for (Hold &h : holds) {
        if (window_of(h, s, b.finger, t) && std::isnan(h.truth_onset_s)) h.truth_onset_s = t;
      }
    }
  }
  int false_pinches = 0;
  std::map<std::string, int> false_by_block;
  for (int s = 0; s < 2; ++s) {
    for (const Begin &b : run->side[s].begins) {
      const double t = t_of_index[s][b.index];
      bool matched = false;
      for (Hold &h : holds) {
        if (!window_of(h, s, b.finger, t)) continue;
        matched = true;
        if (!h.found) {
          h.found = true;
          h.onset_s = t;
        }
      }
      if (matched) continue;
      ++false_pinches;
      std::string block = "(between blocks)";
      for (const gk::sim::MotionPhase &ph : motion.phases()) {
        if (t >= ph.t_begin_s && t <= ph.t_end_s && ph.label.rfind("pinch_", 0) != 0) {
          block = std::string(ph.label);
        }
      }
      ++false_by_block[block];
    }
  }
  // Seconds of the other motions seen: the scored time of both sides less the pinch blocks.
  double other_s = 0.0;
  for (int s = 0; s < 2; ++s) {
    double pinch_s = 0.0;
    for (const gk::sim::MotionPhase &ph : motion.phases()) {
      if (ph.label != "pinch") continue;
      const double b = std::max(ph.t_begin_s, first_s[s]);
      const double e = std::min(ph.t_end_s, last_s[s]);
      if (e > b) pinch_s += e - b;
    }
    other_s += (last_s[s] - first_s[s]) - pinch_s;
  }

  int found = 0;
  std::vector<double> latency_ms;
  for (const Hold &h : holds) {
    if (!h.found) continue;
    ++found;
    const double reference = std::isnan(h.truth_onset_s) ? h.begin_s : h.truth_onset_s;
    latency_ms.push_back((h.onset_s - reference) * 1000.0);
  }
  std::sort(latency_ms.begin(), latency_ms.end());
  const double recall =
      holds.empty() ? 0.0 : static_cast<double>(found) / static_cast<double>(holds.size());
  const double precision =
      found + false_pinches == 0 ? 0.0 : static_cast<double>(found) / (found + false_pinches);
  // The smallest true tip gap in each labelled hold: what the script's pinch reaches.
  double hold_gap_min_mm = 1e9;
  double hold_gap_max_mm = 0.0;
  for (const Hold &h : holds) {
    double gap = 1e9;
    for (std::size_t i = 1; i < t_of_index[h.side].size(); ++i) {
      const double t = t_of_index[h.side][i];
      if (t >= h.begin_s && t <= h.end_s)
        gap = std::min(gap, 1000.0 * truth_gap_m[h.side][i][h.finger]);
    }
    hold_gap_min_mm = std::min(hold_gap_min_mm, gap);
    hold_gap_max_mm = std::max(hold_gap_max_mm, gap);
  }
  int truth_onsets = 0;
  for (const Hold &h : holds) truth_onsets += std::isnan(h.truth_onset_s) ? 0 : 1;

  std::printf(
      "pinch detection: %s, default sensor errors, thresholds: closed gap %.1f mm, open "
      "gap %.1f mm, begin %.2f, end %.2f\n",
      uri.c_str(), o.params.pinch_closed_gap_m * 1000.0, o.params.pinch_open_gap_m * 1000.0,
      o.params.pinch_begin_strength, o.params.pinch_end_strength);
  std::printf(
      "labelled pinches scored: %zu (both sides), truth onsets found in the true poses: "
      "%d\n",
      holds.size(), truth_onsets);
  if (!holds.empty()) {
    std::printf("true tip gap during the labelled holds: %.1f .. %.1f mm (surface to surface)\n",
                hold_gap_min_mm, hold_gap_max_mm);
  }
  std::printf("found: %d, missed: %zu, false: %d; recall %.3f, precision %.3f\n", found,
              holds.size() - static_cast<std::size_t>(found), false_pinches, recall, precision);
  if (!latency_ms.empty()) {
    std::printf(
        "onset latency (engine begin - truth begin): median %.0f ms, max %.0f ms, min "
        "%.0f ms\n",
        latency_ms[latency_ms.size() / 2], latency_ms.back(), latency_ms.front());
  }
  std::printf("other motions seen: %.0f s (both sides summed: %.0f s per side)\n", other_s,
              other_s / 2.0);
  for (const auto &[block, n] : false_by_block) {
    std::printf("  false pinches in %s: %d\n", block.c_str(), n);
  }
  // The same count on the true poses: pinches the script itself makes outside its pinch holds
  // (tips that meet in other motions), which no detector of tip contact can call false.
  int truth_outside = 0;
  for (int s = 0; s < 2; ++s) {
    for (const Begin &b : truth_run.side[s].begins) {
      const double t = t_of_index[s][b.index];
      if (t < first_s[s]) continue;
      bool inside = false;
      for (const Hold &h : holds) inside = inside || window_of(h, s, b.finger, t);
      truth_outside += inside ? 0 : 1;
    }
  }
  std::printf("pinch begins of the same tracker on the TRUE poses outside the labelled holds: %d\n",
              truth_outside);
  // Against the geometric truth: every pinch the tracker begins on the true poses (labelled or
  // not) matched with the engine's begin of the same side and finger within 0.3 s, and the
  // engine's begins matched back. This scores the pipeline and the detector apart from what the
  // script labels a pinch.
  constexpr double kMatch_s = 0.3;
  int geo_truth = 0;
  int geo_found = 0;
  int geo_engine = 0;
  int geo_engine_matched = 0;
  std::vector<double> geo_latency_ms;
  for (int s = 0; s < 2; ++s) {
    const auto &tb = truth_run.side[s].begins;
    const auto &eb = run->side[s].begins;
    for (const Begin &b : tb) {
      const double t = t_of_index[s][b.index];
      if (t < first_s[s] + kMatch_s || t > last_s[s] - kMatch_s) continue;
      ++geo_truth;
      double best = 1e9;
      for (const Begin &e : eb) {
        if (e.finger != b.finger) continue;
        const double d = t_of_index[s][e.index] - t;
        if (std::fabs(d) <= kMatch_s && std::fabs(d) < std::fabs(best)) best = d;
      }
      if (best < 1e8) {
        ++geo_found;
        geo_latency_ms.push_back(best * 1000.0);
      }
    }
    for (const Begin &e : eb) {
      const double t = t_of_index[s][e.index];
      if (t < first_s[s] + kMatch_s || t > last_s[s] - kMatch_s) continue;
      ++geo_engine;
      for (const Begin &b : tb) {
        if (b.finger == e.finger && std::fabs(t_of_index[s][b.index] - t) <= kMatch_s) {
          ++geo_engine_matched;
          break;
        }
      }
    }
  }
  std::sort(geo_latency_ms.begin(), geo_latency_ms.end());
  std::printf(
      "against the true poses' pinch begins (any motion, +-%.1f s): %d true, %d found "
      "(recall %.3f); %d engine begins, %d with a true one (precision %.3f)\n",
      kMatch_s, geo_truth, geo_found, geo_truth ? static_cast<double>(geo_found) / geo_truth : 0.0,
      geo_engine, geo_engine_matched,
      geo_engine ? static_cast<double>(geo_engine_matched) / geo_engine : 0.0);
  if (!geo_latency_ms.empty()) {
    const auto pct = [&](double q) {
      return geo_latency_ms[static_cast<std::size_t>(
          q * static_cast<double>(geo_latency_ms.size() - 1))];
    };
    std::printf(
        "  onset latency against them: median %.0f ms, 95th percentile %.0f ms, max %.0f "
        "ms, min %.0f ms\n",
        pct(0.5), pct(0.95), geo_latency_ms.back(), geo_latency_ms.front());
  }
  int listed = 0;
  for (const Hold &h : holds) {
    if (!h.found && listed++ < 8) {
      std::printf("  missed: side %d %s at %.2f s\n", h.side,
                  std::string(gk::sim::kPinchLabels[h.finger]).c_str(), h.begin_s);
    }
  }
  for (SideRun &s : run->side) gk_gesture_tracker_destroy(s.tracker);
  for (SideRun &s : truth_run.side) gk_gesture_tracker_destroy(s.tracker);
  gk_shutdown();

  if (o.check_geometric) {
    const bool ok = geo_truth > 0 && geo_found == geo_truth && geo_engine_matched == geo_engine &&
                    !geo_latency_ms.empty() && geo_latency_ms.back() <= 30.0 &&
                    geo_latency_ms.front() >= -30.0;
    std::printf("check against the true poses: %s\n", ok ? "met" : "NOT met");
    if (!ok) return 1;
  }
  if (o.check) {
    bool ok = !holds.empty() && found == static_cast<int>(holds.size()) && false_pinches == 0;
    if (o.duration_s >= 780.0) ok = ok && other_s / 2.0 >= 600.0;
    ok = ok && !latency_ms.empty() && latency_ms.back() <= 30.0;
    std::printf("check: %s\n", ok ? "targets met" : "targets NOT met");
    return ok ? 0 : 1;
  }
  return 0;
}
