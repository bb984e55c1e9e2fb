// SPDX-License-Identifier: Apache-2.0
// SimGlove: the firmware's device logic (firmware/app/device.c and what it needs, linked from the
// firmware sources: gk_fw_core, firmware/cmake/gk_fw_core.cmake) on the simulator's port.
//
// The port (firmware/app/gk_fw_hal.h's interfaces, as firmware/port/{stm32f4,qemu} fill them):
// - SPI strings: the firmware's MPU9250/AK8963 register models (firmware/port/sim/
//   mpu9250_model.h). Before each sweep the port writes GloveSim's counts of that sweep into the
//   sample registers (and into the AK8963 only when GloveSim's magnetometer made a new
//   measurement: ST1.DRDY, ST2.HOFL as the chip sets them), so the firmware's burst read hands
//   GloveSim's counts and status bits through unchanged. Fuse-ROM ASA 128 (no adjustment): the
//   sensor model's counts are the field itself, 0.15 uT per count. Units of
//   SimConfig::missing_units_mask are unplugged (MISO idles low).
// - Flash: two RAM slots (firmware/port/host/ram_flash.h) holding the factory calibration, as
//   the production line leaves it.
// - Link: the caller's buffer (SimStream's pending bytes, gk_sim's frame buffer).
// - Clock: the simulator's device clock in microseconds. A sweep runs at the firmware's own
//   schedule (gk_fw_device_next_sweep_us), where GloveSim computes its counts and truth.
// - Cue display: the simulated wearer (SimConfig::wearer_follows_cues).
#include "sim/sim_stream.hpp"

#include "sim/factory_calibration.hpp"
#include "util/log.hpp"

#include <fmt/format.h>

#include <cstring>
#include <stdexcept>
#include <vector>

extern "C" {
#include "app/device.h"
#include "port/host/ram_flash.h"
#include "port/sim/mpu9250_model.h"
}

namespace gk::sim {

using skeleton::Side;

static_assert(kCalibCapacityBytes == GK_FW_CALIB_CAPACITY);
static_assert(kMaxFrameBytes >= GK_PROTO_MAX_FRAME_BYTES);

namespace {

// One sector of the STM32F405 would be 16 KB; 8 KB per slot holds the 4096-byte blob and the
// store's header (firmware/app/calib_store.h), as in the firmware's host tests.
constexpr std::uint32_t kFlashSlotBytes = 8192;
// The temperature register's content: not part of any sample frame.
constexpr std::int16_t kTempCounts = 3000;
// AK8963 fuse-ROM sensitivity adjustment of 128: H_adj = H ((ASA - 128) / 256 + 1) = H
// (datasheet 8.3.11); the sensor model's counts carry no per-unit adjustment.
constexpr std::uint8_t kNeutralAsa[3] = {128, 128, 128};

std::uint8_t gyro_fs_sel(std::uint16_t range_dps) {
  return range_dps <= 250 ? 0 : range_dps <= 500 ? 1 : range_dps <= 1000 ? 2 : 3;
}
std::uint8_t accel_fs_sel(std::uint16_t range_g) {
  return range_g <= 2 ? 0 : range_g <= 4 ? 1 : range_g <= 8 ? 2 : 3;
}

}  // namespace

struct SimGlove::Port {
  gk_fw_sim_bus models{};
  gk_fw_spi_bus bus{};
  std::vector<std::uint8_t> flash_mem;
  gk_fw_ram_flash flash_state{};
  gk_fw_flash flash{};
  std::string serial;
  gk_fw_device dev{};
  // Where the link writes now.
  std::span<std::uint8_t> out;
  std::size_t out_len = 0;
  GloveSim *sim = nullptr;
  bool wearer_follows_cues = true;
  std::vector<std::uint8_t> blob;  // calibration_blob()'s copy

