// SPDX-License-Identifier: Apache-2.0
// The MPU9250/AK8963 driver against the register model: bring-up leaves the chip in the state
// the datasheet asks for, burst reads return the registers with the right byte order and
// status bits, and a unit that stops answering is detected.
#include <gtest/gtest.h>

#include "fw_test_support.hpp"

extern "C" {
#include "app/mpu9250_regs.h"
}

namespace {

struct Mpu : ::testing::Test {
  Mpu() {
    gk_fw_sim_bus_init(&sim, &bus);
    gk_fw_mpu9250_bind(&dev, &bus, 2, 1);
  }
  gk_fw_mpu_model &m() { return sim.unit[2][1]; }
  gk_fw_sim_bus sim{};
  gk_fw_spi_bus bus{};
  gk_fw_mpu9250 dev{};
};

TEST_F(Mpu, ConfigureProgramsRangesFilterDividerAndMagnetometer) {
  gk_fw_mpu_config cfg = gk_fw_mpu_default_config();
  cfg.smplrt_div = 4;
  gk_fw_mpu9250_reset(&dev);
  ASSERT_EQ(gk_fw_mpu9250_configure(&dev, &cfg), GK_FW_MPU_OK);
  EXPECT_TRUE(dev.present);
  EXPECT_TRUE(dev.mag_present);
  EXPECT_EQ(m().regs[MPU_PWR_MGMT_1], MPU_PWR1_CLKSEL_AUTO);
  EXPECT_EQ(m().regs[MPU_GYRO_CONFIG], 3u << 3);   // +-2000 deg/s, DLPF used
  EXPECT_EQ(m().regs[MPU_ACCEL_CONFIG], 3u << 3);  // +-16 g
  EXPECT_EQ(m().regs[MPU_CONFIG], 3u);
  EXPECT_EQ(m().regs[MPU_ACCEL_CONFIG2], 3u);
  EXPECT_EQ(m().regs[MPU_SMPLRT_DIV], 4u);
  EXPECT_EQ(m().regs[MPU_USER_CTRL], MPU_USER_I2C_IF_DIS | MPU_USER_I2C_MST_EN);
  // AK8963: 16-bit continuous 100 Hz, entered from power-down; slave 0 mirrors ST1..ST2.
  EXPECT_EQ(m().ak[AK_CNTL1], AK_CNTL1_BIT_16 | AK_MODE_CONT_100HZ);
  EXPECT_EQ(m().ak_mode_violations, 0u);
  EXPECT_EQ(m().regs[MPU_I2C_SLV0_ADDR], MPU_SLV_READ | AK_I2C_ADDR);
  EXPECT_EQ(m().regs[MPU_I2C_SLV0_REG], AK_ST1);
  EXPECT_EQ(m().regs[MPU_I2C_SLV0_CTRL], MPU_SLV_EN | 8u);
  // ASA came from the fuse ROM (only readable in fuse-ROM mode in the model).
  EXPECT_EQ(dev.asa[0], m().asa[0]);
  EXPECT_EQ(dev.asa[1], m().asa[1]);
  EXPECT_EQ(dev.asa[2], m().asa[2]);
  EXPECT_EQ(m().fast_violations, 0u);
}

TEST_F(Mpu, WrongWhoAmIIsNoDevice) {
  m().regs[MPU_WHO_AM_I] = 0x70;  // an MPU6500 answering instead
  const gk_fw_mpu_config cfg = gk_fw_mpu_default_config();
  EXPECT_EQ(gk_fw_mpu9250_configure(&dev, &cfg), GK_FW_MPU_ERR_NO_DEVICE);
  EXPECT_FALSE(dev.present);
}

TEST_F(Mpu, BadConfigIsRefusedBeforeTouchingTheChip) {
  gk_fw_mpu_config cfg = gk_fw_mpu_default_config();
  cfg.gyro_fs_sel = 4;
  EXPECT_EQ(gk_fw_mpu9250_configure(&dev, &cfg), GK_FW_MPU_ERR_BAD_CONFIG);
  EXPECT_EQ(m().spi_transactions, 0u);
}

TEST_F(Mpu, MissingMagnetometerKeepsTheImuAndFlagsMag) {
  m().mag_present = 0;
  const gk_fw_mpu_config cfg = gk_fw_mpu_default_config();
  EXPECT_EQ(gk_fw_mpu9250_configure(&dev, &cfg), GK_FW_MPU_ERR_NO_MAG);
  EXPECT_TRUE(dev.present);
  EXPECT_FALSE(dev.mag_present);
  const int16_t a[3] = {100, -200, 2048}, g[3] = {1, 2, 3};
  gk_fw_mpu_model_set_imu(&m(), a, 0, g);
  gk_proto_raw_unit u{};
  ASSERT_EQ(gk_fw_mpu9250_read(&dev, &u), 1);
  EXPECT_EQ(u.accel_lsb[1], -200);
  EXPECT_EQ(u.status, GK_PROTO_UNIT_MAG_MISSING);
  EXPECT_EQ(u.mag_lsb[0], 0);
}

TEST_F(Mpu, BurstReadsAllNineAxesWithByteOrderAndStatus) {
  const gk_fw_mpu_config cfg = gk_fw_mpu_default_config();
  ASSERT_EQ(gk_fw_mpu9250_configure(&dev, &cfg), GK_FW_MPU_OK);
  const int16_t a[3] = {-32768, 1234, 2048}, g[3] = {-5, 32767, 300}, b[3] = {-300, 77, 1000};
  gk_fw_mpu_model_set_imu(&m(), a, 321, g);
  gk_fw_mpu_model_set_mag(&m(), b, 0);
  gk_fw_mpu_model_tick(&m());
  gk_proto_raw_unit u{};
  ASSERT_EQ(gk_fw_mpu9250_read(&dev, &u), 1);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(u.accel_lsb[i], a[i]);
    EXPECT_EQ(u.gyro_lsb[i], g[i]);
    EXPECT_EQ(u.mag_lsb[i], b[i]);  // the AK8963's own axes, little-endian registers
  }
  EXPECT_EQ(u.status, GK_PROTO_UNIT_ACCEL_SATURATED | GK_PROTO_UNIT_GYRO_SATURATED);
  // No new AK8963 sample before the next internal sample: the mirror holds ST1 without DRDY.
  gk_fw_mpu_model_tick(&m());
  ASSERT_EQ(gk_fw_mpu9250_read(&dev, &u), 1);
  EXPECT_TRUE(u.status & GK_PROTO_UNIT_MAG_NOT_READY);
  EXPECT_EQ(u.mag_lsb[2], 1000);  // the values repeat
  // Magnetic overflow.
  gk_fw_mpu_model_set_mag(&m(), b, 1);
  gk_fw_mpu_model_tick(&m());
  ASSERT_EQ(gk_fw_mpu9250_read(&dev, &u), 1);
  EXPECT_TRUE(u.status & GK_PROTO_UNIT_MAG_OVERFLOW);
  EXPECT_FALSE(u.status & GK_PROTO_UNIT_MAG_NOT_READY);
  EXPECT_EQ(m().fast_violations, 0u);
}

