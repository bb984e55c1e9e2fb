/* SPDX-License-Identifier: Apache-2.0 */
/* Private to the service protocol's .c files: the byte writer and reader every field goes
 * through (explicit little-endian shifts, floats as their bits), and the payload codecs of the
 * public structs (gk_service_proto_body.c). Not part of gk_service_proto.h's API. */
#ifndef GK_PROTOCOL_GK_SERVICE_PROTO_INTERNAL_H
#define GK_PROTOCOL_GK_SERVICE_PROTO_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "protocol/gk_service_proto.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Writes fields into a caller buffer. The first failure (no room, a value the decoder would
 * refuse) is kept with the field's name; later writes do nothing. */
typedef struct gk_svc_writer {
  uint8_t *p;
  size_t capacity;
  size_t n;
  gk_svc_result err;
  const char *field;
  uint8_t minor; /* the minor written: fields of a later minor are left out */
} gk_svc_writer;

/* Reads fields from a packet. The first failure is kept with the field and its offset; later
 * reads give zeros. */
typedef struct gk_svc_reader {
  const uint8_t *p;
  size_t len;
  size_t pos;
  gk_svc_result err;
  const char *field;
  size_t err_pos;
} gk_svc_reader;

void gk_svc_w_fail(gk_svc_writer *w, gk_svc_result err, const char *field);
void gk_svc_w8(gk_svc_writer *w, uint32_t v);
void gk_svc_w16(gk_svc_writer *w, uint32_t v);
void gk_svc_w32(gk_svc_writer *w, uint32_t v);
void gk_svc_w64(gk_svc_writer *w, uint64_t v);
void gk_svc_wi32(gk_svc_writer *w, int32_t v);
void gk_svc_wi64(gk_svc_writer *w, int64_t v);
void gk_svc_wf32(gk_svc_writer *w, float v);
void gk_svc_wf64(gk_svc_writer *w, double v);
void gk_svc_wf32s(gk_svc_writer *w, const float *v, size_t count);
/* An enum or flag as a u8, refused (ERR_ENUM) above @p max. */
void gk_svc_wenum(gk_svc_writer *w, uint32_t v, uint32_t max, const char *field);
/* A 0/1 byte, refused (ERR_FIELD) otherwise. */
void gk_svc_wbool(gk_svc_writer *w, uint32_t v, const char *field);
/* A gk_result: refused (ERR_ENUM) above 0. */
void gk_svc_wresult(gk_svc_writer *w, int32_t v, const char *field);
/* A string of a char[capacity] field: NUL-terminated within it, UTF-8, else ERR_STRING. */
void gk_svc_wstr(gk_svc_writer *w, const char *s, size_t capacity, const char *field);

void gk_svc_r_fail(gk_svc_reader *r, gk_svc_result err, const char *field);
uint32_t gk_svc_r8(gk_svc_reader *r, const char *field);
uint32_t gk_svc_r16(gk_svc_reader *r, const char *field);
uint32_t gk_svc_r32(gk_svc_reader *r, const char *field);
uint64_t gk_svc_r64(gk_svc_reader *r, const char *field);
int32_t gk_svc_ri32(gk_svc_reader *r, const char *field);
int64_t gk_svc_ri64(gk_svc_reader *r, const char *field);
float gk_svc_rf32(gk_svc_reader *r, const char *field);
double gk_svc_rf64(gk_svc_reader *r, const char *field);
void gk_svc_rf32s(gk_svc_reader *r, float *out, size_t count, const char *field);
uint8_t gk_svc_renum(gk_svc_reader *r, uint32_t max, const char *field);
uint8_t gk_svc_rbool(gk_svc_reader *r, const char *field);
int32_t gk_svc_rresult(gk_svc_reader *r, const char *field);
void gk_svc_rstr(gk_svc_reader *r, char *out, size_t capacity, const char *field);

/* 1 if the @p n bytes are valid UTF-8 (no overlong forms, no surrogates, <= U+10FFFF). */
int gk_svc_utf8_valid(const uint8_t *s, size_t n);

/* Largest values of the public enums on the wire (docs/service-protocol.md "Enums"). */
#define SVC_MAX_SIDE 1u
#define SVC_MAX_LINK_STATE 5u
#define SVC_MAX_CALIBRATION_KIND 3u
#define SVC_MAX_SEGMENT 17u
#define SVC_MAX_ANGLE_CONVENTION 1u
#define SVC_MAX_LIMIT_MODE 1u
#define SVC_MAX_CALIBRATION_SOURCE 4u

/* The public structs' payloads (gk_service_proto_body.c). Readers set struct_size. */
void gk_svc_write_glove_info(gk_svc_writer *w, const gk_glove_info *v);
void gk_svc_read_glove_info(gk_svc_reader *r, gk_glove_info *v);
void gk_svc_write_frame(gk_svc_writer *w, const gk_frame *v);
void gk_svc_read_frame(gk_svc_reader *r, gk_frame *v);
void gk_svc_write_pose(gk_svc_writer *w, const gk_hand_pose *v);
void gk_svc_read_pose(gk_svc_reader *r, gk_hand_pose *v);
void gk_svc_write_stats(gk_svc_writer *w, const gk_stats *v);
void gk_svc_read_stats(gk_svc_reader *r, gk_stats *v);
void gk_svc_write_calibration_status(gk_svc_writer *w, const gk_calibration_status *v);
void gk_svc_read_calibration_status(gk_svc_reader *r, gk_calibration_status *v);
void gk_svc_write_calibration_report(gk_svc_writer *w, const gk_calibration_report *v);
void gk_svc_read_calibration_report(gk_svc_reader *r, gk_calibration_report *v);
void gk_svc_write_unit_detail(gk_svc_writer *w, const gk_calibration_unit_detail *v);
void gk_svc_read_unit_detail(gk_svc_reader *r, gk_calibration_unit_detail *v);
void gk_svc_write_calibration_info(gk_svc_writer *w, const gk_calibration_info *v);
void gk_svc_read_calibration_info(gk_svc_reader *r, gk_calibration_info *v);
void gk_svc_write_measurements(gk_svc_writer *w, const gk_body_measurements *v);
void gk_svc_read_measurements(gk_svc_reader *r, gk_body_measurements *v);
void gk_svc_write_geometry(gk_svc_writer *w, const gk_hand_geometry *v);
void gk_svc_read_geometry(gk_svc_reader *r, gk_hand_geometry *v);

/* REQUEST arguments and REPLY payloads by operation (gk_service_proto_body.c). */
void gk_svc_write_request_args(gk_svc_writer *w, uint32_t op, const gk_svc_request_args *a);
void gk_svc_read_request_args(gk_svc_reader *r, uint32_t op, gk_svc_request_args *a);
/* 1 if the operation's REPLY may carry a payload. */
int gk_svc_op_has_payload(uint32_t op);
void gk_svc_write_reply_payload(gk_svc_writer *w, uint32_t op, const gk_svc_reply *v);
void gk_svc_read_reply_payload(gk_svc_reader *r, uint32_t op, gk_svc_reply *v);

#ifdef __cplusplus
}
#endif

#endif
