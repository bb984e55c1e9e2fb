// SPDX-License-Identifier: Apache-2.0
// Reader and writer of the pose CSV (docs/formats.md "Pose CSV"): one row per joint per frame,
//   t_s,side,joint,px_m,py_m,pz_m,qw,qx,qy,qz
// positions in the body frame (metres), orientations q_body_from_joint (w, x, y, z).
//
// Shared by `glovekit sim --truth` (writer) and `glovekit export` (reader and writer). Joint names
// and order come from the public C API (gk_joint_name), so the file and the SDK cannot disagree.
#pragma once

#include <glovekit/glovekit.h>

#include <array>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace gk::pose_csv {

/// The header line, without the newline.
inline constexpr std::string_view kHeader = "t_s,side,joint,px_m,py_m,pz_m,qw,qx,qy,qz";

/// One joint of one frame.
struct JointPose {
  std::array<double, 3> p_body_m{};                     ///< position in the body frame, metres
  std::array<double, 4> q_body_from_joint{1, 0, 0, 0};  ///< (w, x, y, z), unit norm
  bool present = false;  ///< false: the frame had no row for this joint
};

/// The pose of one side at one time: the 28 joints indexed by gk_joint.
struct SidePose {
  double t_s = 0.0;
  gk_side side = GK_SIDE_LEFT;
  std::array<JointPose, GK_JOINT_COUNT> joints{};
  int present_count() const;
};

/// A pose CSV file read into frames. Frames are the runs of rows with the same (t_s, side), in file
/// order; per side they are in strictly increasing time.
struct PoseFile {
  std::string source;
  std::vector<SidePose> frames;
  /// Per joint, the number of frames that lack it; missing joints are allowed.
  std::array<std::size_t, GK_JOINT_COUNT> missing_frames{};
  /// The sum of missing_frames.
  std::size_t missing_total() const;
  /// The frames of one side, in time order.
  std::vector<SidePose> side_frames(gk_side side) const;
};

/// Malformed input; the message names the source, the line (1-based, 0: whole file) and the column.
class PoseCsvError : public std::runtime_error {
 public:
  PoseCsvError(const std::string &source, std::size_t line, const std::string &what);
  std::size_t line() const { return line_; }

 private:
  std::size_t line_;
};

/// Largest accepted deviation of a quaternion's norm from 1 (the CSV keeps 7 decimals; solver
/// output is single precision). Accepted quaternions are renormalised.
inline constexpr double kUnitNormTolerance = 1e-3;

/// Largest |t_s|, seconds (the engine's microsecond clock with room to spare).
inline constexpr double kMaxAbsTime_s = 1e12;
/// Largest |px_m|, |py_m|, |pz_m|, metres: a joint in the body frame is within an arm's reach
/// (about 1 m) of the shoulders; beyond 100 m a position is garbage (or not in metres).
inline constexpr double kMaxAbsPosition_m = 100.0;

/// Parses CSV text strictly: the exact header, 10 fields per row, decimal numbers
/// (csv::parse_decimal: no NaN, infinity or hexadecimal) within kMaxAbsTime_s and
/// kMaxAbsPosition_m, a known side and joint name, unit quaternions, no joint twice in a frame, no
/// frame twice, time increasing per side, at least one row; lines as csv::Lines takes them.
/// @p source names the input in messages, which never quote the text. Throws PoseCsvError.
PoseFile parse(std::string_view text, const std::string &source);

/// Reads and parses a file. Throws PoseCsvError (also when it cannot be opened).
PoseFile read(const std::string &path);

/// The largest pose CSV read (util/files.hpp refuses a larger one, without reading it): 1 GiB,
/// about 32 minutes of both gloves at 100 Hz (12 s of `glovekit sim --truth` are 6.66 MB).
inline constexpr std::size_t kMaxFileBytes = std::size_t{1} << 30;

/// The joint whose pose CSV name is @p name, or -1.
int joint_from_name(std::string_view name);

/// The pose of one side from the C API's joint array (e.g. gk_sim_truth::joints): every joint is
/// marked present, whatever its `valid` flag (the caller drops invalid ones if it wants to).
SidePose from_joint_poses(double t_s, gk_side side, const gk_joint_pose (&joints)[GK_JOINT_COUNT]);

/// Appends the rows of the present joints of @p pose, in gk_joint order, to @p out (each line ends
/// with '\n'). Formatting: t_s and positions with 6 decimals (microsecond, micrometre), quaternions
/// with 7.
void append_rows(std::string &out, const SidePose &pose);

}  // namespace gk::pose_csv
