// SPDX-License-Identifier: Apache-2.0
// The user's lengths on the command line (docs/cli.md "Body measurements and hand lengths"):
// --body FILE.json and --hand-length, --hand-width, --forearm-length, --upper-arm-length,
// --shoulder-width, shared by calibrate, stream, solve and export. Applied right after the
// device opens, through the C API (gk_device_set_body_measurements, gk_device_set_hand_geometry).
#pragma once

#include <glovekit/glovekit.h>

#include <optional>
#include <string>

#include "cli/cli.hpp"

namespace gk::cli {

struct BodyOptions {
  /// --body FILE.json: {"body_measurements": {...}, "hand_geometry": {...},
  /// "left_hand_geometry": {...}, "right_hand_geometry": {...}}, every block and field optional,
  /// the blocks as in the calibration file (docs/formats.md).
  std::string file;
  std::optional<double> hand_length_m, hand_width_m, forearm_length_m, upper_arm_length_m,
      shoulder_width_m;
  /// True when any option was given (else the device keeps its lengths, e.g. a stored
  /// calibration's).
  bool any() const;
};

/// Adds --body and the five measurement options to @p cmd.
void add_body_options(CLI::App *cmd, BodyOptions &options);

/// Sets the measurements (the device's, overlaid with the file's, then with the options) and
/// then each side's hand geometry (the defaults of those measurements, overlaid with the file's
/// "hand_geometry", then its "<side>_hand_geometry"). Nothing when !options.any(). Throws
/// ApiError: the file missing, too large, not JSON, a wrong type or an unknown field (with its
/// JSON path), or a value the library refuses (its message names the field).
void apply_body_options(gk_device *device, const BodyOptions &options);

}  // namespace gk::cli
