/* SPDX-License-Identifier: Apache-2.0 */
/* MPU9250 + AK8963 driver over an abstract SPI string (gk_fw_spi_bus). No register access of
 * the MCU here: the port supplies the bus. Values leave the driver as the registers hold them
 * (docs/protocol.md "RAW_SAMPLES": no remapping, no scaling, no ASA applied). */
#ifndef GK_FW_MPU9250_H
#define GK_FW_MPU9250_H

#include <stdint.h>

#include "app/gk_fw_hal.h"
#include "protocol/gk_protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Bytes of one sweep read: accel 6, temp 2, gyro 6 (0x3B..0x48), then the 8 bytes the I2C
 *  master mirrored from the AK8963 (ST1, HXL..HZH, ST2) in EXT_SENS_DATA_00..07. ST1 is read
 *  too (one byte more than data + ST2) because its DRDY bit is the only exact source of the
 *  protocol's MAG_NOT_READY bit. */
#define GK_FW_MPU_BURST_BYTES 22u

/** Sensor settings, the same for every unit of a controller. */
typedef struct gk_fw_mpu_config {
  uint8_t gyro_fs_sel;    /**< 0..3: +-250, 500, 1000, 2000 deg/s. */
  uint8_t accel_fs_sel;   /**< 0..3: +-2, 4, 8, 16 g. */
  uint8_t gyro_dlpf_cfg;  /**< CONFIG.DLPF_CFG 0..6 (3: 41 Hz gyro bandwidth, 1 kHz internal). */
  uint8_t accel_dlpf_cfg; /**< ACCEL_CONFIG2.A_DLPFCFG 0..6 (3: 44.8 Hz bandwidth). */
  uint8_t smplrt_div;     /**< Internal sample rate = 1 kHz / (1 + div). */
} gk_fw_mpu_config;

/** Defaults: +-2000 deg/s, +-16 g (the SDK's DEVICE_INFO scales), 41/44.8 Hz low-pass, 100 Hz. */
gk_fw_mpu_config gk_fw_mpu_default_config(void);

/** Result of bring-up: 0 or negative. */
typedef enum gk_fw_mpu_result {
  GK_FW_MPU_OK = 0,
  GK_FW_MPU_ERR_NO_DEVICE = -1,  /**< WHO_AM_I is not 0x71: nothing (or another chip) answers. */
  GK_FW_MPU_ERR_VERIFY = -2,     /**< A configuration register did not read back as written. */
  GK_FW_MPU_ERR_NO_MAG = -3,     /**< The AK8963 did not answer (NACK, timeout or bad WIA). */
  GK_FW_MPU_ERR_BAD_CONFIG = -4, /**< A gk_fw_mpu_config field is outside its range. */
  GK_FW_MPU_RESULT_MAX_ENUM = 0x7FFFFFFF
} gk_fw_mpu_result;

/** One unit: where it is wired and what bring-up found. */
typedef struct gk_fw_mpu9250 {
  const gk_fw_spi_bus *bus;
  uint8_t string;      /**< SPI string 0..5. */
  uint8_t cs;          /**< Chip select on the string, 0..2. */
  uint8_t present;     /**< 1 after a successful configure; 0 when it stopped answering. */
  uint8_t mag_present; /**< 1 when the AK8963 answered at configure. */
  uint8_t asa[3];      /**< AK8963 fuse-ROM sensitivity adjustment, x y z (ASAX..ASAZ). */
} gk_fw_mpu9250;

/** Binds a unit to its string and chip select; touches no hardware. */
void gk_fw_mpu9250_bind(gk_fw_mpu9250 *dev, const gk_fw_spi_bus *bus, uint8_t string, uint8_t cs);

/** Starts a device reset (PWR_MGMT_1.H_RESET). The chip needs 100 ms before configure(); the
 *  caller resets all units first and waits once. */
void gk_fw_mpu9250_reset(gk_fw_mpu9250 *dev);

/** Brings a unit up after reset or power-on: clock source, SPI-only interface, WHO_AM_I,
 *  ranges, low-pass filters, sample divider (all read back), then the AK8963 through the
 *  internal I2C master: soft reset, WIA, fuse-ROM ASA read, 16-bit continuous 100 Hz mode and
 *  slave 0 mirroring ST1..ST2 into EXT_SENS_DATA at every internal sample. */
gk_fw_mpu_result gk_fw_mpu9250_configure(gk_fw_mpu9250 *dev, const gk_fw_mpu_config *cfg);

/** Writes only the sample divider (a rate change while stopped). */
void gk_fw_mpu9250_set_divider(gk_fw_mpu9250 *dev, uint8_t smplrt_div);

/** 1 when WHO_AM_I reads 0x71 (cheap probe for a unit that came back). */
int gk_fw_mpu9250_probe(gk_fw_mpu9250 *dev);

/** Reads one sample with a single 22-byte burst and fills @p out (values as the registers hold
 *  them, status bits per docs/protocol.md). A unit whose burst reads all 0x00 or all 0xFF is
 *  checked with WHO_AM_I; if that fails too it is marked not present, @p out is all zero with
 *  GK_PROTO_UNIT_MISSING, and 0 is returned. Returns 1 for a unit that answered. */
int gk_fw_mpu9250_read(gk_fw_mpu9250 *dev, gk_proto_raw_unit *out);

/** Decodes a 22-byte burst (rx[0] is the address byte's slot and is skipped) into @p out with
 *  status bits; mag fields are zero and MAG_MISSING set when @p mag_present is 0. */
void gk_fw_mpu9250_decode_burst(const uint8_t rx[GK_FW_MPU_BURST_BYTES + 1u], int mag_present,
                                gk_proto_raw_unit *out);

#ifdef __cplusplus
}
#endif

#endif
