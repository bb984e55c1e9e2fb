/* SPDX-License-Identifier: Apache-2.0 */
#include "app/device.h"

#include <string.h>

#include "protocol/gk_sensor_units.h"

/* A missing unit is probed about once a second. */
static uint32_t retry_every_sweeps(uint16_t rate_hz) { return rate_hz > 0 ? rate_hz : 1u; }

uint8_t gk_fw_divider_for_rate(uint16_t rate_hz) {
  uint32_t div;
  if (rate_hz == 0 || rate_hz >= 1000u) return 0;
  div = 1000u / rate_hz; /* 1 kHz / (1 + (div - 1)) >= rate_hz */
  div = div > 0 ? div - 1u : 0u;
  return (uint8_t)(div > 255u ? 255u : div);
}

static void send_packet(gk_fw_device *dev, const gk_proto_packet *p) {
  size_t n = 0;
  if (gk_proto_encode(dev->tx, sizeof dev->tx, &n, p) != GK_PROTO_OK) return;
  if (dev->link.tx_space(dev->link.ctx) < n) {
    ++dev->stats.replies_dropped;
    return;
  }
  dev->link.write(dev->link.ctx, dev->tx, n);
}

void gk_fw_device_info(const gk_fw_device *dev, uint16_t token, gk_proto_device_info *info) {
  uint8_t i;
  const gk_fw_mpu_config *c = &dev->units.config;
  memset(info, 0, sizeof *info);
  info->protocol_major = GK_PROTO_VERSION_MAJOR;
  info->protocol_minor = GK_PROTO_VERSION_MINOR;
  info->token = token;
  info->firmware_major = GK_FW_VERSION_MAJOR;
  info->firmware_minor = GK_FW_VERSION_MINOR;
  info->firmware_patch = GK_FW_VERSION_PATCH;
  info->hardware_id = dev->identity.hardware_id;
  if (dev->identity.serial != NULL) {
    size_t n = strlen(dev->identity.serial);
    memcpy(info->serial, dev->identity.serial, n > GK_PROTO_SERIAL_MAX ? GK_PROTO_SERIAL_MAX : n);
  }
  info->side = dev->identity.side;
  info->mode = dev->mode;
  info->flags = (uint8_t)((dev->streaming ? GK_PROTO_INFO_STREAMING : 0u) |
                          (dev->calib.active >= 0 && dev->calib.length > 0 /* 0: cleared */
                               ? GK_PROTO_INFO_CALIB_STORED
                               : 0u));
  info->unit_count = GK_FW_UNIT_COUNT;
  info->sample_rate_hz = dev->rate_hz;
  info->max_sample_rate_hz = dev->config.max_rate_hz;
  /* The scales and ranges of protocol/gk_sensor_units.h (1e-9 deg/s, g and uT per count). */
  info->gyro_range_dps = gk_su_gyro_range_dps(c->gyro_fs_sel);
  info->accel_range_g = gk_su_accel_range_g(c->accel_fs_sel);
  info->mag_range_uT = GK_SU_MAG_RANGE_UT;
  info->gyro_scale_ndps_per_lsb = gk_su_gyro_ndps_per_lsb(c->gyro_fs_sel);
  info->accel_scale_ng_per_lsb = gk_su_accel_ng_per_lsb(c->accel_fs_sel);
  info->mag_scale_nuT_per_lsb = GK_SU_MAG_NUT_PER_LSB;
  info->calib_capacity_bytes = dev->calib.capacity;
  for (i = 0; i < GK_FW_UNIT_COUNT; ++i) info->units[i] = gk_fw_unit_topology(i);
  /* Protocol 1.2: why the stored blob was refused (the shared reader's status, unit, sensor and
   * offset), and per unit the AK8963's fuse-ROM ASA and how its calibration record is used. */
  {
    const gk_calib_blob_problem *bp = &dev->compact.blob_problem;
    if (bp->status != GK_CALIB_BLOB_OK) {
      info->calib_problem.status = (uint8_t)bp->status;
      info->calib_problem.unit = bp->unit >= 0 && bp->unit < (int8_t)GK_PROTO_SEGMENT_COUNT
                                     ? (uint8_t)bp->unit
                                     : (uint8_t)GK_PROTO_CALIB_PROBLEM_NO_UNIT;
      info->calib_problem.sensor = (uint8_t)bp->sensor;
      info->calib_problem.offset = bp->offset;
    } else {
      info->calib_problem.unit = (uint8_t)GK_PROTO_CALIB_PROBLEM_NO_UNIT;
    }
  }
  for (i = 0; i < GK_FW_UNIT_COUNT; ++i) {
    const gk_fw_mpu9250 *m = &dev->units.unit[i];
    gk_proto_unit_state *st = &info->unit_state[i];
    if (m->mag_present) {
      memcpy(st->mag_asa, m->asa, sizeof st->mag_asa);
      st->flags = GK_PROTO_UNIT_STATE_ASA_VALID;
    }
    /* gk_fw_compact_calib and gk_proto_unit_calib share their numbers (static_assert in
     * compact.cpp). */
    st->calib = dev->compact.unit[i].calib;
  }
}

