/* SPDX-License-Identifier: Apache-2.0 */
/* The decoder fuzz entry shared by the libFuzzer target and the googletest smoke run. */
#ifndef GK_TESTS_PROTOCOL_FUZZ_ENTRY_H
#define GK_TESTS_PROTOCOL_FUZZ_ENTRY_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Runs the decoder over @p data twice (whole and chunked) and checks its invariants.
 * Returns 0 when they all hold, otherwise the number of the first broken one. */
int gk_proto_fuzz_one(const uint8_t *data, size_t size);

#ifdef __cplusplus
}
#endif

#endif
