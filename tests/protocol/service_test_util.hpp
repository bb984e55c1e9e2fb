// SPDX-License-Identifier: Apache-2.0
// Helpers of the service protocol tests (service_*_test.cpp, the fuzz corpus writer): frames and
// poses with every bit pattern a float can hold (NaN payloads, -0, infinities, subnormals), and
// framing of arbitrary packet bytes as docs/service-protocol.md defines it, written here from the
// document (CRC-32C bit by bit, COBS by its definition) rather than with the codec under test.
#pragma once

#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include "protocol/gk_service_proto.h"

namespace gk::service_test {

using Bytes = std::vector<std::uint8_t>;

inline float float_of_bits(std::uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

inline std::uint32_t bits_of(float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, sizeof b);
  return b;
}

// A float that is often a special pattern: a quiet or signalling NaN with a payload, +-0,
// +-infinity, a subnormal, or random bits.
inline float tricky_float(std::mt19937_64 &rng) {
  static const std::uint32_t special[] = {0x7FC00000u, 0x7FC12345u, 0xFFC00001u, 0x7F800001u,
                                          0xFF812345u, 0x80000000u, 0x00000000u, 0x7F800000u,
                                          0xFF800000u, 0x00000001u, 0x807FFFFFu, 0x3F800000u};
  const std::uint64_t pick = rng() % 3;
  if (pick == 0) return float_of_bits(special[rng() % (sizeof special / sizeof special[0])]);
  return float_of_bits(static_cast<std::uint32_t>(rng()));
}

inline gk_frame tricky_frame(std::mt19937_64 &rng) {
  gk_frame f;
  std::memset(&f, 0, sizeof f);  // padding, if any, zero in both (memcmp compares)
  f.struct_size = sizeof f;
  f.side = static_cast<gk_side>(rng() % 2);
  f.index = rng();
  f.sequence = static_cast<std::uint32_t>(rng());
  f.unit_count = static_cast<std::uint32_t>(rng() % (GK_UNITS_PER_SIDE + 1));
  f.device_time_us = static_cast<std::int64_t>(rng());
  f.t_ns = static_cast<std::int64_t>(rng());
  f.received_ns = -static_cast<std::int64_t>(rng() >> 1);
  for (auto &u : f.units) {
    for (float &v : u.accel_m_s2) v = tricky_float(rng);
    for (float &v : u.gyro_rad_s) v = tricky_float(rng);
    for (float &v : u.mag_uT) v = tricky_float(rng);
    u.flags = static_cast<std::uint32_t>(rng());
    for (float &v : u.q_world_from_imu) v = tricky_float(rng);
  }
  return f;
}

inline gk_hand_pose tricky_pose(std::mt19937_64 &rng) {
  gk_hand_pose p;
  std::memset(&p, 0, sizeof p);
  p.struct_size = sizeof p;
  p.side = static_cast<gk_side>(rng() % 2);
  p.index = rng();
  p.t_ns = static_cast<std::int64_t>(rng());
  p.device_time_us = static_cast<std::int64_t>(rng());
  p.flags = static_cast<std::uint32_t>(rng());
  p.measured_units = static_cast<std::uint32_t>(rng());
  p.dof_valid = static_cast<std::uint32_t>(rng());
  p.dof_at_limit = static_cast<std::uint32_t>(rng());
  p.dof_beyond_limit = static_cast<std::uint32_t>(rng());
  for (float &v : p.joint_angles_rad) v = tricky_float(rng);
  for (auto &j : p.joints) {
    for (float &v : j.position_m) v = tricky_float(rng);
    for (float &v : j.orientation) v = tricky_float(rng);
    j.radius_m = tricky_float(rng);
    j.valid = static_cast<std::uint32_t>(rng());
  }
  return p;
}

// CRC-32C one bit at a time (reflected 0x82F63B78, init and xorout 0xFFFFFFFF).
inline std::uint32_t crc32c_reference(const std::uint8_t *p, std::size_t n) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    crc ^= p[i];
    for (int k = 0; k < 8; ++k) crc = (crc & 1u) ? (crc >> 1) ^ 0x82F63B78u : crc >> 1;
  }
  return ~crc;
}

// COBS by its definition (docs/protocol.md "Framing"): the data cut at every zero, each piece of
// k <= 253 non-zero bytes as the code k + 1 and the bytes, the zero dropped; a run of 254 as code
// 0xFF and the bytes, no zero implied. Canonical: no empty block after a final 0xFF block.
inline Bytes cobs_reference(const Bytes &in) {
  Bytes out;
  std::size_t i = 0;
  for (;;) {
    std::size_t k = 0;
    while (i + k < in.size() && in[i + k] != 0 && k < 254) ++k;
    out.push_back(static_cast<std::uint8_t>(k + 1));
    out.insert(out.end(), in.begin() + static_cast<long>(i), in.begin() + static_cast<long>(i + k));
    i += k;
    if (k == 254) {
      if (i == in.size()) break;  // canonical end
      continue;                   // no zero implied after a full block
    }
    if (i == in.size()) break;
    ++i;  // the zero that ended this piece
  }
  return out;
}

// 0x00, COBS(packet || CRC-32C LE), 0x00 of arbitrary packet bytes.
inline Bytes frame_reference(const Bytes &packet, bool corrupt_crc = false) {
  Bytes body = packet;
  std::uint32_t crc = crc32c_reference(packet.data(), packet.size());
  if (corrupt_crc) crc ^= 0x00010000u;
  for (int i = 0; i < 4; ++i) body.push_back(static_cast<std::uint8_t>(crc >> (8 * i)));
  Bytes out{0};
  const Bytes c = cobs_reference(body);
  out.insert(out.end(), c.begin(), c.end());
  out.push_back(0);
  return out;
}

// The packet bytes of a message (gk_svc_serialize); empty on failure.
inline Bytes packet_of(const gk_svc_message &m) {
  Bytes out(GK_SVC_MAX_PACKET_BYTES);
  std::size_t n = 0;
  if (gk_svc_serialize(out.data(), out.size(), &n, &m) != GK_SVC_OK) return {};
  out.resize(n);
  return out;
}

}  // namespace gk::service_test
