/* SPDX-License-Identifier: Apache-2.0 */
/* Fuzz entry for the streaming decoder (STYLE.md practice 6). The same function runs under
 * libFuzzer (GK_FUZZ builds, target gk_protocol_fuzz) and from the googletest
 * fuzz_smoke_test.cpp in every build. It feeds arbitrary bytes and checks invariants that must
 * hold for any input:
 *  1. the decoder consumes all bytes and counts them (bytes_in == size);
 *  2. the result does not depend on how the bytes are chunked (one call vs. chunk sizes taken
 *     from the data): same packets, same counters;
 *  3. every delivered packet of a known type serializes again, and its serialization is a prefix
 *     of the packet bytes that arrived (fields are read from where they are written);
 *  4. counters are consistent: each frame_ok is delivered or malformed; skipped bytes and frames
 *     never exceed what arrived. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "protocol/fuzz_entry.h"
#include "protocol/gk_protocol.h"

/* FNV-1a over the bytes that identify a delivered packet. */
static uint64_t fnv(uint64_t h, const uint8_t *p, size_t n) {
  size_t i;
  for (i = 0; i < n; ++i) h = (h ^ p[i]) * UINT64_C(1099511628211);
  return h;
}

typedef struct run_result {
  gk_proto_decoder_stats stats;
  uint64_t hash;
  uint64_t packets;
  int failure;
} run_result;

static int check_packet(const gk_proto_decoder *d, const gk_proto_packet *p, uint64_t *hash) {
  uint8_t bytes[GK_PROTO_MAX_PACKET_BYTES];
  size_t n = 0;
  if (p->type == GK_PROTO_PKT_UNKNOWN) {
    const gk_proto_unknown *u = &p->body.unknown;
    uint8_t id[6];
    if (u->version == GK_PROTO_VERSION_MAJOR &&
        strcmp(gk_proto_packet_type_string(u->type), "UNKNOWN") != 0) {
      return 30; /* a known type of our version must not come out as unknown */
    }
    id[0] = u->version;
    id[1] = u->type;
    id[2] = u->has_token;
    id[3] = (uint8_t)(u->token & 0xFFu);
    id[4] = (uint8_t)(u->token >> 8);
    id[5] = (uint8_t)(u->payload_len & 0xFFu);
    *hash = fnv(*hash, id, sizeof id);
    return 0;
  }
  if (gk_proto_serialize(bytes, sizeof bytes, &n, p) != GK_PROTO_OK) return 31;
  /* d->decoded still holds the packet bytes (and CRC) of the frame just delivered. */
  if (memcmp(bytes, d->decoded, n) != 0) return 32;
  *hash = fnv(*hash, bytes, n);
  return 0;
}

static void run(run_result *r, const uint8_t *data, size_t size, int chunked) {
  static gk_proto_decoder d; /* 1 KiB; static keeps the fuzzer's stack small */
  gk_proto_packet packet;
  size_t at = 0, chunk_seed = size > 0 ? data[0] : 0;
  gk_proto_decoder_init(&d);
  r->hash = UINT64_C(14695981039346656037);
  r->packets = 0;
  r->failure = 0;
  while (at < size) {
    size_t n = size - at;
    const uint8_t *p;
    if (chunked) {
      /* Chunk sizes 1..64 from a tiny LCG seeded by the first byte. */
      chunk_seed = (chunk_seed * 1103515245u + 12345u) & 0x7FFFFFFFu;
      if (n > 1 + chunk_seed % 64u) n = 1 + chunk_seed % 64u;
    }
    p = data + at;
    at += n;
    while (gk_proto_decoder_next(&d, &p, &n, &packet)) {
      ++r->packets;
      if (r->failure == 0) r->failure = check_packet(&d, &packet, &r->hash);
    }
    if (n != 0 && r->failure == 0) r->failure = 1;
  }
  r->stats = d.stats;
}

int gk_proto_fuzz_one(const uint8_t *data, size_t size) {
  static run_result whole, pieces;
  const gk_proto_decoder_stats *s = &whole.stats;
  uint64_t zeros = 0;
  size_t i;
  for (i = 0; i < size; ++i) zeros += data[i] == 0;
  run(&whole, data, size, 0);
  if (whole.failure) return whole.failure;
  run(&pieces, data, size, 1);
  if (pieces.failure) return 100 + pieces.failure;
  if (s->bytes_in != size) return 2;
  if (memcmp(&whole.stats, &pieces.stats, sizeof whole.stats) != 0) return 3;
  if (whole.hash != pieces.hash || whole.packets != pieces.packets) return 4;
  if (s->packets_delivered != whole.packets) return 5;
  if (s->frames_ok != s->packets_delivered + s->malformed) return 6;
  if (s->unknown_types + s->version_mismatches > s->packets_delivered) return 7;
  if (s->bytes_skipped + zeros > size) return 8;
  /* Every frame outcome ends at a delimiter, except an oversize frame still being discarded. */
  if (s->frames_ok + s->crc_errors + s->framing_errors + s->empty_frames + s->oversize_frames >
      zeros + 1) {
    return 9;
  }
  return 0;
}

#ifdef GK_FUZZ_MAIN
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (gk_proto_fuzz_one(data, size) != 0) abort();
  return 0;
}
#endif
