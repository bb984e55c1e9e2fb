/* SPDX-License-Identifier: Apache-2.0 */
/* ARM semihosting (ARM IHI 0088: SYS_WRITE0 0x04, SYS_EXIT_EXTENDED 0x20), for on-target tests
 * in QEMU started with -semihosting-config enable=on,target=native. On a board without a
 * debugger attached the BKPT would fault: only test images use this. */
#ifndef GK_FW_SEMIHOST_H
#define GK_FW_SEMIHOST_H

#include <stdint.h>

void gk_fw_semihost_write(const char *text);
/** Ends the emulator with @p code as its exit status. */
void gk_fw_semihost_exit(uint32_t code) __attribute__((noreturn));

#endif
