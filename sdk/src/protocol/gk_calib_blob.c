/* SPDX-License-Identifier: Apache-2.0 */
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

/* The values of the unit record at @p at that a correction is applied with (the reader has
 * checked its structure): range codes, the three corrections, the field norm. */
static gk_calib_blob_status check_unit_values(const uint8_t *blob, uint32_t at, unsigned unit,
                                              gk_calib_blob_problem *problem) {
  static const gk_calib_blob_sensor sensors[3] = {
      GK_CALIB_BLOB_SENSOR_ACCEL, GK_CALIB_BLOB_SENSOR_GYRO, GK_CALIB_BLOB_SENSOR_MAG};
  static const double max_bias[3] = {GK_CALIB_BLOB_MAX_ACCEL_BIAS_M_S2,
                                     GK_CALIB_BLOB_MAX_GYRO_BIAS_RAD_S,
                                     GK_CALIB_BLOB_MAX_MAG_BIAS_UT};
  static const double min_gain[3] = {GK_CALIB_BLOB_MIN_ACCEL_GYRO_GAIN,
                                     GK_CALIB_BLOB_MIN_ACCEL_GYRO_GAIN, GK_CALIB_BLOB_MIN_MAG_GAIN};
  static const double max_gain[3] = {GK_CALIB_BLOB_MAX_ACCEL_GYRO_GAIN,
                                     GK_CALIB_BLOB_MAX_ACCEL_GYRO_GAIN, GK_CALIB_BLOB_MAX_MAG_GAIN};
  const int u = (int)unit;
  double norm;
  unsigned s;
  if (blob[at] > 3u) {
    return refuse(problem, GK_CALIB_BLOB_BAD_RANGE_CODE, at, u, GK_CALIB_BLOB_SENSOR_GYRO);
  }
  if (blob[at + 1u] > 3u) {
    return refuse(problem, GK_CALIB_BLOB_BAD_RANGE_CODE, at + 1u, u, GK_CALIB_BLOB_SENSOR_ACCEL);
  }
  for (s = 0; s < 3; ++s) {
    uint32_t bad = 0;
    const gk_calib_blob_status st =
        check_correction(blob, at + 5u + 48u * s, max_bias[s], min_gain[s], max_gain[s], &bad);
    if (st != GK_CALIB_BLOB_OK) return refuse(problem, st, bad, u, sensors[s]);
  }
  norm = (double)get_f32(blob + at + 149u);
  if (!finite_f64(norm)) {
    return refuse(problem, GK_CALIB_BLOB_NOT_FINITE, at + 149u, u, GK_CALIB_BLOB_SENSOR_MAG);
  }
  if (norm < 0.0 || norm > GK_CALIB_BLOB_MAX_FIELD_NORM_UT) {
    return refuse(problem, GK_CALIB_BLOB_IMPLAUSIBLE_FIELD_NORM, at + 149u, u,
                  GK_CALIB_BLOB_SENSOR_MAG);
  }
  return GK_CALIB_BLOB_OK;
}

/* ---- the body reader --------------------------------------------------------------------- */

/* Where the reader is: the field (and unit, sensor) the next read is of, for a refusal. */
static void at_field(gk_calib_blob_reader *r, gk_calib_blob_field field, int unit,
                     gk_calib_blob_sensor sensor) {
  r->field = field;
  r->unit = (int8_t)unit;
  r->sensor = sensor;
  r->value = 0;
  r->needed = 0;
  r->left = 0;
}

/* A refusal of the current field at @p offset, for @p value. */
static gk_calib_blob_status refuse_field(gk_calib_blob_reader *r, gk_calib_blob_problem *problem,
                                         gk_calib_blob_status status, uint32_t offset,
                                         uint32_t value) {
  r->value = value;
  return refuse(problem, status, offset, r->unit, GK_CALIB_BLOB_SENSOR_NONE);
}

/* 1 when @p n more bytes are in the body; else records the refusal (the body ends inside the
 * current field) and returns 0. */
