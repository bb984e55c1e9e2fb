// SPDX-License-Identifier: Apache-2.0
// gk_solve_compare: the solver's output on a fixed, hard input, written to a file or compared
// with a file another build wrote: how a change to the solver's code moves its results
// (docs/joint-angles.md "Cost of a solve").
//
//   gk_solve_compare --write FILE      solve, write every frame's results to FILE
//   gk_solve_compare --compare FILE    solve, print the largest differences from FILE's;
//                                      exit 1 when a joint angle differs by more than 0.01 deg
//
// The input: both sides of the simulator's default motion (seed 5), 60 s at 100 Hz, through the
// true pose calibration (as a calibrated glove) and through none (as BM_SkeletonSolveBothSides),
// each in both limit modes: 4 x 2 x 6000 = 48000 solves. Every unit's true orientation is turned
// by a random error (1 deg per axis, a 25 deg outlier in 1 % of the samples, a 3-degree heading
// error that comes and goes), and units drop out (0.5 % invalid, 0.1 % NaN, 0.1 % of norm 1.1),
// are flagged heading_disturbed in bursts, and the first frames of each run start with t_ns
// jumps, so every path of the solve (held, coupled, distrusted, clamped, released) is taken.
// Written per solve: the joint angles (rad), the joint positions (m) and orientations, each
// segment's status and the DOF flags. Doubles are written as their bytes: the comparison is of
// the values, not of their decimal rounding.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "sim/glove_sim.hpp"
#include "skeleton/solver.hpp"
#include "util/files.hpp"

namespace {

using namespace gk::skeleton;

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kDeg = std::numbers::pi / 180.0;

struct Record {
  std::vector<double> values;       // angles, positions, quaternions of every solve, in order
  std::vector<std::uint8_t> flags;  // statuses and DOF flags of every solve
};

Eigen::Quaterniond small_rotation(const Eigen::Vector3d &v_rad) {
  const double a = v_rad.norm();
  if (a == 0.0) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(a, v_rad / a));
}

void run(const gk::sim::GloveSim &sim, bool calibrated, LimitMode mode, std::uint64_t seed,
         Record &rec) {
  SolverParams params;
  params.limit_mode = mode;
  Solver solver(sim.model(), params);
  if (calibrated) {
    SideCalibration c;
    c.q_world_from_body = sim.q_world_from_body();
    for (int s = 0; s < kSegmentCount; ++s) {
      const auto ss = static_cast<std::size_t>(s);
      c.q_segment_from_imu[ss] = sim.mounting(static_cast<Segment>(s)).q_segment_from_imu;
      c.unit_calibrated[ss] = true;
    }
    if (solver.set_calibration(c)) std::abort();
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  auto frame = std::make_unique<gk::sim::SideFrame>();
  auto out = std::make_unique<SolveResult>();
  SolverInput in;
  std::array<int, kSegmentCount> disturbed_left{};
  std::array<double, kSegmentCount> heading_error_rad{};
  std::int64_t t_ns = 5'000'000'000;
  for (int i = 0; i < 6000; ++i) {
    sim.truth_at(5.0 + 0.01 * i, *frame);
    t_ns += i < 20 && i % 7 == 3 ? 150'000'000 : 10'000'000;  // gaps, then 100 Hz
    in.t_ns = t_ns;
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      if (disturbed_left[s] > 0) {
        --disturbed_left[s];
      } else if (uniform(rng) < 0.004) {
        disturbed_left[s] = 50 + static_cast<int>(uniform(rng) * 300.0);
        heading_error_rad[s] = (uniform(rng) - 0.5) * 6.0 * kDeg;
      } else {
        heading_error_rad[s] *= 0.99;
      }
      Eigen::Vector3d e(normal(rng), normal(rng), normal(rng));
      e *= kDeg;
      if (uniform(rng) < 0.01) e *= 25.0;
      Eigen::Quaterniond q = small_rotation(Eigen::Vector3d(0.0, 0.0, heading_error_rad[s])) *
                             frame->units[s].q_world_from_imu * small_rotation(e);
      const double u = uniform(rng);
      in.valid[s] = u >= 0.005;
      if (u >= 0.005 && u < 0.006) q.coeffs() *= 1.1;
      if (u >= 0.006 && u < 0.007) q.w() = std::numeric_limits<double>::quiet_NaN();
      in.q_world_from_imu[s] = q;
      in.heading_disturbed[s] = disturbed_left[s] > 0 && disturbed_left[s] % 9 != 0;
    }
    solver.solve(in, *out);
    for (std::size_t d = 0; d < kDofCount; ++d) rec.values.push_back(out->q.rad[d]);
    for (std::size_t j = 0; j < kJointCount; ++j) {
      const Eigen::Vector3d &p = out->pose.p_body_joint_m[j];
      const Eigen::Quaterniond &q = out->pose.q_body_from_joint[j];
      rec.values.insert(rec.values.end(), {p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z()});
    }
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      rec.flags.push_back(static_cast<std::uint8_t>(out->segment_status[s]));
    }
    for (std::size_t d = 0; d < kDofCount; ++d) {
      rec.flags.push_back(static_cast<std::uint8_t>(out->dof_valid[d] | out->dof_at_limit[d] << 1 |
                                                    out->dof_beyond_limit[d] << 2));
    }
  }
}

constexpr std::size_t kValuesPerSolve = kDofCount + 7 * kJointCount;

