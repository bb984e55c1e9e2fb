// SPDX-License-Identifier: Apache-2.0
// The six strings of three: topology, a whole sweep, a unit lost and found again.
#include <gtest/gtest.h>

#include <set>

#include "fw_test_support.hpp"

namespace {

TEST(Units, TopologyIsSixStringsOfThreeInSegmentOrder) {
  std::set<std::pair<int, int>> lines;
  for (std::uint8_t i = 0; i < GK_FW_UNIT_COUNT; ++i) {
    const gk_proto_unit_topology t = gk_fw_unit_topology(i);
    EXPECT_EQ(t.segment, i);
    EXPECT_LT(t.spi_bus, GK_FW_SPI_STRINGS);
    EXPECT_LT(t.chip_select, GK_FW_UNITS_PER_STRING);
    lines.insert({t.spi_bus, t.chip_select});
  }
  EXPECT_EQ(lines.size(), 18u);  // every line used once
  // Palm, forearm and upper arm share one string; each finger has its own.
  EXPECT_EQ(gk_fw_unit_topology(GK_PROTO_SEG_UPPER_ARM).spi_bus,
            gk_fw_unit_topology(GK_PROTO_SEG_HAND).spi_bus);
  EXPECT_EQ(gk_fw_unit_topology(GK_PROTO_SEG_INDEX_PROXIMAL).spi_bus,
            gk_fw_unit_topology(GK_PROTO_SEG_INDEX_DISTAL).spi_bus);
  EXPECT_NE(gk_fw_unit_topology(GK_PROTO_SEG_INDEX_DISTAL).spi_bus,
            gk_fw_unit_topology(GK_PROTO_SEG_MIDDLE_PROXIMAL).spi_bus);
}

TEST(Units, LostUnitIsFlaggedOthersStreamAndItComesBack) {
  gk::fw::test::Rig rig;
  gk_fw_units u{};
  const gk_fw_mpu_config cfg = gk_fw_mpu_default_config();
  rig.model(4).present = 0;  // thumb proximal not plugged at boot
  EXPECT_EQ(gk_fw_units_init(&u, &rig.bus, &cfg), 17);
  gk_proto_raw_samples s{};
  gk_fw_sim_motion(&rig.sim, 0, 100);
  gk_fw_units_sweep(&u, &s);
  EXPECT_EQ(s.unit_count, 18);
  EXPECT_EQ(s.units[4].status, GK_PROTO_UNIT_MISSING);
  for (int i = 0; i < 18; ++i) {
    if (i == 4) continue;
    EXPECT_EQ(s.units[i].status, 0) << i;
    EXPECT_EQ(s.units[i].accel_lsb[2], 2048) << i;
  }
  // Unit 9 is unplugged mid-stream.
  rig.model(9).present = 0;
  gk_fw_units_sweep(&u, &s);
  EXPECT_EQ(s.units[9].status, GK_PROTO_UNIT_MISSING);
  EXPECT_EQ(s.units[8].status & GK_PROTO_UNIT_MISSING, 0);
  EXPECT_EQ(u.lost_events, 1u);
  // Unit 4 gets plugged in (power-on state); the retry brings it up within the retry period.
  gk_fw_mpu_model_init(&rig.model(4), rig.model(4).asa);
  for (int k = 0; k < 3; ++k) gk_fw_units_maintain(&u, 1);
  EXPECT_TRUE(u.unit[4].present);
  EXPECT_EQ(u.recovered_events, 1u);
  gk_fw_sim_motion(&rig.sim, 1, 100);
  gk_fw_units_sweep(&u, &s);
  EXPECT_EQ(s.units[4].status, 0);
  EXPECT_EQ(s.units[9].status, GK_PROTO_UNIT_MISSING);
}

}  // namespace
