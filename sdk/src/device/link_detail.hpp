// SPDX-License-Identifier: Apache-2.0
// Text and unit helpers shared by the link (link.cpp, link_frames.cpp) and the device.
#pragma once

#include <glovekit/glovekit.h>

#include <cstdint>
#include <string>
#include <string_view>

#include "calibration/sensor_model.hpp"
#include "protocol/gk_protocol.h"

namespace gk::device::detail {

const char *side_name(gk_side side);
const char *wire_side_name(std::uint8_t side);
// A glove as messages name it: its serial number (printable ASCII of at most 24 characters, as
// the decoder checked) and its side.
std::string glove_name(const gk_proto_device_info &info);
// What a glove of another protocol major version is told (docs/protocol.md, "Versioning": the
// host refuses to stream and reports the mismatch). @p minor < 0: not known (the packet's
// header byte is all a foreign major's hello shows this library).
std::string protocol_mismatch(unsigned glove_major, int glove_minor);
// 1st, 2nd, 4th, 8th ...: a sender that breaks every frame does not flood the log.
bool log_this_refusal(std::uint64_t refused);
void append_line(std::string &text, std::string_view line);
// DEVICE_INFO 1.2's calib_problem in words: why the firmware does not fuse with its stored copy
// (the status numbers are the shared blob reader's, gk_calib_blob_status, worded by it).
std::string firmware_calibration_refusal(const gk_proto_device_info &info);
// A DEVICE_INFO in another protocol major version: the decoder hands it out as an unknown packet
// with the version byte of its header (protocol_major and the packet type are frozen forever).
inline bool foreign_major_hello(const gk_proto_packet &packet) {
  return packet.type == GK_PROTO_PKT_UNKNOWN &&
         packet.body.unknown.version != GK_PROTO_VERSION_MAJOR &&
         packet.body.unknown.type == GK_PROTO_PKT_DEVICE_INFO;
}

// Why a hello's sensors cannot be read, or "": docs/security.md "Bytes from a glove" (DEVICE_INFO
// validated whole, ranges the library knows). A gyro or accel range that is not an MPU9250 full
// scale, a magnetometer that is not the AK8963's, a scale that is not the one of its range
// (docs/protocol.md: SI = counts x scale x 1e-9, and the engine converts by the range), or two
// units that claim one segment (a frame's unit would overwrite another's and a segment would be
// missing with no flag saying so) would each be read wrong without a word.
std::string hello_sensor_problem(const gk_proto_device_info &info);
calibration::GyroRange gyro_range(std::uint16_t dps);
calibration::AccelRange accel_range(std::uint16_t g);

}  // namespace gk::device::detail
