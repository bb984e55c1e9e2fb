/* SPDX-License-Identifier: Apache-2.0 */
/* MPU9250 + AK8963 bring-up and burst reads (register map rev. 1.6, AK8963 datasheet). */
#include "app/mpu9250.h"

#include <string.h>

#include "app/mpu9250_regs.h"

/* The AK8963 needs 100 us between mode changes (datasheet 6.4.1); the I2C master's one-shot
 * slave 4 transfer at 400 kHz takes about 50 us. Polls are bounded so a dead chip never hangs
 * the firmware. */
#define AK_MODE_SETTLE_US 200u
#define SLV4_POLL_US 50u
#define SLV4_POLL_TRIES 40u

gk_fw_mpu_config gk_fw_mpu_default_config(void) {
  gk_fw_mpu_config c;
  c.gyro_fs_sel = 3;
  c.accel_fs_sel = 3;
  c.gyro_dlpf_cfg = 3;
  c.accel_dlpf_cfg = 3;
  c.smplrt_div = 9;
  return c;
}

void gk_fw_mpu9250_bind(gk_fw_mpu9250 *dev, const gk_fw_spi_bus *bus, uint8_t string, uint8_t cs) {
  memset(dev, 0, sizeof *dev);
  dev->bus = bus;
  dev->string = string;
  dev->cs = cs;
}

static void write_reg(gk_fw_mpu9250 *dev, uint8_t reg, uint8_t value) {
  uint8_t tx[2];
  tx[0] = (uint8_t)(reg & 0x7Fu);
  tx[1] = value;
  dev->bus->transfer(dev->bus->ctx, dev->string, dev->cs, tx, NULL, 2, 0);
}

static void read_regs(gk_fw_mpu9250 *dev, uint8_t reg, uint8_t *out, size_t n, int fast) {
  uint8_t tx[GK_FW_MPU_BURST_BYTES + 1u];
  uint8_t rx[GK_FW_MPU_BURST_BYTES + 1u];
  memset(tx, 0, sizeof tx);
  tx[0] = (uint8_t)(reg | MPU_SPI_READ);
  dev->bus->transfer(dev->bus->ctx, dev->string, dev->cs, tx, rx, n + 1u, fast);
  memcpy(out, rx + 1, n);
}

static uint8_t read_reg(gk_fw_mpu9250 *dev, uint8_t reg) {
  uint8_t v = 0;
  read_regs(dev, reg, &v, 1, 0);
  return v;
}

void gk_fw_mpu9250_reset(gk_fw_mpu9250 *dev) { write_reg(dev, MPU_PWR_MGMT_1, MPU_PWR1_H_RESET); }

int gk_fw_mpu9250_probe(gk_fw_mpu9250 *dev) {
  return read_reg(dev, MPU_WHO_AM_I) == MPU_WHO_AM_I_VALUE;
}

/* One transfer through the I2C master's slave 4: returns 0, or -1 on NACK or timeout. */
static int slv4_transfer(gk_fw_mpu9250 *dev, uint8_t read, uint8_t reg, uint8_t out_value,
                         uint8_t *in_value) {
  uint32_t i;
  write_reg(dev, MPU_I2C_SLV4_ADDR, (uint8_t)((read ? MPU_SLV_READ : 0u) | AK_I2C_ADDR));
  write_reg(dev, MPU_I2C_SLV4_REG, reg);
  if (!read) write_reg(dev, MPU_I2C_SLV4_DO, out_value);
  write_reg(dev, MPU_I2C_SLV4_CTRL, MPU_SLV_EN);
  for (i = 0; i < SLV4_POLL_TRIES; ++i) {
    uint8_t status;
    dev->bus->delay_us(dev->bus->ctx, SLV4_POLL_US);
    status = read_reg(dev, MPU_I2C_MST_STATUS);
    if (status & MPU_MST_SLV4_NACK) return -1;
    if (status & MPU_MST_SLV4_DONE) {
      if (read && in_value != NULL) *in_value = read_reg(dev, MPU_I2C_SLV4_DI);
      return 0;
    }
  }
  return -1;
}

static int ak_write(gk_fw_mpu9250 *dev, uint8_t reg, uint8_t value) {
  int r = slv4_transfer(dev, 0, reg, value, NULL);
  dev->bus->delay_us(dev->bus->ctx, AK_MODE_SETTLE_US);
  return r;
}

