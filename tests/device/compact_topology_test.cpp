// SPDX-License-Identifier: Apache-2.0
// The simulated glove's unit topology is the firmware's (firmware/README.md "Units"): unit i is
// segment i, six SPI strings of three units, string 0 upper arm, forearm, hand at chip selects
// 0, 1, 2, strings 1-5 thumb, index, middle, ring, little with chip select 0 nearest the wrist.
// Checked against the firmware's own table (firmware/app/units.c) and spelled out.
#include <gtest/gtest.h>

#include <glovekit/glovekit.h>

#include "app/units.h"
#include "sim/glove_sim.hpp"

namespace {

TEST(CompactTopology, TheSimulatorAnnouncesTheFirmwaresSixStringsOfThree) {
  const gk::sim::GloveSim sim(gk::sim::SimConfig{}, gk::skeleton::Side::Right);
  const gk_proto_device_info info = sim.device_info(0, GK_PROTO_MODE_RAW, 0);
  ASSERT_EQ(info.unit_count, GK_UNITS_PER_SIDE);
  ASSERT_EQ(GK_FW_UNIT_COUNT, GK_UNITS_PER_SIDE);
  for (std::uint8_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    const gk_proto_unit_topology fw = gk_fw_unit_topology(u);
    EXPECT_EQ(info.units[u].segment, fw.segment) << "unit " << int{u};
    EXPECT_EQ(info.units[u].spi_bus, fw.spi_bus) << "unit " << int{u};
    EXPECT_EQ(info.units[u].chip_select, fw.chip_select) << "unit " << int{u};
    EXPECT_EQ(info.units[u].segment, u);
    EXPECT_EQ(info.units[u].spi_bus, u / 3);
    EXPECT_EQ(info.units[u].chip_select, u % 3);
  }
  // The fingers: string 1 the thumb (metacarpal at the wrist), string 5 the little finger.
  EXPECT_EQ(info.units[GK_SEGMENT_THUMB_METACARPAL].spi_bus, 1);
  EXPECT_EQ(info.units[GK_SEGMENT_THUMB_METACARPAL].chip_select, 0);
  EXPECT_EQ(info.units[GK_SEGMENT_LITTLE_DISTAL].spi_bus, 5);
  EXPECT_EQ(info.units[GK_SEGMENT_LITTLE_DISTAL].chip_select, 2);
  EXPECT_EQ(info.units[GK_SEGMENT_HAND].spi_bus, 0);
  EXPECT_EQ(info.units[GK_SEGMENT_HAND].chip_select, 2);
}

}  // namespace
