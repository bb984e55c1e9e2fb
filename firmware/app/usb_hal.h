/* SPDX-License-Identifier: Apache-2.0 */
/* The USB device controller as the application's USB stack (app/usb_device.c) sees it: a small
 * packet-level interface that each port fills (port/stm32f4/otg_fs.c on the board, a host model
 * in the tests). One packet at a time in each direction and endpoint; the stack decides what
 * goes into the packets and the port only moves them. Events flow the other way: the port calls
 * gk_fw_usb_device_setup/out/in_done/bus_reset/suspend/resume (app/usb_device.h).
 *
 * Endpoint addresses follow USB 2.0 section 9.6.6: bit 7 is the direction (1 = IN), bits 3:0 the
 * number. Endpoint 0 is the control endpoint in both directions. */
#ifndef GK_FW_USB_HAL_H
#define GK_FW_USB_HAL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define GK_FW_USB_DIR_IN 0x80u

typedef struct gk_fw_usb_port {
  /** Queues one packet of @p len bytes (0 = zero-length packet, at most the endpoint's max
   *  packet size) on IN endpoint number @p ep. Returns 0, or -1 when the endpoint still holds an
   *  unsent packet (nothing queued). The port calls gk_fw_usb_device_in_done() once the host
   *  has ACKed it. */
  int (*ep_write)(void *ctx, uint8_t ep, const uint8_t *data, size_t len);
  /** Lets OUT endpoint number @p ep accept one packet (until then the host's OUTs are NAKed);
   *  the port hands it to gk_fw_usb_device_out(). SETUP packets on endpoint 0 are accepted
   *  whether armed or not (USB 2.0 section 8.5.3: a device must never NAK a SETUP). */
  void (*ep_arm_out)(void *ctx, uint8_t ep);
  /** Drops a packet queued on IN endpoint @p ep that the host has not taken (a SETUP that
   *  ended a control transfer early, USB 2.0 section 8.5.3.3). */
  void (*ep_cancel_in)(void *ctx, uint8_t ep);
  /** Sets (@p stalled 1) or clears the STALL handshake of endpoint @p ep_addr. Clearing also
   *  resets its data toggle to DATA0 (USB 2.0 section 9.4.5). Endpoint 0's stall ends by itself
   *  at the next SETUP (section 8.5.3.4). */
  void (*ep_stall)(void *ctx, uint8_t ep_addr, int stalled);
  /** Enables interrupt endpoint @p ep_addr with max packet size @p mps, data toggle DATA0
   *  (SET_CONFIGURATION); @p mps 0 disables it again (configuration 0, bus reset). */
  void (*ep_configure)(void *ctx, uint8_t ep_addr, uint16_t mps);
  /** Sets the device address the controller answers to. */
  void (*set_address)(void *ctx, uint8_t address);
  /** 1 when the controller itself holds the new address back until the status stage of
   *  SET_ADDRESS has completed (the Synopsys OTG core of the STM32F4: the address must be
   *  written as soon as the SETUP arrives); 0 when it applies it at once, so the stack calls
   *  set_address() only after the status stage (USB 2.0 section 9.4.6). */
  uint8_t address_before_status;
  void *ctx;
} gk_fw_usb_port;

#ifdef __cplusplus
}
#endif

#endif
