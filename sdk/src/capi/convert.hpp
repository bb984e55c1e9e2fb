// SPDX-License-Identifier: Apache-2.0
// The one translation of the engine's types (device/engine_types.hpp) into the public structs
// and back: frames and poses, the glove info and statistics, the calibration answers and the
// device list. Every field; doubles rounded to the nearest float once, text cut to the C array
// (NUL-terminated, util::copy_text), here. The C API calls it where one of them leaves the
// library, and where a caller's value comes in (pushed samples, a calibration's kind and flags).
#pragma once

#include <glovekit/glovekit.h>

#include <cstdint>

#include "device/engine_types.hpp"

namespace gk::capi {

/// @p out gets every field of @p in, struct_size sizeof(gk_frame).
void frame_to_c(const device::Frame &in, gk_frame &out);
/// @p out gets every field of @p in, struct_size sizeof(gk_hand_pose).
void pose_to_c(const device::HandPose &in, gk_hand_pose &out);
/// A pose from elsewhere (a service:// client's, docs/pose.md) as the engine's: every field,
/// each float exact in double, so that pose_to_c() of it gives @p in back bit for bit.
device::HandPose pose_from_c(const gk_hand_pose &in);
/// A pushed unit (gk_device_push_samples) as the engine's: samples and flags, exact in double;
/// the caller's q_world_from_imu too, which the feed does not read (it fuses its own).
device::FrameUnit unit_from_c(const gk_unit_sample &in);
/// @p out gets every field of @p in, struct_size sizeof(gk_glove_info): the serial cut to
/// GK_SERIAL_CAPACITY - 1 bytes, the versions packed (the firmware's saturated,
/// util::pack_saturated), doubles rounded to floats.
void glove_info_to_c(const device::GloveInfo &in, gk_glove_info &out);
/// @p out gets every field of @p in, struct_size sizeof(gk_stats).
void stats_to_c(const device::LinkStats &in, gk_stats &out);

/// The kinds and sources have the public values (engine_types.hpp): a value passes unchanged
/// both ways, a source of a newer library read from a recording too.
device::CalibrationKind kind_from_c(gk_calibration_kind in);
gk_calibration_kind kind_to_c(device::CalibrationKind in);
gk_calibration_source source_to_c(device::CalibrationSource in);
/// GK_CALIBRATION_FLAG_* bits as options; other bits are ignored (gk_calibration_start refuses
/// them before).
device::CalibrationOptions options_from_c(std::uint32_t flags);

/// @p out gets every field of @p in, struct_size sizeof(gk_calibration_status); the reason cut.
void calibration_status_to_c(const device::CalibrationStatus &in, gk_calibration_status &out);
/// @p out gets every field of @p in, struct_size sizeof(gk_calibration_report); message and
/// reasons cut.
void calibration_report_to_c(const device::CalibrationReport &in, gk_calibration_report &out);
/// @p out gets every field of @p in, struct_size sizeof(gk_calibration_unit_detail).
void unit_detail_to_c(const device::UnitCalibrationDetail &in, gk_calibration_unit_detail &out);
/// @p out gets every field of @p in, struct_size sizeof(gk_calibration_info); texts cut.
void calibration_info_to_c(const device::CalibrationInfo &in, gk_calibration_info &out);
/// @p out gets every field of @p in, struct_size sizeof(gk_device_info); texts cut.
void device_info_to_c(const device::FoundDevice &in, gk_device_info &out);

}  // namespace gk::capi
