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

#ifdef __cplusplus
}
#endif

#endif
