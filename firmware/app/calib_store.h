/* SPDX-License-Identifier: Apache-2.0 */
/* Calibration blob storage in two flash slots (a sector each on the STM32F405).
 *
 * Each slot: a 20-byte header (magic, sequence number, length, CRC-32C of the data, CRC-32C of
 * the first 16 header bytes; little-endian) and the data from offset 32. A write goes to the
 * slot that does not hold the current blob: erase, data, then the header last, then a read-back
 * check. A power cut at any point leaves that slot without a valid header, so the previous blob
 * stays the newest valid one. At open, the valid slot with the higher sequence number (serial
 * arithmetic, so the wrap is harmless) wins; slots with a bad magic or CRC are ignored. */
#ifndef GK_FW_CALIB_STORE_H
#define GK_FW_CALIB_STORE_H

#include <stddef.h>
#include <stdint.h>

#include "app/gk_fw_hal.h"

#ifdef __cplusplus
extern "C" {
#endif

#define GK_FW_CALIB_MAGIC 0x42434B47u /* "GKCB" little-endian */
#define GK_FW_CALIB_HEADER_BYTES 20u
#define GK_FW_CALIB_DATA_OFFSET 32u
/** Largest blob, bytes (DEVICE_INFO calib_capacity_bytes; the SDK simulator's figure). */
#define GK_FW_CALIB_CAPACITY 4096u

typedef enum gk_fw_calib_result {
  GK_FW_CALIB_OK = 0,
  GK_FW_CALIB_ERR_TOO_LARGE = -1, /**< Longer than the capacity (or the slot). */
  GK_FW_CALIB_ERR_FLASH = -2,     /**< Erase or program failed. */
  GK_FW_CALIB_ERR_VERIFY = -3,    /**< The written slot did not read back valid. */
  GK_FW_CALIB_ERR_RANGE = -4,     /**< Read outside the stored blob. */
  GK_FW_CALIB_RESULT_MAX_ENUM = 0x7FFFFFFF
} gk_fw_calib_result;

typedef struct gk_fw_calib_store {
  const gk_fw_flash *flash;
  int active;        /**< Slot with the newest valid blob, or -1 when none. */
  uint32_t seq;      /**< Its sequence number. */
  uint32_t length;   /**< Its length, bytes (0 when none). */
  uint32_t capacity; /**< min(GK_FW_CALIB_CAPACITY, slot - data offset). */
} gk_fw_calib_store;

/** Scans both slots and selects the newest valid blob. */
void gk_fw_calib_store_open(gk_fw_calib_store *s, const gk_fw_flash *flash);

/** Copies blob bytes [offset, offset + len) into @p out. */
gk_fw_calib_result gk_fw_calib_store_read(const gk_fw_calib_store *s, uint32_t offset, void *out,
                                          size_t len);

/** Writes a new blob (len may be 0: an empty blob is a valid "cleared" state). */
gk_fw_calib_result gk_fw_calib_store_write(gk_fw_calib_store *s, const uint8_t *data, uint32_t len);

/** 1 when slot @p slot holds a valid blob; its sequence number and length come out. */
int gk_fw_calib_slot_valid(const gk_fw_flash *flash, uint32_t slot, uint32_t *seq,
                           uint32_t *length);

#ifdef __cplusplus
}
#endif

#endif
