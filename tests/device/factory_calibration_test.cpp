// SPDX-License-Identifier: Apache-2.0
// The factory calibration (docs/sensor-calibration.md "Factory calibration") and the calibration
// cue (CMD_CALIB_CUE) through the engine, on the simulator with its default (realistic) sensor
// errors: a new glove opens with its factory calibration; the production line's run
// (GK_CALIBRATION_FLAG_FACTORY) on an empty glove writes a factory blob that the next load uses;
// the user's calibration supersedes it; a damaged factory blob is refused with a message and the
// glove opens nominal. And the simulated wearer follows the runs the engine cues.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "device/device.hpp"
#include "device/device_copy.hpp"
#include "sim/factory_calibration.hpp"
#include "sim/sim_stream.hpp"
#include "store/calibration_blob.hpp"
#include "store/test_records.hpp"
#include "util/error.hpp"

namespace gk::device {
namespace {

constexpr std::uint32_t kAllUnits = (1u << GK_UNITS_PER_SIDE) - 1u;

class FactoryCalibration : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(::setenv("GLOVEKIT_CONFIG_DIR", scratch_.path().c_str(), 1), 0);
  }
  static CalibrationInfo info_of(const Device &d, gk_side side) { return d.calibration_info(side); }
  // The next frame of @p side after @p n frames (the handoff of a calibration is taken then).
  static Frame frame_after(Device &d, gk_side side, std::uint64_t n) {
    Frame f;
    EXPECT_TRUE(d.link(side)->wait(n, 60'000'000'000, f).ok());
    return f;
  }
  // Runs the device's sensor run (flags as given) until every glove is done, then finishes it.
  static bool sensor_run(Device &d, gk_side side, const CalibrationOptions &options,
                         std::string &why) {
    d.calibration_start(CalibrationKind::sensors, options);
    std::uint64_t n = 0;
    for (;;) {
      const Frame f = frame_after(d, side, n);
      n = f.index;
      const CalibrationStatus st = d.calibration_status(side);
      if (st.done) break;
      if (n > 200 * 100) {  // 200 s of frames: the sweep takes 60
        why = "not done";
        d.calibration_cancel();
        return false;
      }
    }
    CalibrationReport report;
    try {
      const bool ok = d.calibration_finish(report);
      why = report.message;
      return ok;
    } catch (const util::Error &e) {
      why = e.what();
      return false;
    }
  }
  store::test::ScratchDir scratch_;
};

TEST_F(FactoryCalibration, ANewGloveOpensWithItsFactoryCalibration) {
  auto d = Device::open("sim://?realtime=0&side=right");
  const CalibrationInfo info = info_of(*d, GK_SIDE_RIGHT);
  EXPECT_EQ(info.source, CalibrationSource::device_factory);
  EXPECT_EQ(info.calibrated_units, kAllUnits);
  EXPECT_TRUE(info.device_copy);
  EXPECT_EQ(info.created_utc, sim::kFactoryCalibrationUtc);
  EXPECT_FALSE(info.has_pose);
  EXPECT_EQ(info.message, "");
  d->start();
  const Frame f = frame_after(*d, GK_SIDE_RIGHT, 2);
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    EXPECT_EQ(f.units[u].flags & GK_UNIT_FLAG_UNCALIBRATED, 0u) << u;
  }
  // Calibrated units: the accelerometer measures gravity's norm (the glove starts at rest in
  // the default motion's N-pose) within the fit's accuracy, where the nominal scales are off by
  // up to 8 % and the biases by up to 0.9 m/s^2.
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    EXPECT_NEAR(f.units[u].accel_m_s2.norm(), 9.81, 0.1) << u;
  }
}

TEST_F(FactoryCalibration, AGloveBeforeTheLineOpensNominal) {
  auto d = Device::open("sim://?realtime=0&side=right&factory=0");
  const CalibrationInfo info = info_of(*d, GK_SIDE_RIGHT);
  EXPECT_EQ(info.source, CalibrationSource::factory);
  EXPECT_EQ(info.calibrated_units, 0u);
  EXPECT_FALSE(info.device_copy);
}

