/* SPDX-License-Identifier: Apache-2.0 */
/* Instruction counts of the per-frame work on the Cortex-M4F, measured in QEMU with
 * `-icount shift=0`: virtual time then advances exactly 1 ns per executed instruction, and the
 * SysTick-based microsecond clock reads instructions / 1000. Each figure is the mean over
 * ITERATIONS runs. Instructions are not cycles (loads take 2, taken branches 2-4, flash wait
 * states hide behind the ART accelerator): README.md turns them into a cycle budget.
 * Run: qemu-system-arm -M netduinoplus2 -nographic -monitor none -serial null -icount shift=0
 *      -semihosting-config enable=on,target=native -kernel build/qemu/glovekit-fw-bench.elf */
#include <string.h>

#include "app/device.h"
#include "port/host/ram_flash.h"
#include "port/qemu/semihost.h"
#include "port/sim/mpu9250_model.h"
#include "port/stm32f4/system.h"

#define ITERATIONS 1000u

static const char *dec(uint32_t v) {
  static char buf[12];
  char *p = buf + sizeof buf - 1;
  *p = 0;
  do {
    *--p = (char)('0' + v % 10u);
    v /= 10u;
  } while (v != 0);
  return p;
}

static void report(const char *what, uint64_t t0_us, uint64_t t1_us) {
  /* (t1 - t0) us of virtual time = 1000 * instructions in total; / ITERATIONS per run. */
  const uint64_t instr_total = (t1_us - t0_us) * 1000u;
  gk_fw_semihost_write(what);
  gk_fw_semihost_write(": ");
  gk_fw_semihost_write(dec((uint32_t)(instr_total / ITERATIONS)));
  gk_fw_semihost_write(" instructions\n");
}

/* A bus that answers every transfer at once, from a plain register array (enough for bring-up
 * to succeed: WHO_AM_I, read-back, slave-4 DONE, AK8963 WIA) and a fixed burst at ACCEL_XOUT_H:
 * the application's own cost per unit, without the SPI wire time and the register model. */
static uint8_t g_regs[128];
static const uint8_t g_moving_burst[23] = {0,    0x01, 0x02, 0xFF, 0xF0, 0x08, 0x00, 0x0B,
                                           0xB8, 0x00, 0x10, 0xFF, 0xEC, 0x01, 0x48, 0x01,
                                           0x64, 0x00, 0xCE, 0xFF, 0xC8, 0x00, 0x10};
/* A unit at rest, level, its y axis to magnetic north: accel (0, 0, 2048) = 1 g, gyro 0,
 * field (x_mag, y_mag, z_mag) = (133, 0, 267) counts = 20 uT north, 40 uT down. Steady and
 * consistent, so the compact frames below take the QEKF's longest path every sweep: predict,
 * rest (bias) update, accelerometer and magnetometer updates, and the hard-iron fit. */
static const uint8_t g_rest_burst[23] = {0,    0x00, 0x00, 0x00, 0x00, 0x08, 0x00, 0x0B,
                                         0xB8, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x01,
                                         0x85, 0x00, 0x00, 0x00, 0x0B, 0x01, 0x10};
static const uint8_t *g_burst = g_moving_burst;

/* A calibration record near identity (the paper's Table 1 size of errors: a few per cent of
 * scale and misalignment) for unit @p unit, ranges +-2000 deg/s, +-16 g. */
