// SPDX-License-Identifier: Apache-2.0
// Test support: builds wire frames and .gkrec recordings from known values with the real protocol
// encoder and recording writer, so tests can check the engine against exact expectations.
#pragma once

#include <unistd.h>
#include <cstdint>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "protocol/gk_protocol.h"
#include "transport/gkrec.hpp"

namespace gk::test {

inline gk_proto_device_info make_info(gk_proto_side side, std::uint8_t units = 18) {
  gk_proto_device_info info{};
  info.protocol_major = GK_PROTO_VERSION_MAJOR;
  info.protocol_minor = GK_PROTO_VERSION_MINOR;
  info.firmware_major = 1;
  info.firmware_minor = 2;
  info.firmware_patch = 3;
  info.hardware_id = 0x0405;
  std::snprintf(info.serial, sizeof info.serial, "%s",
                side == GK_PROTO_SIDE_LEFT ? "TEST-L" : "TEST-R");
  info.side = static_cast<std::uint8_t>(side);
  info.unit_count = units;
  info.sample_rate_hz = 100;
  info.max_sample_rate_hz = 1000;
  info.gyro_range_dps = 2000;
  info.accel_range_g = 16;
  info.mag_range_uT = 4912;
  info.gyro_scale_ndps_per_lsb = 60975610;
  info.accel_scale_ng_per_lsb = 488281;
  info.mag_scale_nuT_per_lsb = 150000000;
  for (std::uint8_t u = 0; u < units; ++u)
    info.units[u] = {u, static_cast<std::uint8_t>(u / 3), static_cast<std::uint8_t>(u % 3)};
  return info;
}

/// The raw frame number @p i: unit u reads accel z = 2048 (1 g at 16 g), x = u, gyro x = i.
inline gk_proto_raw_samples make_raw(std::uint32_t i, std::uint8_t units = 18) {
  gk_proto_raw_samples raw{};
  raw.seq = i;
  raw.t_us = 1'000'000ull + i * 10'000ull;
  raw.unit_count = units;
  for (std::uint8_t u = 0; u < units; ++u) {
    raw.units[u].accel_lsb[0] = static_cast<std::int16_t>(u);
    raw.units[u].accel_lsb[2] = 2048;
    raw.units[u].gyro_lsb[0] = static_cast<std::int16_t>(i % 1000);
    raw.units[u].mag_lsb[1] = 200;  // 30 uT on the AK8963 y axis
  }
  return raw;
}

inline std::vector<std::uint8_t> encode(const gk_proto_packet &packet) {
  std::vector<std::uint8_t> out(GK_PROTO_MAX_FRAME_BYTES);
  std::size_t len = 0;
  if (gk_proto_encode(out.data(), out.size(), &len, &packet) != GK_PROTO_OK) return {};
  out.resize(len);
  return out;
}

inline std::vector<std::uint8_t> encode_info(const gk_proto_device_info &info) {
  gk_proto_packet p{};
  p.type = GK_PROTO_PKT_DEVICE_INFO;
  p.body.device_info = info;
  return encode(p);
}

inline std::vector<std::uint8_t> encode_raw(const gk_proto_raw_samples &raw) {
  gk_proto_packet p{};
  p.type = GK_PROTO_PKT_RAW_SAMPLES;
  p.body.raw = raw;
  return encode(p);
}

/// Writes a recording of one right glove with @p frames raw frames, 10 ms apart.
inline bool write_recording(const std::string &path, std::uint32_t frames,
                            gk_proto_side side = GK_PROTO_SIDE_RIGHT) {
  transport::GkrecHeader header;
  header.start_host_ns = 5'000'000'000;
  header.links.push_back({"test://glove", encode_info(make_info(side))});
  transport::GkrecWriter writer;
  std::string error;
  if (!writer.open(path, header, error)) return false;
  for (std::uint32_t i = 0; i < frames; ++i) {
    const auto bytes = encode_raw(make_raw(i));
    if (!writer.write(0, header.start_host_ns + i * 10'000'000LL, bytes)) return false;
  }
  return writer.close();
}

inline std::vector<std::uint8_t> read_file(const std::string &path) {
  std::vector<std::uint8_t> out;
  if (std::FILE *f = std::fopen(path.c_str(), "rb")) {
    int c;
    while ((c = std::fgetc(f)) != EOF) out.push_back(static_cast<std::uint8_t>(c));
    std::fclose(f);
  }
  return out;
}

inline void write_file(const std::string &path, const std::vector<std::uint8_t> &bytes) {
  if (std::FILE *f = std::fopen(path.c_str(), "wb")) {
    if (!bytes.empty()) std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
  }
}

inline std::string temp_path(const std::string &name) {
  const char *dir = std::getenv("TMPDIR");
  return std::string(dir ? dir : "/tmp") + "/gk_test_" + std::to_string(::getpid()) + "_" + name;
}

}  // namespace gk::test