static int need(gk_calib_blob_reader *r, uint32_t n, gk_calib_blob_problem *problem) {
  if (n <= r->end - r->pos) return 1;
  r->needed = n;
  r->left = r->end - r->pos;
  (void)refuse(problem, GK_CALIB_BLOB_MALFORMED, r->end, r->unit, GK_CALIB_BLOB_SENSOR_NONE);
  return 0;
}

static uint8_t take_u8(gk_calib_blob_reader *r) { return r->blob[r->pos++]; }

static uint32_t take_u32(gk_calib_blob_reader *r) {
  const uint32_t v = get_u32(r->blob + r->pos);
  r->pos += 4u;
  return v;
}

static int64_t take_i64(gk_calib_blob_reader *r) {
  const uint64_t lo = get_u32(r->blob + r->pos);
  const uint64_t hi = get_u32(r->blob + r->pos + 4u);
  r->pos += 8u;
  return (int64_t)(lo | (hi << 32));
}

/* The reads below check the bytes of one field, then take them. */
#define READ_U8(r, p, dst)                                   \
  do {                                                       \
    if (!need((r), 1u, (p))) return GK_CALIB_BLOB_MALFORMED; \
    (dst) = take_u8(r);                                      \
  } while (0)

static int read_u32(gk_calib_blob_reader *r, uint32_t *dst, gk_calib_blob_problem *problem) {
  if (!need(r, 4u, problem)) return 0;
  *dst = take_u32(r);
  return 1;
}

static int read_f32(gk_calib_blob_reader *r, float *dst, gk_calib_blob_problem *problem) {
  if (!need(r, 4u, problem)) return 0;
  *dst = get_f32(r->blob + r->pos);
  r->pos += 4u;
  return 1;
}

static int read_i64(gk_calib_blob_reader *r, int64_t *dst, gk_calib_blob_problem *problem) {
  if (!need(r, 8u, problem)) return 0;
  *dst = take_i64(r);
  return 1;
}

/* A text: u8 length, then its bytes. */
static int read_text(gk_calib_blob_reader *r, gk_calib_blob_text *dst,
                     gk_calib_blob_problem *problem) {
  uint32_t n;
  if (!need(r, 1u, problem)) return 0;
  n = take_u8(r);
  if (!need(r, n, problem)) return 0;
  dst->chars = (const char *)(r->blob + r->pos);
  dst->length = n;
  r->pos += n;
  return 1;
}

/* A flag byte: 0 or 1. */
static gk_calib_blob_status read_flag(gk_calib_blob_reader *r, uint8_t *dst,
                                      gk_calib_blob_problem *problem) {
  uint8_t v;
  READ_U8(r, problem, v);
  if (v > 1u) return refuse_field(r, problem, GK_CALIB_BLOB_MALFORMED, r->pos - 1u, v);
  *dst = v;
  return GK_CALIB_BLOB_OK;
}

void gk_calib_blob_reader_init(gk_calib_blob_reader *reader, const uint8_t *blob,
                               const gk_calib_blob_header *header) {
  reader->blob = blob;
  reader->pos = GK_CALIB_BLOB_HEADER_BYTES;
  reader->end = header->length;
  reader->version_minor = header->version_minor;
  at_field(reader, GK_CALIB_BLOB_FIELD_NONE, -1, GK_CALIB_BLOB_SENSOR_NONE);
}

gk_calib_blob_status gk_calib_blob_read_device(gk_calib_blob_reader *r, uint8_t *side,
                                               gk_calib_blob_text *serial,
                                               gk_calib_blob_problem *problem) {
  const gk_calib_blob_sensor none = GK_CALIB_BLOB_SENSOR_NONE;
  uint8_t v;
  at_field(r, GK_CALIB_BLOB_FIELD_SIDE, -1, none);
  READ_U8(r, problem, v);
  if (v > 1u) return refuse_field(r, problem, GK_CALIB_BLOB_MALFORMED, r->pos - 1u, v);
  *side = v;
  at_field(r, GK_CALIB_BLOB_FIELD_SERIAL, -1, none);
  if (!read_text(r, serial, problem)) return GK_CALIB_BLOB_MALFORMED;
  if (serial->length < 1u || serial->length > GK_CALIB_BLOB_SERIAL_MAX) {
    return refuse_field(r, problem, GK_CALIB_BLOB_MALFORMED, r->pos - serial->length - 1u,
                        serial->length);
  }
  at_field(r, GK_CALIB_BLOB_FIELD_NONE, -1, none);
  return GK_CALIB_BLOB_OK;
}

