/* SPDX-License-Identifier: Apache-2.0 */
#include "port/sim/mpu9250_model.h"

#include <math.h>
#include <string.h>

#include "app/mpu9250_regs.h"
#include "protocol/gk_sensor_units.h"

static void reset_mpu(gk_fw_mpu_model *m) {
  memset(m->regs, 0, sizeof m->regs);
  m->regs[MPU_PWR_MGMT_1] = 0x01u; /* register map rev. 1.6: reset values */
  m->regs[MPU_WHO_AM_I] = MPU_WHO_AM_I_VALUE;
}

static void reset_ak(gk_fw_mpu_model *m) {
  memset(m->ak, 0, sizeof m->ak);
  m->ak[AK_WIA] = AK_WIA_VALUE;
  m->ak[0x01] = 0x9Au; /* INFO */
}

void gk_fw_mpu_model_init(gk_fw_mpu_model *m, const uint8_t asa[3]) {
  memset(m, 0, sizeof *m);
  memcpy(m->asa, asa, 3);
  m->present = 1;
  m->mag_present = 1;
  reset_mpu(m);
  reset_ak(m);
}

static uint8_t ak_mode(const gk_fw_mpu_model *m) { return (uint8_t)(m->ak[AK_CNTL1] & 0x0Fu); }

static void ak_write(gk_fw_mpu_model *m, uint8_t reg, uint8_t v) {
  if (reg == AK_CNTL2) {
    if (v & AK_CNTL2_SRST) reset_ak(m);
    return;
  }
  if (reg == AK_CNTL1) {
    const uint8_t from = ak_mode(m);
    const uint8_t to = (uint8_t)(v & 0x0Fu);
    if (from != AK_MODE_POWER_DOWN && to != AK_MODE_POWER_DOWN && from != to) {
      ++m->ak_mode_violations;
    }
    m->ak[AK_CNTL1] = (uint8_t)(v & 0x1Fu);
  }
  /* every other AK8963 register is read-only (ASTC, I2CDIS are not used) */
}

static uint8_t ak_read(gk_fw_mpu_model *m, uint8_t reg) {
  uint8_t v;
  if (reg >= AK_ASAX && reg <= AK_ASAX + 2u) {
    return ak_mode(m) == AK_MODE_FUSE_ROM ? m->asa[reg - AK_ASAX] : 0u;
  }
  if (reg >= AK_REG_COUNT) return 0;
  v = m->ak[reg];
  /* Reading ST2 ends a data read: DRDY and DOR clear (datasheet 6.4.3.2). */
  if (reg == AK_ST2) m->ak[AK_ST1] = 0;
  return v;
}

static int mst_enabled(const gk_fw_mpu_model *m) {
  return (m->regs[MPU_USER_CTRL] & MPU_USER_I2C_MST_EN) != 0;
}

static void slv4_run(gk_fw_mpu_model *m) {
  const uint8_t addr = m->regs[MPU_I2C_SLV4_ADDR];
  const uint8_t reg = m->regs[MPU_I2C_SLV4_REG];
  m->regs[MPU_I2C_SLV4_CTRL] = (uint8_t)(m->regs[MPU_I2C_SLV4_CTRL] & ~MPU_SLV_EN);
  if (!mst_enabled(m)) return; /* the master is off: the transfer never runs, DONE never comes */
  if (!m->mag_present || (addr & 0x7Fu) != AK_I2C_ADDR) {
    m->regs[MPU_I2C_MST_STATUS] |= (uint8_t)(MPU_MST_SLV4_NACK | MPU_MST_SLV4_DONE);
    return;
  }
  if (addr & MPU_SLV_READ) {
    m->regs[MPU_I2C_SLV4_DI] = ak_read(m, reg);
  } else {
    ak_write(m, reg, m->regs[MPU_I2C_SLV4_DO]);
  }
  m->regs[MPU_I2C_MST_STATUS] |= MPU_MST_SLV4_DONE;
}

static int read_only(uint8_t reg) {
  return (reg >= MPU_ACCEL_XOUT_H && reg <= MPU_EXT_SENS_DATA_00 + 23u) || reg == MPU_WHO_AM_I ||
         reg == MPU_I2C_MST_STATUS || reg == MPU_I2C_SLV4_DI;
}

