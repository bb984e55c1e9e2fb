/* SPDX-License-Identifier: Apache-2.0 */
/* The calibration blob's codec in C99, beside the wire protocol that carries the blob
 * (CMD_WRITE_CALIB / READ_CALIB): the one reader of the per-unit corrections, and a writer of
 * unit records, that both the SDK (stage protocol) and the firmware compile (docs/formats.md
 * "Calibration blob (device copy)"). The firmware's calib_store.c keeps only the flash slots.
 *
 * The SDK's C++ store (calibration_blob.{hpp,cpp}) writes the blob with gk_calib_blob_encode()
 * and reads it with the body reader below (gk_calib_blob_read_*), mapping the C records to its
 * own types and wording the refusals; it takes the plausibility limits from this header
 * (static_assert) and its tests check that every blob it writes is accepted by
 * gk_calib_blob_check() bit for bit (tests/store/calib_blob_c_test.cpp). The firmware's compact
 * mode applies the corrections read here to the counts before its QEKF (firmware/app/compact.cpp).
 *
 * What is checked here is a subset of what the C++ decoder refuses, so that a blob the SDK
 * writes is always accepted: the header (magic, version, length), the CRC-32C, the body's
 * structure (every field inside the blob, side and flag bytes 0/1, a serial of 1..24 printable
 * ASCII characters, no unit bit above 17, no bytes after the last field unless the minor version
 * is newer) and every value a correction is applied with (finite numbers, range codes, bias limits,
 * matrices whose ellipsoid is positive definite with gains inside the limits). Not checked (not
 * used on the device): times, version texts, reason texts, quality figures, pose quaternions.
 *
 * No heap and no state: the blob is read in place, byte by byte (never a struct laid over it). */
#ifndef GK_CALIB_BLOB_H
#define GK_CALIB_BLOB_H

#include <stddef.h>
#include <stdint.h>

#include "protocol/gk_sensor_units.h"

