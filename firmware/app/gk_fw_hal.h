/* SPDX-License-Identifier: Apache-2.0 */
/* The hardware the application logic needs, as small interfaces (DESIGN.md "Layout and data
 * flow": application code has no register access). Every port (stm32f4, qemu, host) fills these
 * with its own functions; the host tests fill them with fakes that model the real parts. */
#ifndef GK_FW_HAL_H
#define GK_FW_HAL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** SPI strings of one controller (paper section 2.2: six strings of three units). */
#define GK_FW_SPI_STRINGS 6
/** Chip selects per string. */
#define GK_FW_UNITS_PER_STRING 3

/** Full-duplex SPI on the six strings. */
typedef struct gk_fw_spi_bus {
  /** One transaction: chip select `cs` of string `string` is asserted for all `len` bytes, `tx`
   *  is shifted out while `rx` is filled (rx may be NULL). `fast` asks for the MPU9250's 20 MHz
   *  clock, allowed only for its sensor and interrupt registers; otherwise at most 1 MHz. */
  void (*transfer)(void *ctx, uint8_t string, uint8_t cs, const uint8_t *tx, uint8_t *rx,
                   size_t len, int fast);
  /** Busy-waits at least `us` microseconds (reset and I2C-master timing of the MPU9250). */
  void (*delay_us)(void *ctx, uint32_t us);
  void *ctx;
} gk_fw_spi_bus;

/** Result of a flash operation: 0 or negative. */
typedef enum gk_fw_flash_result {
  GK_FW_FLASH_OK = 0,
  GK_FW_FLASH_ERR_RANGE = -1, /**< Slot or offset/length outside the slot. */
  GK_FW_FLASH_ERR_WRITE = -2, /**< The controller reported a program or erase error. */
  GK_FW_FLASH_RESULT_MAX_ENUM = 0x7FFFFFFF
} gk_fw_flash_result;

/** Two erasable slots of NOR flash for the calibration blob. Erased bytes read 0xFF on the
 *  STM32 (the QEMU stub reads 0x00: the store must not rely on either). Programming can only
 *  clear bits; a slot must be erased before it is written again. */
typedef struct gk_fw_flash {
  uint32_t slot_bytes; /**< Size of each of the two slots. */
  gk_fw_flash_result (*read)(void *ctx, uint32_t slot, uint32_t offset, void *out, size_t len);
  gk_fw_flash_result (*erase)(void *ctx, uint32_t slot);
  gk_fw_flash_result (*program)(void *ctx, uint32_t slot, uint32_t offset, const void *data,
                                size_t len);
  void *ctx;
} gk_fw_flash;

/** The byte link to the host (UART to the Bluetooth module, later USB HID). Non-blocking. */
typedef struct gk_fw_link {
  /** Bytes that write() accepts right now without blocking. */
  size_t (*tx_space)(void *ctx);
  /** Queues `len` bytes; the caller checked tx_space() first. */
  void (*write)(void *ctx, const uint8_t *bytes, size_t len);
  void *ctx;
} gk_fw_link;

#ifdef __cplusplus
}
#endif

#endif
