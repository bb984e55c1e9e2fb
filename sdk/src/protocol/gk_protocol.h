/* SPDX-License-Identifier: Apache-2.0 */
/**
 * @file gk_protocol.h
 * @brief The GloveKit wire protocol: packets, framing, CRC, encoder and streaming decoder.
 *
 * Defined once, here, and compiled by both the SDK (C++20, including this header) and the STM32
 * firmware (C99). The byte-by-byte specification is docs/protocol.md; this header is its code.
 *
 * A frame on the wire is `0x00, COBS(packet || CRC-32C(packet) little-endian), 0x00` where
 * `packet = version (u8), type (u8), payload`. Every multi-byte field is little-endian and is
 * read and written with explicit byte shifts: the structs below are in-memory values only and
 * are never cast over buffers.
 *
 * Rules of this header:
 * - No allocation anywhere: encoders write into caller buffers, the decoder owns a fixed buffer.
 * - Functions that can fail return a ::gk_proto_result (zero or a negative code).
 * - Output parameters come first, inputs after; callbacks end with `void *payload`.
 * - Every enum is pinned to 32 bits by a `_MAX_ENUM` member; in structs, wire-sized fields are
 *   fixed-width integers holding the enum values.
 * - Append only: nothing below is renumbered, reordered or removed; new members go at the end.
 * - Thread safety: every function is reentrant; a decoder object is used by one thread at a time.
 *
 * This header is C99 and compiles warning-free as C and as C++.
 */