TEST_F(FactoryCalibration, TheLineWritesAFactoryBlobThatTheNextLoadUses) {
  auto d = Device::open("sim://?realtime=0&side=right&factory=0");
  d->start();
  std::string why;
  ASSERT_TRUE(sensor_run(*d, GK_SIDE_RIGHT, {.factory = true}, why)) << why;
  CalibrationInfo info = info_of(*d, GK_SIDE_RIGHT);
  EXPECT_EQ(info.source, CalibrationSource::device_factory);
  EXPECT_EQ(info.calibrated_units, kAllUnits);
  EXPECT_FALSE(info.unsaved);
  EXPECT_TRUE(info.device_copy);
  // The flash only: nothing on this computer.
  EXPECT_TRUE(std::filesystem::is_empty(scratch_.path()));
  // The glove's blob is a factory calibration of this glove...
  std::vector<std::uint8_t> blob;
  ASSERT_TRUE(read_device_blob(*d->link(GK_SIDE_RIGHT), blob).ok());
  store::BlobError error;
  const auto record = store::decode_blob(blob, error);
  ASSERT_TRUE(record.has_value()) << error.message;
  EXPECT_TRUE(record->factory);
  EXPECT_EQ(record->serial, d->link(GK_SIDE_RIGHT)->info().serial);
  EXPECT_FALSE(record->pose.has_value());
  // ...which a load (what the next open does) applies as the factory calibration: here on
  // another empty glove of the same seed (the simulator's flash lives as long as its stream),
  // given the blob.
  auto next = Device::open("sim://?realtime=0&side=right&factory=0");
  ASSERT_TRUE(write_device_blob(*next->link(GK_SIDE_RIGHT), blob).ok());
  EXPECT_NO_THROW(next->calibration_load(std::nullopt));  // no host file: the glove's copy
  info = info_of(*next, GK_SIDE_RIGHT);
  EXPECT_EQ(info.source, CalibrationSource::device_factory);
  EXPECT_EQ(info.calibrated_units, kAllUnits);
  std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> made{}, loaded{};
  std::array<bool, GK_UNITS_PER_SIDE> made_mask{}, loaded_mask{};
  d->link(GK_SIDE_RIGHT)->active_calibration(made, made_mask);
  next->link(GK_SIDE_RIGHT)->active_calibration(loaded, loaded_mask);
  for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    ASSERT_TRUE(loaded_mask[u]) << u;
    // float32 in the blob
    EXPECT_LT((made[u].accel.correction - loaded[u].accel.correction).norm(), 1e-6) << u;
    EXPECT_LT((made[u].mag.bias - loaded[u].mag.bias).norm(), 1e-4) << u;
  }
}

TEST_F(FactoryCalibration, TheUsersCalibrationSupersedesIt) {
  {
    auto d = Device::open("sim://?realtime=0&side=right");
    ASSERT_EQ(info_of(*d, GK_SIDE_RIGHT).source, CalibrationSource::device_factory);
    d->start();
    std::string why;
    ASSERT_TRUE(sensor_run(*d, GK_SIDE_RIGHT, {}, why)) << why;  // the wizard's sensor step
    EXPECT_EQ(info_of(*d, GK_SIDE_RIGHT).source, CalibrationSource::session);
    d->stop();
    d->calibration_save(std::nullopt);
    EXPECT_EQ(info_of(*d, GK_SIDE_RIGHT).source, CalibrationSource::host_file);
  }
  // A new session on the same glove (its flash holds the factory calibration again: a new
  // simulator) uses the user's, the newer copy, and says so.
  auto d = Device::open("sim://?realtime=0&side=right");
  const CalibrationInfo info = info_of(*d, GK_SIDE_RIGHT);
  EXPECT_EQ(info.source, CalibrationSource::host_file);
  EXPECT_EQ(info.calibrated_units, kAllUnits);
  EXPECT_TRUE(info.device_copy);
  EXPECT_NE(info.created_utc, sim::kFactoryCalibrationUtc);
}

