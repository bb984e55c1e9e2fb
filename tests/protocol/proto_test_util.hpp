// SPDX-License-Identifier: Apache-2.0
// Helpers for the protocol tests: seeded random packets of every type and frame builders.
#pragma once

#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include "protocol/gk_protocol.h"

namespace gk::protocol_test {

inline constexpr gk_proto_packet_type kAllTypes[] = {
    GK_PROTO_PKT_DEVICE_INFO,
    GK_PROTO_PKT_RAW_SAMPLES,
    GK_PROTO_PKT_COMPACT_SAMPLES,
    GK_PROTO_PKT_ACK,
    GK_PROTO_PKT_NACK,
    GK_PROTO_PKT_TIME_SYNC_REPLY,
    GK_PROTO_PKT_CALIB_DATA,
    GK_PROTO_PKT_CMD_GET_INFO,
    GK_PROTO_PKT_CMD_START,
    GK_PROTO_PKT_CMD_STOP,
    GK_PROTO_PKT_CMD_SET_RATE,
    GK_PROTO_PKT_CMD_SET_MODE,
    GK_PROTO_PKT_CMD_TIME_SYNC,
    GK_PROTO_PKT_CMD_READ_CALIB,
    GK_PROTO_PKT_CMD_WRITE_CALIB,
    GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER,
    GK_PROTO_PKT_CMD_CALIB_CUE,
};

// A zero-filled packet of one type (every unused field and array entry 0).
inline gk_proto_packet zero_packet(gk_proto_packet_type type) {
  gk_proto_packet p;
  std::memset(&p, 0, sizeof p);
  p.version = GK_PROTO_VERSION_MAJOR;
  p.type = type;
  return p;
}

// Field-by-field equality of the members that `type` selects (padding and unused array
// entries do not take part).
inline bool same_packet(const gk_proto_packet &a, const gk_proto_packet &b) {
  if (a.type != b.type || a.version != b.version) return false;
  const auto eq3 = [](const std::int16_t *x, const std::int16_t *y, int n) {
    for (int i = 0; i < n; ++i)
      if (x[i] != y[i]) return false;
    return true;
  };
  switch (a.type) {
    case GK_PROTO_PKT_DEVICE_INFO: {
      const auto &x = a.body.device_info, &y = b.body.device_info;
      if (x.protocol_major != y.protocol_major || x.protocol_minor != y.protocol_minor ||
          x.token != y.token || x.firmware_major != y.firmware_major ||
          x.firmware_minor != y.firmware_minor || x.firmware_patch != y.firmware_patch ||
          x.hardware_id != y.hardware_id || std::strcmp(x.serial, y.serial) != 0 ||
          x.side != y.side || x.mode != y.mode || x.flags != y.flags ||
          x.unit_count != y.unit_count || x.sample_rate_hz != y.sample_rate_hz ||
          x.max_sample_rate_hz != y.max_sample_rate_hz || x.gyro_range_dps != y.gyro_range_dps ||
          x.accel_range_g != y.accel_range_g || x.mag_range_uT != y.mag_range_uT ||
          x.gyro_scale_ndps_per_lsb != y.gyro_scale_ndps_per_lsb ||
          x.accel_scale_ng_per_lsb != y.accel_scale_ng_per_lsb ||
          x.mag_scale_nuT_per_lsb != y.mag_scale_nuT_per_lsb ||
          x.calib_capacity_bytes != y.calib_capacity_bytes) {
        return false;
      }
      for (int u = 0; u < x.unit_count; ++u) {
        if (x.units[u].segment != y.units[u].segment || x.units[u].spi_bus != y.units[u].spi_bus ||
            x.units[u].chip_select != y.units[u].chip_select) {
          return false;
        }
      }
      if (!gk_proto_device_info_has_unit_state(&x)) return true;  // 1.0/1.1: no extension
      if (x.calib_problem.status != y.calib_problem.status ||
          x.calib_problem.unit != y.calib_problem.unit ||
          x.calib_problem.sensor != y.calib_problem.sensor ||
          x.calib_problem.offset != y.calib_problem.offset) {
        return false;
      }
      for (int u = 0; u < x.unit_count; ++u) {
        const gk_proto_unit_state &sx = x.unit_state[u], &sy = y.unit_state[u];
        if (std::memcmp(sx.mag_asa, sy.mag_asa, sizeof sx.mag_asa) != 0 || sx.flags != sy.flags ||
            sx.calib != sy.calib) {
          return false;
        }
      }
      return true;
    }
    case GK_PROTO_PKT_RAW_SAMPLES: {
      const auto &x = a.body.raw, &y = b.body.raw;
      if (x.seq != y.seq || x.t_us != y.t_us || x.flags != y.flags || x.unit_count != y.unit_count)
        return false;
      for (int u = 0; u < x.unit_count; ++u) {
        if (!eq3(x.units[u].accel_lsb, y.units[u].accel_lsb, 3) ||
            !eq3(x.units[u].gyro_lsb, y.units[u].gyro_lsb, 3) ||
            !eq3(x.units[u].mag_lsb, y.units[u].mag_lsb, 3) ||
            x.units[u].status != y.units[u].status)
          return false;
      }
      return true;
    }
    case GK_PROTO_PKT_COMPACT_SAMPLES: {
      const auto &x = a.body.compact, &y = b.body.compact;
      if (x.seq != y.seq || x.t_us != y.t_us || x.flags != y.flags || x.unit_count != y.unit_count)
        return false;
      for (int u = 0; u < x.unit_count; ++u) {
        if (!eq3(x.units[u].q_nav_from_imu_q14, y.units[u].q_nav_from_imu_q14, 4) ||
            x.units[u].status != y.units[u].status)
          return false;
      }
      return true;
    }
    case GK_PROTO_PKT_ACK:
      return a.body.ack.token == b.body.ack.token && a.body.ack.command == b.body.ack.command;
    case GK_PROTO_PKT_NACK:
      return a.body.nack.token == b.body.nack.token && a.body.nack.command == b.body.nack.command &&
             a.body.nack.reason == b.body.nack.reason;
    case GK_PROTO_PKT_TIME_SYNC_REPLY: {
      const auto &x = a.body.time_sync_reply, &y = b.body.time_sync_reply;
      return x.token == y.token && x.host_t_ns == y.host_t_ns &&
             x.device_rx_t_us == y.device_rx_t_us && x.device_tx_t_us == y.device_tx_t_us;
    }
    case GK_PROTO_PKT_CALIB_DATA: {
      const auto &x = a.body.calib_data, &y = b.body.calib_data;
      return x.token == y.token && x.offset == y.offset && x.total_length == y.total_length &&
             x.length == y.length && std::memcmp(x.data, y.data, x.length) == 0;
    }
    case GK_PROTO_PKT_CMD_GET_INFO:
    case GK_PROTO_PKT_CMD_START:
    case GK_PROTO_PKT_CMD_STOP:
      return a.body.cmd.token == b.body.cmd.token;
    case GK_PROTO_PKT_CMD_SET_RATE:
      return a.body.set_rate.token == b.body.set_rate.token &&
             a.body.set_rate.rate_hz == b.body.set_rate.rate_hz;
    case GK_PROTO_PKT_CMD_SET_MODE:
      return a.body.set_mode.token == b.body.set_mode.token &&
             a.body.set_mode.mode == b.body.set_mode.mode;
    case GK_PROTO_PKT_CMD_TIME_SYNC:
      return a.body.time_sync.token == b.body.time_sync.token &&
             a.body.time_sync.host_t_ns == b.body.time_sync.host_t_ns;
    case GK_PROTO_PKT_CMD_READ_CALIB:
      return a.body.read_calib.token == b.body.read_calib.token &&
             a.body.read_calib.offset == b.body.read_calib.offset &&
             a.body.read_calib.length == b.body.read_calib.length;
    case GK_PROTO_PKT_CMD_WRITE_CALIB: {
      const auto &x = a.body.write_calib, &y = b.body.write_calib;
      return x.token == y.token && x.offset == y.offset && x.total_length == y.total_length &&
             x.flags == y.flags && x.length == y.length &&
             std::memcmp(x.data, y.data, x.length) == 0;
    }
    case GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER:
      return a.body.reboot.token == b.body.reboot.token &&
             a.body.reboot.magic == b.body.reboot.magic;
    case GK_PROTO_PKT_CMD_CALIB_CUE:
      return a.body.calib_cue.token == b.body.calib_cue.token &&
             a.body.calib_cue.cue == b.body.calib_cue.cue;
    case GK_PROTO_PKT_UNKNOWN: {
      const auto &x = a.body.unknown, &y = b.body.unknown;
      return x.version == y.version && x.type == y.type && x.has_token == y.has_token &&
             x.token == y.token && x.payload_len == y.payload_len;
    }
    default:
      return false;
  }
}

class PacketGen {
 public:
  explicit PacketGen(std::uint32_t seed) : rng_(seed) {}

