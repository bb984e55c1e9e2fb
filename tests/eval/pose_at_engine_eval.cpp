// SPDX-License-Identifier: Apache-2.0
// gk_eval_pose_at_engine: gk_device_get_pose_at's prediction through the whole engine (public C
// API only): sim:// in real time with its default sensor errors, pose-calibrated from the
// motion's holds, both sides.
//
//   gk_eval_pose_at_engine [--seconds S] [--seed N] [--uri URI]
//
// --uri opens another device instead of sim://?seed=N: a service:// one, whose glovekitd runs
// `--device sim://?seed=N`, scores the client's pose history (docs/service.md "The pose at a
// requested time") the same way, against the client's own later poses.
//
// In the pose callback (the side's stream thread, right after the frame entered the history, so
// it is the newest) the pose is asked for 10, 20 and 50 ms ahead: predicted from the fused
// gyroscopes. When later frames have passed that time, the engine's own pose there (interpolated
// between the frames around it) is what the prediction is scored against: the error the
// prediction adds in the real pipeline, fusion and solver included. "hold" is the newest pose
// unchanged. The C API gives the simulator's truth by frame only, not at arbitrary times:
// gk_eval_pose_at scores against the truth at any time with a perfect solver.
#include <glovekit/glovekit.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace {

constexpr std::array<int, 3> kAheadMs = {10, 20, 50};
constexpr double kRadToDeg = 57.29577951308232;

struct Stat {
  double sum2 = 0.0;
  std::size_t n = 0;
  void add(double e) {
    sum2 += e * e;
    ++n;
  }
  double rms() const { return n ? std::sqrt(sum2 / double(n)) : NAN; }
};

struct Errors {
  Stat deg, mm;
};

struct Pending {
  std::int64_t t_ns = 0;
  std::size_t ahead = 0;
  gk_hand_pose predicted = GK_HAND_POSE_INIT;
  gk_hand_pose held = GK_HAND_POSE_INIT;
};

struct SideState {
  gk_device *device = nullptr;
  std::vector<Pending> pending;
  std::array<Errors, kAheadMs.size()> predicted{};
  std::array<Errors, kAheadMs.size()> held{};
  std::size_t refused = 0;
  std::size_t poses = 0;
};

void score(const gk_hand_pose &got, const gk_hand_pose &ref, Errors &e) {
  for (int j = 0; j < GK_JOINT_COUNT; ++j) {
    const gk_joint_pose &a = got.joints[j];
    const gk_joint_pose &b = ref.joints[j];
    if (!a.valid || !b.valid) continue;
    double dot = 0.0;
    for (int k = 0; k < 4; ++k) dot += double(a.orientation[k]) * double(b.orientation[k]);
    e.deg.add(2.0 * std::acos(std::fmin(1.0, std::fabs(dot))) * kRadToDeg);
    double d2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double d = double(a.position_m[k]) - double(b.position_m[k]);
      d2 += d * d;
    }
    e.mm.add(std::sqrt(d2) * 1e3);
  }
}

struct Context {
  std::array<SideState, 2> sides;
  std::int64_t score_from_ns = 0;  // after the calibration settled
};

void on_pose(gk_device *device, const gk_hand_pose *pose, void *payload) {
  auto &ctx = *static_cast<Context *>(payload);
  SideState &s = ctx.sides[pose->side == GK_SIDE_LEFT ? 0 : 1];
  ++s.poses;
  // Predictions whose time has passed: the engine's pose there is now known.
  for (std::size_t i = 0; i < s.pending.size();) {
    Pending &p = s.pending[i];
    if (p.t_ns > pose->t_ns) {
      ++i;
      continue;
    }
    gk_hand_pose measured = GK_HAND_POSE_INIT;
    if (gk_device_get_pose_at(device, pose->side, p.t_ns, &measured, nullptr) == GK_OK) {
      score(p.predicted, measured, s.predicted[p.ahead]);
      score(p.held, measured, s.held[p.ahead]);
    } else {
      ++s.refused;
    }
    p = s.pending.back();
    s.pending.pop_back();
  }
  if (ctx.score_from_ns == 0 || pose->t_ns < ctx.score_from_ns) return;
  for (std::size_t a = 0; a < kAheadMs.size(); ++a) {
    Pending p;
    p.t_ns = pose->t_ns + std::int64_t{kAheadMs[a]} * 1'000'000;
    p.ahead = a;
    p.held = *pose;
    if (gk_device_get_pose_at(device, pose->side, p.t_ns, &p.predicted, nullptr) != GK_OK ||
        (p.predicted.flags & GK_POSE_FLAG_PREDICTED) == 0) {
      ++s.refused;
      continue;
    }
    s.pending.push_back(p);
  }
}

}  // namespace

