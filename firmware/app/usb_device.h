/* SPDX-License-Identifier: Apache-2.0 */
/* USB full-speed HID device of the wrist controller (issue 8): descriptors, the endpoint-0
 * control state machine (USB 2.0 chapters 8.5.3 and 9), the HID class requests (HID 1.11
 * section 7.2), an interrupt IN endpoint fed from the HID link's queue and an interrupt OUT
 * endpoint whose reports go into the device's command parser (app/hid_link.h). No register
 * access: the controller is reached through gk_fw_usb_port (app/usb_hal.h), whose events come
 * back in through the gk_fw_usb_device_* calls below.
 *
 * The interface: class HID (3), subclass 0 (no boot interface, so GET/SET_PROTOCOL STALL, HID
 * 1.11 section 7.2.5), one 64-byte interrupt IN (0x81) and OUT (0x01) endpoint polled every
 * 1 ms, the shared report descriptor (protocol/gk_hid_report.h, VID:PID 1209:0001). Strings:
 * 1 manufacturer, 2 product (GK_HID_PRODUCT_STRING), 3 the device's serial number.
 *
 * Every event call must come from one context (the port's main-loop poll on the board): the
 * stack and the HID link's queue are not reentrant. */
#ifndef GK_FW_USB_DEVICE_H
#define GK_FW_USB_DEVICE_H

#include <stddef.h>
#include <stdint.h>

#include "app/device.h"
#include "app/hid_link.h"
#include "app/usb_hal.h"

