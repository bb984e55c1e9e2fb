// SPDX-License-Identifier: Apache-2.0
// The engine's own fused orientation of every unit, for the independent check's fusion-versus-solve
// split (run.py --fused-units --engine-units BIN, README.md "Fusion against solve").
//
//   gk_eval_engine_units IMU.csv OUT.csv
//
// reads a raw IMU CSV (docs/formats.md) as `glovekit solve` does: a feed:// device (public C API
// only), every frame pushed in time order, with a pose calibration running as in solve. For every
// frame it writes each unit's gk_unit_sample::q_world_from_imu (ENU from IMU, the filter behind
// the solve, with the engine's online gyro bias) and flags:
//   t_s,side,unit,qw,qx,qy,qz,flags
// Exit status 0, or 1 with a message on stderr (bad file, an API call refused).
#include <glovekit/glovekit.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Row {
  double t_s;
  gk_side side;
  int unit;
  float v[9];
};

struct Captured {
  std::vector<gk_frame> frames;
};

void on_frame(gk_device *, const gk_frame *frame, void *payload) {
  static_cast<Captured *>(payload)->frames.push_back(*frame);
}

bool ok(gk_result r, const char *what) {
  if (r == GK_OK) return true;
  std::fprintf(stderr, "%s: %s\n", what, gk_last_error_message());
  return false;
}

}  // namespace

int main(int argc, char **argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s IMU.csv OUT.csv\n", argv[0]);
    return 1;
  }
  std::map<std::string, int> unit_of_name;
  for (int s = 0; s < GK_UNITS_PER_SIDE; ++s) {
    unit_of_name[gk_segment_name(static_cast<gk_segment>(s))] = s;
  }
  std::ifstream in(argv[1]);
  if (!in) {
    std::fprintf(stderr, "%s: cannot open\n", argv[1]);
    return 1;
  }
  std::string line;
  std::getline(in, line);  // header
  std::vector<Row> rows;
  std::size_t line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string f[12];
    for (auto &field : f) std::getline(ss, field, ',');
    Row r{};
    r.t_s = std::strtod(f[0].c_str(), nullptr);
    if (f[1] != "left" && f[1] != "right") {
      std::fprintf(stderr, "%s:%zu: side is neither left nor right\n", argv[1], line_no);
      return 1;
    }
    r.side = f[1] == "left" ? GK_SIDE_LEFT : GK_SIDE_RIGHT;
    const auto u = unit_of_name.find(f[2]);
    if (u == unit_of_name.end()) {
      std::fprintf(stderr, "%s:%zu: unknown unit\n", argv[1], line_no);
      return 1;
    }
    r.unit = u->second;
    for (int k = 0; k < 9; ++k) r.v[k] = std::strtof(f[3 + k].c_str(), nullptr);
    rows.push_back(r);
  }
  gk_init_options options = GK_INIT_OPTIONS_INIT;
  options.log_level = GK_LOG_LEVEL_WARNING;
  if (!ok(gk_init(&options), "gk_init")) return 1;
  gk_device *device = nullptr;
  if (!ok(gk_device_open(&device, "feed://?side=both&rate=100"), "gk_device_open")) return 1;
  Captured captured;
  int status = 0;
  if (!ok(gk_device_set_frame_callback(device, on_frame, &captured), "set_frame_callback") ||
      !ok(gk_calibration_start(device, GK_CALIBRATION_POSE, GK_CALIBRATION_FLAG_AUTO_FINISH),
          "gk_calibration_start") ||
      !ok(gk_device_start(device), "gk_device_start")) {
    gk_device_close(device);
    return 1;
  }
  std::FILE *out = std::fopen(argv[2], "w");
  if (out == nullptr) {
    std::fprintf(stderr, "%s: cannot write\n", argv[2]);
    gk_device_close(device);
    return 1;
  }
  std::fprintf(out, "t_s,side,unit,qw,qx,qy,qz,flags\n");
  const double t0 = rows.empty() ? 0.0 : rows.front().t_s;
  std::size_t i = 0;
  while (i < rows.size() && status == 0) {
    gk_unit_sample units[GK_UNITS_PER_SIDE]{};
    const double t_s = rows[i].t_s;
    const gk_side side = rows[i].side;
    for (; i < rows.size() && rows[i].t_s == t_s && rows[i].side == side; ++i) {
      gk_unit_sample &s = units[rows[i].unit];
      for (int a = 0; a < 3; ++a) {
        s.gyro_rad_s[a] = rows[i].v[a];
        s.accel_m_s2[a] = rows[i].v[3 + a];
        s.mag_uT[a] = rows[i].v[6 + a];
      }
      s.q_world_from_imu[0] = 1.0f;
    }
    captured.frames.clear();
    const auto t_us = static_cast<std::int64_t>((t_s - t0) * 1e6 + 0.5);
    if (!ok(gk_device_push_samples(device, side, t_us, units, GK_UNITS_PER_SIDE),
            "gk_device_push_samples")) {
      status = 1;
    }
    for (const gk_frame &f : captured.frames) {
      for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
        const gk_unit_sample &s = f.units[u];
        std::fprintf(out, "%.6f,%s,%s,%.8f,%.8f,%.8f,%.8f,%u\n", t_s,
                     f.side == GK_SIDE_LEFT ? "left" : "right",
                     gk_segment_name(static_cast<gk_segment>(u)), s.q_world_from_imu[0],
                     s.q_world_from_imu[1], s.q_world_from_imu[2], s.q_world_from_imu[3], s.flags);
      }
    }
  }
  std::fclose(out);
  gk_device_stop(device);
  gk_device_close(device);
  gk_shutdown();
  return status;
}