  template <typename T>
  T uniform(T lo, T hi) {
    return static_cast<T>(std::uniform_int_distribution<std::int64_t>(lo, hi)(rng_));
  }
  std::uint8_t u8() { return uniform<std::uint8_t>(0, 255); }
  std::uint16_t u16() { return uniform<std::uint16_t>(0, 65535); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(rng_()); }
  std::uint64_t u64() { return (static_cast<std::uint64_t>(u32()) << 32) | u32(); }
  std::int16_t s16() { return uniform<std::int16_t>(-32768, 32767); }
  // Sensor-like values: mostly small (many 0x00/0xFF bytes, the hard case for COBS), sometimes
  // anything, sometimes the extremes.
  std::int16_t sensor16() {
    switch (uniform<int>(0, 5)) {
      case 0:
        return s16();
      case 1:
        return uniform<int>(0, 1) ? std::int16_t{32767} : std::int16_t{-32768};
      default:
        return uniform<std::int16_t>(-300, 300);
    }
  }

  gk_proto_packet random(gk_proto_packet_type type) {
    gk_proto_packet p = zero_packet(type);
    switch (type) {
      case GK_PROTO_PKT_DEVICE_INFO: {
        auto &d = p.body.device_info;
        d.protocol_major = u8();
        d.protocol_minor = u8();
        d.token = u16();
        d.firmware_major = u8();
        d.firmware_minor = u8();
        d.firmware_patch = u16();
        d.hardware_id = u32();
        const int serial_len = uniform<int>(0, GK_PROTO_SERIAL_MAX);
        for (int i = 0; i < serial_len; ++i) d.serial[i] = static_cast<char>(uniform<int>(32, 126));
        d.side = uniform<std::uint8_t>(0, 1);
        d.mode = u8();
        d.flags = u8();
        d.unit_count = uniform<std::uint8_t>(0, GK_PROTO_MAX_UNITS);
        d.sample_rate_hz = u16();
        d.max_sample_rate_hz = u16();
        d.gyro_range_dps = u16();
        d.accel_range_g = u16();
        d.mag_range_uT = u16();
        d.gyro_scale_ndps_per_lsb = u32();
        d.accel_scale_ng_per_lsb = u32();
        d.mag_scale_nuT_per_lsb = u32();
        d.calib_capacity_bytes = u32();
        for (int u = 0; u < d.unit_count; ++u) {
          d.units[u].segment = uniform<std::uint8_t>(0, GK_PROTO_SEGMENT_COUNT - 1);
          d.units[u].spi_bus = u8();
          d.units[u].chip_select = u8();
        }
        // The 1.2 extension (written when protocol_minor >= 2): any status, a valid unit.
        d.calib_problem.status = u8();
        d.calib_problem.unit = uniform<int>(0, 3) == 0
                                   ? std::uint8_t{GK_PROTO_CALIB_PROBLEM_NO_UNIT}
                                   : uniform<std::uint8_t>(0, GK_PROTO_SEGMENT_COUNT - 1);
        d.calib_problem.sensor = u8();
        d.calib_problem.offset = u32();
        for (int u = 0; u < d.unit_count; ++u) {
          for (std::uint8_t &a : d.unit_state[u].mag_asa) a = u8();
          d.unit_state[u].flags = u8();
          d.unit_state[u].calib = u8();
        }
        break;
      }
      case GK_PROTO_PKT_RAW_SAMPLES:
        p.body.raw = random_raw(uniform<int>(0, 18));
        break;
      case GK_PROTO_PKT_COMPACT_SAMPLES: {
        auto &c = p.body.compact;
        c.seq = u32();
        c.t_us = u64();
        c.flags = u8();
        c.unit_count = uniform<std::uint8_t>(0, GK_PROTO_MAX_UNITS);
        for (int u = 0; u < c.unit_count; ++u) {
          for (auto &q : c.units[u].q_nav_from_imu_q14) q = sensor16();
          c.units[u].status = u8();
        }
        break;
      }
      case GK_PROTO_PKT_ACK:
        p.body.ack.token = u16();
        p.body.ack.command = u8();
        break;
      case GK_PROTO_PKT_NACK:
        p.body.nack.token = u16();
        p.body.nack.command = u8();
        p.body.nack.reason = u8();
        break;
      case GK_PROTO_PKT_TIME_SYNC_REPLY:
        p.body.time_sync_reply.token = u16();
        p.body.time_sync_reply.host_t_ns = static_cast<std::int64_t>(u64());
        p.body.time_sync_reply.device_rx_t_us = u64();
        p.body.time_sync_reply.device_tx_t_us = u64();
        break;
      case GK_PROTO_PKT_CALIB_DATA: {
        auto &c = p.body.calib_data;
        c.token = u16();
        c.offset = u32();
        c.total_length = u32();
        c.length = uniform<std::uint16_t>(0, GK_PROTO_CALIB_CHUNK_MAX);
        for (int i = 0; i < c.length; ++i) c.data[i] = u8();
        break;
      }
      case GK_PROTO_PKT_CMD_GET_INFO:
      case GK_PROTO_PKT_CMD_START:
      case GK_PROTO_PKT_CMD_STOP:
        p.body.cmd.token = u16();
        break;
      case GK_PROTO_PKT_CMD_SET_RATE:
        p.body.set_rate.token = u16();
        p.body.set_rate.rate_hz = u16();
        break;
      case GK_PROTO_PKT_CMD_SET_MODE:
        p.body.set_mode.token = u16();
        p.body.set_mode.mode = u8();
        break;
      case GK_PROTO_PKT_CMD_TIME_SYNC:
        p.body.time_sync.token = u16();
        p.body.time_sync.host_t_ns = static_cast<std::int64_t>(u64());
        break;
      case GK_PROTO_PKT_CMD_READ_CALIB:
        p.body.read_calib.token = u16();
        p.body.read_calib.offset = u32();
        p.body.read_calib.length = u16();
        break;
      case GK_PROTO_PKT_CMD_WRITE_CALIB: {
        auto &w = p.body.write_calib;
        w.token = u16();
        w.offset = u32();
        w.total_length = u32();
        w.flags = u8();
        w.length = uniform<std::uint16_t>(0, GK_PROTO_CALIB_CHUNK_MAX);
        for (int i = 0; i < w.length; ++i) w.data[i] = u8();
        break;
      }
      case GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER:
        p.body.reboot.token = u16();
        p.body.reboot.magic = u32();
        break;
      case GK_PROTO_PKT_CMD_CALIB_CUE:
        p.body.calib_cue.token = u16();
        p.body.calib_cue.cue = u8();  // the codec moves any byte; the device checks the value
        break;
      default:
        break;
    }
    return p;
  }