TEST_F(Mpu, UnpluggedUnitIsDetectedWithPullUpOrPullDown) {
  for (const std::uint8_t idle : {std::uint8_t{0x00}, std::uint8_t{0xFF}}) {
    const gk_fw_mpu_config cfg = gk_fw_mpu_default_config();
    m().present = 1;
    ASSERT_EQ(gk_fw_mpu9250_configure(&dev, &cfg), GK_FW_MPU_OK);
    m().present = 0;
    m().idle_byte = idle;
    gk_proto_raw_unit u{};
    u.accel_lsb[0] = 99;
    EXPECT_EQ(gk_fw_mpu9250_read(&dev, &u), 0);
    EXPECT_EQ(u.status, GK_PROTO_UNIT_MISSING);
    EXPECT_EQ(u.accel_lsb[0], 0);
    EXPECT_FALSE(dev.present);
  }
}

TEST_F(Mpu, AllZeroSensorBytesFromALiveChipAreNotMissing) {
  const gk_fw_mpu_config cfg = gk_fw_mpu_default_config();
  ASSERT_EQ(gk_fw_mpu9250_configure(&dev, &cfg), GK_FW_MPU_OK);
  gk_proto_raw_unit u{};
  EXPECT_EQ(gk_fw_mpu9250_read(&dev, &u), 1);  // WHO_AM_I still answers: present
  EXPECT_TRUE(dev.present);
  EXPECT_FALSE(u.status & GK_PROTO_UNIT_MISSING);
}

}  // namespace
