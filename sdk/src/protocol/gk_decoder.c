/* SPDX-License-Identifier: Apache-2.0 */
/* The streaming frame decoder (docs/protocol.md "Decoder behaviour"). Bytes arrive in arbitrary
 * chunks; every 0x00 ends a frame, so after any corruption the decoder is back in step at the
 * next delimiter, at most one frame later. Frames that lie whole inside the caller's chunk are
 * decoded straight from it; only frames split across chunks are copied into the fixed buffer. */
#include <string.h>

#include "protocol/gk_protocol.h"
#include "protocol/gk_protocol_internal.h"

enum {
  STATE_HUNTING = 0,   /* before the first delimiter: bytes are skipped, not errors */
  STATE_IN_FRAME = 1,  /* collecting bytes of a frame */
  STATE_DISCARDING = 2 /* the frame grew past the limit: skip to the next delimiter */
};

/* Longest COBS body (between delimiters) of a packet plus CRC that fits the limits. */
#define MAX_BODY_BYTES GK_PROTO_COBS_MAX_ENCODED(GK_PROTO_MAX_PACKET_BYTES + GK_PROTO_CRC_BYTES)

void gk_proto_decoder_init(gk_proto_decoder *decoder) {
  if (decoder == NULL) return;
  memset(&decoder->stats, 0, sizeof decoder->stats);
  decoder->last_seq = 0;
  decoder->have_seq = 0;
  decoder->last_malformed_type = 0;
  decoder->last_malformed_result = 0;
  decoder->state = STATE_HUNTING;
  decoder->len = 0;
}

void gk_proto_decoder_reset_sequence(gk_proto_decoder *decoder) {
  if (decoder != NULL) decoder->have_seq = 0;
}

void gk_proto_decoder_finish(gk_proto_decoder *decoder) {
  if (decoder == NULL) return;
  if (decoder->state == STATE_IN_FRAME && decoder->len > 0) {
    decoder->stats.framing_errors++;
    decoder->stats.bytes_skipped += decoder->len;
  }
  decoder->len = 0;
  decoder->state = STATE_HUNTING;
}

static void track_sequence(gk_proto_decoder *d, uint32_t seq) {
  if (d->have_seq) {
    /* Unsigned difference: wrap-around from 0xFFFFFFFF to 0 is an ordinary step. A jump of
     * less than 2^31 is lost frames; a larger one is a jump backwards (the device restarted). */
    uint32_t delta = seq - (d->last_seq + 1u);
    if (delta != 0) {
      if (delta < 0x80000000u) {
        d->stats.seq_gaps++;
        d->stats.seq_missing += delta;
      } else {
        d->stats.seq_restarts++;
      }
    }
  }
  d->last_seq = seq;
  d->have_seq = 1;
}

/* Decodes one frame body (the bytes between two delimiters). Returns 1 when @p out holds a
 * packet to deliver. */
