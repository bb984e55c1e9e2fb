// SPDX-License-Identifier: Apache-2.0
// Compact frames through the real engine (Device::from_streams) from the simulated glove's wire
// stream, with chosen COMPACT_SAMPLES frames rewritten on their way: frames of the wrong unit
// count and frames holding a quaternion that is no rotation are refused whole and counted
// (gk_stats::framing_errors), and every frame after them arrives; a quaternion just off unit
// norm (within the Q14 tolerance), a unit whose on-device filter has not converged and a missing
// unit are taken with the right flags. And a glove that refuses compact mode as unsupported.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "device/device.hpp"
#include "protocol/gk_protocol.h"
#include "protocol/gk_sensor_units.h"
#include "sim/sim_stream.hpp"
#include "util/error.hpp"

namespace {

constexpr std::uint32_t kFrames = 200;

/// Wraps a byte stream: every packet it sends is decoded, handed to @p edit (which may change
/// it) and encoded again; with nack_set_mode, CMD_SET_MODE never reaches the glove and is
/// answered NACK UNSUPPORTED here, as a firmware without the fusion core answers.
class RewritingStream final : public gk::transport::ByteStream {
 public:
  using Edit = std::function<void(gk_proto_packet &)>;
  RewritingStream(std::unique_ptr<gk::transport::ByteStream> inner, Edit edit,
                  bool nack_set_mode = false)
      : inner_(std::move(inner)), edit_(std::move(edit)), nack_set_mode_(nack_set_mode) {
    gk_proto_decoder_init(&from_glove_);
    gk_proto_decoder_init(&from_host_);
  }

  gk::transport::IoResult read(std::span<std::uint8_t> buffer,
                               std::chrono::nanoseconds timeout) override {
    {
      std::lock_guard lock(mutex_);
      if (!out_.empty()) return take_locked(buffer);
    }
    std::array<std::uint8_t, 4096> raw{};
    const gk::transport::IoResult r = inner_->read(raw, timeout);
    if (r.status != gk::transport::IoStatus::Ok) return r;
    const std::uint8_t *p = raw.data();
    std::size_t n = r.bytes;
    std::lock_guard lock(mutex_);
    while (gk_proto_decoder_next(&from_glove_, &p, &n, &packet_)) {
      edit_(packet_);
      append_locked(packet_);
    }
    if (out_.empty()) return {gk::transport::IoStatus::Timeout, 0};
    return take_locked(buffer);
  }

  gk::transport::IoResult write(std::span<const std::uint8_t> bytes) override {
    if (!nack_set_mode_) return inner_->write(bytes);
    // Commands are decoded to catch SET_MODE; the others go on as they came.
    const std::uint8_t *p = bytes.data();
    std::size_t n = bytes.size();
    gk_proto_packet command{};
    bool set_mode = false;
    while (gk_proto_decoder_next(&from_host_, &p, &n, &command)) {
      if (command.type != GK_PROTO_PKT_CMD_SET_MODE) continue;
      set_mode = true;
      gk_proto_packet nack{};
      nack.type = GK_PROTO_PKT_NACK;
      nack.body.nack.token = command.body.set_mode.token;
      nack.body.nack.command = GK_PROTO_PKT_CMD_SET_MODE;
      nack.body.nack.reason = GK_PROTO_NACK_UNSUPPORTED;
      std::lock_guard lock(mutex_);
      append_locked(nack);
    }
    if (set_mode) return {gk::transport::IoStatus::Ok, bytes.size()};
    return inner_->write(bytes);
  }

  void close() override { inner_->close(); }
  std::string describe() const override { return "rewritten " + inner_->describe(); }

 private:
  void append_locked(const gk_proto_packet &packet) {
    std::array<std::uint8_t, GK_PROTO_MAX_FRAME_BYTES> frame{};
    std::size_t len = 0;
    ASSERT_EQ(gk_proto_encode(frame.data(), frame.size(), &len, &packet), GK_PROTO_OK);
    out_.insert(out_.end(), frame.begin(), frame.begin() + static_cast<std::ptrdiff_t>(len));
  }
  gk::transport::IoResult take_locked(std::span<std::uint8_t> buffer) {
    const std::size_t n = std::min(buffer.size(), out_.size());
    std::copy_n(out_.begin(), n, buffer.begin());
    out_.erase(out_.begin(), out_.begin() + static_cast<std::ptrdiff_t>(n));
    return {gk::transport::IoStatus::Ok, n};
  }

