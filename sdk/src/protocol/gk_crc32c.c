/* SPDX-License-Identifier: Apache-2.0 */
/* CRC-32C (Castagnoli) for the wire protocol: reflected polynomial 0x82F63B78, init 0xFFFFFFFF,
 * xorout 0xFFFFFFFF, check value 0xE3069283 for "123456789" (docs/protocol.md "CRC").
 *
 * Slicing-by-8: eight bytes per step through eight 256-entry tables, about 1.5 cycles per byte
 * on the host instead of about 7 for the one-table loop, which is what lets the decoder reach its
 * 200 MB/s target. The input words are assembled from bytes (little-endian by construction), so
 * the code needs no alignment and behaves the same on any host and on the Cortex-M4.
 *
 * On x86-64 the SSE4.2 instruction CRC32 computes this very CRC (its polynomial is Castagnoli's),
 * eight bytes per instruction: where the processor has it (asked once with CPUID, so the SDK still
 * runs on a processor without it) gk_proto_crc32c() takes it, a tenth of the tables' time
 * (BM_Crc32c; docs/protocol.md "CRC"). CPUID comes from the compiler's <cpuid.h>, inline
 * assembly: the stage still links nothing beyond the memory functions (protocol.no_heap). The
 * firmware and every other target compile the tables alone. */
#include "protocol/gk_protocol.h"
#include "protocol/gk_protocol_internal.h"

#include "protocol/gk_crc32c_tables.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <cpuid.h>
#include <nmmintrin.h>
#include <string.h>
#define GK_CRC32C_HAVE_SSE42 1
#endif

static uint32_t load_le32(const uint8_t *p) {
  return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

uint32_t gk_proto_crc32c_tables(uint32_t crc, const void *data, size_t len) {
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

#ifdef GK_CRC32C_HAVE_SSE42
/* The same CRC by the CRC32 instruction. x86-64 is little-endian and allows unaligned loads;
 * memcpy is the portable way to write one (it compiles to a plain load). */
__attribute__((target("sse4.2"))) static uint32_t crc32c_sse42(uint32_t crc, const uint8_t *p,
                                                               size_t len) {
  uint64_t c = (uint32_t)~crc;
  while (len >= 8) {
    uint64_t word;
    memcpy(&word, p, sizeof word);
    c = _mm_crc32_u64(c, word);
    p += 8;
    len -= 8;
  }
  {
    uint32_t c32 = (uint32_t)c;
    while (len > 0) {
      c32 = _mm_crc32_u8(c32, *p);
      ++p;
      --len;
    }
    return ~c32;
  }
}
#endif

#ifdef GK_CRC32C_HAVE_SSE42
/* 1: the processor has SSE4.2 (CPUID leaf 1, ECX bit 20), 0: not, -1: not asked yet. Asked once:
 * CPUID is slow (in a virtual machine a trap to the hypervisor). Threads that race on the first
 * call store the same value; the relaxed atomic builtins make that race well defined. */
static int have_sse42 = -1;

static int sse42_available(void) {
  int have = __atomic_load_n(&have_sse42, __ATOMIC_RELAXED);
  if (have < 0) {
    unsigned eax = 0, ebx = 0, ecx = 0, edx = 0;
    have = __get_cpuid(1, &eax, &ebx, &ecx, &edx) && (ecx & (1u << 20)) != 0 ? 1 : 0;
    __atomic_store_n(&have_sse42, have, __ATOMIC_RELAXED);
  }
  return have;
}
#endif

int gk_proto_crc32c_uses_hardware(void) {
#ifdef GK_CRC32C_HAVE_SSE42
  return sse42_available();
#else
  return 0;
#endif
}

uint32_t gk_proto_crc32c(uint32_t crc, const void *data, size_t len) {
  if (data == NULL) return crc;
#ifdef GK_CRC32C_HAVE_SSE42
  if (sse42_available()) return crc32c_sse42(crc, (const uint8_t *)data, len);
#endif
  return gk_proto_crc32c_tables(crc, data, len);
}
