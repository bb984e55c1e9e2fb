/* SPDX-License-Identifier: Apache-2.0 */
/* The sensor constants of one glove unit, MPU9250 + AK8963, defined once (issue 21): the
 * counts-to-SI scales, the full-scale ranges and the AK8963's sensitivity adjustment. The wire
 * protocol's counts (gk_protocol.h RAW_SAMPLES, DEVICE_INFO's scales) are in these units, so the
 * header sits beside it: pure C99, no dependencies, compiled by the STM32 firmware (arm-none-eabi),
 * the firmware's host port (port/sim), the SDK's simulator (sim/imu) and its calibration
 * (calibration/sensor_model), which all take their numbers from here.
 *
 * Sources: MPU-9250 Product Specification PS-MPU-9250A-01 rev. 1.1, tables 3.1 (gyroscope:
 * FS_SEL 0..3 = +-250/500/1000/2000 deg/s, sensitivity 131/65.5/32.8/16.4 LSB per deg/s) and 3.2
 * (accelerometer: AFS_SEL 0..3 = +-2/4/8/16 g, 16384/8192/4096/2048 LSB per g), table 3.3 and
 * the AK8963 datasheet (16-bit output: 0.15 uT per LSB, output -32760..32760, range +-4912 uT;
 * section 8.3.11: H_adj = H * ((ASA - 128) * 0.5 / 128 + 1)). tests/protocol/sensor_units_test.cpp
 * checks the derived values against each other. */
#ifndef GK_PROTOCOL_GK_SENSOR_UNITS_H
#define GK_PROTOCOL_GK_SENSOR_UNITS_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** pi to double precision (the literal every conversion of this project uses). */
#define GK_SU_PI 3.14159265358979323846
/** Standard gravity, m/s^2 (CGPM 1901): the accelerometer's "g". */
#define GK_SU_STANDARD_GRAVITY_M_S2 9.80665
/** Counts of one half of the int16 output: full scale / range is the ideal sensitivity. */
#define GK_SU_INT16_FULL_SCALE 32768.0

/** Gyro full scale per GYRO_CONFIG.GYRO_FS_SEL 0..3, +-deg/s. */
#define GK_SU_GYRO_RANGE_DPS_FS0 250u
#define GK_SU_GYRO_RANGE_DPS_FS1 500u
#define GK_SU_GYRO_RANGE_DPS_FS2 1000u
#define GK_SU_GYRO_RANGE_DPS_FS3 2000u
/** Gyro sensitivity of the datasheet per GYRO_FS_SEL 0..3, LSB per deg/s. */
#define GK_SU_GYRO_LSB_PER_DPS_FS0 131.0
#define GK_SU_GYRO_LSB_PER_DPS_FS1 65.5
#define GK_SU_GYRO_LSB_PER_DPS_FS2 32.8
#define GK_SU_GYRO_LSB_PER_DPS_FS3 16.4
/** DEVICE_INFO's gyro scale per GYRO_FS_SEL 0..3: 1e-9 deg/s per count, 1e9 / sensitivity
 *  rounded to nearest. */
#define GK_SU_GYRO_NDPS_PER_LSB_FS0 7633588u
#define GK_SU_GYRO_NDPS_PER_LSB_FS1 15267176u
#define GK_SU_GYRO_NDPS_PER_LSB_FS2 30487805u
#define GK_SU_GYRO_NDPS_PER_LSB_FS3 60975610u

/** Accel full scale per ACCEL_CONFIG.ACCEL_FS_SEL 0..3, +-g. */
#define GK_SU_ACCEL_RANGE_G_FS0 2u
#define GK_SU_ACCEL_RANGE_G_FS1 4u
#define GK_SU_ACCEL_RANGE_G_FS2 8u
#define GK_SU_ACCEL_RANGE_G_FS3 16u
/** Accel sensitivity of the datasheet per ACCEL_FS_SEL 0..3, LSB per g (= 32768 / range). */
#define GK_SU_ACCEL_LSB_PER_G_FS0 16384.0
#define GK_SU_ACCEL_LSB_PER_G_FS1 8192.0
#define GK_SU_ACCEL_LSB_PER_G_FS2 4096.0
#define GK_SU_ACCEL_LSB_PER_G_FS3 2048.0
/** DEVICE_INFO's accel scale per ACCEL_FS_SEL 0..3: 1e-9 g per count, rounded to nearest. */
#define GK_SU_ACCEL_NG_PER_LSB_FS0 61035u
#define GK_SU_ACCEL_NG_PER_LSB_FS1 122070u
#define GK_SU_ACCEL_NG_PER_LSB_FS2 244141u
#define GK_SU_ACCEL_NG_PER_LSB_FS3 488281u

