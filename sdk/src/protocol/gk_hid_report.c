/* SPDX-License-Identifier: Apache-2.0 */
/* USB-HID reports carrying the framed byte stream (gk_hid_report.h, docs/protocol.md "USB HID
 * reports"). The length byte comes first so that a report is self-describing: a receiver never
 * has to guess how much of the zero padding is data (a frame delimiter is 0x00 too). */
#include "protocol/gk_hid_report.h"

#include <string.h>

const char *gk_hid_result_string(gk_hid_result result) {
  switch (result) {
    case GK_HID_OK:
      return "GK_HID_OK";
    case GK_HID_ERR_INVALID_ARGUMENT:
      return "GK_HID_ERR_INVALID_ARGUMENT";
    case GK_HID_ERR_REPORT_SIZE:
      return "GK_HID_ERR_REPORT_SIZE";
    case GK_HID_ERR_LENGTH:
      return "GK_HID_ERR_LENGTH";
    case GK_HID_ERR_TRUNCATED:
      return "GK_HID_ERR_TRUNCATED";
    case GK_HID_ERR_BUFFER_TOO_SMALL:
      return "GK_HID_ERR_BUFFER_TOO_SMALL";
    case GK_HID_RESULT_MAX_ENUM:
      break;
  }
  return "GK_HID_ERR_UNRECOGNIZED";
}

gk_hid_result gk_hid_report_pack(uint8_t *report, size_t *taken, const uint8_t *bytes, size_t len) {
  size_t n;
  if (report == NULL || taken == NULL || (bytes == NULL && len > 0)) {
    return GK_HID_ERR_INVALID_ARGUMENT;
  }
  n = len < GK_HID_REPORT_DATA_MAX ? len : GK_HID_REPORT_DATA_MAX;
  report[GK_HID_REPORT_LENGTH_OFFSET] = (uint8_t)n;
  if (n > 0) memcpy(report + GK_HID_REPORT_DATA_OFFSET, bytes, n);
  /* Zero padding: a report never leaks what the buffer held before. */
  memset(report + GK_HID_REPORT_DATA_OFFSET + n, 0, GK_HID_REPORT_DATA_MAX - n);
  *taken = n;
  return GK_HID_OK;
}

gk_hid_result gk_hid_reports_pack(uint8_t *reports, size_t report_capacity, size_t *report_count,
                                  const uint8_t *bytes, size_t len) {
  size_t needed;
  size_t i;
  size_t done = 0;
  if (reports == NULL || report_count == NULL || (bytes == NULL && len > 0)) {
    return GK_HID_ERR_INVALID_ARGUMENT;
  }
  needed = GK_HID_REPORTS_FOR_BYTES(len);
  *report_count = needed;
  if (needed > report_capacity) return GK_HID_ERR_BUFFER_TOO_SMALL;
  for (i = 0; i < needed; ++i) {
    size_t taken = 0;
    (void)gk_hid_report_pack(reports + i * GK_HID_REPORT_BYTES, &taken, bytes + done, len - done);
    done += taken;
  }
  return GK_HID_OK;
}

gk_hid_result gk_hid_report_unpack(const uint8_t **data, size_t *data_len, const uint8_t *report,
                                   size_t report_len) {
  size_t n;
  if (data == NULL || data_len == NULL) return GK_HID_ERR_INVALID_ARGUMENT;
  *data = NULL;
  *data_len = 0;
  if (report == NULL && report_len > 0) return GK_HID_ERR_INVALID_ARGUMENT;
  if (report_len == 0 || report_len > GK_HID_REPORT_BYTES) return GK_HID_ERR_REPORT_SIZE;
  n = report[GK_HID_REPORT_LENGTH_OFFSET];
  if (n > GK_HID_REPORT_DATA_MAX) return GK_HID_ERR_LENGTH;
  if (GK_HID_REPORT_DATA_OFFSET + n > report_len) return GK_HID_ERR_TRUNCATED;
  if (n > 0) *data = report + GK_HID_REPORT_DATA_OFFSET;
  *data_len = n;
  return GK_HID_OK;
}

/* HID 1.11, section 6.2.2: short items, prefix = tag | type | size. Global items (logical
 * range, report size and count) carry over to the output item, so it needs only its usage. */
const uint8_t gk_hid_report_descriptor[] = {
    0x06, 0x00, 0xFF, /* Usage Page (vendor defined 0xFF00)  = GK_HID_USAGE_PAGE */
    0x09, 0x01,       /* Usage (0x01)                        = GK_HID_USAGE */
    0xA1, 0x01,       /* Collection (Application) */
    0x09, 0x02,       /*   Usage (0x02): the device's byte stream */
    0x15, 0x00,       /*   Logical Minimum (0) */
    0x26, 0xFF, 0x00, /*   Logical Maximum (255) */
    0x75, 0x08,       /*   Report Size (8 bits) */
    0x95, 0x40,       /*   Report Count (64) = GK_HID_REPORT_BYTES */
    0x81, 0x02,       /*   Input (Data, Variable, Absolute) */
    0x09, 0x03,       /*   Usage (0x03): host commands */
    0x91, 0x02,       /*   Output (Data, Variable, Absolute), 64 bytes */
    0xC0,             /* End Collection */
};
const size_t gk_hid_report_descriptor_size = sizeof gk_hid_report_descriptor;
