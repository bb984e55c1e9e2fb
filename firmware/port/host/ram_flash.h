/* SPDX-License-Identifier: Apache-2.0 */
/* Two flash slots in RAM with NOR semantics (erase sets 0xFF, programming only clears bits),
 * and power-cut injection: after a budget of bytes an erase or program stops where it is, as a
 * supply dropping mid-operation does, and the flash refuses work until power is restored.
 * The host tests use it as the fake flash; the QEMU build uses it because QEMU's flash
 * controller is a stub (flash is read-only there). */
#ifndef GK_FW_RAM_FLASH_H
#define GK_FW_RAM_FLASH_H

#include <stdint.h>

#include "app/gk_fw_hal.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct gk_fw_ram_flash {
  uint8_t *mem; /**< 2 * slot_bytes bytes, owned by the caller. */
  uint32_t slot_bytes;
  int32_t power_budget; /**< Bytes still erased/programmed before the cut; < 0: no cut. */
  uint8_t powered;      /**< 0 after a cut, until gk_fw_ram_flash_power_on(). */
  uint8_t fail_program; /**< 1: every program reports a controller error (a worn sector). */
  uint32_t erases;      /**< Slot erases completed. */
  uint32_t programs;    /**< Program calls completed. */
} gk_fw_ram_flash;

/** Binds @p f to @p mem (2 * slot_bytes, set to the erased state) and fills @p out. */
void gk_fw_ram_flash_init(gk_fw_ram_flash *f, uint8_t *mem, uint32_t slot_bytes, gk_fw_flash *out);

/** Power comes back (the budget is cleared: no further cut). */
void gk_fw_ram_flash_power_on(gk_fw_ram_flash *f);

#ifdef __cplusplus
}
#endif

#endif