/** AK8963 sensitivity in 16-bit output mode (CNTL1.BIT = 1), uT per LSB. */
#define GK_SU_MAG_UT_PER_LSB 0.15
/** The same as DEVICE_INFO states it: 1e-9 uT per count. */
#define GK_SU_MAG_NUT_PER_LSB 150000000u
/** AK8963 16-bit output range: |count| <= 32760; beyond it the measurement overflowed. */
#define GK_SU_MAG_MAX_COUNT 32760
/** AK8963 measurement range, +-uT (DEVICE_INFO mag_range_uT). */
#define GK_SU_MAG_RANGE_UT 4912u
/** AK8963 continuous measurement mode 2: a new sample every 10 ms (100 Hz). */
#define GK_SU_MAG_PERIOD_US 10000u

/** Gyro full scale of GYRO_FS_SEL @p fs_sel (low two bits), +-deg/s. */
static inline uint16_t gk_su_gyro_range_dps(uint8_t fs_sel) {
  static const uint16_t range[4] = {GK_SU_GYRO_RANGE_DPS_FS0, GK_SU_GYRO_RANGE_DPS_FS1,
                                    GK_SU_GYRO_RANGE_DPS_FS2, GK_SU_GYRO_RANGE_DPS_FS3};
  return range[fs_sel & 3u];
}

/** Gyro datasheet sensitivity of GYRO_FS_SEL @p fs_sel (low two bits), LSB per deg/s. */
static inline double gk_su_gyro_lsb_per_dps(uint8_t fs_sel) {
  static const double lsb[4] = {GK_SU_GYRO_LSB_PER_DPS_FS0, GK_SU_GYRO_LSB_PER_DPS_FS1,
                                GK_SU_GYRO_LSB_PER_DPS_FS2, GK_SU_GYRO_LSB_PER_DPS_FS3};
  return lsb[fs_sel & 3u];
}

/** DEVICE_INFO gyro scale of GYRO_FS_SEL @p fs_sel (low two bits), 1e-9 deg/s per count. */
static inline uint32_t gk_su_gyro_ndps_per_lsb(uint8_t fs_sel) {
  static const uint32_t ndps[4] = {GK_SU_GYRO_NDPS_PER_LSB_FS0, GK_SU_GYRO_NDPS_PER_LSB_FS1,
                                   GK_SU_GYRO_NDPS_PER_LSB_FS2, GK_SU_GYRO_NDPS_PER_LSB_FS3};
  return ndps[fs_sel & 3u];
}

/** Accel full scale of ACCEL_FS_SEL @p fs_sel (low two bits), +-g. */
static inline uint16_t gk_su_accel_range_g(uint8_t fs_sel) {
  static const uint16_t range[4] = {GK_SU_ACCEL_RANGE_G_FS0, GK_SU_ACCEL_RANGE_G_FS1,
                                    GK_SU_ACCEL_RANGE_G_FS2, GK_SU_ACCEL_RANGE_G_FS3};
  return range[fs_sel & 3u];
}

/** Accel datasheet sensitivity of ACCEL_FS_SEL @p fs_sel (low two bits), LSB per g. */
static inline double gk_su_accel_lsb_per_g(uint8_t fs_sel) {
  static const double lsb[4] = {GK_SU_ACCEL_LSB_PER_G_FS0, GK_SU_ACCEL_LSB_PER_G_FS1,
                                GK_SU_ACCEL_LSB_PER_G_FS2, GK_SU_ACCEL_LSB_PER_G_FS3};
  return lsb[fs_sel & 3u];
}

/** DEVICE_INFO accel scale of ACCEL_FS_SEL @p fs_sel (low two bits), 1e-9 g per count. */
static inline uint32_t gk_su_accel_ng_per_lsb(uint8_t fs_sel) {
  static const uint32_t ng[4] = {GK_SU_ACCEL_NG_PER_LSB_FS0, GK_SU_ACCEL_NG_PER_LSB_FS1,
                                 GK_SU_ACCEL_NG_PER_LSB_FS2, GK_SU_ACCEL_NG_PER_LSB_FS3};
  return ng[fs_sel & 3u];
}

/** AK8963 sensitivity adjustment of fuse-ROM byte @p asa (datasheet 8.3.11), a factor in
 *  [0.5, 1.498]: H_adj = H * ((ASA - 128) * 0.5 / 128 + 1). Every step is exact in double, so
 *  (ASA - 128) / 256 + 1 is the same number. */
static inline double gk_su_ak8963_asa_adjustment(uint8_t asa) {
  return ((double)asa - 128.0) * 0.5 / 128.0 + 1.0;
}

/** gk_su_ak8963_asa_adjustment() in float (the firmware's compact mode; exact in float too). */
static inline float gk_su_ak8963_asa_adjustment_f(uint8_t asa) {
  return ((float)asa - 128.0f) * (0.5f / 128.0f) + 1.0f;
}

#ifdef __cplusplus
}
#endif

#endif