int main(int argc, char **argv) {
  double seconds = 30.0;
  unsigned long long seed = 1;
  std::string uri_arg;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "--seconds" && i + 1 < argc) {
      seconds = std::strtod(argv[++i], nullptr);
    } else if (a == "--seed" && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--uri" && i + 1 < argc) {
      uri_arg = argv[++i];
    } else {
      std::fprintf(stderr, "usage: gk_eval_pose_at_engine [--seconds S] [--seed N] [--uri URI]\n");
      return 2;
    }
  }
  if (!(seconds > 0.0)) {
    std::fprintf(stderr, "gk_eval_pose_at_engine: --seconds must be positive\n");
    return 2;
  }
  if (gk_init(nullptr) != GK_OK) return 1;
  Context ctx;
  for (SideState &s : ctx.sides) s.pending.reserve(64);
  gk_device *device = nullptr;
  const std::string uri = uri_arg.empty() ? "sim://?seed=" + std::to_string(seed) : uri_arg;
  if (gk_device_open(&device, uri.c_str()) != GK_OK) {
    std::fprintf(stderr, "gk_eval_pose_at_engine: %s\n", gk_last_error_message());
    return 1;
  }
  gk_device_set_pose_callback(device, on_pose, &ctx);
  if (gk_calibration_start(device, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH) != GK_OK ||
      gk_device_start(device) != GK_OK) {
    std::fprintf(stderr, "gk_eval_pose_at_engine: %s\n", gk_last_error_message());
    return 1;
  }
  gk_hand_pose first = GK_HAND_POSE_INIT;
  // BAD_STATE until the auto-finishing calibration has found both holds.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (gk_device_wait_pose(device, GK_SIDE_RIGHT, 0, 100'000'000, &first) != GK_OK) {
    if (std::chrono::steady_clock::now() > until) {
      std::fprintf(stderr, "gk_eval_pose_at_engine: no pose: %s\n", gk_last_error_message());
      return 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  // The forward-pose hold ends the calibration: score from 1 s after the first pose.
  ctx.score_from_ns = first.t_ns + 1'000'000'000;
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds + 1.0));
  gk_device_set_pose_callback(device, nullptr, nullptr);
  gk_device_close(device);
  gk_shutdown();

  std::printf(
      "gk_eval_pose_at_engine: %s in real time, default sensor errors, %.0f s scored, both "
      "sides; prediction against the engine's later pose at that time\n",
      uri.c_str(), seconds);
  std::size_t refused = 0;
  for (std::size_t a = 0; a < kAheadMs.size(); ++a) {
    Errors pred, hold;
    for (const SideState &s : ctx.sides) {
      pred.deg.sum2 += s.predicted[a].deg.sum2;
      pred.deg.n += s.predicted[a].deg.n;
      pred.mm.sum2 += s.predicted[a].mm.sum2;
      pred.mm.n += s.predicted[a].mm.n;
      hold.deg.sum2 += s.held[a].deg.sum2;
      hold.deg.n += s.held[a].deg.n;
      hold.mm.sum2 += s.held[a].mm.sum2;
      hold.mm.n += s.held[a].mm.n;
    }
    std::printf(
        "  %2d ms predicted: joints %.3f deg, %.3f mm RMS; hold: %.3f deg, %.3f mm "
        "(%zu joint samples)\n",
        kAheadMs[a], pred.deg.rms(), pred.mm.rms(), hold.deg.rms(), hold.mm.rms(), pred.deg.n);
  }
  for (const SideState &s : ctx.sides) refused += s.refused;
  std::printf("  poses: left %zu, right %zu; refused requests %zu\n", ctx.sides[0].poses,
              ctx.sides[1].poses, refused);
  return 0;
}