static void write_reg(gk_fw_mpu_model *m, uint8_t reg, uint8_t v) {
  if (reg >= MPU_REG_COUNT || read_only(reg)) return;
  if (reg == MPU_PWR_MGMT_1 && (v & MPU_PWR1_H_RESET)) {
    reset_mpu(m);
    return;
  }
  if (reg == MPU_USER_CTRL) v = (uint8_t)(v & ~MPU_USER_I2C_MST_RST); /* self-clearing */
  m->regs[reg] = v;
  if (reg == MPU_I2C_SLV4_CTRL && (v & MPU_SLV_EN)) slv4_run(m);
}

/* The 20 MHz SPI clock is allowed for the sensor and interrupt registers only (product
 * specification 7.5): INT_STATUS 0x3A through EXT_SENS_DATA_23 0x60. */
static int fast_ok(uint8_t reg) { return reg >= 0x3Au && reg <= 0x60u; }

void gk_fw_mpu_model_transfer(gk_fw_mpu_model *m, const uint8_t *tx, uint8_t *rx, size_t len,
                              int fast) {
  size_t i;
  uint8_t addr;
  if (len == 0) return;
  if (!m->present) {
    if (rx != NULL) memset(rx, m->idle_byte, len);
    return;
  }
  ++m->spi_transactions;
  addr = (uint8_t)(tx[0] & 0x7Fu);
  if (fast && (!fast_ok(addr) || !fast_ok((uint8_t)(addr + len - 2u)))) ++m->fast_violations;
  if (rx != NULL) rx[0] = 0;
  for (i = 1; i < len; ++i) {
    const uint8_t reg = (uint8_t)((addr + i - 1u) & 0x7Fu);
    if (tx[0] & MPU_SPI_READ) {
      const uint8_t v = m->regs[reg];
      if (rx != NULL) rx[i] = v;
      if (reg == MPU_I2C_MST_STATUS) m->regs[reg] = 0; /* cleared by reading */
    } else {
      write_reg(m, reg, tx[i]);
      if (rx != NULL) rx[i] = 0;
    }
  }
}

static void put_be(uint8_t *p, int16_t v) {
  p[0] = (uint8_t)((uint16_t)v >> 8);
  p[1] = (uint8_t)v;
}

void gk_fw_mpu_model_set_imu(gk_fw_mpu_model *m, const int16_t accel[3], int16_t temp,
                             const int16_t gyro[3]) {
  unsigned i;
  for (i = 0; i < 3; ++i) {
    put_be(&m->regs[MPU_ACCEL_XOUT_H + 2 * i], accel[i]);
    put_be(&m->regs[MPU_GYRO_XOUT_H + 2 * i], gyro[i]);
  }
  put_be(&m->regs[MPU_TEMP_OUT_H], temp);
}

void gk_fw_mpu_model_set_mag(gk_fw_mpu_model *m, const int16_t mag[3], int overflow) {
  const uint8_t mode = ak_mode(m);
  unsigned i;
  /* Continuous modes 1 (8 Hz) and 2 (100 Hz) measure by themselves; other modes do not. */
  if (mode != 0x02u && mode != AK_MODE_CONT_100HZ) return;
  for (i = 0; i < 3; ++i) {
    m->ak[AK_HXL + 2 * i] = (uint8_t)mag[i];
    m->ak[AK_HXL + 2 * i + 1] = (uint8_t)((uint16_t)mag[i] >> 8);
  }
  m->ak[AK_ST1] = (uint8_t)((m->ak[AK_ST1] & AK_ST1_DRDY ? 0x02u : 0u) | AK_ST1_DRDY);
  m->ak[AK_ST2] =
      (uint8_t)((overflow ? AK_ST2_HOFL : 0u) | (m->ak[AK_CNTL1] & AK_CNTL1_BIT_16 ? 0x10u : 0u));
}

void gk_fw_mpu_model_tick(gk_fw_mpu_model *m) {
  const uint8_t ctrl = m->regs[MPU_I2C_SLV0_CTRL];
  const uint8_t addr = m->regs[MPU_I2C_SLV0_ADDR];
  uint8_t n;
  uint8_t i;
  if (!m->present || !mst_enabled(m) || !(ctrl & MPU_SLV_EN) || !(addr & MPU_SLV_READ)) return;
  if (!m->mag_present || (addr & 0x7Fu) != AK_I2C_ADDR) {
    m->regs[MPU_I2C_MST_STATUS] |= MPU_MST_SLV0_NACK;
    return;
  }
  n = (uint8_t)(ctrl & 0x0Fu);
  for (i = 0; i < n && i < 24u; ++i) {
    m->regs[MPU_EXT_SENS_DATA_00 + i] = ak_read(m, (uint8_t)(m->regs[MPU_I2C_SLV0_REG] + i));
  }
}

