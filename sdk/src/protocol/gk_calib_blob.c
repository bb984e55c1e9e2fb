/* The calibration blob's unit records in C99 (gk_calib_blob.h, docs/formats.md "Calibration blob
 * (device copy)"). Every field is little-endian and read byte by byte. */
#include "protocol/gk_calib_blob.h"

#include <float.h>
#include <math.h>
#include <string.h>

#include "protocol/gk_protocol.h"

/* False for NaN and +-inf. Not isfinite(): mingw-w64's macro narrows a double to float on its
 * way (-Wfloat-conversion under -Werror in the Windows build). */
static int finite_f64(double x) { return fabs(x) <= DBL_MAX; }

typedef char gk_calib_blob_float_is_binary32[sizeof(float) == 4 ? 1 : -1];

/* Header field offsets. */
#define OFF_MAJOR 4u
#define OFF_MINOR 5u
#define OFF_FLAGS 6u
#define OFF_LENGTH 8u
#define OFF_CRC 12u
#define UNIT_MASK_ALL ((1u << GK_CALIB_BLOB_MAX_UNITS) - 1u)

/* Singular values are compared with a relative allowance in the accepting direction, so that a
 * value the C++ decoder's SVD puts exactly on a limit is never refused here because of the
 * different (eigenvalue) arithmetic. */
#define GAIN_SLACK 1e-9

