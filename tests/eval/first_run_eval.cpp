// SPDX-License-Identifier: Apache-2.0
// gk_eval_first_run: a factory-fresh glove (issue 19): default sensor errors, nothing stored on the
// host: the glove's factory calibration from its flash (sim/README.md) and the engine's online gyro
// bias. For each seed, the frames of
// `glovekit sim --seed S --duration D --record` (the same URI the CLI's recorder runs through the
// engine, realtime=0) are solved by the engine with an automatic pose calibration from the
// default motion's N-pose and forward pose, and every pose after the calibration is scored
// against the simulator's truth (a second simulator from the same URI gives the same frames):
//   - fingertip position RMSE, mm (per axis, body frame, the five tips of both sides);
//   - joint orientation RMSE, deg (angle between the solved and the true q_body_from_joint of
//     every valid joint, shoulder and elbow included);
//   - joint angle RMSE, deg (the gk_dof angles).
// Each seed runs at the simulator's default gyro offsets (+-3 deg/s per axis) and at
// gyro_offset=5 (+-5 deg/s, the MPU9250 datasheet's zero-rate tolerance).
//
// Three more rows per seed say where the error comes from: a glove before the production line
// (`factory=0`: nominal datasheet scales, what the factory calibration is for), the +-5 deg/s gyro
// offset alone (`errors=0&gyro_offset=5`: what the online bias leaves) and error-free sensors
// (`errors=0`). With GLOVEKIT_CONFIG_DIR holding the wizard's calibration of each seed's gloves
// (`glovekit calibrate "sim://?seed=S&realtime=0" --yes`), the first two rows are the issue's
// "with a stored wizard calibration" figures (--label names them).
//
//   gk_eval_first_run [--seeds N] [--duration S] [--uri-extra "&key=value"] [--first-run-only]
//                     [--blocks] [--check]
//
// --check: exit status 1 when a factory-fresh run does not calibrate, or misses the issue's
// targets: fingertip RMSE <= 6 mm and joint orientation RMSE <= 1.5 deg (--tip-mm and
// --orientation-deg change them, e.g. 4 and 1 with a stored wizard calibration). The factory=0 row
// is printed, not checked: its error is the uncalibrated sensors'.
// --blocks: the joint angle RMSE per 5 s of each run.
#include <glovekit/glovekit.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace {

constexpr double kRadToDeg = 57.29577951308232;
constexpr gk_joint kTips[5] = {GK_JOINT_THUMB_TIP, GK_JOINT_INDEX_TIP, GK_JOINT_MIDDLE_TIP,
                               GK_JOINT_RING_TIP, GK_JOINT_LITTLE_TIP};

struct Collected {
  std::mutex mutex;
  std::map<std::uint64_t, gk_hand_pose> poses[2];  // by frame index, per side
};

void collect(gk_device *device, const gk_hand_pose *pose, void *payload) {
  // Scored after this run's pose calibration only: a stored pose calibration gives poses from the
  // first frame, while the filters still converge; a fresh glove's begin after the forward pose.
  // Both are then scored over the same part of the motion.
  gk_calibration_status st{};
  st.struct_size = sizeof st;
  if (gk_calibration_get_status(device, pose->side, &st) != GK_OK ||
      st.kind != GK_CALIBRATION_NONE) {
    return;
  }
  auto &c = *static_cast<Collected *>(payload);
  std::lock_guard lock(c.mutex);
  c.poses[static_cast<int>(pose->side)][pose->index] = *pose;
}

struct Score {
  bool calibrated = false;
  std::string message;
  double tip_rmse_mm = 0.0;
  double joint_orientation_rmse_deg = 0.0;
  double joint_angle_rmse_deg = 0.0;
  long poses = 0;
  double first_pose_s = 0.0;  // device time of the first pose after the first frame, s
  // Joint angle RMSE per 5 s block of truth time, deg (--blocks).
  std::vector<double> block_angle_deg;
};

bool g_blocks = false;

double quat_angle_deg(const float a[4], const float b[4]) {
  double dot = 0.0;
  for (int i = 0; i < 4; ++i) dot += static_cast<double>(a[i]) * static_cast<double>(b[i]);
  dot = std::min(1.0, std::fabs(dot));
  return 2.0 * std::acos(dot) * kRadToDeg;
}