#ifndef GK_PROTOCOL_GK_PROTOCOL_H
#define GK_PROTOCOL_GK_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** @defgroup proto_constants Constants
 *  @{ */

/** Protocol major version: the first byte of every packet. A change is incompatible. @since 0.1.0
 */
#define GK_PROTO_VERSION_MAJOR 1
/** Protocol minor version, reported in DEVICE_INFO: appended fields and packet types. 1: the
 *  UNCALIBRATED unit status bit. 2: DEVICE_INFO's unit-state extension (the AK8963's factory
 *  ASA per unit, why the stored calibration blob was refused, each unit's calibration state).
 *  3: CMD_CALIB_CUE (which calibration step the user is at). @since 0.1.0 */
#define GK_PROTO_VERSION_MINOR 3

/** IMU units per side (one per segment of ::gk_proto_segment). @since 0.1.0 */
#define GK_PROTO_MAX_UNITS 18
/** Bytes of the serial number on the wire (NUL-padded ASCII, 0x20..0x7E). @since 0.1.0 */
#define GK_PROTO_SERIAL_MAX 24
/** Largest calibration blob chunk in one READ/WRITE/DATA packet, bytes. @since 0.1.0 */
#define GK_PROTO_CALIB_CHUNK_MAX 256
/** Magic that CMD_REBOOT_BOOTLOADER must carry, so that no bug reboots by accident. @since 0.1.0 */
#define GK_PROTO_BOOTLOADER_MAGIC 0xB00710ADu

/** Packet header: version (u8), type (u8). @since 0.1.0 */
#define GK_PROTO_PACKET_HEADER_BYTES 2
/** CRC-32C trailer after the packet, before COBS. @since 0.1.0 */
#define GK_PROTO_CRC_BYTES 4
/** Header of a sample payload: seq u32, t_us u64, flags u8, unit_count u8. @since 0.1.0 */
#define GK_PROTO_SAMPLE_HEADER_BYTES 14
/** One unit of a RAW_SAMPLES payload: accel, gyro, mag int16[3] each, status u8. @since 0.1.0 */
#define GK_PROTO_RAW_UNIT_BYTES 19
/** One unit of a COMPACT_SAMPLES payload: quaternion int16[4], status u8. @since 0.1.0 */
#define GK_PROTO_COMPACT_UNIT_BYTES 9
/** Fixed part of the DEVICE_INFO payload, before the topology (3 bytes per unit). @since 0.1.0 */
#define GK_PROTO_DEVICE_INFO_FIXED_BYTES 66
/** Largest packet (version + type + payload), without CRC and framing. @since 0.1.0 */
#define GK_PROTO_MAX_PACKET_BYTES 508
/** First protocol minor whose DEVICE_INFO carries the unit-state extension after the topology:
 *  a DEVICE_INFO whose protocol_minor is at least this must hold it whole. */
#define GK_PROTO_DEVICE_INFO_EXT_MINOR 2
/** Fixed part of the extension: calib_status u8, problem unit u8, problem sensor u8, problem
 *  offset u32. */
#define GK_PROTO_DEVICE_INFO_EXT_FIXED_BYTES 7
/** One unit of the extension: mag_asa u8[3], flags u8, calib u8. */
#define GK_PROTO_DEVICE_INFO_EXT_UNIT_BYTES 5
/** Payload bytes of a DEVICE_INFO of n units without the extension (protocol 1.0, 1.1). */
#define GK_PROTO_DEVICE_INFO_PAYLOAD_BYTES_V1_1(n) (GK_PROTO_DEVICE_INFO_FIXED_BYTES + 3u * (n))
/** Payload bytes of a DEVICE_INFO of n units with the extension (protocol 1.2): 217 for 18. */
#define GK_PROTO_DEVICE_INFO_PAYLOAD_BYTES_V1_2(n)                                     \
  (GK_PROTO_DEVICE_INFO_PAYLOAD_BYTES_V1_1(n) + GK_PROTO_DEVICE_INFO_EXT_FIXED_BYTES + \
   (size_t)GK_PROTO_DEVICE_INFO_EXT_UNIT_BYTES * (n))

/** Upper bound of COBS-encoding n bytes (exact worst case is n + ceil(n/254), 1 for n=0). */
#define GK_PROTO_COBS_MAX_ENCODED(n) ((n) + (n) / 254u + 1u)
/** Upper bound of a whole frame (two delimiters included) for a packet of n bytes. @since 0.1.0 */
#define GK_PROTO_FRAME_MAX_BYTES_FOR_PACKET(n) \
  (GK_PROTO_COBS_MAX_ENCODED((n) + GK_PROTO_CRC_BYTES) + 2u)
/** Largest frame on the wire, delimiters included: 517 bytes. A buffer this size always fits one
 *  encoded packet. @since 0.1.0 */
#define GK_PROTO_MAX_FRAME_BYTES GK_PROTO_FRAME_MAX_BYTES_FOR_PACKET(GK_PROTO_MAX_PACKET_BYTES)
/** Packet bytes of a RAW_SAMPLES packet of n units (358 for 18). @since 0.1.0 */
#define GK_PROTO_RAW_PACKET_BYTES(n) \
  (GK_PROTO_PACKET_HEADER_BYTES + GK_PROTO_SAMPLE_HEADER_BYTES + (n)*GK_PROTO_RAW_UNIT_BYTES)
/** Packet bytes of a COMPACT_SAMPLES packet of n units (178 for 18). @since 0.1.0 */
#define GK_PROTO_COMPACT_PACKET_BYTES(n) \
  (GK_PROTO_PACKET_HEADER_BYTES + GK_PROTO_SAMPLE_HEADER_BYTES + (n)*GK_PROTO_COMPACT_UNIT_BYTES)

/** Largest ::gk_proto_calib_cue value a CMD_CALIB_CUE may carry. */
#define GK_PROTO_CUE_LAST GK_PROTO_CUE_FORWARD_POSE

/** Quaternion components on the wire are Q14: value = int16 / 16384 (range [-2, 2)). */
#define GK_PROTO_Q14_ONE 16384

/** @} */

/** @defgroup proto_enums Enumerations and bit masks
 *  @{ */

/** @brief Result of a protocol call: ::GK_PROTO_OK or a negative code. Never renumbered. */
typedef enum gk_proto_result {
  GK_PROTO_OK = 0,                      /**< Success. */
  GK_PROTO_ERR_INVALID_ARGUMENT = -1,   /**< A null pointer where one is required. */
  GK_PROTO_ERR_BUFFER_TOO_SMALL = -2,   /**< The output buffer cannot hold the result. */
  GK_PROTO_ERR_INVALID_PACKET = -3,     /**< A field is out of range (unit_count > 18...). */
  GK_PROTO_ERR_UNKNOWN_TYPE = -4,       /**< The packet type is not one of this version. */
  GK_PROTO_ERR_TRUNCATED = -5,          /**< Bytes end before the fields of the type do. */
  GK_PROTO_ERR_VERSION = -6,            /**< The packet's version byte is not ours. */
  GK_PROTO_ERR_CRC = -7,                /**< The CRC-32C trailer does not match. */
  GK_PROTO_ERR_COBS = -8,               /**< The bytes are not valid COBS. */
  GK_PROTO_ERR_OVERSIZE = -9,           /**< Larger than GK_PROTO_MAX_PACKET_BYTES. */
  GK_PROTO_RESULT_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_proto_result;

/**
 * @brief Packet types: the second byte of every packet.
 *
 * 0x01..0x7F travel device to host; 0x80..0xFE are host commands, whose payload always begins
 * with a u16 token, so that a device can NACK a command type it does not know.
 * 0x00 never travels: the decoder uses it for a packet it could not interpret.
 */
typedef enum gk_proto_packet_type {
  GK_PROTO_PKT_UNKNOWN = 0x00,               /**< Decoder only: see ::gk_proto_unknown. */
  GK_PROTO_PKT_DEVICE_INFO = 0x01,           /**< Device hello / reply to GET_INFO. */
  GK_PROTO_PKT_RAW_SAMPLES = 0x02,           /**< One sweep of raw accel/gyro/mag counts. */
  GK_PROTO_PKT_COMPACT_SAMPLES = 0x03,       /**< One sweep of on-device orientations. */
  GK_PROTO_PKT_ACK = 0x10,                   /**< Command succeeded (no reply data). */
  GK_PROTO_PKT_NACK = 0x11,                  /**< Command refused, with a reason. */
  GK_PROTO_PKT_TIME_SYNC_REPLY = 0x12,       /**< Reply to CMD_TIME_SYNC. */
  GK_PROTO_PKT_CALIB_DATA = 0x13,            /**< Reply to CMD_READ_CALIB: one blob chunk. */
  GK_PROTO_PKT_CMD_GET_INFO = 0x80,          /**< Ask for DEVICE_INFO. Frozen in every version. */
  GK_PROTO_PKT_CMD_START = 0x81,             /**< Start streaming sample frames. */
  GK_PROTO_PKT_CMD_STOP = 0x82,              /**< Stop streaming. */
  GK_PROTO_PKT_CMD_SET_RATE = 0x83,          /**< Set the sample rate, Hz. */
  GK_PROTO_PKT_CMD_SET_MODE = 0x84,          /**< Raw or compact sample frames. */
  GK_PROTO_PKT_CMD_TIME_SYNC = 0x85,         /**< Host time in, device time out. */
  GK_PROTO_PKT_CMD_READ_CALIB = 0x86,        /**< Read a chunk of the calibration blob. */
  GK_PROTO_PKT_CMD_WRITE_CALIB = 0x87,       /**< Write a chunk of the calibration blob. */
  GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER = 0x88, /**< Reboot into the DFU bootloader. Frozen. */
  GK_PROTO_PKT_CMD_CALIB_CUE = 0x89,         /**< The calibration step the user is at (1.3). */
  GK_PROTO_PACKET_TYPE_MAX_ENUM = 0x7FFFFFFF /**< Pins the enum to 32 bits. */
} gk_proto_packet_type;

/** @brief Which arm. */
typedef enum gk_proto_side {
  GK_PROTO_SIDE_LEFT = 0,
  GK_PROTO_SIDE_RIGHT = 1,
  GK_PROTO_SIDE_MAX_ENUM = 0x7FFFFFFF
} gk_proto_side;

/** @brief What the device streams after CMD_START. */
typedef enum gk_proto_mode {
  GK_PROTO_MODE_RAW = 0,     /**< RAW_SAMPLES: counts straight from the sensors. */
  GK_PROTO_MODE_COMPACT = 1, /**< COMPACT_SAMPLES: orientations fused on the device. */
  GK_PROTO_MODE_MAX_ENUM = 0x7FFFFFFF
} gk_proto_mode;

/** @brief The body segment a unit sits on (DESIGN.md "The hand pose"), wire values 0..17. */
typedef enum gk_proto_segment {
  GK_PROTO_SEG_UPPER_ARM = 0,
  GK_PROTO_SEG_FOREARM = 1,
  GK_PROTO_SEG_HAND = 2,
  GK_PROTO_SEG_THUMB_METACARPAL = 3,
  GK_PROTO_SEG_THUMB_PROXIMAL = 4,
  GK_PROTO_SEG_THUMB_DISTAL = 5,
  GK_PROTO_SEG_INDEX_PROXIMAL = 6,
  GK_PROTO_SEG_INDEX_INTERMEDIATE = 7,
  GK_PROTO_SEG_INDEX_DISTAL = 8,
  GK_PROTO_SEG_MIDDLE_PROXIMAL = 9,
  GK_PROTO_SEG_MIDDLE_INTERMEDIATE = 10,
  GK_PROTO_SEG_MIDDLE_DISTAL = 11,
  GK_PROTO_SEG_RING_PROXIMAL = 12,
  GK_PROTO_SEG_RING_INTERMEDIATE = 13,
  GK_PROTO_SEG_RING_DISTAL = 14,
  GK_PROTO_SEG_LITTLE_PROXIMAL = 15,
  GK_PROTO_SEG_LITTLE_INTERMEDIATE = 16,
  GK_PROTO_SEG_LITTLE_DISTAL = 17,
  GK_PROTO_SEGMENT_COUNT = 18,
  GK_PROTO_SEGMENT_MAX_ENUM = 0x7FFFFFFF
} gk_proto_segment;

/** @brief Why a command was refused (NACK reason byte). Never renumbered. */
typedef enum gk_proto_nack_reason {
  GK_PROTO_NACK_UNKNOWN_COMMAND = 1, /**< The device does not know this command type. */
  GK_PROTO_NACK_MALFORMED = 2,       /**< The payload is too short or a field is invalid. */
  GK_PROTO_NACK_BAD_ARGUMENT = 3,    /**< A value is outside what the device supports. */
  GK_PROTO_NACK_WRONG_STATE = 4,     /**< Not now (e.g. SET_RATE while streaming). */
  GK_PROTO_NACK_UNSUPPORTED = 5,     /**< Known but not available on this hardware/firmware. */
  GK_PROTO_NACK_OUT_OF_RANGE = 6,    /**< Calibration offset/length beyond the capacity. */
  GK_PROTO_NACK_STORAGE_ERROR = 7,   /**< Flash erase/write failed. */
  GK_PROTO_NACK_CALIB_INVALID = 8,   /**< The committed blob failed the device's checks. */
  GK_PROTO_NACK_BUSY = 9,            /**< A previous command is still running; retry later. */
  GK_PROTO_NACK_REASON_MAX_ENUM = 0x7FFFFFFF
} gk_proto_nack_reason;

/** @brief What CMD_CALIB_CUE tells the glove the user is asked to do now (protocol 1.3). A real
 *  glove shows it (LED, haptics); the simulated wearer does it. Never renumbered. */
typedef enum gk_proto_calib_cue {
  GK_PROTO_CUE_NONE = 0,         /**< No calibration step: the user moves freely. */
  GK_PROTO_CUE_SENSOR_SWEEP = 1, /**< Sensor calibration: turn the arm through many
                                      orientations, holding each still for about a second. */
  GK_PROTO_CUE_KEEP_STILL = 2,   /**< Gyro bias: keep the arm and hand perfectly still. */
  GK_PROTO_CUE_N_POSE = 3,       /**< Pose calibration: hold the N-pose (arms hanging, palms in). */
  GK_PROTO_CUE_FORWARD_POSE = 4, /**< Pose calibration: arms straight forward, palms down. */
  GK_PROTO_CUE_MAX_ENUM = 0x7FFFFFFF
} gk_proto_calib_cue;

/* Per-unit status bits (raw and compact units). Bits not listed are sent as 0, ignored on read. */
/** An accelerometer axis read full scale (+32767 or -32768) in this sample. */
#define GK_PROTO_UNIT_ACCEL_SATURATED 0x01u
/** A gyroscope axis read full scale in this sample. */
#define GK_PROTO_UNIT_GYRO_SATURATED 0x02u
/** The AK8963 reported magnetic overflow (HOFL): the mag values are invalid. */
#define GK_PROTO_UNIT_MAG_OVERFLOW 0x04u
/** No new magnetometer sample since the previous frame: mag values repeat the last ones. */
#define GK_PROTO_UNIT_MAG_NOT_READY 0x08u
/** The AK8963 does not answer (through the MPU9250's I2C master): mag values are 0. */
#define GK_PROTO_UNIT_MAG_MISSING 0x10u
/** The MPU9250 does not answer on its SPI chip select: every value of the unit is 0. */
#define GK_PROTO_UNIT_MISSING 0x20u
/** Compact only: the on-device filter has not converged; the quaternion is not to be used. */
#define GK_PROTO_UNIT_ORIENTATION_INVALID 0x40u
/** Compact only (protocol 1.1): the on-device filter fuses this unit without a sensor
 *  calibration (no record for it in the device's calibration blob, its record's ranges differ
 *  from the configured ones, or the blob was refused): the counts get the datasheet scales only. */
#define GK_PROTO_UNIT_UNCALIBRATED 0x80u

/** Sample frame flag: the device dropped frames before this one (its transmit queue was full);
 *  their sequence numbers were used, so the host also sees the gap. */
#define GK_PROTO_SAMPLE_DEVICE_OVERRUN 0x01u

/** DEVICE_INFO flag: the device is streaming sample frames. */
#define GK_PROTO_INFO_STREAMING 0x01u
/** DEVICE_INFO flag: a valid calibration blob is stored on the device. */
#define GK_PROTO_INFO_CALIB_STORED 0x02u

/** DEVICE_INFO 1.2 unit flag: mag_asa holds the AK8963's fuse-ROM values, read at bring-up
 *  (clear: the AK8963 did not answer then, the host uses no adjustment, 128). */
#define GK_PROTO_UNIT_STATE_ASA_VALID 0x01u

/** DEVICE_INFO 1.2 calib_problem.unit: the refusal is not about one unit's record. */
#define GK_PROTO_CALIB_PROBLEM_NO_UNIT 0xFFu

/** @brief DEVICE_INFO 1.2: how the device uses its stored blob for a unit (compact mode's
 *  conversion; firmware/README.md "Calibration in compact mode"). Never renumbered; a host
 *  shows values it does not know by number. */
typedef enum gk_proto_unit_calib {
  GK_PROTO_UNIT_CALIB_NONE = 0,           /**< No blob stored, or no record of this unit in it. */
  GK_PROTO_UNIT_CALIB_APPLIED = 1,        /**< The unit's record corrects its counts. */
  GK_PROTO_UNIT_CALIB_RANGE_MISMATCH = 2, /**< The record's gyro/accel range is not the one
                                               configured: not applied. */
  GK_PROTO_UNIT_CALIB_BLOB_REFUSED = 3,   /**< The whole blob was refused (calib_problem). */
  GK_PROTO_UNIT_CALIB_MAX_ENUM = 0x7FFFFFFF
} gk_proto_unit_calib;

/** CMD_WRITE_CALIB flag: after this chunk, validate the blob and persist it to flash. */
#define GK_PROTO_CALIB_COMMIT 0x01u

/** @} */

/** @defgroup proto_packets Packets (in-memory values; wire layout in docs/protocol.md)
 *  @{ */

/** @brief Where one unit sits and how it is wired. */
typedef struct gk_proto_unit_topology {
  uint8_t segment;     /**< A ::gk_proto_segment, 0..17. */
  uint8_t spi_bus;     /**< Which SPI string (bus) of the controller the unit is on. */
  uint8_t chip_select; /**< The unit's chip-select line on that bus. */
} gk_proto_unit_topology;

/** @brief DEVICE_INFO 1.2: why the device refused its stored calibration blob. The status codes
 *  are those of the shared blob reader (sdk/src/protocol/gk_calib_blob.h gk_calib_blob_status,
 *  never renumbered; the protocol moves the number and does not interpret it). */
typedef struct gk_proto_calib_problem {
  uint8_t status;  /**< 0: accepted, or none stored; else the reason it was refused (1..). */
  uint8_t unit;    /**< Unit record at fault, 0..17; GK_PROTO_CALIB_PROBLEM_NO_UNIT: none. */
  uint8_t sensor;  /**< Sensor of that record: 0 none, 1 accel, 2 gyro, 3 mag. */
  uint32_t offset; /**< Byte offset in the blob of the field at fault (0: the header). */
} gk_proto_calib_problem;

/** @brief DEVICE_INFO 1.2: what bring-up found on one unit and how its calibration is used. */
typedef struct gk_proto_unit_state {
  uint8_t mag_asa[3]; /**< AK8963 fuse-ROM ASAX, ASAY, ASAZ (valid with ASA_VALID). */
  uint8_t flags;      /**< GK_PROTO_UNIT_STATE_* bits. */
  uint8_t calib;      /**< A ::gk_proto_unit_calib. */
} gk_proto_unit_state;

/** @brief DEVICE_INFO: sent unsolicited at boot (token 0) and as the reply to CMD_GET_INFO. */
typedef struct gk_proto_device_info {
  uint8_t protocol_major;  /**< GK_PROTO_VERSION_MAJOR of the firmware. */
  uint8_t protocol_minor;  /**< GK_PROTO_VERSION_MINOR of the firmware. */
  uint16_t token;          /**< Token of the GET_INFO answered; 0 when unsolicited. */
  uint8_t firmware_major;  /**< Firmware version. */
  uint8_t firmware_minor;  /**< Firmware version. */
  uint16_t firmware_patch; /**< Firmware version. */
  uint32_t hardware_id;    /**< Board identity/revision, assigned by the manufacturer. */
  char serial[GK_PROTO_SERIAL_MAX + 1]; /**< Printable ASCII, NUL-terminated (max 24 chars). */
  uint8_t side;                         /**< A ::gk_proto_side. */
  uint8_t mode;                         /**< Current ::gk_proto_mode. */
  uint8_t flags;                        /**< GK_PROTO_INFO_* bits. */
  uint8_t unit_count;                   /**< Units in topology order, 0..GK_PROTO_MAX_UNITS. */
  uint16_t sample_rate_hz;              /**< Current sample frame rate, Hz. */
  uint16_t max_sample_rate_hz;          /**< Largest rate CMD_SET_RATE accepts, Hz. */
  uint16_t gyro_range_dps;              /**< Gyro full scale, +-deg/s (250, 500, 1000, 2000). */
  uint16_t accel_range_g;               /**< Accel full scale, +-g (2, 4, 8, 16). */
  uint16_t mag_range_uT;                /**< Mag full scale, +-uT (4912 for the AK8963). */
  uint32_t gyro_scale_ndps_per_lsb;     /**< Gyro scale, 1e-9 deg/s per count (60975610 at 2000). */
  uint32_t accel_scale_ng_per_lsb;      /**< Accel scale, 1e-9 g per count (488281 at 16 g). */
  uint32_t mag_scale_nuT_per_lsb;       /**< Mag scale, 1e-9 uT per count (150000000 = 0.15 uT). */
  uint32_t calib_capacity_bytes;        /**< Size of the device's calibration blob storage. */
  gk_proto_unit_topology units[GK_PROTO_MAX_UNITS]; /**< [unit_count] entries, in unit order. */
  /** Protocol 1.2 extension, on the wire only when protocol_minor >=
   *  GK_PROTO_DEVICE_INFO_EXT_MINOR (gk_proto_device_info_has_unit_state()); decoded from an
   *  older device it is all zero. Encoders write it by the same rule. */
  gk_proto_calib_problem calib_problem;
  gk_proto_unit_state unit_state[GK_PROTO_MAX_UNITS]; /**< [unit_count] entries, unit order. */
} gk_proto_device_info;

/** @brief 1 when @p info carries the protocol 1.2 unit-state extension (ASA, calib_problem). */
static inline int gk_proto_device_info_has_unit_state(const gk_proto_device_info *info) {
  return info->protocol_minor >= GK_PROTO_DEVICE_INFO_EXT_MINOR;
}

/** @brief One unit of a RAW_SAMPLES frame: sensor registers as read, no remapping or scaling.
 *  Accel and gyro are in the MPU9250's axes, mag in the AK8963's own axes (see docs). */
typedef struct gk_proto_raw_unit {
  int16_t accel_lsb[3]; /**< x, y, z counts; times accel_scale_ng_per_lsb * 1e-9 = g. */
  int16_t gyro_lsb[3];  /**< x, y, z counts; times gyro_scale_ndps_per_lsb * 1e-9 = deg/s. */
  int16_t mag_lsb[3];   /**< x, y, z counts; times mag_scale_nuT_per_lsb * 1e-9 = uT. */
  uint8_t status;       /**< GK_PROTO_UNIT_* bits. */
} gk_proto_raw_unit;

/** @brief RAW_SAMPLES: one sweep over all units. */
typedef struct gk_proto_raw_samples {
  uint32_t seq;       /**< Sample frame counter (shared with compact), +1 per frame, wraps. */
  uint64_t t_us;      /**< Device clock at the start of the sweep, microseconds since boot. */
  uint8_t flags;      /**< GK_PROTO_SAMPLE_* bits. */
  uint8_t unit_count; /**< Entries used in units[], 0..GK_PROTO_MAX_UNITS, in unit order. */
  gk_proto_raw_unit units[GK_PROTO_MAX_UNITS];
} gk_proto_raw_samples;

/** @brief One unit of a COMPACT_SAMPLES frame. */
typedef struct gk_proto_compact_unit {
  int16_t q_nav_from_imu_q14[4]; /**< (w, x, y, z), Q14; nav frame is East-North-Up. */
  uint8_t status;                /**< GK_PROTO_UNIT_* bits. */
} gk_proto_compact_unit;

/** @brief COMPACT_SAMPLES: one sweep of on-device orientations. */
typedef struct gk_proto_compact_samples {
  uint32_t seq;       /**< Sample frame counter (shared with raw), +1 per frame, wraps. */
  uint64_t t_us;      /**< Device clock at the start of the sweep, microseconds since boot. */
  uint8_t flags;      /**< GK_PROTO_SAMPLE_* bits. */
  uint8_t unit_count; /**< Entries used in units[], 0..GK_PROTO_MAX_UNITS. */
  gk_proto_compact_unit units[GK_PROTO_MAX_UNITS];
} gk_proto_compact_samples;

/** @brief ACK: the command with this token succeeded. */
typedef struct gk_proto_ack {
  uint16_t token;  /**< Token of the command. */
  uint8_t command; /**< Packet type of the command (a ::gk_proto_packet_type). */
} gk_proto_ack;

/** @brief NACK: the command with this token was refused. */
typedef struct gk_proto_nack {
  uint16_t token;  /**< Token of the command. */
  uint8_t command; /**< Packet type of the command, as received. */
  uint8_t reason;  /**< A ::gk_proto_nack_reason. */
} gk_proto_nack;

/** @brief TIME_SYNC_REPLY: four timestamps for offset/drift estimation (NTP style). */
typedef struct gk_proto_time_sync_reply {
  uint16_t token;          /**< Token of the CMD_TIME_SYNC. */
  int64_t host_t_ns;       /**< The command's host_t_ns, echoed unchanged. */
  uint64_t device_rx_t_us; /**< Device clock when the command's frame was received. */
  uint64_t device_tx_t_us; /**< Device clock when this reply was queued for sending. */
} gk_proto_time_sync_reply;

/** @brief CALIB_DATA: a chunk of the device's calibration blob. */
typedef struct gk_proto_calib_data {
  uint16_t token;        /**< Token of the CMD_READ_CALIB. */
  uint32_t offset;       /**< Byte offset of data[0] in the blob. */
  uint32_t total_length; /**< Length of the stored blob (0: none stored). */
  uint16_t length;       /**< Bytes in data, 0..GK_PROTO_CALIB_CHUNK_MAX. */
  uint8_t data[GK_PROTO_CALIB_CHUNK_MAX];
} gk_proto_calib_data;

/** @brief A command without arguments: CMD_GET_INFO, CMD_START, CMD_STOP. */
typedef struct gk_proto_cmd_plain {
  uint16_t token; /**< Chosen by the host, nonzero; echoed in the reply. */
} gk_proto_cmd_plain;

/** @brief CMD_SET_RATE. */
typedef struct gk_proto_cmd_set_rate {
  uint16_t token;
  uint16_t rate_hz; /**< Sample frames per second, 1..max_sample_rate_hz. */
} gk_proto_cmd_set_rate;

/** @brief CMD_SET_MODE. */
typedef struct gk_proto_cmd_set_mode {
  uint16_t token;
  uint8_t mode; /**< A ::gk_proto_mode. */
} gk_proto_cmd_set_mode;

/** @brief CMD_TIME_SYNC. */
typedef struct gk_proto_cmd_time_sync {
  uint16_t token;
  int64_t host_t_ns; /**< Host monotonic clock at sending, ns; opaque to the device. */
} gk_proto_cmd_time_sync;

/** @brief CMD_READ_CALIB. */
typedef struct gk_proto_cmd_read_calib {
  uint16_t token;
  uint32_t offset; /**< Byte offset in the blob. */
  uint16_t length; /**< Bytes wanted, 1..GK_PROTO_CALIB_CHUNK_MAX. */
} gk_proto_cmd_read_calib;

/** @brief CMD_WRITE_CALIB. */
typedef struct gk_proto_cmd_write_calib {
  uint16_t token;
  uint32_t offset;       /**< Byte offset of data[0] in the blob. */
  uint32_t total_length; /**< Length of the whole blob being written. */
  uint8_t flags;         /**< GK_PROTO_CALIB_COMMIT on the last chunk. */
  uint16_t length;       /**< Bytes in data, 0..GK_PROTO_CALIB_CHUNK_MAX. */
  uint8_t data[GK_PROTO_CALIB_CHUNK_MAX];
} gk_proto_cmd_write_calib;

/** @brief CMD_REBOOT_BOOTLOADER. */
typedef struct gk_proto_cmd_reboot {
  uint16_t token;
  uint32_t magic; /**< Must be GK_PROTO_BOOTLOADER_MAGIC, else NACK BAD_ARGUMENT. */
} gk_proto_cmd_reboot;

/** @brief CMD_CALIB_CUE (protocol 1.3). */
typedef struct gk_proto_cmd_calib_cue {
  uint16_t token;
  uint8_t cue; /**< A ::gk_proto_calib_cue; an unknown value is BAD_ARGUMENT. */
} gk_proto_cmd_calib_cue;

/** @brief What the decoder delivers for a valid frame (CRC good) it cannot interpret:
 *  an unknown type or a foreign major version. */
typedef struct gk_proto_unknown {
  uint8_t version;      /**< The packet's version byte. */
  uint8_t type;         /**< The packet's type byte. */
  uint8_t has_token;    /**< 1 when type is in the command range and token could be read. */
  uint16_t token;       /**< The command token (payload bytes 0..1) when has_token. */
  uint16_t payload_len; /**< Payload bytes after the 2-byte header. */
} gk_proto_unknown;

/** @brief Any packet: `type` says which member of `body` is valid. */
typedef struct gk_proto_packet {
  uint8_t version;           /**< Decoded: the version byte. Ignored by encoders. */
  gk_proto_packet_type type; /**< Selects the body member. */
  union {
    gk_proto_device_info device_info;         /**< GK_PROTO_PKT_DEVICE_INFO */
    gk_proto_raw_samples raw;                 /**< GK_PROTO_PKT_RAW_SAMPLES */
    gk_proto_compact_samples compact;         /**< GK_PROTO_PKT_COMPACT_SAMPLES */
    gk_proto_ack ack;                         /**< GK_PROTO_PKT_ACK */
    gk_proto_nack nack;                       /**< GK_PROTO_PKT_NACK */
    gk_proto_time_sync_reply time_sync_reply; /**< GK_PROTO_PKT_TIME_SYNC_REPLY */
    gk_proto_calib_data calib_data;           /**< GK_PROTO_PKT_CALIB_DATA */
    gk_proto_cmd_plain cmd;                   /**< CMD_GET_INFO, CMD_START, CMD_STOP */
    gk_proto_cmd_set_rate set_rate;           /**< GK_PROTO_PKT_CMD_SET_RATE */
    gk_proto_cmd_set_mode set_mode;           /**< GK_PROTO_PKT_CMD_SET_MODE */
    gk_proto_cmd_time_sync time_sync;         /**< GK_PROTO_PKT_CMD_TIME_SYNC */
    gk_proto_cmd_read_calib read_calib;       /**< GK_PROTO_PKT_CMD_READ_CALIB */
    gk_proto_cmd_write_calib write_calib;     /**< GK_PROTO_PKT_CMD_WRITE_CALIB */
    gk_proto_cmd_reboot reboot;               /**< GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER */
    gk_proto_cmd_calib_cue calib_cue;         /**< GK_PROTO_PKT_CMD_CALIB_CUE */
    gk_proto_unknown unknown;                 /**< GK_PROTO_PKT_UNKNOWN (decoder only) */
  } body;
} gk_proto_packet;

/** @} */

/** @defgroup proto_codec Encoding and parsing
 *  @{ */

/** @brief Name of a result, e.g. "GK_PROTO_ERR_CRC"; "GK_PROTO_ERR_UNRECOGNIZED" otherwise. */
const char *gk_proto_result_string(gk_proto_result result);

/** @brief Name of a packet type, e.g. "RAW_SAMPLES"; "UNKNOWN" for any other value. */
const char *gk_proto_packet_type_string(uint32_t type);

/**
 * @brief CRC-32C (Castagnoli; reflected poly 0x82F63B78, init and xorout 0xFFFFFFFF).
 * Incremental like zlib's crc32(): start with crc = 0, pass the previous result to continue.
 * gk_proto_crc32c(0, "123456789", 9) == 0xE3069283.
 */
uint32_t gk_proto_crc32c(uint32_t crc, const void *data, size_t len);

/**
 * @brief COBS-encodes @p in (any bytes) into @p out, which then holds no 0x00 byte.
 * Writes no delimiter. Needs capacity GK_PROTO_COBS_MAX_ENCODED(in_len); @p out must not overlap
 * @p in.
 */
gk_proto_result gk_proto_cobs_encode(uint8_t *out, size_t capacity, size_t *out_len,
                                     const uint8_t *in, size_t in_len);

/**
 * @brief Decodes COBS bytes (without delimiter). @p out may equal @p in (in-place decoding) but
 * must not overlap it otherwise. Fails with GK_PROTO_ERR_COBS on a 0x00 byte or a code that
 * runs past the end.
 */
gk_proto_result gk_proto_cobs_decode(uint8_t *out, size_t capacity, size_t *out_len,
                                     const uint8_t *in, size_t in_len);

/**
 * @brief Writes the packet bytes (version, type, payload; no CRC, no framing) of @p packet.
 * Validates the packet: unit_count <= 18, chunk length <= 256, serial printable, type known.
 * GK_PROTO_MAX_PACKET_BYTES of capacity always suffice.
 */
gk_proto_result gk_proto_serialize(uint8_t *out, size_t capacity, size_t *out_len,
                                   const gk_proto_packet *packet);

/**
 * @brief Parses packet bytes (version, type, payload; CRC already checked and removed).
 * Bytes after the fields this version knows are ignored (minor-version additions). A foreign
 * version or an unknown type gives GK_PROTO_ERR_VERSION / GK_PROTO_ERR_UNKNOWN_TYPE and fills
 * @p out as GK_PROTO_PKT_UNKNOWN; too few bytes or an invalid field give
 * GK_PROTO_ERR_TRUNCATED / GK_PROTO_ERR_INVALID_PACKET.
 */
gk_proto_result gk_proto_parse(gk_proto_packet *out, const uint8_t *bytes, size_t len);

/**
 * @brief Frames arbitrary packet bytes: writes `0x00, COBS(bytes || CRC-32C LE), 0x00`.
 * @p len must be 2..GK_PROTO_MAX_PACKET_BYTES; GK_PROTO_MAX_FRAME_BYTES of capacity suffice.
 */
gk_proto_result gk_proto_frame(uint8_t *out, size_t capacity, size_t *out_len, const uint8_t *bytes,
                               size_t len);

/** @brief Serializes and frames @p packet: the complete wire bytes of one frame. */
gk_proto_result gk_proto_encode(uint8_t *out, size_t capacity, size_t *out_len,
                                const gk_proto_packet *packet);

/** @brief gk_proto_encode() of a RAW_SAMPLES packet, without building a gk_proto_packet. */
gk_proto_result gk_proto_encode_raw_samples(uint8_t *out, size_t capacity, size_t *out_len,
                                            const gk_proto_raw_samples *samples);

/** @brief gk_proto_encode() of a COMPACT_SAMPLES packet, without building a gk_proto_packet. */
gk_proto_result gk_proto_encode_compact_samples(uint8_t *out, size_t capacity, size_t *out_len,
                                                const gk_proto_compact_samples *samples);

/** @brief A quaternion component in [-2, 2) to Q14, rounded to nearest, saturated. */
static inline int16_t gk_proto_q14_from_double(double v) {
  double scaled = v * (double)GK_PROTO_Q14_ONE;
  if (scaled != scaled) return (int16_t)0; /* NaN */
  if (scaled >= 32767.0) return (int16_t)32767;
  if (scaled <= -32768.0) return (int16_t)-32768;
  return (int16_t)(scaled >= 0.0 ? scaled + 0.5 : scaled - 0.5);
}

/** @brief A Q14 quaternion component to its value. */
static inline double gk_proto_q14_to_double(int16_t q) {
  return (double)q / (double)GK_PROTO_Q14_ONE;
}

/** @} */

/** @defgroup proto_decoder Streaming decoder
 *  @{ */

/** @brief Decoder counters; they only grow (until gk_proto_decoder_init()). */
typedef struct gk_proto_decoder_stats {
  uint64_t bytes_in;          /**< Bytes fed. */
  uint64_t frames_ok;         /**< Frames with valid COBS and CRC (includes unknown/version). */
  uint64_t packets_delivered; /**< Packets handed out (known types and GK_PROTO_PKT_UNKNOWN). */
  uint64_t crc_errors;        /**< Frames whose CRC-32C did not match. */
  uint64_t framing_errors;    /**< Frames that were not valid COBS or shorter than 6 bytes. */
  uint64_t oversize_frames;   /**< Frames longer than GK_PROTO_MAX_FRAME_BYTES (discarded). */
  uint64_t bytes_skipped;     /**< Non-delimiter bytes that belonged to no valid frame. */
  uint64_t empty_frames;      /**< Zero-length frames (two delimiters in a row): harmless. */
  uint64_t malformed;         /**< Valid CRC but the payload is truncated or a field invalid. */
  uint64_t unknown_types;     /**< Valid frames of a type this version does not know. */
  uint64_t
      version_mismatches; /**< Valid frames whose version byte is not GK_PROTO_VERSION_MAJOR. */
  uint64_t seq_gaps;      /**< Sample frames whose seq was not previous + 1 (forward jumps). */
  uint64_t seq_missing;   /**< Sample frames lost in those gaps (sum of the jumps - 1). */
  uint64_t seq_restarts;  /**< Backward seq jumps (device reboot): tracking restarts. */
} gk_proto_decoder_stats;

/**
 * @brief A streaming decoder. Allocate it anywhere (static, stack, member); no heap.
 * Only `stats`, `last_malformed_type` and `last_malformed_result` are for reading; the other
 * members are private state.
 */
typedef struct gk_proto_decoder {
  gk_proto_decoder_stats stats; /**< Counters, readable at any time by the owning thread. */
  uint32_t last_seq;            /**< Private: seq of the last sample frame. */
  uint8_t have_seq;             /**< Private: last_seq is valid. */
  /** The type byte of the last malformed packet (a valid frame whose payload gk_proto_parse()
   *  refused; counted in stats.malformed, not handed out), 0 before any; with
   *  last_malformed_result, what a host tells a user instead of "no answer". */
  uint8_t last_malformed_type;
  int8_t last_malformed_result;          /**< The gk_proto_result of that refusal; 0 before any. */
  uint8_t state;                         /**< Private: hunting / in frame / discarding. */
  uint16_t len;                          /**< Private: bytes in buf. */
  uint8_t buf[GK_PROTO_MAX_FRAME_BYTES]; /**< Private: encoded bytes. */
  uint8_t decoded[GK_PROTO_MAX_FRAME_BYTES]; /**< Private: decoded bytes. */
} gk_proto_decoder;

/** @brief Receives decoded packets from gk_proto_decoder_push(); @p packet valid during the call.
 */
typedef void (*gk_proto_packet_callback)(const gk_proto_packet *packet, void *payload);

/** @brief Resets @p decoder to its initial state: counters zero, no partial frame, hunting for
 *  the first delimiter (bytes before it are counted as skipped, not as errors). */
void gk_proto_decoder_init(gk_proto_decoder *decoder);

/**
 * @brief Consumes bytes from `*bytes` (advancing it and decreasing `*len`) until one packet is
 * decoded or the bytes run out. Returns 1 and fills @p out when a packet was decoded (bytes may
 * remain: call again), 0 when all bytes were consumed without one.
 * Usage: `while (gk_proto_decoder_next(&d, &p, &n, &pkt)) handle(&pkt);`
 */
int gk_proto_decoder_next(gk_proto_decoder *decoder, const uint8_t **bytes, size_t *len,
                          gk_proto_packet *out);

/** @brief Feeds all @p len bytes, calling @p callback for each packet; returns how many. */
size_t gk_proto_decoder_push(gk_proto_decoder *decoder, const uint8_t *bytes, size_t len,
                             gk_proto_packet_callback callback, void *payload);

/** @brief End of stream: a partial frame still buffered is dropped and counted (bytes_skipped,
 *  framing_errors). The decoder then hunts for a delimiter again. */
void gk_proto_decoder_finish(gk_proto_decoder *decoder);

/** @brief Forgets the sample sequence (next sample frame starts tracking afresh), e.g. after the
 *  host reopened the link. Counters are kept. The decoder does this itself on an unsolicited
 *  DEVICE_INFO (token 0: the device booted). */
void gk_proto_decoder_reset_sequence(gk_proto_decoder *decoder);

/** @} */

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* GK_PROTOCOL_GK_PROTOCOL_H */