/* ---- six strings of modelled units -------------------------------------------------------- */

static void sim_transfer(void *ctx, uint8_t string, uint8_t cs, const uint8_t *tx, uint8_t *rx,
                         size_t len, int fast) {
  gk_fw_sim_bus *sim = (gk_fw_sim_bus *)ctx;
  if (string >= GK_FW_SPI_STRINGS || cs >= GK_FW_UNITS_PER_STRING) {
    if (rx != NULL) memset(rx, 0, len); /* no such line: nothing drives MISO */
    return;
  }
  gk_fw_mpu_model_transfer(&sim->unit[string][cs], tx, rx, len, fast);
}

static void sim_delay(void *ctx, uint32_t us) {
  gk_fw_sim_bus *sim = (gk_fw_sim_bus *)ctx;
  sim->delayed_us += us;
  if (sim->delay_us != NULL) sim->delay_us(sim->delay_ctx, us);
}

/* The fuse-ROM ASA bytes of unit (string s, chip select c): distinct per unit. */
static void sim_asa(unsigned s, unsigned c, uint8_t asa[3]) {
  asa[0] = (uint8_t)(170u + s);
  asa[1] = (uint8_t)(175u + c);
  asa[2] = (uint8_t)(180u + s + c);
}

void gk_fw_sim_bus_init(gk_fw_sim_bus *sim, gk_fw_spi_bus *bus_out) {
  unsigned s;
  unsigned c;
  memset(sim, 0, sizeof *sim);
  for (s = 0; s < GK_FW_SPI_STRINGS; ++s) {
    for (c = 0; c < GK_FW_UNITS_PER_STRING; ++c) {
      uint8_t asa[3];
      sim_asa(s, c, asa);
      gk_fw_mpu_model_init(&sim->unit[s][c], asa);
    }
  }
  bus_out->transfer = sim_transfer;
  bus_out->delay_us = sim_delay;
  bus_out->ctx = sim;
}

void gk_fw_sim_motion_counts(uint8_t unit, uint32_t k, uint16_t rate_hz, int16_t accel[3],
                             int16_t gyro[3], int16_t mag[3]) {
  /* Unit i spins about its vertical z axis at w_i = (i + 1) * 5 deg/s. Its heading after k
   * sweeps is psi = w_i * k / rate. The horizontal field (20 uT north, 40 uT down, a mid-
   * latitude figure) turns by -psi in the sensor frame. Accel: +1 g on z (2048 counts at
   * +-16 g); gyro: 16.4 counts per deg/s at +-2000 deg/s; mag: 0.15 uT per count, AK8963 axes
   * (x_mag = y_acc, y_mag = x_acc, z_mag = -z_acc). */
  const double w_dps = 5.0 * (double)(unit + 1);
  const double psi_rad =
      w_dps * (double)k / (double)(rate_hz ? rate_hz : 1u) * 3.14159265358979 / 180.0;
  /* North seen in sensor axes: R_enu_from_imu = Rz(psi), so the sensor sees Rz(-psi) (0, 20)
   * = (20 sin psi, 20 cos psi): the field turns against the gyro's rate. */
  const double bx_uT = 20.0 * sin(psi_rad);
  const double by_uT = 20.0 * cos(psi_rad);
  const double bz_uT = -40.0;
  /* The AK8963's counts are the field divided by its per-axis sensitivity adjustment
   * (datasheet 8.3.11: H_adj = H * ((ASA - 128) / 256 + 1)), so that the SDK's and the compact
   * mode's conversion, which apply ASA, get the field back. */
  uint8_t asa[3];
  double adj[3];
  unsigned i;
  sim_asa(unit / GK_FW_UNITS_PER_STRING, unit % GK_FW_UNITS_PER_STRING, asa);
  for (i = 0; i < 3; ++i) adj[i] = gk_su_ak8963_asa_adjustment(asa[i]);
  accel[0] = 0;
  accel[1] = 0;
  accel[2] = (int16_t)GK_SU_ACCEL_LSB_PER_G_FS3;
  gyro[0] = 0;
  gyro[1] = 0;
  gyro[2] = (int16_t)lround(w_dps * GK_SU_GYRO_LSB_PER_DPS_FS3);
  mag[0] = (int16_t)lround(by_uT / (GK_SU_MAG_UT_PER_LSB * adj[0]));
  mag[1] = (int16_t)lround(bx_uT / (GK_SU_MAG_UT_PER_LSB * adj[1]));
  mag[2] = (int16_t)lround(-bz_uT / (GK_SU_MAG_UT_PER_LSB * adj[2]));
}