static void send_info(gk_fw_device *dev, uint16_t token) {
  gk_proto_packet p;
  memset(&p, 0, sizeof p);
  p.type = GK_PROTO_PKT_DEVICE_INFO;
  gk_fw_device_info(dev, token, &p.body.device_info);
  send_packet(dev, &p);
}

/* The stored blob's unit records into compact mode, at boot and after every COMMIT (the newest
 * valid slot is the store's active one). The staging buffer holds the blob meanwhile: unused at
 * boot, and after a COMMIT it holds exactly the bytes written. A slot that cannot be read
 * counts as no blob. */
static void apply_calibration(gk_fw_device *dev, int from_flash) {
  uint32_t len = dev->calib.active >= 0 ? dev->calib.length : 0u;
  if (from_flash && len > 0 &&
      gk_fw_calib_store_read(&dev->calib, 0, dev->staging, len) != GK_FW_CALIB_OK) {
    len = 0;
  }
  (void)gk_fw_compact_set_calibration(&dev->compact, dev->staging, len, dev->identity.serial,
                                      dev->identity.side);
}

gk_fw_device_config gk_fw_device_default_config(void) {
  gk_fw_device_config c;
  c.min_rate_hz = GK_FW_MIN_RATE_HZ;
  c.max_rate_hz = GK_FW_MAX_RATE_HZ;
  c.boot_rate_hz = GK_FW_DEFAULT_RATE_HZ;
  c.boot_mode = GK_PROTO_MODE_RAW;
  c.has_bootloader = 1;
  c.gyro_fs_sel = gk_fw_mpu_default_config().gyro_fs_sel;
  c.accel_fs_sel = gk_fw_mpu_default_config().accel_fs_sel;
  c.show_cue = NULL;
  c.show_cue_ctx = NULL;
  return c;
}

void gk_fw_device_init(gk_fw_device *dev, const gk_fw_identity *identity, const gk_fw_link *link,
                       const gk_fw_spi_bus *bus, const gk_fw_flash *flash) {
  const gk_fw_device_config config = gk_fw_device_default_config();
  gk_fw_device_init_config(dev, identity, link, bus, flash, &config);
}

void gk_fw_device_init_config(gk_fw_device *dev, const gk_fw_identity *identity,
                              const gk_fw_link *link, const gk_fw_spi_bus *bus,
                              const gk_fw_flash *flash, const gk_fw_device_config *device_config) {
  gk_fw_mpu_config config = gk_fw_mpu_default_config();
  memset(dev, 0, sizeof *dev);
  dev->link = *link;
  dev->identity = *identity;
  dev->config = *device_config;
  dev->rate_hz = device_config->boot_rate_hz;
  dev->mode = device_config->boot_mode == GK_PROTO_MODE_COMPACT ? (uint8_t)GK_PROTO_MODE_COMPACT
                                                                : (uint8_t)GK_PROTO_MODE_RAW;
  config.gyro_fs_sel = device_config->gyro_fs_sel;
  config.accel_fs_sel = device_config->accel_fs_sel;
  config.smplrt_div = gk_fw_divider_for_rate(gk_fw_device_sweep_rate_hz(dev));
  (void)gk_fw_units_init(&dev->units, bus, &config);
  gk_fw_compact_init(&dev->compact, &dev->units.config);
  gk_fw_calib_store_open(&dev->calib, flash);
  apply_calibration(dev, 1);
  send_info(dev, 0);
}

/* ---- replies ---------------------------------------------------------------------------- */

static void ack(gk_fw_device *dev, uint16_t token, uint8_t command) {
  gk_proto_packet p;
  memset(&p, 0, sizeof p);
  p.type = GK_PROTO_PKT_ACK;
  p.body.ack.token = token;
  p.body.ack.command = command;
  send_packet(dev, &p);
}