static int process_body(gk_proto_decoder *d, const uint8_t *body, size_t body_len,
                        gk_proto_packet *out) {
  size_t n = 0;
  size_t packet_len;
  gk_proto_result r;
  if (body_len == 0) {
    d->stats.empty_frames++;
    return 0;
  }
  if (body_len > MAX_BODY_BYTES) {
    d->stats.oversize_frames++;
    d->stats.bytes_skipped += body_len;
    return 0;
  }
  r = gk_proto_cobs_decode_unchecked(d->decoded, sizeof d->decoded, &n, body, body_len);
  if (r != GK_PROTO_OK || n < GK_PROTO_PACKET_HEADER_BYTES + GK_PROTO_CRC_BYTES) {
    d->stats.framing_errors++;
    d->stats.bytes_skipped += body_len;
    return 0;
  }
  packet_len = n - GK_PROTO_CRC_BYTES;
  if (packet_len > GK_PROTO_MAX_PACKET_BYTES) {
    d->stats.oversize_frames++;
    d->stats.bytes_skipped += body_len;
    return 0;
  }
  {
    const uint8_t *c = d->decoded + packet_len;
    uint32_t crc_wire =
        (uint32_t)c[0] | ((uint32_t)c[1] << 8) | ((uint32_t)c[2] << 16) | ((uint32_t)c[3] << 24);
    if (gk_proto_crc32c(0, d->decoded, packet_len) != crc_wire) {
      d->stats.crc_errors++;
      d->stats.bytes_skipped += body_len;
      return 0;
    }
  }
  d->stats.frames_ok++;
  r = gk_proto_parse(out, d->decoded, packet_len);
  switch (r) {
    case GK_PROTO_OK:
      if (out->type == GK_PROTO_PKT_RAW_SAMPLES) {
        track_sequence(d, out->body.raw.seq);
      } else if (out->type == GK_PROTO_PKT_COMPACT_SAMPLES) {
        track_sequence(d, out->body.compact.seq);
      } else if (out->type == GK_PROTO_PKT_DEVICE_INFO && out->body.device_info.token == 0) {
        d->have_seq = 0; /* unsolicited: the device (re)booted and counts from its start again */
      }
      break;
    case GK_PROTO_ERR_VERSION:
      d->stats.version_mismatches++;
      break;
    case GK_PROTO_ERR_UNKNOWN_TYPE:
      d->stats.unknown_types++;
      break;
    default:
      d->stats.malformed++;
      d->last_malformed_type = d->decoded[1]; /* parse reached the type: at least 6 bytes */
      d->last_malformed_result = (int8_t)r;
      return 0;
  }
  d->stats.packets_delivered++;
  return 1;
}

int gk_proto_decoder_next(gk_proto_decoder *decoder, const uint8_t **bytes, size_t *len,
                          gk_proto_packet *out) {
  gk_proto_decoder *d = decoder;
  const uint8_t *p;
  size_t n;
  if (d == NULL || bytes == NULL || len == NULL || out == NULL) return 0;
  p = *bytes;
  n = *len;
  if (p == NULL) n = 0;
  while (n > 0) {
    const uint8_t *z = (const uint8_t *)memchr(p, 0, n);
    size_t run = z != NULL ? (size_t)(z - p) : n; /* bytes before the delimiter */
    size_t consumed = z != NULL ? run + 1 : n;
    int got = 0;
    d->stats.bytes_in += consumed;
    if (d->state != STATE_IN_FRAME) {
      d->stats.bytes_skipped += run;
      if (z != NULL) {
        d->state = STATE_IN_FRAME;
        d->len = 0;
      }
    } else if (z == NULL) {
      /* The frame continues past this chunk: keep it, unless it is already too long. */
      if ((size_t)d->len + run > MAX_BODY_BYTES) {
        d->stats.oversize_frames++;
        d->stats.bytes_skipped += (size_t)d->len + run;
        d->state = STATE_DISCARDING;
        d->len = 0;
      } else {
        memcpy(d->buf + d->len, p, run);
        d->len = (uint16_t)(d->len + run);
      }
    } else if (d->len == 0) {
      got = process_body(d, p, run, out); /* whole frame inside the chunk: no copy */
    } else if ((size_t)d->len + run > MAX_BODY_BYTES) {
      d->stats.oversize_frames++;
      d->stats.bytes_skipped += (size_t)d->len + run;
      d->len = 0;
    } else {
      memcpy(d->buf + d->len, p, run);
      got = process_body(d, d->buf, (size_t)d->len + run, out);
      d->len = 0;
    }
    p += consumed;
    n -= consumed;
    if (got) {
      *bytes = p;
      *len = n;
      return 1;
    }
  }
  *bytes = p;
  *len = 0;
  return 0;
}

size_t gk_proto_decoder_push(gk_proto_decoder *decoder, const uint8_t *bytes, size_t len,
                             gk_proto_packet_callback callback, void *payload) {
  gk_proto_packet packet;
  size_t delivered = 0;
  while (gk_proto_decoder_next(decoder, &bytes, &len, &packet)) {
    ++delivered;
    if (callback != NULL) callback(&packet, payload);
  }
  return delivered;
}