TEST_F(FactoryCalibration, ADamagedFactoryBlobIsRefusedAndTheGloveOpensNominal) {
  sim::SimConfig config;
  config.realtime = false;
  config.sides = sim::SideSelection::Right;
  config.factory_blob_damage_offset = 200;  // inside the first unit record: the CRC breaks
  std::vector<std::unique_ptr<transport::ByteStream>> streams;
  for (auto &s : sim::make_sim_streams(config)) streams.push_back(std::move(s));
  auto d = Device::from_streams(std::move(streams), {}, true);
  const CalibrationInfo info = info_of(*d, GK_SIDE_RIGHT);
  EXPECT_EQ(info.source, CalibrationSource::factory);
  EXPECT_EQ(info.calibrated_units, 0u);
  const std::string message = info.message;
  EXPECT_NE(message.find("CRC"), std::string::npos) << message;
  d->start();
  const Frame f = frame_after(*d, GK_SIDE_RIGHT, 2);
  EXPECT_NE(f.units[GK_SEGMENT_HAND].flags & GK_UNIT_FLAG_UNCALIBRATED, 0u);
}

TEST_F(FactoryCalibration, FactoryRunsAreForSensorRunsOfGlovesThatTakeCommands) {
  auto d = Device::open("sim://?realtime=0&side=right&factory=0");
  EXPECT_THROW(d->calibration_start(CalibrationKind::gyro_bias, {.factory = true}), util::Error);
  EXPECT_THROW(d->calibration_start(CalibrationKind::pose, {.factory = true}), util::Error);
}

// A glove of a firmware before protocol 1.3: the simulator behind a stream that answers
// CMD_CALIB_CUE itself with NACK UNKNOWN_COMMAND, as such a firmware does, and counts the cues.
class OldFirmware final : public transport::ByteStream {
 public:
  explicit OldFirmware(std::unique_ptr<sim::SimStream> inner) : inner_(std::move(inner)) {
    gk_proto_decoder_init(&decoder_);
  }
  transport::IoResult read(std::span<std::uint8_t> buffer,
                           std::chrono::nanoseconds timeout) override {
    {
      std::lock_guard lock(mutex_);
      if (!nacks_.empty()) {
        const std::size_t n = std::min(buffer.size(), nacks_.size());
        std::copy_n(nacks_.begin(), n, buffer.begin());
        nacks_.erase(nacks_.begin(), nacks_.begin() + static_cast<std::ptrdiff_t>(n));
        return {transport::IoStatus::Ok, n};
      }
    }
    return inner_->read(buffer, timeout);
  }
  transport::IoResult write(std::span<const std::uint8_t> bytes) override {
    // The engine writes one whole frame per call.
    const std::uint8_t *data = bytes.data();
    std::size_t len = bytes.size();
    gk_proto_packet packet{};
    bool cue = false;
    {
      std::lock_guard lock(mutex_);
      while (gk_proto_decoder_next(&decoder_, &data, &len, &packet)) {
        if (packet.type != GK_PROTO_PKT_CMD_CALIB_CUE) continue;
        cue = true;
        ++cues_;
        gk_proto_packet nack{};
        nack.type = GK_PROTO_PKT_NACK;
        nack.body.nack = {packet.body.calib_cue.token, GK_PROTO_PKT_CMD_CALIB_CUE,
                          GK_PROTO_NACK_UNKNOWN_COMMAND};
        std::uint8_t frame[GK_PROTO_MAX_FRAME_BYTES];
        std::size_t n = 0;
        EXPECT_EQ(gk_proto_encode(frame, sizeof frame, &n, &nack), GK_PROTO_OK);
        nacks_.insert(nacks_.end(), frame, frame + n);
      }
    }
    if (cue) return {transport::IoStatus::Ok, bytes.size()};
    return inner_->write(bytes);
  }
  void close() override { inner_->close(); }
  std::string describe() const override { return inner_->describe(); }
  bool device_paced() const override { return inner_->device_paced(); }
  int cues() const {
    std::lock_guard lock(mutex_);
    return cues_;
  }
  sim::SimStream &inner() { return *inner_; }

