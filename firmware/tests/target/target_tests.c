/* SPDX-License-Identifier: Apache-2.0 */
/* On-target tests: run on the emulated STM32F405 (Cortex-M4F, hard float, the real compiler
 * output), report through semihosting, exit with the number of failed checks. Covers what the
 * host tests cannot: the cross-compiled protocol code (CRC tables, COBS, 64-bit fields on a
 * 32-bit core), the driver and device state machine built for ARM, and the SysTick clock. */
#include <math.h>
#include <string.h>

#include "app/device.h"
#include "port/host/ram_flash.h"
#include "port/qemu/semihost.h"
#include "port/sim/mpu9250_model.h"
#include "port/stm32f4/system.h"

static unsigned g_failures;
static unsigned g_checks;

/* Decimal text of @p v (no stdio: newlib's printf family pulls in malloc). */
static const char *dec(unsigned v) {
  static char buf[12];
  char *p = buf + sizeof buf - 1;
  *p = 0;
  do {
    *--p = (char)('0' + v % 10u);
    v /= 10u;
  } while (v != 0);
  return p;
}

static void fail(int line, const char *what) {
  gk_fw_semihost_write("FAIL target_tests.c:");
  gk_fw_semihost_write(dec((unsigned)line));
  gk_fw_semihost_write(": ");
  gk_fw_semihost_write(what);
  gk_fw_semihost_write("\n");
  ++g_failures;
}

