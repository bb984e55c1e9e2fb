/* SPDX-License-Identifier: Apache-2.0 */
/* The service protocol's streaming decoder (docs/service-protocol.md "Decoder"), built like the
 * glove protocol's (gk_decoder.c): every 0x00 ends a frame, so after any corruption the decoder
 * is in step at the next delimiter; frames that lie whole in the caller's chunk are decoded from
 * it, only split ones are copied. COBS and CRC are the glove protocol's functions. */
#include <string.h>

#include "protocol/gk_protocol.h"
#include "protocol/gk_protocol_internal.h"
#include "protocol/gk_service_proto.h"

/* ---- streaming decoder --------------------------------------------------------------------- */

enum { STATE_HUNTING = 0, STATE_IN_FRAME = 1, STATE_DISCARDING = 2 };

/* Longest COBS body (between delimiters) of a packet plus CRC within the limit. */
#define MAX_BODY_BYTES GK_PROTO_COBS_MAX_ENCODED(GK_SVC_MAX_PACKET_BYTES + GK_SVC_CRC_BYTES)

void gk_svc_decoder_init(gk_svc_decoder *decoder, gk_svc_role receiver) {
  if (decoder == NULL) return;
  memset(&decoder->stats, 0, sizeof decoder->stats);
  decoder->role = (uint8_t)receiver;
  decoder->state = STATE_HUNTING;
  decoder->len = 0;
}

int gk_svc_decoder_finish(gk_svc_decoder *decoder) {
  int partial;
  if (decoder == NULL) return 0;
  partial = decoder->state == STATE_IN_FRAME && decoder->len > 0;
  if (partial) decoder->stats.bytes_skipped += decoder->len;
  decoder->len = 0;
  decoder->state = STATE_HUNTING;
  return partial;
}

static void count_refusal(gk_svc_decoder *d, gk_svc_result r, size_t body_len) {
  d->stats.refused++;
  d->stats.bytes_skipped += body_len;
  switch (r) {
    case GK_SVC_ERR_CRC:
      d->stats.crc_errors++;
      break;
    case GK_SVC_ERR_COBS:
      d->stats.cobs_errors++;
      break;
    case GK_SVC_ERR_TOO_LONG:
      d->stats.too_long++;
      break;
    case GK_SVC_ERR_UNKNOWN_TYPE:
    case GK_SVC_ERR_UNKNOWN_OP:
      d->stats.unknown_types++;
      break;
    case GK_SVC_ERR_VERSION:
      d->stats.version_errors++;
      break;
    default:
      d->stats.invalid++;
      break;
  }
}

static gk_svc_next refuse(gk_svc_decoder *d, gk_svc_error *error, gk_svc_result r,
                          size_t body_len) {
  count_refusal(d, r, body_len);
  if (error != NULL) {
    memset(error, 0, sizeof *error);
    error->result = r;
    error->field = "";
  }
  return GK_SVC_NEXT_REFUSED;
}

/* One frame body (the bytes between two delimiters). */
static gk_svc_next process_body(gk_svc_decoder *d, const uint8_t *body, size_t body_len,
                                gk_svc_message *out, gk_svc_error *error) {
  size_t n = 0;
  size_t packet_len;
  gk_svc_result r;
  uint32_t crc_wire;
  const uint8_t *c;
  if (body_len == 0) {
    d->stats.empty_frames++;
    return GK_SVC_NEXT_NONE;
  }
  if (body_len > MAX_BODY_BYTES) return refuse(d, error, GK_SVC_ERR_TOO_LONG, body_len);
  if (gk_proto_cobs_decode_unchecked(d->decoded, sizeof d->decoded, &n, body, body_len) !=
          GK_PROTO_OK ||
      n < GK_SVC_HEADER_BYTES + GK_SVC_CRC_BYTES) {
    return refuse(d, error, GK_SVC_ERR_COBS, body_len);
  }
  packet_len = n - GK_SVC_CRC_BYTES;
  if (packet_len > GK_SVC_MAX_PACKET_BYTES) return refuse(d, error, GK_SVC_ERR_TOO_LONG, body_len);
  c = d->decoded + packet_len;
  crc_wire =
      (uint32_t)c[0] | ((uint32_t)c[1] << 8) | ((uint32_t)c[2] << 16) | ((uint32_t)c[3] << 24);
  if (gk_proto_crc32c(0, d->decoded, packet_len) != crc_wire) {
    return refuse(d, error, GK_SVC_ERR_CRC, body_len);
  }
  {
    gk_svc_error local;
    gk_svc_error *e = error != NULL ? error : &local;
    r = gk_svc_parse(out, e, d->decoded, packet_len, (gk_svc_role)d->role);
    if (r != GK_SVC_OK) {
      count_refusal(d, r, body_len);
      return GK_SVC_NEXT_REFUSED;
    }
  }
  d->stats.messages++;
  return GK_SVC_NEXT_MESSAGE;
}

gk_svc_next gk_svc_decoder_next(gk_svc_decoder *decoder, const uint8_t **bytes, size_t *len,
                                gk_svc_message *out, gk_svc_error *error) {
  gk_svc_decoder *d = decoder;
  const uint8_t *p;
  size_t n;
  if (d == NULL || bytes == NULL || len == NULL || out == NULL) return GK_SVC_NEXT_NONE;
  p = *bytes;
  n = *len;
  if (p == NULL) n = 0;
  while (n > 0) {
    const uint8_t *z = (const uint8_t *)memchr(p, 0, n);
    size_t run = z != NULL ? (size_t)(z - p) : n; /* bytes before the delimiter */
    size_t consumed = z != NULL ? run + 1 : n;
    gk_svc_next got = GK_SVC_NEXT_NONE;
    d->stats.bytes_in += consumed;
    if (d->state == STATE_HUNTING) {
      d->stats.bytes_skipped += run;
      if (z != NULL) {
        d->state = STATE_IN_FRAME;
        d->len = 0;
      }
    } else if (d->state == STATE_DISCARDING) {
      d->stats.bytes_skipped += run;
      if (z != NULL) {
        d->state = STATE_IN_FRAME; /* the oversize frame ends here; it was refused already */
        d->len = 0;
      }
    } else if (z == NULL) {
      /* The frame goes on past this chunk: keep it, unless it is already too long. */
      if ((size_t)d->len + run > MAX_BODY_BYTES) {
        got = refuse(d, error, GK_SVC_ERR_TOO_LONG, (size_t)d->len + run);
        d->state = STATE_DISCARDING;
        d->len = 0;
      } else {
        memcpy(d->buf + d->len, p, run);
        d->len += (uint32_t)run;
      }
    } else if (d->len == 0) {
      got = process_body(d, p, run, out, error); /* whole frame inside the chunk: no copy */
    } else if ((size_t)d->len + run > MAX_BODY_BYTES) {
      got = refuse(d, error, GK_SVC_ERR_TOO_LONG, (size_t)d->len + run);
      d->len = 0;
    } else {
      memcpy(d->buf + d->len, p, run);
      got = process_body(d, d->buf, (size_t)d->len + run, out, error);
      d->len = 0;
    }
    p += consumed;
    n -= consumed;
    if (got != GK_SVC_NEXT_NONE) {
      *bytes = p;
      *len = n;
      return got;
    }
  }
  *bytes = p;
  *len = 0;
  return GK_SVC_NEXT_NONE;
}