gk_calib_blob_status gk_calib_blob_read_origin(gk_calib_blob_reader *r, gk_calib_blob_origin *out,
                                               gk_calib_blob_problem *problem) {
  const gk_calib_blob_sensor none = GK_CALIB_BLOB_SENSOR_NONE;
  at_field(r, GK_CALIB_BLOB_FIELD_CREATED, -1, none);
  if (!read_i64(r, &out->created_unix_s, problem)) return GK_CALIB_BLOB_MALFORMED;
  at_field(r, GK_CALIB_BLOB_FIELD_LIBRARY_VERSION, -1, none);
  if (!read_text(r, &out->library_version, problem)) return GK_CALIB_BLOB_MALFORMED;
  at_field(r, GK_CALIB_BLOB_FIELD_FIRMWARE_VERSION, -1, none);
  if (!read_text(r, &out->firmware_version, problem)) return GK_CALIB_BLOB_MALFORMED;
  at_field(r, GK_CALIB_BLOB_FIELD_HARDWARE_ID, -1, none);
  if (!read_u32(r, &out->hardware_id, problem)) return GK_CALIB_BLOB_MALFORMED;
  at_field(r, GK_CALIB_BLOB_FIELD_UNIT_MASK, -1, none);
  if (!read_u32(r, &out->unit_mask, problem)) return GK_CALIB_BLOB_MALFORMED;
  if ((out->unit_mask & ~UNIT_MASK_ALL) != 0) {
    return refuse_field(r, problem, GK_CALIB_BLOB_BAD_UNIT_MASK, r->pos - 4u, out->unit_mask);
  }
  at_field(r, GK_CALIB_BLOB_FIELD_NONE, -1, none);
  return GK_CALIB_BLOB_OK;
}

static int read_correction_fields(gk_calib_blob_reader *r, int unit, gk_calib_blob_sensor sensor,
                                  gk_calib_blob_correction *out, gk_calib_blob_problem *problem) {
  unsigned i;
  at_field(r, GK_CALIB_BLOB_FIELD_CORRECTION, unit, sensor);
  for (i = 0; i < 9; ++i) {
    if (!read_f32(r, &out->correction[i], problem)) return 0;
  }
  at_field(r, GK_CALIB_BLOB_FIELD_BIAS, unit, sensor);
  for (i = 0; i < 3; ++i) {
    if (!read_f32(r, &out->bias[i], problem)) return 0;
  }
  return 1;
}

gk_calib_blob_status gk_calib_blob_read_unit_record(gk_calib_blob_reader *r, unsigned unit,
                                                    gk_calib_blob_unit *out,
                                                    gk_calib_blob_text *reason,
                                                    gk_calib_blob_problem *problem) {
  const gk_calib_blob_sensor none = GK_CALIB_BLOB_SENSOR_NONE;
  const int u = (int)unit;
  unsigned i;
  at_field(r, GK_CALIB_BLOB_FIELD_GYRO_RANGE, u, none);
  READ_U8(r, problem, out->gyro_range);
  at_field(r, GK_CALIB_BLOB_FIELD_ACCEL_RANGE, u, none);
  READ_U8(r, problem, out->accel_range);
  at_field(r, GK_CALIB_BLOB_FIELD_MAG_ASA, u, none);
  for (i = 0; i < 3; ++i) READ_U8(r, problem, out->mag_asa[i]);
  if (!read_correction_fields(r, u, GK_CALIB_BLOB_SENSOR_ACCEL, &out->accel, problem) ||
      !read_correction_fields(r, u, GK_CALIB_BLOB_SENSOR_GYRO, &out->gyro, problem) ||
      !read_correction_fields(r, u, GK_CALIB_BLOB_SENSOR_MAG, &out->mag, problem)) {
    return GK_CALIB_BLOB_MALFORMED;
  }
  at_field(r, GK_CALIB_BLOB_FIELD_FIELD_NORM, u, GK_CALIB_BLOB_SENSOR_MAG);
  if (!read_f32(r, &out->mag_field_norm_uT, problem)) return GK_CALIB_BLOB_MALFORMED;
  for (i = 0; i < 5; ++i) {
    at_field(r, GK_CALIB_BLOB_FIELD_QUALITY, u, none);
    r->value = i;
    if (!read_f32(r, &out->quality[i], problem)) return GK_CALIB_BLOB_MALFORMED;
  }
  at_field(r, GK_CALIB_BLOB_FIELD_ACCEPTED, u, none);
  {
    const gk_calib_blob_status st = read_flag(r, &out->accepted, problem);
    if (st != GK_CALIB_BLOB_OK) return st;
  }
  at_field(r, GK_CALIB_BLOB_FIELD_REASON, u, none);
  if (!read_text(r, reason, problem)) return GK_CALIB_BLOB_MALFORMED;
  at_field(r, GK_CALIB_BLOB_FIELD_NONE, -1, none);
  return GK_CALIB_BLOB_OK;
}

