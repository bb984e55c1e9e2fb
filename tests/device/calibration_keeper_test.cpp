// SPDX-License-Identifier: Apache-2.0
// The CalibrationKeeper on its own (device/calibration_keeper.hpp): a simulated glove's link and
// a store in a scratch directory, no Device: where the calibration came from, save to the file
// and the glove, load back, reset to factory, and the errors of each.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <functional>

#include "device/calibration_keeper.hpp"
#include "device/streams.hpp"
#include "error_code.hpp"
#include "quiet_owner.hpp"
#include "store/test_records.hpp"
#include "util/error.hpp"

namespace gk::device {
namespace {

class Keeper : public ::testing::Test {
 protected:
  void SetUp() override {
    // open() reads the default store: never the user's ~/.config.
    ASSERT_EQ(::setenv("GLOVEKIT_CONFIG_DIR", config_.path().c_str(), 1), 0);
    auto streams = open_streams("sim://?side=left&realtime=0&factory=0");
    ASSERT_EQ(streams.size(), 1u);
    links_.push_back(std::make_unique<Link>(owner_, poses_, 0, std::move(streams[0])));
    links_[0]->handshake();
    poses_.set_present(GK_SIDE_LEFT, true);
  }
  Link &link() { return *links_[0]; }
  CalibrationInfo info() const {
    CalibrationInfo out;
    keeper_.info(*links_[0], out);
    return out;
  }
  // A session's sensor calibration of unit 0 (what a finished run hands over), with a gyro bias
  // that tells it from the nominal one.
  void calibrate_unit_0() {
    std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> next{};
    std::array<bool, GK_UNITS_PER_SIDE> calibrated{};
    for (std::size_t u = 0; u < GK_UNITS_PER_SIDE; ++u) next[u] = link().nominal_calibration(u);
    next[0].gyro.bias = kBias_rad_s;
    calibrated[0] = true;
    link().replace_calibration(next, calibrated);
    CalibrationKeeper::StoredSide &st = keeper_.side(GK_SIDE_LEFT);
    st.source = CalibrationSource::session;
    st.created_utc = "2026-12-24T10:00:00Z";
    st.unsaved = true;
    keeper_.publish_sources();
  }
  inline static const Eigen::Vector3d kBias_rad_s{0.01, -0.02, 0.005};
  store::test::ScratchDir config_;
  store::test::ScratchDir elsewhere_;
  QuietOwner owner_;
  PoseTracker poses_;
  std::vector<std::unique_ptr<Link>> links_;
  CalibrationKeeper keeper_{links_, poses_};
};

TEST_F(Keeper, AGloveWithoutAStoredCalibrationIsFactory) {
  keeper_.open(store::CalibrationStore::from_environment(), true);
  const CalibrationInfo in = info();
  EXPECT_EQ(in.source, CalibrationSource::factory);
  EXPECT_EQ(in.calibrated_units, 0u);
  EXPECT_FALSE(in.unsaved);
  EXPECT_EQ(std::filesystem::path(in.path).parent_path(), config_.path());
}

TEST_F(Keeper, SavesToTheFileAndTheGloveAndLoadsItBack) {
  keeper_.open(store::CalibrationStore::from_environment(), true);
  calibrate_unit_0();
  EXPECT_EQ(info().source, CalibrationSource::session);
  EXPECT_TRUE(info().unsaved);
  keeper_.save(elsewhere_.path().string());
  CalibrationInfo in = info();
  EXPECT_EQ(in.source, CalibrationSource::host_file);
  EXPECT_FALSE(in.unsaved);
  EXPECT_TRUE(in.device_copy) << in.message;
  EXPECT_TRUE(std::filesystem::exists(in.path));
  EXPECT_EQ(std::filesystem::path(in.path).parent_path(), elsewhere_.path());

  // Back to nominal, then the saved one again: unit 0 calibrated with the saved scale.
  keeper_.reset(config_.path().string());
  EXPECT_EQ(info().calibrated_units, 0u);
  keeper_.load(elsewhere_.path().string());
  in = info();
  EXPECT_EQ(in.calibrated_units, 1u);
  std::array<calibration::UnitCalibration, GK_UNITS_PER_SIDE> active{};
  std::array<bool, GK_UNITS_PER_SIDE> calibrated{};
  link().active_calibration(active, calibrated);
  EXPECT_TRUE(calibrated[0]);
  EXPECT_LT((active[0].gyro.bias - kBias_rad_s).norm(), 1e-6);
}

TEST_F(Keeper, ResetForgetsTheFileAndTheGlovesCopy) {
  keeper_.open(store::CalibrationStore::from_environment(), true);
  calibrate_unit_0();
  keeper_.save(std::nullopt);
  const std::filesystem::path file = info().path;
  ASSERT_TRUE(std::filesystem::exists(file));
  keeper_.reset(std::nullopt);
  const CalibrationInfo in = info();
  EXPECT_EQ(in.source, CalibrationSource::factory);
  EXPECT_EQ(in.calibrated_units, 0u);
  EXPECT_FALSE(std::filesystem::exists(file));
  // Nothing left to load: neither the file nor the glove's copy.
  EXPECT_EQ(code_of([&] { keeper_.load(std::nullopt); }), util::Errc::not_found);
  EXPECT_EQ(info().calibrated_units, 0u);
}

TEST_F(Keeper, RefusesToSaveNothingAndAnEmptyDirectory) {
  keeper_.open(store::CalibrationStore::from_environment(), true);
  EXPECT_EQ(code_of([&] { keeper_.save(std::nullopt); }), util::Errc::bad_state);
  EXPECT_EQ(code_of([&] { keeper_.save(std::string()); }), util::Errc::invalid_argument);
  EXPECT_EQ(code_of([&] { keeper_.load(std::string()); }), util::Errc::invalid_argument);
  EXPECT_EQ(info().source, CalibrationSource::factory);
}

// The sources stamped on a stream thread's calibration record follow what the keeper publishes.
TEST_F(Keeper, StampsRecordsWithTheSourcesInForce) {
  keeper_.open(store::CalibrationStore::from_environment(), true);
  RecordedCalibration rc;
  rc.changed = RecordedCalibration::kSensor;
  keeper_.stamp(rc, GK_SIDE_LEFT);
  EXPECT_EQ(rc.sensor_source, CalibrationSource::factory);
  calibrate_unit_0();
  keeper_.stamp(rc, GK_SIDE_LEFT);
  EXPECT_EQ(rc.sensor_source, CalibrationSource::session);
  EXPECT_EQ(rc.pose_source, CalibrationSource::factory);  // no pose calibration
}

}  // namespace
}  // namespace gk::device
