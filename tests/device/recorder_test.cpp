// SPDX-License-Identifier: Apache-2.0
// The Recorder on its own (device/recorder.hpp): a link's first bytes come after the calibration
// in force, later changes count frames from the link's first recorded frame, nothing is written
// for a link before its first bytes, and the errors of open and close.
#include <gtest/gtest.h>

#include <functional>
#include <vector>

#include "device/recorder.hpp"
#include "error_code.hpp"
#include "store/test_records.hpp"
#include "util/error.hpp"

namespace gk::device {
namespace {

using Bytes = std::vector<std::uint8_t>;

CalibrationEntry entry_with_frames_before(std::uint64_t frames_before) {
  CalibrationEntry entry;
  entry.calibration.frames_before = frames_before;
  entry.glove.serial = "GK-REC";
  entry.glove.side = GK_SIDE_LEFT;
  entry.glove.firmware_version = "1.3.0";
  entry.link_name = "test link";
  return entry;
}

struct ReadBack {
  transport::GkrecKind kind;
  std::int64_t host_ns;
  Bytes data;
};

std::vector<ReadBack> read_all(const std::string &path) {
  transport::GkrecReader reader;
  transport::GkrecError error;
  EXPECT_TRUE(reader.open(path, error)) << error.message;
  std::vector<ReadBack> out;
  transport::GkrecReader::Record r;
  while (reader.next(r)) out.push_back({r.kind, r.host_ns, Bytes(r.data.begin(), r.data.end())});
  return out;
}

class RecorderTest : public ::testing::Test {
 protected:
  std::string path() const { return (scratch_.path() / "rec.gkrec").string(); }
  transport::GkrecHeader header() const { return {1000, {{"test://link", Bytes{}}}}; }
  store::test::ScratchDir scratch_;
};

TEST_F(RecorderTest, FirstBytesComeAfterTheCalibrationInForce) {
  Recorder recorder;
  EXPECT_FALSE(recorder.active());
  // Before the link's first bytes a change is not written: the first record says what is in force.
  recorder.open(path(), header());
  EXPECT_TRUE(recorder.active());
  recorder.write_calibration(0, 3, 1500, entry_with_frames_before(0));
  int asked = 0;
  const Bytes chunk{1, 2, 3, 4};
  recorder.write_bytes(0, 2000, chunk, [&] {
    ++asked;
    return entry_with_frames_before(41);
  });
  recorder.write_bytes(0, 2100, chunk, [&] {
    ++asked;
    return entry_with_frames_before(41);
  });
  EXPECT_EQ(asked, 1) << "the calibration in force is asked for once, before the first bytes";
  // The link's frame 50 is the recording's 50 - 41 = 9th of that link.
  CalibrationEntry change = entry_with_frames_before(0);
  change.calibration.changed = RecordedCalibration::kSensor;
  recorder.write_calibration(0, 50, 2200, change);
  recorder.close();
  EXPECT_FALSE(recorder.active());

  const std::vector<ReadBack> records = read_all(path());
  ASSERT_EQ(records.size(), 4u);
  EXPECT_EQ(records[0].kind, transport::GkrecKind::Calibration);
  EXPECT_EQ(records[1].kind, transport::GkrecKind::Wire);
  EXPECT_EQ(records[1].data, chunk);
  EXPECT_EQ(records[2].kind, transport::GkrecKind::Wire);
  EXPECT_EQ(records[3].kind, transport::GkrecKind::Calibration);
  EXPECT_EQ(records[3].host_ns, 2200);
  const RecordedGlove glove = entry_with_frames_before(0).glove;
  std::string why;
  const auto first = decode_recorded_calibration(records[0].data, glove, why);
  ASSERT_TRUE(first.has_value()) << why;
  EXPECT_EQ(first->first_frame, 1u);
  EXPECT_EQ(first->frames_before, 41u);
  const auto later = decode_recorded_calibration(records[3].data, glove, why);
  ASSERT_TRUE(later.has_value()) << why;
  EXPECT_EQ(later->first_frame, 9u);
  EXPECT_EQ(later->changed, RecordedCalibration::kSensor);
}

TEST_F(RecorderTest, RefusesASecondRecordingAndAStopWithoutOne) {
  Recorder recorder;
  EXPECT_EQ(code_of([&] { recorder.close(); }), util::Errc::bad_state);
  recorder.open(path(), header());
  EXPECT_EQ(code_of([&] { recorder.open(path() + ".2", header()); }), util::Errc::bad_state);
  recorder.close();
  EXPECT_EQ(code_of([&] { recorder.close(); }), util::Errc::bad_state);
}

TEST_F(RecorderTest, AFileThatCannotBeWrittenIsAnIoError) {
  Recorder recorder;
  const std::string missing_dir = (scratch_.path() / "no" / "such" / "dir" / "r.gkrec").string();
  EXPECT_EQ(code_of([&] { recorder.open(missing_dir, header()); }), util::Errc::io);
  EXPECT_FALSE(recorder.active());
  // Nothing is written, nothing asked, when not recording.
  bool asked = false;
  recorder.write_bytes(0, 1, Bytes{1}, [&] {
    asked = true;
    return entry_with_frames_before(0);
  });
  EXPECT_FALSE(asked);
}

}  // namespace
}  // namespace gk::device