static int read_quaternion(gk_calib_blob_reader *r, float q[4], gk_calib_blob_problem *problem) {
  unsigned i;
  for (i = 0; i < 4; ++i) {
    if (!read_f32(r, &q[i], problem)) return 0;
  }
  return 1;
}

gk_calib_blob_status gk_calib_blob_read_pose_head(gk_calib_blob_reader *r, uint8_t *present,
                                                  gk_calib_blob_pose *out,
                                                  gk_calib_blob_problem *problem) {
  const gk_calib_blob_sensor none = GK_CALIB_BLOB_SENSOR_NONE;
  at_field(r, GK_CALIB_BLOB_FIELD_POSE_PRESENT, -1, none);
  {
    const gk_calib_blob_status st = read_flag(r, present, problem);
    if (st != GK_CALIB_BLOB_OK) return st;
  }
  if (*present) {
    at_field(r, GK_CALIB_BLOB_FIELD_POSE_CREATED, -1, none);
    if (!read_i64(r, &out->created_unix_s, problem)) return GK_CALIB_BLOB_MALFORMED;
    at_field(r, GK_CALIB_BLOB_FIELD_POSE_Q_WORLD_FROM_BODY, -1, none);
    if (!read_quaternion(r, out->q_world_from_body_wxyz, problem)) return GK_CALIB_BLOB_MALFORMED;
    at_field(r, GK_CALIB_BLOB_FIELD_POSE_UNIT_MASK, -1, none);
    if (!read_u32(r, &out->unit_mask, problem)) return GK_CALIB_BLOB_MALFORMED;
    if ((out->unit_mask & ~UNIT_MASK_ALL) != 0) {
      return refuse_field(r, problem, GK_CALIB_BLOB_BAD_UNIT_MASK, r->pos - 4u, out->unit_mask);
    }
  }
  at_field(r, GK_CALIB_BLOB_FIELD_NONE, -1, none);
  return GK_CALIB_BLOB_OK;
}

gk_calib_blob_status gk_calib_blob_read_pose_unit(gk_calib_blob_reader *r, unsigned unit,
                                                  float q_wxyz[4], gk_calib_blob_problem *problem) {
  at_field(r, GK_CALIB_BLOB_FIELD_POSE_Q_SEGMENT_FROM_IMU, (int)unit, GK_CALIB_BLOB_SENSOR_NONE);
  /* The problem names units only for unit records (as gk_calib_blob_check always has). */
  if (!read_quaternion(r, q_wxyz, NULL)) {
    return refuse(problem, GK_CALIB_BLOB_MALFORMED, r->end, -1, GK_CALIB_BLOB_SENSOR_NONE);
  }
  at_field(r, GK_CALIB_BLOB_FIELD_NONE, -1, GK_CALIB_BLOB_SENSOR_NONE);
  return GK_CALIB_BLOB_OK;
}

