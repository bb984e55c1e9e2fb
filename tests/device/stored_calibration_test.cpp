// SPDX-License-Identifier: Apache-2.0
// The engine's choice between the stored copies of a glove's calibration (host file, the glove's
// own flash copy) and its check of a stored calibration against the glove as it is now.
#include <gtest/gtest.h>

#include "device/stored_calibration.hpp"

namespace gk::device {
namespace {

StoredCopy copy_made_at(const char *created_utc, CalibrationSource source) {
  StoredCopy c;
  c.record.serial = "GK-1";
  c.record.created_utc = created_utc;
  c.source = source;
  return c;
}

TEST(ChooseNewer, NoCopyIsNoCalibration) {
  EXPECT_FALSE(choose_newer(std::nullopt, std::nullopt).has_value());
}

TEST(ChooseNewer, TheHostFileAloneIsUsed) {
  const auto chosen = choose_newer(
      copy_made_at("2026-12-01T10:00:00Z", CalibrationSource::host_file), std::nullopt);
  ASSERT_TRUE(chosen.has_value());
  EXPECT_EQ(chosen->source, CalibrationSource::host_file);
  EXPECT_EQ(chosen->record.created_utc, "2026-12-01T10:00:00Z");
}

TEST(ChooseNewer, TheGlovesCopyAloneIsUsed) {
  const auto chosen =
      choose_newer(std::nullopt, copy_made_at("2026-12-01T10:00:00Z", CalibrationSource::device));
  ASSERT_TRUE(chosen.has_value());
  EXPECT_EQ(chosen->source, CalibrationSource::device);
}

TEST(ChooseNewer, TheLaterOneWinsAndATieGoesToTheHostFile) {
  const StoredCopy host = copy_made_at("2026-12-01T10:00:00Z", CalibrationSource::host_file);
  // A later day, month and year each outrank a later time of day: the fixed-width form orders.
  for (const char *later :
       {"2026-12-01T10:00:01Z", "2026-12-02T09:00:00Z", "2027-01-01T00:00:00Z"}) {
    EXPECT_EQ(choose_newer(host, copy_made_at(later, CalibrationSource::device))->source,
              CalibrationSource::device)
        << later;
    EXPECT_EQ(choose_newer(copy_made_at(later, CalibrationSource::host_file),
                           copy_made_at("2026-12-01T10:00:00Z", CalibrationSource::device))
                  ->source,
              CalibrationSource::host_file)
        << later;
  }
  EXPECT_EQ(
      choose_newer(host, copy_made_at("2026-12-01T10:00:00Z", CalibrationSource::device))->source,
      CalibrationSource::host_file);
}

TEST(MismatchWithGlove, ARangeChangedSinceTheCalibrationIsNamed) {
  store::CalibrationRecord record;
  calibration::SensorRanges glove;                               // +-2000 deg/s, +-16 g
  EXPECT_FALSE(mismatch_with_glove(record, glove).has_value());  // no unit: nothing to check
  store::UnitRecord unit;
  unit.calibration = calibration::nominal_calibration(glove);
  record.units[static_cast<std::size_t>(skeleton::Segment::Hand)] = unit;
  EXPECT_FALSE(mismatch_with_glove(record, glove).has_value());
  calibration::SensorRanges now = glove;
  now.accel = calibration::AccelRange::G8;
  const auto why = mismatch_with_glove(record, now);
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("hand"), std::string::npos) << *why;
  EXPECT_NE(why->find("+-16 g"), std::string::npos) << *why;
  EXPECT_NE(why->find("+-8 g"), std::string::npos) << *why;
}

}  // namespace
}  // namespace gk::device
