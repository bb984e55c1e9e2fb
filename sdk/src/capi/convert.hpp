// SPDX-License-Identifier: Apache-2.0
// The one translation of the engine's frame and pose (device/engine_types.hpp) into the public
// gk_frame and gk_hand_pose: every field, doubles rounded to the nearest float once, here. The
// C API calls it where a frame or a pose leaves the library (latest/wait, the callbacks), and
// where a feed's samples come in (gk_device_push_samples).
#pragma once

#include <glovekit/glovekit.h>

#include "device/engine_types.hpp"

namespace gk::capi {

/// @p out gets every field of @p in, struct_size sizeof(gk_frame).
void frame_to_c(const device::Frame &in, gk_frame &out);
/// @p out gets every field of @p in, struct_size sizeof(gk_hand_pose).
void pose_to_c(const device::HandPose &in, gk_hand_pose &out);
/// A pushed unit (gk_device_push_samples) as the engine's: samples and flags, exact in double;
/// the caller's q_world_from_imu too, which the feed does not read (it fuses its own).
device::FrameUnit unit_from_c(const gk_unit_sample &in);
/// @p out gets every field of @p in, struct_size sizeof(gk_glove_info): the serial cut to
/// GK_SERIAL_CAPACITY - 1 bytes, the versions packed (the firmware's saturated,
/// util::pack_saturated), doubles rounded to floats.
void glove_info_to_c(const device::GloveInfo &in, gk_glove_info &out);
/// @p out gets every field of @p in, struct_size sizeof(gk_stats).
void stats_to_c(const device::LinkStats &in, gk_stats &out);

}  // namespace gk::capi
