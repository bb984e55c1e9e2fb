/* SPDX-License-Identifier: Apache-2.0 */
/* The service protocol's field primitives (docs/service-protocol.md "Fields"): the byte writer
 * and reader every field goes through, with explicit little-endian shifts, and the string rule
 * (u16 length, bytes ending with the only NUL, valid UTF-8). Floats travel as their IEEE-754 bits
 * (memcpy to an integer of the same size): a NaN's payload and a negative zero arrive unchanged.
 * The first failure is kept with the field's name; later calls do nothing. */
#include <string.h>

#include "protocol/gk_service_proto_internal.h"

/* ---- writer ------------------------------------------------------------------------------ */

void gk_svc_w_fail(gk_svc_writer *w, gk_svc_result err, const char *field) {
  if (w->err != GK_SVC_OK) return;
  w->err = err;
  w->field = field;
}

static uint8_t *w_room(gk_svc_writer *w, size_t n) {
  uint8_t *at;
  if (w->err != GK_SVC_OK) return NULL;
  if (w->capacity - w->n < n) {
    gk_svc_w_fail(w, GK_SVC_ERR_BUFFER_TOO_SMALL, "");
    return NULL;
  }
  at = w->p + w->n;
  w->n += n;
  return at;
}

void gk_svc_w8(gk_svc_writer *w, uint32_t v) {
  uint8_t *p = w_room(w, 1);
  if (p != NULL) p[0] = (uint8_t)(v & 0xFFu);
}

void gk_svc_w16(gk_svc_writer *w, uint32_t v) {
  uint8_t *p = w_room(w, 2);
  if (p == NULL) return;
  p[0] = (uint8_t)(v & 0xFFu);
  p[1] = (uint8_t)((v >> 8) & 0xFFu);
}

void gk_svc_w32(gk_svc_writer *w, uint32_t v) {
  uint8_t *p = w_room(w, 4);
  int i;
  if (p == NULL) return;
  for (i = 0; i < 4; ++i) p[i] = (uint8_t)((v >> (8 * i)) & 0xFFu);
}

void gk_svc_w64(gk_svc_writer *w, uint64_t v) {
  uint8_t *p = w_room(w, 8);
  int i;
  if (p == NULL) return;
  for (i = 0; i < 8; ++i) p[i] = (uint8_t)((v >> (8 * i)) & 0xFFu);
}

/* Signed to unsigned is modular in C: the two's complement bits. (The readers go back without
 * the implementation-defined unsigned-to-signed conversion.) */
void gk_svc_wi32(gk_svc_writer *w, int32_t v) { gk_svc_w32(w, (uint32_t)v); }

void gk_svc_wi64(gk_svc_writer *w, int64_t v) { gk_svc_w64(w, (uint64_t)v); }

void gk_svc_wf32(gk_svc_writer *w, float v) {
  uint32_t bits;
  memcpy(&bits, &v, sizeof bits);
  gk_svc_w32(w, bits);
}

void gk_svc_wf64(gk_svc_writer *w, double v) {
  uint64_t bits;
  memcpy(&bits, &v, sizeof bits);
  gk_svc_w64(w, bits);
}

void gk_svc_wf32s(gk_svc_writer *w, const float *v, size_t count) {
  size_t i;
  for (i = 0; i < count; ++i) gk_svc_wf32(w, v[i]);
}

void gk_svc_wenum(gk_svc_writer *w, uint32_t v, uint32_t max, const char *field) {
  if (v > max) {
    gk_svc_w_fail(w, GK_SVC_ERR_ENUM, field);
    return;
  }
  gk_svc_w8(w, v);
}

void gk_svc_wbool(gk_svc_writer *w, uint32_t v, const char *field) {
  if (v > 1u) {
    gk_svc_w_fail(w, GK_SVC_ERR_FIELD, field);
    return;
  }
  gk_svc_w8(w, v);
}

void gk_svc_wresult(gk_svc_writer *w, int32_t v, const char *field) {
  if (v > 0) {
    gk_svc_w_fail(w, GK_SVC_ERR_ENUM, field);
    return;
  }
  gk_svc_wi32(w, v);
}

void gk_svc_wstr(gk_svc_writer *w, const char *s, size_t capacity, const char *field) {
  size_t n = 0;
  uint8_t *p;
  if (w->err != GK_SVC_OK) return;
  while (n < capacity && s[n] != '\0') ++n;
  if (n == capacity || n + 1 > 0xFFFFu) {
    gk_svc_w_fail(w, GK_SVC_ERR_STRING, field); /* not NUL-terminated within its field */
    return;
  }
  if (!gk_svc_utf8_valid((const uint8_t *)s, n)) {
    gk_svc_w_fail(w, GK_SVC_ERR_STRING, field);
    return;
  }
  gk_svc_w16(w, (uint32_t)(n + 1));
  p = w_room(w, n + 1);
  if (p != NULL) memcpy(p, s, n + 1);
}

/* ---- reader ------------------------------------------------------------------------------ */

void gk_svc_r_fail(gk_svc_reader *r, gk_svc_result err, const char *field) {
  if (r->err != GK_SVC_OK) return;
  r->err = err;
  r->field = field;
  r->err_pos = r->pos;
}

static const uint8_t *r_take(gk_svc_reader *r, size_t n, const char *field) {
  const uint8_t *at;
  if (r->err != GK_SVC_OK) return NULL;
  if (r->len - r->pos < n) {
    gk_svc_r_fail(r, GK_SVC_ERR_LENGTH, field); /* the bytes end inside this field */
    return NULL;
  }
  at = r->p + r->pos;
  r->pos += n;
  return at;
}

