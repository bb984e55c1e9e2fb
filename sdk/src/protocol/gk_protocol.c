/* SPDX-License-Identifier: Apache-2.0 */
/* The wire protocol's packet codec and framing (docs/protocol.md). Every field is written and
 * read byte by byte in little-endian order; the structs of gk_protocol.h are never cast over
 * buffers, so the layout does not depend on the compiler's padding or the host's byte order. */
#include "protocol/gk_protocol.h"

#include <string.h>

#include "protocol/gk_protocol_internal.h"

/* ---- names ---------------------------------------------------------------------------------- */

const char *gk_proto_result_string(gk_proto_result result) {
  switch (result) {
    case GK_PROTO_OK:
      return "GK_PROTO_OK";
    case GK_PROTO_ERR_INVALID_ARGUMENT:
      return "GK_PROTO_ERR_INVALID_ARGUMENT";
    case GK_PROTO_ERR_BUFFER_TOO_SMALL:
      return "GK_PROTO_ERR_BUFFER_TOO_SMALL";
    case GK_PROTO_ERR_INVALID_PACKET:
      return "GK_PROTO_ERR_INVALID_PACKET";
    case GK_PROTO_ERR_UNKNOWN_TYPE:
      return "GK_PROTO_ERR_UNKNOWN_TYPE";
    case GK_PROTO_ERR_TRUNCATED:
      return "GK_PROTO_ERR_TRUNCATED";
    case GK_PROTO_ERR_VERSION:
      return "GK_PROTO_ERR_VERSION";
    case GK_PROTO_ERR_CRC:
      return "GK_PROTO_ERR_CRC";
    case GK_PROTO_ERR_COBS:
      return "GK_PROTO_ERR_COBS";
    case GK_PROTO_ERR_OVERSIZE:
      return "GK_PROTO_ERR_OVERSIZE";
    case GK_PROTO_RESULT_MAX_ENUM:
      break;
  }
  return "GK_PROTO_ERR_UNRECOGNIZED";
}

const char *gk_proto_packet_type_string(uint32_t type) {
  switch (type) {
    case GK_PROTO_PKT_DEVICE_INFO:
      return "DEVICE_INFO";
    case GK_PROTO_PKT_RAW_SAMPLES:
      return "RAW_SAMPLES";
    case GK_PROTO_PKT_COMPACT_SAMPLES:
      return "COMPACT_SAMPLES";
    case GK_PROTO_PKT_ACK:
      return "ACK";
    case GK_PROTO_PKT_NACK:
      return "NACK";
    case GK_PROTO_PKT_TIME_SYNC_REPLY:
      return "TIME_SYNC_REPLY";
    case GK_PROTO_PKT_CALIB_DATA:
      return "CALIB_DATA";
    case GK_PROTO_PKT_CMD_GET_INFO:
      return "CMD_GET_INFO";
    case GK_PROTO_PKT_CMD_START:
      return "CMD_START";
    case GK_PROTO_PKT_CMD_STOP:
      return "CMD_STOP";
    case GK_PROTO_PKT_CMD_SET_RATE:
      return "CMD_SET_RATE";
    case GK_PROTO_PKT_CMD_SET_MODE:
      return "CMD_SET_MODE";
    case GK_PROTO_PKT_CMD_TIME_SYNC:
      return "CMD_TIME_SYNC";
    case GK_PROTO_PKT_CMD_READ_CALIB:
      return "CMD_READ_CALIB";
    case GK_PROTO_PKT_CMD_WRITE_CALIB:
      return "CMD_WRITE_CALIB";
    case GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER:
      return "CMD_REBOOT_BOOTLOADER";
    case GK_PROTO_PKT_CMD_CALIB_CUE:
      return "CMD_CALIB_CUE";
    default:
      break;
  }
  return "UNKNOWN";
}

/* ---- little-endian writers and readers ------------------------------------------------------ */

static uint8_t *put8(uint8_t *p, uint32_t v) {
  p[0] = (uint8_t)(v & 0xFFu);
  return p + 1;
}
static uint8_t *put16(uint8_t *p, uint32_t v) {
  p[0] = (uint8_t)(v & 0xFFu);
  p[1] = (uint8_t)((v >> 8) & 0xFFu);
  return p + 2;
}
static uint8_t *put32(uint8_t *p, uint32_t v) {
  p[0] = (uint8_t)(v & 0xFFu);
  p[1] = (uint8_t)((v >> 8) & 0xFFu);
  p[2] = (uint8_t)((v >> 16) & 0xFFu);
  p[3] = (uint8_t)(v >> 24);
  return p + 4;
}
static uint8_t *put64(uint8_t *p, uint64_t v) {
  p = put32(p, (uint32_t)(v & 0xFFFFFFFFu));
  return put32(p, (uint32_t)(v >> 32));
}
/* Two's complement bit pattern of a signed value, without implementation-defined conversions. */
static uint32_t bits16(int16_t v) { return (uint32_t)((int32_t)v + 65536) & 0xFFFFu; }
static uint64_t bits64(int64_t v) {
  return v >= 0 ? (uint64_t)v : (uint64_t)(-(v + 1)) ^ UINT64_C(0xFFFFFFFFFFFFFFFF);
}