Record solve_all() {
  Record rec;
  gk::sim::SimConfig c;
  c.seed = 5;
  c.motion_duration_s = 70.0;
  c.realtime = false;
  std::uint64_t seed = 11;
  for (const Side side : {Side::Left, Side::Right}) {
    const gk::sim::GloveSim sim(c, side);
    for (const bool calibrated : {true, false}) {
      for (const LimitMode mode : {LimitMode::Clamp, LimitMode::Measure}) {
        run(sim, calibrated, mode, seed++, rec);
      }
    }
  }
  return rec;
}

// Through the project's one reader and writer (sdk/src/util/files.hpp): a regular file only,
// replaced whole; @p error gets "<path>: <reason>" on failure.
bool write_record(const std::string &path, const Record &rec, std::string &error) {
  const std::uint64_t n = rec.values.size();
  std::string bytes(sizeof n + n * sizeof(double) + rec.flags.size(), '\0');
  std::memcpy(bytes.data(), &n, sizeof n);
  std::memcpy(bytes.data() + sizeof n, rec.values.data(), n * sizeof(double));
  std::memcpy(bytes.data() + sizeof n + n * sizeof(double), rec.flags.data(), rec.flags.size());
  const auto failed = gk::files::write_file(path, bytes, gk::files::FileMode::Shared);
  if (failed) error = failed->message;
  return !failed;
}

bool read_record(const std::string &path, Record &rec, std::size_t flags_count,
                 std::string &error) {
  constexpr std::size_t kMaxBytes = std::size_t{1} << 30;
  const gk::files::ReadResult read = gk::files::read_file(path, kMaxBytes, "solve record");
  if (!read.contents) {
    error = read.error->message;
    return false;
  }
  const std::string &bytes = *read.contents;
  std::uint64_t n = 0;
  if (bytes.size() < sizeof n) {
    error = path + ": too short for a solve record";
    return false;
  }
  std::memcpy(&n, bytes.data(), sizeof n);
  if (n > kMaxBytes / sizeof(double) ||
      bytes.size() != sizeof n + n * sizeof(double) + flags_count) {
    error = path + ": not a solve record of this program's input (size " +
            std::to_string(bytes.size()) + " bytes)";
    return false;
  }
  rec.values.resize(n);
  rec.flags.resize(flags_count);
  std::memcpy(rec.values.data(), bytes.data() + sizeof n, n * sizeof(double));
  std::memcpy(rec.flags.data(), bytes.data() + sizeof n + n * sizeof(double), flags_count);
  return true;
}

// The angle of a^-1 b, by atan2 (acos loses half the digits near 0).
double quat_angle_rad(const double *a, const double *b) {
  const Eigen::Quaterniond qa(a[0], a[1], a[2], a[3]);
  const Eigen::Quaterniond qb(b[0], b[1], b[2], b[3]);
  const Eigen::Quaterniond e = qa.conjugate() * qb;
  return 2.0 * std::atan2(e.vec().norm(), std::fabs(e.w()));
}

int usage(const char *why) {
  std::fprintf(
      stderr, "gk_solve_compare: %s\nusage: gk_solve_compare --write FILE | --compare FILE\n", why);
  return 2;
}

}  // namespace

int main(int argc, char **argv) {
  if (argc != 3) return usage("two arguments expected");
  const std::string_view verb = argv[1];
  const std::string path = argv[2];
  if (verb != "--write" && verb != "--compare") return usage("unknown verb");
  const Record now = solve_all();
  const std::size_t solves = now.values.size() / kValuesPerSolve;
  if (verb == "--write") {
    std::string error;
    if (!write_record(path, now, error)) {
      std::fprintf(stderr, "gk_solve_compare: cannot write %s\n", error.c_str());
      return 1;
    }
    std::printf("%zu solves written to %s\n", solves, path.c_str());
    return 0;
  }
  Record old;
  std::string error;
  if (!read_record(path, old, now.flags.size(), error)) {
    std::fprintf(stderr, "gk_solve_compare: %s\n", error.c_str());
    return 1;
  }
  if (old.values.size() != now.values.size()) {
    std::fprintf(stderr, "gk_solve_compare: %s is not a file of %zu solves\n", path.c_str(),
                 solves);
    return 1;
  }
  double angle_deg = 0.0;
  double position_m = 0.0;
  double orientation_deg = 0.0;
  std::size_t flag_changes = 0;
  std::size_t nan_changes = 0;
  for (std::size_t k = 0; k < solves; ++k) {
    const double *a = &now.values[k * kValuesPerSolve];
    const double *b = &old.values[k * kValuesPerSolve];
    for (std::size_t d = 0; d < kDofCount; ++d) {
      if (std::isnan(a[d]) != std::isnan(b[d])) ++nan_changes;
      if (!std::isnan(a[d])) angle_deg = std::max(angle_deg, std::fabs(a[d] - b[d]) * kRadToDeg);
    }
    for (std::size_t j = 0; j < kJointCount; ++j) {
      const double *pa = a + kDofCount + 7 * j;
      const double *pb = b + kDofCount + 7 * j;
      position_m = std::max(position_m, std::hypot(pa[0] - pb[0], pa[1] - pb[1], pa[2] - pb[2]));
      orientation_deg = std::max(orientation_deg, quat_angle_rad(pa + 3, pb + 3) * kRadToDeg);
    }
  }
  for (std::size_t i = 0; i < now.flags.size(); ++i) {
    if (now.flags[i] != old.flags[i]) ++flag_changes;
  }
  std::printf(
      "%zu solves: largest difference joint angle %.3g deg, joint position %.3g m, joint "
      "orientation %.3g deg; %zu status/flag and %zu NaN differences\n",
      solves, angle_deg, position_m, orientation_deg, flag_changes, nan_changes);
  return angle_deg <= 0.01 && nan_changes == 0 ? 0 : 1;
}
