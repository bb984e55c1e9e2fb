/* SPDX-License-Identifier: Apache-2.0 */
/* Which byte link the device talks on when it has two (USART to the Bluetooth module and USB
 * HID): the one the host spoke on last. The device has one gk_fw_link (app/device.h); this
 * link forwards to the selected one. Why not both at once: a host that does not read one of
 * them (a USB interface no process opened is not polled, Linux usbhid submits its IN transfers
 * only while the hidraw node is open) would fill that queue and, through tx_space(), throttle
 * the other. */
#ifndef GK_FW_USB_LINK_MUX_H
#define GK_FW_USB_LINK_MUX_H

#include "app/gk_fw_hal.h"

#ifdef __cplusplus
extern "C" {
#endif

#define GK_FW_LINK_MUX_WAYS 2u

typedef struct gk_fw_link_mux {
  gk_fw_link way[GK_FW_LINK_MUX_WAYS];
  unsigned active;   /**< Index of the link writes go to. */
  uint32_t switches; /**< Times the active link changed; only grows. */
} gk_fw_link_mux;

/** Starts on @p first (index 0, the boot hello goes there); @p second is index 1. */
void gk_fw_link_mux_init(gk_fw_link_mux *mux, const gk_fw_link *first, const gk_fw_link *second);
/** Makes @p way (0 or 1; anything else is ignored) the active link. A frame is never split:
 *  the device writes whole frames, so the switch falls between two of them. */
void gk_fw_link_mux_select(gk_fw_link_mux *mux, unsigned way);
/** The link to pass to gk_fw_device_init(). */
gk_fw_link gk_fw_link_mux_as_link(gk_fw_link_mux *mux);

#ifdef __cplusplus
}
#endif

#endif
