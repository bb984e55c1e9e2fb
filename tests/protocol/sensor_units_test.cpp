// SPDX-License-Identifier: Apache-2.0
// The sensor constants of protocol/gk_sensor_units.h agree with each other: every derived value
// (sensitivities from ranges, DEVICE_INFO's nano-unit scales, the ASA adjustment's two forms)
// follows from the datasheet figures it is derived from.
#include "protocol/gk_sensor_units.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

namespace {

// The accelerometer's sensitivities are exactly the int16 full scale over the range.
static_assert(GK_SU_ACCEL_LSB_PER_G_FS0 == GK_SU_INT16_FULL_SCALE / GK_SU_ACCEL_RANGE_G_FS0);
static_assert(GK_SU_ACCEL_LSB_PER_G_FS1 == GK_SU_INT16_FULL_SCALE / GK_SU_ACCEL_RANGE_G_FS1);
static_assert(GK_SU_ACCEL_LSB_PER_G_FS2 == GK_SU_INT16_FULL_SCALE / GK_SU_ACCEL_RANGE_G_FS2);
static_assert(GK_SU_ACCEL_LSB_PER_G_FS3 == GK_SU_INT16_FULL_SCALE / GK_SU_ACCEL_RANGE_G_FS3);
// Each FS_SEL step doubles the range (register map: FS_SEL 0..3).
static_assert(GK_SU_GYRO_RANGE_DPS_FS1 == 2 * GK_SU_GYRO_RANGE_DPS_FS0 &&
              GK_SU_GYRO_RANGE_DPS_FS2 == 2 * GK_SU_GYRO_RANGE_DPS_FS1 &&
              GK_SU_GYRO_RANGE_DPS_FS3 == 2 * GK_SU_GYRO_RANGE_DPS_FS2);
static_assert(GK_SU_ACCEL_RANGE_G_FS1 == 2 * GK_SU_ACCEL_RANGE_G_FS0 &&
              GK_SU_ACCEL_RANGE_G_FS2 == 2 * GK_SU_ACCEL_RANGE_G_FS1 &&
              GK_SU_ACCEL_RANGE_G_FS3 == 2 * GK_SU_ACCEL_RANGE_G_FS2);
// The AK8963's stated range lies inside its 16-bit output range (32760 counts of 0.15 uT).
static_assert(GK_SU_MAG_RANGE_UT <= GK_SU_MAG_MAX_COUNT * GK_SU_MAG_UT_PER_LSB);
static_assert(GK_SU_MAG_MAX_COUNT < 32767, "room above the range for the overflow flag");

constexpr double kGyroLsb[4] = {GK_SU_GYRO_LSB_PER_DPS_FS0, GK_SU_GYRO_LSB_PER_DPS_FS1,
                                GK_SU_GYRO_LSB_PER_DPS_FS2, GK_SU_GYRO_LSB_PER_DPS_FS3};
constexpr unsigned kGyroRange[4] = {GK_SU_GYRO_RANGE_DPS_FS0, GK_SU_GYRO_RANGE_DPS_FS1,
                                    GK_SU_GYRO_RANGE_DPS_FS2, GK_SU_GYRO_RANGE_DPS_FS3};

TEST(SensorUnits, GyroSensitivityIsTheDatasheetRoundingOfFullScaleOverRange) {
  for (int k = 0; k < 4; ++k) {
    // 32768 / 250 = 131.07: the datasheet rounds to three significant figures.
    const double ideal = GK_SU_INT16_FULL_SCALE / kGyroRange[k];
    EXPECT_NEAR(kGyroLsb[k], ideal, 0.005 * ideal) << "FS_SEL " << k;
    EXPECT_EQ(gk_su_gyro_lsb_per_dps(static_cast<std::uint8_t>(k)), kGyroLsb[k]);
    EXPECT_EQ(gk_su_gyro_range_dps(static_cast<std::uint8_t>(k)), kGyroRange[k]);
  }
  EXPECT_EQ(gk_su_gyro_range_dps(7), GK_SU_GYRO_RANGE_DPS_FS3) << "only the low two bits count";
}

TEST(SensorUnits, DeviceInfoScalesAreTheSensitivitiesInNanoUnits) {
  for (std::uint8_t k = 0; k < 4; ++k) {
    EXPECT_EQ(gk_su_gyro_ndps_per_lsb(k),
              static_cast<std::uint32_t>(std::llround(1e9 / gk_su_gyro_lsb_per_dps(k))));
    EXPECT_EQ(gk_su_accel_ng_per_lsb(k),
              static_cast<std::uint32_t>(std::llround(1e9 / gk_su_accel_lsb_per_g(k))));
    EXPECT_EQ(gk_su_accel_lsb_per_g(k), GK_SU_INT16_FULL_SCALE / gk_su_accel_range_g(k));
  }
  EXPECT_EQ(GK_SU_MAG_NUT_PER_LSB,
            static_cast<std::uint32_t>(std::llround(GK_SU_MAG_UT_PER_LSB * 1e9)));
}

TEST(SensorUnits, AsaAdjustmentIsExactInBothForms) {
  EXPECT_EQ(gk_su_ak8963_asa_adjustment(128), 1.0);
  EXPECT_EQ(gk_su_ak8963_asa_adjustment(0), 0.5);
  for (int asa = 0; asa < 256; ++asa) {
    const auto a = static_cast<std::uint8_t>(asa);
    const double adj = gk_su_ak8963_asa_adjustment(a);
    // (ASA - 128) / 256 + 1, the form the register model used to write: the same double.
    EXPECT_EQ(adj, (static_cast<double>(asa) - 128.0) / 256.0 + 1.0) << asa;
    EXPECT_EQ(static_cast<double>(gk_su_ak8963_asa_adjustment_f(a)), adj) << asa;
    EXPECT_GE(adj, 0.5);
    EXPECT_LT(adj, 1.5);
  }
}

}  // namespace
