// SPDX-License-Identifier: Apache-2.0
// Writer and reader of the angles CSV (docs/formats.md "Angles CSV"): one row per frame, one
// column per side and joint angle, in degrees,
//   t_s,left_<dof>_deg,...,right_<dof>_deg,...,left_dof_valid,right_dof_valid
// where <dof> is the angle's name in the chosen convention (docs/joint-angles.md), as the C API
// gives it. A side the input does not have has no columns.
//
// Shared by `glovekit export --format angles`, `glovekit solve --angles-out` (writers) and
// `glovekit rom` (reader). The DOF names come from the public C API, so the file and the SDK
// cannot disagree.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "common/pose_csv.hpp"

namespace gk::angles_csv {

/// The angle conventions of docs/joint-angles.md, by their gk_angle_convention value.
inline constexpr std::uint32_t kForward = GK_ANGLE_CONVENTION_FORWARD;
inline constexpr std::uint32_t kAnatomical = GK_ANGLE_CONVENTION_ANATOMICAL;

/// "forward" or "anatomical" (empty for any other value).
std::string_view convention_name(std::uint32_t convention);
/// The convention named exactly "forward" or "anatomical".
std::optional<std::uint32_t> convention_from_name(std::string_view name);

/// The name of angle @p dof in @p convention, from the C API (gk_dof_name_in, e.g.
/// "index_pip_flexion").
std::string dof_name(std::uint32_t convention, std::uint32_t dof);

/// The column of one angle: "<side>_<dof name>_deg", e.g. "right_elbow_flexion_deg".
std::string column_name(gk_side side, std::uint32_t convention, std::uint32_t dof);

/// The joint angles of one side in one frame.
struct SideAngles {
  double t_s = 0.0;
  std::array<double, GK_DOF_COUNT> angles_deg{};
  /// Bit d set: angle d rests on two measured segments this frame (gk_hand_pose::dof_valid);
  /// clear: the angle is held from the last frame that measured it.
  std::uint32_t dof_valid = 0;
};

/// The angles of a solved pose (gk_hand_pose::joint_angles_rad in degrees, its dof_valid) at
/// @p t_s.
SideAngles from_pose(const gk_hand_pose &pose, double t_s);

/// The angles of a pose read from a pose CSV (pose_csv::SidePose, its joints' orientations),
/// through the C API (gk_joint_angles_from_joints: each segment relative to its parent projected
/// onto the joint's axes; exact for poses the model made). An angle is valid where the joints
/// carrying its two segments are present; one that is not takes its value from @p previous (the
/// side's frame before, when there is one), as the solver holds it. Throws std::invalid_argument
/// with the C API's message on a refused pose.
SideAngles from_joint_orientations(const pose_csv::SidePose &pose, std::uint32_t convention,
                                   const SideAngles *previous);

/// The frames of one side as the solver gives them (times increasing).
using SideSeries = std::vector<SideAngles>;

/// The whole table: one row per frame, the sides it has (left first).
struct Table {
  std::uint32_t convention = kForward;
  std::vector<gk_side> sides;
  std::vector<double> t_s;
  /// Per side in `sides` order, one SideAngles per row (its t_s is the side's own time).
  std::vector<std::vector<SideAngles>> rows;
};

/// The header line (no newline) of a table of @p sides in @p convention.
std::string header(const std::vector<gk_side> &sides, std::uint32_t convention);

/// Appends row @p k of @p table (ends with '\n'): t_s with 6 decimals, angles with 4 (0.0001 deg,
/// below the solver's float precision at 180 deg), the validity bit masks as integers.
void append_row(std::string &out, const Table &table, std::size_t k);

/// The sides' frames on one row grid. One side: its frames. Two sides whose frames pair up by time
/// (within 1 % of a step: the two gloves' clocks differ by microseconds) over the span both have:
/// row k holds the k-th pair, at the first side's time (frames of one side before or after that
/// span have no row). Otherwise, or when @p rate_hz > 0, the sides are resampled over the span
/// they share, at @p rate_hz or the first side's median rate: angles linearly (the short way round
/// at +-180 deg), a DOF valid where both frames around the time are. Throws std::invalid_argument
/// (the message says why) if the sides do not overlap in time or the grid would exceed
/// @p max_rows.
Table make_table(const std::array<SideSeries, 2> &series, const std::vector<gk_side> &sides,
                 std::uint32_t convention, double rate_hz, std::size_t max_rows,
                 bool *resampled = nullptr);

/// Malformed input; the message names the source, the line (1-based) and the column.
class AnglesCsvError : public std::runtime_error {
 public:
  AnglesCsvError(const std::string &source, std::size_t line, const std::string &what);
};

/// Whether @p line is the header of an angles CSV (starts with "t_s," and its second column is an
/// angle column of either convention).
bool is_header(std::string_view line);

/// Parses an angles CSV strictly: a header of the form header() writes (either convention, one or
/// both sides), then rows of as many decimal numbers (no NaN or infinity), times increasing, the
/// validity columns integers below 2^27. Messages never quote the text. Throws AnglesCsvError.
Table parse(std::string_view text, const std::string &source);

}  // namespace gk::angles_csv
