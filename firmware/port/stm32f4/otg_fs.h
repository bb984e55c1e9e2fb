/* SPDX-License-Identifier: Apache-2.0 */
/* The STM32F405's USB OTG full-speed core in device mode (RM0090 chapter 35), behind the port
 * interface of the application's USB stack (app/usb_hal.h). Internal PHY on PA11 (DM) and
 * PA12 (DP), alternate function 10; the 48 MHz clock is the PLL's Q output (system.c: 336 MHz
 * VCO / 7). No VBUS sensing: PA9, the OTG_FS VBUS pin, is USART1 TX on this board, so the core
 * is told VBUS is always valid (GCCFG.NOVBUSSENS) and the D+ pull-up is on from init.
 *
 * Serviced by polling from the main loop, not from the OTG_FS interrupt: the HID link's queue
 * and the device are written by main-loop code and are not reentrant (app/usb_device.h). The
 * core NAKs the host while the loop is busy, which USB allows; the loop's longest step is a
 * calibration COMMIT's sector erase (1-2 s), within the 5 s Linux gives a control transfer. */
#ifndef GK_FW_STM32F4_OTG_FS_H
#define GK_FW_STM32F4_OTG_FS_H

#include <stdint.h>

#include "app/usb_device.h"
#include "app/usb_hal.h"

/** The port interface over the OTG_FS registers (address_before_status = 1: the core takes
 *  the new address in DCFG at once and still answers the status stage at the old one). */
void gk_fw_otg_fs_port(gk_fw_usb_port *out);

/** Clocks, pins, core reset, forced device mode, FIFOs, then connects (D+ pull-up). @p ep0_mps
 *  as given to gk_fw_usb_device_init(). Returns 0, or -1 when the core did not leave reset
 *  (bounded waits; the USB clock must already run, so call after gk_fw_clock_init() == 0). */
int gk_fw_otg_fs_init(uint8_t ep0_mps);

/** Handles what the core flagged in GINTSTS (USB reset, enumeration done, RX FIFO entries,
 *  endpoint interrupts, suspend, wakeup) and passes it to @p usb. */
void gk_fw_otg_fs_poll(gk_fw_usb_device *usb, uint64_t now_us);

#endif
