/* SPDX-License-Identifier: Apache-2.0 */
/* Compact mode's on-device fusion (docs/protocol.md "COMPACT_SAMPLES", Fang et al. 2017
 * section 4.3: orientations computed on the MCU, 50 Hz over 115200 baud). One QEKF per unit:
 * the SDK's own filter, sdk/src/fusion/qekf.{hpp,cpp} (C++20, Eigen), compiled for the device
 * in single precision; this header is its C-callable wrapper so the application stays C99.
 *
 * Inputs are the raw sweep counts converted to SI as the SDK's engine converts raw frames
 * (sdk/src/calibration/sensor_model.{hpp,cpp}): with the unit's record of the calibration blob
 * (read by the shared C reader sdk/src/protocol/gk_calib_blob.h), calibrated = C (S counts - b),
 * S the datasheet scale of the record's ranges with the AK8963's ASA and axis map, C and b the
 * ellipsoid fit's correction G = M^-1 and bias (Fang et al. 2017 eqs. 5-6), folded once into
 * out = (C S) counts - C b; without a usable record, the nominal S counts, and the unit's frame
 * status carries GK_PROTO_UNIT_UNCALIBRATED. The filter's parameters are the QekfParams
 * defaults the SDK's engine uses for raw frames, plus the ranges for saturation checks.
 *
 * No heap: the filters live in caller-provided storage (placement new, trivially destructible
 * state), and Eigen's fixed-size matrices never allocate. */
#ifndef GK_FW_COMPACT_H
#define GK_FW_COMPACT_H

#include <stddef.h>
#include <stdint.h>

#include "app/mpu9250.h"
#include "app/units.h"
#include "protocol/gk_calib_blob.h"
#include "protocol/gk_protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

/** The filter runs at least this often, Hz: the sweep rate in compact mode is the frame rate
 *  times ceil(100 / rate), so at the paper's 50 Hz two sweeps feed the filter per frame. Why
 *  100 Hz: the gyro's low-pass is 41 Hz (the signal reaches ~40 Hz, so a rate well above twice
 *  that keeps the integration of eq. 18 from aliasing finger motion), and the AK8963 delivers
 *  a new field at 100 Hz. */
#define GK_FW_COMPACT_MIN_FILTER_HZ 100u

/** Bytes and alignment of one gk::fusion::Qekf<float> (checked by static_assert in
 *  compact.cpp on every target). */
#define GK_FW_COMPACT_FILTER_BYTES 912u
#define GK_FW_COMPACT_FILTER_ALIGN 16

/** How a unit's counts are converted in compact mode. */
typedef enum gk_fw_compact_calib {
  GK_FW_COMPACT_CALIB_NONE = 0,           /**< No blob stored, or no record of this unit in it. */
  GK_FW_COMPACT_CALIB_APPLIED = 1,        /**< The unit's record corrects its counts. */
  GK_FW_COMPACT_CALIB_RANGE_MISMATCH = 2, /**< The record's gyro or accel range is not the
                                               configured one (its biases and fits belong to
                                               another scale): not applied, as the SDK refuses
                                               such a record (sdk/src/device/stored_calibration). */
  GK_FW_COMPACT_CALIB_BLOB_REFUSED = 3,   /**< The stored blob failed gk_calib_blob_check(). */
  GK_FW_COMPACT_CALIB_MAX_ENUM = 0x7FFFFFFF
} gk_fw_compact_calib;

/** One sensor's counts-to-SI map: out = gain * counts - offset (gain row-major, counts in the
 *  sensor's own axes, out in the IMU axes). */
typedef struct gk_fw_compact_affine {
  float gain[9];
  float offset[3];
} gk_fw_compact_affine;

typedef struct gk_fw_compact_unit {
  /** A gk::fusion::Qekf<float>, built in place by gk_fw_compact_init(). */
  unsigned char filter[GK_FW_COMPACT_FILTER_BYTES]
      __attribute__((aligned(GK_FW_COMPACT_FILTER_ALIGN)));
  int16_t q_enu_from_imu_q14[4]; /**< Last output (w, x, y, z), Q14. */
  uint8_t valid;                 /**< The last output was initialised and finite. */
  uint8_t status_or;             /**< Raw status bits OR-ed over the sweeps of this frame. */
  uint8_t mag_fresh;             /**< A sweep of this frame had a new mag sample. */
  uint8_t calib;                 /**< A gk_fw_compact_calib. */
  /** The unit's calibrated conversion (used when calib is GK_FW_COMPACT_CALIB_APPLIED). */
  gk_fw_compact_affine accel;
  gk_fw_compact_affine gyro;
  gk_fw_compact_affine mag;
} gk_fw_compact_unit;

