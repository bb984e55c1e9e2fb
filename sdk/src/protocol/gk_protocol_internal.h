/* SPDX-License-Identifier: Apache-2.0 */
/* Private helpers shared by the protocol's .c files; not part of gk_protocol.h's API. */
#ifndef GK_PROTOCOL_GK_PROTOCOL_INTERNAL_H
#define GK_PROTOCOL_GK_PROTOCOL_INTERNAL_H

#include "protocol/gk_protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

/* gk_proto_cobs_decode() without the argument checks and the scan for 0x00 bytes (same rule:
 * @p out equals @p in or does not overlap it): for the
 * streaming decoder, whose input is split at every 0x00 already. */
gk_proto_result gk_proto_cobs_decode_unchecked(uint8_t *out, size_t capacity, size_t *out_len,
                                               const uint8_t *in, size_t in_len);

/* gk_proto_crc32c() by the slicing-by-8 tables alone, whatever the processor has: what every
 * target without a CRC instruction runs (exposed so that the tests check it on any host). */
uint32_t gk_proto_crc32c_tables(uint32_t crc, const void *data, size_t len);

/* 1 when gk_proto_crc32c() takes the processor's CRC32 instruction (x86-64 with SSE4.2), else 0. */
int gk_proto_crc32c_uses_hardware(void);

#ifdef __cplusplus
}
#endif

#endif