static uint32_t get_u32(const uint8_t *p) {
  return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static float get_f32(const uint8_t *p) {
  const uint32_t u = get_u32(p);
  float f;
  memcpy(&f, &u, sizeof f);
  return f;
}

/* A cursor over the body; every read is bounds-checked against the blob's length. */
typedef struct cursor {
  const uint8_t *blob;
  uint32_t pos;
  uint32_t end;
} cursor;

static int have(const cursor *c, uint32_t n) { return n <= c->end - c->pos; }

static gk_calib_blob_status refuse(gk_calib_blob_problem *problem, gk_calib_blob_status status,
                                   uint32_t offset, int unit, gk_calib_blob_sensor sensor) {
  if (problem != NULL) {
    problem->status = status;
    problem->offset = offset;
    problem->unit = (int8_t)unit;
    problem->sensor = sensor;
  }
  return status;
}

static double det3(const double m[9]) {
  return m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
         m[2] * (m[3] * m[7] - m[4] * m[6]);
}

/* Sylvester's criterion: a symmetric 3x3 matrix is positive definite iff its leading principal
 * minors are positive. */
static int positive_definite(const double m[9]) {
  return m[0] > 0.0 && m[0] * m[4] - m[1] * m[3] > 0.0 && det3(m) > 0.0;
}

/* Checks one correction (12 f32 at @p at): finite, |bias| within @p max_bias, det C > 0 and
 * every singular value of C in [min_gain, max_gain]. The singular values are the square roots
 * of the eigenvalues of the ellipsoid matrix A = C^T C of eq. (6): s_min > lo iff A - lo^2 I is
 * positive definite, s_max < hi iff hi^2 I - A is. */
static gk_calib_blob_status check_correction(const uint8_t *blob, uint32_t at, double max_bias,
                                             double min_gain, double max_gain,
                                             uint32_t *bad_offset) {
  double c[9];
  double a[9];
  double lo[9];
  double hi[9];
  const double lo2 = min_gain * min_gain * (1.0 - GAIN_SLACK);
  const double hi2 = max_gain * max_gain * (1.0 + GAIN_SLACK);
  unsigned i;
  unsigned r;
  unsigned k;
  for (i = 0; i < 9; ++i) {
    c[i] = (double)get_f32(blob + at + 4u * i);
    if (!finite_f64(c[i])) {
      *bad_offset = at + 4u * i;
      return GK_CALIB_BLOB_NOT_FINITE;
    }
  }
  for (i = 0; i < 3; ++i) {
    const double b = (double)get_f32(blob + at + 36u + 4u * i);
    *bad_offset = at + 36u + 4u * i;
    if (!finite_f64(b)) return GK_CALIB_BLOB_NOT_FINITE;
    if (fabs(b) > max_bias) return GK_CALIB_BLOB_IMPLAUSIBLE_BIAS;
  }
  *bad_offset = at;
  if (!(det3(c) > 0.0)) return GK_CALIB_BLOB_NOT_POSITIVE_DEFINITE;
  for (r = 0; r < 3; ++r) {
    for (k = 0; k < 3; ++k) {
      /* (C^T C)_{rk} = sum_i C_{ir} C_{ik} */
      a[3 * r + k] = c[r] * c[k] + c[3 + r] * c[3 + k] + c[6 + r] * c[6 + k];
      lo[3 * r + k] = a[3 * r + k] - (r == k ? lo2 : 0.0);
      hi[3 * r + k] = (r == k ? hi2 : 0.0) - a[3 * r + k];
    }
  }
  if (!positive_definite(a)) return GK_CALIB_BLOB_NOT_POSITIVE_DEFINITE;
  if (!positive_definite(lo) || !positive_definite(hi)) return GK_CALIB_BLOB_IMPLAUSIBLE_GAIN;
  return GK_CALIB_BLOB_OK;
}

/* One unit record at c->pos: structure, then the values a correction is applied with. */
static gk_calib_blob_status check_unit(cursor *c, unsigned unit, gk_calib_blob_problem *problem) {
  static const gk_calib_blob_sensor sensors[3] = {
      GK_CALIB_BLOB_SENSOR_ACCEL, GK_CALIB_BLOB_SENSOR_GYRO, GK_CALIB_BLOB_SENSOR_MAG};
  static const double max_bias[3] = {GK_CALIB_BLOB_MAX_ACCEL_BIAS_M_S2,
                                     GK_CALIB_BLOB_MAX_GYRO_BIAS_RAD_S,
                                     GK_CALIB_BLOB_MAX_MAG_BIAS_UT};
  static const double min_gain[3] = {GK_CALIB_BLOB_MIN_ACCEL_GYRO_GAIN,
                                     GK_CALIB_BLOB_MIN_ACCEL_GYRO_GAIN, GK_CALIB_BLOB_MIN_MAG_GAIN};
  static const double max_gain[3] = {GK_CALIB_BLOB_MAX_ACCEL_GYRO_GAIN,
                                     GK_CALIB_BLOB_MAX_ACCEL_GYRO_GAIN, GK_CALIB_BLOB_MAX_MAG_GAIN};
  const uint32_t at = c->pos;
  const int u = (int)unit;
  uint32_t reason_len;
  double norm;
  unsigned s;
  if (!have(c, GK_CALIB_BLOB_UNIT_FIXED_BYTES)) {
    return refuse(problem, GK_CALIB_BLOB_MALFORMED, c->end, u, GK_CALIB_BLOB_SENSOR_NONE);
  }
  reason_len = c->blob[at + GK_CALIB_BLOB_UNIT_FIXED_BYTES - 1u];
  if (!have(c, GK_CALIB_BLOB_UNIT_FIXED_BYTES + reason_len)) {
    return refuse(problem, GK_CALIB_BLOB_MALFORMED, c->end, u, GK_CALIB_BLOB_SENSOR_NONE);
  }
  if (c->blob[at] > 3u) {
    return refuse(problem, GK_CALIB_BLOB_BAD_RANGE_CODE, at, u, GK_CALIB_BLOB_SENSOR_GYRO);
  }
  if (c->blob[at + 1u] > 3u) {
    return refuse(problem, GK_CALIB_BLOB_BAD_RANGE_CODE, at + 1u, u, GK_CALIB_BLOB_SENSOR_ACCEL);
  }
  for (s = 0; s < 3; ++s) {
    uint32_t bad = 0;
    const gk_calib_blob_status st =
        check_correction(c->blob, at + 5u + 48u * s, max_bias[s], min_gain[s], max_gain[s], &bad);
    if (st != GK_CALIB_BLOB_OK) return refuse(problem, st, bad, u, sensors[s]);
  }
  norm = (double)get_f32(c->blob + at + 149u);
  if (!finite_f64(norm)) {
    return refuse(problem, GK_CALIB_BLOB_NOT_FINITE, at + 149u, u, GK_CALIB_BLOB_SENSOR_MAG);
  }
  if (norm < 0.0 || norm > GK_CALIB_BLOB_MAX_FIELD_NORM_UT) {
    return refuse(problem, GK_CALIB_BLOB_IMPLAUSIBLE_FIELD_NORM, at + 149u, u,
                  GK_CALIB_BLOB_SENSOR_MAG);
  }
  if (c->blob[at + 173u] > 1u) { /* accepted */
    return refuse(problem, GK_CALIB_BLOB_MALFORMED, at + 173u, u, GK_CALIB_BLOB_SENSOR_NONE);
  }
  c->pos = at + GK_CALIB_BLOB_UNIT_FIXED_BYTES + reason_len;
  return GK_CALIB_BLOB_OK;
}

/* Skips a text field (u8 length + bytes). */
static int skip_text(cursor *c) {
  uint32_t n;
  if (!have(c, 1)) return 0;
  n = c->blob[c->pos];
  if (!have(c, 1u + n)) return 0;
  c->pos += 1u + n;
  return 1;
}

gk_calib_blob_status gk_calib_blob_check_header(const uint8_t *blob, size_t length,
                                                gk_calib_blob_header *out,
                                                gk_calib_blob_problem *problem) {
  const int none = -1;
  const gk_calib_blob_sensor no_sensor = GK_CALIB_BLOB_SENSOR_NONE;
  uint32_t crc;
  memset(out, 0, sizeof *out);
  if (problem != NULL) {
    problem->status = GK_CALIB_BLOB_OK;
    problem->offset = 0;
    problem->unit = -1;
    problem->sensor = no_sensor;
  }
  if (blob == NULL || length < GK_CALIB_BLOB_HEADER_BYTES) {
    return refuse(problem, GK_CALIB_BLOB_TRUNCATED, 0, none, no_sensor);
  }
  out->magic = get_u32(blob);
  out->version_major = blob[OFF_MAJOR];
  out->version_minor = blob[OFF_MINOR];
  out->flags = (uint16_t)(blob[OFF_FLAGS] | (blob[OFF_FLAGS + 1u] << 8));
  out->length = get_u32(blob + OFF_LENGTH);
  out->stored_crc = get_u32(blob + OFF_CRC);
  if (out->magic != GK_CALIB_BLOB_MAGIC) {
    return refuse(problem, GK_CALIB_BLOB_BAD_MAGIC, 0, none, no_sensor);
  }
  if (out->version_major != GK_CALIB_BLOB_VERSION_MAJOR) {
    return refuse(problem, GK_CALIB_BLOB_BAD_VERSION, OFF_MAJOR, none, no_sensor);
  }
  if (out->length < GK_CALIB_BLOB_HEADER_BYTES) {
    return refuse(problem, GK_CALIB_BLOB_BAD_LENGTH, OFF_LENGTH, none, no_sensor);
  }
  if ((size_t)out->length > length) {
    return refuse(problem, GK_CALIB_BLOB_TRUNCATED, OFF_LENGTH, none, no_sensor);
  }
  if ((size_t)out->length < length) {
    return refuse(problem, GK_CALIB_BLOB_BAD_LENGTH, OFF_LENGTH, none, no_sensor);
  }
  /* CRC-32C over every byte but the CRC field. */
  crc = gk_proto_crc32c(0, blob, OFF_CRC);
  crc = gk_proto_crc32c(crc, blob + GK_CALIB_BLOB_HEADER_BYTES,
                        out->length - GK_CALIB_BLOB_HEADER_BYTES);
  out->crc = crc;
  if (crc != out->stored_crc) {
    return refuse(problem, GK_CALIB_BLOB_BAD_CRC, OFF_CRC, none, no_sensor);
  }
  return GK_CALIB_BLOB_OK;
}

gk_calib_blob_status gk_calib_blob_check(const uint8_t *blob, size_t length,
                                         gk_calib_blob_info *info, gk_calib_blob_problem *problem) {
  cursor c;
  uint32_t len;
  uint32_t mask;
  uint32_t n;
  unsigned i;
  const int none = -1;
  const gk_calib_blob_sensor no_sensor = GK_CALIB_BLOB_SENSOR_NONE;
  memset(info, 0, sizeof *info);
  {
    /* The header, its length and CRC-32C (sets @p problem to "no problem" first). */
    gk_calib_blob_header h;
    const gk_calib_blob_status st = gk_calib_blob_check_header(blob, length, &h, problem);
    if (st != GK_CALIB_BLOB_OK) return st;
    len = h.length;
  }

  info->version_major = blob[OFF_MAJOR];
  info->version_minor = blob[OFF_MINOR];
  info->length = len;
  c.blob = blob;
  c.pos = GK_CALIB_BLOB_HEADER_BYTES;
  c.end = len;
  if (!have(&c, 2)) return refuse(problem, GK_CALIB_BLOB_MALFORMED, c.end, none, no_sensor);
  info->side = blob[c.pos];
  if (info->side > 1u) return refuse(problem, GK_CALIB_BLOB_MALFORMED, c.pos, none, no_sensor);
  n = blob[c.pos + 1u];
  if (n < 1u || n > GK_CALIB_BLOB_SERIAL_MAX) {
    return refuse(problem, GK_CALIB_BLOB_MALFORMED, c.pos + 1u, none, no_sensor);
  }
  c.pos += 2u;
  if (!have(&c, n)) return refuse(problem, GK_CALIB_BLOB_MALFORMED, c.end, none, no_sensor);
  /* Printable ASCII, as the SDK requires: a NUL inside would make check_device's strcmp
   * match the shorter serial before it. */
  for (i = 0; i < n; ++i) {
    if (blob[c.pos + i] < 0x20u || blob[c.pos + i] > 0x7Eu) {
      return refuse(problem, GK_CALIB_BLOB_MALFORMED, c.pos + i, none, no_sensor);
    }
  }
  memcpy(info->serial, blob + c.pos, n);
  info->serial[n] = '\0';
  c.pos += n;
  /* created i64, library_version, firmware_version */
  if (!have(&c, 8)) return refuse(problem, GK_CALIB_BLOB_MALFORMED, c.end, none, no_sensor);
  c.pos += 8u;
  if (!skip_text(&c) || !skip_text(&c) || !have(&c, 8)) {
    return refuse(problem, GK_CALIB_BLOB_MALFORMED, c.end, none, no_sensor);
  }
  info->hardware_id = get_u32(blob + c.pos);
  mask = get_u32(blob + c.pos + 4u);
  if ((mask & ~UNIT_MASK_ALL) != 0) {
    return refuse(problem, GK_CALIB_BLOB_BAD_UNIT_MASK, c.pos + 4u, none, no_sensor);
  }
  c.pos += 8u;
  for (i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) {
    gk_calib_blob_status st;
    if ((mask & (1u << i)) == 0) continue;
    /* Offsets are u16: a blob is a few KiB (the device stores 4096 bytes). */
    if (c.pos > 0xFFFFu) return refuse(problem, GK_CALIB_BLOB_MALFORMED, c.pos, (int)i, no_sensor);
    info->unit_offset[i] = (uint16_t)c.pos;
    st = check_unit(&c, i, problem);
    if (st != GK_CALIB_BLOB_OK) return st;
  }
  info->unit_mask = mask;
  if (!have(&c, 1)) return refuse(problem, GK_CALIB_BLOB_MALFORMED, c.end, none, no_sensor);
  info->pose_present = blob[c.pos];
  if (info->pose_present > 1u) {
    return refuse(problem, GK_CALIB_BLOB_MALFORMED, c.pos, none, no_sensor);
  }
  c.pos += 1u;
  if (info->pose_present) {
    uint32_t pose_mask;
    /* created i64, q_world_from_body f32[4], unit mask u32, per set bit f32[4] */
    if (!have(&c, 28)) return refuse(problem, GK_CALIB_BLOB_MALFORMED, c.end, none, no_sensor);
    pose_mask = get_u32(blob + c.pos + 24u);
    if ((pose_mask & ~UNIT_MASK_ALL) != 0) {
      return refuse(problem, GK_CALIB_BLOB_BAD_UNIT_MASK, c.pos + 24u, none, no_sensor);
    }
    c.pos += 28u;
    for (i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) {
      if ((pose_mask & (1u << i)) == 0) continue;
      if (!have(&c, 16)) return refuse(problem, GK_CALIB_BLOB_MALFORMED, c.end, none, no_sensor);
      c.pos += 16u;
    }
  }
  /* A newer minor version appends fields: skipped. Otherwise nothing may follow. */
  if (c.pos != c.end && info->version_minor <= GK_CALIB_BLOB_VERSION_MINOR) {
    return refuse(problem, GK_CALIB_BLOB_MALFORMED, c.pos, none, no_sensor);
  }
  return GK_CALIB_BLOB_OK;
}

gk_calib_blob_status gk_calib_blob_check_device(const gk_calib_blob_info *info, const char *serial,
                                                uint8_t side) {
  if (serial == NULL || strcmp(info->serial, serial) != 0 || info->side != side) {
    return GK_CALIB_BLOB_OTHER_DEVICE;
  }
  return GK_CALIB_BLOB_OK;
}

static void read_correction(const uint8_t *p, gk_calib_blob_correction *out) {
  unsigned i;
  for (i = 0; i < 9; ++i) out->correction[i] = get_f32(p + 4u * i);
  for (i = 0; i < 3; ++i) out->bias[i] = get_f32(p + 36u + 4u * i);
}

int gk_calib_blob_read_unit(const uint8_t *blob, const gk_calib_blob_info *info, unsigned unit,
                            gk_calib_blob_unit *out) {
  const uint8_t *p;
  unsigned i;
  if (unit >= GK_CALIB_BLOB_MAX_UNITS || (info->unit_mask & (1u << unit)) == 0) return 0;
  p = blob + info->unit_offset[unit];
  out->gyro_range = p[0];
  out->accel_range = p[1];
  out->mag_asa[0] = p[2];
  out->mag_asa[1] = p[3];
  out->mag_asa[2] = p[4];
  read_correction(p + 5u, &out->accel);
  read_correction(p + 53u, &out->gyro);
  read_correction(p + 101u, &out->mag);
  out->mag_field_norm_uT = get_f32(p + 149u);
  for (i = 0; i < 5; ++i) out->quality[i] = get_f32(p + 153u + 4u * i);
  out->accepted = p[173];
  return 1;
}

/* ---- writer ------------------------------------------------------------------------------ */

typedef struct writer {
  uint8_t *out;
  size_t capacity;
  size_t pos;
  int overflow;
} writer;

static void put_u8(writer *w, uint8_t v) {
  if (w->pos >= w->capacity) {
    w->overflow = 1;
    return;
  }
  w->out[w->pos++] = v;
}

static void put_u32(writer *w, uint32_t v) {
  unsigned k;
  for (k = 0; k < 4; ++k) put_u8(w, (uint8_t)(v >> (8u * k)));
}

static void put_f32(writer *w, float f) {
  uint32_t u;
  memcpy(&u, &f, sizeof u);
  put_u32(w, u);
}

static int put_text(writer *w, const char *s, size_t max) {
  const size_t n = s != NULL ? strlen(s) : 0;
  size_t i;
  if (n > max) return 0;
  put_u8(w, (uint8_t)n);
  for (i = 0; i < n; ++i) put_u8(w, (uint8_t)s[i]);
  return 1;
}

static void put_correction(writer *w, const gk_calib_blob_correction *c) {
  unsigned i;
  for (i = 0; i < 9; ++i) put_f32(w, c->correction[i]);
  for (i = 0; i < 3; ++i) put_f32(w, c->bias[i]);
}

size_t gk_calib_blob_write(uint8_t *out, size_t capacity, const gk_calib_blob_identity *identity,
                           const gk_calib_blob_unit *const units[GK_CALIB_BLOB_MAX_UNITS]) {
  writer w;
  uint32_t mask = 0;
  uint64_t created;
  uint32_t crc;
  unsigned i;
  gk_calib_blob_info info;
  w.out = out;
  w.capacity = capacity;
  w.pos = 0;
  w.overflow = 0;
  put_u32(&w, GK_CALIB_BLOB_MAGIC);
  put_u8(&w, GK_CALIB_BLOB_VERSION_MAJOR);
  put_u8(&w, GK_CALIB_BLOB_VERSION_MINOR);
  put_u8(&w, 0); /* flags u16: none (not a factory calibration) */
  put_u8(&w, 0);
  put_u32(&w, 0); /* length and CRC: below */
  put_u32(&w, 0);
  put_u8(&w, identity->side);
  if (!put_text(&w, identity->serial, GK_CALIB_BLOB_SERIAL_MAX)) return 0;
  created = (uint64_t)identity->created_unix_s;
  put_u32(&w, (uint32_t)created);
  put_u32(&w, (uint32_t)(created >> 32));
  if (!put_text(&w, identity->library_version, 255) ||
      !put_text(&w, identity->firmware_version, 255)) {
    return 0;
  }
  put_u32(&w, identity->hardware_id);
  for (i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) mask |= units[i] != NULL ? 1u << i : 0u;
  put_u32(&w, mask);
  for (i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) {
    const gk_calib_blob_unit *u = units[i];
    unsigned q;
    if (u == NULL) continue;
    put_u8(&w, u->gyro_range);
    put_u8(&w, u->accel_range);
    put_u8(&w, u->mag_asa[0]);
    put_u8(&w, u->mag_asa[1]);
    put_u8(&w, u->mag_asa[2]);
    put_correction(&w, &u->accel);
    put_correction(&w, &u->gyro);
    put_correction(&w, &u->mag);
    put_f32(&w, u->mag_field_norm_uT);
    for (q = 0; q < 5; ++q) put_f32(&w, u->quality[q]);
    put_u8(&w, u->accepted);
    put_u8(&w, 0); /* no reason text */
  }
  put_u8(&w, 0); /* no pose calibration */
  if (w.overflow) return 0;
  out[8] = (uint8_t)w.pos;
  out[9] = (uint8_t)(w.pos >> 8);
  out[10] = (uint8_t)(w.pos >> 16);
  out[11] = (uint8_t)(w.pos >> 24);
  crc = gk_proto_crc32c(0, out, OFF_CRC);
  crc = gk_proto_crc32c(crc, out + GK_CALIB_BLOB_HEADER_BYTES, w.pos - GK_CALIB_BLOB_HEADER_BYTES);
  out[12] = (uint8_t)crc;
  out[13] = (uint8_t)(crc >> 8);
  out[14] = (uint8_t)(crc >> 16);
  out[15] = (uint8_t)(crc >> 24);
  /* What cannot be read back is not written. */
  if (gk_calib_blob_check(out, w.pos, &info, NULL) != GK_CALIB_BLOB_OK) return 0;
  return w.pos;
}

const char *gk_calib_blob_status_text(gk_calib_blob_status status) {
  switch (status) {
    case GK_CALIB_BLOB_OK:
      return "valid";
    case GK_CALIB_BLOB_TRUNCATED:
      return "shorter than its header or than its length field says";
    case GK_CALIB_BLOB_BAD_MAGIC:
      return "not a calibration blob (magic is not GKCL)";
    case GK_CALIB_BLOB_BAD_VERSION:
      return "a format major version this firmware cannot read";
    case GK_CALIB_BLOB_BAD_LENGTH:
      return "its length field is below the header or below the bytes stored";
    case GK_CALIB_BLOB_BAD_CRC:
      return "the CRC-32C does not match (damaged bytes)";
    case GK_CALIB_BLOB_MALFORMED:
      return "a field is out of range or the body does not end where its fields do";
    case GK_CALIB_BLOB_BAD_UNIT_MASK:
      return "a unit mask names units above 17";
    case GK_CALIB_BLOB_NOT_FINITE:
      return "a correction, bias or field norm is NaN or infinite";
    case GK_CALIB_BLOB_BAD_RANGE_CODE:
      return "a gyro or accel range code is not 0..3";
    case GK_CALIB_BLOB_IMPLAUSIBLE_BIAS:
      return "a bias is beyond its plausibility limit";
    case GK_CALIB_BLOB_NOT_POSITIVE_DEFINITE:
      return "a correction matrix is singular or mirrors the axes (C^T C not positive definite "
             "or det C <= 0)";
    case GK_CALIB_BLOB_IMPLAUSIBLE_GAIN:
      return "a correction matrix scales a direction beyond its plausibility limits";
    case GK_CALIB_BLOB_IMPLAUSIBLE_FIELD_NORM:
      return "the magnetic field norm is negative or above 500 uT";
    case GK_CALIB_BLOB_OTHER_DEVICE:
      return "it belongs to another glove (serial number or side)";
    case GK_CALIB_BLOB_STATUS_MAX_ENUM:
      break;
  }
  return "unknown problem";
}

const char *gk_calib_blob_sensor_name(gk_calib_blob_sensor sensor) {
  switch (sensor) {
    case GK_CALIB_BLOB_SENSOR_ACCEL:
      return "accel";
    case GK_CALIB_BLOB_SENSOR_GYRO:
      return "gyro";
    case GK_CALIB_BLOB_SENSOR_MAG:
      return "mag";
    case GK_CALIB_BLOB_SENSOR_NONE:
    case GK_CALIB_BLOB_SENSOR_MAX_ENUM:
      break;
  }
  return "";
}
