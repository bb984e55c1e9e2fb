/* SPDX-License-Identifier: Apache-2.0 */
/* The 18 units of one controller on six SPI strings of three (Fang et al. 2017, section 2.2:
 * five strings for the fingers, one for palm, forearm and upper arm). Unit order, which is the
 * order of every sample frame and of DEVICE_INFO's topology, is segment order 0..17. */
#ifndef GK_FW_UNITS_H
#define GK_FW_UNITS_H

#include <stdint.h>

#include "app/gk_fw_hal.h"
#include "app/mpu9250.h"
#include "protocol/gk_protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

#define GK_FW_UNIT_COUNT (GK_FW_SPI_STRINGS * GK_FW_UNITS_PER_STRING)

/** Where unit i sits (segment i) and how it is wired: string 0 carries upper arm, forearm and
 *  hand; strings 1..5 thumb, index, middle, ring, little, chip select 0 nearest the wrist. */
gk_proto_unit_topology gk_fw_unit_topology(uint8_t unit);

typedef struct gk_fw_units {
  gk_fw_mpu9250 unit[GK_FW_UNIT_COUNT];
  gk_fw_mpu_config config;
  uint32_t sweeps_since_retry; /**< Sweeps since a missing unit was last probed. */
  uint8_t next_retry;          /**< Unit probed at the next retry (round robin). */
  uint32_t lost_events;        /**< Times a unit went from present to missing. */
  uint32_t recovered_events;   /**< Times a missing unit was brought up again. */
} gk_fw_units;

/** Resets every unit, waits the reset time once, configures each. Returns the number of units
 *  that came up (the others stream as UNIT_MISSING and are retried by gk_fw_units_maintain). */
int gk_fw_units_init(gk_fw_units *u, const gk_fw_spi_bus *bus, const gk_fw_mpu_config *config);

/** Changes the MPU9250 internal rate of every present unit (1 kHz / (1 + div)). */
void gk_fw_units_set_divider(gk_fw_units *u, uint8_t smplrt_div);

/** Reads every unit once into @p out (unit_count and units[]); missing units read as zero with
 *  UNIT_MISSING, the others are unaffected. */
void gk_fw_units_sweep(gk_fw_units *u, gk_proto_raw_samples *out);

/** Called once per sweep: every @p retry_every sweeps, probes one missing unit (round robin)
 *  and configures it again if it answers, so a replugged string comes back without a reboot.
 *  At most one unit per call, so the stall stays one unit's bring-up (about 3 ms). */
void gk_fw_units_maintain(gk_fw_units *u, uint32_t retry_every);

/** Units currently present. */
int gk_fw_units_present(const gk_fw_units *u);

#ifdef __cplusplus
}
#endif

#endif