static int ak_read(gk_fw_mpu9250 *dev, uint8_t reg, uint8_t *value) {
  return slv4_transfer(dev, 1, reg, 0, value);
}

static gk_fw_mpu_result configure_mag(gk_fw_mpu9250 *dev) {
  uint8_t wia = 0;
  uint8_t i;
  write_reg(dev, MPU_USER_CTRL, (uint8_t)(MPU_USER_I2C_IF_DIS | MPU_USER_I2C_MST_EN));
  write_reg(dev, MPU_I2C_MST_CTRL, MPU_I2C_MST_CLK_400KHZ);
  write_reg(dev, MPU_I2C_SLV0_CTRL, 0); /* no mirroring while we talk to the AK8963 */
  if (ak_write(dev, AK_CNTL2, AK_CNTL2_SRST) != 0) return GK_FW_MPU_ERR_NO_MAG;
  if (ak_read(dev, AK_WIA, &wia) != 0 || wia != AK_WIA_VALUE) return GK_FW_MPU_ERR_NO_MAG;
  /* The sensitivity adjustment values are readable only in fuse-ROM mode, entered from
   * power-down (datasheet 8.3.11). */
  if (ak_write(dev, AK_CNTL1, AK_MODE_POWER_DOWN) != 0) return GK_FW_MPU_ERR_NO_MAG;
  if (ak_write(dev, AK_CNTL1, AK_MODE_FUSE_ROM) != 0) return GK_FW_MPU_ERR_NO_MAG;
  for (i = 0; i < 3; ++i) {
    if (ak_read(dev, (uint8_t)(AK_ASAX + i), &dev->asa[i]) != 0) return GK_FW_MPU_ERR_NO_MAG;
  }
  if (ak_write(dev, AK_CNTL1, AK_MODE_POWER_DOWN) != 0) return GK_FW_MPU_ERR_NO_MAG;
  if (ak_write(dev, AK_CNTL1, (uint8_t)(AK_CNTL1_BIT_16 | AK_MODE_CONT_100HZ)) != 0) {
    return GK_FW_MPU_ERR_NO_MAG;
  }
  /* Slave 0 reads ST1..ST2 (8 bytes) at every internal sample into EXT_SENS_DATA_00..07, so
   * one SPI burst from ACCEL_XOUT_H gets all nine axes. */
  write_reg(dev, MPU_I2C_SLV0_ADDR, (uint8_t)(MPU_SLV_READ | AK_I2C_ADDR));
  write_reg(dev, MPU_I2C_SLV0_REG, AK_ST1);
  write_reg(dev, MPU_I2C_SLV0_CTRL, (uint8_t)(MPU_SLV_EN | 8u));
  return GK_FW_MPU_OK;
}

gk_fw_mpu_result gk_fw_mpu9250_configure(gk_fw_mpu9250 *dev, const gk_fw_mpu_config *cfg) {
  uint8_t want[5];
  uint8_t got[5];
  gk_fw_mpu_result r;
  dev->present = 0;
  dev->mag_present = 0;
  if (cfg->gyro_fs_sel > 3 || cfg->accel_fs_sel > 3 || cfg->gyro_dlpf_cfg > 6 ||
      cfg->accel_dlpf_cfg > 6) {
    return GK_FW_MPU_ERR_BAD_CONFIG;
  }
  /* I2C_IF_DIS first: the chip then ignores its I2C pins and listens to SPI only. */
  write_reg(dev, MPU_USER_CTRL, MPU_USER_I2C_IF_DIS);
  if (!gk_fw_mpu9250_probe(dev)) return GK_FW_MPU_ERR_NO_DEVICE;
  write_reg(dev, MPU_PWR_MGMT_1, MPU_PWR1_CLKSEL_AUTO);
  write_reg(dev, MPU_PWR_MGMT_2, 0);
  want[0] = cfg->smplrt_div;
  want[1] = cfg->gyro_dlpf_cfg;                /* CONFIG */
  want[2] = (uint8_t)(cfg->gyro_fs_sel << 3);  /* GYRO_CONFIG, FCHOICE_B 0: DLPF used */
  want[3] = (uint8_t)(cfg->accel_fs_sel << 3); /* ACCEL_CONFIG */
  want[4] = cfg->accel_dlpf_cfg;               /* ACCEL_CONFIG2, ACCEL_FCHOICE_B 0 */
  write_reg(dev, MPU_SMPLRT_DIV, want[0]);
  write_reg(dev, MPU_CONFIG, want[1]);
  write_reg(dev, MPU_GYRO_CONFIG, want[2]);
  write_reg(dev, MPU_ACCEL_CONFIG, want[3]);
  write_reg(dev, MPU_ACCEL_CONFIG2, want[4]);
  /* Read back 0x19..0x1D in one burst: a flaky data line shows here, not as odd data later. */
  read_regs(dev, MPU_SMPLRT_DIV, got, sizeof got, 0);
  if (memcmp(want, got, sizeof want) != 0) return GK_FW_MPU_ERR_VERIFY;
  dev->present = 1;
  r = configure_mag(dev);
  if (r != GK_FW_MPU_OK) {
    write_reg(dev, MPU_I2C_SLV0_CTRL, 0);
    memset(dev->asa, 0, sizeof dev->asa);
    return r;
  }
  dev->mag_present = 1;
  return GK_FW_MPU_OK;
}