#ifdef __cplusplus
extern "C" {
#endif

/** First four bytes of every blob, "GKCL" as a u32 little-endian. */
#define GK_CALIB_BLOB_MAGIC 0x4C434B47u
/** Format version this reader reads (a newer minor only appends fields, which are skipped). */
#define GK_CALIB_BLOB_VERSION_MAJOR 1u
#define GK_CALIB_BLOB_VERSION_MINOR 0u
/** Header: magic u32, major u8, minor u8, flags u16, length u32, crc u32. */
#define GK_CALIB_BLOB_HEADER_BYTES 16u
/** Bits of the header's flags u16 (offset 6; readers before it was defined ignore it, writers
 *  before it wrote 0). The blob is a factory calibration, made on the production line
 *  (`glovekit factory-calibrate`). */
#define GK_CALIB_BLOB_FLAG_FACTORY 0x0001u
/** Units (segments) a blob can hold: bits 0..17 of unit_mask. */
#define GK_CALIB_BLOB_MAX_UNITS 18u
/** Longest serial number, characters (DEVICE_INFO's GK_PROTO_SERIAL_MAX). */
#define GK_CALIB_BLOB_SERIAL_MAX 24u
/** Bytes of one unit record without its reason text: ranges 5, three corrections of 12 f32,
 *  field norm f32, five quality f32, accepted u8, the reason's length u8. */
#define GK_CALIB_BLOB_UNIT_FIXED_BYTES 175u

/* Plausibility limits (calibration_record.hpp PlausibilityLimits, which static_asserts them
 * equal): a value beyond them is a corrupted record, not a calibration of a working unit. */
/** Singular values (gains) of the accelerometer and gyroscope corrections. */
#define GK_CALIB_BLOB_MIN_ACCEL_GYRO_GAIN 0.5
#define GK_CALIB_BLOB_MAX_ACCEL_GYRO_GAIN 2.0
/** Singular values of the magnetometer correction (soft iron may be strong). */
#define GK_CALIB_BLOB_MIN_MAG_GAIN 0.1
#define GK_CALIB_BLOB_MAX_MAG_GAIN 10.0
/** |bias| per axis: accel 2 g (m/s^2), gyro rad/s, mag the AK8963 range (uT). */
#define GK_CALIB_BLOB_MAX_ACCEL_BIAS_M_S2 (2.0 * GK_SU_STANDARD_GRAVITY_M_S2)
#define GK_CALIB_BLOB_MAX_GYRO_BIAS_RAD_S 1.0
#define GK_CALIB_BLOB_MAX_MAG_BIAS_UT ((double)GK_SU_MAG_RANGE_UT)
/** Field norm the mag correction maps onto, uT (0: unknown). */
#define GK_CALIB_BLOB_MAX_FIELD_NORM_UT 500.0

/** Why a blob (or one of its unit records) was refused. Never renumbered. */
typedef enum gk_calib_blob_status {
  GK_CALIB_BLOB_OK = 0,
  GK_CALIB_BLOB_TRUNCATED = 1,         /**< Shorter than the header, or than its length field. */
  GK_CALIB_BLOB_BAD_MAGIC = 2,         /**< Not "GKCL": not a calibration blob. */
  GK_CALIB_BLOB_BAD_VERSION = 3,       /**< A major version this reader cannot read (or 0). */
  GK_CALIB_BLOB_BAD_LENGTH = 4,        /**< Length field below 16 or below the bytes stored. */
  GK_CALIB_BLOB_BAD_CRC = 5,           /**< CRC-32C mismatch: the bytes were damaged. */
  GK_CALIB_BLOB_MALFORMED = 6,         /**< A field out of range, the body ending inside a field, or
                                            bytes after the last field. */
  GK_CALIB_BLOB_BAD_UNIT_MASK = 7,     /**< A unit bit above unit 17 (unit count). */
  GK_CALIB_BLOB_NOT_FINITE = 8,        /**< A correction, bias or field norm is NaN or infinite. */
  GK_CALIB_BLOB_BAD_RANGE_CODE = 9,    /**< A gyro or accel range code not 0..3. */
  GK_CALIB_BLOB_IMPLAUSIBLE_BIAS = 10, /**< |bias| beyond the limit. */
  GK_CALIB_BLOB_NOT_POSITIVE_DEFINITE = 11,  /**< The ellipsoid matrix A = C^T C (eq. 6) is not
                                                  positive definite (C singular), or C mirrors
                                                  the axes (det C <= 0). */
  GK_CALIB_BLOB_IMPLAUSIBLE_GAIN = 12,       /**< A gain (singular value of C) beyond limits. */
  GK_CALIB_BLOB_IMPLAUSIBLE_FIELD_NORM = 13, /**< Field norm negative or above the limit. */
  GK_CALIB_BLOB_OTHER_DEVICE = 14,           /**< A valid blob of another serial number or side
                                                  (gk_calib_blob_check_device()). */
  GK_CALIB_BLOB_STATUS_MAX_ENUM = 0x7FFFFFFF
} gk_calib_blob_status;

/** Which sensor of a unit record a problem is in. */
typedef enum gk_calib_blob_sensor {
  GK_CALIB_BLOB_SENSOR_NONE = 0,
  GK_CALIB_BLOB_SENSOR_ACCEL = 1,
  GK_CALIB_BLOB_SENSOR_GYRO = 2,
  GK_CALIB_BLOB_SENSOR_MAG = 3,
  GK_CALIB_BLOB_SENSOR_MAX_ENUM = 0x7FFFFFFF
} gk_calib_blob_sensor;

/** Where and why gk_calib_blob_check() refused a blob. */
typedef struct gk_calib_blob_problem {
  gk_calib_blob_status status;
  uint32_t offset;             /**< Byte offset of the field at fault (0 for the header). */
  int8_t unit;                 /**< Unit index 0..17 of the record at fault, -1: none. */
  gk_calib_blob_sensor sensor; /**< Sensor of that record at fault. */
} gk_calib_blob_problem;

/** One sensor's correction: calibrated = correction * (nominal - bias) (sensor_model.hpp;
 *  correction is G = M^-1 of eq. 6, bias is b of eq. 5), nominal the counts times the
 *  datasheet scale in the IMU axes. */
typedef struct gk_calib_blob_correction {
  float correction[9]; /**< Row-major. */
  float bias[3];       /**< accel m/s^2, gyro rad/s, mag uT. */
} gk_calib_blob_correction;

/** One unit record, as stored (float32). */
typedef struct gk_calib_blob_unit {
  uint8_t gyro_range;  /**< GYRO_FS_SEL code 0..3 (250..2000 deg/s). */
  uint8_t accel_range; /**< ACCEL_FS_SEL code 0..3 (2..16 g). */
  uint8_t mag_asa[3];  /**< AK8963 ASA bytes the nominal mag scale was computed with. */
  uint8_t accepted;    /**< The calibration session accepted the unit's fit (0/1). */
  gk_calib_blob_correction accel;
  gk_calib_blob_correction gyro;
  gk_calib_blob_correction mag;
  float mag_field_norm_uT;
  /** accel/mag residual rms fraction, accel/mag coverage fraction, gyro bias norm (rad/s). */
  float quality[5];
} gk_calib_blob_unit;

/** What gk_calib_blob_check() found in a valid blob. */
typedef struct gk_calib_blob_info {
  uint8_t version_major;
  uint8_t version_minor;
  uint8_t side; /**< 0 left, 1 right. */
  uint8_t pose_present;
  char serial[GK_CALIB_BLOB_SERIAL_MAX + 1]; /**< NUL-terminated. */
  uint32_t hardware_id;
  uint32_t length;    /**< Bytes of the blob (its header's length). */
  uint32_t unit_mask; /**< Bit s: unit s has a record. */
  /** Byte offset of unit s's record in the blob (0 when absent). */
  uint16_t unit_offset[GK_CALIB_BLOB_MAX_UNITS];
} gk_calib_blob_info;

/** The 16-byte header of a blob, as gk_calib_blob_check_header() found it. */
typedef struct gk_calib_blob_header {
  uint32_t magic;        /**< GK_CALIB_BLOB_MAGIC in a calibration blob. */
  uint8_t version_major; /**< Format major version. */
  uint8_t version_minor; /**< Format minor version (a newer one may append fields). */
  uint16_t flags;        /**< GK_CALIB_BLOB_FLAG_* bits (unknown ones are a newer writer's). */
  uint32_t length;       /**< The header's length field, bytes. */
  uint32_t stored_crc;   /**< The header's CRC-32C field. */
  uint32_t crc;          /**< CRC-32C of the bytes; 0 when a length check failed before it. */
} gk_calib_blob_header;

/** Checks the header of a blob of @p length bytes (untrusted), in this order: at least the
 *  header's 16 bytes (TRUNCATED), the magic (BAD_MAGIC), the major version (BAD_VERSION), the
 *  length field against the header size (BAD_LENGTH) and against @p length (TRUNCATED when
 *  longer, BAD_LENGTH when shorter), then the CRC-32C (BAD_CRC). Fills @p out with the fields
 *  read so far (all zero below 16 bytes); @p problem (may be NULL) says where. The first step
 *  of gk_calib_blob_check(); the SDK's C++ decoder (store/calibration_blob.cpp) checks its
 *  header with it too and words the refusal for its users. */
gk_calib_blob_status gk_calib_blob_check_header(const uint8_t *blob, size_t length,
                                                gk_calib_blob_header *out,
                                                gk_calib_blob_problem *problem);

/** Checks a whole blob of @p length bytes (untrusted) and locates its unit records. On
 *  GK_CALIB_BLOB_OK @p info is filled; otherwise @p problem (may be NULL) says where and why.
 *  CRC-32C is the protocol's gk_proto_crc32c (sdk/src/protocol). */
gk_calib_blob_status gk_calib_blob_check(const uint8_t *blob, size_t length,
                                         gk_calib_blob_info *info, gk_calib_blob_problem *problem);

/** GK_CALIB_BLOB_OTHER_DEVICE when the checked blob's serial number or side is not @p serial
 *  (NUL-terminated) and @p side, else GK_CALIB_BLOB_OK. */
gk_calib_blob_status gk_calib_blob_check_device(const gk_calib_blob_info *info, const char *serial,
                                                uint8_t side);

/** Reads unit @p unit's record of a blob that gk_calib_blob_check() accepted with @p info.
 *  Returns 1 when the unit has a record (then @p out is filled), 0 otherwise. */
int gk_calib_blob_read_unit(const uint8_t *blob, const gk_calib_blob_info *info, unsigned unit,
                            gk_calib_blob_unit *out);

/* ---- the body, field by field --------------------------------------------------------------
 * The one parser of the body: gk_calib_blob_check() below and the SDK's C++ decoder
 * (store/calibration_blob.cpp) both walk the body with these calls, in this order, after
 * gk_calib_blob_check_header() accepted the header:
 *   gk_calib_blob_reader_init, gk_calib_blob_read_device, gk_calib_blob_read_origin,
 *   gk_calib_blob_read_unit_record for each unit bit of the origin's unit_mask (increasing),
 *   gk_calib_blob_read_pose_head, gk_calib_blob_read_pose_unit for each bit of the pose's
 *   unit_mask when a pose is present, gk_calib_blob_read_end.
 * Each checks the structure only (every field inside the body, side and flag bytes 0/1, a serial
 * of 1..24 bytes, no unit bit above 17, nothing after the last field unless the minor version is
 * newer) and, on a refusal, leaves in the reader the field, the value and the byte counts for a
 * message (never the bytes themselves). The values are checked by the caller: the device's
 * subset in gk_calib_blob_check(), the whole record in the SDK's validate(). */

/** The field a body refusal is about (gk_calib_blob_reader.field). Never renumbered. */
typedef enum gk_calib_blob_field {
  GK_CALIB_BLOB_FIELD_NONE = 0,
  GK_CALIB_BLOB_FIELD_SIDE = 1,
  GK_CALIB_BLOB_FIELD_SERIAL = 2,
  GK_CALIB_BLOB_FIELD_CREATED = 3,
  GK_CALIB_BLOB_FIELD_LIBRARY_VERSION = 4,
  GK_CALIB_BLOB_FIELD_FIRMWARE_VERSION = 5,
  GK_CALIB_BLOB_FIELD_HARDWARE_ID = 6,
  GK_CALIB_BLOB_FIELD_UNIT_MASK = 7,
  GK_CALIB_BLOB_FIELD_GYRO_RANGE = 8,
  GK_CALIB_BLOB_FIELD_ACCEL_RANGE = 9,
  GK_CALIB_BLOB_FIELD_MAG_ASA = 10,
  GK_CALIB_BLOB_FIELD_CORRECTION = 11, /**< of the reader's sensor */
  GK_CALIB_BLOB_FIELD_BIAS = 12,       /**< of the reader's sensor */
  GK_CALIB_BLOB_FIELD_FIELD_NORM = 13,
  GK_CALIB_BLOB_FIELD_QUALITY = 14, /**< figure number: the reader's value (0..4, as quality[]) */
  GK_CALIB_BLOB_FIELD_ACCEPTED = 15,
  GK_CALIB_BLOB_FIELD_REASON = 16,
  GK_CALIB_BLOB_FIELD_POSE_PRESENT = 17,
  GK_CALIB_BLOB_FIELD_POSE_CREATED = 18,
  GK_CALIB_BLOB_FIELD_POSE_Q_WORLD_FROM_BODY = 19,
  GK_CALIB_BLOB_FIELD_POSE_UNIT_MASK = 20,
  GK_CALIB_BLOB_FIELD_POSE_Q_SEGMENT_FROM_IMU = 21, /**< of the reader's unit */
  GK_CALIB_BLOB_FIELD_TRAILING = 22,                /**< bytes after the last field */
  GK_CALIB_BLOB_FIELD_MAX_ENUM = 0x7FFFFFFF
} gk_calib_blob_field;

/** A text field: @p length bytes at @p chars (not NUL-terminated; when read, inside the blob). */
typedef struct gk_calib_blob_text {
  const char *chars;
  uint32_t length;
} gk_calib_blob_text;

/** A cursor over a body whose header gk_calib_blob_check_header() accepted. */
typedef struct gk_calib_blob_reader {
  const uint8_t *blob;
  uint32_t pos; /**< Offset in the blob of the next field. */
  uint32_t end; /**< The header's length. */
  uint8_t version_minor;
  /* What the last refusal was about (set by every refusing call; NONE otherwise). */
  gk_calib_blob_field field;
  int8_t unit;                 /**< Unit 0..17 of the field, -1: none. */
  gk_calib_blob_sensor sensor; /**< For CORRECTION and BIAS. */
  uint32_t value;  /**< The value refused (side, length, mask, flag byte, bytes left over) or the
                        quality figure number. */
  uint32_t needed; /**< The body ended inside the field: bytes the field needed ... */
  uint32_t left;   /**< ... and bytes that were left (needed 0: not this kind of refusal). */
} gk_calib_blob_reader;

/** The part of the body after the device identity. */
typedef struct gk_calib_blob_origin {
  int64_t created_unix_s; /**< Not checked here: any value. */
  gk_calib_blob_text library_version;
  gk_calib_blob_text firmware_version;
  uint32_t hardware_id;
  uint32_t unit_mask; /**< Bit s: unit s has a record (no bit above 17). */
} gk_calib_blob_origin;

/** The pose calibration (q as w, x, y, z). */
typedef struct gk_calib_blob_pose {
  int64_t created_unix_s;
  float q_world_from_body_wxyz[4];
  uint32_t unit_mask; /**< Bit s: q_segment_from_imu_wxyz[s] is stored. */
  float q_segment_from_imu_wxyz[GK_CALIB_BLOB_MAX_UNITS][4];
} gk_calib_blob_pose;

/** Starts reading the body of @p blob, whose header @p header gk_calib_blob_check_header()
 *  accepted. */
void gk_calib_blob_reader_init(gk_calib_blob_reader *reader, const uint8_t *blob,
                               const gk_calib_blob_header *header);

/* Each read returns GK_CALIB_BLOB_OK or the status of the refusal (MALFORMED: out of range or
 * the body ends inside the field; BAD_UNIT_MASK), with @p problem (may be NULL) set as
 * gk_calib_blob_check() sets it (offset: the field, or the blob's end when the body ended). */

/** Side (0/1) and serial (1..24 bytes; which bytes is the caller's check). */
gk_calib_blob_status gk_calib_blob_read_device(gk_calib_blob_reader *reader, uint8_t *side,
                                               gk_calib_blob_text *serial,
                                               gk_calib_blob_problem *problem);
/** Created time, the two version texts, hardware id and unit mask. */
gk_calib_blob_status gk_calib_blob_read_origin(gk_calib_blob_reader *reader,
                                               gk_calib_blob_origin *out,
                                               gk_calib_blob_problem *problem);
/** The record of unit @p unit (the next set bit of the unit mask): every field as stored (the
 *  range codes and numbers unchecked), @p reason pointing into the blob. */
gk_calib_blob_status gk_calib_blob_read_unit_record(gk_calib_blob_reader *reader, unsigned unit,
                                                    gk_calib_blob_unit *out,
                                                    gk_calib_blob_text *reason,
                                                    gk_calib_blob_problem *problem);
/** The pose flag (@p present 0/1) and, when 1, the pose's time, q_world_from_body and unit mask
 *  into @p out (its q_segment_from_imu_wxyz untouched). */
gk_calib_blob_status gk_calib_blob_read_pose_head(gk_calib_blob_reader *reader, uint8_t *present,
                                                  gk_calib_blob_pose *out,
                                                  gk_calib_blob_problem *problem);
/** q_segment_from_imu of unit @p unit (the next set bit of the pose's unit mask). */
gk_calib_blob_status gk_calib_blob_read_pose_unit(gk_calib_blob_reader *reader, unsigned unit,
                                                  float q_wxyz[4], gk_calib_blob_problem *problem);
/** The end of the body: bytes after the last field are refused unless the minor version is newer
 *  than this reader's (a newer writer's appended fields, skipped). */
gk_calib_blob_status gk_calib_blob_read_end(gk_calib_blob_reader *reader,
                                            gk_calib_blob_problem *problem);

/* ---- writing ------------------------------------------------------------------------------ */

/** Everything a blob holds, for gk_calib_blob_encode(). */
typedef struct gk_calib_blob_contents {
  uint16_t flags; /**< GK_CALIB_BLOB_FLAG_* */
  uint8_t side;   /**< 0 left, 1 right. */
  gk_calib_blob_text serial;
  int64_t created_unix_s;
  gk_calib_blob_text library_version;
  gk_calib_blob_text firmware_version;
  uint32_t hardware_id;
  const gk_calib_blob_unit *units[GK_CALIB_BLOB_MAX_UNITS]; /**< NULL: no record. */
  gk_calib_blob_text reasons[GK_CALIB_BLOB_MAX_UNITS];      /**< Of the present units. */
  const gk_calib_blob_pose *pose;                           /**< NULL: none. */
} gk_calib_blob_contents;

/** Writes the blob (format 1.0) of @p contents into @p out, with its length and CRC-32C. Returns
 *  its length, or 0 when it does not fit @p capacity, the serial is longer than 24 bytes, a text
 *  longer than 255 or a unit mask of the pose has bits above unit 17. The values are not
 *  checked: the SDK decodes what it wrote (encode_blob), gk_calib_blob_write() checks it. */
size_t gk_calib_blob_encode(uint8_t *out, size_t capacity, const gk_calib_blob_contents *contents);

/** The identity part of a blob that gk_calib_blob_write() writes. */
typedef struct gk_calib_blob_identity {
  uint8_t side;                 /**< 0 left, 1 right. */
  const char *serial;           /**< 1..24 printable ASCII characters. */
  int64_t created_unix_s;       /**< created_utc as seconds since 1970 (years 0000..9999). */
  const char *library_version;  /**< "major.minor.patch" of the writer. */
  const char *firmware_version; /**< "major.minor.patch". */
  uint32_t hardware_id;
} gk_calib_blob_identity;

/** Writes a blob (format 1.0) with the unit records @p units (entry s NULL: no record for unit
 *  s; quality figures and accepted as given; no reason texts) and no pose calibration into
 *  @p out: gk_calib_blob_encode(), then gk_calib_blob_check(). Returns its length, or 0 when it
 *  does not fit @p capacity, a text is too long or the result fails gk_calib_blob_check() (an
 *  invalid record). For a device or simulator that makes its own blob (the QEMU image's
 *  calibration of its ideal register models) and for tests. */
size_t gk_calib_blob_write(uint8_t *out, size_t capacity, const gk_calib_blob_identity *identity,
                           const gk_calib_blob_unit *const units[GK_CALIB_BLOB_MAX_UNITS]);

/** A short English sentence for @p status, e.g. "the CRC-32C does not match (damaged bytes)". */
const char *gk_calib_blob_status_text(gk_calib_blob_status status);

/** "accel", "gyro", "mag" or "" . */
const char *gk_calib_blob_sensor_name(gk_calib_blob_sensor sensor);

#ifdef __cplusplus
}
#endif

#endif
