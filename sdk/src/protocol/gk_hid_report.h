/* SPDX-License-Identifier: Apache-2.0 */
/**
 * @file gk_hid_report.h
 * @brief USB-HID reports that carry the GloveKit byte stream (docs/protocol.md "USB HID reports").
 *
 * A glove on USB full speed is a vendor-defined HID device with one interrupt IN and one
 * interrupt OUT endpoint of 64 bytes, the full-speed maximum. The reports carry the same framed
 * byte stream as a serial link (gk_protocol.h): frames are cut into reports and packed across
 * them, and no report boundary means anything to the protocol. Every report, in both directions:
 *
 * | offset | size | field                                                   |
 * |--------|------|---------------------------------------------------------|
 * | 0      | 1    | length: stream bytes in this report, 0..63              |
 * | 1      | 63   | data: `length` stream bytes, then zero padding (ignored) |
 *
 * The report descriptor (::gk_hid_report_descriptor) declares no report IDs, so the reports are
 * exactly 64 bytes on the bus. hidapi shows this as report ID 0: hid_write() takes a 0x00 byte
 * in front of the 64 (65 in all) and hid_read() returns the 64 bytes alone.
 *
 * Defined once, here, and compiled by both the SDK and the STM32 firmware, like gk_protocol.h:
 * C99, no allocation, no I/O; every function is reentrant. Results are zero or negative and are
 * never renumbered; additions go at the end.
 */
#ifndef GK_PROTOCOL_GK_HID_REPORT_H
#define GK_PROTOCOL_GK_HID_REPORT_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Bytes of one report on the bus (no report ID): the full-speed interrupt maximum. */
#define GK_HID_REPORT_BYTES 64u
/** Offset of the length byte. */
#define GK_HID_REPORT_LENGTH_OFFSET 0u
/** Offset of the first stream byte. */
#define GK_HID_REPORT_DATA_OFFSET 1u
/** Most stream bytes one report carries. */
#define GK_HID_REPORT_DATA_MAX (GK_HID_REPORT_BYTES - GK_HID_REPORT_DATA_OFFSET)
/** Reports needed for @p n stream bytes (0 for 0). */
#define GK_HID_REPORTS_FOR_BYTES(n) (((n) + GK_HID_REPORT_DATA_MAX - 1u) / GK_HID_REPORT_DATA_MAX)

/** USB vendor ID of the glove controller: pid.codes (docs/transports.md "hid://" says what
 *  this ID is and is not). */
#define GK_HID_VENDOR_ID 0x1209u
/** USB product ID: the pid.codes test PID, for development only (docs/transports.md). */
#define GK_HID_PRODUCT_ID 0x0001u
/** Usage page and usage of the report descriptor's one collection (vendor-defined): with the
 *  VID:PID, what tells a GloveKit interface from another HID device under the shared test ID. */
#define GK_HID_USAGE_PAGE 0xFF00u
#define GK_HID_USAGE 0x0001u
/** The controller's USB product string (iProduct). */
#define GK_HID_PRODUCT_STRING "GloveKit wrist controller"

/** @brief Result of a report call: ::GK_HID_OK or a negative code. */
typedef enum gk_hid_result {
  GK_HID_OK = 0,                      /**< Success. */
  GK_HID_ERR_INVALID_ARGUMENT = -1,   /**< A null pointer where one is required. */
  GK_HID_ERR_REPORT_SIZE = -2,        /**< A report of 0 bytes or more than 64. */
  GK_HID_ERR_LENGTH = -3,             /**< The length byte is above 63. */
  GK_HID_ERR_TRUNCATED = -4,          /**< The length byte counts past the report's end. */
  GK_HID_ERR_BUFFER_TOO_SMALL = -5,   /**< Too few reports of room for the bytes to pack. */
  GK_HID_RESULT_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_hid_result;

/** @brief Name of a result, e.g. "GK_HID_ERR_LENGTH"; "GK_HID_ERR_UNRECOGNIZED" otherwise. */
const char *gk_hid_result_string(gk_hid_result result);

/**
 * @brief Packs the first min(@p len, 63) bytes of @p bytes into one report.
 * @param report  GK_HID_REPORT_BYTES bytes, all written (length, data, zero padding).
 * @param taken   Set to the bytes packed.
 * @param bytes   Stream bytes; may be NULL when @p len is 0 (an empty report).
 * @return ::GK_HID_OK; ::GK_HID_ERR_INVALID_ARGUMENT for a NULL @p report, @p taken, or
 *         @p bytes with @p len > 0.
 */
gk_hid_result gk_hid_report_pack(uint8_t *report, size_t *taken, const uint8_t *bytes, size_t len);

/**
 * @brief Packs all of @p bytes into successive reports, 63 bytes each, the last one short.
 * @param reports         Room for @p report_capacity reports of GK_HID_REPORT_BYTES each.
 * @param report_count    Set to the reports written: GK_HID_REPORTS_FOR_BYTES(len).
 * @return ::GK_HID_OK; ::GK_HID_ERR_BUFFER_TOO_SMALL (nothing written, @p report_count set to
 *         the reports needed) when @p report_capacity is less; ::GK_HID_ERR_INVALID_ARGUMENT
 *         for a NULL pointer.
 */
gk_hid_result gk_hid_reports_pack(uint8_t *reports, size_t report_capacity, size_t *report_count,
                                  const uint8_t *bytes, size_t len);

/**
 * @brief The stream bytes of one received report.
 * @param data        Set to the first stream byte (inside @p report), or NULL when there is none.
 * @param data_len    Set to the stream bytes, 0..63.
 * @param report      The report as read, without a report ID (hidapi's hid_read() output).
 * @param report_len  Its size: normally 64; a shorter report is accepted when it holds all the
 *                    bytes its length byte counts.
 * @return ::GK_HID_OK; ::GK_HID_ERR_REPORT_SIZE for 0 or more than 64 bytes,
 *         ::GK_HID_ERR_LENGTH for a length byte above 63, ::GK_HID_ERR_TRUNCATED for a length
 *         byte past the report's end: in each case @p data is NULL, @p data_len 0 and nothing of
 *         the report is used. ::GK_HID_ERR_INVALID_ARGUMENT for a NULL pointer.
 */
gk_hid_result gk_hid_report_unpack(const uint8_t **data, size_t *data_len, const uint8_t *report,
                                   size_t report_len);

/** The report descriptor of the glove's HID interface: one vendor-defined application
 *  collection (GK_HID_USAGE_PAGE, GK_HID_USAGE) with a 64-byte input and a 64-byte output
 *  report of opaque bytes, no report IDs. The USB driver hands it to the host as is. */
extern const uint8_t gk_hid_report_descriptor[];
/** Bytes of ::gk_hid_report_descriptor. */
extern const size_t gk_hid_report_descriptor_size;

#ifdef __cplusplus
}
#endif

#endif