static void bench_calibrate(gk_fw_compact *c, uint8_t unit) {
  gk_calib_blob_unit r;
  gk_calib_blob_correction *s[3];
  unsigned k;
  unsigned j;
  memset(&r, 0, sizeof r);
  r.gyro_range = 3;
  r.accel_range = 3;
  r.mag_asa[0] = 172;
  r.mag_asa[1] = 177;
  r.mag_asa[2] = 183;
  s[0] = &r.accel;
  s[1] = &r.gyro;
  s[2] = &r.mag;
  for (k = 0; k < 3; ++k) {
    for (j = 0; j < 9; ++j) s[k]->correction[j] = j % 4u == 0 ? 1.02f : 0.01f;
    /* Biases that the fixed bursts do not have would move the unit off rest (a gyro bias of
     * 0.05 rad/s reads as turning): only the accel and mag get one, small. */
    for (j = 0; j < 3; ++j) s[k]->bias[j] = k == 1 ? 0.0f : 0.05f;
  }
  if (gk_fw_compact_apply_record(c, unit, &r) != GK_FW_COMPACT_CALIB_APPLIED) {
    gk_fw_semihost_write("bench: calibration record not applied\n");
    gk_fw_semihost_exit(1);
  }
}
static void fast_transfer(void *ctx, uint8_t string, uint8_t cs, const uint8_t *tx, uint8_t *rx,
                          size_t len, int fast) {
  const uint8_t *burst = g_burst;
  const uint8_t addr = (uint8_t)(tx[0] & 0x7Fu);
  size_t i;
  (void)ctx;
  (void)string;
  (void)cs;
  (void)fast;
  if (!(tx[0] & 0x80u)) {
    for (i = 1; i < len; ++i) g_regs[(addr + i - 1u) & 0x7Fu] = tx[i];
    return;
  }
  if (rx == NULL) return;
  if (addr == 0x3Bu) {
    memcpy(rx, burst, len < sizeof g_moving_burst ? len : sizeof g_moving_burst);
    return;
  }
  g_regs[0x75] = 0x71u; /* WHO_AM_I */
  g_regs[0x36] = 0x40u; /* I2C_MST_STATUS: SLV4_DONE */
  g_regs[0x35] = 0x48u; /* SLV4_DI: what the AK8963's WIA reads */
  for (i = 1; i < len; ++i) rx[i] = g_regs[(addr + i - 1u) & 0x7Fu];
}
static void no_delay(void *ctx, uint32_t us) {
  (void)ctx;
  (void)us;
}

static size_t big_space(void *ctx) {
  (void)ctx;
  return 1u << 20;
}
static uint32_t g_sink;
static void sink_write(void *ctx, const uint8_t *b, size_t n) {
  (void)ctx;
  g_sink += b[n - 1]; /* the bytes are "sent"; the UART driver's copy is counted separately */
}

static gk_fw_device g_dev;
static gk_proto_raw_unit g_motion[ITERATIONS]; /* one unit turning, sweep by sweep */
static gk_fw_sim_bus g_sim;
static gk_fw_ram_flash g_fs;
static uint8_t g_mem[2u * 8192u];

