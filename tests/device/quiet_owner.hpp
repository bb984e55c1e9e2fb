// SPDX-License-Identifier: Apache-2.0
// A link's owner that ignores what the link tells it, for tests whose links never stream
// (calibration keeper, calibration runs, the glove's copy). It holds the PoseTracker such a
// link is given.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "device/link.hpp"
#include "device/pose_tracker.hpp"

namespace gk::device {

class QuietOwner final : public LinkEvents {
 public:
  void link_bytes(std::size_t, std::int64_t, std::span<const std::uint8_t>) override {}
  void link_calibration_changed(const Link &, std::uint64_t, std::int64_t, std::uint8_t,
                                const std::optional<skeleton::SideCalibration> *) override {}
  void link_frame(const Frame &) override {}
  void link_pose(const HandPose &) override {}
  void link_state_changed(gk_side, gk_link_state, const std::string &) override {}
  PoseTracker poses;
};

}  // namespace gk::device