  gk_proto_raw_samples random_raw(int unit_count) {
    gk_proto_raw_samples s;
    std::memset(&s, 0, sizeof s);
    s.seq = u32();
    s.t_us = u64();
    s.flags = u8();
    s.unit_count = static_cast<std::uint8_t>(unit_count);
    for (int u = 0; u < unit_count; ++u) {
      for (auto &v : s.units[u].accel_lsb) v = sensor16();
      for (auto &v : s.units[u].gyro_lsb) v = sensor16();
      for (auto &v : s.units[u].mag_lsb) v = sensor16();
      s.units[u].status = u8();
    }
    return s;
  }

  std::mt19937 &rng() { return rng_; }

 private:
  std::mt19937 rng_;
};

// The wire bytes of one packet; fails the calling test through the returned empty vector.
inline std::vector<std::uint8_t> encode(const gk_proto_packet &p) {
  std::vector<std::uint8_t> out(GK_PROTO_MAX_FRAME_BYTES);
  std::size_t n = 0;
  if (gk_proto_encode(out.data(), out.size(), &n, &p) != GK_PROTO_OK) return {};
  out.resize(n);
  return out;
}

// Frames arbitrary packet bytes (for unknown types, foreign versions, short payloads).
inline std::vector<std::uint8_t> frame_bytes(const std::vector<std::uint8_t> &packet) {
  std::vector<std::uint8_t> out(GK_PROTO_MAX_FRAME_BYTES);
  std::size_t n = 0;
  if (gk_proto_frame(out.data(), out.size(), &n, packet.data(), packet.size()) != GK_PROTO_OK) {
    return {};
  }
  out.resize(n);
  return out;
}

// A decoder plus the packets it delivered.
struct Collector {
  gk_proto_decoder decoder;
  std::vector<gk_proto_packet> packets;

  Collector() { gk_proto_decoder_init(&decoder); }

  void feed(const std::vector<std::uint8_t> &bytes) { feed(bytes.data(), bytes.size()); }
  void feed(const std::uint8_t *bytes, std::size_t len) {
    gk_proto_packet p;
    while (gk_proto_decoder_next(&decoder, &bytes, &len, &p)) packets.push_back(p);
  }
  const gk_proto_decoder_stats &stats() const { return decoder.stats; }
};

inline void append(std::vector<std::uint8_t> &to, const std::vector<std::uint8_t> &from) {
  to.insert(to.end(), from.begin(), from.end());
}

}  // namespace gk::protocol_test