void gk_fw_mpu9250_set_divider(gk_fw_mpu9250 *dev, uint8_t smplrt_div) {
  write_reg(dev, MPU_SMPLRT_DIV, smplrt_div);
}

static int16_t be16(const uint8_t *p) { return (int16_t)(uint16_t)((p[0] << 8) | p[1]); }
static int16_t le16(const uint8_t *p) { return (int16_t)(uint16_t)((p[1] << 8) | p[0]); }
static int full_scale(int16_t v) { return v == 32767 || v == -32768; }

void gk_fw_mpu9250_decode_burst(const uint8_t rx[GK_FW_MPU_BURST_BYTES + 1u], int mag_present,
                                gk_proto_raw_unit *out) {
  const uint8_t *d = rx + 1; /* rx[0] clocked in while the address went out */
  uint8_t status = 0;
  int i;
  for (i = 0; i < 3; ++i) {
    out->accel_lsb[i] = be16(d + 2 * i);
    out->gyro_lsb[i] = be16(d + 8 + 2 * i); /* after accel (6) and temperature (2) */
    if (full_scale(out->accel_lsb[i])) status |= GK_PROTO_UNIT_ACCEL_SATURATED;
    if (full_scale(out->gyro_lsb[i])) status |= GK_PROTO_UNIT_GYRO_SATURATED;
  }
  if (mag_present) {
    const uint8_t st1 = d[14];
    const uint8_t st2 = d[21];
    for (i = 0; i < 3; ++i) out->mag_lsb[i] = le16(d + 15 + 2 * i);
    if ((st1 & AK_ST1_DRDY) == 0) status |= GK_PROTO_UNIT_MAG_NOT_READY;
    if (st2 & AK_ST2_HOFL) status |= GK_PROTO_UNIT_MAG_OVERFLOW;
  } else {
    for (i = 0; i < 3; ++i) out->mag_lsb[i] = 0;
    status |= GK_PROTO_UNIT_MAG_MISSING;
  }
  out->status = status;
}

int gk_fw_mpu9250_read(gk_fw_mpu9250 *dev, gk_proto_raw_unit *out) {
  uint8_t tx[GK_FW_MPU_BURST_BYTES + 1u];
  uint8_t rx[GK_FW_MPU_BURST_BYTES + 1u];
  size_t i;
  int all00 = 1;
  int allFF = 1;
  memset(tx, 0, sizeof tx);
  tx[0] = (uint8_t)(MPU_ACCEL_XOUT_H | MPU_SPI_READ);
  dev->bus->transfer(dev->bus->ctx, dev->string, dev->cs, tx, rx, sizeof tx, 1);
  /* A unit that stopped answering leaves MISO floating or pulled: every byte 0x00 (pull-down,
   * the QEMU SPI model) or 0xFF (pull-up). A real chip never reads all 14 sensor bytes at one
   * of those values while gravity acts on it, but WHO_AM_I decides. */
  for (i = 1; i <= 14; ++i) {
    if (rx[i] != 0x00u) all00 = 0;
    if (rx[i] != 0xFFu) allFF = 0;
  }
  if ((all00 || allFF) && !gk_fw_mpu9250_probe(dev)) {
    dev->present = 0;
    dev->mag_present = 0;
    memset(out, 0, sizeof *out);
    out->status = GK_PROTO_UNIT_MISSING;
    return 0;
  }
  gk_fw_mpu9250_decode_burst(rx, dev->mag_present, out);
  return 1;
}
