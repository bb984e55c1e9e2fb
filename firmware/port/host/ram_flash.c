/* SPDX-License-Identifier: Apache-2.0 */
#include "port/host/ram_flash.h"

#include <string.h>

/* Consumes one byte of the power budget; 0 when the supply is gone. */
static int spend(gk_fw_ram_flash *f) {
  if (!f->powered) return 0;
  if (f->power_budget < 0) return 1;
  if (f->power_budget == 0) {
    f->powered = 0;
    return 0;
  }
  --f->power_budget;
  return 1;
}

static gk_fw_flash_result rf_read(void *ctx, uint32_t slot, uint32_t offset, void *out,
                                  size_t len) {
  gk_fw_ram_flash *f = (gk_fw_ram_flash *)ctx;
  if (slot > 1 || offset > f->slot_bytes || len > f->slot_bytes - offset) {
    return GK_FW_FLASH_ERR_RANGE;
  }
  memcpy(out, f->mem + slot * f->slot_bytes + offset, len);
  return GK_FW_FLASH_OK;
}

static gk_fw_flash_result rf_erase(void *ctx, uint32_t slot) {
  gk_fw_ram_flash *f = (gk_fw_ram_flash *)ctx;
  uint32_t i;
  if (slot > 1) return GK_FW_FLASH_ERR_RANGE;
  /* A cut mid-erase leaves the sector part erased, part old: the budget counts bytes. */
  for (i = 0; i < f->slot_bytes; ++i) {
    if (!spend(f)) return GK_FW_FLASH_ERR_WRITE;
    f->mem[slot * f->slot_bytes + i] = 0xFFu;
  }
  ++f->erases;
  return GK_FW_FLASH_OK;
}

static gk_fw_flash_result rf_program(void *ctx, uint32_t slot, uint32_t offset, const void *data,
                                     size_t len) {
  gk_fw_ram_flash *f = (gk_fw_ram_flash *)ctx;
  const uint8_t *d = (const uint8_t *)data;
  size_t i;
  if (slot > 1 || offset > f->slot_bytes || len > f->slot_bytes - offset) {
    return GK_FW_FLASH_ERR_RANGE;
  }
  if (f->fail_program) return GK_FW_FLASH_ERR_WRITE;
  for (i = 0; i < len; ++i) {
    if (!spend(f)) return GK_FW_FLASH_ERR_WRITE;
    f->mem[slot * f->slot_bytes + offset + i] &= d[i]; /* NOR: bits only go 1 -> 0 */
  }
  ++f->programs;
  return GK_FW_FLASH_OK;
}

void gk_fw_ram_flash_init(gk_fw_ram_flash *f, uint8_t *mem, uint32_t slot_bytes, gk_fw_flash *out) {
  memset(f, 0, sizeof *f);
  f->mem = mem;
  f->slot_bytes = slot_bytes;
  f->power_budget = -1;
  f->powered = 1;
  memset(mem, 0xFF, 2u * (size_t)slot_bytes);
  out->slot_bytes = slot_bytes;
  out->read = rf_read;
  out->erase = rf_erase;
  out->program = rf_program;
  out->ctx = f;
}

void gk_fw_ram_flash_power_on(gk_fw_ram_flash *f) {
  f->powered = 1;
  f->power_budget = -1;
}