void gk_fw_sim_motion_truth(uint8_t unit, uint32_t k, uint16_t rate_hz, double q_enu_from_imu[4]) {
  /* At psi = 0 the sensor's y axis points north and z up (the field reads (0, 20, -40) uT in
   * sensor axes), so R_enu_from_imu = Rz(psi): q = (cos(psi / 2), 0, 0, sin(psi / 2)). */
  const double w_dps = 5.0 * (double)(unit + 1);
  const double psi_rad =
      w_dps * (double)k / (double)(rate_hz ? rate_hz : 1u) * 3.14159265358979 / 180.0;
  q_enu_from_imu[0] = cos(0.5 * psi_rad);
  q_enu_from_imu[1] = 0.0;
  q_enu_from_imu[2] = 0.0;
  q_enu_from_imu[3] = sin(0.5 * psi_rad);
}

void gk_fw_sim_motion(gk_fw_sim_bus *sim, uint32_t k, uint16_t rate_hz) {
  uint8_t i;
  for (i = 0; i < GK_FW_SPI_STRINGS * GK_FW_UNITS_PER_STRING; ++i) {
    gk_fw_mpu_model *m = &sim->unit[i / GK_FW_UNITS_PER_STRING][i % GK_FW_UNITS_PER_STRING];
    int16_t a[3];
    int16_t g[3];
    int16_t b[3];
    gk_fw_sim_motion_counts(i, k, rate_hz, a, g, b);
    gk_fw_mpu_model_set_imu(m, a, 3000, g);
    gk_fw_mpu_model_set_mag(m, b, 0);
    gk_fw_mpu_model_tick(m);
  }
}

static int16_t to_counts(double v) {
  const double r = floor(v + 0.5);
  if (r > 32767.0) return 32767;
  if (r < -32768.0) return -32768;
  return (int16_t)r;
}

void gk_fw_sim_arm_counts(uint8_t unit, const gk_fw_arm_truth *truth, int16_t accel[3],
                          int16_t gyro[3], int16_t mag[3]) {
  /* The ranges of gk_fw_sim_motion_counts(): 2048 counts per g (+-16 g), 16.4 per deg/s
   * (+-2000 deg/s), 0.15 uT per count in the AK8963's axes (x_mag = y_acc, y_mag = x_acc,
   * z_mag = -z_acc) divided by the ASA adjustment (datasheet 8.3.11). */
  const unsigned u = unit;
  const double *a_g;
  const double *w;
  const double *b_uT;
  uint8_t asa[3];
  double adj[3];
  unsigned i;
  if (u >= GK_FW_ARM_UNITS) { /* no such unit: it measures nothing */
    for (i = 0; i < 3; ++i) accel[i] = gyro[i] = mag[i] = 0;
    return;
  }
  a_g = truth->accel_imu_g[u];
  w = truth->gyro_imu_rad_s[u];
  b_uT = truth->mag_imu_uT[u];
  sim_asa(u / GK_FW_UNITS_PER_STRING, u % GK_FW_UNITS_PER_STRING, asa);
  for (i = 0; i < 3; ++i) {
    adj[i] = gk_su_ak8963_asa_adjustment(asa[i]);
    accel[i] = to_counts(a_g[i] * GK_SU_ACCEL_LSB_PER_G_FS3);
    gyro[i] = to_counts(w[i] * (180.0 / GK_SU_PI) * GK_SU_GYRO_LSB_PER_DPS_FS3);
  }
  mag[0] = to_counts(b_uT[1] / (GK_SU_MAG_UT_PER_LSB * adj[0]));
  mag[1] = to_counts(b_uT[0] / (GK_SU_MAG_UT_PER_LSB * adj[1]));
  mag[2] = to_counts(-b_uT[2] / (GK_SU_MAG_UT_PER_LSB * adj[2]));
}

void gk_fw_sim_arm_motion(gk_fw_sim_bus *sim, uint64_t t_us) {
  gk_fw_arm_truth truth;
  uint8_t i;
  gk_fw_arm_motion_truth(t_us, &truth);
  for (i = 0; i < GK_FW_SPI_STRINGS * GK_FW_UNITS_PER_STRING; ++i) {
    gk_fw_mpu_model *m = &sim->unit[i / GK_FW_UNITS_PER_STRING][i % GK_FW_UNITS_PER_STRING];
    int16_t a[3];
    int16_t g[3];
    int16_t b[3];
    gk_fw_sim_arm_counts(i, &truth, a, g, b);
    gk_fw_mpu_model_set_imu(m, a, 3000, g);
    gk_fw_mpu_model_set_mag(m, b, 0);
    gk_fw_mpu_model_tick(m);
  }
}