typedef struct gk_fw_compact {
  gk_fw_compact_unit unit[GK_FW_UNIT_COUNT];
  float gyro_rad_s_per_lsb;
  float accel_m_s2_per_lsb;
  uint8_t sweeps_in_frame; /**< Sweeps since the last gk_fw_compact_frame(). */
  uint8_t gyro_fs_sel;     /**< Configured ranges (GYRO_FS_SEL, ACCEL_FS_SEL codes 0..3). */
  uint8_t accel_fs_sel;
  /** Why the last blob given to gk_fw_compact_set_calibration() was refused (status
   *  GK_CALIB_BLOB_OK when it was accepted or none is stored). */
  gk_calib_blob_problem blob_problem;
} gk_fw_compact;

/** The sweep (filter) rate for a compact frame rate @p frame_rate_hz (> 0): the smallest
 *  multiple of it that is at least GK_FW_COMPACT_MIN_FILTER_HZ. */
uint16_t gk_fw_compact_sweep_rate_hz(uint16_t frame_rate_hz);

/** Builds the filters in @p c (any previous content is overwritten) for the sensor ranges of
 *  @p config (scale factors and saturation limits). */
void gk_fw_compact_init(gk_fw_compact *c, const gk_fw_mpu_config *config);

/** Reads the calibration blob @p blob of @p length bytes (0: none stored) with the shared C
 *  reader and sets every unit's conversion: its record applied (GK_FW_COMPACT_CALIB_APPLIED),
 *  or nominal with the reason in gk_fw_compact_unit.calib. A refused blob (bad CRC, version,
 *  unit mask, a NaN or infinite value, a matrix that is not positive definite, another
 *  glove's: not @p serial and @p side) leaves every unit nominal and its reason in
 *  c->blob_problem. The filters restart (what they learned, e.g. the field's norm and
 *  hard-iron offset, belongs to the old conversion). Returns the blob's check status
 *  (GK_CALIB_BLOB_OK for length 0). */
gk_calib_blob_status gk_fw_compact_set_calibration(gk_fw_compact *c, const uint8_t *blob,
                                                   size_t length, const char *serial, uint8_t side);

/** Sets unit @p unit's conversion from one record (as gk_fw_compact_set_calibration() does per
 *  unit; @p record NULL: nominal). Returns the resulting gk_fw_compact_calib. The record must
 *  have passed gk_calib_blob_check(). */
gk_fw_compact_calib gk_fw_compact_apply_record(gk_fw_compact *c, uint8_t unit,
                                               const gk_calib_blob_unit *record);

/** Every filter back to uninitialised (the next valid accelerometer sample initialises it):
 *  at the start of a compact stream, since the units kept moving while the device was not
 *  fusing. */
void gk_fw_compact_reset(gk_fw_compact *c);

/** One sweep of every unit into its filter; @p dt_s is the time since the previous sweep.
 *  Units reported missing are reset (their orientation is unknown when they come back). */
void gk_fw_compact_update(gk_fw_compact *c, const gk_fw_units *units,
                          const gk_proto_raw_samples *sweep, float dt_s);

/** One unit's sweep: counts to SI (calibrated, or nominal with ASA from @p asa), then one QEKF
 *  update (9D with a new field, 6D otherwise). */
void gk_fw_compact_update_unit(gk_fw_compact *c, uint8_t unit, const gk_proto_raw_unit *raw,
                               const uint8_t asa[3], float dt_s);

/** Fills the units of a COMPACT_SAMPLES frame from the latest outputs and starts the next
 *  frame's status accumulation: status is the OR of the raw bits over the frame's sweeps,
 *  except that MAG_NOT_READY is cleared when any sweep of the frame had a new field, plus
 *  ORIENTATION_INVALID while a filter is not initialised (the SDK engine's "valid") and
 *  UNCALIBRATED while a unit's calibration is not applied. */
void gk_fw_compact_frame(gk_fw_compact *c, gk_proto_compact_samples *out);

/** A quaternion component to Q14 exactly as gk_proto_q14_from_double((double)v) (round to
 *  nearest, halves away from zero, saturated, NaN to 0), in float arithmetic only. */
int16_t gk_fw_compact_q14(float v);

/** The latest orientation of @p unit as floats (w, x, y, z), for tests; returns its validity. */
int gk_fw_compact_quaternion(const gk_fw_compact *c, uint8_t unit, float q_enu_from_imu[4]);

#ifdef __cplusplus
}
#endif

#endif
