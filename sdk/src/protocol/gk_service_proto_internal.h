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
typedef struct svc_writer {
  uint8_t *p;
  size_t capacity;
  size_t n;
  gk_svc_result err;
  const char *field;
} svc_writer;

/* Reads fields from a packet. The first failure is kept with the field and its offset; later
 * reads give zeros. */
typedef struct svc_reader {
  const uint8_t *p;
  size_t len;
  size_t pos;
  gk_svc_result err;
  const char *field;
  size_t err_pos;
} svc_reader;

void svc_w_fail(svc_writer *w, gk_svc_result err, const char *field);
void svc_w8(svc_writer *w, uint32_t v);
void svc_w16(svc_writer *w, uint32_t v);
void svc_w32(svc_writer *w, uint32_t v);
void svc_w64(svc_writer *w, uint64_t v);
void svc_wi32(svc_writer *w, int32_t v);
void svc_wi64(svc_writer *w, int64_t v);
void svc_wf32(svc_writer *w, float v);
void svc_wf64(svc_writer *w, double v);
void svc_wf32s(svc_writer *w, const float *v, size_t count);
/* An enum or flag as a u8, refused (ERR_ENUM) above @p max. */
void svc_wenum(svc_writer *w, uint32_t v, uint32_t max, const char *field);
/* A 0/1 byte, refused (ERR_FIELD) otherwise. */
void svc_wbool(svc_writer *w, uint32_t v, const char *field);
/* A gk_result: refused (ERR_ENUM) above 0. */
void svc_wresult(svc_writer *w, int32_t v, const char *field);
/* A string of a char[capacity] field: NUL-terminated within it, UTF-8, else ERR_STRING. */
void svc_wstr(svc_writer *w, const char *s, size_t capacity, const char *field);

void svc_r_fail(svc_reader *r, gk_svc_result err, const char *field);
uint32_t svc_r8(svc_reader *r, const char *field);
uint32_t svc_r16(svc_reader *r, const char *field);
uint32_t svc_r32(svc_reader *r, const char *field);
uint64_t svc_r64(svc_reader *r, const char *field);
int32_t svc_ri32(svc_reader *r, const char *field);
int64_t svc_ri64(svc_reader *r, const char *field);
float svc_rf32(svc_reader *r, const char *field);
double svc_rf64(svc_reader *r, const char *field);
void svc_rf32s(svc_reader *r, float *out, size_t count, const char *field);
uint8_t svc_renum(svc_reader *r, uint32_t max, const char *field);
uint8_t svc_rbool(svc_reader *r, const char *field);
int32_t svc_rresult(svc_reader *r, const char *field);
void svc_rstr(svc_reader *r, char *out, size_t capacity, const char *field);

/* 1 if the @p n bytes are valid UTF-8 (no overlong forms, no surrogates, <= U+10FFFF). */
int svc_utf8_valid(const uint8_t *s, size_t n);

/* Largest values of the public enums on the wire (docs/service-protocol.md "Enums"). */
#define SVC_MAX_SIDE 1u
#define SVC_MAX_LINK_STATE 5u
#define SVC_MAX_CALIBRATION_KIND 3u
#define SVC_MAX_SEGMENT 17u
#define SVC_MAX_ANGLE_CONVENTION 1u
#define SVC_MAX_LIMIT_MODE 1u
#define SVC_MAX_CALIBRATION_SOURCE 4u

/* The public structs' payloads (gk_service_proto_body.c). Readers set struct_size. */
void svc_write_glove_info(svc_writer *w, const gk_glove_info *v);
void svc_read_glove_info(svc_reader *r, gk_glove_info *v);
void svc_write_frame(svc_writer *w, const gk_frame *v);
void svc_read_frame(svc_reader *r, gk_frame *v);
void svc_write_pose(svc_writer *w, const gk_hand_pose *v);
void svc_read_pose(svc_reader *r, gk_hand_pose *v);
void svc_write_stats(svc_writer *w, const gk_stats *v);
void svc_read_stats(svc_reader *r, gk_stats *v);
void svc_write_calibration_status(svc_writer *w, const gk_calibration_status *v);
void svc_read_calibration_status(svc_reader *r, gk_calibration_status *v);
void svc_write_calibration_report(svc_writer *w, const gk_calibration_report *v);
void svc_read_calibration_report(svc_reader *r, gk_calibration_report *v);
void svc_write_unit_detail(svc_writer *w, const gk_calibration_unit_detail *v);
void svc_read_unit_detail(svc_reader *r, gk_calibration_unit_detail *v);
void svc_write_calibration_info(svc_writer *w, const gk_calibration_info *v);
void svc_read_calibration_info(svc_reader *r, gk_calibration_info *v);
void svc_write_measurements(svc_writer *w, const gk_body_measurements *v);
void svc_read_measurements(svc_reader *r, gk_body_measurements *v);
void svc_write_geometry(svc_writer *w, const gk_hand_geometry *v);
void svc_read_geometry(svc_reader *r, gk_hand_geometry *v);

/* REQUEST arguments and REPLY payloads by operation (gk_service_proto_body.c). */
void svc_write_request_args(svc_writer *w, uint32_t op, const gk_svc_request_args *a);
void svc_read_request_args(svc_reader *r, uint32_t op, gk_svc_request_args *a);
/* 1 if the operation's REPLY may carry a payload. */
int svc_op_has_payload(uint32_t op);
void svc_write_reply_payload(svc_writer *w, uint32_t op, const gk_svc_reply *v);
void svc_read_reply_payload(svc_reader *r, uint32_t op, gk_svc_reply *v);

#ifdef __cplusplus
}
#endif

#endif
