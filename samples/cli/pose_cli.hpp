// SPDX-License-Identifier: Apache-2.0
// Pose calibration and pose output shared by `glovekit stream --pose` and `glovekit solve`.
#pragma once

#include <glovekit/glovekit.h>

#include <functional>
#include <string>
#include <vector>

#include "cli/body_cli.hpp"
#include "cli/cli.hpp"

namespace gk::cli {

/// What the user should do now, per side, from the running pose calibration's status: one line.
std::string pose_calibration_prompt(const gk_device *device);

/// The last calibration report of the device if one finished; false otherwise.
bool last_calibration_report(const gk_device *device, gk_calibration_report &out);

/// --limits and --limit (docs/cli.md, docs/joint-angles.md "Limits and modes"), shared by stream,
/// solve and export.
struct LimitOptions {
  std::string mode;  ///< --limits clamp|measure; empty: the engine's (clamp)
  std::vector<std::string>
      limits;  ///< --limit NAME=LO:HI, degrees, a DOF name of either convention
};

/// Adds --limits and --limit to @p cmd; a malformed value is a usage error naming it.
void add_limit_options(CLI::App *cmd, LimitOptions &options);

/// Sets the mode and every limit of @p options on @p device, before it starts. Throws ApiError
/// (GK_ERROR_INVALID_ARGUMENT) naming the option and the DOF: an unknown name, LO >= HI, a
/// value outside [-180, 180], not a number. Nothing is set then.
void apply_limit_options(gk_device *device, const LimitOptions &options);

/// What solve_input() found.
struct SolveSummary {
  bool present[2] = {false, false};  ///< indexed by gk_side
  uint64_t frames[2] = {0, 0};
  uint64_t poses[2] = {0, 0};
  float heading_rad = 0.0f;
};

/// Receives each solved pose on the calling thread. t_s: for a recording, on its glove's clock from
/// that glove's first frame (each glove has its own clock); for a raw IMU CSV, the input's t_s.
using PoseSink = std::function<void(const gk_hand_pose &pose, double t_s)>;

/// Solves INPUT as fast as the engine runs: a .gkrec recording (replayed) or a raw IMU CSV ending
/// in .csv (docs/formats.md "Raw IMU CSV", pushed into a feed:// device). Pose-calibrates from the
/// sequence at its start (automatic finish, so no frame after the holds is lost) and hands every
/// solved pose to @p sink. Throws ApiError naming the file: missing, neither kind, malformed
/// (GK_ERROR_INVALID_ARGUMENT, "FILE:LINE: ..." for a CSV row), no usable sequence.
/// How a .gkrec recording is solved (docs/recording.md, "Calibration records").
struct SolveOptions {
  /// --calibration FILE (at most 2, one per glove): calibration JSONs as the store writes them,
  /// used instead of what the recording carries for the gloves they name.
  std::vector<std::string> calibration_files;
  /// --recalibrate: the recorded pose calibration is ignored; the poses are found again from the
  /// recording's holds.
  bool recalibrate = false;
  /// A pose calibration from the input's holds was run (set by solve_input).
  bool calibrated_here = false;
  /// --limits, --limit (add_solve_options adds them), applied to the device that solves.
  LimitOptions limits;
  /// The convention of the solved poses' joint_angles_rad (gk_device_set_angle_convention).
  gk_angle_convention angle_convention = GK_ANGLE_CONVENTION_FORWARD;
  /// --body, --hand-length, ...: the lengths the input is solved with (body_cli.hpp).
  BodyOptions body;
};

/// Solves INPUT as fast as the engine runs: a .gkrec recording (replayed) or a raw IMU CSV ending
/// in .csv (docs/formats.md "Raw IMU CSV", pushed into a feed:// device). A recording replays with
/// the calibration it carries; where it has no pose calibration at its start (or with
/// --recalibrate), and for a CSV, the pose calibration comes from the sequence at its start
/// (automatic finish, so no frame after the holds is lost). Every solved pose goes to @p sink.
/// Throws ApiError naming the file: missing, neither kind, malformed
/// (GK_ERROR_INVALID_ARGUMENT, "FILE:LINE: ..." for a CSV row), no usable sequence.
SolveSummary solve_input(const std::string &path, const PoseSink &sink,
                         SolveOptions *options = nullptr);

/// Adds --calibration, --recalibrate, --limits, --limit and the body options (add_body_options) to
/// @p cmd.
void add_solve_options(CLI::App *cmd, SolveOptions &options);

/// A table of the fingertips and a few joint angles of one pose, for the terminal. The angles are
/// named in @p convention, the one the device reports them in (gk_device_get_angle_convention).
std::string pose_table(const gk_hand_pose &pose,
                       gk_angle_convention convention = GK_ANGLE_CONVENTION_FORWARD);

/// "forward" or "anatomical": the --convention value of @p convention.
const char *angle_convention_name(gk_angle_convention convention);

/// Adds `--convention forward|anatomical` (docs/joint-angles.md; default forward) to @p cmd:
/// the convention of the joint angles the command shows or writes, stored into @p convention.
/// Any other value is refused before the command runs, with a message naming both choices.
CLI::Option *add_convention_option(CLI::App *cmd, gk_angle_convention &convention);

}  // namespace gk::cli
