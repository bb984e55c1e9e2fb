/* SPDX-License-Identifier: Apache-2.0 */
/* CRC-32C (Castagnoli) for the wire protocol: reflected polynomial 0x82F63B78, init 0xFFFFFFFF,
 * xorout 0xFFFFFFFF, check value 0xE3069283 for "123456789" (docs/protocol.md "CRC").
 *
 * Slicing-by-8: eight bytes per step through eight 256-entry tables, about 1.5 cycles per byte
 * on the host instead of about 7 for the one-table loop, which is what lets the decoder reach its
 * 200 MB/s target. The input words are assembled from bytes (little-endian by construction), so
 * the code needs no alignment and behaves the same on any host and on the Cortex-M4. */
#include "protocol/gk_protocol.h"

#include "protocol/gk_crc32c_tables.h"

static uint32_t load_le32(const uint8_t *p) {
  return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

uint32_t gk_proto_crc32c(uint32_t crc, const void *data, size_t len) {
  const uint8_t *p = (const uint8_t *)data;
  uint32_t c = ~crc;
  if (p == NULL) return crc;
  while (len >= 8) {
    uint32_t lo = load_le32(p) ^ c;
    uint32_t hi = load_le32(p + 4);
    c = gk_crc32c_table[7][lo & 0xFFu] ^ gk_crc32c_table[6][(lo >> 8) & 0xFFu] ^
        gk_crc32c_table[5][(lo >> 16) & 0xFFu] ^ gk_crc32c_table[4][lo >> 24] ^
        gk_crc32c_table[3][hi & 0xFFu] ^ gk_crc32c_table[2][(hi >> 8) & 0xFFu] ^
        gk_crc32c_table[1][(hi >> 16) & 0xFFu] ^ gk_crc32c_table[0][hi >> 24];
    p += 8;
    len -= 8;
  }
  while (len > 0) {
    c = (c >> 8) ^ gk_crc32c_table[0][(c ^ *p) & 0xFFu];
    ++p;
    --len;
  }
  return ~c;
}
