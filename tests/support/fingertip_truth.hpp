// SPDX-License-Identifier: Apache-2.0
// Scores fingertip positions that a test collected from the engine (by frame index) against the
// simulator's ground truth: a second gk_sim opened with the same URI produces the same frames.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace gk::test {

inline constexpr gk_joint kFingertips[5] = {GK_JOINT_THUMB_TIP, GK_JOINT_INDEX_TIP,
                                            GK_JOINT_MIDDLE_TIP, GK_JOINT_RING_TIP,
                                            GK_JOINT_LITTLE_TIP};

/// Fingertip positions (body frame, m) per frame index of one side.
using FingertipsByIndex = std::map<std::uint64_t, std::array<std::array<float, 3>, 5>>;

/// Copies the fingertips of @p pose into @p out[pose.index].
inline void keep_fingertips(const gk_hand_pose &pose, FingertipsByIndex &out) {
  auto &tips = out[pose.index];
  for (int k = 0; k < 5; ++k) {
    for (int a = 0; a < 3; ++a) tips[k][a] = pose.joints[kFingertips[k]].position_m[a];
  }
}

struct FingertipScore {
  double rmse_mm = 0.0;  ///< per axis, over every scored fingertip
  int tips = 0;          ///< fingertips scored
  std::string error;     ///< not empty: the simulator failed (the score is void)
};

/// Per-axis fingertip RMSE of @p by_side (indexed by gk_side) against the truth of @p uri.
inline FingertipScore score_fingertips(const std::string &uri,
                                       const FingertipsByIndex (&by_side)[2]) {
  FingertipScore score;
  gk_sim *sim = nullptr;
  if (gk_sim_open(&sim, uri.c_str()) != GK_OK) {
    score.error = gk_last_error_message();
    return score;
  }
  std::vector<std::uint8_t> buffer(4096);
  auto truth = std::make_unique<gk_sim_truth>();
  double sum2 = 0.0;
  for (int s = 0; s < 2 && score.error.empty(); ++s) {
    const auto side = static_cast<gk_side>(s);
    const FingertipsByIndex &tips = by_side[s];
    if (tips.empty()) continue;
    std::uint32_t len = 0;
    if (gk_sim_hello(sim, side, buffer.data(), 4096, &len) != GK_OK) {
      score.error = gk_last_error_message();
      break;
    }
    for (std::uint64_t index = 1; index <= tips.rbegin()->first; ++index) {
      truth->struct_size = sizeof(gk_sim_truth);
      if (gk_sim_next_frame(sim, side, buffer.data(), 4096, &len, truth.get()) != GK_OK) {
        score.error = gk_last_error_message();
        break;
      }
      const auto it = tips.find(index);
      if (it == tips.end()) continue;
      for (int k = 0; k < 5; ++k) {
        for (int a = 0; a < 3; ++a) {
          const double e = it->second[k][a] - truth->joints[kFingertips[k]].position_m[a];
          sum2 += e * e / 3.0;
        }
        ++score.tips;
      }
    }
  }
  gk_sim_close(sim);
  if (score.tips > 0) score.rmse_mm = std::sqrt(sum2 / score.tips) * 1000.0;
  return score;
}

}  // namespace gk::test