static void nack(gk_fw_device *dev, uint16_t token, uint8_t command, gk_proto_nack_reason why) {
  gk_proto_packet p;
  memset(&p, 0, sizeof p);
  p.type = GK_PROTO_PKT_NACK;
  p.body.nack.token = token;
  p.body.nack.command = command;
  p.body.nack.reason = (uint8_t)why;
  ++dev->stats.nacks;
  send_packet(dev, &p);
}

/* ---- commands --------------------------------------------------------------------------- */

uint16_t gk_fw_device_sweep_rate_hz(const gk_fw_device *dev) {
  return dev->mode == GK_PROTO_MODE_COMPACT ? gk_fw_compact_sweep_rate_hz(dev->rate_hz)
                                            : dev->rate_hz;
}

static void start_schedule(gk_fw_device *dev, uint64_t now_us) {
  dev->stream_start_us = now_us;
  dev->sweep_index = 0;
}

/* The MPU9250's internal rate follows the sweep rate (above it, so every sweep is fresh). */
static void apply_sweep_rate(gk_fw_device *dev) {
  gk_fw_units_set_divider(&dev->units, gk_fw_divider_for_rate(gk_fw_device_sweep_rate_hz(dev)));
}

void gk_fw_device_start(gk_fw_device *dev, uint64_t now_us) {
  if (dev->streaming) return;
  dev->streaming = 1;
  start_schedule(dev, now_us);
  /* The units moved while nothing was fused: the filters start over from the first sweep
   * (tilt from the accelerometer, heading from the field; QEKF initialisation). */
  gk_fw_compact_reset(&dev->compact);
  dev->have_last_sweep = 0;
}

static void cmd_read_calib(gk_fw_device *dev, const gk_proto_cmd_read_calib *c) {
  gk_proto_packet p;
  uint32_t avail;
  if (c->length == 0 || c->length > GK_PROTO_CALIB_CHUNK_MAX) {
    nack(dev, c->token, GK_PROTO_PKT_CMD_READ_CALIB, GK_PROTO_NACK_MALFORMED);
    return;
  }
  if ((uint64_t)c->offset + c->length > dev->calib.capacity) {
    nack(dev, c->token, GK_PROTO_PKT_CMD_READ_CALIB, GK_PROTO_NACK_OUT_OF_RANGE);
    return;
  }
  memset(&p, 0, sizeof p);
  p.type = GK_PROTO_PKT_CALIB_DATA;
  p.body.calib_data.token = c->token;
  p.body.calib_data.offset = c->offset;
  p.body.calib_data.total_length = dev->calib.length;
  avail = c->offset >= dev->calib.length ? 0u : dev->calib.length - c->offset;
  p.body.calib_data.length = (uint16_t)(avail < c->length ? avail : c->length);
  if (p.body.calib_data.length > 0 &&
      gk_fw_calib_store_read(&dev->calib, c->offset, p.body.calib_data.data,
                             p.body.calib_data.length) != GK_FW_CALIB_OK) {
    nack(dev, c->token, GK_PROTO_PKT_CMD_READ_CALIB, GK_PROTO_NACK_STORAGE_ERROR);
    return;
  }
  send_packet(dev, &p);
}

static void cmd_write_calib(gk_fw_device *dev, const gk_proto_cmd_write_calib *c) {
  const uint8_t type = GK_PROTO_PKT_CMD_WRITE_CALIB;
  gk_fw_calib_result r;
  if (c->total_length > dev->calib.capacity ||
      (uint64_t)c->offset + c->length > dev->calib.capacity) {
    nack(dev, c->token, type, GK_PROTO_NACK_OUT_OF_RANGE);
    return;
  }
  if ((uint64_t)c->offset + c->length > c->total_length) {
    nack(dev, c->token, type, GK_PROTO_NACK_BAD_ARGUMENT); /* chunk past its own blob */
    return;
  }
  if (c->offset == 0) {
    dev->staging_total = c->total_length; /* a new blob starts */
    dev->staging_filled = 0;
  } else if (c->total_length != dev->staging_total || c->offset > dev->staging_filled) {
    /* A chunk of another blob, or a hole before it: refuse rather than commit garbage. */
    nack(dev, c->token, type, GK_PROTO_NACK_BAD_ARGUMENT);
    return;
  }
  memcpy(dev->staging + c->offset, c->data, c->length);
  if (c->offset + c->length > dev->staging_filled) dev->staging_filled = c->offset + c->length;
  if ((c->flags & GK_PROTO_CALIB_COMMIT) == 0) {
    ack(dev, c->token, type);
    return;
  }
  if (dev->staging_filled != dev->staging_total) {
    nack(dev, c->token, type, GK_PROTO_NACK_CALIB_INVALID); /* not every byte arrived */
    return;
  }
  r = gk_fw_calib_store_write(&dev->calib, dev->staging, dev->staging_total);
  if (r != GK_FW_CALIB_OK) {
    nack(dev, c->token, type, GK_PROTO_NACK_STORAGE_ERROR);
    return;
  }
  apply_calibration(dev, 0); /* stored as opaque bytes; compact mode uses what it can read */
  ack(dev, c->token, type);
}