/* ---- sensor errors for the calibration tests ------------------------------------------------ */

void gk_fw_sim_unit_error_none(gk_fw_sim_unit_error *e) {
  gk_fw_sim_sensor_error *s[3];
  unsigned k;
  unsigned i;
  s[0] = &e->accel;
  s[1] = &e->gyro;
  s[2] = &e->mag;
  for (k = 0; k < 3; ++k) {
    for (i = 0; i < 9; ++i) s[k]->m[i] = i % 4u == 0 ? 1.0 : 0.0;
    for (i = 0; i < 3; ++i) s[k]->b[i] = 0.0;
  }
}

/* measured = M true + b (eq. 5); NULL: none. */
static void with_error(const gk_fw_sim_sensor_error *e, const double v[3], double out[3]) {
  unsigned r;
  for (r = 0; r < 3; ++r) {
    out[r] = e == NULL
                 ? v[r]
                 : e->m[3 * r] * v[0] + e->m[3 * r + 1] * v[1] + e->m[3 * r + 2] * v[2] + e->b[r];
  }
}

static int16_t adc(double v, double lo, double hi) {
  const double r = nearbyint(v);
  if (!(r == r)) return 0;
  if (r >= hi) return (int16_t)hi;
  if (r <= lo) return (int16_t)lo;
  return (int16_t)r;
}

void gk_fw_sim_counts_with_error(const gk_fw_sim_unit_error *e, const uint8_t asa[3],
                                 const double accel_m_s2[3], const double gyro_rad_s[3],
                                 const double mag_uT[3], int16_t accel[3], int16_t gyro[3],
                                 int16_t mag[3]) {
  /* The datasheet scales of +-16 g (2048 LSB/g) and +-2000 deg/s (32768 / 2000 LSB per deg/s,
   * the full scale over the int16 range, as the device's conversion) and 0.15 uT per count. */
  const double accel_lsb_per_m_s2 = GK_SU_ACCEL_LSB_PER_G_FS3 / GK_SU_STANDARD_GRAVITY_M_S2;
  const double gyro_lsb_per_rad_s =
      GK_SU_INT16_FULL_SCALE / GK_SU_GYRO_RANGE_DPS_FS3 * 180.0 / GK_SU_PI;
  double a[3];
  double g[3];
  double b[3];
  double ak[3];
  unsigned i;
  with_error(e != NULL ? &e->accel : NULL, accel_m_s2, a);
  with_error(e != NULL ? &e->gyro : NULL, gyro_rad_s, g);
  with_error(e != NULL ? &e->mag : NULL, mag_uT, b);
  /* IMU axes into the AK8963's: x_mag = y_imu, y_mag = x_imu, z_mag = -z_imu. */
  ak[0] = b[1];
  ak[1] = b[0];
  ak[2] = -b[2];
  for (i = 0; i < 3; ++i) {
    const double adj = gk_su_ak8963_asa_adjustment(asa[i]);
    accel[i] = adc(a[i] * accel_lsb_per_m_s2, -32768.0, 32767.0);
    gyro[i] = adc(g[i] * gyro_lsb_per_rad_s, -32768.0, 32767.0);
    /* one past the AK8963 range: overflow */
    mag[i] = adc(ak[i] / (GK_SU_MAG_UT_PER_LSB * adj), -(GK_SU_MAG_MAX_COUNT + 1.0),
                 GK_SU_MAG_MAX_COUNT + 1.0);
  }
}

void gk_fw_mpu_model_set_true(gk_fw_mpu_model *m, const gk_fw_sim_unit_error *e,
                              const double accel_m_s2[3], const double gyro_rad_s[3],
                              const double mag_uT[3]) {
  int16_t a[3];
  int16_t g[3];
  int16_t b[3];
  gk_fw_sim_counts_with_error(e, m->asa, accel_m_s2, gyro_rad_s, mag_uT, a, g, b);
  gk_fw_mpu_model_set_imu(m, a, 3000, g);
  gk_fw_mpu_model_set_mag(m, b, 0);
  gk_fw_mpu_model_tick(m);
}