uint32_t gk_svc_r8(gk_svc_reader *r, const char *field) {
  const uint8_t *p = r_take(r, 1, field);
  return p != NULL ? p[0] : 0u;
}

uint32_t gk_svc_r16(gk_svc_reader *r, const char *field) {
  const uint8_t *p = r_take(r, 2, field);
  return p != NULL ? (uint32_t)p[0] | ((uint32_t)p[1] << 8) : 0u;
}

uint32_t gk_svc_r32(gk_svc_reader *r, const char *field) {
  const uint8_t *p = r_take(r, 4, field);
  uint32_t v = 0;
  int i;
  if (p == NULL) return 0u;
  for (i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

uint64_t gk_svc_r64(gk_svc_reader *r, const char *field) {
  const uint8_t *p = r_take(r, 8, field);
  uint64_t v = 0;
  int i;
  if (p == NULL) return 0u;
  for (i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

int32_t gk_svc_ri32(gk_svc_reader *r, const char *field) {
  uint32_t u = gk_svc_r32(r, field);
  return u <= 0x7FFFFFFFu ? (int32_t)u : -(int32_t)(~u) - 1;
}

int64_t gk_svc_ri64(gk_svc_reader *r, const char *field) {
  uint64_t u = gk_svc_r64(r, field);
  return u <= 0x7FFFFFFFFFFFFFFFu ? (int64_t)u : -(int64_t)(~u) - 1;
}

float gk_svc_rf32(gk_svc_reader *r, const char *field) {
  uint32_t bits = gk_svc_r32(r, field);
  float v;
  memcpy(&v, &bits, sizeof v);
  return v;
}

double gk_svc_rf64(gk_svc_reader *r, const char *field) {
  uint64_t bits = gk_svc_r64(r, field);
  double v;
  memcpy(&v, &bits, sizeof v);
  return v;
}

void gk_svc_rf32s(gk_svc_reader *r, float *out, size_t count, const char *field) {
  size_t i;
  for (i = 0; i < count; ++i) out[i] = gk_svc_rf32(r, field);
}

uint8_t gk_svc_renum(gk_svc_reader *r, uint32_t max, const char *field) {
  size_t at = r->pos;
  uint32_t v = gk_svc_r8(r, field);
  if (v > max && r->err == GK_SVC_OK) {
    r->pos = at;
    gk_svc_r_fail(r, GK_SVC_ERR_ENUM, field);
    r->pos = at + 1;
    return 0;
  }
  return (uint8_t)v;
}

uint8_t gk_svc_rbool(gk_svc_reader *r, const char *field) {
  size_t at = r->pos;
  uint32_t v = gk_svc_r8(r, field);
  if (v > 1u && r->err == GK_SVC_OK) {
    r->pos = at;
    gk_svc_r_fail(r, GK_SVC_ERR_FIELD, field);
    r->pos = at + 1;
    return 0;
  }
  return (uint8_t)v;
}

int32_t gk_svc_rresult(gk_svc_reader *r, const char *field) {
  size_t at = r->pos;
  int32_t v = gk_svc_ri32(r, field);
  if (v > 0 && r->err == GK_SVC_OK) {
    r->pos = at;
    gk_svc_r_fail(r, GK_SVC_ERR_ENUM, field);
    r->pos = at + 4;
    return 0;
  }
  return v;
}

void gk_svc_rstr(gk_svc_reader *r, char *out, size_t capacity, const char *field) {
  size_t at = r->pos;
  size_t n = gk_svc_r16(r, field);
  const uint8_t *p;
  out[0] = '\0';
  if (r->err != GK_SVC_OK) return;
  if (n == 0 || n > capacity) {
    r->pos = at;
    gk_svc_r_fail(r, GK_SVC_ERR_STRING, field); /* empty (no NUL) or longer than its field */
    return;
  }
  p = r_take(r, n, field);
  if (p == NULL) return;
  if (p[n - 1] != 0 || memchr(p, 0, n - 1) != NULL || !gk_svc_utf8_valid(p, n - 1)) {
    r->pos = at;
    gk_svc_r_fail(r, GK_SVC_ERR_STRING, field);
    return;
  }
  memcpy(out, p, n);
}

int gk_svc_utf8_valid(const uint8_t *s, size_t n) {
  size_t i = 0;
  while (i < n) {
    uint32_t c = s[i];
    size_t len;
    uint32_t cp, min;
    size_t k;
    if (c < 0x80u) {
      ++i;
      continue;
    }
    if (c >= 0xC2u && c <= 0xDFu) {
      len = 2;
      cp = c & 0x1Fu;
      min = 0x80u;
    } else if (c >= 0xE0u && c <= 0xEFu) {
      len = 3;
      cp = c & 0x0Fu;
      min = 0x800u;
    } else if (c >= 0xF0u && c <= 0xF4u) {
      len = 4;
      cp = c & 0x07u;
      min = 0x10000u;
    } else {
      return 0; /* a continuation byte, an overlong lead (C0, C1) or F5..FF */
    }
    if (n - i < len) return 0;
    for (k = 1; k < len; ++k) {
      if ((s[i + k] & 0xC0u) != 0x80u) return 0;
      cp = (cp << 6) | (s[i + k] & 0x3Fu);
    }
    if (cp < min || cp > 0x10FFFFu || (cp >= 0xD800u && cp <= 0xDFFFu)) return 0;
    i += len;
  }
  return 1;
}