 private:
  std::unique_ptr<sim::SimStream> inner_;
  mutable std::mutex mutex_;
  gk_proto_decoder decoder_{};
  std::vector<std::uint8_t> nacks_;
  int cues_ = 0;
};

TEST_F(FactoryCalibration, AnOlderFirmwareThatNacksTheCueIsNotAskedAgain) {
  sim::SimConfig config;
  config.realtime = false;
  config.sides = sim::SideSelection::Right;
  auto sims = sim::make_sim_streams(config);
  auto old = std::make_unique<OldFirmware>(std::move(sims.front()));
  OldFirmware *glove = old.get();
  std::vector<std::unique_ptr<transport::ByteStream>> streams;
  streams.push_back(std::move(old));
  auto d = Device::from_streams(std::move(streams), {}, false);
  d->start();
  d->calibration_start(CalibrationKind::gyro_bias, {});
  std::uint64_t n = frame_after(*d, GK_SIDE_RIGHT, 0).index;
  n = frame_after(*d, GK_SIDE_RIGHT, n + 50).index;
  EXPECT_EQ(glove->cues(), 1);  // refused once...
  d->calibration_cancel();
  d->calibration_start(CalibrationKind::sensors, {});
  frame_after(*d, GK_SIDE_RIGHT, n + 50);
  EXPECT_EQ(glove->cues(), 1);  // ...and not sent again; the glove streams on
  EXPECT_EQ(glove->inner().wearer_task(), sim::WearerTask::FollowMotion);
  EXPECT_EQ(d->link(GK_SIDE_RIGHT)->link_state(), GK_LINK_STATE_STREAMING);
  d->calibration_cancel();
}

// The engine cues the glove at each step and the simulated wearer does it, whatever its motion.
TEST_F(FactoryCalibration, TheWearerFollowsTheCuesOfEveryRun) {
  sim::SimConfig config;
  config.realtime = false;
  config.sides = sim::SideSelection::Right;
  config.motion = sim::MotionKind::FingerWaves;
  auto sims = sim::make_sim_streams(config);
  sim::SimStream *glove = sims.front().get();
  std::vector<std::unique_ptr<transport::ByteStream>> streams;
  for (auto &s : sims) streams.push_back(std::move(s));
  auto d = Device::from_streams(std::move(streams), {}, false);
  d->start();
  const auto task_after_frames = [&](std::uint64_t frames) {
    const std::uint64_t n = frame_after(*d, GK_SIDE_RIGHT, 0).index;
    frame_after(*d, GK_SIDE_RIGHT, n + frames);
    return glove->wearer_task();
  };
  EXPECT_EQ(task_after_frames(5), sim::WearerTask::FollowMotion);
  d->calibration_start(CalibrationKind::gyro_bias, {});
  EXPECT_EQ(task_after_frames(5), sim::WearerTask::KeepStill);
  d->calibration_cancel();
  EXPECT_EQ(task_after_frames(5), sim::WearerTask::FollowMotion);
  d->calibration_start(CalibrationKind::sensors, {});
  EXPECT_EQ(task_after_frames(5), sim::WearerTask::SensorSweep);
  d->calibration_cancel();
  d->calibration_start(CalibrationKind::pose, {});
  EXPECT_EQ(task_after_frames(5), sim::WearerTask::NPose);
  d->calibration_cancel();
  EXPECT_EQ(task_after_frames(5), sim::WearerTask::FollowMotion);
}

}  // namespace
}  // namespace gk::device
