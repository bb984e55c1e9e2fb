// SPDX-License-Identifier: Apache-2.0
// The screenshot and its sidecar: the picture as a PNG (libpng), and what was drawn in it as JSON
// (camera, 3D view rectangle, background, every joint of each pose with its pixel, every shape),
// so that a test can project the pose with the same camera and check the picture.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "viewer/scene.hpp"

namespace gk::viewer {

/// Checks before any rendering that @p path can be created: its directory exists and is
/// writable and the path is not a directory. Returns "" or the reason.
std::string check_writable(const std::string &path);

/// Writes @p rgb (width x height, 3 bytes per pixel, rows bottom-up as glReadPixels gives them)
/// as an 8-bit RGB PNG. Returns "" or the reason.
std::string write_png(const std::string &path, const std::vector<uint8_t> &rgb, int width,
                      int height);

/// Frame-time figures of the counted frames, milliseconds.
struct FrameTimes {
  std::size_t frames = 0;
  double render_mean_ms = 0, render_median_ms = 0, render_p95_ms = 0, render_max_ms = 0;
  double interval_mean_ms = 0;  ///< swap to swap
};
FrameTimes summarize(std::vector<double> render_ms, const std::vector<double> &interval_ms);

struct SidecarInput {
  std::string uri;
  int width = 0, height = 0;
  Rect viewport;
  OrbitCamera camera;
  const gk_hand_pose *poses[2] = {nullptr, nullptr};
  const Scene *scene = nullptr;
  FrameTimes times;
  const char *follow = "none";  ///< what the camera follows (follow_name())
  Rect panels[2];               ///< each glove's panel, by gk_side
};
/// Writes the sidecar JSON. Returns "" or the reason.
std::string write_sidecar(const std::string &path, const SidecarInput &in);

}  // namespace gk::viewer