#ifdef __cplusplus
extern "C" {
#endif

#define GK_FW_USB_EP_IN 0x81u  /**< Interrupt IN: the device's byte stream. */
#define GK_FW_USB_EP_OUT 0x01u /**< Interrupt OUT: host commands. */
#define GK_FW_USB_EP_MPS 64u   /**< Both interrupt endpoints: the full-speed maximum. */
#define GK_FW_USB_INTERVAL_MS 1u
#define GK_FW_USB_LANGID_EN_US 0x0409u
#define GK_FW_USB_MANUFACTURER "GloveKit"
/** bcdDevice: firmware version as BCD 0xJJMN, major.minor.patch (0.1.0 -> 0x0010). */
#define GK_FW_USB_BCD_DEVICE                                                           \
  ((uint16_t)(((GK_FW_VERSION_MAJOR / 10) << 12) | ((GK_FW_VERSION_MAJOR % 10) << 8) | \
              ((GK_FW_VERSION_MINOR % 10) << 4) | (GK_FW_VERSION_PATCH % 10)))
/** bMaxPower in 2 mA units: 100 mA, a low-power function (USB 2.0 section 7.2.1); the MCU and
 *  18 MPU9250s draw well under it. */
#define GK_FW_USB_MAX_POWER_2MA 50u

#define GK_FW_USB_DEVICE_DESC_BYTES 18u
/** Configuration + interface + HID + two endpoint descriptors. */
#define GK_FW_USB_CONFIG_DESC_BYTES (9u + 9u + 9u + 7u + 7u)
#define GK_FW_USB_HID_DESC_OFFSET 18u /**< The HID descriptor inside the configuration. */
#define GK_FW_USB_HID_DESC_BYTES 9u
/** String descriptor of a serial of up to 24 characters (gk_fw_identity), UTF-16LE. */
#define GK_FW_USB_SERIAL_DESC_BYTES (2u + 2u * 24u)
/** Longest string descriptor: the product string. */
#define GK_FW_USB_STRING_DESC_MAX (2u + 2u * 32u)

/** USB 2.0 section 9.1.1 device states the stack distinguishes (Attached/Powered is the port's
 *  business: the stack starts at Default, after the first bus reset). */
typedef enum gk_fw_usb_state {
  GK_FW_USB_STATE_DEFAULT = 0,
  GK_FW_USB_STATE_ADDRESS = 1,
  GK_FW_USB_STATE_CONFIGURED = 2
} gk_fw_usb_state;

/** Where endpoint 0 is within a control transfer (USB 2.0 section 8.5.3). */
typedef enum gk_fw_usb_ep0_stage {
  GK_FW_USB_EP0_IDLE = 0,       /**< Waiting for a SETUP. */
  GK_FW_USB_EP0_DATA_IN = 1,    /**< Sending the data stage, packet by packet. */
  GK_FW_USB_EP0_DATA_OUT = 2,   /**< Receiving the data stage (SET_REPORT). */
  GK_FW_USB_EP0_STATUS_IN = 3,  /**< Zero-length status packet queued for the host. */
  GK_FW_USB_EP0_STATUS_OUT = 4, /**< Waiting for the host's zero-length status packet. */
  GK_FW_USB_EP0_STALLED = 5     /**< Request refused; STALL until the next SETUP. */
} gk_fw_usb_ep0_stage;

/** Counters for diagnostics and tests; they only grow. */
typedef struct gk_fw_usb_stats {
  uint32_t setups;          /**< SETUP packets received. */
  uint32_t stalls;          /**< Control transfers refused with STALL. */
  uint32_t aborted;         /**< Control transfers ended early by a new SETUP or a reset. */
  uint32_t bus_resets;      /**< USB resets. */
  uint32_t suspends;        /**< Suspends (3 ms of idle bus). */
  uint32_t in_reports;      /**< Reports queued on the interrupt IN endpoint. */
  uint32_t idle_reports;    /**< Of those, empty reports sent for the idle rate. */
  uint32_t out_reports;     /**< Interrupt OUT packets received. */
  uint32_t set_reports;     /**< SET_REPORT(Output) requests whose report was accepted. */
  uint32_t refused_reports; /**< OUT packets or SET_REPORT data refused (size, length byte). */
} gk_fw_usb_stats;

typedef struct gk_fw_usb_device {
  gk_fw_usb_port port;
  gk_fw_hid_link *hid;
  gk_fw_device *dev;
  uint8_t ep0_mps; /**< bMaxPacketSize0: 8, 16, 32 or 64. */
  uint8_t state;   /**< A gk_fw_usb_state. */
  uint8_t suspended;
  uint8_t configuration; /**< bConfigurationValue set, 0 or 1. */
  uint8_t pending_address;
  uint8_t address_pending; /**< SET_ADDRESS waits for its status stage. */
  uint8_t ep0_stage;       /**< A gk_fw_usb_ep0_stage. */
  uint8_t in_zlp;          /**< The data stage ends with a zero-length packet. */
  uint8_t in_halted;       /**< ENDPOINT_HALT of 0x81 (SET_FEATURE). */
  uint8_t out_halted;      /**< ENDPOINT_HALT of 0x01. */
  uint8_t in_busy;         /**< A report is queued on 0x81 and not yet taken. */
  uint8_t idle_4ms;        /**< SET_IDLE duration, 4 ms units; 0 = only when there is data. */
  const uint8_t *in_data;  /**< Rest of the control data stage to send. */
  uint16_t in_left;
  uint16_t out_expected; /**< wLength of the SET_REPORT data stage. */
  uint16_t out_received;
  uint64_t now_us;                      /**< Clock of the last event or poll. */
  uint64_t last_in_us;                  /**< When the last interrupt IN report was queued. */
  uint8_t ep0_buf[GK_HID_REPORT_BYTES]; /**< SET_REPORT data, short IN replies. */
  uint8_t report[GK_HID_REPORT_BYTES];  /**< Interrupt IN report being sent. */
  uint8_t device_desc[GK_FW_USB_DEVICE_DESC_BYTES];
  uint8_t config_desc[GK_FW_USB_CONFIG_DESC_BYTES];
  uint8_t string_desc[GK_FW_USB_STRING_DESC_MAX]; /**< A string built for GET_DESCRIPTOR. */
  char serial[25];
  /** Called before the bytes of an OUT report (interrupt or SET_REPORT) go to the command
   *  parser: the board switches its replies to USB there (app/usb_link_mux.h). May be NULL. */
  void (*on_host_bytes)(void *ctx);
  void *on_host_bytes_ctx;
  gk_fw_usb_stats stats;
} gk_fw_usb_device;

/** Builds the descriptors (serial number string from @p serial, ASCII, at most 24 characters;
 *  longer is cut, non-printable characters become '?') and starts in the Default state.
 *  @p ep0_mps: 8, 16, 32 or 64 (anything else is taken as 64). @p hid and @p dev stay in use:
 *  IN reports come from @p hid's queue, OUT reports go to @p dev through it. */
void gk_fw_usb_device_init(gk_fw_usb_device *usb, const gk_fw_usb_port *port, uint8_t ep0_mps,
                           const char *serial, gk_fw_hid_link *hid, gk_fw_device *dev);

/* ---- events from the port ---- */

/** USB reset: back to Default, address 0, unconfigured, halts and idle rate cleared. */
void gk_fw_usb_device_bus_reset(gk_fw_usb_device *usb);
void gk_fw_usb_device_suspend(gk_fw_usb_device *usb);
void gk_fw_usb_device_resume(gk_fw_usb_device *usb);
/** An 8-byte SETUP packet on endpoint 0 (USB 2.0 section 9.3). */
void gk_fw_usb_device_setup(gk_fw_usb_device *usb, const uint8_t *setup, uint64_t now_us);
/** A packet received on OUT endpoint @p ep (number). @p len may exceed the endpoint's max
 *  packet size when the controller reports babble: such a packet is refused. */
void gk_fw_usb_device_out(gk_fw_usb_device *usb, uint8_t ep, const uint8_t *data, size_t len,
                          uint64_t now_us);
/** The packet queued on IN endpoint @p ep (number) was taken by the host. */
void gk_fw_usb_device_in_done(gk_fw_usb_device *usb, uint8_t ep);

/** From the main loop: queues the next interrupt IN report when the endpoint is free (stream
 *  bytes from the HID link, or an empty report when the SET_IDLE period ran out). */
void gk_fw_usb_device_poll(gk_fw_usb_device *usb, uint64_t now_us);

/** 1 in the Configured state and not suspended: the host can read the stream. */
int gk_fw_usb_device_ready(const gk_fw_usb_device *usb);

#ifdef __cplusplus
}
#endif

#endif