  std::unique_ptr<gk::transport::ByteStream> inner_;
  Edit edit_;
  const bool nack_set_mode_;
  std::mutex mutex_;
  gk_proto_decoder from_glove_{};
  gk_proto_decoder from_host_{};
  gk_proto_packet packet_{};
  std::deque<std::uint8_t> out_;
};

std::unique_ptr<gk::transport::ByteStream> sim_stream(std::uint32_t frames) {
  gk::sim::SimConfig config = gk::sim::parse_sim_uri("sim://?side=right&realtime=0&seed=5&frames=" +
                                                     std::to_string(frames));
  config.autostart = false;
  config.factory_calibration = false;  // an empty flash: the nominal (uncalibrated) conversions
  return std::move(gk::sim::make_sim_streams(config).front());
}

struct Received {
  std::mutex mutex;
  std::map<std::uint32_t, gk::device::Frame> by_seq;
};

/// Streams the right glove of @p device into @p received until its finite stream has ended.
void stream_to_end(gk::device::Device &device, Received &received) {
  device.set_frame_listener([&received](const gk::device::Frame &f) {
    std::lock_guard lock(received.mutex);
    received.by_seq[f.sequence] = f;
  });
  device.start();
  const gk::device::Link *link = device.link(GK_SIDE_RIGHT);
  for (int i = 0; i < 3000 && link->link_state() != GK_LINK_STATE_ENDED; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(link->link_state(), GK_LINK_STATE_ENDED) << "the session did not end in 30 s";
  device.stop();
}

/// Streams @p stream in compact mode through the engine until it ends.
void run(std::unique_ptr<gk::transport::ByteStream> stream, Received &received,
         gk::device::LinkStats &stats) {
  std::vector<std::unique_ptr<gk::transport::ByteStream>> streams;
  streams.push_back(std::move(stream));
  auto device =
      gk::device::Device::from_streams(std::move(streams), {}, false, GK_PROTO_MODE_COMPACT);
  const gk::device::Link *link = device->link(GK_SIDE_RIGHT);
  ASSERT_NE(link, nullptr);
  EXPECT_TRUE(link->compact());
  stream_to_end(*device, received);
  stats = link->stats();
}

void scale_unit(gk_proto_compact_unit &u, double factor) {
  for (std::int16_t &c : u.q_nav_from_imu_q14) {
    c = gk_proto_q14_from_double(gk_proto_q14_to_double(c) * factor);
  }
}

TEST(CompactEngine, BadFramesAreRefusedAndCountedAndNothingAfterThemIsLost) {
  // Sequence numbers of the frames rewritten, by what is done to them.
  const std::set<std::uint32_t> fewer_units{20, 21, 90};  // 17 units, and 0 units
  const std::set<std::uint32_t> zero_quaternion{40};
  const std::set<std::uint32_t> scaled_quaternion{60, 150};  // norm 1.5 and 0.9
  constexpr std::uint32_t kSlightlyOff = 100;                // norm 1.005: accepted
  constexpr std::uint32_t kNotConverged = 110;               // ORIENTATION_INVALID, zeros
  constexpr std::uint32_t kMissing = 120;                    // UNIT_MISSING, zeros
  std::uint64_t compact_seen = 0;
  const auto edit = [&](gk_proto_packet &p) {
    if (p.type != GK_PROTO_PKT_COMPACT_SAMPLES) return;
    ++compact_seen;
    gk_proto_compact_samples &c = p.body.compact;
    if (fewer_units.count(c.seq) != 0) c.unit_count = c.seq == 90 ? 0 : 17;
    if (zero_quaternion.count(c.seq) != 0) {
      for (std::int16_t &q : c.units[5].q_nav_from_imu_q14) q = 0;
    }
    if (c.seq == 60) scale_unit(c.units[7], 1.5);
    if (c.seq == 150) scale_unit(c.units[17], 0.9);
    if (c.seq == kSlightlyOff) scale_unit(c.units[3], 1.005);
    if (c.seq == kNotConverged) {
      c.units[4].status |= GK_PROTO_UNIT_ORIENTATION_INVALID;
      for (std::int16_t &q : c.units[4].q_nav_from_imu_q14) q = 0;
    }
    if (c.seq == kMissing) {
      c.units[9].status |= GK_PROTO_UNIT_MISSING;
      for (std::int16_t &q : c.units[9].q_nav_from_imu_q14) q = 0;
    }
  };
  Received received;
  gk::device::LinkStats stats;
  run(std::make_unique<RewritingStream>(sim_stream(kFrames), edit), received, stats);
  ASSERT_EQ(compact_seen, kFrames) << "the glove did not send compact frames throughout";

  std::set<std::uint32_t> refused = fewer_units;
  refused.insert(zero_quaternion.begin(), zero_quaternion.end());
  refused.insert(scaled_quaternion.begin(), scaled_quaternion.end());
  std::lock_guard lock(received.mutex);
  EXPECT_EQ(stats.framing_errors, refused.size());
  EXPECT_EQ(stats.crc_errors, 0u);
  EXPECT_EQ(stats.frames_lost, 0u);  // refused, not lost: their sequence numbers arrived
  EXPECT_EQ(stats.gaps, 0u);
  EXPECT_EQ(stats.frames, kFrames - refused.size());
  for (std::uint32_t seq = 0; seq < kFrames; ++seq) {
    EXPECT_EQ(received.by_seq.count(seq), refused.count(seq) != 0 ? 0u : 1u) << "frame " << seq;
  }
  // Frame indices count the frames taken, without holes.
  std::uint64_t index = 0;
  for (const auto &[seq, f] : received.by_seq) EXPECT_EQ(f.index, ++index) << "frame " << seq;

  for (const auto &[seq, f] : received.by_seq) {
    for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      const gk::device::FrameUnit &s = f.units[u];
      EXPECT_NE(s.flags & GK_UNIT_FLAG_NO_SENSOR_DATA, 0u);
      EXPECT_EQ(s.accel_m_s2[2], 0.0);
      const bool not_converged = seq == kNotConverged && u == 4;
      const bool missing = seq == kMissing && u == 9;
      EXPECT_EQ((s.flags & GK_UNIT_FLAG_MISSING) != 0, missing) << seq << " " << u;
      EXPECT_EQ((s.flags & GK_UNIT_FLAG_ORIENTATION_VALID) != 0, !not_converged && !missing)
          << seq << " " << u;
      // Every orientation handed on is a unit quaternion (the slightly-off one renormalised).
      EXPECT_NEAR(s.q_world_from_imu.squaredNorm(), 1.0, 1e-12) << seq << " " << u;
    }
  }
}

TEST(CompactEngine, AGloveThatRefusesCompactModeIsNotOpenedAndTheErrorSaysWhy) {
  const auto keep = [](gk_proto_packet &) {};
  std::vector<std::unique_ptr<gk::transport::ByteStream>> streams;
  streams.push_back(std::make_unique<RewritingStream>(sim_stream(10), keep, true));
  try {
    gk::device::Device::from_streams(std::move(streams), {}, false, GK_PROTO_MODE_COMPACT);
    FAIL() << "a glove that refuses compact mode was opened";
  } catch (const gk::util::Error &e) {
    EXPECT_EQ(e.code(), gk::util::Errc::version_mismatch);
    const std::string what = e.what();
    EXPECT_NE(what.find("does not support compact mode"), std::string::npos) << what;
    EXPECT_NE(what.find("without mode=compact"), std::string::npos) << what;
  }
}

TEST(CompactEngine, RawModeAsksNothingAndDecodesRawFrames) {
  // The same glove without mode=compact: no SET_MODE (the glove boots raw), raw frames, samples.
  std::uint64_t raw_seen = 0;
  const auto count = [&](gk_proto_packet &p) {
    if (p.type == GK_PROTO_PKT_RAW_SAMPLES) ++raw_seen;
  };
  std::vector<std::unique_ptr<gk::transport::ByteStream>> streams;
  streams.push_back(std::make_unique<RewritingStream>(sim_stream(20), count, true));
  auto device = gk::device::Device::from_streams(std::move(streams), {}, false);
  EXPECT_FALSE(device->link(GK_SIDE_RIGHT)->compact());
  Received received;
  stream_to_end(*device, received);
  EXPECT_EQ(raw_seen, 20u);
  std::lock_guard lock(received.mutex);
  ASSERT_EQ(received.by_seq.size(), 20u);
  for (const auto &[seq, f] : received.by_seq) {
    EXPECT_EQ(f.units[0].flags & GK_UNIT_FLAG_NO_SENSOR_DATA, 0u);
    EXPECT_GT(std::abs(f.units[0].accel_m_s2[0]) + std::abs(f.units[0].accel_m_s2[1]) +
                  std::abs(f.units[0].accel_m_s2[2]),
              5.0);  // gravity is measured
  }
}

// Protocol 1.2 DEVICE_INFO (docs/protocol.md "Unit-state extension"): a unit's fuse-ROM ASA sets
// its uncalibrated mag scale (AK8963 datasheet 8.3.11, on the AK8963's axes before the axis
// map), and a refusal of the stored blob reaches CalibrationInfo::message.
struct RawRun {
  std::map<std::uint32_t, gk::device::Frame> frames;
  std::string calibration_message;
};

RawRun run_raw(const RewritingStream::Edit &edit, std::uint32_t frames) {
  std::vector<std::unique_ptr<gk::transport::ByteStream>> streams;
  streams.push_back(std::make_unique<RewritingStream>(sim_stream(frames), edit));
  auto device = gk::device::Device::from_streams(std::move(streams), {}, false);
  RawRun out;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() /
      ("gk_info_ext_" + std::to_string(::getpid()) + "_" + std::to_string(frames));
  std::filesystem::create_directories(dir);
  try {
    device->calibration_load(dir.string());  // no file here: NOT_FOUND, the message stays
  } catch (const gk::util::Error &) {
  }
  const gk::device::CalibrationInfo info = device->calibration_info(GK_SIDE_RIGHT);
  out.calibration_message = info.message;
  std::filesystem::remove_all(dir);
  Received received;
  stream_to_end(*device, received);
  std::lock_guard lock(received.mutex);
  out.frames = received.by_seq;
  return out;
}

TEST(DeviceInfoExtension, FuseRomAsaScalesTheUncalibratedMagnetometer) {
  const auto keep = [](gk_proto_packet &) {};
  // Unit 0: ASAX 192 (x 1.25), ASAY 64 (x 0.75), ASAZ 128 (x 1); unit 1 says its AK8963 did not
  // answer (no ASA: unadjusted); every other unit keeps what the simulator sends.
  const auto with_asa = [](gk_proto_packet &p) {
    if (p.type != GK_PROTO_PKT_DEVICE_INFO) return;
    gk_proto_device_info &d = p.body.device_info;
    ASSERT_TRUE(gk_proto_device_info_has_unit_state(&d));
    ASSERT_EQ(d.units[0].segment, 0);
    d.unit_state[0] = {{192, 64, 128}, GK_PROTO_UNIT_STATE_ASA_VALID, GK_PROTO_UNIT_CALIB_NONE};
    d.unit_state[1] = {{10, 10, 10}, 0, GK_PROTO_UNIT_CALIB_NONE};
  };
  // A protocol 1.1 glove: no extension, nothing adjusted.
  const auto old_minor = [](gk_proto_packet &p) {
    if (p.type != GK_PROTO_PKT_DEVICE_INFO) return;
    p.body.device_info.protocol_minor = 1;
    p.body.device_info.unit_state[0] = {{192, 64, 128}, GK_PROTO_UNIT_STATE_ASA_VALID, 0};
  };
  const RawRun plain = run_raw(keep, 20);
  const RawRun adjusted = run_raw(with_asa, 20);
  const RawRun old = run_raw(old_minor, 20);
  ASSERT_EQ(plain.frames.size(), 20u);
  ASSERT_EQ(adjusted.frames.size(), 20u);
  ASSERT_EQ(old.frames.size(), 20u);
  int compared = 0;
  for (const auto &[seq, f] : plain.frames) {
    const gk::device::Frame &a = adjusted.frames.at(seq);
    const gk::device::Frame &o = old.frames.at(seq);
    // imu_x = mag_y (ASAY), imu_y = mag_x (ASAX), imu_z = -mag_z (ASAZ).
    const double want[3] = {0.75, 1.25, 1.0};
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(a.units[0].mag_uT[k], want[k] * f.units[0].mag_uT[k],
                  1e-4 * (1.0 + std::abs(f.units[0].mag_uT[k])))
          << seq << " axis " << k;
      EXPECT_EQ(a.units[1].mag_uT[k], f.units[1].mag_uT[k]) << seq;
      EXPECT_EQ(a.units[5].mag_uT[k], f.units[5].mag_uT[k]) << seq;
      EXPECT_EQ(o.units[0].mag_uT[k], f.units[0].mag_uT[k]) << seq;
      EXPECT_EQ(a.units[0].accel_m_s2[k], f.units[0].accel_m_s2[k]) << seq;
    }
    EXPECT_NE(a.units[0].flags & GK_UNIT_FLAG_UNCALIBRATED, 0u);
    compared += std::abs(f.units[0].mag_uT[0]) + std::abs(f.units[0].mag_uT[1]) > 1.0;
  }
  EXPECT_GT(compared, 10);  // the field is measured, so the ratios mean something
  EXPECT_EQ(plain.calibration_message.find("firmware refuses"), std::string::npos);
}

