/* SPDX-License-Identifier: Apache-2.0 */
#include "app/units.h"

#include <string.h>

/* The MPU9250 needs 100 ms after H_RESET before it takes register writes reliably (register map
 * rev. 1.6, PWR_MGMT_1; start-up time in the product specification is 100 ms max). */
#define RESET_WAIT_US 100000u

gk_proto_unit_topology gk_fw_unit_topology(uint8_t unit) {
  gk_proto_unit_topology t;
  t.segment = unit;
  t.spi_bus = (uint8_t)(unit / GK_FW_UNITS_PER_STRING);
  t.chip_select = (uint8_t)(unit % GK_FW_UNITS_PER_STRING);
  return t;
}

int gk_fw_units_init(gk_fw_units *u, const gk_fw_spi_bus *bus, const gk_fw_mpu_config *config) {
  uint8_t i;
  memset(u, 0, sizeof *u);
  u->config = *config;
  for (i = 0; i < GK_FW_UNIT_COUNT; ++i) {
    const gk_proto_unit_topology t = gk_fw_unit_topology(i);
    gk_fw_mpu9250_bind(&u->unit[i], bus, t.spi_bus, t.chip_select);
    gk_fw_mpu9250_reset(&u->unit[i]);
  }
  bus->delay_us(bus->ctx, RESET_WAIT_US);
  for (i = 0; i < GK_FW_UNIT_COUNT; ++i) (void)gk_fw_mpu9250_configure(&u->unit[i], &u->config);
  return gk_fw_units_present(u);
}

void gk_fw_units_set_divider(gk_fw_units *u, uint8_t smplrt_div) {
  int i;
  u->config.smplrt_div = smplrt_div;
  for (i = 0; i < GK_FW_UNIT_COUNT; ++i) {
    if (u->unit[i].present) gk_fw_mpu9250_set_divider(&u->unit[i], smplrt_div);
  }
}

void gk_fw_units_sweep(gk_fw_units *u, gk_proto_raw_samples *out) {
  int i;
  out->unit_count = GK_FW_UNIT_COUNT;
  for (i = 0; i < GK_FW_UNIT_COUNT; ++i) {
    gk_fw_mpu9250 *dev = &u->unit[i];
    if (!dev->present) {
      memset(&out->units[i], 0, sizeof out->units[i]);
      out->units[i].status = GK_PROTO_UNIT_MISSING;
      continue;
    }
    if (!gk_fw_mpu9250_read(dev, &out->units[i])) ++u->lost_events;
  }
}

void gk_fw_units_maintain(gk_fw_units *u, uint32_t retry_every) {
  int k;
  if (++u->sweeps_since_retry < retry_every) return;
  u->sweeps_since_retry = 0;
  for (k = 0; k < GK_FW_UNIT_COUNT; ++k) {
    const uint8_t i = (uint8_t)((u->next_retry + k) % GK_FW_UNIT_COUNT);
    gk_fw_mpu9250 *dev = &u->unit[i];
    if (dev->present) continue;
    u->next_retry = (uint8_t)((i + 1) % GK_FW_UNIT_COUNT);
    if (gk_fw_mpu9250_probe(dev) &&
        gk_fw_mpu9250_configure(dev, &u->config) != GK_FW_MPU_ERR_NO_DEVICE && dev->present) {
      ++u->recovered_events;
    }
    return;
  }
}

int gk_fw_units_present(const gk_fw_units *u) {
  int i;
  int n = 0;
  for (i = 0; i < GK_FW_UNIT_COUNT; ++i) n += u->unit[i].present ? 1 : 0;
  return n;
}
