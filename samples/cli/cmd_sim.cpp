// SPDX-License-Identifier: Apache-2.0
// glovekit sim: run the simulated glove offline and write its wire bytes, a recording, its ground
// truth (pose CSV) and its error-free sensor samples (raw IMU CSV), formats of docs/formats.md.
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "cli/cli.hpp"
#include "common/pose_csv.hpp"
#include "common/raw_imu_csv.hpp"
#include "util/files.hpp"

namespace gk::cli {
namespace {

struct SimOptions {
  uint64_t seed = 1;
  double duration_s = 10;
  std::string motion = "default";
  int rate_hz = 100;
  std::string side = "both";
  std::string wire, record, truth, imu_csv;
  bool magnet = false;
  bool no_errors = false;
  double gyro_offset_dps = -1.0;  // < 0: the simulator's default
};

/// An output through the one writer (util/files.hpp): written to a new "PATH.tmp-<random>",
/// renamed onto PATH by close(); dropped (temporary removed) if the run fails before that. A
/// failed write is an error, not silence.
struct OutFile {
  files::OutputFile file;
  std::string path;
  explicit OutFile(const std::string &p) : path(p) {
    if (auto e = file.open(p, files::FileMode::Shared)) {
      throw std::runtime_error("cannot create " + p + ": " + e->reason);
    }
  }
  void write(const void *data, size_t n) {
    if (auto e = file.write(data, n)) throw std::runtime_error("cannot write " + e->message);
  }
  void close() {
    if (auto e = file.commit()) throw std::runtime_error("cannot write " + e->message);
  }
};

std::string side_path(const std::string &path, gk_side side, int sides) {
  if (sides == 1) return path;
  const auto dot = path.find_last_of('.');
  const auto slash = path.find_last_of('/');
  const std::string tag = side == GK_SIDE_LEFT ? "left" : "right";
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) {
    return path + "." + tag;
  }
  return path.substr(0, dot) + "." + tag + path.substr(dot);
}

std::string uri_of(const SimOptions &o, bool realtime) {
  return fmt::format(
      "sim://?seed={}&motion={}&rate={}&side={}&realtime={}{}{}{}", o.seed, o.motion, o.rate_hz,
      o.side, realtime ? 1 : 0, o.magnet ? "&magnet=1" : "", o.no_errors ? "&errors=0" : "",
      o.gyro_offset_dps >= 0.0 ? fmt::format("&gyro_offset={}", o.gyro_offset_dps) : std::string());
}

void run_sim(const SimOptions &o) {
  install_signal_handlers();
  Library library(log_level());
  const auto frames = static_cast<uint64_t>(std::llround(o.duration_s * o.rate_hz));
  gk_sim *sim = nullptr;
  check(gk_sim_open(&sim, uri_of(o, false).c_str()), "cannot start the simulator");
  std::unique_ptr<gk_sim, gk_result (*)(gk_sim *)> owner(sim, &gk_sim_close);
  std::vector<gk_side> sides;
  for (gk_side s : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    uint8_t probe[1024];
    uint32_t n = 0;
    if (gk_sim_hello(sim, s, probe, sizeof probe, &n) == GK_OK) sides.push_back(s);
  }
  const int side_count = static_cast<int>(sides.size());

  std::vector<std::unique_ptr<OutFile>> wire(2);
  if (!o.wire.empty()) {
    for (gk_side s : sides) {
      auto &w = wire[static_cast<size_t>(s)];
      w = std::make_unique<OutFile>(side_path(o.wire, s, side_count));
      uint8_t hello[1024];
      uint32_t n = 0;
      check(gk_sim_hello(sim, s, hello, sizeof hello, &n), "gk_sim_hello");
      w->write(hello, n);
    }
  }
  std::unique_ptr<OutFile> truth, imu;
  if (!o.truth.empty()) {
    truth = std::make_unique<OutFile>(o.truth);
    const std::string head = std::string(pose_csv::kHeader) + "\n";
    truth->write(head.data(), head.size());
  }
  if (!o.imu_csv.empty()) {
    imu = std::make_unique<OutFile>(o.imu_csv);
    const std::string head = std::string(raw_imu_csv::kHeader) + "\n";
    imu->write(head.data(), head.size());
  }
  auto truth_frame = std::make_unique<gk_sim_truth>();
  std::string line;
  uint8_t buffer[1024];
  int last_percent = -1;
  const bool progress = show_progress();  // a terminal and no -q: never into a file or pipe
  for (uint64_t i = 0; i < frames && !g_interrupted.load(); ++i) {
    for (gk_side s : sides) {
      *truth_frame = gk_sim_truth{};
      truth_frame->struct_size = sizeof(gk_sim_truth);
      uint32_t n = 0;
      check(gk_sim_next_frame(sim, s, buffer, sizeof buffer, &n, truth_frame.get()),
            "gk_sim_next_frame");
      if (wire[static_cast<size_t>(s)]) wire[static_cast<size_t>(s)]->write(buffer, n);
      const gk_sim_truth &t = *truth_frame;
      if (truth) {
        line.clear();
        pose_csv::append_rows(line, pose_csv::from_joint_poses(t.t_s, s, t.joints));
        truth->write(line.data(), line.size());
      }
      if (imu) {
        line.clear();
        for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
          const gk_unit_sample &x = t.units[u].sample;
          line += fmt::format(
              "{:.6f},{},{},{:.7f},{:.7f},{:.7f},{:.6f},{:.6f},{:.6f},{:.4f},{:.4f},{:.4f}\n",
              t.t_s, side_name(s), gk_segment_name(static_cast<gk_segment>(u)), x.gyro_rad_s[0],
              x.gyro_rad_s[1], x.gyro_rad_s[2], x.accel_m_s2[0], x.accel_m_s2[1], x.accel_m_s2[2],
              x.mag_uT[0], x.mag_uT[1], x.mag_uT[2]);
        }
        imu->write(line.data(), line.size());
      }
    }
    const int percent = static_cast<int>((i + 1) * 100 / frames);
    if (progress && percent != last_percent) {
      fmt::print(stderr, "\rsimulating [{:<25}] {:3}%",
                 std::string(static_cast<size_t>(percent / 4), '#'), percent);
      last_percent = percent;
    }
  }
  if (progress) fmt::print(stderr, "\n");
  for (auto &w : wire) {
    if (w) w->close();
  }
  if (truth) truth->close();
  if (imu) imu->close();

