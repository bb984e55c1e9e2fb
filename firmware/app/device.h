/* SPDX-License-Identifier: Apache-2.0 */
/* The firmware's application: host commands in, DEVICE_INFO / replies / sample frames out,
 * a sampler at a configurable rate, the units and the calibration store. No register access:
 * the port passes the link, the SPI bus, the flash and the time in microseconds. */
#ifndef GK_FW_DEVICE_H
#define GK_FW_DEVICE_H

#include <stddef.h>
#include <stdint.h>

#include "app/calib_store.h"
#include "app/compact.h"
#include "app/gk_fw_hal.h"
#include "app/units.h"
#include "protocol/gk_protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

#define GK_FW_VERSION_MAJOR 0
#define GK_FW_VERSION_MINOR 1
#define GK_FW_VERSION_PATCH 0
/* A .gkfw image names the version it carries in a packed field (10/10/12 bits) and the host
 * compares it with the one this firmware reports in DEVICE_INFO (8/8/16 bits): only versions
 * both can hold, at most 255.255.4095, can be shipped as an image (docs/firmware-update.md). */
#if GK_FW_VERSION_MAJOR > 255 || GK_FW_VERSION_MINOR > 255 || GK_FW_VERSION_PATCH > 4095
#error "GK_FW_VERSION does not fit a .gkfw image: at most 255.255.4095"
#endif

/** Rates CMD_SET_RATE accepts, Hz. The top is what USB full-speed HID carries in raw mode
 *  (172 frames/s, docs/protocol.md "Bandwidth") rounded up to the sensor's useful range. */
#define GK_FW_MIN_RATE_HZ 1u
#define GK_FW_MAX_RATE_HZ 200u
#define GK_FW_DEFAULT_RATE_HZ 100u

/** Identity of this controller, from the port (option bytes / OTP on the board). */
typedef struct gk_fw_identity {
  const char *serial;   /**< Printable ASCII, at most 24 characters. */
  uint32_t hardware_id; /**< Board identity and revision. */
  uint8_t side;         /**< A gk_proto_side. */
} gk_fw_identity;

/** What a port sets about its device beyond the identity: the rates its link and sensors carry,
 *  the mode and rate it boots in, and whether a bootloader is there to reboot into. Every board
 *  takes gk_fw_device_default_config(); the SDK's simulator port (sdk/src/sim/sim_stream.cpp)
 *  sets its sensor model's range of rates, 50..1000 Hz, and has no bootloader. */
typedef struct gk_fw_device_config {
  uint16_t min_rate_hz;   /**< Lowest rate CMD_SET_RATE accepts. */
  uint16_t max_rate_hz;   /**< Highest (DEVICE_INFO max_sample_rate_hz). */
  uint16_t boot_rate_hz;  /**< Rate after init, within [min, max]. */
  uint8_t boot_mode;      /**< gk_proto_mode after init (boards: GK_PROTO_MODE_RAW). */
  uint8_t has_bootloader; /**< 0: CMD_REBOOT_BOOTLOADER is refused with NACK UNSUPPORTED. */
  uint8_t gyro_fs_sel;    /**< MPU9250 GYRO_FS_SEL 0..3 (+-250 .. +-2000 deg/s). */
  uint8_t accel_fs_sel;   /**< ACCEL_FS_SEL 0..3 (+-2 .. +-16 g). */
  /** Shows the calibration step the host cued (CMD_CALIB_CUE, a gk_proto_calib_cue) at
   *  @p now_us, on every cue, repeated or not: a board's LED or vibration motor, the
   *  simulator's wearer. NULL: the cue is only kept in gk_fw_device.calib_cue. */
  void (*show_cue)(void *ctx, uint8_t cue, uint64_t now_us);
  void *show_cue_ctx;
} gk_fw_device_config;

/** GK_FW_MIN/MAX/DEFAULT_RATE_HZ, raw mode, a bootloader, the ranges of
 *  gk_fw_mpu_default_config(), no cue display: what the boards run. */
gk_fw_device_config gk_fw_device_default_config(void);

/** Counters for diagnostics and tests; they only grow. */
typedef struct gk_fw_device_stats {
  uint32_t frames_sent;     /**< Sample frames queued on the link. */
  uint32_t frames_dropped;  /**< Sample frames built but not queued (link full). */
  uint32_t replies_dropped; /**< Replies that did not fit the link (the host retries). */
  uint32_t commands;        /**< Command frames answered. */
  uint32_t nacks;           /**< Of those, answered with a NACK. */
  uint32_t rx_bad_frames;   /**< Received frames dropped: COBS, CRC, oversize. */
} gk_fw_device_stats;

