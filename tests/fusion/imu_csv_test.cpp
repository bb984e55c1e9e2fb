// SPDX-License-Identifier: Apache-2.0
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

TEST(ImuCsv, ReadsColumnsByNameWithExtraColumns) {
  const std::string text =
      "extra,acc_z_m_s2,acc_y_m_s2,acc_x_m_s2,t_s,gyr_z_rad_s,gyr_y_rad_s,gyr_x_rad_s,movement\r\n"
      "hello,9.8,0.1,-0.2,0.5,3,2,1e-3,1\r\n"
      "x,+9.7,1,2,0.51,0,0,-.5E+1,0\n";  // CR LF and LF lines mixed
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
  EXPECT_DOUBLE_EQ(rec.rows[1].accel_m_s2[2], 9.7);
  EXPECT_DOUBLE_EQ(rec.rows[1].gyro_rad_s[0], -5.0);
  EXPECT_TRUE(std::isnan(rec.rows[0].mag_uT[0]));  // absent group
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
               "column 4 (gyr_z_rad_s): not a decimal number");
  expect_error(h + "0,1,2,3,4,5,6,7,8,9,1,0,0,0\n", 2, "14 fields, the header has 15");
  expect_error(h + "0,1,2,3,4,5,6,7,8,9,1,0,0,0,1,5\n", 2, "more fields");
  expect_error(h + "0,1,2,3,4,5,6,7,8,9,1,0,0,0,2\n", 2, "movement must be 0 or 1");
  expect_error(h + "nan,1,2,3,4,5,6,7,8,9,1,0,0,0,1\n", 2,
               "column 1 (t_s): NaN or infinity, expected a finite number");
  expect_error(h + "0,1,2,,4,5,6,7,8,9,1,0,0,0,1\n", 2, "column 4 (gyr_z_rad_s): empty field");
  expect_error("t_s,t_s\n", 1, "column 't_s' appears twice (columns 1 and 2)");
  expect_error(
      "t_s,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,mag_x_uT\n", 1,
      "lacks column 'mag_y_uT'");
}

// Issue 18 item 8: out-of-range numbers. Before, from_chars' "out of range" became +inf for
// 1e-400 as for 1e400; NaN and infinity were read as values of any column.
TEST(ImuCsv, NumbersAreDecimalFiniteAndInRange) {
  const std::string h = kHeader;
  const auto row = [&](const std::string &gyr_x) {
    return h + "0," + gyr_x + ",2,3,4,5,6,7,8,9,1,0,0,0,1\n";
  };
  // Below the smallest double: 0, with its sign.
  for (const char *tiny : {"1e-400", "-1e-400", "0.0000001e-399", "1e-99999999999999999999"}) {
    SCOPED_TRACE(tiny);
    const auto rec = parse_imu_csv(row(tiny));
    EXPECT_EQ(rec.rows[0].gyro_rad_s[0], 0.0);
    EXPECT_EQ(std::signbit(rec.rows[0].gyro_rad_s[0]), tiny[0] == '-');
  }
  EXPECT_EQ(parse_imu_csv(row("4.9e-324")).rows[0].gyro_rad_s[0], 4.9e-324);  // subnormal
  expect_error(row("1e400"), 2, "column 2 (gyr_x_rad_s): beyond the range of a double");
  expect_error(row("-1e99999999999999999999"), 2, "beyond the range of a double");
  for (const char *literal : {"nan", "-nan", "NaN", "inf", "-inf", "+Infinity", "INF"}) {
    expect_error(row(literal), 2, "column 2 (gyr_x_rad_s): NaN or infinity");
  }
  expect_error(row("0x1p3"), 2, "column 2 (gyr_x_rad_s): a hexadecimal number");
  for (const char *bad : {"1_000", "1e", "1e+", "--1", "+-1", "1.2.3", ".", "-", "1 2", "１"}) {
    SCOPED_TRACE(bad);
    expect_error(row(bad), 2, "column 2 (gyr_x_rad_s): not a decimal number");
  }
  // Each column's range (documented in docs/formats.md).
  expect_error(row("1000.5"), 2, "column 2 (gyr_x_rad_s): 1000.5 is outside [-1000, 1000]");
  expect_error(h + "1e13,1,2,3,4,5,6,7,8,9,1,0,0,0,1\n", 2,
               "column 1 (t_s): 1e+13 is outside [-1e+12, 1e+12]");
  expect_error(h + "0,1,2,3,4,5,-1e5,7,8,9,1,0,0,0,1\n", 2, "column 7 (acc_z_m_s2)");
  expect_error(h + "0,1,2,3,4,5,6,7,8,2e5,1,0,0,0,1\n", 2, "column 10 (mag_z_uT)");
}