int main(void) {
  gk_fw_spi_bus bus = {fast_transfer, no_delay, NULL};
  gk_fw_spi_bus model_bus;
  gk_fw_flash flash;
  gk_fw_link link = {big_space, sink_write, NULL};
  const gk_fw_identity id = {"GK-BENCH", 1u, 0};
  gk_proto_raw_samples frame;
  uint8_t out[GK_PROTO_MAX_FRAME_BYTES];
  uint8_t rx[GK_FW_MPU_BURST_BYTES + 1u];
  gk_proto_raw_unit unit;
  uint64_t t0;
  uint32_t i;
  size_t n = 0;
  gk_fw_time_init();
  gk_fw_ram_flash_init(&g_fs, g_mem, 8192u, &flash);
  gk_fw_device_init(&g_dev, &id, &link, &bus, &flash);
  if (gk_fw_units_present(&g_dev.units) != 18) {
    gk_fw_semihost_write("bench: the instant bus did not bring the units up\n");
    gk_fw_semihost_exit(1);
  }
  gk_fw_semihost_write("per-frame work, 18 units, mean of 1000 runs (QEMU -icount shift=0)\n");

  /* Calibration of the method: a loop of exactly 2 instructions (subs, bne) run 1000 times. */
  t0 = gk_fw_now_us();
  for (i = 0; i < ITERATIONS; ++i) {
    uint32_t k = 1000u;
    __asm volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(k) : : "cc");
  }
  report("check: 1000 x 2-instruction loop (expect about 2000)", t0, gk_fw_now_us());

  memset(&frame, 0, sizeof frame);
  gk_fw_units_sweep(&g_dev.units, &frame);
  t0 = gk_fw_now_us();
  for (i = 0; i < ITERATIONS; ++i) {
    frame.seq = i;
    (void)gk_proto_encode_raw_samples(out, sizeof out, &n, &frame);
  }
  report("encode RAW_SAMPLES frame (CRC-32C + COBS, 366 B)", t0, gk_fw_now_us());

  memcpy(rx, out, sizeof rx);
  t0 = gk_fw_now_us();
  for (i = 0; i < ITERATIONS; ++i) gk_fw_mpu9250_decode_burst(rx, 1, &unit);
  report("decode one unit's 22-byte burst", t0, gk_fw_now_us());

  t0 = gk_fw_now_us();
  for (i = 0; i < ITERATIONS; ++i) gk_fw_units_sweep(&g_dev.units, &frame);
  report("sweep of 18 units (driver, instant bus)", t0, gk_fw_now_us());

  g_dev.streaming = 1;
  t0 = gk_fw_now_us();
  for (i = 0; i < ITERATIONS; ++i) {
    g_dev.stream_start_us = 0;
    g_dev.sweep_index = 0;
    (void)gk_fw_device_poll(&g_dev, 0);
  }
  report("whole frame: sweep + encode + queue (instant bus)", t0, gk_fw_now_us());

  /* ---- compact mode --------------------------------------------------------------------- */
  {
    /* One QEKF update: unit 8 of the model's motion (45 deg/s about vertical, the field
     * turning against it), 100 Hz, a new field every sweep; the samples are converted to counts
     * before the clock starts. The filter was initialised by the sample before the first. */
    const uint8_t asa[3] = {172, 177, 183}; /* what the model gives unit 8 (string 2, cs 2) */
    gk_proto_raw_samples sweep;
    gk_proto_compact_samples cframe;
    gk_proto_raw_unit stale;
    for (i = 0; i < ITERATIONS; ++i) {
      memset(&g_motion[i], 0, sizeof g_motion[i]);
      gk_fw_sim_motion_counts(8, i + 1u, 100, g_motion[i].accel_lsb, g_motion[i].gyro_lsb,
                              g_motion[i].mag_lsb);
    }
    memset(&unit, 0, sizeof unit);
    gk_fw_sim_motion_counts(8, 0, 100, unit.accel_lsb, unit.gyro_lsb, unit.mag_lsb);
    gk_fw_compact_init(&g_dev.compact, &g_dev.units.config);
    gk_fw_compact_update_unit(&g_dev.compact, 0, &unit, asa, 0.01f);
    t0 = gk_fw_now_us();
    for (i = 0; i < ITERATIONS; ++i)
      gk_fw_compact_update_unit(&g_dev.compact, 0, &g_motion[i], asa, 0.01f);
    report("one QEKF update, 9D (counts to SI, predict, accel + mag update; unit turning)", t0,
           gk_fw_now_us());

    /* The same with the unit's calibration record applied (counts through the folded 3x3
     * correction and bias of each sensor instead of the datasheet scale). */
    bench_calibrate(&g_dev.compact, 0);
    gk_fw_compact_update_unit(&g_dev.compact, 0, &unit, asa, 0.01f);
    t0 = gk_fw_now_us();
    for (i = 0; i < ITERATIONS; ++i)
      gk_fw_compact_update_unit(&g_dev.compact, 0, &g_motion[i], asa, 0.01f);
    report("one QEKF update, 9D, calibration record applied", t0, gk_fw_now_us());
    (void)gk_fw_compact_apply_record(&g_dev.compact, 0, NULL);

    gk_fw_compact_reset(&g_dev.compact);
    gk_fw_compact_update_unit(&g_dev.compact, 0, &unit, asa, 0.01f);
    t0 = gk_fw_now_us();
    for (i = 0; i < ITERATIONS; ++i) {
      stale = g_motion[i];
      stale.status = GK_PROTO_UNIT_MAG_NOT_READY;
      gk_fw_compact_update_unit(&g_dev.compact, 0, &stale, asa, 0.01f);
    }
    report("one QEKF update, 6D (no new field; unit turning)", t0, gk_fw_now_us());

    /* The paper's 50 Hz compact frame: two 100 Hz sweeps of 18 units, 36 QEKF updates, the
     * COMPACT_SAMPLES encode (185 B) and queue, all through gk_fw_device_poll(); units at rest
     * (the QEKF's longest path). */
    g_burst = g_rest_burst;
    gk_fw_device_init(&g_dev, &id, &link, &bus, &flash);
    g_dev.mode = GK_PROTO_MODE_COMPACT;
    g_dev.rate_hz = 50;
    g_dev.streaming = 1;
    g_dev.stream_start_us = 0;
    g_dev.sweep_index = 0;
    gk_fw_compact_reset(&g_dev.compact);
    /* 3 s of sweeps first: rest is declared after 1.5 s (QekfParams::rest_min_time_s). */
    for (i = 0; i < 300u; ++i) (void)gk_fw_device_poll(&g_dev, (uint64_t)i * 10000u);
    t0 = gk_fw_now_us();
    for (i = 300u; i < 300u + 2u * ITERATIONS; ++i) {
      (void)gk_fw_device_poll(&g_dev, (uint64_t)i * 10000u);
    }
    report("whole compact frame at 50 Hz, 18 units: 2 sweeps + 36 QEKF updates + encode + queue",
           t0, gk_fw_now_us());
    if (g_dev.stats.frames_sent != 150u + ITERATIONS) {
      gk_fw_semihost_write("bench: the compact frames were not all sent\n");
      gk_fw_semihost_exit(1);
    }
    /* The same with every unit's calibration record applied. */
    for (i = 0; i < GK_FW_UNIT_COUNT; ++i) bench_calibrate(&g_dev.compact, (uint8_t)i);
    for (i = 0; i < 300u; ++i) (void)gk_fw_device_poll(&g_dev, (uint64_t)(i + 2300u) * 10000u);
    t0 = gk_fw_now_us();
    for (i = 300u; i < 300u + 2u * ITERATIONS; ++i) {
      (void)gk_fw_device_poll(&g_dev, (uint64_t)(i + 2300u) * 10000u);
    }
    report("whole compact frame at 50 Hz, 18 units calibrated", t0, gk_fw_now_us());

    memset(&sweep, 0, sizeof sweep);
    gk_fw_units_sweep(&g_dev.units, &sweep);
    gk_fw_compact_frame(&g_dev.compact, &cframe);
    t0 = gk_fw_now_us();
    for (i = 0; i < ITERATIONS; ++i) {
      cframe.seq = i;
      (void)gk_proto_encode_compact_samples(out, sizeof out, &n, &cframe);
    }
    report("encode COMPACT_SAMPLES frame (CRC-32C + COBS, 185 B)", t0, gk_fw_now_us());
    g_burst = g_moving_burst;
  }

  /* The register model's cost, for reading the QEMU image's figures (not on the board). */
  gk_fw_sim_bus_init(&g_sim, &model_bus);
  gk_fw_device_init(&g_dev, &id, &link, &model_bus, &flash);
  t0 = gk_fw_now_us();
  for (i = 0; i < ITERATIONS; ++i) gk_fw_units_sweep(&g_dev.units, &frame);
  report("sweep of 18 units through the register model (QEMU image only)", t0, gk_fw_now_us());
  gk_fw_semihost_exit(g_sink == 0xFFFFFFFFu ? 1u : 0u);
}