  if (!o.record.empty()) {
    // The recording goes through the engine, as a real session's would: a finite simulated
    // session of exactly `frames` frames per glove, recorded until both streams end.
    DeviceHandle handle(fmt::format("{}&frames={}", uri_of(o, false), frames));
    check(gk_device_record_start(handle.device, o.record.c_str()), "gk_device_record_start");
    check(gk_device_start(handle.device), "gk_device_start");
    gk_side dev_sides[2];
    const int nd = sides_of(handle.device, dev_sides);
    for (int k = 0; k < nd; ++k) {
      gk_frame f{};
      f.struct_size = sizeof f;
      uint64_t seen = 0;
      while (!g_interrupted.load()) {
        const gk_result r =
            gk_device_wait_frame(handle.device, dev_sides[k], seen, 100'000'000, &f);
        if (r == GK_OK) {
          seen = f.index;
        } else if (r == GK_ERROR_DISCONNECTED) {
          break;  // the session's last frame is in
        } else if (r != GK_ERROR_TIMEOUT) {
          check(r, "gk_device_wait_frame");
        }
      }
    }
    check(gk_device_stop(handle.device), "gk_device_stop");
    check(gk_device_record_stop(handle.device), "gk_device_record_stop");
  }
  fmt::print("simulated {} frames per side at {} Hz ({} s), {} side(s)\n", frames, o.rate_hz,
             o.duration_s, side_count);
}

}  // namespace

void register_sim(CLI::App &app) {
  auto o = std::make_shared<SimOptions>();
  auto *cmd = app.add_subcommand("sim", "Run the simulated glove offline and write its output");
  cmd->add_option("--seed", o->seed, "Random seed (same seed, same output)")
      ->default_val(1)
      ->check(whole_number(0));
  cmd->add_option("--duration", o->duration_s, "Seconds to simulate")
      ->default_val(10.0)
      ->check(CLI::Range(0.01, 3600.0));
  cmd->add_option(
         "--motion", o->motion,
         "Motion script: default, wizard, calibration, sensor_calibration, finger_waves, fist, "
         "pinch, wrist_circles, pronation, arm_swing, rest")
      ->default_val("default");
  cmd->add_option("--rate", o->rate_hz, "Sample rate, Hz")
      ->default_val(100)
      ->check(CLI::Range(50, 1000));
  cmd->add_option("--side", o->side, "left, right or both")
      ->default_val("both")
      ->check(CLI::IsMember({"left", "right", "both"}));
  cmd->add_flag("--magnet", o->magnet, "Put a magnet near the hand");
  cmd->add_flag("--no-errors", o->no_errors,
                "Sensors without scale, bias or misalignment errors (noise stays): data that "
                "needs no sensor calibration");
  cmd->add_option("--gyro-offset", o->gyro_offset_dps,
                  "Gyro zero-rate offset: each axis of each unit gets a seeded offset of up to "
                  "+-DEG_S deg/s (default 3; MPU9250 datasheet: +-5)")
      ->check(CLI::Range(0.0, 50.0));
  cmd->add_option("--wire", o->wire,
                  "Write the device byte stream, hello included (both sides: PATH.left/.right)");
  cmd->add_option("--record", o->record, "Write a .gkrec recording made through the engine");
  cmd->add_option("--truth", o->truth, "Write the ground-truth pose CSV");
  cmd->add_option("--imu-csv", o->imu_csv, "Write the error-free sensor samples as raw IMU CSV");
  cmd->callback([o] { run_sim(*o); });
}

}  // namespace gk::cli
