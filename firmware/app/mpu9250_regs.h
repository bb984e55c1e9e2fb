/* SPDX-License-Identifier: Apache-2.0 */
/* MPU9250 and AK8963 register addresses and bits used by the driver (InvenSense MPU-9250
 * Register Map and Descriptions rev. 1.6, AKM AK8963 datasheet). Shared by the driver and the
 * register-level model that stands in for the chip in the tests and the QEMU build. */
#ifndef GK_FW_MPU9250_REGS_H
#define GK_FW_MPU9250_REGS_H

/* MPU9250 (SPI: first byte is the address, bit 7 set for a read; auto-increment on bursts). */
#define MPU_SPI_READ 0x80u
#define MPU_SMPLRT_DIV 0x19u    /* internal rate = 1 kHz / (1 + div) with the DLPF on */
#define MPU_CONFIG 0x1Au        /* bits 2:0 DLPF_CFG (gyro and temperature low-pass) */
#define MPU_GYRO_CONFIG 0x1Bu   /* bits 4:3 GYRO_FS_SEL, bits 1:0 FCHOICE_B (0: DLPF used) */
#define MPU_ACCEL_CONFIG 0x1Cu  /* bits 4:3 ACCEL_FS_SEL */
#define MPU_ACCEL_CONFIG2 0x1Du /* bit 3 ACCEL_FCHOICE_B (0: DLPF used), bits 2:0 A_DLPFCFG */
#define MPU_I2C_MST_CTRL 0x24u  /* bits 3:0 I2C_MST_CLK; bit 4 I2C_MST_P_NSR */
#define MPU_I2C_SLV0_ADDR 0x25u /* bit 7 read, bits 6:0 slave address */
#define MPU_I2C_SLV0_REG 0x26u
#define MPU_I2C_SLV0_CTRL 0x27u /* bit 7 EN, bits 3:0 length */
#define MPU_I2C_SLV4_ADDR 0x31u
#define MPU_I2C_SLV4_REG 0x32u
#define MPU_I2C_SLV4_DO 0x33u
#define MPU_I2C_SLV4_CTRL 0x34u /* bit 7 EN: start one transfer */
#define MPU_I2C_SLV4_DI 0x35u
#define MPU_I2C_MST_STATUS 0x36u /* bit 6 SLV4_DONE, bit 4 SLV4_NACK, bit 0 SLV0_NACK */
#define MPU_INT_PIN_CFG 0x37u
#define MPU_ACCEL_XOUT_H 0x3Bu /* 0x3B..0x40 accel, 0x41..0x42 temp, 0x43..0x48 gyro (BE) */
#define MPU_TEMP_OUT_H 0x41u
#define MPU_GYRO_XOUT_H 0x43u
#define MPU_EXT_SENS_DATA_00 0x49u /* 0x49..0x60: bytes read by the I2C master's slaves 0-3 */
#define MPU_I2C_MST_DELAY_CTRL 0x67u
#define MPU_USER_CTRL 0x6Au  /* bit 5 I2C_MST_EN, bit 4 I2C_IF_DIS, bit 1 I2C_MST_RST */
#define MPU_PWR_MGMT_1 0x6Bu /* bit 7 H_RESET, bits 2:0 CLKSEL (1: best clock, PLL if ready) */
#define MPU_PWR_MGMT_2 0x6Cu /* 0: all accel and gyro axes on */
#define MPU_WHO_AM_I 0x75u
#define MPU_REG_COUNT 0x80u

#define MPU_WHO_AM_I_VALUE 0x71u
#define MPU_PWR1_H_RESET 0x80u
#define MPU_PWR1_CLKSEL_AUTO 0x01u
#define MPU_USER_I2C_MST_EN 0x20u
#define MPU_USER_I2C_IF_DIS 0x10u
#define MPU_USER_I2C_MST_RST 0x02u
#define MPU_SLV_EN 0x80u
#define MPU_SLV_READ 0x80u
#define MPU_MST_SLV4_DONE 0x40u
#define MPU_MST_SLV4_NACK 0x10u
#define MPU_MST_SLV0_NACK 0x01u
#define MPU_I2C_MST_CLK_400KHZ 0x0Du

/* AK8963 behind the MPU9250's internal I2C master (I2C address 0x0C; little-endian data). */
#define AK_I2C_ADDR 0x0Cu
#define AK_WIA 0x00u   /* 0x48 */
#define AK_ST1 0x02u   /* bit 0 DRDY, bit 1 DOR */
#define AK_HXL 0x03u   /* 0x03..0x08: X, Y, Z, low byte first */
#define AK_ST2 0x09u   /* bit 3 HOFL, bit 4 BITM; reading it ends the data read */
#define AK_CNTL1 0x0Au /* bit 4 BIT (1: 16-bit), bits 3:0 MODE */
#define AK_CNTL2 0x0Bu /* bit 0 SRST */
#define AK_ASAX 0x10u  /* 0x10..0x12 sensitivity adjustment, readable in fuse ROM mode */
#define AK_REG_COUNT 0x20u

#define AK_WIA_VALUE 0x48u
#define AK_ST1_DRDY 0x01u
#define AK_ST2_HOFL 0x08u
#define AK_CNTL1_BIT_16 0x10u
#define AK_MODE_POWER_DOWN 0x00u
#define AK_MODE_CONT_100HZ 0x06u
#define AK_MODE_FUSE_ROM 0x0Fu
#define AK_CNTL2_SRST 0x01u

#endif