Score run(const std::string &uri) {
  Score score;
  gk_device *device = nullptr;
  if (gk_device_open(&device, uri.c_str()) != GK_OK) {
    score.message = gk_last_error_message();
    return score;
  }
  auto c = std::make_unique<Collected>();
  gk_device_set_pose_callback(device, collect, c.get());
  gk_calibration_start(device, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH);
  gk_device_start(device);
  // The simulator ends after its frames (frames=N): the link then reports the end.
  gk_frame frame{};
  frame.struct_size = sizeof frame;
  std::int64_t first_device_us = -1;
  for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    std::uint64_t after = 0;
    while (gk_device_wait_frame(device, side, after, 10'000'000'000LL, &frame) == GK_OK) {
      if (first_device_us < 0) first_device_us = frame.device_time_us;
      after = frame.index;
    }
  }
  gk_device_stop(device);
  gk_device_set_pose_callback(device, nullptr, nullptr);
  gk_calibration_report report{};
  report.struct_size = sizeof report;
  if (gk_calibration_get_report(device, &report) == GK_OK) {
    score.calibrated = report.ok == 1;
    score.message = report.message;
  } else {
    score.message = "no calibration attempt finished";
    gk_calibration_status st{};
    st.struct_size = sizeof st;
    if (gk_calibration_get_status(device, GK_SIDE_LEFT, &st) == GK_OK) {
      score.message += std::string(": ") + st.reason;
    }
  }
  gk_device_close(device);

  gk_sim *sim = nullptr;
  if (gk_sim_open(&sim, uri.c_str()) != GK_OK) {
    score.message = gk_last_error_message();
    score.calibrated = false;
    return score;
  }
  std::vector<std::uint8_t> buffer(4096);
  auto truth = std::make_unique<gk_sim_truth>();
  double tip2 = 0.0, orient2 = 0.0, angle2 = 0.0;
  long tips = 0, joints = 0, angles = 0;
  std::vector<double> block2;
  std::vector<long> block_n;
  std::int64_t first_pose_us = -1;
  for (int s = 0; s < 2; ++s) {
    const auto &poses = c->poses[s];
    if (poses.empty()) continue;
    std::uint32_t len = 0;
    if (gk_sim_hello(sim, static_cast<gk_side>(s), buffer.data(), 4096, &len) != GK_OK) continue;
    for (std::uint64_t index = 1; index <= poses.rbegin()->first; ++index) {
      truth->struct_size = sizeof(gk_sim_truth);
      if (gk_sim_next_frame(sim, static_cast<gk_side>(s), buffer.data(), 4096, &len, truth.get()) !=
          GK_OK) {
        break;
      }
      const auto it = poses.find(index);
      if (it == poses.end()) continue;
      const gk_hand_pose &p = it->second;
      if (first_pose_us < 0 || p.device_time_us < first_pose_us) first_pose_us = p.device_time_us;
      ++score.poses;
      for (gk_joint j : kTips) {
        for (int a = 0; a < 3; ++a) {
          const double e = p.joints[j].position_m[a] - truth->joints[j].position_m[a];
          tip2 += e * e / 3.0;
        }
        ++tips;
      }
      for (int j = 0; j < GK_JOINT_COUNT; ++j) {
        if (p.joints[j].valid == 0) continue;
        const double e = quat_angle_deg(p.joints[j].orientation, truth->joints[j].orientation);
        orient2 += e * e;
        ++joints;
      }
      for (int d = 0; d < GK_DOF_COUNT; ++d) {
        if (((p.dof_valid >> d) & 1u) == 0) continue;
        const double e =
            std::remainder(static_cast<double>(p.joint_angles_rad[d]) - truth->joint_angles_rad[d],
                           2.0 * 3.14159265358979323846) *
            kRadToDeg;
        angle2 += e * e;
        ++angles;
        const auto b = static_cast<std::size_t>(truth->t_s / 5.0);
        if (block2.size() <= b) {
          block2.resize(b + 1, 0.0);
          block_n.resize(b + 1, 0);
        }
        block2[b] += e * e;
        ++block_n[b];
      }
    }
  }
  gk_sim_close(sim);
  for (std::size_t b = 0; b < block2.size(); ++b) {
    score.block_angle_deg.push_back(
        block_n[b] > 0 ? std::sqrt(block2[b] / static_cast<double>(block_n[b])) : 0.0);
  }
  if (tips > 0) score.tip_rmse_mm = std::sqrt(tip2 / static_cast<double>(tips)) * 1000.0;
  if (joints > 0)
    score.joint_orientation_rmse_deg = std::sqrt(orient2 / static_cast<double>(joints));
  if (angles > 0) score.joint_angle_rmse_deg = std::sqrt(angle2 / static_cast<double>(angles));
  if (first_pose_us >= 0 && first_device_us >= 0) {
    score.first_pose_s = static_cast<double>(first_pose_us - first_device_us) * 1e-6;
  }
  if (score.poses == 0) score.calibrated = false;
  return score;
}

}  // namespace

