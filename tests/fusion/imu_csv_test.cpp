// The BROAD CSV reader of samples/common/imu_csv.hpp (shared with the `glovekit fuse` CLI).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "common/imu_csv.hpp"

namespace {

using gk::imu_csv::ImuCsvError;
using gk::imu_csv::parse_imu_csv;

const char *kHeader =
    "t_s,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,mag_x_uT,mag_y_uT,"
    "mag_z_uT,ref_qw,ref_qx,ref_qy,ref_qz,movement\n";

TEST(ImuCsv, ReadsColumnsByNameWithNanAndExtraColumns) {
  const std::string text =
      "extra,acc_z_m_s2,acc_y_m_s2,acc_x_m_s2,t_s,gyr_z_rad_s,gyr_y_rad_s,gyr_x_rad_s,movement\r\n"
      "hello,9.8,0.1,-0.2,0.5,3,2,1e-3,1\r\n"
      "x,nan,1,2,0.51,0,0,-inf,0\r\n";
  const auto rec = parse_imu_csv(text, "mem");
  ASSERT_EQ(rec.rows.size(), 2u);
  EXPECT_FALSE(rec.has_mag);
  EXPECT_FALSE(rec.has_ref);
  EXPECT_TRUE(rec.has_movement);
  EXPECT_DOUBLE_EQ(rec.rows[0].t_s, 0.5);
  EXPECT_DOUBLE_EQ(rec.rows[0].gyro_rad_s[0], 1e-3);
  EXPECT_DOUBLE_EQ(rec.rows[0].gyro_rad_s[2], 3.0);
  EXPECT_DOUBLE_EQ(rec.rows[0].accel_m_s2[2], 9.8);
  EXPECT_EQ(rec.rows[0].movement, 1);
  EXPECT_TRUE(std::isnan(rec.rows[1].accel_m_s2[2]));
  EXPECT_TRUE(std::isinf(rec.rows[1].gyro_rad_s[0]));
  EXPECT_TRUE(std::isnan(rec.rows[0].mag_uT[0]));
}

TEST(ImuCsv, ReadsTheFullBroadLayout) {
  // Appended, not `std::string(kHeader) + "..."`: GCC 12 warns falsely (-Warray-bounds) about
  // the inlined copy of that temporary.
  std::string text = kHeader;
  text +=
      "0,1,2,3,4,5,6,7,8,9,nan,nan,nan,nan,0\n"
      "0.0035,1,2,3,4,5,6,7,8,9,1,0,0,0,1\n";
  const auto rec = parse_imu_csv(text);
  ASSERT_EQ(rec.rows.size(), 2u);
  EXPECT_TRUE(rec.has_mag && rec.has_ref && rec.has_movement);
  EXPECT_DOUBLE_EQ(rec.rows[1].mag_uT[2], 9.0);
  EXPECT_TRUE(std::isnan(rec.rows[0].ref_q_enu_from_imu_wxyz[0]));
  EXPECT_DOUBLE_EQ(rec.rows[1].ref_q_enu_from_imu_wxyz[0], 1.0);
}

void expect_error(const std::string &text, std::size_t line, const std::string &fragment) {
  try {
    parse_imu_csv(text, "in.csv");
    FAIL() << "no error for: " << text;
  } catch (const ImuCsvError &e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("in.csv"), std::string::npos) << e.what();
  }
}

TEST(ImuCsv, MalformedInputGivesClearErrorsWithLineNumbers) {
  expect_error("", 0, "empty input");
  expect_error("t_s,gyr_x_rad_s\n", 1, "lacks column 'gyr_y_rad_s'");
  expect_error(std::string(kHeader).replace(0, 3, "foo"), 1, "lacks column 't_s'");
  const std::string h = kHeader;
  expect_error(h + "0,1,2,3,4,5,6,7,8,9,1,0,0,0,1\n0,1,2,abc,4,5,6,7,8,9,1,0,0,0,1\n", 3,
               "'gyr_z_rad_s': 'abc' is not a number");
  expect_error(h + "0,1,2,3,4,5,6,7,8,9,1,0,0,0\n", 2, "14 fields, the header has 15");
  expect_error(h + "0,1,2,3,4,5,6,7,8,9,1,0,0,0,1,5\n", 2, "more fields");
  expect_error(h + "0,1,2,3,4,5,6,7,8,9,1,0,0,0,2\n", 2, "movement must be 0 or 1");
  expect_error(h + "nan,1,2,3,4,5,6,7,8,9,1,0,0,0,1\n", 2, "t_s must be a finite number");
  expect_error(h + "0,1,2,,4,5,6,7,8,9,1,0,0,0,1\n", 2, "'' is not a number");
  expect_error("t_s,t_s\n", 1, "appears twice");
  expect_error(
      "t_s,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,mag_x_uT\n", 1,
      "lacks column 'mag_y_uT'");
}

TEST(ImuCsv, MissingFileIsAnError) {
  EXPECT_THROW(gk::imu_csv::read_imu_csv("/nonexistent/dir/file.csv"), ImuCsvError);
}

}  // namespace
