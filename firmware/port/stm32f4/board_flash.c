/* SPDX-License-Identifier: Apache-2.0 */
/* Flash program/erase through the STM32F4 flash interface (RM0090 3.6): unlock with the two
 * keys, sector erase (SER + SNB + STRT), byte programming (PG, PSIZE x8: valid at any supply
 * voltage and any alignment). */
#include "port/stm32f4/board_flash.h"

#include <string.h>

#include "port/stm32f4/regs.h"

#define SLOT_BYTES (128u * 1024u)
#define FIRST_SECTOR 10u
static const uint32_t k_slot_addr[2] = {0x080C0000u, 0x080E0000u};

/* A 128 KiB sector erase takes 1-2 s typical, 4 s worst (datasheet): about 5 s of spins at
 * 168 MHz, so a broken controller cannot hang the device. */
#define BSY_SPINS 200000000u

static int wait_idle(void) {
  uint32_t n;
  for (n = 0; n < BSY_SPINS && (FLASH_SR & FLASH_SR_BSY); ++n) {
  }
  if (FLASH_SR & FLASH_SR_BSY) return -1;
  if (FLASH_SR & FLASH_SR_ERRORS) {
    FLASH_SR = FLASH_SR_ERRORS; /* write 1 to clear */
    return -1;
  }
  return 0;
}

static void unlock(void) {
  if (FLASH_CR & FLASH_CR_LOCK) {
    FLASH_KEYR = FLASH_KEY1;
    FLASH_KEYR = FLASH_KEY2;
  }
}

static void lock(void) { FLASH_CR |= FLASH_CR_LOCK; }

static gk_fw_flash_result bf_read(void *ctx, uint32_t slot, uint32_t offset, void *out,
                                  size_t len) {
  (void)ctx;
  if (slot > 1 || offset > SLOT_BYTES || len > SLOT_BYTES - offset) return GK_FW_FLASH_ERR_RANGE;
  memcpy(out, (const void *)(uintptr_t)(k_slot_addr[slot] + offset), len);
  return GK_FW_FLASH_OK;
}

static gk_fw_flash_result bf_erase(void *ctx, uint32_t slot) {
  int r;
  (void)ctx;
  if (slot > 1) return GK_FW_FLASH_ERR_RANGE;
  unlock();
  r = wait_idle();
  if (r == 0) {
    FLASH_CR = FLASH_CR_SER | ((FIRST_SECTOR + slot) << FLASH_CR_SNB_SHIFT) | FLASH_CR_PSIZE_X32;
    FLASH_CR |= FLASH_CR_STRT;
    r = wait_idle();
    FLASH_CR = 0;
  }
  lock();
  return r == 0 ? GK_FW_FLASH_OK : GK_FW_FLASH_ERR_WRITE;
}

static gk_fw_flash_result bf_program(void *ctx, uint32_t slot, uint32_t offset, const void *data,
                                     size_t len) {
  const uint8_t *d = (const uint8_t *)data;
  size_t i;
  int r;
  (void)ctx;
  if (slot > 1 || offset > SLOT_BYTES || len > SLOT_BYTES - offset) return GK_FW_FLASH_ERR_RANGE;
  unlock();
  r = wait_idle();
  if (r == 0) FLASH_CR = FLASH_CR_PG | FLASH_CR_PSIZE_X8;
  for (i = 0; i < len && r == 0; ++i) {
    GK_REG8(k_slot_addr[slot] + offset + i) = d[i];
    r = wait_idle();
  }
  FLASH_CR = 0;
  lock();
  return r == 0 ? GK_FW_FLASH_OK : GK_FW_FLASH_ERR_WRITE;
}

void gk_fw_board_flash(gk_fw_flash *out) {
  out->slot_bytes = SLOT_BYTES;
  out->read = bf_read;
  out->erase = bf_erase;
  out->program = bf_program;
  out->ctx = 0;
}