static void handle_command(gk_fw_device *dev, const gk_proto_packet *p, uint64_t rx_us,
                           uint64_t now_us) {
  const uint8_t type = (uint8_t)p->type;
  ++dev->stats.commands;
  switch (p->type) {
    case GK_PROTO_PKT_CMD_GET_INFO:
      send_info(dev, p->body.cmd.token);
      return;
    case GK_PROTO_PKT_CMD_START:
      gk_fw_device_start(dev, now_us);
      ack(dev, p->body.cmd.token, type);
      return;
    case GK_PROTO_PKT_CMD_STOP:
      dev->streaming = 0;
      ack(dev, p->body.cmd.token, type);
      return;
    case GK_PROTO_PKT_CMD_SET_RATE: {
      const uint16_t rate = p->body.set_rate.rate_hz;
      if (rate == dev->rate_hz) {
        ack(dev, p->body.set_rate.token, type); /* idempotent, even while streaming */
      } else if (dev->streaming) {
        nack(dev, p->body.set_rate.token, type, GK_PROTO_NACK_WRONG_STATE);
      } else if (rate < dev->config.min_rate_hz || rate > dev->config.max_rate_hz) {
        nack(dev, p->body.set_rate.token, type, GK_PROTO_NACK_BAD_ARGUMENT);
      } else {
        dev->rate_hz = rate;
        apply_sweep_rate(dev);
        ack(dev, p->body.set_rate.token, type);
      }
      return;
    }
    case GK_PROTO_PKT_CMD_SET_MODE: {
      /* docs/protocol.md "Commands and replies": the current mode is ACKed even while
       * streaming (idempotent); a change only while stopped; a mode that does not exist is a
       * bad argument in any state. */
      const uint8_t mode = p->body.set_mode.mode;
      if (mode != GK_PROTO_MODE_RAW && mode != GK_PROTO_MODE_COMPACT) {
        nack(dev, p->body.set_mode.token, type, GK_PROTO_NACK_BAD_ARGUMENT);
      } else if (mode == dev->mode) {
        ack(dev, p->body.set_mode.token, type);
      } else if (dev->streaming) {
        nack(dev, p->body.set_mode.token, type, GK_PROTO_NACK_WRONG_STATE);
      } else {
        dev->mode = mode;
        apply_sweep_rate(dev);
        ack(dev, p->body.set_mode.token, type);
      }
      return;
    }
    case GK_PROTO_PKT_CMD_TIME_SYNC: {
      gk_proto_packet r;
      memset(&r, 0, sizeof r);
      r.type = GK_PROTO_PKT_TIME_SYNC_REPLY;
      r.body.time_sync_reply.token = p->body.time_sync.token;
      r.body.time_sync_reply.host_t_ns = p->body.time_sync.host_t_ns;
      r.body.time_sync_reply.device_rx_t_us = rx_us;
      r.body.time_sync_reply.device_tx_t_us = now_us;
      send_packet(dev, &r);
      return;
    }
    case GK_PROTO_PKT_CMD_READ_CALIB:
      cmd_read_calib(dev, &p->body.read_calib);
      return;
    case GK_PROTO_PKT_CMD_WRITE_CALIB:
      cmd_write_calib(dev, &p->body.write_calib);
      return;
    case GK_PROTO_PKT_CMD_CALIB_CUE:
      if (p->body.calib_cue.cue > GK_PROTO_CUE_LAST) {
        nack(dev, p->body.calib_cue.token, type, GK_PROTO_NACK_BAD_ARGUMENT);
        return;
      }
      dev->calib_cue = p->body.calib_cue.cue;
      if (dev->config.show_cue != NULL) {
        dev->config.show_cue(dev->config.show_cue_ctx, dev->calib_cue, now_us);
      }
      ack(dev, p->body.calib_cue.token, type);
      return;
    case GK_PROTO_PKT_CMD_REBOOT_BOOTLOADER:
      if (p->body.reboot.magic != GK_PROTO_BOOTLOADER_MAGIC) {
        nack(dev, p->body.reboot.token, type, GK_PROTO_NACK_BAD_ARGUMENT);
        return;
      }
      if (!dev->config.has_bootloader) {
        nack(dev, p->body.reboot.token, type, GK_PROTO_NACK_UNSUPPORTED);
        return;
      }
      dev->streaming = 0;
      dev->reboot_requested = 1;
      ack(dev, p->body.reboot.token, type);
      return;
    default:
      --dev->stats.commands; /* device-to-host types are not commands: ignored */
      return;
  }
}