gk_calib_blob_status gk_calib_blob_read_end(gk_calib_blob_reader *r,
                                            gk_calib_blob_problem *problem) {
  at_field(r, GK_CALIB_BLOB_FIELD_TRAILING, -1, GK_CALIB_BLOB_SENSOR_NONE);
  /* A newer minor version appends fields: skipped. Otherwise nothing may follow. */
  if (r->pos != r->end && r->version_minor <= GK_CALIB_BLOB_VERSION_MINOR) {
    return refuse_field(r, problem, GK_CALIB_BLOB_MALFORMED, r->pos, r->end - r->pos);
  }
  at_field(r, GK_CALIB_BLOB_FIELD_NONE, -1, GK_CALIB_BLOB_SENSOR_NONE);
  return GK_CALIB_BLOB_OK;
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
  gk_calib_blob_header h;
  gk_calib_blob_reader r;
  gk_calib_blob_text serial;
  gk_calib_blob_origin origin;
  gk_calib_blob_pose pose_head; /* its head only: the quaternions are read one by one below */
  gk_calib_blob_status st;
  unsigned i;
  memset(info, 0, sizeof *info);
  /* The header, its length and CRC-32C (sets @p problem to "no problem" first). */
  st = gk_calib_blob_check_header(blob, length, &h, problem);
  if (st != GK_CALIB_BLOB_OK) return st;
  info->version_major = h.version_major;
  info->version_minor = h.version_minor;
  info->length = h.length;
  gk_calib_blob_reader_init(&r, blob, &h);
  st = gk_calib_blob_read_device(&r, &info->side, &serial, problem);
  if (st != GK_CALIB_BLOB_OK) return st;
  /* Printable ASCII, as the SDK requires: a NUL inside would make check_device's strcmp
   * match the shorter serial before it. */
  for (i = 0; i < serial.length; ++i) {
    const uint8_t ch = (uint8_t)serial.chars[i];
    if (ch < 0x20u || ch > 0x7Eu) {
      return refuse(problem, GK_CALIB_BLOB_MALFORMED, r.pos - serial.length + i, -1,
                    GK_CALIB_BLOB_SENSOR_NONE);
    }
  }
  memcpy(info->serial, serial.chars, serial.length);
  info->serial[serial.length] = '\0';
  st = gk_calib_blob_read_origin(&r, &origin, problem);
  if (st != GK_CALIB_BLOB_OK) return st;
  info->hardware_id = origin.hardware_id;
  for (i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) {
    gk_calib_blob_unit unit;
    gk_calib_blob_text reason;
    const uint32_t at = r.pos;
    if ((origin.unit_mask & (1u << i)) == 0) continue;
    /* Offsets are u16: a blob is a few KiB (the device stores 4096 bytes). */
    if (at > 0xFFFFu) {
      return refuse(problem, GK_CALIB_BLOB_MALFORMED, at, (int)i, GK_CALIB_BLOB_SENSOR_NONE);
    }
    info->unit_offset[i] = (uint16_t)at;
    st = gk_calib_blob_read_unit_record(&r, i, &unit, &reason, problem);
    if (st == GK_CALIB_BLOB_OK) st = check_unit_values(blob, at, i, problem);
    if (st != GK_CALIB_BLOB_OK) return st;
  }
  info->unit_mask = origin.unit_mask;
  st = gk_calib_blob_read_pose_head(&r, &info->pose_present, &pose_head, problem);
  if (st != GK_CALIB_BLOB_OK) return st;
  if (info->pose_present) {
    for (i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) {
      float q[4];
      if ((pose_head.unit_mask & (1u << i)) == 0) continue;
      st = gk_calib_blob_read_pose_unit(&r, i, q, problem);
      if (st != GK_CALIB_BLOB_OK) return st;
    }
  }
  return gk_calib_blob_read_end(&r, problem);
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

static int put_text(writer *w, const gk_calib_blob_text *t, uint32_t max) {
  uint32_t i;
  if (t->length > max) return 0;
  put_u8(w, (uint8_t)t->length);
  for (i = 0; i < t->length; ++i) put_u8(w, (uint8_t)t->chars[i]);
  return 1;
}

static void put_i64(writer *w, int64_t v) {
  const uint64_t u = (uint64_t)v;
  put_u32(w, (uint32_t)u);
  put_u32(w, (uint32_t)(u >> 32));
}

static void put_correction(writer *w, const gk_calib_blob_correction *c) {
  unsigned i;
  for (i = 0; i < 9; ++i) put_f32(w, c->correction[i]);
  for (i = 0; i < 3; ++i) put_f32(w, c->bias[i]);
}

static void put_quaternion(writer *w, const float q[4]) {
  unsigned i;
  for (i = 0; i < 4; ++i) put_f32(w, q[i]);
}

size_t gk_calib_blob_encode(uint8_t *out, size_t capacity, const gk_calib_blob_contents *contents) {
  writer w;
  uint32_t mask = 0;
  uint32_t crc;
  unsigned i;
  w.out = out;
  w.capacity = capacity;
  w.pos = 0;
  w.overflow = 0;
  put_u32(&w, GK_CALIB_BLOB_MAGIC);
  put_u8(&w, GK_CALIB_BLOB_VERSION_MAJOR);
  put_u8(&w, GK_CALIB_BLOB_VERSION_MINOR);
  put_u8(&w, (uint8_t)contents->flags);
  put_u8(&w, (uint8_t)(contents->flags >> 8));
  put_u32(&w, 0); /* length and CRC: below */
  put_u32(&w, 0);
  put_u8(&w, contents->side);
  if (!put_text(&w, &contents->serial, GK_CALIB_BLOB_SERIAL_MAX)) return 0;
  put_i64(&w, contents->created_unix_s);
  if (!put_text(&w, &contents->library_version, 255) ||
      !put_text(&w, &contents->firmware_version, 255)) {
    return 0;
  }
  put_u32(&w, contents->hardware_id);
  for (i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) mask |= contents->units[i] != NULL ? 1u << i : 0u;
  put_u32(&w, mask);
  for (i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) {
    const gk_calib_blob_unit *u = contents->units[i];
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
    if (!put_text(&w, &contents->reasons[i], 255)) return 0;
  }
  put_u8(&w, contents->pose != NULL ? 1u : 0u);
  if (contents->pose != NULL) {
    const gk_calib_blob_pose *p = contents->pose;
    if ((p->unit_mask & ~UNIT_MASK_ALL) != 0) return 0;
    put_i64(&w, p->created_unix_s);
    put_quaternion(&w, p->q_world_from_body_wxyz);
    put_u32(&w, p->unit_mask);
    for (i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) {
      if ((p->unit_mask & (1u << i)) != 0) put_quaternion(&w, p->q_segment_from_imu_wxyz[i]);
    }
  }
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
  return w.pos;
}

static gk_calib_blob_text c_text(const char *s) {
  gk_calib_blob_text t;
  const size_t n = s != NULL ? strlen(s) : 0;
  t.chars = s;
  /* Longer than any field holds: put_text refuses it. */
  t.length = n <= 0xFFFFu ? (uint32_t)n : 0xFFFFu;
  return t;
}

size_t gk_calib_blob_write(uint8_t *out, size_t capacity, const gk_calib_blob_identity *identity,
                           const gk_calib_blob_unit *const units[GK_CALIB_BLOB_MAX_UNITS]) {
  gk_calib_blob_contents contents;
  gk_calib_blob_info info;
  size_t n;
  unsigned i;
  memset(&contents, 0, sizeof contents);
  contents.flags = 0; /* not a factory calibration */
  contents.side = identity->side;
  contents.serial = c_text(identity->serial);
  contents.created_unix_s = identity->created_unix_s;
  contents.library_version = c_text(identity->library_version);
  contents.firmware_version = c_text(identity->firmware_version);
  contents.hardware_id = identity->hardware_id;
  for (i = 0; i < GK_CALIB_BLOB_MAX_UNITS; ++i) contents.units[i] = units[i]; /* no reasons */
  contents.pose = NULL;
  n = gk_calib_blob_encode(out, capacity, &contents);
  /* What cannot be read back is not written. */
  if (n == 0 || gk_calib_blob_check(out, n, &info, NULL) != GK_CALIB_BLOB_OK) return 0;
  return n;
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