TEST(DeviceInfoExtension, AFirmwareRefusalOfTheStoredBlobIsReported) {
  const auto refused = [](gk_proto_packet &p) {
    if (p.type != GK_PROTO_PKT_DEVICE_INFO) return;
    gk_proto_device_info &d = p.body.device_info;
    d.flags |= GK_PROTO_INFO_CALIB_STORED;
    d.calib_problem = {11, 4, 3, 812};  // GK_CALIB_BLOB_NOT_POSITIVE_DEFINITE, unit 4, mag
    for (std::uint8_t u = 0; u < d.unit_count; ++u) {
      d.unit_state[u].calib = GK_PROTO_UNIT_CALIB_BLOB_REFUSED;
    }
  };
  const RawRun r = run_raw(refused, 3);
  const std::string &m = r.calibration_message;
  EXPECT_NE(m.find("the glove's firmware refuses its stored calibration copy (status 11: a "
                   "correction matrix is singular or mirrors the axes"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find(", unit 4 mag, at byte 812)"), std::string::npos) << m;
  EXPECT_NE(m.find("UNCALIBRATED"), std::string::npos) << m;
}

// docs/security.md "Bytes from a glove": DEVICE_INFO is validated whole, with ranges the library
// knows. The engine converts by the range (the scales of gk_sensor_units.h), so a hello whose
// range is no MPU9250 full scale, whose scale is not its range's, or whose units share a segment
// was read wrong without a word (a gyro at +-300 deg/s as +-500, a scale ignored, one unit's
// samples overwriting another's); each is now refused at the hello with what is wrong.
std::string open_refusal(const RewritingStream::Edit &edit) {
  std::vector<std::unique_ptr<gk::transport::ByteStream>> streams;
  streams.push_back(std::make_unique<RewritingStream>(sim_stream(5), edit));
  try {
    auto device = gk::device::Device::from_streams(std::move(streams), {}, false);
  } catch (const gk::util::Error &e) {
    EXPECT_EQ(e.code(), gk::util::Errc::protocol) << e.what();
    return e.what();
  }
  return "opened";
}

TEST(DeviceInfoChecks, ASensorOrTopologyTheLibraryCannotReadIsRefusedAtTheHello) {
  const auto edit = [](std::function<void(gk_proto_device_info &)> change) {
    return [change](gk_proto_packet &p) {
      if (p.type == GK_PROTO_PKT_DEVICE_INFO) change(p.body.device_info);
    };
  };
  const struct {
    std::function<void(gk_proto_device_info &)> change;
    const char *says;
  } cases[] = {
      {[](gk_proto_device_info &d) { d.gyro_range_dps = 300; },
       "reports a gyro range of +-300 deg/s, not one of the MPU9250's (250, 500, 1000, 2000)"},
      {[](gk_proto_device_info &d) { d.accel_range_g = 0; },
       "reports an accelerometer range of +-0 g"},
      {[](gk_proto_device_info &d) { d.mag_range_uT = 4800; },
       "reports a magnetometer range of +-4800 uT, not the AK8963's 4912"},
      {[](gk_proto_device_info &d) { d.gyro_scale_ndps_per_lsb = 30487805; },
       "reports a gyro scale of 30487805 ndps per count at +-2000 deg/s, where the MPU9250's is "
       "60975610"},
      {[](gk_proto_device_info &d) { d.accel_scale_ng_per_lsb = 244141; },
       "reports an accelerometer scale of 244141 ng per count at +-16 g"},
      {[](gk_proto_device_info &d) { d.mag_scale_nuT_per_lsb = 600000000; },
       "reports a magnetometer scale of 600000000 nuT per count"},
      {[](gk_proto_device_info &d) { d.units[7].segment = 3; },
       "gives units 3 and 7 the same segment, thumb_metacarpal"},
  };
  for (const auto &c : cases) {
    const std::string what = open_refusal(edit(c.change));
    EXPECT_NE(what.find(c.says), std::string::npos) << what;
    EXPECT_NE(what.find("the glove is not used"), std::string::npos) << what;
  }
  // The simulator's own hello (the firmware's ranges and scales) opens, and so does a glove at
  // +-8 g with that range's scale.
  EXPECT_EQ(open_refusal([](gk_proto_packet &) {}), "opened");
  EXPECT_EQ(open_refusal(edit([](gk_proto_device_info &d) {
              d.accel_range_g = GK_SU_ACCEL_RANGE_G_FS2;
              d.accel_scale_ng_per_lsb = GK_SU_ACCEL_NG_PER_LSB_FS2;
            })),
            "opened");
}

}  // namespace