/* One received frame body (between delimiters, still COBS-encoded). */
static void handle_frame(gk_fw_device *dev, uint64_t rx_us, uint64_t now_us) {
  uint8_t *buf = dev->rx_buf;
  size_t n = 0;
  gk_proto_packet p;
  gk_proto_result r;
  uint8_t type;
  uint16_t token;
  if (gk_proto_cobs_decode(buf, sizeof dev->rx_buf, &n, buf, dev->rx_len) != GK_PROTO_OK ||
      n < GK_PROTO_PACKET_HEADER_BYTES + GK_PROTO_CRC_BYTES) {
    ++dev->stats.rx_bad_frames;
    return;
  }
  n -= GK_PROTO_CRC_BYTES;
  if (gk_proto_crc32c(0, buf, n) != ((uint32_t)buf[n] | ((uint32_t)buf[n + 1] << 8) |
                                     ((uint32_t)buf[n + 2] << 16) | ((uint32_t)buf[n + 3] << 24))) {
    ++dev->stats.rx_bad_frames; /* nothing in it can be trusted, not even the token: no reply */
    return;
  }
  type = buf[1];
  token = (uint16_t)(n >= 4 ? (buf[2] | (buf[3] << 8)) : 0);
  if (type < 0x80u) return; /* a device-to-host packet: not for us */
  r = gk_proto_parse(&p, buf, n);
  if (r == GK_PROTO_ERR_VERSION) {
    /* The frozen commands answer any version so a newer host can identify and update us
     * (docs/protocol.md "Versioning"); the rest are refused by token. */
    ++dev->stats.commands;
    if (type == GK_PROTO_PKT_CMD_GET_INFO && n >= 4) {
      send_info(dev, token);
    } else {
      nack(dev, token, type, GK_PROTO_NACK_UNSUPPORTED);
    }
    return;
  }
  if (r == GK_PROTO_ERR_UNKNOWN_TYPE) {
    ++dev->stats.commands;
    nack(dev, token, type, GK_PROTO_NACK_UNKNOWN_COMMAND);
    return;
  }
  if (r != GK_PROTO_OK) {
    ++dev->stats.commands; /* too short, or a field invalid (chunk length > 256) */
    nack(dev, token, type, GK_PROTO_NACK_MALFORMED);
    return;
  }
  handle_command(dev, &p, rx_us, now_us);
}

void gk_fw_device_rx(gk_fw_device *dev, const uint8_t *bytes, size_t len, uint64_t rx_us,
                     uint64_t now_us) {
  size_t i;
  for (i = 0; i < len; ++i) {
    const uint8_t b = bytes[i];
    if (b == 0) {
      if (dev->rx_overflow) {
        ++dev->stats.rx_bad_frames;
      } else if (dev->rx_len > 0) {
        handle_frame(dev, rx_us, now_us);
      }
      dev->rx_len = 0;
      dev->rx_overflow = 0;
      continue;
    }
    if (dev->rx_len >= GK_PROTO_COBS_MAX_ENCODED(GK_PROTO_MAX_PACKET_BYTES + GK_PROTO_CRC_BYTES)) {
      dev->rx_overflow = 1; /* longer than any frame: dropped whole at the next delimiter */
      continue;
    }
    dev->rx_buf[dev->rx_len++] = b;
  }
}

/* ---- sampler ------------------------------------------------------------------------------ */