typedef struct gk_fw_device {
  gk_fw_link link;
  gk_fw_device_config config;
  gk_fw_identity identity;
  gk_fw_units units;
  gk_fw_calib_store calib;
  gk_fw_device_stats stats;
  uint8_t streaming;
  uint8_t overrun_pending;  /**< Set the DEVICE_OVERRUN flag on the next sample frame. */
  uint8_t reboot_requested; /**< The port reboots into the bootloader once the link drained. */
  uint8_t mode;             /**< A gk_proto_mode: RAW_SAMPLES or COMPACT_SAMPLES frames. */
  /** The calibration step the host says the user is at (CMD_CALIB_CUE, a gk_proto_calib_cue);
   *  a board with an LED or a vibration motor shows it, the application only keeps it. */
  uint8_t calib_cue;
  uint8_t have_last_sweep;  /**< last_sweep_us holds the previous sweep of this stream. */
  uint16_t rate_hz;         /**< Sample frame rate (DEVICE_INFO sample_rate_hz). */
  uint32_t seq;             /**< Next sample frame's sequence number. */
  uint64_t stream_start_us; /**< Time of sweep 0 of the current schedule. */
  uint64_t sweep_index;     /**< Sweeps of the current schedule taken so far (raw: = frames). */
  uint64_t last_sweep_us;   /**< Start of the previous sweep (compact: the filters' dt). */
  /* Receive side: bytes of the frame in progress (between delimiters). */
  uint8_t rx_buf[GK_PROTO_MAX_FRAME_BYTES];
  uint16_t rx_len;
  uint8_t rx_overflow;
  /* Calibration blob being received (CMD_WRITE_CALIB chunks). */
  uint8_t staging[GK_FW_CALIB_CAPACITY];
  uint32_t staging_total;     /**< total_length of the chunks so far. */
  uint32_t staging_filled;    /**< Bytes [0, staging_filled) received without a hole. */
  gk_proto_raw_samples frame; /**< Sample frame being built (kept off the stack); in compact
                                   mode the sweep the filters read. */
  gk_proto_compact_samples compact_frame; /**< Compact sample frame being built. */
  gk_fw_compact compact;                  /**< One QEKF per unit (compact mode). */
  uint8_t tx[GK_PROTO_MAX_FRAME_BYTES];
} gk_fw_device;

/** Brings the units up, builds the compact-mode filters, opens the calibration store, sends
 *  the unsolicited DEVICE_INFO (token 0). The device starts stopped, in raw mode, at
 *  GK_FW_DEFAULT_RATE_HZ. */
void gk_fw_device_init(gk_fw_device *dev, const gk_fw_identity *identity, const gk_fw_link *link,
                       const gk_fw_spi_bus *bus, const gk_fw_flash *flash);

/** gk_fw_device_init() with the port's @p config instead of gk_fw_device_default_config(). */
void gk_fw_device_init_config(gk_fw_device *dev, const gk_fw_identity *identity,
                              const gk_fw_link *link, const gk_fw_spi_bus *bus,
                              const gk_fw_flash *flash, const gk_fw_device_config *config);

/** Starts streaming at @p now_us as CMD_START does (no reply): a port that streams without
 *  waiting for the host (the simulator's autostart) calls it. No effect while streaming. */
void gk_fw_device_start(gk_fw_device *dev, uint64_t now_us);

/** Device time of the next sweep the schedule asks for (UINT64_MAX while stopped): a port
 *  that owns the clock (the simulator) advances it there and calls gk_fw_device_poll(). */
uint64_t gk_fw_device_next_sweep_us(const gk_fw_device *dev);

/** Device time of the sweep that completes the next sample frame (UINT64_MAX while stopped):
 *  the next sweep in raw mode, the frame's last one in compact mode, when the schedule is kept. */
uint64_t gk_fw_device_next_frame_us(const gk_fw_device *dev);

/** Bytes received from the host. @p rx_us is the device clock when the last byte (normally a
 *  frame's closing 0x00) arrived: TIME_SYNC's device_rx_t_us. @p now_us is the clock now: the
 *  replies' device_tx_t_us and the START schedule. Every complete command is answered before
 *  this returns. */
void gk_fw_device_rx(gk_fw_device *dev, const uint8_t *bytes, size_t len, uint64_t rx_us,
                     uint64_t now_us);

/** 1 when a sweep is due at @p now_us (streaming and the schedule says so), i.e. when the
 *  next gk_fw_device_poll() reads the units. In raw mode every sweep is a frame; in compact
 *  mode the sweeps run at gk_fw_device_sweep_rate_hz() and every (sweep rate / rate_hz)-th
 *  one ends with a COMPACT_SAMPLES frame. */
int gk_fw_device_frame_due(const gk_fw_device *dev, uint64_t now_us);

/** Sweeps per second of the current mode and rate: rate_hz in raw mode,
 *  gk_fw_compact_sweep_rate_hz(rate_hz) in compact mode (the filters' rate). */
uint16_t gk_fw_device_sweep_rate_hz(const gk_fw_device *dev);

/** Takes one sweep if one is due and sends its sample frame (raw mode), or feeds it to the
 *  filters and sends a compact frame when the frame's sweeps are complete (compact mode); call
 *  from the main loop. A frame that does not fit the link is dropped (its seq used,
 *  DEVICE_OVERRUN on the next one). When the loop fell behind by more than one sweep period,
 *  the schedule restarts at @p now_us instead of sweeping in a burst. Returns 1 when a sweep
 *  was taken. */
int gk_fw_device_poll(gk_fw_device *dev, uint64_t now_us);

/** Fills @p info with the current DEVICE_INFO (token as given). */
void gk_fw_device_info(const gk_fw_device *dev, uint16_t token, gk_proto_device_info *info);

/** The MPU9250 sample divider for a frame rate: internal rate = 1 kHz / (1 + div) closest to
 *  the frame rate from above, so that every frame sees a fresh sample. */
uint8_t gk_fw_divider_for_rate(uint16_t rate_hz);

#ifdef __cplusplus
}
#endif

#endif
