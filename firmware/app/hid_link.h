/* SPDX-License-Identifier: Apache-2.0 */
/* The wrist controller's USB-HID link at application level: the framed byte stream the device
 * writes (through the gk_fw_link it is given) is queued here and handed out as 64-byte IN
 * reports; OUT reports from the host are unpacked and their bytes fed to the device's command
 * parser. The report layout is the shared one, sdk/src/protocol/gk_hid_report.h. No register
 * access: the USB driver of the port (issue 8) calls gk_fw_hid_link_next_in_report() when its
 * IN endpoint is free and gk_fw_hid_link_out_report() for every OUT report it receives. */
#ifndef GK_FW_HID_LINK_H
#define GK_FW_HID_LINK_H

#include <stddef.h>
#include <stdint.h>

#include "app/device.h"
#include "app/gk_fw_hal.h"
#include "protocol/gk_hid_report.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Bytes of stream the IN queue holds: five raw frames (366 bytes each, docs/protocol.md
 *  "Bandwidth"), so a host that misses a few 1 ms polls loses nothing. The device writes only
 *  whole frames (it checks tx_space first), so a full queue drops a frame whole, never half. */
#define GK_FW_HID_TX_CAPACITY 2048u

/** Counters for diagnostics and tests; they only grow. */
typedef struct gk_fw_hid_link_stats {
  uint32_t in_reports;      /**< IN reports handed to the USB driver. */
  uint32_t in_bytes;        /**< Stream bytes in them. */
  uint32_t out_reports;     /**< OUT reports accepted. */
  uint32_t out_bytes;       /**< Stream bytes in them, fed to the command parser. */
  uint32_t out_bad_reports; /**< OUT reports refused (bad size or length byte). */
} gk_fw_hid_link_stats;

typedef struct gk_fw_hid_link {
  uint8_t tx[GK_FW_HID_TX_CAPACITY];       /**< Ring of stream bytes waiting for IN reports. */
  size_t tx_head;                          /**< Index of the oldest byte. */
  size_t tx_count;                         /**< Bytes queued. */
  uint8_t scratch[GK_HID_REPORT_DATA_MAX]; /**< One report's bytes across the ring's end. */
  gk_hid_result last_out_error;            /**< Why the last refused OUT report was refused. */
  gk_fw_hid_link_stats stats;
} gk_fw_hid_link;

/** Empties the queue and clears the counters. */
void gk_fw_hid_link_init(gk_fw_hid_link *hid);

/** The byte link to pass to gk_fw_device_init(): its writes go into the IN queue. */
gk_fw_link gk_fw_hid_link_as_link(gk_fw_hid_link *hid);

/** Stream bytes waiting for IN reports. */
size_t gk_fw_hid_link_pending(const gk_fw_hid_link *hid);

/** Fills @p report (GK_HID_REPORT_BYTES) with the next up to 63 queued bytes. Returns 1 when a
 *  report was made, 0 when the queue is empty (the IN endpoint stays unarmed: the host's polls
 *  are NAKed, no empty reports go out). */
int gk_fw_hid_link_next_in_report(gk_fw_hid_link *hid, uint8_t *report);

/** One OUT report from the host (@p len bytes as the endpoint received them, no report ID):
 *  its stream bytes go to gk_fw_device_rx() with @p rx_us and @p now_us. A report with a bad
 *  size or length byte is refused whole (counted, its reason kept in last_out_error) and
 *  returns that gk_hid_result; the parser never sees its bytes, so the command it belonged to
 *  fails its CRC or COBS check and the next one is parsed as usual. */
gk_hid_result gk_fw_hid_link_out_report(gk_fw_hid_link *hid, gk_fw_device *dev,
                                        const uint8_t *report, size_t len, uint64_t rx_us,
                                        uint64_t now_us);

#ifdef __cplusplus
}
#endif

#endif
