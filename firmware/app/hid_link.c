/* SPDX-License-Identifier: Apache-2.0 */
#include "app/hid_link.h"

#include <string.h>

void gk_fw_hid_link_init(gk_fw_hid_link *hid) {
  memset(hid, 0, sizeof *hid);
  hid->last_out_error = GK_HID_OK;
}

static size_t tx_space(void *ctx) {
  const gk_fw_hid_link *hid = (const gk_fw_hid_link *)ctx;
  return GK_FW_HID_TX_CAPACITY - hid->tx_count;
}

/* The device checked tx_space() first (gk_fw_link's contract); a longer write is cut rather than
 * overwrite queued bytes, so a caller's bug loses its own bytes only. */
static void tx_write(void *ctx, const uint8_t *bytes, size_t len) {
  gk_fw_hid_link *hid = (gk_fw_hid_link *)ctx;
  size_t tail;
  size_t first;
  if (len > GK_FW_HID_TX_CAPACITY - hid->tx_count) len = GK_FW_HID_TX_CAPACITY - hid->tx_count;
  tail = (hid->tx_head + hid->tx_count) % GK_FW_HID_TX_CAPACITY;
  first = GK_FW_HID_TX_CAPACITY - tail;
  if (first > len) first = len;
  memcpy(hid->tx + tail, bytes, first);
  memcpy(hid->tx, bytes + first, len - first);
  hid->tx_count += len;
}

gk_fw_link gk_fw_hid_link_as_link(gk_fw_hid_link *hid) {
  gk_fw_link link;
  link.tx_space = tx_space;
  link.write = tx_write;
  link.ctx = hid;
  return link;
}

size_t gk_fw_hid_link_pending(const gk_fw_hid_link *hid) { return hid->tx_count; }

int gk_fw_hid_link_next_in_report(gk_fw_hid_link *hid, uint8_t *report) {
  const size_t want =
      hid->tx_count < GK_HID_REPORT_DATA_MAX ? hid->tx_count : GK_HID_REPORT_DATA_MAX;
  const size_t contiguous = GK_FW_HID_TX_CAPACITY - hid->tx_head;
  const uint8_t *from = hid->tx + hid->tx_head;
  size_t taken = 0;
  if (want == 0) return 0;
  if (contiguous < want) {
    /* The bytes wrap around the ring's end: gather them so that every report is full. */
    memcpy(hid->scratch, from, contiguous);
    memcpy(hid->scratch + contiguous, hid->tx, want - contiguous);
    from = hid->scratch;
  }
  (void)gk_hid_report_pack(report, &taken, from, want);
  hid->tx_head = (hid->tx_head + taken) % GK_FW_HID_TX_CAPACITY;
  hid->tx_count -= taken;
  ++hid->stats.in_reports;
  hid->stats.in_bytes += (uint32_t)taken;
  return 1;
}

gk_hid_result gk_fw_hid_link_out_report(gk_fw_hid_link *hid, gk_fw_device *dev,
                                        const uint8_t *report, size_t len, uint64_t rx_us,
                                        uint64_t now_us) {
  const uint8_t *data = NULL;
  size_t n = 0;
  const gk_hid_result r = gk_hid_report_unpack(&data, &n, report, len);
  if (r != GK_HID_OK) {
    ++hid->stats.out_bad_reports;
    hid->last_out_error = r;
    return r;
  }
  ++hid->stats.out_reports;
  hid->stats.out_bytes += (uint32_t)n;
  if (n > 0) gk_fw_device_rx(dev, data, n, rx_us, now_us);
  return GK_HID_OK;
}