int main(int argc, char **argv) {
  int seeds = 5;
  double duration_s = 60.0;
  bool check = false;
  bool all_scenarios = true;
  std::string extra;  // appended to every URI, e.g. "&magnet=1"
  std::string label = "factory-fresh";
  double max_tip_mm = 6.0;
  double max_orientation_deg = 1.5;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "--seeds" && i + 1 < argc) {
      seeds = std::atoi(argv[++i]);
    } else if (a == "--duration" && i + 1 < argc) {
      duration_s = std::strtod(argv[++i], nullptr);
    } else if (a == "--uri-extra" && i + 1 < argc) {
      extra = argv[++i];
    } else if (a == "--label" && i + 1 < argc) {
      label = argv[++i];
    } else if (a == "--tip-mm" && i + 1 < argc) {
      max_tip_mm = std::strtod(argv[++i], nullptr);
    } else if (a == "--orientation-deg" && i + 1 < argc) {
      max_orientation_deg = std::strtod(argv[++i], nullptr);
    } else if (a == "--first-run-only") {
      all_scenarios = false;
    } else if (a == "--blocks") {
      g_blocks = true;
    } else if (a == "--check") {
      check = true;
    } else {
      std::fprintf(stderr,
                   "usage: gk_eval_first_run [--seeds N] [--duration S] [--uri-extra TEXT] "
                   "[--label TEXT] [--tip-mm MM] [--orientation-deg DEG] [--first-run-only] "
                   "[--blocks] [--check]\n");
      return 2;
    }
  }
  if (seeds < 1 || !(duration_s > 10.0)) {
    std::fprintf(stderr, "--seeds must be >= 1 and --duration > 10 s\n");
    return 2;
  }
  gk_init_options options{};
  options.struct_size = sizeof options;
  options.log_level = GK_LOG_LEVEL_ERROR;
  if (gk_init(&options) != GK_OK) {
    std::fprintf(stderr, "gk_init: %s\n", gk_last_error_message());
    return 1;
  }
  struct Scenario {
    std::string label;
    const char *uri;
    bool first_run;  // a factory-fresh glove: --check requires it to calibrate
  };
  // The first two are the issue's; the others say where the rest of the error comes from: the
  // uncalibrated sensors (factory=0), the gyro offset alone (what the online bias leaves) and no
  // sensor error at all.
  const Scenario scenarios[] = {
      {label, "", true},
      {label + ", +-5 deg/s", "&gyro_offset=5", true},
      {"factory=0 (nominal)", "&factory=0", false},
      {"offset only +-5", "&errors=0&gyro_offset=5", false},
      {"error-free", "&errors=0", false},
  };
  bool failed = false;
  const long frames = std::lround(duration_s * 100.0);
  std::printf(
      "first run: default sensor errors, calibration store %s, %.0f s of the default motion, "
      "both sides, scored after the pose calibration; targets %.1f mm, %.1f deg\n",
      std::getenv("GLOVEKIT_CONFIG_DIR") != nullptr ? std::getenv("GLOVEKIT_CONFIG_DIR")
                                                    : "(the user's)",
      duration_s, max_tip_mm, max_orientation_deg);
  std::printf("%-20s %5s %10s %12s %14s %12s %8s\n", "sensors", "seed", "calibrated",
              "fingertip mm", "joint orient.", "joint angle", "poses");
  for (const Scenario &sc : scenarios) {
    if (!all_scenarios && !sc.first_run) continue;
    double sum_tip = 0.0, sum_orient = 0.0, sum_angle = 0.0;
    int ok = 0;
    for (int seed = 1; seed <= seeds; ++seed) {
      // What `glovekit sim --seed S --duration D --record` runs through the engine.
      const std::string uri = "sim://?seed=" + std::to_string(seed) +
                              "&motion=default&rate=100&side=both&realtime=0" + sc.uri +
                              "&frames=" + std::to_string(frames) + extra;
      const Score s = run(uri);
      if (!s.calibrated) {
        failed = failed || sc.first_run;
        std::printf("%-20s %5d %10s  %s\n", sc.label.c_str(), seed, "NO", s.message.c_str());
        continue;
      }
      ++ok;
      sum_tip += s.tip_rmse_mm;
      sum_orient += s.joint_orientation_rmse_deg;
      sum_angle += s.joint_angle_rmse_deg;
      const bool within =
          s.tip_rmse_mm <= max_tip_mm && s.joint_orientation_rmse_deg <= max_orientation_deg;
      failed = failed || (sc.first_run && !within);
      std::printf("%-20s %5d %10s %12.2f %10.2f deg %8.2f deg %8ld%s\n", sc.label.c_str(), seed,
                  "yes", s.tip_rmse_mm, s.joint_orientation_rmse_deg, s.joint_angle_rmse_deg,
                  s.poses, sc.first_run && !within ? "  MISSES THE TARGET" : "");
      if (g_blocks) {
        std::printf("    joint angle RMSE per 5 s:");
        for (double v : s.block_angle_deg) std::printf(" %.1f", v);
        std::printf("\n");
      }
    }
    if (ok > 0) {
      std::printf("%-20s %5s %7d/%-2d %12.2f %10.2f deg %8.2f deg   (mean)\n", sc.label.c_str(), "",
                  ok, seeds, sum_tip / ok, sum_orient / ok, sum_angle / ok);
    }
  }
  gk_shutdown();
  return check && failed ? 1 : 0;
}
