// Pose calibration and pose output shared by `glovekit stream --pose` and `glovekit solve`.
#pragma once

#include <glovekit/glovekit.h>

#include <string>

namespace gk::cli {

/// What the user should do now, per side, from the running pose calibration's status: one line.
std::string pose_calibration_prompt(const gk_device *device);

/// The last calibration report of the device if one finished; false otherwise.
bool last_calibration_report(const gk_device *device, gk_calibration_report &out);

/// Appends one pose as pose CSV rows (docs/formats.md: t_s,side,joint,px_m,...,qz), t_s from the
/// device clock relative to @p t0_device_us (a recording's time, whatever the replay speed).
void append_pose_csv(std::string &out, const gk_hand_pose &pose, int64_t t0_device_us);

/// The pose CSV header line, with its newline.
const char *pose_csv_header();

/// A table of the fingertips and a few joint angles of one pose, for the terminal.
std::string pose_table(const gk_hand_pose &pose);

}  // namespace gk::cli
