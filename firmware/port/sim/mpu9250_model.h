/* SPDX-License-Identifier: Apache-2.0 */
/* A register-level model of the MPU9250 and the AK8963 behind its I2C master: what answers on
 * the SPI strings in the host tests and in the QEMU build (where no IMU exists). Writes change
 * the register file as the chip's do (H_RESET, I2C master slave 4 transfers, AK8963 modes and
 * fuse ROM, slave 0 mirroring into EXT_SENS_DATA at each internal sample); reads return the
 * registers. A unit can be unplugged: it then drives nothing and reads as the idle line. */
#ifndef GK_FW_MPU9250_MODEL_H
#define GK_FW_MPU9250_MODEL_H

#include <stddef.h>
#include <stdint.h>

#include "app/gk_fw_hal.h"
#include "port/sim/arm_motion.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct gk_fw_mpu_model {
  uint8_t regs[128];   /**< MPU9250 register file. */
  uint8_t ak[32];      /**< AK8963 register file. */
  uint8_t asa[3];      /**< AK8963 fuse ROM (ASAX..Z), readable in fuse-ROM mode only. */
  uint8_t present;     /**< 0: unplugged, MISO idles at `idle_byte`. */
  uint8_t idle_byte;   /**< What an unplugged unit reads as (0x00 pull-down, 0xFF pull-up). */
  uint8_t mag_present; /**< 0: the AK8963 NACKs every I2C transfer. */
  uint32_t ak_mode_violations; /**< Mode changes not passing through power-down (datasheet
                                    6.4.1 forbids them). */
  uint32_t fast_violations;    /**< 20 MHz transfers touching registers other than sensor and
                                    interrupt ones (allowed only at 1 MHz). */
  uint32_t spi_transactions;   /**< Chip-select assertions seen while present. */
} gk_fw_mpu_model;

/** Power-on state (the same as after H_RESET), plugged in, AK8963 present. */
void gk_fw_mpu_model_init(gk_fw_mpu_model *m, const uint8_t asa[3]);

/** One chip-select assertion: tx[0] is the address (bit 7: read), then data. */
void gk_fw_mpu_model_transfer(gk_fw_mpu_model *m, const uint8_t *tx, uint8_t *rx, size_t len,
                              int fast);

/** Sets what the accelerometer, thermometer and gyroscope measure now, in counts. */
void gk_fw_mpu_model_set_imu(gk_fw_mpu_model *m, const int16_t accel[3], int16_t temp,
                             const int16_t gyro[3]);

/** A new AK8963 measurement (counts, its own axes) when it runs in a continuous mode; sets
 *  ST1.DRDY (and DOR if the previous one was never read). */
void gk_fw_mpu_model_set_mag(gk_fw_mpu_model *m, const int16_t mag[3], int overflow);

/** One internal sample: the I2C master's slave 0 reads its bytes into EXT_SENS_DATA. */
void gk_fw_mpu_model_tick(gk_fw_mpu_model *m);

/** The six strings of three modelled units, as a gk_fw_spi_bus. */
typedef struct gk_fw_sim_bus {
  gk_fw_mpu_model unit[GK_FW_SPI_STRINGS][GK_FW_UNITS_PER_STRING];
  void (*delay_us)(void *ctx, uint32_t us); /**< The port's delay (NULL: none needed). */
  void *delay_ctx;
  uint64_t delayed_us; /**< Sum of the delays asked for. */
} gk_fw_sim_bus;

/** All 18 units plugged in, with distinct fuse-ROM ASA values; @p bus_out is bound to @p sim. */
void gk_fw_sim_bus_init(gk_fw_sim_bus *sim, gk_fw_spi_bus *bus_out);

/** Deterministic motion for sweep @p k at @p rate_hz: unit i turns about its z axis (vertical,
 *  accel +1 g) at (i + 1) * 5 deg/s, the field turns the other way in the unit's frame; the
 *  values are written into every unit, then one internal sample is taken. With the ranges
 *  +-2000 deg/s, +-16 g, 0.15 uT per mag count. */