static uint32_t get8(const uint8_t *p) { return p[0]; }
static uint32_t get16(const uint8_t *p) { return (uint32_t)p[0] | ((uint32_t)p[1] << 8); }
static uint32_t get32(const uint8_t *p) {
  return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
static uint64_t get64(const uint8_t *p) {
  return (uint64_t)get32(p) | ((uint64_t)get32(p + 4) << 32);
}
static int16_t get_s16(const uint8_t *p) {
  uint32_t v = get16(p);
  return v < 0x8000u ? (int16_t)v : (int16_t)((int32_t)v - 65536);
}
static int64_t get_s64(const uint8_t *p) {
  uint64_t v = get64(p);
  if (v < UINT64_C(0x8000000000000000)) return (int64_t)v;
  return -(int64_t)(v ^ UINT64_C(0xFFFFFFFFFFFFFFFF)) - 1;
}

/* ---- COBS ----------------------------------------------------------------------------------- */

gk_proto_result gk_proto_cobs_encode(uint8_t *out, size_t capacity, size_t *out_len,
                                     const uint8_t *in, size_t in_len) {
  size_t o = 1, code_at = 0, i;
  uint32_t code = 1;
  if (out == NULL || out_len == NULL || (in == NULL && in_len > 0)) {
    return GK_PROTO_ERR_INVALID_ARGUMENT;
  }
  if (capacity < in_len + (in_len + 253u) / 254u || capacity == 0) {
    return GK_PROTO_ERR_BUFFER_TOO_SMALL;
  }
  /* Canonical COBS (Cheshire & Baker): a block of 254 data bytes (code 0xFF) carries no implied
   * zero, and no empty block is added when the input ends right after one. */
  for (i = 0; i < in_len; ++i) {
    uint8_t b = in[i];
    if (b != 0) {
      out[o++] = b;
      ++code;
      if (code == 0xFFu && i + 1 < in_len) {
        out[code_at] = (uint8_t)code;
        code_at = o++;
        code = 1;
      }
    } else {
      out[code_at] = (uint8_t)code;
      code_at = o++;
      code = 1;
    }
  }
  out[code_at] = (uint8_t)code;
  *out_len = o;
  return GK_PROTO_OK;
}

gk_proto_result gk_proto_cobs_decode_unchecked(uint8_t *out, size_t capacity, size_t *out_len,
                                               const uint8_t *in, size_t in_len) {
  size_t i = 0, o = 0;
  const int separate = out != in;
  while (i < in_len) {
    size_t code = in[i++];
    size_t count;
    if (code == 0) return GK_PROTO_ERR_COBS;
    count = code - 1;
    if (count > in_len - i) return GK_PROTO_ERR_COBS;
    if (count > capacity - o) return GK_PROTO_ERR_BUFFER_TOO_SMALL;
    /* memmove: in-place decoding is allowed and the output never runs ahead of the input.
     * Sensor data has many zero bytes, so blocks are short (3-4 bytes on average): when both
     * buffers have room, a fixed 16-byte move (inlined, no library call) is much cheaper than a
     * variable-length one; the bytes it writes past the block are overwritten later or unused.
     * Not in place: there those bytes would be input not read yet. */
    if (separate && count <= 16 && in_len - i >= 16 && capacity - o >= 16) {
      memmove(out + o, in + i, 16);
    } else {
      memmove(out + o, in + i, count);
    }
    i += count;
    o += count;
    if (code != 0xFFu && i < in_len) {
      if (o >= capacity) return GK_PROTO_ERR_BUFFER_TOO_SMALL;
      out[o++] = 0;
    }
  }
  *out_len = o;
  return GK_PROTO_OK;
}

gk_proto_result gk_proto_cobs_decode(uint8_t *out, size_t capacity, size_t *out_len,
                                     const uint8_t *in, size_t in_len) {
  if (out == NULL || out_len == NULL || (in == NULL && in_len > 0)) {
    return GK_PROTO_ERR_INVALID_ARGUMENT;
  }
  if (in_len > 0 && memchr(in, 0, in_len) != NULL) return GK_PROTO_ERR_COBS;
  return gk_proto_cobs_decode_unchecked(out, capacity, out_len, in, in_len);
}

/* ---- validation ----------------------------------------------------------------------------- */

/* Serial numbers are printable ASCII up to the first NUL; returns the length or -1. */
static int serial_length(const char *s) {
  int n = 0;
  while (n <= GK_PROTO_SERIAL_MAX && s[n] != '\0') {
    unsigned char c = (unsigned char)s[n];
    if (c < 0x20u || c > 0x7Eu) return -1;
    ++n;
  }
  return n <= GK_PROTO_SERIAL_MAX ? n : -1;
}

/* The 1.2 refusal reason: with a status, the unit is a record (0..17) or none. Without one the
 * other fields mean nothing (sent as the sender has them, usually 0) and are not checked. */
static int calib_problem_valid(const gk_proto_calib_problem *c) {
  return c->status == 0 || c->unit < GK_PROTO_SEGMENT_COUNT ||
         c->unit == GK_PROTO_CALIB_PROBLEM_NO_UNIT;
}

/* Payload bytes of @p packet, or 0 with *err set when a field is out of range. */
static size_t payload_size(const gk_proto_packet *packet, gk_proto_result *err) {
  *err = GK_PROTO_OK;
  switch (packet->type) {
    case GK_PROTO_PKT_DEVICE_INFO: {
      const gk_proto_device_info *d = &packet->body.device_info;
      unsigned u;
      if (d->unit_count > GK_PROTO_MAX_UNITS || d->side > GK_PROTO_SIDE_RIGHT ||
          serial_length(d->serial) < 0) {
        break;
      }
      for (u = 0; u < d->unit_count; ++u) {
        if (d->units[u].segment >= GK_PROTO_SEGMENT_COUNT) {
          *err = GK_PROTO_ERR_INVALID_PACKET;
          return 0;
        }
      }
      if (!gk_proto_device_info_has_unit_state(d)) {
        return GK_PROTO_DEVICE_INFO_PAYLOAD_BYTES_V1_1(d->unit_count);
      }
      if (!calib_problem_valid(&d->calib_problem)) break;
      return GK_PROTO_DEVICE_INFO_PAYLOAD_BYTES_V1_2(d->unit_count);
    }
    case GK_PROTO_PKT_RAW_SAMPLES:
      if (packet->body.raw.unit_count > GK_PROTO_MAX_UNITS) break;
      return GK_PROTO_SAMPLE_HEADER_BYTES +
             (size_t)GK_PROTO_RAW_UNIT_BYTES * packet->body.raw.unit_count;
    case GK_PROTO_PKT_COMPACT_SAMPLES:
      if (packet->body.compact.unit_count > GK_PROTO_MAX_UNITS) break;
      return GK_PROTO_SAMPLE_HEADER_BYTES +
             (size_t)GK_PROTO_COMPACT_UNIT_BYTES * packet->body.compact.unit_count;
    case GK_PROTO_PKT_ACK:
      return 3;
    case GK_PROTO_PKT_NACK:
      return 4;
    case GK_PROTO_PKT_TIME_SYNC_REPLY:
      return 26;
    case GK_PROTO_PKT_CALIB_DATA:
      if (packet->body.calib_data.length > GK_PROTO_CALIB_CHUNK_MAX) break;
      return 12u + packet->body.calib_data.length;
    case GK_PROTO_PKT_CMD_GET_INFO:
    case GK_PROTO_PKT_CMD_START:
    case GK_PROTO_PKT_CMD_STOP:
      return 2;
    case GK_PROTO_PKT_CMD_SET_RATE:
      return 4;
    case GK_PROTO_PKT_CMD_SET_MODE:
      return 3;
    case GK_PROTO_PKT_CMD_TIME_SYNC:
      return 10;
    case GK_PROTO_PKT_CMD_READ_CALIB:
      return 8;
    case GK_PROTO_PKT_CMD_WRITE_CALIB:
      if (packet->body.write_calib.length > GK_PROTO_CALIB_CHUNK_MAX) break;
      return 13u + packet->body.write_calib.length;
    case GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER:
      return 6;
    case GK_PROTO_PKT_CMD_CALIB_CUE:
      return 3;
    default:
      *err = GK_PROTO_ERR_UNKNOWN_TYPE;
      return 0;
  }
  *err = GK_PROTO_ERR_INVALID_PACKET;
  return 0;
}

/* ---- serialize ------------------------------------------------------------------------------ */

static uint8_t *write_sample_header(uint8_t *p, uint32_t seq, uint64_t t_us, uint8_t flags,
                                    uint8_t unit_count) {
  p = put32(p, seq);
  p = put64(p, t_us);
  p = put8(p, flags);
  return put8(p, unit_count);
}

static void write_raw(uint8_t *p, const gk_proto_raw_samples *s) {
  unsigned u, a;
  p = write_sample_header(p, s->seq, s->t_us, s->flags, s->unit_count);
  for (u = 0; u < s->unit_count; ++u) {
    const gk_proto_raw_unit *unit = &s->units[u];
    for (a = 0; a < 3; ++a) p = put16(p, bits16(unit->accel_lsb[a]));
    for (a = 0; a < 3; ++a) p = put16(p, bits16(unit->gyro_lsb[a]));
    for (a = 0; a < 3; ++a) p = put16(p, bits16(unit->mag_lsb[a]));
    p = put8(p, unit->status);
  }
}

static void write_compact(uint8_t *p, const gk_proto_compact_samples *s) {
  unsigned u, a;
  p = write_sample_header(p, s->seq, s->t_us, s->flags, s->unit_count);
  for (u = 0; u < s->unit_count; ++u) {
    for (a = 0; a < 4; ++a) p = put16(p, bits16(s->units[u].q_nav_from_imu_q14[a]));
    p = put8(p, s->units[u].status);
  }
}

static void write_device_info(uint8_t *p, const gk_proto_device_info *d) {
  unsigned u;
  int i, n = serial_length(d->serial);
  p = put8(p, d->protocol_major);
  p = put8(p, d->protocol_minor);
  p = put16(p, d->token);
  p = put8(p, d->firmware_major);
  p = put8(p, d->firmware_minor);
  p = put16(p, d->firmware_patch);
  p = put32(p, d->hardware_id);
  for (i = 0; i < GK_PROTO_SERIAL_MAX; ++i) p = put8(p, i < n ? (uint8_t)d->serial[i] : 0u);
  p = put8(p, d->side);
  p = put8(p, d->mode);
  p = put8(p, d->flags);
  p = put8(p, d->unit_count);
  p = put16(p, d->sample_rate_hz);
  p = put16(p, d->max_sample_rate_hz);
  p = put16(p, d->gyro_range_dps);
  p = put16(p, d->accel_range_g);
  p = put16(p, d->mag_range_uT);
  p = put32(p, d->gyro_scale_ndps_per_lsb);
  p = put32(p, d->accel_scale_ng_per_lsb);
  p = put32(p, d->mag_scale_nuT_per_lsb);
  p = put32(p, d->calib_capacity_bytes);
  for (u = 0; u < d->unit_count; ++u) {
    p = put8(p, d->units[u].segment);
    p = put8(p, d->units[u].spi_bus);
    p = put8(p, d->units[u].chip_select);
  }
  if (!gk_proto_device_info_has_unit_state(d)) return; /* a 1.0/1.1 packet ends here */
  p = put8(p, d->calib_problem.status);
  p = put8(p, d->calib_problem.unit);
  p = put8(p, d->calib_problem.sensor);
  p = put32(p, d->calib_problem.offset);
  for (u = 0; u < d->unit_count; ++u) {
    const gk_proto_unit_state *st = &d->unit_state[u];
    p = put8(p, st->mag_asa[0]);
    p = put8(p, st->mag_asa[1]);
    p = put8(p, st->mag_asa[2]);
    p = put8(p, st->flags);
    p = put8(p, st->calib);
  }
}

static void write_payload(uint8_t *p, const gk_proto_packet *packet) {
  const gk_proto_packet *k = packet;
  switch (k->type) {
    case GK_PROTO_PKT_DEVICE_INFO:
      write_device_info(p, &k->body.device_info);
      break;
    case GK_PROTO_PKT_RAW_SAMPLES:
      write_raw(p, &k->body.raw);
      break;
    case GK_PROTO_PKT_COMPACT_SAMPLES:
      write_compact(p, &k->body.compact);
      break;
    case GK_PROTO_PKT_ACK:
      p = put16(p, k->body.ack.token);
      put8(p, k->body.ack.command);
      break;
    case GK_PROTO_PKT_NACK:
      p = put16(p, k->body.nack.token);
      p = put8(p, k->body.nack.command);
      put8(p, k->body.nack.reason);
      break;
    case GK_PROTO_PKT_TIME_SYNC_REPLY:
      p = put16(p, k->body.time_sync_reply.token);
      p = put64(p, bits64(k->body.time_sync_reply.host_t_ns));
      p = put64(p, k->body.time_sync_reply.device_rx_t_us);
      put64(p, k->body.time_sync_reply.device_tx_t_us);
      break;
    case GK_PROTO_PKT_CALIB_DATA:
      p = put16(p, k->body.calib_data.token);
      p = put32(p, k->body.calib_data.offset);
      p = put32(p, k->body.calib_data.total_length);
      p = put16(p, k->body.calib_data.length);
      memcpy(p, k->body.calib_data.data, k->body.calib_data.length);
      break;
    case GK_PROTO_PKT_CMD_GET_INFO:
    case GK_PROTO_PKT_CMD_START:
    case GK_PROTO_PKT_CMD_STOP:
      put16(p, k->body.cmd.token);
      break;
    case GK_PROTO_PKT_CMD_SET_RATE:
      p = put16(p, k->body.set_rate.token);
      put16(p, k->body.set_rate.rate_hz);
      break;
    case GK_PROTO_PKT_CMD_SET_MODE:
      p = put16(p, k->body.set_mode.token);
      put8(p, k->body.set_mode.mode);
      break;
    case GK_PROTO_PKT_CMD_TIME_SYNC:
      p = put16(p, k->body.time_sync.token);
      put64(p, bits64(k->body.time_sync.host_t_ns));
      break;
    case GK_PROTO_PKT_CMD_READ_CALIB:
      p = put16(p, k->body.read_calib.token);
      p = put32(p, k->body.read_calib.offset);
      put16(p, k->body.read_calib.length);
      break;
    case GK_PROTO_PKT_CMD_WRITE_CALIB:
      p = put16(p, k->body.write_calib.token);
      p = put32(p, k->body.write_calib.offset);
      p = put32(p, k->body.write_calib.total_length);
      p = put8(p, k->body.write_calib.flags);
      p = put16(p, k->body.write_calib.length);
      memcpy(p, k->body.write_calib.data, k->body.write_calib.length);
      break;
    case GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER:
      p = put16(p, k->body.reboot.token);
      put32(p, k->body.reboot.magic);
      break;
    case GK_PROTO_PKT_CMD_CALIB_CUE:
      p = put16(p, k->body.calib_cue.token);
      put8(p, k->body.calib_cue.cue);
      break;
    default:
      break; /* payload_size() refused every other type */
  }
}

gk_proto_result gk_proto_serialize(uint8_t *out, size_t capacity, size_t *out_len,
                                   const gk_proto_packet *packet) {
  gk_proto_result err;
  size_t n;
  if (out == NULL || out_len == NULL || packet == NULL) return GK_PROTO_ERR_INVALID_ARGUMENT;
  n = payload_size(packet, &err);
  if (err != GK_PROTO_OK) return err;
  if (capacity < GK_PROTO_PACKET_HEADER_BYTES + n) return GK_PROTO_ERR_BUFFER_TOO_SMALL;
  out[0] = GK_PROTO_VERSION_MAJOR;
  out[1] = (uint8_t)packet->type;
  write_payload(out + GK_PROTO_PACKET_HEADER_BYTES, packet);
  *out_len = GK_PROTO_PACKET_HEADER_BYTES + n;
  return GK_PROTO_OK;
}

/* ---- parse ---------------------------------------------------------------------------------- */

static gk_proto_result parse_device_info(gk_proto_device_info *d, const uint8_t *p, size_t n) {
  int i;
  unsigned u;
  if (n < GK_PROTO_DEVICE_INFO_FIXED_BYTES) return GK_PROTO_ERR_TRUNCATED;
  d->protocol_major = (uint8_t)get8(p + 0);
  d->protocol_minor = (uint8_t)get8(p + 1);
  d->token = (uint16_t)get16(p + 2);
  d->firmware_major = (uint8_t)get8(p + 4);
  d->firmware_minor = (uint8_t)get8(p + 5);
  d->firmware_patch = (uint16_t)get16(p + 6);
  d->hardware_id = get32(p + 8);
  /* Printable ASCII up to the first NUL, then only NULs. */
  for (i = 0; i < GK_PROTO_SERIAL_MAX && p[12 + i] != 0; ++i) {
    if (p[12 + i] < 0x20u || p[12 + i] > 0x7Eu) return GK_PROTO_ERR_INVALID_PACKET;
    d->serial[i] = (char)p[12 + i];
  }
  memset(d->serial + i, 0, (size_t)(GK_PROTO_SERIAL_MAX + 1 - i));
  for (; i < GK_PROTO_SERIAL_MAX; ++i) {
    if (p[12 + i] != 0) return GK_PROTO_ERR_INVALID_PACKET;
  }
  d->side = (uint8_t)get8(p + 36);
  d->mode = (uint8_t)get8(p + 37);
  d->flags = (uint8_t)get8(p + 38);
  d->unit_count = (uint8_t)get8(p + 39);
  d->sample_rate_hz = (uint16_t)get16(p + 40);
  d->max_sample_rate_hz = (uint16_t)get16(p + 42);
  d->gyro_range_dps = (uint16_t)get16(p + 44);
  d->accel_range_g = (uint16_t)get16(p + 46);
  d->mag_range_uT = (uint16_t)get16(p + 48);
  d->gyro_scale_ndps_per_lsb = get32(p + 50);
  d->accel_scale_ng_per_lsb = get32(p + 54);
  d->mag_scale_nuT_per_lsb = get32(p + 58);
  d->calib_capacity_bytes = get32(p + 62);
  if (d->side > GK_PROTO_SIDE_RIGHT || d->unit_count > GK_PROTO_MAX_UNITS) {
    return GK_PROTO_ERR_INVALID_PACKET;
  }
  if (n < GK_PROTO_DEVICE_INFO_FIXED_BYTES + 3u * d->unit_count) return GK_PROTO_ERR_TRUNCATED;
  p += GK_PROTO_DEVICE_INFO_FIXED_BYTES;
  for (u = 0; u < d->unit_count; ++u, p += 3) {
    d->units[u].segment = p[0];
    d->units[u].spi_bus = p[1];
    d->units[u].chip_select = p[2];
    if (p[0] >= GK_PROTO_SEGMENT_COUNT) return GK_PROTO_ERR_INVALID_PACKET;
  }
  /* The 1.2 extension: required whole when the device says it speaks 1.2 or later (a shorter
   * packet lost its end), absent before; bytes after it are a later minor's and ignored. */
  memset(&d->calib_problem, 0, sizeof d->calib_problem);
  memset(d->unit_state, 0, sizeof d->unit_state);
  if (!gk_proto_device_info_has_unit_state(d)) return GK_PROTO_OK;
  if (n < GK_PROTO_DEVICE_INFO_PAYLOAD_BYTES_V1_2(d->unit_count)) return GK_PROTO_ERR_TRUNCATED;
  d->calib_problem.status = p[0];
  d->calib_problem.unit = p[1];
  d->calib_problem.sensor = p[2];
  d->calib_problem.offset = get32(p + 3);
  if (!calib_problem_valid(&d->calib_problem)) return GK_PROTO_ERR_INVALID_PACKET;
  p += GK_PROTO_DEVICE_INFO_EXT_FIXED_BYTES;
  for (u = 0; u < d->unit_count; ++u, p += GK_PROTO_DEVICE_INFO_EXT_UNIT_BYTES) {
    gk_proto_unit_state *st = &d->unit_state[u];
    st->mag_asa[0] = p[0];
    st->mag_asa[1] = p[1];
    st->mag_asa[2] = p[2];
    st->flags = p[3];
    st->calib = p[4];
  }
  return GK_PROTO_OK;
}

/* Reads the common sample header; returns the unit count or -1 when invalid. */
static int parse_sample_header(uint32_t *seq, uint64_t *t_us, uint8_t *flags, const uint8_t *p,
                               size_t n, size_t unit_bytes) {
  uint32_t count;
  if (n < GK_PROTO_SAMPLE_HEADER_BYTES) return -1;
  count = get8(p + 13);
  if (count > GK_PROTO_MAX_UNITS) return -2;
  if (n < GK_PROTO_SAMPLE_HEADER_BYTES + unit_bytes * count) return -1;
  *seq = get32(p);
  *t_us = get64(p + 4);
  *flags = (uint8_t)get8(p + 12);
  return (int)count;
}

static gk_proto_result parse_raw(gk_proto_raw_samples *s, const uint8_t *p, size_t n) {
  int count = parse_sample_header(&s->seq, &s->t_us, &s->flags, p, n, GK_PROTO_RAW_UNIT_BYTES);
  int u;
  if (count < 0) return count == -1 ? GK_PROTO_ERR_TRUNCATED : GK_PROTO_ERR_INVALID_PACKET;
  s->unit_count = (uint8_t)count;
  p += GK_PROTO_SAMPLE_HEADER_BYTES;
  for (u = 0; u < count; ++u, p += GK_PROTO_RAW_UNIT_BYTES) {
    gk_proto_raw_unit *unit = &s->units[u];
    unit->accel_lsb[0] = get_s16(p + 0);
    unit->accel_lsb[1] = get_s16(p + 2);
    unit->accel_lsb[2] = get_s16(p + 4);
    unit->gyro_lsb[0] = get_s16(p + 6);
    unit->gyro_lsb[1] = get_s16(p + 8);
    unit->gyro_lsb[2] = get_s16(p + 10);
    unit->mag_lsb[0] = get_s16(p + 12);
    unit->mag_lsb[1] = get_s16(p + 14);
    unit->mag_lsb[2] = get_s16(p + 16);
    unit->status = p[18];
  }
  return GK_PROTO_OK;
}

static gk_proto_result parse_compact(gk_proto_compact_samples *s, const uint8_t *p, size_t n) {
  int count = parse_sample_header(&s->seq, &s->t_us, &s->flags, p, n, GK_PROTO_COMPACT_UNIT_BYTES);
  int u, a;
  if (count < 0) return count == -1 ? GK_PROTO_ERR_TRUNCATED : GK_PROTO_ERR_INVALID_PACKET;
  s->unit_count = (uint8_t)count;
  p += GK_PROTO_SAMPLE_HEADER_BYTES;
  for (u = 0; u < count; ++u, p += GK_PROTO_COMPACT_UNIT_BYTES) {
    for (a = 0; a < 4; ++a) s->units[u].q_nav_from_imu_q14[a] = get_s16(p + 2 * a);
    s->units[u].status = p[8];
  }
  return GK_PROTO_OK;
}

/* Fixed payload sizes of the short packets; 0 for variable or unknown types. */
static size_t fixed_payload_size(uint32_t type) {
  switch (type) {
    case GK_PROTO_PKT_ACK:
      return 3;
    case GK_PROTO_PKT_NACK:
      return 4;
    case GK_PROTO_PKT_TIME_SYNC_REPLY:
      return 26;
    case GK_PROTO_PKT_CALIB_DATA:
      return 12;
    case GK_PROTO_PKT_CMD_GET_INFO:
    case GK_PROTO_PKT_CMD_START:
    case GK_PROTO_PKT_CMD_STOP:
      return 2;
    case GK_PROTO_PKT_CMD_SET_RATE:
      return 4;
    case GK_PROTO_PKT_CMD_SET_MODE:
      return 3;
    case GK_PROTO_PKT_CMD_TIME_SYNC:
      return 10;
    case GK_PROTO_PKT_CMD_READ_CALIB:
      return 8;
    case GK_PROTO_PKT_CMD_WRITE_CALIB:
      return 13;
    case GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER:
      return 6;
    case GK_PROTO_PKT_CMD_CALIB_CUE:
      return 3;
    default:
      return 0;
  }
}

static void fill_unknown(gk_proto_packet *out, const uint8_t *bytes, size_t len) {
  size_t payload_len = len - GK_PROTO_PACKET_HEADER_BYTES;
  out->type = GK_PROTO_PKT_UNKNOWN;
  out->body.unknown.version = bytes[0];
  out->body.unknown.type = bytes[1];
  out->body.unknown.has_token = (uint8_t)(bytes[1] >= 0x80u && payload_len >= 2 ? 1u : 0u);
  out->body.unknown.token = out->body.unknown.has_token ? (uint16_t)get16(bytes + 2) : 0u;
  out->body.unknown.payload_len = (uint16_t)(payload_len > 0xFFFFu ? 0xFFFFu : payload_len);
}

gk_proto_result gk_proto_parse(gk_proto_packet *out, const uint8_t *bytes, size_t len) {
  const uint8_t *p;
  size_t n;
  uint32_t type;
  if (out == NULL || bytes == NULL) return GK_PROTO_ERR_INVALID_ARGUMENT;
  if (len < GK_PROTO_PACKET_HEADER_BYTES) return GK_PROTO_ERR_TRUNCATED;
  if (len > GK_PROTO_MAX_PACKET_BYTES) return GK_PROTO_ERR_OVERSIZE;
  out->version = bytes[0];
  type = bytes[1];
  p = bytes + GK_PROTO_PACKET_HEADER_BYTES;
  n = len - GK_PROTO_PACKET_HEADER_BYTES;
  if (bytes[0] != GK_PROTO_VERSION_MAJOR) {
    fill_unknown(out, bytes, len);
    return GK_PROTO_ERR_VERSION;
  }
  out->type = (gk_proto_packet_type)type;
  switch (type) {
    case GK_PROTO_PKT_DEVICE_INFO:
      return parse_device_info(&out->body.device_info, p, n);
    case GK_PROTO_PKT_RAW_SAMPLES:
      return parse_raw(&out->body.raw, p, n);
    case GK_PROTO_PKT_COMPACT_SAMPLES:
      return parse_compact(&out->body.compact, p, n);
    default:
      break;
  }
  if (fixed_payload_size(type) == 0) {
    fill_unknown(out, bytes, len);
    return GK_PROTO_ERR_UNKNOWN_TYPE;
  }
  if (n < fixed_payload_size(type)) return GK_PROTO_ERR_TRUNCATED;
  switch (type) {
    case GK_PROTO_PKT_ACK:
      out->body.ack.token = (uint16_t)get16(p);
      out->body.ack.command = p[2];
      break;
    case GK_PROTO_PKT_NACK:
      out->body.nack.token = (uint16_t)get16(p);
      out->body.nack.command = p[2];
      out->body.nack.reason = p[3];
      break;
    case GK_PROTO_PKT_TIME_SYNC_REPLY:
      out->body.time_sync_reply.token = (uint16_t)get16(p);
      out->body.time_sync_reply.host_t_ns = get_s64(p + 2);
      out->body.time_sync_reply.device_rx_t_us = get64(p + 10);
      out->body.time_sync_reply.device_tx_t_us = get64(p + 18);
      break;
    case GK_PROTO_PKT_CALIB_DATA: {
      gk_proto_calib_data *c = &out->body.calib_data;
      c->token = (uint16_t)get16(p);
      c->offset = get32(p + 2);
      c->total_length = get32(p + 6);
      c->length = (uint16_t)get16(p + 10);
      if (c->length > GK_PROTO_CALIB_CHUNK_MAX) return GK_PROTO_ERR_INVALID_PACKET;
      if (n < 12u + c->length) return GK_PROTO_ERR_TRUNCATED;
      memcpy(c->data, p + 12, c->length);
      break;
    }
    case GK_PROTO_PKT_CMD_GET_INFO:
    case GK_PROTO_PKT_CMD_START:
    case GK_PROTO_PKT_CMD_STOP:
      out->body.cmd.token = (uint16_t)get16(p);
      break;
    case GK_PROTO_PKT_CMD_SET_RATE:
      out->body.set_rate.token = (uint16_t)get16(p);
      out->body.set_rate.rate_hz = (uint16_t)get16(p + 2);
      break;
    case GK_PROTO_PKT_CMD_SET_MODE:
      out->body.set_mode.token = (uint16_t)get16(p);
      out->body.set_mode.mode = p[2];
      break;
    case GK_PROTO_PKT_CMD_TIME_SYNC:
      out->body.time_sync.token = (uint16_t)get16(p);
      out->body.time_sync.host_t_ns = get_s64(p + 2);
      break;
    case GK_PROTO_PKT_CMD_READ_CALIB:
      out->body.read_calib.token = (uint16_t)get16(p);
      out->body.read_calib.offset = get32(p + 2);
      out->body.read_calib.length = (uint16_t)get16(p + 6);
      break;
    case GK_PROTO_PKT_CMD_WRITE_CALIB: {
      gk_proto_cmd_write_calib *w = &out->body.write_calib;
      w->token = (uint16_t)get16(p);
      w->offset = get32(p + 2);
      w->total_length = get32(p + 6);
      w->flags = p[10];
      w->length = (uint16_t)get16(p + 11);
      if (w->length > GK_PROTO_CALIB_CHUNK_MAX) return GK_PROTO_ERR_INVALID_PACKET;
      if (n < 13u + w->length) return GK_PROTO_ERR_TRUNCATED;
      memcpy(w->data, p + 13, w->length);
      break;
    }
    case GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER:
      out->body.reboot.token = (uint16_t)get16(p);
      out->body.reboot.magic = get32(p + 2);
      break;
    case GK_PROTO_PKT_CMD_CALIB_CUE:
      out->body.calib_cue.token = (uint16_t)get16(p);
      out->body.calib_cue.cue = p[2];
      break;
    default:
      break;
  }
  return GK_PROTO_OK;
}

/* ---- framing -------------------------------------------------------------------------------- */

gk_proto_result gk_proto_frame(uint8_t *out, size_t capacity, size_t *out_len, const uint8_t *bytes,
                               size_t len) {
  uint8_t body[GK_PROTO_MAX_PACKET_BYTES + GK_PROTO_CRC_BYTES];
  size_t cobs_len = 0;
  gk_proto_result r;
  if (out == NULL || out_len == NULL || bytes == NULL) return GK_PROTO_ERR_INVALID_ARGUMENT;
  if (len < GK_PROTO_PACKET_HEADER_BYTES) return GK_PROTO_ERR_TRUNCATED;
  if (len > GK_PROTO_MAX_PACKET_BYTES) return GK_PROTO_ERR_OVERSIZE;
  if (capacity < 2) return GK_PROTO_ERR_BUFFER_TOO_SMALL;
  memcpy(body, bytes, len);
  put32(body + len, gk_proto_crc32c(0, bytes, len));
  /* Leading and trailing delimiter: a frame cut short by a link drop is then ended by the next
   * frame's leading 0x00, and that next frame still decodes (docs/protocol.md "Framing"). */
  out[0] = 0;
  r = gk_proto_cobs_encode(out + 1, capacity - 2, &cobs_len, body, len + GK_PROTO_CRC_BYTES);
  if (r != GK_PROTO_OK) return r;
  out[1 + cobs_len] = 0;
  *out_len = cobs_len + 2;
  return GK_PROTO_OK;
}

gk_proto_result gk_proto_encode(uint8_t *out, size_t capacity, size_t *out_len,
                                const gk_proto_packet *packet) {
  uint8_t bytes[GK_PROTO_MAX_PACKET_BYTES];
  size_t n = 0;
  gk_proto_result r;
  if (out == NULL || out_len == NULL || packet == NULL) return GK_PROTO_ERR_INVALID_ARGUMENT;
  r = gk_proto_serialize(bytes, sizeof bytes, &n, packet);
  if (r != GK_PROTO_OK) return r;
  return gk_proto_frame(out, capacity, out_len, bytes, n);
}

gk_proto_result gk_proto_encode_raw_samples(uint8_t *out, size_t capacity, size_t *out_len,
                                            const gk_proto_raw_samples *samples) {
  uint8_t bytes[GK_PROTO_MAX_PACKET_BYTES];
  if (out == NULL || out_len == NULL || samples == NULL) return GK_PROTO_ERR_INVALID_ARGUMENT;
  if (samples->unit_count > GK_PROTO_MAX_UNITS) return GK_PROTO_ERR_INVALID_PACKET;
  bytes[0] = GK_PROTO_VERSION_MAJOR;
  bytes[1] = GK_PROTO_PKT_RAW_SAMPLES;
  write_raw(bytes + GK_PROTO_PACKET_HEADER_BYTES, samples);
  return gk_proto_frame(out, capacity, out_len, bytes,
                        GK_PROTO_RAW_PACKET_BYTES((size_t)samples->unit_count));
}

gk_proto_result gk_proto_encode_compact_samples(uint8_t *out, size_t capacity, size_t *out_len,
                                                const gk_proto_compact_samples *samples) {
  uint8_t bytes[GK_PROTO_MAX_PACKET_BYTES];
  if (out == NULL || out_len == NULL || samples == NULL) return GK_PROTO_ERR_INVALID_ARGUMENT;
  if (samples->unit_count > GK_PROTO_MAX_UNITS) return GK_PROTO_ERR_INVALID_PACKET;
  bytes[0] = GK_PROTO_VERSION_MAJOR;
  bytes[1] = GK_PROTO_PKT_COMPACT_SAMPLES;
  write_compact(bytes + GK_PROTO_PACKET_HEADER_BYTES, samples);
  return gk_proto_frame(out, capacity, out_len, bytes,
                        GK_PROTO_COMPACT_PACKET_BYTES((size_t)samples->unit_count));
}
