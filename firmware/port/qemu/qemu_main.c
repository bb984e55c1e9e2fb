/* SPDX-License-Identifier: Apache-2.0 */
/* The QEMU image (qemu-system-arm -M netduinoplus2): the same application and USART1 link as
 * the board, but no IMU answers on QEMU's SPI (reads return 0), so the units are register
 * models (port/sim) fed with deterministic motion, and the calibration slots live in RAM
 * because QEMU's flash controller is a stub. RCC is a stub too: the clock is not touched and
 * QEMU's SysTick runs at the modelled 168 MHz. */
#include "app/calib_store.h"
#include "app/device.h"
#include "port/host/ram_flash.h"
#include "port/sim/mpu9250_model.h"
#include "port/stm32f4/system.h"

static gk_fw_device g_device;
static gk_fw_sim_bus g_sim;
static gk_fw_ram_flash g_flash_state;
static uint8_t g_flash_mem[2u * 8192u];

/* The glove's calibration blob, in its RAM flash before the device boots: the register models
 * are ideal sensors, so their calibration is identity corrections and zero biases with each
 * unit's fuse-ROM ASA; compact mode then fuses calibrated units (no UNCALIBRATED status), and
 * the boot path flash -> shared C reader -> filters runs on every QEMU boot. */
static gk_calib_blob_unit g_calib_units[GK_FW_UNIT_COUNT];
static uint8_t g_calib_blob[GK_FW_CALIB_CAPACITY];
static void store_calibration(const gk_fw_flash *flash, const gk_fw_identity *id) {
  const gk_calib_blob_identity blob_id = {id->side, id->serial, 1797000000,
                                          "0.6.0",  "0.1.0",    id->hardware_id};
  const gk_calib_blob_unit *units[GK_FW_UNIT_COUNT];
  gk_fw_calib_store store;
  size_t n;
  unsigned i;
  unsigned k;
  for (i = 0; i < GK_FW_UNIT_COUNT; ++i) {
    gk_calib_blob_unit *u = &g_calib_units[i];
    gk_calib_blob_correction *c[3];
    unsigned s;
    u->gyro_range = 3; /* +-2000 deg/s, +-16 g: gk_fw_mpu_default_config() */
    u->accel_range = 3;
    for (k = 0; k < 3; ++k) u->mag_asa[k] = g_sim.unit[i / 3u][i % 3u].asa[k];
    u->accepted = 1;
    c[0] = &u->accel;
    c[1] = &u->gyro;
    c[2] = &u->mag;
    for (s = 0; s < 3; ++s) {
      for (k = 0; k < 9; ++k) c[s]->correction[k] = k % 4u == 0 ? 1.0f : 0.0f;
    }
    units[i] = u;
  }
  n = gk_calib_blob_write(g_calib_blob, sizeof g_calib_blob, &blob_id, units);
  gk_fw_calib_store_open(&store, flash);
  if (n > 0) (void)gk_fw_calib_store_write(&store, g_calib_blob, (uint32_t)n);
}

static void qemu_delay(void *ctx, uint32_t us) {
  (void)ctx;
  /* The models need no settling time; a real wait would only slow the boot. */
  (void)us;
}

int main(void) {
  gk_fw_link link;
  gk_fw_spi_bus bus;
  gk_fw_flash flash;
  const gk_fw_identity identity = {"GK-QEMU-0001", 0x51454D01u, GK_PROTO_SIDE_RIGHT};
  uint8_t rx[64];
  gk_fw_time_init();
  gk_fw_usart_init(115200u, GK_FW_APB2_HZ, 0, 1);
  gk_fw_usart_link(&link);
  gk_fw_sim_bus_init(&g_sim, &bus);
  g_sim.delay_us = qemu_delay;
  gk_fw_ram_flash_init(&g_flash_state, g_flash_mem, 8192u, &flash);
  store_calibration(&flash, &identity);
  gk_fw_device_init(&g_device, &identity, &link, &bus, &flash);
  for (;;) {
    const uint64_t now = gk_fw_now_us();
    uint64_t rx_us = 0;
    const size_t n = gk_fw_usart_read(rx, sizeof rx, &rx_us);
    /* The reply time is read after the RX ring: a delimiter stamped by the interrupt after
     * `now` was taken must not look later than the reply. */
    if (n > 0) gk_fw_device_rx(&g_device, rx, n, rx_us, gk_fw_now_us());
    if (gk_fw_device_frame_due(&g_device, now)) {
      /* The synthetic source: the scripted arm-hand motion (port/sim/arm_motion.h: the pose
       * calibration's N-pose and forward-pose holds, then moves of every joint) at the sweep's
       * device time, the time the sweep's samples are stamped with. QEMU's clock follows the
       * host's, so a guest the host descheduled sweeps late; with the motion on that same
       * clock, the compact mode's filter, which integrates over the measured time between
       * sweeps, sees consistent gyro and field (on a sweep count it saw the field move one
       * nominal step over a longer dt). The value is the same for a given time on every run. */
      gk_fw_sim_arm_motion(&g_sim, now);
    }
    (void)gk_fw_device_poll(&g_device, now);
    if (g_device.reboot_requested && gk_fw_usart_tx_idle()) gk_fw_system_reset();
  }
}
