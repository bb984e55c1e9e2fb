// SPDX-License-Identifier: Apache-2.0
// The viewer's Dear ImGui panels: one per glove (unit status, calibration progress) and the
// device bar (URI, record and replay, the calibration wizard, view options).
#pragma once

#include <string>

#include "viewer/scene.hpp"
#include "viewer/session.hpp"

namespace gk::viewer {

/// What the camera follows: nothing (the orbit camera stays where the user put it) or one hand
/// (its target is that side's palm at every frame; orbit and zoom still turn about it).
enum class Follow { kNone, kLeft, kRight };
/// "none", "left", "right".
const char *follow_name(Follow f);

/// What the panels edit and show between frames.
struct UiState {
  char uri[GK_URI_CAPACITY] = {};
  char record_path[GK_PATH_CAPACITY] = "viewer.gkrec";
  char replay_path[GK_PATH_CAPACITY] = "viewer.gkrec";
  int calibration_kind = 2;  ///< index into the wizard's kinds: sensors, gyro bias, pose
  bool auto_finish = true;
  bool auto_calibrate = true;  ///< on open: start a pose calibration if a glove has none
  SceneOptions scene;
  std::string status;             ///< the last action's result
  double frame_ms = 0.0;          ///< smoothed render time, for the bar
  bool reset_camera = false;      ///< set by the bar's button
  Follow follow = Follow::kNone;  ///< the bar's "follow" buttons and the F key
  /// Whether the left glove's panel is on the right of the window: where the camera draws the
  /// left arm (left_drawn_on_right), so each panel is beside its arm.
  bool left_panel_right = false;
};

/// The x of each glove's panel (pixels from the left) in a window @p width wide.
int panel_x(const UiState &ui, gk_side side, int width);

/// Width of each glove panel and height of the device bar, pixels.
constexpr int kSidePanelWidth = 300;
constexpr int kBarHeight = 220;

/// The 3D view's rectangle in a window of @p width x @p height pixels: between the glove panels,
/// above the device bar.
Rect view_rect(int width, int height);

/// Draws the panels for a window of @p width x @p height; may open another device through
/// @p session (errors go to ui.status).
void draw_ui(Session &session, UiState &ui, int width, int height);

}  // namespace gk::viewer