TEST(ImuCsv, NanMarksOnlyAMissingReferenceOfAllFourComponents) {
  const std::string h = kHeader;
  const auto rec = parse_imu_csv(h + "0,1,2,3,4,5,6,7,8,9,nan,NaN,-nan,NAN,0\n");
  EXPECT_TRUE(std::isnan(rec.rows[0].ref_q_enu_from_imu_wxyz[3]));
  expect_error(h + "0,1,2,3,4,5,6,7,8,9,nan,0,0,0,0\n", 2, "ref_qw..ref_qz: nan in 1 of the four");
  expect_error(h + "0,1,2,3,4,5,6,7,8,9,inf,0,0,0,0\n", 2, "column 11 (ref_qw): NaN or infinity");
  expect_error(h + "0,1,2,3,4,5,6,nan,8,9,1,0,0,0,0\n", 2, "column 8 (mag_x_uT): NaN or infinity");
  expect_error(h + "0,1,2,3,4,5,6,7,8,9,0.9,0,0,0,0\n", 2, "not a unit quaternion (norm 0.9)");
}

// Issue 18 item 8: messages name the line and column, never the bytes of the file.
TEST(ImuCsv, MessagesNeverQuoteTheText) {
  const std::string secret = "root:$6$SeCrEt";
  const std::string h = kHeader;
  for (const std::string &text :
       {h + "0," + secret + ",2,3,4,5,6,7,8,9,1,0,0,0,1\n", secret + "\n",
        h + "0,1,2,3,4,5,6,7,8,9,1,0,0,0,1," + secret + "\n",
        h + "0,1,2,3,4,5,6,7,8,9,1,0,0,0," + secret + "\n", "t_s," + secret + ",t_s\n",
        h + secret + std::string(5000, 'x') + "\n"}) {
    try {
      parse_imu_csv(text, "in.csv");
      ADD_FAILURE() << "accepted: " << text;
    } catch (const ImuCsvError &e) {
      EXPECT_EQ(std::string(e.what()).find("SeCrEt"), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).find("root"), std::string::npos) << e.what();
    }
  }
}

// Issue 18 item 8: hostile text is a clear error with its line number, never a crash or a hang.
TEST(ImuCsv, HostileTextGivesClearErrors) {
  const std::string h = kHeader;
  const std::string good = "0,1,2,3,4,5,6,7,8,9,1,0,0,0,1\n";
  expect_error(h, 0, "no sample rows after the header");
  expect_error("\n\n  \n", 0, "empty input");
  expect_error(h + good + std::string(5000, '1') + "\n", 3, "line longer than 4096 bytes");
  expect_error(h + good + std::string(10'000'000, ',') + "\n", 3, "line longer than 4096 bytes");
  expect_error(h + good + std::string("0,1,2\0,3\n", 9), 3, "a NUL byte at byte 6 of the line");
  expect_error(h + std::string("0,1,2,3\0", 8) + ",4,5,6,7,8,9,1,0,0,0,1\n", 2,
               "a NUL byte at byte 8");
  expect_error(h + "0,1,2,3,4,5,6,7,8,9,1,0,0,0,1\r0.1,1,2,3,4,5,6,7,8,9,1,0,0,0,1\n", 2,
               "a carriage return (CR) at byte 30 of the line that does not end it");
  expect_error(h + "0,1,2,3,4,5,6,7,8,9,1,0,0,0,1\x1b[2J\n", 2, "a control character at byte 30");
  std::string cr_only = h;  // an old Mac file: one line of CRs
  for (char &ch : cr_only) ch = ch == '\n' ? '\r' : ch;
  expect_error(cr_only + good, 1, "carriage return");
  // Tabs and spaces around fields are fine.
  EXPECT_EQ(parse_imu_csv(h + " 0,\t1 ,2,3,4,5,6,7,8,9,1,0,0,0,1\r\n").rows.size(), 1u);
}

TEST(ImuCsv, MissingFileIsAnError) {
  EXPECT_THROW(gk::imu_csv::read_imu_csv("/nonexistent/dir/file.csv"), ImuCsvError);
}

}  // namespace
