// SPDX-License-Identifier: Apache-2.0
// CalibrationRuns on its own (device/calibration_runs.hpp): a simulated glove's link that does
// not stream, no Device: one run at a time, flags that do not apply, the rule that keeps a load,
// save or reset from overlapping a run, and a run finished without data refused with a report.
#include <gtest/gtest.h>

#include <cstdlib>
#include <functional>
#include <string>

#include "device/calibration_runs.hpp"
#include "device/streams.hpp"
#include "error_code.hpp"
#include "quiet_owner.hpp"
#include "store/test_records.hpp"
#include "util/error.hpp"

namespace gk::device {
namespace {

class Runs : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(::setenv("GLOVEKIT_CONFIG_DIR", config_.path().c_str(), 1), 0);
  }
  void open(const std::string &uri) {
    for (auto &stream : open_streams(uri)) {
      links_.push_back(std::make_unique<Link>(owner_, poses_, links_.size(), std::move(stream)));
      links_.back()->handshake();
      poses_.set_present(links_.back()->side(), true);
    }
  }

  store::test::ScratchDir config_;
  QuietOwner owner_;
  PoseTracker poses_;
  std::vector<std::unique_ptr<Link>> links_;
  CalibrationKeeper keeper_{links_, poses_};
  CalibrationRuns runs_{links_, poses_, keeper_};
};

TEST_F(Runs, OneRunAtATimeAndNoStoreChangeDuringIt) {
  open("sim://?side=left&realtime=0&factory=0");
  runs_.start(CalibrationKind::gyro_bias, {});
  EXPECT_EQ(code_of([&] { runs_.start(CalibrationKind::sensors, {}); }), util::Errc::bad_state);
  EXPECT_EQ(code_of([&] { runs_.start(CalibrationKind::pose, {}); }), util::Errc::bad_state);
  {
    std::lock_guard lock(runs_.mutex());
    EXPECT_EQ(code_of([&] { runs_.require_no_run_locked("save"); }), util::Errc::bad_state);
  }
  const CalibrationStatus st = runs_.status(GK_SIDE_LEFT);
  EXPECT_EQ(st.side, GK_SIDE_LEFT);
  EXPECT_EQ(st.kind, CalibrationKind::gyro_bias);
  runs_.cancel();
  std::lock_guard lock(runs_.mutex());
  EXPECT_EQ(code_of([&] { runs_.require_no_run_locked("save"); }), std::nullopt);
}

TEST_F(Runs, FlagsThatDoNotApplyAreRefused) {
  open("sim://?side=left&realtime=0&factory=0");
  EXPECT_EQ(code_of([&] { runs_.start(CalibrationKind::sensors, {.auto_finish = true}); }),
            util::Errc::invalid_argument);
  EXPECT_EQ(code_of([&] { runs_.start(CalibrationKind::pose, {.factory = true}); }),
            util::Errc::invalid_argument);
  // Nothing started: nothing to finish or cancel, no report yet.
  CalibrationReport r;
  EXPECT_EQ(code_of([&] { runs_.finish(r); }), util::Errc::bad_state);
  EXPECT_EQ(code_of([&] { runs_.cancel(); }), util::Errc::bad_state);
  EXPECT_FALSE(runs_.report(r));
}

TEST_F(Runs, ARunWithoutDataIsRefusedWithAReportAndGoesOn) {
  open("sim://?side=left&realtime=0&factory=0");
  runs_.start(CalibrationKind::gyro_bias, {});
  CalibrationReport r;
  EXPECT_FALSE(runs_.finish(r));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.kind, CalibrationKind::gyro_bias);
  EXPECT_TRUE(r.side_present[GK_SIDE_LEFT]);
  EXPECT_FALSE(r.side_present[GK_SIDE_RIGHT]);
  EXPECT_NE(r.message.find("left side"), std::string::npos) << r.message;
  CalibrationReport last;
  ASSERT_TRUE(runs_.report(last));
  EXPECT_EQ(last.message, r.message);
  // Refused, the run restarts: it is still going until cancelled.
  EXPECT_EQ(code_of([&] { runs_.start(CalibrationKind::gyro_bias, {}); }), util::Errc::bad_state);
  runs_.cancel();
}

TEST_F(Runs, AFeedHasNoSensorCalibration) {
  links_.push_back(std::make_unique<Link>(owner_, poses_, 0, GK_SIDE_LEFT, 100));
  EXPECT_EQ(code_of([&] { runs_.start(CalibrationKind::sensors, {}); }), util::Errc::bad_state);
  EXPECT_EQ(code_of([&] { runs_.start(CalibrationKind::gyro_bias, {}); }), util::Errc::bad_state);
}

}  // namespace
}  // namespace gk::device