static uint64_t due_us(const gk_fw_device *dev, uint64_t index) {
  /* Exact schedule for any rate: sweep k at start + k * 1e6 / rate, no drift from rounding. */
  return dev->stream_start_us + (index * 1000000u) / gk_fw_device_sweep_rate_hz(dev);
}

uint64_t gk_fw_device_next_sweep_us(const gk_fw_device *dev) {
  return dev->streaming ? due_us(dev, dev->sweep_index) : UINT64_MAX;
}

uint64_t gk_fw_device_next_frame_us(const gk_fw_device *dev) {
  uint64_t left = 1u;
  if (!dev->streaming) return UINT64_MAX;
  if (dev->mode == GK_PROTO_MODE_COMPACT) {
    const uint32_t per_frame = (uint32_t)gk_fw_device_sweep_rate_hz(dev) / dev->rate_hz;
    left = per_frame > dev->compact.sweeps_in_frame ? per_frame - dev->compact.sweeps_in_frame : 1u;
  }
  return due_us(dev, dev->sweep_index + left - 1u);
}

int gk_fw_device_frame_due(const gk_fw_device *dev, uint64_t now_us) {
  return dev->streaming && now_us >= due_us(dev, dev->sweep_index);
}

/* Queues the frame encoded in dev->tx (n bytes), or drops it and flags the next one. */
static void queue_frame(gk_fw_device *dev, gk_proto_result encoded, size_t n) {
  if (encoded == GK_PROTO_OK && dev->link.tx_space(dev->link.ctx) >= n) {
    dev->link.write(dev->link.ctx, dev->tx, n);
    dev->overrun_pending = 0;
    ++dev->stats.frames_sent;
  } else {
    dev->overrun_pending = 1;
    ++dev->stats.frames_dropped;
  }
}

/* Compact mode: the sweep into the filters; after sweep rate / frame rate sweeps, one frame
 * with the orientations of the last sweep and its time (the same t_us rule as raw frames). */
static void compact_sweep(gk_fw_device *dev, uint64_t now_us) {
  const uint16_t sweep_hz = gk_fw_device_sweep_rate_hz(dev);
  const uint32_t sweeps_per_frame = sweep_hz / dev->rate_hz;
  float dt_s = 1.0f / (float)sweep_hz; /* the first sweep of a stream: nominal period */
  size_t n = 0;
  gk_proto_result r;
  if (dev->have_last_sweep) dt_s = (float)(now_us - dev->last_sweep_us) * 1e-6f;
  dev->last_sweep_us = now_us;
  dev->have_last_sweep = 1;
  gk_fw_units_sweep(&dev->units, &dev->frame);
  gk_fw_compact_update(&dev->compact, &dev->units, &dev->frame, dt_s);
  if (dev->compact.sweeps_in_frame < sweeps_per_frame) return;
  dev->compact_frame.seq = dev->seq++;
  dev->compact_frame.t_us = now_us;
  dev->compact_frame.flags = dev->overrun_pending ? GK_PROTO_SAMPLE_DEVICE_OVERRUN : 0u;
  gk_fw_compact_frame(&dev->compact, &dev->compact_frame);
  r = gk_proto_encode_compact_samples(dev->tx, sizeof dev->tx, &n, &dev->compact_frame);
  queue_frame(dev, r, n);
}

int gk_fw_device_poll(gk_fw_device *dev, uint64_t now_us) {
  size_t n = 0;
  if (!gk_fw_device_frame_due(dev, now_us)) return 0;
  if (now_us >= due_us(dev, dev->sweep_index + 1u)) {
    start_schedule(dev, now_us); /* fell behind a whole period: no burst of late sweeps */
  }
  ++dev->sweep_index;
  if (dev->mode == GK_PROTO_MODE_COMPACT) {
    compact_sweep(dev, now_us);
  } else {
    gk_proto_result r;
    dev->frame.seq = dev->seq++;
    dev->frame.t_us = now_us;
    dev->frame.flags = dev->overrun_pending ? GK_PROTO_SAMPLE_DEVICE_OVERRUN : 0u;
    gk_fw_units_sweep(&dev->units, &dev->frame);
    r = gk_proto_encode_raw_samples(dev->tx, sizeof dev->tx, &n, &dev->frame);
    queue_frame(dev, r, n);
  }
  gk_fw_units_maintain(&dev->units, retry_every_sweeps(gk_fw_device_sweep_rate_hz(dev)));
  return 1;
}