  gk_fw_mpu_model &model(std::size_t unit) {
    return models.unit[unit / GK_FW_UNITS_PER_STRING][unit % GK_FW_UNITS_PER_STRING];
  }
  void capture(std::span<std::uint8_t> into) {
    out = into;
    out_len = 0;
  }
  static std::size_t tx_space(void *ctx) {
    const Port &p = *static_cast<const Port *>(ctx);
    return p.out.size() - p.out_len;
  }
  static void write(void *ctx, const std::uint8_t *bytes, std::size_t len) {
    Port &p = *static_cast<Port *>(ctx);
    std::memcpy(p.out.data() + p.out_len, bytes, len);
    p.out_len += len;
  }
  static void show_cue(void *ctx, std::uint8_t cue, std::uint64_t now_us) {
    Port &p = *static_cast<Port *>(ctx);
    // The simulated wearer does what the step asks from now on (a real glove shows it).
    if (p.wearer_follows_cues)
      p.sim->cue(static_cast<WearerTask>(cue), p.sim->true_time_at(now_us));
  }
};

SimGlove::SimGlove(const SimConfig &config, Side side)
    : sim_(config, side), port_(std::make_unique<Port>()) {
  Port &p = *port_;
  p.sim = &sim_;
  p.wearer_follows_cues = config.wearer_follows_cues;
  gk_fw_sim_bus_init(&p.models, &p.bus);
  for (std::size_t u = 0; u < GK_FW_UNIT_COUNT; ++u) {
    gk_fw_mpu_model_init(&p.model(u), kNeutralAsa);
    // The MPU9250 is off its SPI string: it drives nothing (firmware: UNIT_MISSING, zeros).
    if ((config.missing_units_mask >> u) & 1u) p.model(u).present = 0;
  }
  p.flash_mem.resize(2 * kFlashSlotBytes);
  gk_fw_ram_flash_init(&p.flash_state, p.flash_mem.data(), kFlashSlotBytes, &p.flash);
  if (config.factory_calibration) {
    const FactoryCalibration &f = factory_calibration(config, side, kCalibCapacityBytes);
    if (f.blob.empty()) {
      util::log_warning("sim {} glove: no factory calibration: {}", skeleton::side_name(side),
                        f.problem);
    } else {
      std::vector<std::uint8_t> blob = f.blob;
      if (const auto at = config.factory_blob_damage_offset; at && *at < blob.size()) {
        blob[*at] = static_cast<std::uint8_t>(~blob[*at]);  // damaged since the line
      }
      // The production line's write, through the firmware's own store.
      gk_fw_calib_store store{};
      gk_fw_calib_store_open(&store, &p.flash);
      if (gk_fw_calib_store_write(&store, blob.data(), static_cast<std::uint32_t>(blob.size())) !=
          GK_FW_CALIB_OK) {
        throw std::logic_error("sim: the factory calibration does not fit the glove's flash");
      }
    }
  }
  // The glove's identity as GloveSim names it (the factory calibration is made for it).
  const gk_proto_device_info named = sim_.device_info(0, GK_PROTO_MODE_RAW, 0);
  p.serial = named.serial;
  gk_fw_identity identity{};
  identity.serial = p.serial.c_str();
  identity.hardware_id = named.hardware_id;
  identity.side = named.side;
  gk_fw_device_config dc = gk_fw_device_default_config();
  // The sensor model's rates (GloveSim: 50..1000 Hz), not the USB full-speed board's 200 Hz.
  dc.min_rate_hz = kMinRateHz;
  dc.max_rate_hz = kMaxRateHz;
  dc.boot_rate_hz = config.rate_hz;
  dc.boot_mode = static_cast<std::uint8_t>(config.mode);
  dc.has_bootloader = 0;  // nothing to reboot into: CMD_REBOOT_BOOTLOADER is NACK UNSUPPORTED
  dc.gyro_fs_sel = gyro_fs_sel(config.imu.ranges.gyro_range_dps);
  dc.accel_fs_sel = accel_fs_sel(config.imu.ranges.accel_range_g);
  dc.show_cue = &Port::show_cue;
  dc.show_cue_ctx = &p;
  const gk_fw_link link{&Port::tx_space, &Port::write, &p};
  // The boot hello goes nowhere: the link is not up yet. SimStream and gk_sim send it when the
  // link opens (encode_device_info(0)).
  std::array<std::uint8_t, kMaxFrameBytes> boot{};
  p.capture(boot);
  gk_fw_device_init_config(&p.dev, &identity, &link, &p.bus, &p.flash, &dc);
  p.capture({});
  sync_sensor_rate();
  if (config.autostart) gk_fw_device_start(&p.dev, sim_.next_frame_device_us());
}

SimGlove::~SimGlove() = default;

bool SimGlove::streaming() const { return port_->dev.streaming != 0; }

gk_proto_mode SimGlove::mode() const { return static_cast<gk_proto_mode>(port_->dev.mode); }

std::uint16_t SimGlove::rate_hz() const { return port_->dev.rate_hz; }

std::uint64_t SimGlove::next_frame_device_us() const {
  return streaming() ? gk_fw_device_next_frame_us(&port_->dev) : sim_.next_frame_device_us();
}

void SimGlove::sync_sensor_rate() {
  // The sensors sample at the firmware's sweep rate (compact mode sweeps faster than it sends).
  const std::uint16_t sweep_hz = gk_fw_device_sweep_rate_hz(&port_->dev);
  if (sweep_hz != sim_.rate_hz()) sim_.set_rate_hz(sweep_hz);
}

std::size_t SimGlove::encode_device_info(std::uint16_t token, std::span<std::uint8_t> out) const {
  gk_proto_packet p{};
  p.type = GK_PROTO_PKT_DEVICE_INFO;
  gk_fw_device_info(&port_->dev, token, &p.body.device_info);
  std::size_t n = 0;
  const gk_proto_result r = gk_proto_encode(out.data(), out.size(), &n, &p);
  if (r != GK_PROTO_OK) {
    throw std::logic_error(fmt::format("sim: encoding DEVICE_INFO failed: {} (room {} bytes)",
                                       gk_proto_result_string(r), out.size()));
  }
  return n;
}

std::size_t SimGlove::encode_next_frame(SideFrame &frame, std::span<std::uint8_t> out) {
  Port &p = *port_;
  gk_fw_device &dev = p.dev;
  if (!dev.streaming) throw std::logic_error("sim: encode_next_frame on a glove not streaming");
  const std::uint32_t sent_before = dev.stats.frames_sent;
  const std::uint32_t dropped_before = dev.stats.frames_dropped;
  p.capture(out);
  // Raw mode: one sweep, one frame; compact mode: sweep rate / frame rate sweeps per frame.
  while (dev.stats.frames_sent == sent_before && dev.stats.frames_dropped == dropped_before) {
    const std::uint64_t t_us = gk_fw_device_next_sweep_us(&dev);
    sim_.set_next_frame_device_us(t_us);
    sim_.next_frame(frame);
    for (std::size_t u = 0; u < GK_FW_UNIT_COUNT; ++u) {
      gk_fw_mpu_model &m = p.model(u);
      if (!m.present) continue;
      const gk_proto_raw_unit &counts = frame.raw.units[u];
      gk_fw_mpu_model_set_imu(&m, counts.accel_lsb, kTempCounts, counts.gyro_lsb);
      if ((counts.status & GK_PROTO_UNIT_MAG_NOT_READY) == 0) {
        gk_fw_mpu_model_set_mag(&m, counts.mag_lsb,
                                (counts.status & GK_PROTO_UNIT_MAG_OVERFLOW) != 0);
      }
      gk_fw_mpu_model_tick(&m);  // the internal sample: slave 0 mirrors the AK8963
    }
    if (gk_fw_device_poll(&dev, t_us) != 1) {
      throw std::logic_error("sim: the firmware took no sweep at its own schedule");
    }
  }
  const std::size_t n = p.out_len;
  p.capture({});
  if (dev.stats.frames_dropped != dropped_before) {
    throw std::logic_error(fmt::format(
        "sim: a sample frame does not fit {} bytes (room: kMaxFrameBytes)", out.size()));
  }
  // What the firmware sent: its sweep's counts, its seq, time and flags.
  frame.raw.unit_count = dev.frame.unit_count;
  std::memcpy(frame.raw.units, dev.frame.units, sizeof frame.raw.units);
  if (dev.mode == GK_PROTO_MODE_COMPACT) {
    frame.raw.seq = dev.compact_frame.seq;
    frame.raw.t_us = dev.compact_frame.t_us;
    frame.raw.flags = dev.compact_frame.flags;
  } else {
    frame.raw.seq = dev.frame.seq;
    frame.raw.t_us = dev.frame.t_us;
    frame.raw.flags = dev.frame.flags;
  }
  return n;
}

std::size_t SimGlove::receive(std::span<const std::uint8_t> bytes, std::uint64_t device_now_us,
                              std::span<std::uint8_t> out) {
  Port &p = *port_;
  p.capture(out);
  // The reply leaves at the time the command arrived: the simulator spends no device time on it
  // (a board's turnaround is its own clock's, TIME_SYNC_REPLY device_tx_t_us).
  gk_fw_device_rx(&p.dev, bytes.data(), bytes.size(), device_now_us, device_now_us);
  const std::size_t n = p.out_len;
  p.capture({});
  sync_sensor_rate();
  return n;
}

std::span<const std::uint8_t> SimGlove::calibration_blob() {
  Port &p = *port_;
  const gk_fw_calib_store &store = p.dev.calib;
  p.blob.clear();
  if (store.active >= 0 && store.length > 0) {
    p.blob.resize(store.length);
    if (gk_fw_calib_store_read(&store, 0, p.blob.data(), store.length) != GK_FW_CALIB_OK) {
      p.blob.clear();
    }
  }
  return p.blob;
}

std::uint64_t SimGlove::commands() const { return port_->dev.stats.commands; }
std::uint64_t SimGlove::nacks() const { return port_->dev.stats.nacks; }
std::uint64_t SimGlove::rx_bad_frames() const { return port_->dev.stats.rx_bad_frames; }

}  // namespace gk::sim
