/* SPDX-License-Identifier: Apache-2.0 */
#include "port/qemu/semihost.h"

static uint32_t semihost_call(uint32_t op, const void *arg) {
  register uint32_t r0 __asm("r0") = op;
  register const void *r1 __asm("r1") = arg;
  __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

void gk_fw_semihost_write(const char *text) { (void)semihost_call(0x04u, text); }

void gk_fw_semihost_exit(uint32_t code) {
  /* ADP_Stopped_ApplicationExit with a subcode: the emulator's exit status. */
  const uint32_t block[2] = {0x20026u, code};
  (void)semihost_call(0x20u, block);
  for (;;) {
  }
}
