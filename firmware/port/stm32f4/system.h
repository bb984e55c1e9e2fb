/* SPDX-License-Identifier: Apache-2.0 */
/* Clock, time base, reset and the USART link of the STM32F4 ports (board and QEMU). */
#ifndef GK_FW_STM32F4_SYSTEM_H
#define GK_FW_STM32F4_SYSTEM_H

#include <stddef.h>
#include <stdint.h>

#include "app/gk_fw_hal.h"

#define GK_FW_SYSCLK_HZ 168000000u
#define GK_FW_APB1_HZ 42000000u
#define GK_FW_APB2_HZ 84000000u

/** Runs first in Reset_Handler, before .data/.bss exist: the board jumps to ST's system
 *  bootloader here when the previous run asked for it (CMD_REBOOT_BOOTLOADER). */
void gk_fw_early_boot(void);

/** 168 MHz from an 8 MHz crystal through the PLL, flash wait states, bus prescalers. Returns 0,
 *  or -1 when the crystal or PLL did not start (bounded waits: the MCU then stays on the 16 MHz
 *  HSI and timing-derived settings are wrong, which the caller reports). */
int gk_fw_clock_init(void);

/** SysTick at 1 kHz from the CPU clock; gk_fw_now_us() interpolates within the millisecond. */
void gk_fw_time_init(void);
uint64_t gk_fw_now_us(void);
void gk_fw_delay_us(uint32_t us);

/** Asks the system bootloader for the next boot, then resets. */
void gk_fw_reboot_to_bootloader(void);
void gk_fw_system_reset(void);

/** USART1 (PA9 TX, PA10 RX, AF7) with TX and RX rings; RX is interrupt-driven, TX too unless
 *  @p polled_tx: QEMU 7.2's USART model raises no TXE interrupt (its DR write is synchronous and
 *  only RXNE interrupts), so the QEMU image drains the TX ring by polling TXE. */
void gk_fw_usart_init(uint32_t baud, uint32_t pclk_hz, int configure_pins, int polled_tx);
/** Polled TX only: moves queued bytes into DR while TXE is set. Called by write() itself. */
void gk_fw_usart_service(void);
/** The link interface over the TX ring. */
void gk_fw_usart_link(gk_fw_link *out);
/** Moves received bytes out of the RX ring, up to and including the next 0x00; returns how
 *  many. @p rx_us: the device clock when that 0x00 arrived (stamped in the RX interrupt), or
 *  now when the chunk ends without one. */
size_t gk_fw_usart_read(uint8_t *out, size_t capacity, uint64_t *rx_us);
/** 1 when every queued byte has left the shift register. */
int gk_fw_usart_tx_idle(void);
/** Bytes lost because the RX ring was full or the USART overran. */
uint32_t gk_fw_usart_rx_lost(void);

#endif
