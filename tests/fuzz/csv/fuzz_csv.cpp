// SPDX-License-Identifier: Apache-2.0
// Fuzz entry of the CSV readers of the samples (samples/common): the pose CSV (pose_csv.cpp),
// the raw IMU CSV (raw_imu_csv.cpp) and the BROAD IMU CSV (imu_csv.hpp), each given the same
// bytes through its parse entry, as `glovekit export`, `solve` and `fuse` read a file.
// Invariants:
//  1. a refusal is the reader's own error type, with a message that starts with the source name;
//     no other exception;
//  2. pose: every frame has at least one joint, finite positions, unit quaternions (renormalised:
//     |norm - 1| < 1e-9), per side strictly increasing times; missing_frames counts the absent
//     joints and missing_total() their sum; side_frames() splits the frames by side;
//  3. raw IMU: at least one frame, side_frames counts them, frames in time order (the left first
//     at equal times), per side at least a microsecond apart, t_us >= 0 and every value finite
//     as the float it is stored in;
//  4. BROAD IMU: finite row times; the optional groups are NaN (movement -1) when absent.
#include <cmath>
#include <string>
#include <string_view>

#include "common/imu_csv.hpp"
#include "common/pose_csv.hpp"
#include "common/raw_imu_csv.hpp"
#include "fuzz/fuzz_entries.hpp"

namespace gk::fuzz {
namespace {

const std::string kSource = "fuzz.csv";

bool starts_with_source(const char *what) { return std::string_view(what).rfind(kSource, 0) == 0; }

int check_pose(std::string_view text) {
  pose_csv::PoseFile file;
  try {
    file = pose_csv::parse(text, kSource);
  } catch (const pose_csv::PoseCsvError &e) {
    return starts_with_source(e.what()) ? 0 : 1;
  } catch (...) {
    return 1;
  }
  std::array<std::size_t, GK_JOINT_COUNT> missing{};
  double last_t[2] = {-INFINITY, -INFINITY};
  std::size_t per_side[2] = {0, 0};
  for (const pose_csv::SidePose &f : file.frames) {
    if (f.side != GK_SIDE_LEFT && f.side != GK_SIDE_RIGHT) return 2;
    if (f.present_count() < 1 || !std::isfinite(f.t_s)) return 2;
    if (!(f.t_s > last_t[f.side])) return 2;
    last_t[f.side] = f.t_s;
    ++per_side[f.side];
    for (std::size_t j = 0; j < GK_JOINT_COUNT; ++j) {
      const pose_csv::JointPose &p = f.joints[j];
      if (!p.present) {
        ++missing[j];
        continue;
      }
      double n2 = 0;
      for (double x : p.p_body_m) {
        if (!std::isfinite(x)) return 2;
      }
      for (double q : p.q_body_from_joint) n2 += q * q;
      if (!(std::abs(std::sqrt(n2) - 1.0) < 1e-9)) return 2;
    }
  }
  std::size_t total = 0;
  for (std::size_t j = 0; j < GK_JOINT_COUNT; ++j) {
    if (missing[j] != file.missing_frames[j]) return 2;
    total += missing[j];
  }
  if (total != file.missing_total()) return 2;
  if (file.side_frames(GK_SIDE_LEFT).size() != per_side[0] ||
      file.side_frames(GK_SIDE_RIGHT).size() != per_side[1]) {
    return 2;
  }
  return 0;
}

int check_raw_imu(std::string_view text) {
  raw_imu_csv::ImuFile file;
  try {
    file = raw_imu_csv::parse(text, kSource);
  } catch (const raw_imu_csv::RawImuCsvError &e) {
    return starts_with_source(e.what()) ? 0 : 1;
  } catch (...) {
    return 1;
  }
  if (file.frames.empty()) return 3;
  if (file.side_frames[0] + file.side_frames[1] != file.frames.size()) return 3;
  std::int64_t last_us[2] = {INT64_MIN, INT64_MIN};
  std::size_t per_side[2] = {0, 0};
  const raw_imu_csv::Frame *prev = nullptr;
  for (const raw_imu_csv::Frame &f : file.frames) {
    if (f.side != GK_SIDE_LEFT && f.side != GK_SIDE_RIGHT) return 3;
    if (f.t_us < 0) return 3;
    if (prev != nullptr && (f.t_us < prev->t_us || (f.t_us == prev->t_us && f.side < prev->side))) {
      return 3;
    }
    if (last_us[f.side] != INT64_MIN && f.t_us - last_us[f.side] < 1) return 3;
    last_us[f.side] = f.t_us;
    ++per_side[f.side];
    for (const auto &unit : f.values) {
      for (float v : unit) {
        if (!std::isfinite(v)) return 3;
      }
    }
    prev = &f;
  }
  if (per_side[0] != file.side_frames[0] || per_side[1] != file.side_frames[1]) return 3;
  return 0;
}

int check_broad(std::string_view text) {
  imu_csv::ImuRecording rec;
  try {
    rec = imu_csv::parse_imu_csv(text, kSource);
  } catch (const imu_csv::ImuCsvError &e) {
    return starts_with_source(e.what()) ? 0 : 1;
  } catch (...) {
    return 1;
  }
  for (const imu_csv::ImuRow &r : rec.rows) {
    if (!std::isfinite(r.t_s)) return 4;
    if (!rec.has_mag && !std::isnan(r.mag_uT[0])) return 4;
    if (!rec.has_ref && !std::isnan(r.ref_q_enu_from_imu_wxyz[0])) return 4;
    if (!rec.has_movement && r.movement != -1) return 4;
  }
  return 0;
}

}  // namespace

int csv(const std::uint8_t *data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char *>(data), size);
  if (const int broken = check_pose(text)) return broken;
  if (const int broken = check_raw_imu(text)) return broken;
  return check_broad(text);
}

}  // namespace gk::fuzz

GK_FUZZ_DEFINE_MAIN(gk::fuzz::csv)