#define CHECK(cond)                     \
  do {                                  \
    ++g_checks;                         \
    if (!(cond)) fail(__LINE__, #cond); \
  } while (0)

/* A link that collects bytes for the decoder. */
static uint8_t g_out[8192];
static size_t g_out_len;
static size_t cap_space(void *ctx) {
  (void)ctx;
  return sizeof g_out - g_out_len;
}
static void cap_write(void *ctx, const uint8_t *b, size_t n) {
  (void)ctx;
  memcpy(g_out + g_out_len, b, n);
  g_out_len += n;
}

static gk_proto_decoder g_dec;
static gk_proto_packet g_pkts[24];
static size_t g_npkts;
static void on_packet(const gk_proto_packet *p, void *payload) {
  (void)payload;
  if (g_npkts < sizeof g_pkts / sizeof g_pkts[0]) g_pkts[g_npkts++] = *p;
}
static void drain(void) {
  g_npkts = 0;
  (void)gk_proto_decoder_push(&g_dec, g_out, g_out_len, on_packet, NULL);
  g_out_len = 0;
}

static void send_cmd(gk_fw_device *dev, const gk_proto_packet *cmd, uint64_t now_us) {
  uint8_t frame[GK_PROTO_MAX_FRAME_BYTES];
  size_t n = 0;
  CHECK(gk_proto_encode(frame, sizeof frame, &n, cmd) == GK_PROTO_OK);
  gk_fw_device_rx(dev, frame, n, now_us, now_us);
}

static gk_fw_device g_dev;
static gk_fw_sim_bus g_sim;
static gk_fw_ram_flash g_flash_state;
static uint8_t g_flash_mem[2u * 8192u];

static void test_protocol_on_target(void) {
  CHECK(gk_proto_crc32c(0, "123456789", 9) == 0xE3069283u);
}

static void test_clock_advances(void) {
  const uint64_t t0 = gk_fw_now_us();
  uint64_t t1;
  gk_fw_delay_us(2000);
  t1 = gk_fw_now_us();
  CHECK(t1 >= t0 + 2000u);
}

static void test_device_stream(void) {
  gk_fw_link link = {cap_space, cap_write, NULL};
  gk_fw_spi_bus bus;
  gk_fw_flash flash;
  const gk_fw_identity id = {"GK-TARGET-TEST", 0x54455354u, GK_PROTO_SIDE_LEFT};
  gk_proto_packet cmd;
  uint32_t k;
  int i;
  gk_proto_decoder_init(&g_dec);
  gk_fw_sim_bus_init(&g_sim, &bus);
  gk_fw_ram_flash_init(&g_flash_state, g_flash_mem, 8192u, &flash);
  gk_fw_device_init(&g_dev, &id, &link, &bus, &flash);
  drain();
  CHECK(g_npkts == 1 && g_pkts[0].type == GK_PROTO_PKT_DEVICE_INFO);
  CHECK(g_pkts[0].body.device_info.token == 0 && g_pkts[0].body.device_info.unit_count == 18);
  CHECK(gk_fw_units_present(&g_dev.units) == 18);
  CHECK(strcmp(g_pkts[0].body.device_info.serial, "GK-TARGET-TEST") == 0);
  /* Protocol 1.2 on the target: the fuse-ROM ASA each unit's bring-up read over SPI and the
   * I2C master, no blob (empty flash), so no refusal and no record in use. */
  {
    const gk_proto_device_info *d = &g_pkts[0].body.device_info;
    CHECK(d->protocol_minor == GK_PROTO_VERSION_MINOR && gk_proto_device_info_has_unit_state(d));
    CHECK(d->calib_problem.status == 0 && d->calib_problem.unit == GK_PROTO_CALIB_PROBLEM_NO_UNIT);
    for (i = 0; i < 18; ++i) {
      const gk_fw_mpu_model *m = &g_sim.unit[i / 3][i % 3];
      CHECK(d->unit_state[i].flags == GK_PROTO_UNIT_STATE_ASA_VALID);
      CHECK(memcmp(d->unit_state[i].mag_asa, m->asa, 3) == 0);
      CHECK(d->unit_state[i].calib == GK_PROTO_UNIT_CALIB_NONE);
    }
  }

  memset(&cmd, 0, sizeof cmd);
  cmd.type = GK_PROTO_PKT_CMD_START;
  cmd.body.cmd.token = 7;
  send_cmd(&g_dev, &cmd, 1000);
  for (k = 0; k < 5; ++k) {
    gk_fw_sim_motion(&g_sim, k, g_dev.rate_hz);
    CHECK(gk_fw_device_poll(&g_dev, 1000u + k * 10000u) == 1);
  }
  drain();
  CHECK(g_npkts == 6 && g_pkts[0].type == GK_PROTO_PKT_ACK);
  for (i = 1; i < 6 && i < (int)g_npkts; ++i) {
    const gk_proto_raw_samples *r = &g_pkts[i].body.raw;
    int16_t a[3];
    int16_t g[3];
    int16_t b[3];
    CHECK(g_pkts[i].type == GK_PROTO_PKT_RAW_SAMPLES);
    CHECK(r->seq == (uint32_t)(i - 1));
    CHECK(r->t_us == 1000u + (uint64_t)(i - 1) * 10000u);
    gk_fw_sim_motion_counts(17, (uint32_t)(i - 1), 100, a, g, b);
    CHECK(r->units[17].gyro_lsb[2] == g[2] && r->units[17].mag_lsb[0] == b[0]);
    CHECK(r->units[17].status == 0);
  }
  CHECK(g_dec.stats.crc_errors == 0 && g_dec.stats.seq_gaps == 0);
}

/* Rotation angle of b^-1 a in degrees (w, x, y, z; q and -q the same rotation). */
static double angle_between_deg(const double a[4], const double b[4]) {
  const double w = b[0] * a[0] + b[1] * a[1] + b[2] * a[2] + b[3] * a[3];
  const double x = b[0] * a[1] - b[1] * a[0] - b[2] * a[3] + b[3] * a[2];
  const double y = b[0] * a[2] + b[1] * a[3] - b[2] * a[0] - b[3] * a[1];
  const double z = b[0] * a[3] - b[1] * a[2] + b[2] * a[1] - b[3] * a[0];
  return 2.0 * atan2(sqrt(x * x + y * y + z * z), fabs(w)) * 57.29577951308232;
}

/* Compact mode on the Cortex-M4F: the SDK's QEKF cross-compiled in single precision (hard
 * float), 50 Hz frames from 100 Hz sweeps, decoded, following the model's true orientation
 * within the host test's bound (firmware/tests/compact_mode_test.cpp: 0.5 deg). */
static void test_compact_stream(void) {
  gk_fw_link link = {cap_space, cap_write, NULL};
  gk_fw_spi_bus bus;
  gk_fw_flash flash;
  const gk_fw_identity id = {"GK-TARGET-TEST", 0x54455354u, GK_PROTO_SIDE_LEFT};
  gk_proto_packet cmd;
  double worst_deg = 0.0;
  uint32_t k;
  size_t i;
  gk_proto_decoder_init(&g_dec);
  gk_fw_sim_bus_init(&g_sim, &bus);
  gk_fw_ram_flash_init(&g_flash_state, g_flash_mem, 8192u, &flash);
  gk_fw_device_init(&g_dev, &id, &link, &bus, &flash);
  drain();
  memset(&cmd, 0, sizeof cmd);
  cmd.type = GK_PROTO_PKT_CMD_SET_RATE;
  cmd.body.set_rate.token = 1;
  cmd.body.set_rate.rate_hz = 50;
  send_cmd(&g_dev, &cmd, 500);
  cmd.type = GK_PROTO_PKT_CMD_SET_MODE;
  cmd.body.set_mode.token = 2;
  cmd.body.set_mode.mode = GK_PROTO_MODE_COMPACT;
  send_cmd(&g_dev, &cmd, 600);
  drain();
  CHECK(g_npkts == 2 && g_pkts[0].type == GK_PROTO_PKT_ACK && g_pkts[1].type == GK_PROTO_PKT_ACK);
  CHECK(gk_fw_device_sweep_rate_hz(&g_dev) == 100);
  memset(&cmd, 0, sizeof cmd);
  cmd.type = GK_PROTO_PKT_CMD_START;
  cmd.body.cmd.token = 3;
  send_cmd(&g_dev, &cmd, 1000);
  drain();
  CHECK(g_npkts == 1 && g_pkts[0].type == GK_PROTO_PKT_ACK);
  /* 40 sweeps (0.4 s): 20 frames. */
  for (k = 0; k < 40u; ++k) {
    gk_fw_sim_motion(&g_sim, k, gk_fw_device_sweep_rate_hz(&g_dev));
    CHECK(gk_fw_device_poll(&g_dev, 1000u + k * 10000u) == 1);
  }
  drain();
  CHECK(g_npkts == 20);
  for (i = 0; i < g_npkts; ++i) {
    const gk_proto_compact_samples *s = &g_pkts[i].body.compact;
    uint8_t u;
    CHECK(g_pkts[i].type == GK_PROTO_PKT_COMPACT_SAMPLES);
    CHECK(s->seq == (uint32_t)i && s->unit_count == 18);
    CHECK(s->t_us == 1000u + 10000u + 20000u * (uint64_t)i); /* its last sweep, 2i + 1 */
    for (u = 0; u < 18; ++u) {
      double q[4];
      double truth[4];
      int c;
      CHECK(s->units[u].status == GK_PROTO_UNIT_UNCALIBRATED); /* no blob in this flash */
      for (c = 0; c < 4; ++c) q[c] = gk_proto_q14_to_double(s->units[u].q_nav_from_imu_q14[c]);
      gk_fw_sim_motion_truth(u, (uint32_t)(2u * i + 1u), 100, truth);
      {
        const double err = angle_between_deg(q, truth);
        if (err > worst_deg) worst_deg = err;
      }
    }
  }
  CHECK(worst_deg < 0.5);
  CHECK(g_dec.stats.crc_errors == 0 && g_dec.stats.seq_gaps == 0);
  gk_fw_semihost_write("compact on target: worst error ");
  gk_fw_semihost_write(dec((unsigned)(worst_deg * 1000.0)));
  gk_fw_semihost_write(" mdeg over 20 frames x 18 units\n");
}

static void test_calib_store_on_target(void) {
  gk_fw_flash flash;
  gk_fw_calib_store s;
  uint8_t blob[300];
  uint8_t back[300];
  size_t i;
  gk_fw_ram_flash_init(&g_flash_state, g_flash_mem, 8192u, &flash);
  for (i = 0; i < sizeof blob; ++i) blob[i] = (uint8_t)(i * 7u + 1u);
  gk_fw_calib_store_open(&s, &flash);
  CHECK(s.active == -1);
  CHECK(gk_fw_calib_store_write(&s, blob, sizeof blob) == GK_FW_CALIB_OK);
  gk_fw_calib_store_open(&s, &flash);
  CHECK(s.active == 0 && s.length == sizeof blob);
  CHECK(gk_fw_calib_store_read(&s, 0, back, sizeof back) == GK_FW_CALIB_OK);
  CHECK(memcmp(blob, back, sizeof blob) == 0);
}

/* The shared C reader and writer of the calibration blob and the calibrated conversion,
 * compiled for the Cortex-M4F (double arithmetic in software when a blob is applied, float
 * per sweep): a blob with a 2 % accel gain and a bias is written, checked, refused when
 * damaged, and applied so that 1 g of counts reads C (1 g - b). */
static gk_calib_blob_unit g_units[GK_FW_UNIT_COUNT];
static uint8_t g_blob[GK_FW_CALIB_CAPACITY];
static void test_calibration_on_target(void) {
  const gk_calib_blob_identity id = {
      GK_PROTO_SIDE_LEFT, "GK-TARGET-TEST", 1797000000, "0.6.0", "0.1.0", 1u};
  const gk_calib_blob_unit *ptrs[GK_FW_UNIT_COUNT];
  gk_calib_blob_info info;
  gk_calib_blob_problem problem;
  gk_fw_mpu_config config = gk_fw_mpu_default_config();
  gk_proto_raw_unit still;
  const uint8_t asa[3] = {128, 128, 128};
  size_t n;
  unsigned i;
  unsigned k;
  for (i = 0; i < GK_FW_UNIT_COUNT; ++i) {
    gk_calib_blob_unit *u = &g_units[i];
    memset(u, 0, sizeof *u);
    u->gyro_range = 3;
    u->accel_range = 3;
    u->mag_asa[0] = u->mag_asa[1] = u->mag_asa[2] = 128;
    u->accepted = 1;
    for (k = 0; k < 9; ++k) {
      u->accel.correction[k] = k % 4u == 0 ? 1.02f : 0.0f;
      u->gyro.correction[k] = u->mag.correction[k] = k % 4u == 0 ? 1.0f : 0.0f;
    }
    u->accel.bias[2] = 0.5f;
    ptrs[i] = i == 7u ? NULL : u; /* unit 7: no record */
  }
  n = gk_calib_blob_write(g_blob, sizeof g_blob, &id, ptrs);
  CHECK(n > 0);
  CHECK(gk_calib_blob_check(g_blob, n, &info, &problem) == GK_CALIB_BLOB_OK);
  CHECK(info.unit_mask == (0x3FFFFu & ~(1u << 7)) && strcmp(info.serial, "GK-TARGET-TEST") == 0);
  g_blob[n - 1] ^= 1u;
  CHECK(gk_calib_blob_check(g_blob, n, &info, &problem) == GK_CALIB_BLOB_BAD_CRC);
  g_blob[n - 1] ^= 1u;
  gk_fw_compact_init(&g_dev.compact, &config);
  CHECK(gk_fw_compact_set_calibration(&g_dev.compact, g_blob, n, "GK-TARGET-TEST",
                                      GK_PROTO_SIDE_LEFT) == GK_CALIB_BLOB_OK);
  CHECK(g_dev.compact.unit[0].calib == GK_FW_COMPACT_CALIB_APPLIED);
  CHECK(g_dev.compact.unit[7].calib == GK_FW_COMPACT_CALIB_NONE);
  /* 2048 counts = 1 g at +-16 g: calibrated z = 1.02 (9.80665 - 0.5) m/s^2. */
  {
    const gk_fw_compact_affine *a = &g_dev.compact.unit[0].accel;
    const float z = a->gain[8] * 2048.0f - a->offset[2];
    CHECK(fabsf(z - 1.02f * (9.80665f - 0.5f)) < 1e-4f);
  }
  memset(&still, 0, sizeof still);
  still.accel_lsb[2] = 2048;
  still.mag_lsb[0] = 133;
  still.mag_lsb[2] = 267;
  for (i = 0; i < 20u; ++i) gk_fw_compact_update_unit(&g_dev.compact, 0, &still, asa, 0.01f);
  {
    float q[4];
    CHECK(gk_fw_compact_quaternion(&g_dev.compact, 0, q) == 1);
    CHECK(fabsf(fabsf(q[0]) - 1.0f) < 1e-3f);
  }
  CHECK(gk_fw_compact_set_calibration(&g_dev.compact, g_blob, n, "GK-OTHER", GK_PROTO_SIDE_LEFT) ==
        GK_CALIB_BLOB_OTHER_DEVICE);
  CHECK(g_dev.compact.unit[0].calib == GK_FW_COMPACT_CALIB_BLOB_REFUSED);
}

int main(void) {
  gk_fw_time_init();
  test_protocol_on_target();
  test_clock_advances();
  test_device_stream();
  test_compact_stream();
  test_calib_store_on_target();
  test_calibration_on_target();
  gk_fw_semihost_write("target tests: ");
  gk_fw_semihost_write(dec(g_checks));
  gk_fw_semihost_write(" checks, ");
  gk_fw_semihost_write(dec(g_failures));
  gk_fw_semihost_write(" failed\n");
  gk_fw_semihost_exit(g_failures);
}