void gk_fw_sim_motion(gk_fw_sim_bus *sim, uint32_t k, uint16_t rate_hz);

/** The true orientation q_enu_from_imu (w, x, y, z; the accelerometer's axes, East-North-Up)
 *  of unit @p unit at sweep @p k of gk_fw_sim_motion(), for checking the fusion. */
void gk_fw_sim_motion_truth(uint8_t unit, uint32_t k, uint16_t rate_hz, double q_enu_from_imu[4]);

/** The counts gk_fw_sim_motion() gives unit @p unit at sweep @p k (for checks). */
void gk_fw_sim_motion_counts(uint8_t unit, uint32_t k, uint16_t rate_hz, int16_t accel[3],
                             int16_t gyro[3], int16_t mag[3]);

/** The counts unit @p unit (0..17; any other: zeros) measures in the state @p truth of the scripted
 * arm-hand motion (port/sim/arm_motion.h): its gravity, rate and field in the ranges above, the
 * field divided by the unit's ASA adjustment as the AK8963 reports it, saturated at the int16
 * range. */
void gk_fw_sim_arm_counts(uint8_t unit, const gk_fw_arm_truth *truth, int16_t accel[3],
                          int16_t gyro[3], int16_t mag[3]);

/** The QEMU image's synthetic source: the scripted arm-hand motion at device time @p t_us (the
 *  time the sweep is stamped with, so that the motion follows the clock the samples carry)
 *  written into every unit, then one internal sample. Readers of that image
 *  (tests/e2e/pty_check.c, tests/transport/serial_firmware_test.cpp) take the truth at a
 *  frame's t_us from gk_fw_arm_motion_truth(). */
void gk_fw_sim_arm_motion(gk_fw_sim_bus *sim, uint64_t t_us);

/** Sensor errors of one unit for the calibration tests (Fang et al. 2017 eq. 5, the same model
 *  for each sensor): measured = M * true + b in the unit's IMU axes, before the nominal
 *  datasheet scale turns it into counts. M (row-major) holds scale and misalignment (and soft
 *  iron for the magnetometer), b the offset (hard iron for the magnetometer) in m/s^2, rad/s,
 *  uT. A correction C = M^-1 with bias b (the calibration blob's record) undoes it exactly. */
typedef struct gk_fw_sim_sensor_error {
  double m[9];
  double b[3];
} gk_fw_sim_sensor_error;

typedef struct gk_fw_sim_unit_error {
  gk_fw_sim_sensor_error accel;
  gk_fw_sim_sensor_error gyro;
  gk_fw_sim_sensor_error mag;
} gk_fw_sim_unit_error;

/** No error: M = I, b = 0 for every sensor. */
void gk_fw_sim_unit_error_none(gk_fw_sim_unit_error *e);

/** The counts of a unit with errors @p e (NULL: none) and fuse-ROM @p asa that measures the
 *  true specific force @p accel_m_s2, rate @p gyro_rad_s and field @p mag_uT (IMU axes), with
 *  the ranges +-2000 deg/s, +-16 g and 0.15 uT per count: the mag mapped into the AK8963's axes
 *  and divided by its ASA adjustment; rounded and saturated like the ADCs. */
void gk_fw_sim_counts_with_error(const gk_fw_sim_unit_error *e, const uint8_t asa[3],
                                 const double accel_m_s2[3], const double gyro_rad_s[3],
                                 const double mag_uT[3], int16_t accel[3], int16_t gyro[3],
                                 int16_t mag[3]);

/** gk_fw_sim_counts_with_error() with the model's own ASA, written into model @p m (IMU,
 *  temperature 3000 counts, a new AK8963 measurement), then one internal sample. */
void gk_fw_mpu_model_set_true(gk_fw_mpu_model *m, const gk_fw_sim_unit_error *e,
                              const double accel_m_s2[3], const double gyro_rad_s[3],
                              const double mag_uT[3]);

#ifdef __cplusplus
}
#endif

#endif
